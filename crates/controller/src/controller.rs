//! The standard and the attack-compensating CPL controllers.

use crate::ControllerError;
use nalgebra::DMatrix;

pub use paboc_numeric::exp_times;
use paboc_numeric::norm2 as norm;

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), ControllerError> {
    if expected == got {
        Ok(())
    } else {
        Err(ControllerError::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), ControllerError> {
    match paboc_numeric::first_non_finite(v) {
        Some((index, value)) => Err(ControllerError::NonFinite { what, index, value }),
        None => Ok(()),
    }
}

fn check_matrix(
    name: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), ControllerError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(ControllerError::Shape {
            name,
            expected_rows: rows,
            expected_cols: cols,
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    for c in 0..cols {
        for r in 0..rows {
            let value = m[(r, c)];
            if !value.is_finite() {
                return Err(ControllerError::NonFiniteMatrix {
                    name,
                    row: r,
                    col: c,
                    value,
                });
            }
        }
    }
    Ok(())
}

/// out = A·a + B·b (A: m×n, B: m×l), allocation-free.
fn mat_vec2(a: &DMatrix<f64>, x: &[f64], b: &DMatrix<f64>, z: &[f64], out: &mut [f64]) {
    for (r, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for (c, &v) in x.iter().enumerate() {
            acc += a[(r, c)] * v;
        }
        for (c, &v) in z.iter().enumerate() {
            acc += b[(r, c)] * v;
        }
        *o = acc;
    }
}

/// The compensator's smoothing term β(t) = max(exp(−c·t²), β_min) (β_min = 0:
/// the paper's literal law, which tends to a sign function as t grows).
///
/// # Example
/// ```
/// use paboc_controller::boundary_layer;
///
/// assert_eq!(boundary_layer(0.1, 0.0, 0.0), 1.0);
/// assert!((boundary_layer(0.1, 0.0, 10.0) - (-10f64).exp()).abs() < 1e-18);
/// // The paper's β(20 s) ≈ 4e-18; a floor β_min keeps a boundary layer.
/// assert!(boundary_layer(0.1, 0.0, 20.0) < 5e-18);
/// assert_eq!(boundary_layer(0.1, 1e-3, 20.0), 1e-3);
/// ```
#[must_use]
#[inline]
pub fn boundary_layer(c: f64, beta_min: f64, t: f64) -> f64 {
    (-c * t * t).exp().max(beta_min)
}

/// The adaptive compensator's law on its error signal v (BᵢᵀPᵢεᵢ for the
/// paper's followers, the local error wᵢ for the DC microgrid):
/// γ̂ = exp(ρ̂)·v/(‖v‖ + β), written over `v`; returns ‖v‖ (so that
/// ρ̂̇ = α‖v‖). Each component is exp(ρ̂)·r_k with |r_k| ≤ 1, formed by
/// [`exp_times`], finite whenever the true value is; v = 0 gives γ̂ = 0 even
/// when β has underflowed to 0.
///
/// # Errors
/// [`ControllerError::Overflow`] when a component is not representable.
///
/// # Example
/// ```
/// use paboc_controller::compensate;
/// let mut v = [3.0, 4.0];
/// let norm = compensate(&mut v, 0.0, 0.0)?; // β = 0, ρ̂ = 0: the unit vector
/// assert_eq!((norm, v), (5.0, [0.6, 0.8]));
/// # Ok::<(), paboc_controller::ControllerError>(())
/// ```
pub fn compensate(v: &mut [f64], beta: f64, rho_hat: f64) -> Result<f64, ControllerError> {
    let nv = norm(v);
    let denom = nv + beta;
    for (k, g) in v.iter_mut().enumerate() {
        let ratio = if *g == 0.0 { 0.0 } else { *g / denom };
        *g = exp_times(rho_hat, ratio).ok_or(ControllerError::Overflow {
            rho_hat,
            component: k,
            ratio,
        })?;
    }
    Ok(nv)
}

/// The capability shared by the two controllers: follower i's control law
/// uᵢ(t, xᵢ, ζᵢ, ρ̂ᵢ) and the rate of its adaptive state ρ̂ᵢ.
pub trait FollowerController {
    /// Plant state dimension nᵢ.
    /// See the examples on [`StandardController::new`] and [`ResilientController::builder`].
    fn state_dim(&self) -> usize;
    /// Plant input dimension mᵢ.
    /// See the examples on [`StandardController::new`] and [`ResilientController::builder`].
    fn input_dim(&self) -> usize;
    /// Observer (exosystem) dimension l.
    /// See the examples on [`StandardController::new`] and [`ResilientController::builder`].
    fn observer_dim(&self) -> usize;

    /// Writes uᵢ into `u_out` (length mᵢ) and returns ρ̂̇ᵢ (0 for a controller
    /// without adaptation). Allocation-free; needs no scratch.
    /// See the examples on [`StandardController::new`] and [`ResilientController::builder`].
    ///
    /// # Errors
    /// [`ControllerError::DimensionMismatch`], [`ControllerError::NonFinite`]
    /// on non-finite inputs or results, [`ControllerError::Overflow`] when the
    /// compensation is not representable.
    fn control(
        &self,
        t: f64,
        x: &[f64],
        zeta: &[f64],
        rho_hat: f64,
        u_out: &mut [f64],
    ) -> Result<f64, ControllerError>;

    /// The attack compensation γ̂ᵢ this controller subtracts from its
    /// nominal input at (t, xᵢ, ζᵢ, ρ̂ᵢ), into `gamma_hat_out` (length mᵢ);
    /// for recording. The default (a controller without compensator, e.g.
    /// [`StandardController`]) writes zeros.
    ///
    /// # Errors
    /// Those of [`FollowerController::control`].
    fn compensation_estimate(
        &self,
        t: f64,
        x: &[f64],
        zeta: &[f64],
        rho_hat: f64,
        gamma_hat_out: &mut [f64],
    ) -> Result<(), ControllerError> {
        let _ = (t, x, zeta, rho_hat);
        gamma_hat_out.fill(0.0);
        Ok(())
    }

    /// One sampled-data step for a discrete-time loop: computes the input
    /// uᵢ(t_k) to be held by the actuator over [t_k, t_k + dt] (zero-order
    /// hold) and advances ρ̂ᵢ by forward Euler, ρ̂ᵢ ← ρ̂ᵢ + dt·ρ̂̇ᵢ(t_k). Since
    /// ρ̂̇ᵢ ≥ 0 depends only on the sampled xᵢ, ζᵢ, this is the exact update
    /// for signals held over the sample; against the continuous law with
    /// continuously measured signals its error is O(dt) per unit time.
    /// See the example on [`ResilientController::builder`] and the crate-level example.
    ///
    /// # Errors
    /// [`ControllerError::InvalidParameter`] if `dt` is not ≥ 0 and finite, and
    /// those of [`FollowerController::control`]; `rho_hat` is left unchanged
    /// on error.
    fn step(
        &self,
        t: f64,
        dt: f64,
        x: &[f64],
        zeta: &[f64],
        rho_hat: &mut f64,
        u_out: &mut [f64],
    ) -> Result<(), ControllerError> {
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(ControllerError::InvalidParameter {
                name: "dt",
                value: dt,
                requirement: ">= 0 and finite",
            });
        }
        let rate = self.control(t, x, zeta, *rho_hat, u_out)?;
        let next = *rho_hat + dt * rate;
        if !next.is_finite() {
            return Err(ControllerError::NonFinite {
                what: "rho_hat after step",
                index: 0,
                value: next,
            });
        }
        *rho_hat = next;
        Ok(())
    }
}

/// The standard controller uᵢ = Kᵢxᵢ + Hᵢζᵢ (the paper's comparison
/// protocol).
#[derive(Debug, Clone, PartialEq)]
pub struct StandardController {
    k: DMatrix<f64>,
    h: DMatrix<f64>,
}

impl StandardController {
    /// Validates and builds uᵢ = Kx + Hζ; K is m×n, H is m×l.
    ///
    /// # Errors
    /// [`ControllerError::Empty`], [`ControllerError::Shape`] (H's rows must
    /// equal K's), [`ControllerError::NonFiniteMatrix`].
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_controller::{FollowerController, StandardController};
    ///
    /// let k = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]);
    /// let h = DMatrix::from_row_slice(2, 1, &[1.0, 2.0]);
    /// let ctl = StandardController::new(k.clone(), h.clone())?;
    /// assert_eq!((ctl.k(), ctl.h()), (&k, &h));
    /// assert_eq!((ctl.state_dim(), ctl.input_dim(), ctl.observer_dim()), (2, 2, 1));
    /// // u = Kx + Hζ; no adaptive state, so ρ̂̇ = 0.
    /// let mut u = [0.0; 2];
    /// assert_eq!(ctl.control(0.0, &[1.0, 1.0], &[0.5], 0.0, &mut u)?, 0.0);
    /// assert_eq!(u, [-0.5, -1.0]);
    /// let mut rho_hat = 0.0;
    /// ctl.step(0.0, 1e-3, &[1.0, 1.0], &[0.5], &mut rho_hat, &mut u)?;
    /// assert_eq!((rho_hat, u), (0.0, [-0.5, -1.0]));
    /// // Shapes are checked: H needs as many rows as K.
    /// assert!(StandardController::new(k, DMatrix::zeros(3, 1)).is_err());
    /// assert!(ctl.control(0.0, &[1.0], &[0.5], 0.0, &mut u).is_err());
    /// # Ok::<(), paboc_controller::ControllerError>(())
    /// ```
    pub fn new(k: DMatrix<f64>, h: DMatrix<f64>) -> Result<Self, ControllerError> {
        for (name, m) in [("K", &k), ("H", &h)] {
            if m.nrows() == 0 || m.ncols() == 0 {
                return Err(ControllerError::Empty {
                    name,
                    rows: m.nrows(),
                    cols: m.ncols(),
                });
            }
        }
        check_matrix("K", &k, k.nrows(), k.ncols())?;
        check_matrix("H", &h, k.nrows(), h.ncols())?;
        Ok(Self { k, h })
    }

    /// K. See the example on [`StandardController::new`].
    #[must_use]
    pub fn k(&self) -> &DMatrix<f64> {
        &self.k
    }
    /// H. See the example on [`StandardController::new`].
    #[must_use]
    pub fn h(&self) -> &DMatrix<f64> {
        &self.h
    }
}

impl FollowerController for StandardController {
    fn state_dim(&self) -> usize {
        self.k.ncols()
    }
    fn input_dim(&self) -> usize {
        self.k.nrows()
    }
    fn observer_dim(&self) -> usize {
        self.h.ncols()
    }

    fn control(
        &self,
        _t: f64,
        x: &[f64],
        zeta: &[f64],
        _rho_hat: f64,
        u_out: &mut [f64],
    ) -> Result<f64, ControllerError> {
        check_len("x", self.state_dim(), x.len())?;
        check_len("zeta", self.observer_dim(), zeta.len())?;
        check_len("u_out", self.input_dim(), u_out.len())?;
        check_finite("x", x)?;
        check_finite("zeta", zeta)?;
        mat_vec2(&self.k, x, &self.h, zeta, u_out);
        check_finite("u", u_out)?;
        Ok(0.0)
    }
}

/// The resilient CPL controller with the adaptive attack compensator (the
/// paper's Section III):
///
/// ```text
/// uᵢ   = Kᵢxᵢ + Hᵢζᵢ − γ̂ᵢ,           εᵢ = xᵢ − Πᵢζᵢ,
/// γ̂ᵢ   = BᵢᵀPᵢεᵢ / (‖εᵢᵀPᵢBᵢ‖ + β(t)) · exp(ρ̂ᵢ),
/// β(t) = max(exp(−cᵢt²), β_min),      ρ̂̇ᵢ = αᵢ‖εᵢᵀPᵢBᵢ‖.
/// ```
///
/// β_min = 0 (default) is the paper's literal law, which tends to a sign
/// function of BᵀPε as t grows (exp(−0.1t²) ≈ 4e-18 at t = 20 s) and
/// chatters in sampled implementations; β_min > 0 is a boundary layer.
/// When BᵀPε = 0 and β(t) underflows to 0 the ratio 0/0 is defined as 0.
#[derive(Debug, Clone, PartialEq)]
pub struct ResilientController {
    k: DMatrix<f64>,
    h: DMatrix<f64>,
    pi: DMatrix<f64>,
    p: DMatrix<f64>,
    b: DMatrix<f64>,
    /// BᵀP (m×n).
    btp: DMatrix<f64>,
    /// BᵀPΠ (m×l), so that BᵀPε = BᵀP x − BᵀPΠ ζ without scratch.
    btp_pi: DMatrix<f64>,
    alpha: f64,
    c: f64,
    beta_min: f64,
}

/// Builder for [`ResilientController`]; defaults α = 1, c = 0.1 (the case
/// study's tuning, `scenarios/paper.md`) and β_min = 0 (the paper's law).
#[derive(Debug, Clone)]
pub struct ResilientControllerBuilder {
    k: DMatrix<f64>,
    h: DMatrix<f64>,
    pi: DMatrix<f64>,
    p: DMatrix<f64>,
    b: DMatrix<f64>,
    alpha: f64,
    c: f64,
    beta_min: f64,
}

impl ResilientControllerBuilder {
    /// Sets the adaptation gain αᵢ (> 0).
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }
    /// Sets the smoothing rate cᵢ of β(t) = exp(−cᵢt²) (> 0).
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn c(mut self, c: f64) -> Self {
        self.c = c;
        self
    }
    /// Sets the boundary-layer floor β_min (≥ 0; 0 is the paper's law).
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn beta_min(mut self, beta_min: f64) -> Self {
        self.beta_min = beta_min;
        self
    }

    /// Validates and builds.
    /// See the example on [`ResilientController::builder`].
    ///
    /// With n = rows of B, m = columns of B, l = columns of Π: K must be m×n,
    /// H m×l, Π n×l, P n×n symmetric (|P_rc − P_cr| ≤ 1e-9·max(1, max|P|))
    /// and positive definite, all entries finite; α > 0, c > 0, β_min ≥ 0,
    /// all finite.
    ///
    /// # Errors
    /// [`ControllerError::Empty`], [`ControllerError::Shape`],
    /// [`ControllerError::NonFiniteMatrix`], [`ControllerError::NotSymmetric`],
    /// [`ControllerError::NotPositiveDefinite`],
    /// [`ControllerError::InvalidParameter`].
    pub fn build(self) -> Result<ResilientController, ControllerError> {
        let (n, m, l) = (self.b.nrows(), self.b.ncols(), self.pi.ncols());
        for (name, mat) in [("B", &self.b), ("Pi", &self.pi)] {
            if mat.nrows() == 0 || mat.ncols() == 0 {
                return Err(ControllerError::Empty {
                    name,
                    rows: mat.nrows(),
                    cols: mat.ncols(),
                });
            }
        }
        check_matrix("B", &self.b, n, m)?;
        check_matrix("K", &self.k, m, n)?;
        check_matrix("H", &self.h, m, l)?;
        check_matrix("Pi", &self.pi, n, l)?;
        check_matrix("P", &self.p, n, n)?;
        let scale = self.p.iter().fold(1.0_f64, |a, v| a.max(v.abs()));
        for r in 0..n {
            for c in (r + 1)..n {
                let (upper, lower) = (self.p[(r, c)], self.p[(c, r)]);
                if (upper - lower).abs() > 1e-9 * scale {
                    return Err(ControllerError::NotSymmetric {
                        row: r,
                        col: c,
                        upper,
                        lower,
                    });
                }
            }
        }
        let sym = (&self.p + self.p.transpose()) * 0.5;
        if sym.clone().cholesky().is_none() {
            return Err(ControllerError::NotPositiveDefinite);
        }
        let positive = |name, value: f64| {
            if value.is_finite() && value > 0.0 {
                Ok(value)
            } else {
                Err(ControllerError::InvalidParameter {
                    name,
                    value,
                    requirement: "> 0 and finite",
                })
            }
        };
        let alpha = positive("alpha", self.alpha)?;
        let c = positive("c", self.c)?;
        if !(self.beta_min.is_finite() && self.beta_min >= 0.0) {
            return Err(ControllerError::InvalidParameter {
                name: "beta_min",
                value: self.beta_min,
                requirement: ">= 0 and finite",
            });
        }
        let btp = self.b.transpose() * &sym;
        let btp_pi = &btp * &self.pi;
        Ok(ResilientController {
            k: self.k,
            h: self.h,
            pi: self.pi,
            p: sym,
            b: self.b,
            btp,
            btp_pi,
            alpha,
            c,
            beta_min: self.beta_min,
        })
    }
}

impl ResilientController {
    /// Starts a builder from the follower's design matrices: feedback gain K
    /// (m×n), feedforward gain H (m×l), regulator solution Π (n×l), Riccati
    /// solution P (n×n) and input matrix B (n×m).
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_controller::{FollowerController, ResilientController};
    ///
    /// // Scalar follower: K = −2, H = 1, Π = 1, P = 2, B = 1.
    /// let s = |v: f64| DMatrix::from_element(1, 1, v);
    /// let ctl = ResilientController::builder(s(-2.0), s(1.0), s(1.0), s(2.0), s(1.0))
    ///     .alpha(0.5)
    ///     .c(1.0)
    ///     .beta_min(0.0)
    ///     .build()?;
    /// assert_eq!((ctl.k()[(0, 0)], ctl.h()[(0, 0)], ctl.pi()[(0, 0)]), (-2.0, 1.0, 1.0));
    /// assert_eq!((ctl.p()[(0, 0)], ctl.b()[(0, 0)]), (2.0, 1.0));
    /// assert_eq!((ctl.alpha(), ctl.c(), ctl.beta_min()), (0.5, 1.0, 0.0));
    /// assert_eq!((ctl.state_dim(), ctl.input_dim(), ctl.observer_dim()), (1, 1, 1));
    /// assert_eq!(ctl.beta(0.0), 1.0);
    /// assert!((ctl.beta(1.0) - (-1f64).exp()).abs() < 1e-16);
    ///
    /// // x = 3, ζ = 1: ε = x − Πζ = 2, v = BᵀPε = 4, β(0) = 1, so with ρ̂ = ln 2
    /// // γ̂ = exp(ρ̂)·v/(|v| + β) = 2·0.8 = 1.6 and ρ̂̇ = α|v| = 2.
    /// let (x, zeta, rho) = ([3.0], [1.0], 2f64.ln());
    /// let mut eps = [0.0];
    /// ctl.tracking_error(&x, &zeta, &mut eps)?;
    /// assert_eq!(eps, [2.0]);
    /// let mut g = [0.0];
    /// assert_eq!(ctl.compensation(0.0, &x, &zeta, rho, &mut g)?, 2.0);
    /// assert!((g[0] - 1.6).abs() < 1e-15);
    /// // u = Kx + Hζ − γ̂ = −6 + 1 − 1.6.
    /// let mut u = [0.0];
    /// assert_eq!(ctl.control(0.0, &x, &zeta, rho, &mut u)?, 2.0);
    /// assert!((u[0] + 6.6).abs() < 1e-14);
    /// // A sampled step holds u and advances ρ̂ by forward Euler: ρ̂ + dt·2.
    /// let mut rho_hat = rho;
    /// ctl.step(0.0, 0.01, &x, &zeta, &mut rho_hat, &mut u)?;
    /// assert!((rho_hat - (rho + 0.02)).abs() < 1e-15);
    ///
    /// // P must be symmetric positive definite, α > 0.
    /// assert!(ResilientController::builder(s(-2.0), s(1.0), s(1.0), s(-2.0), s(1.0)).build().is_err());
    /// assert!(ResilientController::builder(s(-2.0), s(1.0), s(1.0), s(2.0), s(1.0)).alpha(0.0).build().is_err());
    /// # Ok::<(), paboc_controller::ControllerError>(())
    /// ```
    #[must_use]
    pub fn builder(
        k: DMatrix<f64>,
        h: DMatrix<f64>,
        pi: DMatrix<f64>,
        p: DMatrix<f64>,
        b: DMatrix<f64>,
    ) -> ResilientControllerBuilder {
        ResilientControllerBuilder {
            k,
            h,
            pi,
            p,
            b,
            alpha: 1.0,
            c: 0.1,
            beta_min: 0.0,
        }
    }

    /// K. See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn k(&self) -> &DMatrix<f64> {
        &self.k
    }
    /// H. See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn h(&self) -> &DMatrix<f64> {
        &self.h
    }
    /// Π.
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn pi(&self) -> &DMatrix<f64> {
        &self.pi
    }
    /// P (symmetrised).
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn p(&self) -> &DMatrix<f64> {
        &self.p
    }
    /// B.
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn b(&self) -> &DMatrix<f64> {
        &self.b
    }
    /// αᵢ.
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn alpha(&self) -> f64 {
        self.alpha
    }
    /// cᵢ.
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn c(&self) -> f64 {
        self.c
    }
    /// β_min.
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn beta_min(&self) -> f64 {
        self.beta_min
    }

    /// The smoothing term β(t) = max(exp(−cᵢt²), β_min).
    /// See the example on [`ResilientController::builder`].
    #[must_use]
    pub fn beta(&self, t: f64) -> f64 {
        boundary_layer(self.c, self.beta_min, t)
    }

    /// Writes the tracking error εᵢ = xᵢ − Πᵢζᵢ into `eps_out` (length n).
    /// See the example on [`ResilientController::builder`].
    ///
    /// # Errors
    /// [`ControllerError::DimensionMismatch`].
    pub fn tracking_error(
        &self,
        x: &[f64],
        zeta: &[f64],
        eps_out: &mut [f64],
    ) -> Result<(), ControllerError> {
        check_len("x", self.state_dim(), x.len())?;
        check_len("zeta", self.observer_dim(), zeta.len())?;
        check_len("eps_out", self.state_dim(), eps_out.len())?;
        for (r, e) in eps_out.iter_mut().enumerate() {
            let mut acc = x[r];
            for (c, &z) in zeta.iter().enumerate() {
                acc -= self.pi[(r, c)] * z;
            }
            *e = acc;
        }
        Ok(())
    }

    /// Writes the compensation γ̂ᵢ into `gamma_hat_out` (length m) and returns
    /// ρ̂̇ᵢ = αᵢ‖BᵢᵀPᵢεᵢ‖. Allocation-free, no scratch.
    /// See the example on [`ResilientController::builder`].
    ///
    /// γ̂ᵢ,k = exp(ρ̂ᵢ)·r_k with r_k = v_k/(‖v‖ + β(t)) ∈ [−1, 1], v = BᵀPε,
    /// formed by [`exp_times`] so it is finite whenever the true value is.
    ///
    /// # Errors
    /// [`ControllerError::DimensionMismatch`], [`ControllerError::NonFinite`]
    /// (inputs, t, or an overflowing BᵀPε), [`ControllerError::Overflow`].
    pub fn compensation(
        &self,
        t: f64,
        x: &[f64],
        zeta: &[f64],
        rho_hat: f64,
        gamma_hat_out: &mut [f64],
    ) -> Result<f64, ControllerError> {
        check_len("x", self.state_dim(), x.len())?;
        check_len("zeta", self.observer_dim(), zeta.len())?;
        check_len("gamma_hat_out", self.input_dim(), gamma_hat_out.len())?;
        check_finite("x", x)?;
        check_finite("zeta", zeta)?;
        check_finite("t", &[t])?;
        check_finite("rho_hat", &[rho_hat])?;
        // v = BᵀP x − BᵀPΠ ζ = BᵀPε.
        for (r, o) in gamma_hat_out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (c, &v) in x.iter().enumerate() {
                acc += self.btp[(r, c)] * v;
            }
            for (c, &v) in zeta.iter().enumerate() {
                acc -= self.btp_pi[(r, c)] * v;
            }
            *o = acc;
        }
        check_finite("BtPe", gamma_hat_out)?;
        let nv = compensate(gamma_hat_out, self.beta(t), rho_hat)?;
        let rate = self.alpha * nv;
        check_finite("rho_hat rate", &[rate])?;
        Ok(rate)
    }
}

