//! Methods, tolerances and integrator options.

use crate::IntegrateError;

/// The Rosenbrock scheme used by [`Method::Rosenbrock`].
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RosenbrockScheme {
    /// Rang & Angermann's ROS34PW2: 4 stages, order 3(2), L-stable, stiffly accurate W-method;
    /// reuses Jacobians (default every 20 accepted steps, sooner after a rejection); cubic
    /// Hermite dense output.
    Ros34pw2,
    /// Hairer & Wanner's RODAS4: 6 stages, order 4(3), L-stable, stiffly accurate; fresh
    /// Jacobian every step by default; its own 3rd-order dense output.
    Rodas4,
}

/// Integration method.
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// Classic RK4 with fixed step `step` (the last step is shortened to end on `t_end`).
    Rk4 {
        /// Step size, `> 0`.
        step: f64,
    },
    /// Adaptive Dormand–Prince 5(4) with dense output.
    Dopri5,
    /// Adaptive linearly implicit Rosenbrock method for stiff systems.
    Rosenbrock(RosenbrockScheme),
    /// Variable-order (1–5) variable-step BDF in Shampine & Reichelt's NDF form with a modified
    /// Newton iteration reusing the Jacobian and the LU across steps; dense output from the
    /// interpolating polynomial.
    Bdf,
}

impl Method {
    /// Short name (`"rk4"`, `"dopri5"`, `"ros34pw2"`, `"rodas4"`, `"bdf"`).
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rk4 { .. } => "rk4",
            Method::Dopri5 => "dopri5",
            Method::Rosenbrock(RosenbrockScheme::Ros34pw2) => "ros34pw2",
            Method::Rosenbrock(RosenbrockScheme::Rodas4) => "rodas4",
            Method::Bdf => "bdf",
        }
    }
}

/// Absolute tolerance: one value for every component or one per component.
#[derive(Clone, Debug, PartialEq)]
pub enum Tolerance {
    /// The same `atol` for all components.
    Scalar(f64),
    /// `atolᵢ` per component (length `n`).
    Vector(Vec<f64>),
}

/// Integrator options; build with [`Options::builder`].
#[derive(Clone, Debug, PartialEq)]
pub struct Options {
    rtol: f64,
    atol: Tolerance,
    h0: Option<f64>,
    h_max: f64,
    max_steps: u64,
    dt_rec: Option<f64>,
    jacobian_max_age: Option<u32>,
}

impl Default for Options {
    /// `rtol = 1e-6`, `atol = 1e-8`, automatic `h0`, no `h_max`, `max_steps = 10⁷`, observer
    /// after every step, scheme-default Jacobian reuse.
    fn default() -> Self {
        Self {
            rtol: 1e-6,
            atol: Tolerance::Scalar(1e-8),
            h0: None,
            h_max: f64::INFINITY,
            max_steps: 10_000_000,
            dt_rec: None,
            jacobian_max_age: None,
        }
    }
}

impl Options {
    /// A builder starting from [`Options::default`].
    pub fn builder() -> OptionsBuilder {
        OptionsBuilder {
            o: Options::default(),
        }
    }
    /// Relative tolerance.
    pub fn rtol(&self) -> f64 {
        self.rtol
    }
    /// Absolute tolerance.
    pub fn atol(&self) -> &Tolerance {
        &self.atol
    }
    /// Initial step (`None`: chosen automatically, Hairer's algorithm).
    pub fn h0(&self) -> Option<f64> {
        self.h0
    }
    /// Largest step.
    pub fn h_max(&self) -> f64 {
        self.h_max
    }
    /// Budget of attempted steps (accepted + rejected).
    pub fn max_steps(&self) -> u64 {
        self.max_steps
    }
    /// Record interval (`None`: the observer sees every accepted step).
    pub fn record_interval(&self) -> Option<f64> {
        self.dt_rec
    }
    /// Accepted steps a Jacobian is kept for (`None`: the scheme's default; BDF: 50, and
    /// sooner when Newton fails to converge).
    pub fn jacobian_max_age(&self) -> Option<u32> {
        self.jacobian_max_age
    }
}

