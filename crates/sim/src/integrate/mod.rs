//! ODE integrators for the closed loop: fixed-step RK4, adaptive Dormand–Prince 5(4) with dense
//! output, and linearly implicit Rosenbrock (W-)methods for the stiff, chattering phase after an
//! attack switches on.
//!
//! The problem is `y' = f(t, y)`, `y(t₀) = y₀`, with `f` supplied through [`OdeSystem`]. The
//! driver [`integrate`] (or a reusable [`Solver`]) advances the solution, calls an observer on an
//! exact record grid `t₀ + k·Δt_rec` (interpolated with each method's dense output, never by
//! forcing steps onto the grid) and stops cleanly on a non-finite state, a failing right-hand
//! side, step-size underflow, a step budget, or when the observer returns
//! [`ControlFlow::Break`].
//!
//! # Methods
//! - [`Method::Rk4`]: classic 4th-order Runge–Kutta with a fixed step; cubic Hermite dense output.
//! - [`Method::Dopri5`]: Dormand–Prince 5(4), PI step-size control, FSAL, Shampine's 4th-order
//!   continuous extension.
//! - [`Method::Rosenbrock`] with [`RosenbrockScheme::Ros34pw2`] (default for stiff runs) or
//!   [`RosenbrockScheme::Rodas4`]. Both are L-stable and stiffly accurate, so they damp the fast
//!   modes created by the `exp(ϑ)` coupling and the near-sign compensator instead of resolving
//!   them. ROS34PW2 is a W-method: it keeps order 3 with *any* Jacobian approximation, so one
//!   Jacobian serves many steps (only the LU of `I/(hγ) − J` is redone when `h` changes), which
//!   is what a 44-state loop with a ~1 µs right-hand side needs. RODAS4 (order 4) needs an exact
//!   Jacobian for its order, so by default it re-evaluates it every step; it is the accurate
//!   reference.
//!
//! Jacobians come from [`OdeSystem::jacobian`] when the system provides one, otherwise from
//! forward differences: dense (`n` evaluations) or, when [`OdeSystem::sparsity`] gives a pattern,
//! grouped by a Curtis–Powell–Reid column colouring (`#colours` evaluations). The linear algebra
//! sits behind [`LinearSolver`]: [`DenseLu`] (partial pivoting, `n³/3` per factorisation),
//! [`SparseLu`] (faer, COLAMD ordering, symbolic factorisation reused; the Jacobian is then
//! stored sparse on the pattern, `nnz` values instead of `n²`) and [`AutoLu`], which picks the
//! sparse one from [`AutoLu::SPARSE_FROM`] unknowns on (the simulation driver's default).
//!
//! Error control uses the weighted RMS norm
//! `‖e‖ = sqrt(1/n · Σ (eᵢ / (atolᵢ + rtol·max(|y₀ᵢ|, |y₁ᵢ|)))²)`; a step is accepted when
//! `‖e‖ ≤ 1`. All work arrays live in the [`Solver`]; a step allocates nothing.
//!
//! # Example
//! ```
//! use std::ops::ControlFlow;
//! use paboc_sim::integrate::{integrate, Method, OdeSystem, Options, RosenbrockScheme, Status};
//!
//! /// Linear stiff system y₁' = −y₁, y₂' = −10⁶ (y₂ − cos t).
//! struct Stiff;
//! impl OdeSystem for Stiff {
//!     type Error = std::convert::Infallible;
//!     fn dim(&self) -> usize { 2 }
//!     fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
//!         dy[0] = -y[0];
//!         dy[1] = -1e6 * (y[1] - t.cos());
//!         Ok(())
//!     }
//! }
//!
//! let opts = Options::builder().rtol(1e-6).atol(1e-9).record_interval(0.5).build()?;
//! let mut samples = Vec::new();
//! let out = integrate(
//!     &mut Stiff,
//!     Method::Rosenbrock(RosenbrockScheme::Ros34pw2),
//!     0.0,
//!     2.0,
//!     &[1.0, 1.0],
//!     &opts,
//!     |t, y| { samples.push((t, y[0])); ControlFlow::Continue(()) },
//! )?;
//! assert_eq!(out.status, Status::Completed);
//! assert_eq!(samples.len(), 5); // t = 0, 0.5, 1, 1.5, 2
//! assert!((samples[4].1 - (-2.0f64).exp()).abs() < 1e-5);
//! assert!(out.stats.accepted < 200); // explicit methods need ~10⁶ steps here
//! # Ok::<(), paboc_sim::integrate::IntegrateError>(())
//! ```
//!
//! # References
//! - RK4: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations I*,
//!   2nd ed., Springer 1993, §II.1; Hermite dense output §II.6.
//! - Dormand–Prince 5(4): J. R. Dormand, P. J. Prince, "A family of embedded Runge–Kutta
//!   formulae", J. Comput. Appl. Math. 6 (1980) 19–26; PI step control: Hairer, Nørsett & Wanner
//!   I, §IV.2 (Gustafsson's PI controller).
//! - Dense output of DP5(4): L. F. Shampine, "Some practical Runge–Kutta formulas", Math. Comp.
//!   46 (1986) 135–150 (in the form of Hairer's DOPRI5 code).
//! - Rosenbrock methods, RODAS4 and its dense output: E. Hairer, G. Wanner, *Solving Ordinary
//!   Differential Equations II*, 2nd ed., Springer 1996, §IV.7 (code `rodas.f`).
//! - ROS34PW2: J. Rang, L. Angermann, "New Rosenbrock W-methods of order 3 for partial
//!   differential algebraic equations of index 1", BIT 45 (2005) 761–787.
//! - Sparse finite-difference Jacobians: A. R. Curtis, M. J. D. Powell, J. K. Reid, "On the
//!   estimation of sparse Jacobian matrices", J. Inst. Math. Appl. 13 (1974) 117–119.
//! - Sparse LU ordering: T. A. Davis, J. R. Gilbert, S. I. Larimore, E. G. Ng, "A column
//!   approximate minimum degree ordering algorithm", ACM TOMS 30 (2004) 353–376.