impl FollowerController for ResilientController {
    fn compensation_estimate(
        &self,
        t: f64,
        x: &[f64],
        zeta: &[f64],
        rho_hat: f64,
        gamma_hat_out: &mut [f64],
    ) -> Result<(), ControllerError> {
        self.compensation(t, x, zeta, rho_hat, gamma_hat_out)
            .map(drop)
    }
    fn state_dim(&self) -> usize {
        self.b.nrows()
    }
    fn input_dim(&self) -> usize {
        self.b.ncols()
    }
    fn observer_dim(&self) -> usize {
        self.pi.ncols()
    }

    fn control(
        &self,
        t: f64,
        x: &[f64],
        zeta: &[f64],
        rho_hat: f64,
        u_out: &mut [f64],
    ) -> Result<f64, ControllerError> {
        let rate = self.compensation(t, x, zeta, rho_hat, u_out)?;
        for (r, u) in u_out.iter_mut().enumerate() {
            let mut acc = 0.0;
            for (c, &v) in x.iter().enumerate() {
                acc += self.k[(r, c)] * v;
            }
            for (c, &v) in zeta.iter().enumerate() {
                acc += self.h[(r, c)] * v;
            }
            *u = acc - *u;
        }
        check_finite("u", u_out)?;
        Ok(rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    /// n = 2, m = 1, l = 1; hand-computed values.
    fn small() -> ResilientController {
        ResilientController::builder(
            m(1, 2, &[-1.0, -2.0]),
            m(1, 1, &[0.5]),
            m(2, 1, &[1.0, 2.0]),
            m(2, 2, &[2.0, 1.0, 1.0, 3.0]),
            m(2, 1, &[1.0, 1.0]),
        )
        .alpha(2.0)
        .c(0.5)
        .build()
        .unwrap()
    }

    #[test]
    fn hand_computed_compensation_and_control() {
        let ctl = small();
        // x = [3, 1], ζ = [1]: ε = [3 − 1, 1 − 2] = [2, −1]; Pε = [3, −1];
        // v = BᵀPε = 2; ‖v‖ = 2; β(1) = e^{−0.5}; ρ̂ = ln 4.
        let (x, z, rho) = ([3.0, 1.0], [1.0], 4.0_f64.ln());
        let mut eps = [0.0; 2];
        ctl.tracking_error(&x, &z, &mut eps).unwrap();
        assert_eq!(eps, [2.0, -1.0]);
        let beta = (-0.5_f64).exp();
        assert!((ctl.beta(1.0) - beta).abs() < 1e-15);
        let gamma_hat = 2.0 / (2.0 + beta) * 4.0;
        let mut g = [0.0];
        let rate = ctl.compensation(1.0, &x, &z, rho, &mut g).unwrap();
        assert!((g[0] - gamma_hat).abs() < 1e-12, "{} vs {gamma_hat}", g[0]);
        assert!((rate - 2.0 * 2.0).abs() < 1e-12);
        // u = Kx + Hζ − γ̂ = (−3 − 2) + 0.5 − γ̂.
        let mut u = [0.0];
        let rate2 = ctl.control(1.0, &x, &z, rho, &mut u).unwrap();
        assert!((u[0] - (-4.5 - gamma_hat)).abs() < 1e-12);
        assert_eq!(rate, rate2);
        // The recorded estimate is the γ̂ subtracted above.
        let mut est = [f64::NAN];
        ctl.compensation_estimate(1.0, &x, &z, rho, &mut est)
            .unwrap();
        assert!((est[0] - gamma_hat).abs() < 1e-12);
        // Standard law: u = Kx + Hζ, and no compensation.
        let std = StandardController::new(m(1, 2, &[-1.0, -2.0]), m(1, 1, &[0.5])).unwrap();
        assert_eq!(std.control(1.0, &x, &z, 7.0, &mut u).unwrap(), 0.0);
        assert_eq!(u, [-4.5]);
        std.compensation_estimate(1.0, &x, &z, 7.0, &mut est)
            .unwrap();
        assert_eq!(est, [0.0]);
    }

    #[test]
    fn beta_floor_and_zero_over_zero() {
        let ctl = ResilientController::builder(
            m(1, 2, &[-1.0, -2.0]),
            m(1, 1, &[0.5]),
            m(2, 1, &[1.0, 2.0]),
            m(2, 2, &[2.0, 1.0, 1.0, 3.0]),
            m(2, 1, &[1.0, 1.0]),
        )
        .beta_min(0.01)
        .build()
        .unwrap();
        assert_eq!(ctl.beta(100.0), 0.01);
        assert_eq!(ctl.beta(0.0), 1.0);
        // ε = 0 at t = 1000 with β_min = 0: β underflows to 0, γ̂ = 0 (0/0 := 0).
        let lit = small();
        assert_eq!(lit.beta(1000.0), 0.0);
        let mut g = [1.0];
        let rate = lit
            .compensation(1000.0, &[1.0, 2.0], &[1.0], 5.0, &mut g)
            .unwrap();
        assert_eq!((g[0], rate), (0.0, 0.0));
    }

    #[test]
    fn overflow_is_reported_and_large_rho_hat_survives() {
        let ctl = small();
        let mut g = [0.0];
        // ratio = 2/(2 + e^{−0.5·100²}) = 1: exp(709)·1 finite, exp(710)·1 not.
        assert!(
            ctl.compensation(10.0, &[3.0, 1.0], &[1.0], 709.0, &mut g)
                .is_ok()
        );
        assert!(g[0].is_finite() && g[0] > 8e307);
        let err = ctl
            .compensation(10.0, &[3.0, 1.0], &[1.0], 710.0, &mut g)
            .unwrap_err();
        assert!(
            matches!(err, ControllerError::Overflow { component: 0, .. }),
            "{err:?}"
        );
        // A tiny ratio keeps exp(750)·ratio finite even though exp(750) = inf.
        // x = Πζ + [δ, 0], δ ≈ 1.1e-15: v = BᵀP·[δ, 0] = 3δ, β(0) = 1, ratio ≈ 3.3e-15,
        // exp(740)·ratio ≈ e^{706.7}.
        let tiny = [1.0 + 1e-15, 2.0];
        assert!(ctl.compensation(0.0, &tiny, &[1.0], 740.0, &mut g).is_ok());
        assert!(g[0].is_finite());
    }

    #[test]
    fn builder_validates() {
        let ok = || {
            ResilientController::builder(
                m(1, 2, &[-1.0, -2.0]),
                m(1, 1, &[0.5]),
                m(2, 1, &[1.0, 2.0]),
                m(2, 2, &[2.0, 1.0, 1.0, 3.0]),
                m(2, 1, &[1.0, 1.0]),
            )
        };
        assert!(ok().build().is_ok());
        assert!(matches!(
            ok().alpha(0.0).build(),
            Err(ControllerError::InvalidParameter { name: "alpha", .. })
        ));
        assert!(matches!(
            ok().c(-1.0).build(),
            Err(ControllerError::InvalidParameter { name: "c", .. })
        ));
        assert!(matches!(
            ok().beta_min(-0.1).build(),
            Err(ControllerError::InvalidParameter {
                name: "beta_min",
                ..
            })
        ));
        let mut b = ok();
        b.p = m(2, 2, &[2.0, 1.0, 1.5, 3.0]);
        assert!(matches!(
            b.build(),
            Err(ControllerError::NotSymmetric { row: 0, col: 1, .. })
        ));
        let mut b = ok();
        b.p = m(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(matches!(
            b.build(),
            Err(ControllerError::NotPositiveDefinite)
        ));
        let mut b = ok();
        b.k = m(2, 2, &[0.0; 4]);
        assert!(matches!(
            b.build(),
            Err(ControllerError::Shape { name: "K", .. })
        ));
        let mut b = ok();
        b.h[(0, 0)] = f64::NAN;
        assert!(matches!(
            b.build(),
            Err(ControllerError::NonFiniteMatrix { name: "H", .. })
        ));
        assert!(StandardController::new(m(1, 2, &[0.0; 2]), m(2, 1, &[0.0; 2])).is_err());
    }

    #[test]
    fn step_updates_rho_hat_by_euler() {
        let ctl = small();
        let mut rho = 0.0;
        let mut u = [0.0];
        ctl.step(1.0, 0.01, &[3.0, 1.0], &[1.0], &mut rho, &mut u)
            .unwrap();
        assert!((rho - 0.01 * 4.0).abs() < 1e-15);
        assert!(
            ctl.step(1.0, f64::NAN, &[3.0, 1.0], &[1.0], &mut rho, &mut u)
                .is_err()
        );
        assert!(ctl.control(1.0, &[3.0], &[1.0], 0.0, &mut u).is_err());
        assert!(
            ctl.control(1.0, &[3.0, f64::NAN], &[1.0], 0.0, &mut u)
                .is_err()
        );
    }
}