/// Builder for [`Options`]; [`build`](Self::build) validates.
#[derive(Clone, Debug)]
pub struct OptionsBuilder {
    o: Options,
}

impl OptionsBuilder {
    /// Relative tolerance, `> 0` (values below `1e-14` are not meaningful in double precision).
    pub fn rtol(mut self, rtol: f64) -> Self {
        self.o.rtol = rtol;
        self
    }
    /// Scalar absolute tolerance, `≥ 0`.
    pub fn atol(mut self, atol: f64) -> Self {
        self.o.atol = Tolerance::Scalar(atol);
        self
    }
    /// Per-component absolute tolerances, each `≥ 0`; the length is checked against the system.
    pub fn atol_vector(mut self, atol: Vec<f64>) -> Self {
        self.o.atol = Tolerance::Vector(atol);
        self
    }
    /// Initial step, `> 0`.
    pub fn h0(mut self, h0: f64) -> Self {
        self.o.h0 = Some(h0);
        self
    }
    /// Largest step, `> 0` (may be `+∞`).
    pub fn h_max(mut self, h_max: f64) -> Self {
        self.o.h_max = h_max;
        self
    }
    /// Budget of attempted steps, `≥ 1`.
    pub fn max_steps(mut self, max_steps: u64) -> Self {
        self.o.max_steps = max_steps;
        self
    }
    /// Record interval `Δt_rec > 0`: the observer is called at every `t₀ + k·Δt_rec ≤ t_end`.
    pub fn record_interval(mut self, dt_rec: f64) -> Self {
        self.o.dt_rec = Some(dt_rec);
        self
    }
    /// Accepted steps one Jacobian is reused for at most (Rosenbrock methods, BDF), `≥ 1`.
    pub fn jacobian_max_age(mut self, age: u32) -> Self {
        self.o.jacobian_max_age = Some(age);
        self
    }

    /// Validates and returns the options.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidOption`] naming the first option out of its domain.
    pub fn build(self) -> Result<Options, IntegrateError> {
        let o = self.o;
        let bad = |name, value: f64, reason| IntegrateError::InvalidOption {
            name,
            value: format!("{value}"),
            reason,
        };
        if !(o.rtol.is_finite() && o.rtol > 0.0) {
            return Err(bad("rtol", o.rtol, "must be finite and > 0"));
        }
        match &o.atol {
            Tolerance::Scalar(a) => {
                if !(a.is_finite() && *a >= 0.0) {
                    return Err(bad("atol", *a, "must be finite and >= 0"));
                }
            }
            Tolerance::Vector(v) => {
                if let Some(a) = v.iter().find(|a| !(a.is_finite() && **a >= 0.0)) {
                    return Err(bad("atol", *a, "every component must be finite and >= 0"));
                }
            }
        }
        if let Some(h0) = o.h0
            && !(h0.is_finite() && h0 > 0.0)
        {
            return Err(bad("h0", h0, "must be finite and > 0"));
        }
        if o.h_max.is_nan() || o.h_max <= 0.0 {
            return Err(bad("h_max", o.h_max, "must be > 0"));
        }
        if o.max_steps == 0 {
            return Err(bad("max_steps", 0.0, "must be >= 1"));
        }
        if let Some(dt) = o.dt_rec
            && !(dt.is_finite() && dt > 0.0)
        {
            return Err(bad("record_interval", dt, "must be finite and > 0"));
        }
        if o.jacobian_max_age == Some(0) {
            return Err(bad("jacobian_max_age", 0.0, "must be >= 1"));
        }
        Ok(o)
    }
}

impl Options {
    /// Re-validates (options are always built validated; this guards struct updates).
    pub(crate) fn rebuild(self) -> Result<Options, IntegrateError> {
        OptionsBuilder { o: self }.build()
    }
}