mod linear;
mod sparsity;
mod tableau;
#[cfg(test)]
mod tests;

pub use self::linear::{AutoLu, DenseLu, Jacobian, LinearSolver, SingularMatrix, SparseLu};
pub use self::sparsity::{ColumnColouring, SparsityPattern};

use self::tableau::{DP_A, DP_C, DP_D, DP_E, MAX_STAGES, RosDense, RosTableau};
use std::ops::ControlFlow;

/// A system `y' = f(t, y)` of fixed dimension, with optional Jacobian information.
///
/// `rhs` takes `&mut self` so that a system may keep scratch buffers; it must not allocate if
/// the run is to be allocation-free. The methods with defaults describe optional capabilities.
pub trait OdeSystem {
    /// Error a right-hand-side (or Jacobian) evaluation may report; it ends the run with
    /// [`Status::RhsFailed`].
    type Error;

    /// State dimension `n`.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dy` (`y.len() == dy.len() == n`).
    ///
    /// # Errors
    /// Any condition under which `f` cannot be evaluated; the integration stops.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error>;

    /// Analytic Jacobian `∂f/∂y` at `(t, y)`, written into `jac` (zeroed before the call).
    ///
    /// Return `None` (the default) when no analytic Jacobian is available: the solver then uses
    /// finite differences for the rest of the run and does not call this again.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut Jacobian,
    ) -> Option<Result<(), Self::Error>> {
        let _ = (t, y, jac);
        None
    }

    /// Structural non-zeros of `∂f/∂y`, used to colour finite-difference Jacobians. `None` (the
    /// default) means dense.
    fn sparsity(&self) -> Option<&SparsityPattern> {
        None
    }

    /// Whether `f` does not depend on `t` explicitly. When `false` (the default) the Rosenbrock
    /// methods estimate `∂f/∂t` by one extra evaluation per Jacobian.
    fn is_autonomous(&self) -> bool {
        false
    }
}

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
}

impl Method {
    /// Short name (`"rk4"`, `"dopri5"`, `"ros34pw2"`, `"rodas4"`).
    pub fn name(&self) -> &'static str {
        match self {
            Method::Rk4 { .. } => "rk4",
            Method::Dopri5 => "dopri5",
            Method::Rosenbrock(RosenbrockScheme::Ros34pw2) => "ros34pw2",
            Method::Rosenbrock(RosenbrockScheme::Rodas4) => "rodas4",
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

/// Errors in the set-up of an integration (reported before any step is taken).
#[non_exhaustive]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// An option or method parameter is out of its domain.
    #[error("invalid integrator option `{name}` = {value}: {reason}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// Offending value (formatted).
        value: String,
        /// The assumption that failed.
        reason: &'static str,
    },
    /// A vector or pattern has the wrong length.
    #[error("dimension mismatch: {what} has length {found}, the system has dimension {expected}")]
    DimensionMismatch {
        /// What was measured.
        what: &'static str,
        /// System dimension.
        expected: usize,
        /// Found length.
        found: usize,
    },
    /// The time interval is not finite or runs backwards.
    #[error("invalid time interval [{t0}, {t_end}]: need finite t0 <= t_end")]
    InvalidInterval {
        /// Start time.
        t0: f64,
        /// End time.
        t_end: f64,
    },
    /// The initial state has a non-finite component.
    #[error("initial state component {index} is not finite ({value})")]
    NonFiniteInitialState {
        /// 0-based component index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A sparsity pattern is malformed.
    #[error("invalid sparsity pattern: {reason}")]
    InvalidSparsity {
        /// What is wrong.
        reason: String,
    },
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
    /// Accepted steps a Jacobian is kept for (`None`: the scheme's default).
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
    /// Accepted steps one Jacobian is reused for (Rosenbrock methods), `≥ 1`.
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

/// Work counters of one run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Attempted steps (`accepted + rejected`).
    pub steps: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps (error test failed, non-finite trial values, or singular matrix).
    pub rejected: u64,
    /// Right-hand-side evaluations, all included (stages, initial step, finite differences).
    pub rhs_evals: u64,
    /// Of `rhs_evals`, those spent on finite-difference Jacobians and `∂f/∂t`.
    pub jacobian_rhs_evals: u64,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobian_evals: u64,
    /// LU factorisations of `I/(hγ) − J`.
    pub lu_factorizations: u64,
    /// Linear solves with a factorisation.
    pub linear_solves: u64,
}

impl std::ops::AddAssign for Stats {
    /// Sums the counters (the drivers add up their integration segments).
    fn add_assign(&mut self, s: Stats) {
        self.steps += s.steps;
        self.accepted += s.accepted;
        self.rejected += s.rejected;
        self.rhs_evals += s.rhs_evals;
        self.jacobian_rhs_evals += s.jacobian_rhs_evals;
        self.jacobian_evals += s.jacobian_evals;
        self.lu_factorizations += s.lu_factorizations;
        self.linear_solves += s.linear_solves;
    }
}

/// Why a run ended.
#[non_exhaustive]
#[derive(Clone, Debug, PartialEq)]
pub enum Status<E> {
    /// Reached `t_end`.
    Completed,
    /// The observer returned [`ControlFlow::Break`]; the outcome's `t` is the observed time.
    Interrupted,
    /// Trial states or derivatives stayed non-finite after repeated step reductions.
    NonFinite,
    /// `I/(hγ) − J` stayed singular after repeated step reductions.
    SingularMatrix,
    /// The system reported an error.
    RhsFailed(E),
    /// The step size fell below `16·ε·|t|`.
    StepSizeUnderflow {
        /// The rejected step size.
        h: f64,
    },
    /// The step budget [`Options::max_steps`] was used up.
    MaxStepsExceeded,
}

impl<E> Status<E> {
    /// Whether the run reached `t_end`.
    pub fn is_completed(&self) -> bool {
        matches!(self, Status::Completed)
    }
}

/// The result of a run. Every record point up to `t` has been delivered to the observer.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome<E> {
    /// Why the run ended.
    pub status: Status<E>,
    /// Last time with a finite state (`t_end` when completed; the observed time when
    /// interrupted).
    pub t: f64,
    /// State at `t`.
    pub y: Vec<f64>,
    /// Last accepted step size (`0` if none).
    pub last_step: f64,
    /// Work counters.
    pub stats: Stats,
}

/// Integrates `system` from `t0` to `t_end` starting at `y0`, calling `observer(t, y)` on the
/// record grid (see [`OptionsBuilder::record_interval`]).
///
/// Builds a [`Solver`] with a [`DenseLu`] and runs it; reuse a [`Solver`] to avoid reallocating
/// the work arrays between runs.
///
/// # Errors
/// [`IntegrateError`] for invalid set-up (options, dimensions, interval, initial state).
/// Failures during the run are reported in [`Outcome::status`], not as errors.
pub fn integrate<S, O>(
    system: &mut S,
    method: Method,
    t0: f64,
    t_end: f64,
    y0: &[f64],
    options: &Options,
    observer: O,
) -> Result<Outcome<S::Error>, IntegrateError>
where
    S: OdeSystem + ?Sized,
    O: FnMut(f64, &[f64]) -> ControlFlow<()>,
{
    let mut solver = Solver::new(method, system.dim(), options)?;
    solver.run(system, t0, t_end, y0, observer)
}

/// Consecutive failed attempts (non-finite or singular) before a run is stopped.
const MAX_FAILURE_STREAK: u32 = 6;
/// Step-size controller: safety factor.
const SAFETY: f64 = 0.9;
/// Step-size controller: smallest factor per step.
const FAC_MIN: f64 = 0.2;

enum StepFail<E> {
    Rhs(E),
    NonFinite,
    Singular,
}

/// Reusable integrator: method, options and all work arrays for one dimension.
#[derive(Debug)]
pub struct Solver<L: LinearSolver = DenseLu> {
    method: Method,
    opts: Options,
    n: usize,
    lin: L,
    ros: Option<RosTableau>,
    atol: Vec<f64>,
    y: Vec<f64>,
    y_new: Vec<f64>,
    f: Vec<f64>,
    f_new: Vec<f64>,
    tmp: Vec<f64>,
    err: Vec<f64>,
    out: Vec<f64>,
    stages: Vec<f64>,
    dense: Vec<f64>,
    jac: Jacobian,
    ft: Vec<f64>,
    ypert: Vec<f64>,
    fpert: Vec<f64>,
    // Per-run Rosenbrock state.
    pattern: Option<(SparsityPattern, ColumnColouring)>,
    analytic: Option<bool>,
    autonomous: bool,
    need_jac: bool,
    jac_fresh: bool,
    jac_age: u32,
    lu_shift: f64,
    stats: Stats,
}

impl Solver<DenseLu> {
    /// A solver for systems of dimension `dim` using dense LU.
    ///
    /// # Errors
    /// Invalid method parameters, or a vector `atol` whose length is not `dim`.
    pub fn new(method: Method, dim: usize, options: &Options) -> Result<Self, IntegrateError> {
        Self::with_linear_solver(method, dim, options, DenseLu::new())
    }
}

impl<L: LinearSolver> Solver<L> {
    /// A solver with a caller-supplied linear solver (e.g. a sparse LU).
    ///
    /// # Errors
    /// Invalid method parameters, or a vector `atol` whose length is not `dim`.
    pub fn with_linear_solver(
        method: Method,
        dim: usize,
        options: &Options,
        linear: L,
    ) -> Result<Self, IntegrateError> {
        let opts = options.clone().rebuild()?;
        if let Method::Rk4 { step } = method
            && !(step.is_finite() && step > 0.0)
        {
            return Err(IntegrateError::InvalidOption {
                name: "rk4.step",
                value: format!("{step}"),
                reason: "must be finite and > 0",
            });
        }
        let atol = match &opts.atol {
            Tolerance::Scalar(a) => vec![*a; dim],
            Tolerance::Vector(v) => {
                if v.len() != dim {
                    return Err(IntegrateError::DimensionMismatch {
                        what: "atol",
                        expected: dim,
                        found: v.len(),
                    });
                }
                v.clone()
            }
        };
        let ros = match method {
            Method::Rosenbrock(RosenbrockScheme::Ros34pw2) => Some(RosTableau::ros34pw2()),
            Method::Rosenbrock(RosenbrockScheme::Rodas4) => Some(RosTableau::rodas4()),
            _ => None,
        };
        let n_stages = match method {
            Method::Rk4 { .. } => 4,
            Method::Dopri5 => 6,
            Method::Rosenbrock(_) => MAX_STAGES,
        };
        let is_ros = ros.is_some();
        let sparse_jac = linear.prefers_sparse();
        let v = |len: usize| vec![0.0; len];
        Ok(Self {
            method,
            opts,
            n: dim,
            lin: linear,
            ros,
            atol,
            y: v(dim),
            y_new: v(dim),
            f: v(dim),
            f_new: v(dim),
            tmp: v(dim),
            err: v(dim),
            out: v(dim),
            stages: v(n_stages * dim),
            dense: v(2 * dim),
            jac: Jacobian::zeros(if is_ros && !sparse_jac { dim } else { 0 }),
            ft: v(if is_ros { dim } else { 0 }),
            ypert: v(if is_ros { dim } else { 0 }),
            fpert: v(if is_ros { dim } else { 0 }),
            pattern: None,
            analytic: None,
            autonomous: false,
            need_jac: true,
            jac_fresh: false,
            jac_age: 0,
            lu_shift: f64::NAN,
            stats: Stats::default(),
        })
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// Integrates `system` on `[t0, t_end]` from `y0`; see [`integrate`].
    ///
    /// # Errors
    /// [`IntegrateError`] for invalid set-up; run-time failures are in [`Outcome::status`].
    pub fn run<S, O>(
        &mut self,
        system: &mut S,
        t0: f64,
        t_end: f64,
        y0: &[f64],
        mut observer: O,
    ) -> Result<Outcome<S::Error>, IntegrateError>
    where
        S: OdeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> ControlFlow<()>,
    {
        let n = self.n;
        if system.dim() != n {
            return Err(IntegrateError::DimensionMismatch {
                what: "system",
                expected: n,
                found: system.dim(),
            });
        }
        if y0.len() != n {
            return Err(IntegrateError::DimensionMismatch {
                what: "y0",
                expected: n,
                found: y0.len(),
            });
        }
        if !(t0.is_finite() && t_end.is_finite() && t0 <= t_end) {
            return Err(IntegrateError::InvalidInterval { t0, t_end });
        }
        if let Some((index, &value)) = y0.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IntegrateError::NonFiniteInitialState { index, value });
        }
        self.pattern = None;
        if self.ros.is_some()
            && let Some(p) = system.sparsity()
        {
            if p.dim() != n {
                return Err(IntegrateError::DimensionMismatch {
                    what: "sparsity pattern",
                    expected: n,
                    found: p.dim(),
                });
            }
            let colouring = p.column_colouring();
            self.pattern = Some((p.clone(), colouring));
        }
        // Jacobian storage: sparse on the pattern when the linear solver asks for it (nnz
        // values instead of n²), dense otherwise.
        if self.ros.is_some() {
            match &self.pattern {
                Some((p, _)) if self.lin.prefers_sparse() => {
                    self.jac = Jacobian::sparse(p);
                }
                _ => {
                    if self.jac.is_sparse() || self.jac.dim() != n {
                        self.jac = Jacobian::zeros(n);
                    }
                }
            }
        }
        self.analytic = None;
        self.autonomous = system.is_autonomous();
        self.need_jac = true;
        self.jac_fresh = false;
        self.jac_age = 0;
        self.lu_shift = f64::NAN;
        self.stats = Stats::default();

        let mut grid = Grid::new(t0, t_end, self.opts.dt_rec);
        self.y.copy_from_slice(y0);
        let mut run = Run {
            t: t0,
            last_step: 0.0,
        };
        if let Err(e) = eval(system, &mut self.stats, t0, &self.y, &mut self.f) {
            return Ok(self.finish(Status::RhsFailed(e), &run));
        }
        if !all_finite(&self.f) {
            return Ok(self.finish(Status::NonFinite, &run));
        }
        if grid.has_points() {
            grid.k_next = 1;
        }
        if observer(t0, &self.y).is_break() {
            return Ok(self.finish(Status::Interrupted, &run));
        }
        let status = match self.method {
            Method::Rk4 { step } => self.run_rk4(system, &mut grid, &mut run, step, &mut observer),
            _ => self.run_adaptive(system, &mut grid, &mut run, &mut observer),
        };
        Ok(match status {
            Status::Interrupted => {
                // The observer stopped at a record point: report that point.
                Outcome {
                    status,
                    t: grid.last_delivered,
                    y: self.out.clone(),
                    last_step: run.last_step,
                    stats: self.stats,
                }
            }
            s => self.finish(s, &run),
        })
    }

    fn finish<E>(&self, status: Status<E>, run: &Run) -> Outcome<E> {
        Outcome {
            status,
            t: run.t,
            y: self.y.clone(),
            last_step: run.last_step,
            stats: self.stats,
        }
    }

    fn run_rk4<S, O>(
        &mut self,
        system: &mut S,
        grid: &mut Grid,
        run: &mut Run,
        step: f64,
        observer: &mut O,
    ) -> Status<S::Error>
    where
        S: OdeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> ControlFlow<()>,
    {
        let t0 = run.t;
        let span = grid.t_end - t0;
        let n_steps = if span > 0.0 {
            ((span / step) * (1.0 - 1e-12)).ceil().max(1.0) as u64
        } else {
            0
        };
        for i in 0..n_steps {
            if self.stats.steps >= self.opts.max_steps {
                return Status::MaxStepsExceeded;
            }
            let t = run.t;
            let t_new = if i + 1 == n_steps {
                grid.t_end
            } else {
                t0 + (i + 1) as f64 * step
            };
            let h = t_new - t;
            self.stats.steps += 1;
            match self.rk4_step(system, t, h) {
                Ok(()) => {}
                Err(StepFail::Rhs(e)) => return Status::RhsFailed(e),
                Err(_) => return Status::NonFinite,
            }
            if !all_finite(&self.y_new) || !all_finite(&self.f_new) {
                return Status::NonFinite;
            }
            self.stats.accepted += 1;
            if self.deliver(grid, t, h, t_new, DenseKind::Hermite, observer) {
                run.t = t;
                return Status::Interrupted;
            }
            std::mem::swap(&mut self.y, &mut self.y_new);
            std::mem::swap(&mut self.f, &mut self.f_new);
            run.t = t_new;
            run.last_step = h;
        }
        Status::Completed
    }

    fn run_adaptive<S, O>(
        &mut self,
        system: &mut S,
        grid: &mut Grid,
        run: &mut Run,
        observer: &mut O,
    ) -> Status<S::Error>
    where
        S: OdeSystem + ?Sized,
        O: FnMut(f64, &[f64]) -> ControlFlow<()>,
    {
        let t_end = grid.t_end;
        let (q, fac_max, dense_kind) = match &self.ros {
            None => (5.0, 10.0, DenseKind::Dopri),
            Some(tab) => (
                tab.q,
                6.0,
                match tab.dense {
                    RosDense::Hermite => DenseKind::Hermite,
                    RosDense::Rodas { .. } => DenseKind::Rodas,
                },
            ),
        };
        let max_age = match &self.ros {
            Some(tab) => self.opts.jacobian_max_age.unwrap_or(tab.default_max_age),
            None => 0,
        };
        // Gustafsson PI controller exponents (Hairer–Nørsett–Wanner I, §IV.2).
        let k_i = 0.7 / q;
        let k_p = 0.4 / q;
        let mut err_old: f64 = 1e-4;
        let mut last_rejected = false;
        let mut fail_streak = 0u32;
        let mut h = match self.opts.h0 {
            Some(h0) => h0,
            None => match self.initial_step(system, run.t, t_end, q) {
                Ok(h) => h,
                Err(e) => return Status::RhsFailed(e),
            },
        };
        loop {
            let t = run.t;
            if t >= t_end {
                return Status::Completed;
            }
            if self.stats.steps >= self.opts.max_steps {
                return Status::MaxStepsExceeded;
            }
            h = h.min(self.opts.h_max);
            let remaining = t_end - t;
            let last = 1.01 * h >= remaining;
            if last {
                h = remaining;
            }
            if h <= 16.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE / f64::EPSILON) {
                return Status::StepSizeUnderflow { h };
            }
            self.stats.steps += 1;
            let result = match self.ros.is_some() {
                false => self.dopri5_step(system, t, h),
                true => self.ros_step(system, t, h),
            };
            let err = match result {
                Ok(err) => err,
                Err(StepFail::Rhs(e)) => return Status::RhsFailed(e),
                Err(fail) => {
                    self.stats.rejected += 1;
                    fail_streak += 1;
                    if !self.jac_fresh {
                        self.need_jac = true;
                    }
                    if fail_streak >= MAX_FAILURE_STREAK {
                        return match fail {
                            StepFail::Singular => Status::SingularMatrix,
                            _ => Status::NonFinite,
                        };
                    }
                    h *= match fail {
                        StepFail::Singular => 0.25,
                        _ => 0.1,
                    };
                    last_rejected = true;
                    continue;
                }
            };
            if err <= 1.0 {
                if self.ros.is_some() {
                    // f(t+h, y₁): first stage of the next step and Hermite data.
                    if let Err(e) =
                        eval(system, &mut self.stats, t + h, &self.y_new, &mut self.f_new)
                    {
                        return Status::RhsFailed(e);
                    }
                    if !all_finite(&self.f_new) {
                        self.stats.rejected += 1;
                        fail_streak += 1;
                        if fail_streak >= MAX_FAILURE_STREAK {
                            return Status::NonFinite;
                        }
                        h *= 0.1;
                        last_rejected = true;
                        continue;
                    }
                }
                self.stats.accepted += 1;
                let t_new = if last { t_end } else { t + h };
                if self.deliver(grid, t, h, t_new, dense_kind, observer) {
                    run.t = t;
                    return Status::Interrupted;
                }
                std::mem::swap(&mut self.y, &mut self.y_new);
                std::mem::swap(&mut self.f, &mut self.f_new);
                run.t = t_new;
                run.last_step = h;
                fail_streak = 0;
                // PI step-size proposal.
                let e = err.max(1e-10);
                let mut fac = SAFETY * e.powf(-k_i) * err_old.powf(k_p);
                fac = fac.clamp(FAC_MIN, fac_max);
                if last_rejected {
                    fac = fac.min(1.0);
                }
                err_old = err.max(1e-4);
                last_rejected = false;
                if self.ros.is_some() {
                    self.jac_fresh = false;
                    self.jac_age += 1;
                    if self.jac_age >= max_age {
                        self.need_jac = true;
                    }
                    // Keep h (and the LU) for small increases.
                    if !self.need_jac && (1.0..=1.2).contains(&fac) {
                        fac = 1.0;
                    }
                }
                h *= fac;
            } else {
                self.stats.rejected += 1;
                let fac = (SAFETY * err.powf(-1.0 / q)).clamp(FAC_MIN, 1.0);
                h *= fac;
                last_rejected = true;
                if self.ros.is_some() && !self.jac_fresh {
                    self.need_jac = true;
                }
            }
        }
    }

    /// Hairer's starting step (Hairer–Nørsett–Wanner I, §II.4), one extra evaluation.
    fn initial_step<S>(
        &mut self,
        system: &mut S,
        t: f64,
        t_end: f64,
        q: f64,
    ) -> Result<f64, S::Error>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n as f64;
        let mut d0 = 0.0;
        let mut d1 = 0.0;
        for i in 0..self.n {
            let sc = self.atol[i] + self.opts.rtol * self.y[i].abs();
            d0 += (self.y[i] / sc).powi(2);
            d1 += (self.f[i] / sc).powi(2);
        }
        let (d0, d1) = ((d0 / n).sqrt(), (d1 / n).sqrt());
        let span = t_end - t;
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(self.opts.h_max).min(span);
        for i in 0..self.n {
            self.tmp[i] = self.y[i] + h0 * self.f[i];
        }
        eval(system, &mut self.stats, t + h0, &self.tmp, &mut self.f_new)?;
        let mut d2 = 0.0;
        for i in 0..self.n {
            let sc = self.atol[i] + self.opts.rtol * self.y[i].abs();
            d2 += ((self.f_new[i] - self.f[i]) / sc).powi(2);
        }
        let d2 = (d2 / n).sqrt() / h0;
        let dm = d1.max(d2);
        let h1 = if !dm.is_finite() {
            h0 * 1e-3
        } else if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(1.0 / q)
        };
        Ok((100.0 * h0)
            .min(h1)
            .min(self.opts.h_max)
            .min(span)
            .max(1e-300))
    }

    /// Weighted RMS norm of `self.err`; NaN if `y_new` or the error is not finite.
    fn error_norm(&self) -> f64 {
        let mut acc = 0.0;
        let mut finite = true;
        for i in 0..self.n {
            let yn = self.y_new[i];
            finite &= yn.is_finite();
            let sc = self.atol[i] + self.opts.rtol * self.y[i].abs().max(yn.abs());
            let r = self.err[i] / sc;
            acc += r * r;
        }
        if !finite {
            return f64::NAN;
        }
        if self.n == 0 {
            return 0.0;
        }
        (acc / self.n as f64).sqrt()
    }

    fn rk4_step<S>(&mut self, system: &mut S, t: f64, h: f64) -> Result<(), StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        let (k1, rest) = self.stages.split_at_mut(n);
        let (k2, rest) = rest.split_at_mut(n);
        let (k3, k4) = rest.split_at_mut(n);
        let k4 = &mut k4[..n];
        let y = &self.y;
        let st = &mut self.stats;
        k1.copy_from_slice(&self.f);
        for i in 0..n {
            self.tmp[i] = y[i] + 0.5 * h * k1[i];
        }
        eval(system, st, t + 0.5 * h, &self.tmp, k2).map_err(StepFail::Rhs)?;
        for i in 0..n {
            self.tmp[i] = y[i] + 0.5 * h * k2[i];
        }
        eval(system, st, t + 0.5 * h, &self.tmp, k3).map_err(StepFail::Rhs)?;
        for i in 0..n {
            self.tmp[i] = y[i] + h * k3[i];
        }
        eval(system, st, t + h, &self.tmp, k4).map_err(StepFail::Rhs)?;
        let h6 = h / 6.0;
        for i in 0..n {
            self.y_new[i] = y[i] + h6 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        eval(system, st, t + h, &self.y_new, &mut self.f_new).map_err(StepFail::Rhs)?;
        Ok(())
    }

    /// One Dormand–Prince attempt; returns the error norm. Stage 7 (FSAL) goes to `f_new`.
    fn dopri5_step<S>(&mut self, system: &mut S, t: f64, h: f64) -> Result<f64, StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        self.stages[..n].copy_from_slice(&self.f);
        for s in 1..7 {
            let (done, rest) = self.stages.split_at_mut(s * n);
            combine(&mut self.tmp, &self.y, h, &DP_A[s][..s], done, n);
            let target = if s < 6 {
                &mut rest[..n]
            } else {
                // Stage 7 argument is the 5th-order solution.
                self.y_new.copy_from_slice(&self.tmp);
                &mut self.f_new[..]
            };
            let arg = if s < 6 { &self.tmp } else { &self.y_new };
            eval(system, &mut self.stats, t + DP_C[s] * h, arg, target).map_err(StepFail::Rhs)?;
        }
        // err = h Σ eᵢ kᵢ (k₇ = f_new).
        for i in 0..n {
            self.err[i] = h * DP_E[6] * self.f_new[i];
        }
        for s in 0..6 {
            let e = h * DP_E[s];
            if e != 0.0 {
                for (x, k) in self.err.iter_mut().zip(&self.stages[s * n..(s + 1) * n]) {
                    *x += e * k;
                }
            }
        }
        let err = self.error_norm();
        if err.is_finite() {
            Ok(err)
        } else {
            Err(StepFail::NonFinite)
        }
    }

    /// Evaluates the Jacobian (analytic or finite differences) and `∂f/∂t` at `(t, y)`.
    fn evaluate_jacobian<S>(&mut self, system: &mut S, t: f64) -> Result<(), StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        self.stats.jacobian_evals += 1;
        let mut done = false;
        if self.analytic != Some(false) {
            self.jac.fill_zero();
            match system.jacobian(t, &self.y, &mut self.jac) {
                // An analytic Jacobian that writes outside the declared sparsity pattern
                // cannot be stored sparse: finite differences on the pattern take over.
                Some(Ok(())) if self.jac.outside_pattern() => self.analytic = Some(false),
                Some(Ok(())) => {
                    self.analytic = Some(true);
                    done = true;
                }
                Some(Err(e)) => return Err(StepFail::Rhs(e)),
                None => self.analytic = Some(false),
            }
        }
        let before = self.stats.rhs_evals;
        if !done {
            match &self.pattern {
                Some((pattern, colouring)) => fd_jacobian_coloured(
                    system,
                    &mut self.stats,
                    t,
                    &self.y,
                    &self.f,
                    &mut self.ypert,
                    &mut self.fpert,
                    &mut self.jac,
                    pattern,
                    colouring,
                )
                .map_err(StepFail::Rhs)?,
                None => fd_jacobian_dense(
                    system,
                    &mut self.stats,
                    t,
                    &self.y,
                    &self.f,
                    &mut self.ypert,
                    &mut self.fpert,
                    &mut self.jac,
                )
                .map_err(StepFail::Rhs)?,
            }
        }
        if !self.autonomous {
            let dt = (f64::EPSILON * t.abs().max(1e-5)).sqrt();
            let t_pert = t + dt;
            let dt = t_pert - t;
            eval(system, &mut self.stats, t_pert, &self.y, &mut self.ft).map_err(StepFail::Rhs)?;
            for (d, f0) in self.ft.iter_mut().zip(&self.f) {
                *d = (*d - f0) / dt;
            }
        }
        self.stats.jacobian_rhs_evals += self.stats.rhs_evals - before;
        self.need_jac = false;
        self.jac_fresh = true;
        self.jac_age = 0;
        self.lu_shift = f64::NAN;
        if !self.jac.is_finite() || !all_finite(&self.ft) {
            return Err(StepFail::NonFinite);
        }
        Ok(())
    }

    /// One Rosenbrock attempt in transformed form; returns the error norm.
    fn ros_step<S>(&mut self, system: &mut S, t: f64, h: f64) -> Result<f64, StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        if self.need_jac {
            self.evaluate_jacobian(system, t)?;
        }
        let Some(tab) = self.ros.as_ref() else {
            return Err(StepFail::NonFinite);
        };
        let shift = 1.0 / (h * tab.gamma);
        if shift != self.lu_shift {
            self.stats.lu_factorizations += 1;
            self.lu_shift = f64::NAN;
            self.lin
                .factor(&self.jac, shift)
                .map_err(|_| StepFail::Singular)?;
            self.lu_shift = shift;
        }
        for s in 0..tab.s {
            let (done, rest) = self.stages.split_at_mut(s * n);
            let u = &mut rest[..n];
            if s == 0 {
                u.copy_from_slice(&self.f);
            } else {
                combine(&mut self.tmp, &self.y, 1.0, &tab.a[s][..s], done, n);
                eval(system, &mut self.stats, t + tab.alpha[s] * h, &self.tmp, u)
                    .map_err(StepFail::Rhs)?;
                for j in 0..s {
                    let c = tab.c[s][j] / h;
                    if c != 0.0 {
                        for (x, uj) in u.iter_mut().zip(&done[j * n..(j + 1) * n]) {
                            *x += c * uj;
                        }
                    }
                }
            }
            if !self.autonomous && tab.gamma_i[s] != 0.0 {
                let g = tab.gamma_i[s] * h;
                for (x, d) in u.iter_mut().zip(&self.ft) {
                    *x += g * d;
                }
            }
            self.lin.solve_in_place(u);
            self.stats.linear_solves += 1;
        }
        let s = tab.s;
        combine(&mut self.y_new, &self.y, 1.0, &tab.m[..s], &self.stages, n);
        self.err.fill(0.0);
        for j in 0..s {
            let e = tab.e[j];
            if e != 0.0 {
                for (x, u) in self.err.iter_mut().zip(&self.stages[j * n..(j + 1) * n]) {
                    *x += e * u;
                }
            }
        }
        let err = self.error_norm();
        if err.is_finite() {
            Ok(err)
        } else {
            Err(StepFail::NonFinite)
        }
    }

    /// Delivers the record points in `(t, t_new]` (or the step end when there is no grid).
    /// Returns `true` when the observer asked to stop.
    fn deliver<O>(
        &mut self,
        grid: &mut Grid,
        t: f64,
        h: f64,
        t_new: f64,
        kind: DenseKind,
        observer: &mut O,
    ) -> bool
    where
        O: FnMut(f64, &[f64]) -> ControlFlow<()>,
    {
        if grid.dt.is_none() {
            self.out.copy_from_slice(&self.y_new);
            grid.last_delivered = t_new;
            return observer(t_new, &self.out).is_break();
        }
        let snap = 1e-9 * h;
        let mut prepared = false;
        while grid.k_next <= grid.k_last {
            let tk = grid.time(grid.k_next);
            if tk > t_new + snap {
                break;
            }
            if t_new - tk <= snap {
                self.out.copy_from_slice(&self.y_new);
            } else {
                if !prepared {
                    self.prepare_dense(kind, h);
                    prepared = true;
                }
                let theta = ((tk - t) / h).clamp(0.0, 1.0);
                self.dense_eval(kind, theta, h);
            }
            grid.k_next += 1;
            grid.last_delivered = tk;
            if observer(tk, &self.out).is_break() {
                return true;
            }
        }
        false
    }

    fn prepare_dense(&mut self, kind: DenseKind, h: f64) {
        let n = self.n;
        match kind {
            DenseKind::Hermite => {}
            DenseKind::Dopri => {
                // d5 = h Σ dᵢ kᵢ (k₇ = f_new) in dense[..n].
                for i in 0..n {
                    self.dense[i] = h * DP_D[6] * self.f_new[i];
                }
                for s in 0..6 {
                    let d = h * DP_D[s];
                    if d != 0.0 {
                        for (x, k) in self.dense[..n].iter_mut().zip(&self.stages[s * n..]) {
                            *x += d * k;
                        }
                    }
                }
            }
            DenseKind::Rodas => {
                let Some(RosTableau {
                    dense: RosDense::Rodas { d2, d3 },
                    ..
                }) = &self.ros
                else {
                    return;
                };
                let (a, b) = self.dense.split_at_mut(n);
                a.fill(0.0);
                b.fill(0.0);
                for j in 0..5 {
                    let u = &self.stages[j * n..(j + 1) * n];
                    for i in 0..n {
                        a[i] += d2[j] * u[i];
                        b[i] += d3[j] * u[i];
                    }
                }
            }
        }
    }

    /// Writes the dense-output value at `θ ∈ [0, 1]` into `self.out`.
    fn dense_eval(&mut self, kind: DenseKind, theta: f64, h: f64) {
        let n = self.n;
        let th1 = 1.0 - theta;
        let (y0, y1) = (&self.y, &self.y_new);
        match kind {
            DenseKind::Hermite => {
                let (f0, f1) = (&self.f, &self.f_new);
                for i in 0..n {
                    let dy = y1[i] - y0[i];
                    self.out[i] = th1 * y0[i]
                        + theta * y1[i]
                        + theta
                            * (theta - 1.0)
                            * ((1.0 - 2.0 * theta) * dy
                                + (theta - 1.0) * h * f0[i]
                                + theta * h * f1[i]);
                }
            }
            DenseKind::Dopri => {
                let (k1, k7) = (&self.f, &self.f_new);
                for i in 0..n {
                    let r2 = y1[i] - y0[i];
                    let r3 = h * k1[i] - r2;
                    let r4 = r2 - h * k7[i] - r3;
                    let r5 = self.dense[i];
                    self.out[i] = y0[i] + theta * (r2 + th1 * (r3 + theta * (r4 + th1 * r5)));
                }
            }
            DenseKind::Rodas => {
                let (c2, c3) = self.dense.split_at(n);
                for i in 0..n {
                    self.out[i] = th1 * y0[i] + theta * (y1[i] + th1 * (c2[i] + theta * c3[i]));
                }
            }
        }
    }
}

impl Options {
    /// Re-validates (options are always built validated; this guards struct updates).
    fn rebuild(self) -> Result<Options, IntegrateError> {
        OptionsBuilder { o: self }.build()
    }
}

#[derive(Clone, Copy, Debug)]
enum DenseKind {
    Hermite,
    Dopri,
    Rodas,
}

struct Run {
    t: f64,
    last_step: f64,
}

/// The record grid `t₀ + k·Δt`, `k = 0..=k_last`.
struct Grid {
    t0: f64,
    t_end: f64,
    dt: Option<f64>,
    k_next: u64,
    k_last: u64,
    last_delivered: f64,
}

impl Grid {
    fn new(t0: f64, t_end: f64, dt: Option<f64>) -> Self {
        let k_last = match dt {
            Some(dt) => ((t_end - t0) / dt * (1.0 + 1e-12) + 1e-9).floor() as u64,
            None => 0,
        };
        Self {
            t0,
            t_end,
            dt,
            k_next: 0,
            k_last,
            last_delivered: t0,
        }
    }

    fn has_points(&self) -> bool {
        self.dt.is_some()
    }

    fn time(&self, k: u64) -> f64 {
        let dt = self.dt.unwrap_or(0.0);
        (self.t0 + k as f64 * dt).min(self.t_end)
    }
}

#[inline]
fn all_finite(v: &[f64]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// Counts and performs one right-hand-side evaluation.
#[inline]
fn eval<S: OdeSystem + ?Sized>(
    system: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    dy: &mut [f64],
) -> Result<(), S::Error> {
    stats.rhs_evals += 1;
    system.rhs(t, y, dy)
}

/// `out = base + scale · Σⱼ coef[j] · stages[j·n .. (j+1)·n]`.
#[inline]
fn combine(out: &mut [f64], base: &[f64], scale: f64, coef: &[f64], stages: &[f64], n: usize) {
    out.copy_from_slice(base);
    for (j, &c) in coef.iter().enumerate() {
        if c != 0.0 {
            let c = scale * c;
            for (o, k) in out.iter_mut().zip(&stages[j * n..(j + 1) * n]) {
                *o += c * k;
            }
        }
    }
}

/// Perturbation for column `j` (Hairer's `rodas.f`): `δ = sqrt(ε · max(10⁻⁵, |yⱼ|))`.
#[inline]
fn fd_delta(yj: f64) -> f64 {
    (f64::EPSILON * yj.abs().max(1e-5)).sqrt()
}

/// Dense forward-difference Jacobian: `n` evaluations.
fn fd_jacobian_dense<S: OdeSystem + ?Sized>(
    system: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    f0: &[f64],
    ypert: &mut [f64],
    fpert: &mut [f64],
    jac: &mut Jacobian,
) -> Result<(), S::Error> {
    ypert.copy_from_slice(y);
    for j in 0..y.len() {
        let yj = y[j];
        ypert[j] = yj + fd_delta(yj);
        let d = ypert[j] - yj;
        if let Some(col) = jac.column_mut(j) {
            eval(system, stats, t, ypert, col)?;
            for (c, f) in col.iter_mut().zip(f0) {
                *c = (*c - f) / d;
            }
        } else {
            // Sparse storage without a pattern to colour by: difference column by column.
            eval(system, stats, t, ypert, fpert)?;
            for i in 0..f0.len() {
                jac.set(i, j, (fpert[i] - f0[i]) / d);
            }
        }
        ypert[j] = yj;
    }
    Ok(())
}

/// Curtis–Powell–Reid forward-difference Jacobian: one evaluation per colour.
fn fd_jacobian_coloured<S: OdeSystem + ?Sized>(
    system: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    f0: &[f64],
    ypert: &mut [f64],
    fpert: &mut [f64],
    jac: &mut Jacobian,
    pattern: &SparsityPattern,
    colouring: &ColumnColouring,
) -> Result<(), S::Error> {
    jac.fill_zero();
    ypert.copy_from_slice(y);
    for c in 0..colouring.n_colours() {
        let group = colouring.group(c);
        for &j in group {
            ypert[j] = y[j] + fd_delta(y[j]);
        }
        eval(system, stats, t, ypert, fpert)?;
        for &j in group {
            let d = ypert[j] - y[j];
            let rows = pattern.column(j);
            match jac.sparse_column_mut(j) {
                // Sparse storage built on this pattern (the solver builds it from the same
                // pattern): write the column's values in order.
                Some(vals) if vals.len() == rows.len() => {
                    for (v, &i) in vals.iter_mut().zip(rows) {
                        *v = (fpert[i] - f0[i]) / d;
                    }
                }
                _ => {
                    for &i in rows {
                        jac.set(i, j, (fpert[i] - f0[i]) / d);
                    }
                }
            }
            ypert[j] = y[j];
        }
    }
    Ok(())
}

/// Finite-difference Jacobian `∂f/∂y` at `(t, y)`, computed exactly as the Rosenbrock methods
/// do: Curtis–Powell–Reid coloured when `pattern` is given, dense otherwise. Returns the
/// Jacobian and the number of right-hand-side evaluations spent on the differences (one more
/// evaluates `f(t, y)` itself). Allocates; meant for checks and diagnostics, not hot loops.
///
/// # Errors
/// [`FdError::Dimension`] when `y` or `pattern` does not match `system.dim()`;
/// [`FdError::Rhs`] when the system fails.
pub fn finite_difference_jacobian<S: OdeSystem + ?Sized>(
    system: &mut S,
    t: f64,
    y: &[f64],
    pattern: Option<&SparsityPattern>,
) -> Result<(Jacobian, u64), FdError<S::Error>> {
    let n = system.dim();
    if y.len() != n || pattern.is_some_and(|p| p.dim() != n) {
        return Err(FdError::Dimension(IntegrateError::DimensionMismatch {
            what: if y.len() != n {
                "y"
            } else {
                "sparsity pattern"
            },
            expected: n,
            found: if y.len() != n {
                y.len()
            } else {
                pattern.map_or(0, |p| p.dim())
            },
        }));
    }
    let mut stats = Stats::default();
    let mut f0 = vec![0.0; n];
    let mut ypert = vec![0.0; n];
    let mut fpert = vec![0.0; n];
    let mut jac = Jacobian::zeros(n);
    system.rhs(t, y, &mut f0).map_err(FdError::Rhs)?;
    match pattern {
        Some(p) => {
            let colouring = p.column_colouring();
            fd_jacobian_coloured(
                system, &mut stats, t, y, &f0, &mut ypert, &mut fpert, &mut jac, p, &colouring,
            )
        }
        None => fd_jacobian_dense(
            system, &mut stats, t, y, &f0, &mut ypert, &mut fpert, &mut jac,
        ),
    }
    .map_err(FdError::Rhs)?;
    Ok((jac, stats.rhs_evals))
}

/// Failure of [`finite_difference_jacobian`].
#[derive(Clone, Debug, PartialEq)]
pub enum FdError<E> {
    /// Wrong length of `y` or of the pattern.
    Dimension(IntegrateError),
    /// The system failed.
    Rhs(E),
}
