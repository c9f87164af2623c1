//! Variable-order (1–5), variable-step BDF in the quasi-constant step size NDF form of Shampine
//! & Reichelt, with a modified Newton iteration that keeps the Jacobian and the LU of
//! `I − cJ` across steps.
//!
//! The history is the array `D` of backward differences of the interpolating polynomial on the
//! grid `tₙ − j·h` (`D₀ = yₙ`, `Dⱼ = ∇ʲyₙ`), rescaled exactly when `h` changes
//! (`D ← (R(ρ)·U)ᵀ·D`, `R(ρ)ᵢⱼ = Πₘ₌₁ⁱ (m − 1 − ρj)/m`, `U = R(1)`). A step of order `k`:
//! ```text
//! predictor   y⁽⁰⁾ = Σⱼ₌₀ᵏ Dⱼ,    ψ = Σⱼ₌₁ᵏ γⱼ·Dⱼ / αₖ,    c = h/αₖ
//! corrector   c·f(tₙ₊₁, y) − ψ − (y − y⁽⁰⁾) = 0,   γⱼ = Σₘ₌₁ʲ 1/m,  αₖ = (1 − κₖ)·γₖ
//! Newton      (I − c̄J)·Δ = c·f(y⁽ᵐ⁾) − ψ − d⁽ᵐ⁾,   Δ ← Δ·2/(1 + c/c̄),   d ← d + Δ
//! error       ‖(κₖγₖ + 1/(k+1))·d‖ ≤ 1                  (d = yₙ₊₁ − y⁽⁰⁾ = ∇ᵏ⁺¹yₙ₊₁)
//! ```
//! with the NDF coefficients `κ = (−0.1850, −1/9, −0.0823, −0.0415, 0)` (BDF5 for `k = 5`).
//! `J` and the LU of `I − c̄J` are reused: the LU is redone when `c/c̄` leaves `[0.7, 1.3]`,
//! every 20 steps, or after a Newton failure; `J` is re-evaluated (at the predictor) only when
//! Newton fails with a stale one, or after 50 accepted steps (option `jacobian_max_age`).
//! Newton stops when `‖Δ‖·min(1, rate)·|eₖ| ≤ 0.03` (CVODE's test with a tighter coefficient,
//! the rate kept across steps), diverges when `‖Δ‖` doubles, and gives up after 4 iterations;
//! an iterative linear solver (GMRES) may stop each solve once the weighted residual of
//! `(I − c̄J)Δ = b` is below 0.05 of that tolerance (CVODE's `epslin`). After `k + 1` steps at
//! constant `h` the order `k−1, k, k+1` with the largest step factor
//! `0.8·(‖eₖ'∇ᵏ'⁺¹y‖)^(−1/(k'+1))` (at most 10) is chosen; increases below 20 % are not taken
//! (keeps the LU). A rejected step is retried with `max(0.2, 0.8·‖err‖^(−1/(k+1)))·h`, the
//! third rejection in a row with `h/10` at order 1.
//! Dense output is the interpolating polynomial
//! `y(t) = D₀ + Σⱼ₌₁ᵏ Dⱼ·Πₘ₌₀ʲ⁻¹ (t − tₙ + m·h)/((m + 1)·h)`.
//!
//! References: L. F. Shampine, M. W. Reichelt, "The MATLAB ODE Suite", SIAM J. Sci. Comput. 18
//! (1997) 1–22 (NDF, quasi-constant step size, `R·U` rescaling), in the form of SciPy's
//! `scipy/integrate/_ivp/bdf.py`; A. C. Hindmarsh et al., "SUNDIALS: Suite of nonlinear and
//! differential/algebraic equation solvers", ACM TOMS 31 (2005) 363–396 (CVODE's Newton
//! convergence test, Jacobian/LU reuse and `c/c̄` correction).

use crate::OdeSystem;
use crate::linear::LinearSolver;
use crate::solver::{Solver, StepFail, all_finite, eval, solve_counted};
use crate::stepper::{StepError, StepOk};

/// Highest order.
pub(crate) const MAX_ORDER: usize = 5;
/// Newton iterations per attempt.
const NEWTON_MAXITER: u32 = 4;
/// The Newton error may use this fraction of the error tolerance (CVODE's `nlscoef` is 0.1;
/// 0.03 gave 21 % fewer steps and 11 % fewer evaluations on the paper's case study: a loose
/// corrector inflates the error estimate and causes rejections).
const NEWTON_COEF: f64 = 0.03;
/// CVODE's `crdown`: the convergence rate estimate decays at most by this factor per iteration.
const RATE_DOWN: f64 = 0.3;
/// An iterative linear solver may stop once the residual of `(I − c̄J)Δ = b`, in the weighted
/// RMS norm of the error test, is below this fraction of the Newton tolerance (CVODE's
/// `epslin`, 0.05): an inexact Newton step whose error the convergence test absorbs. The
/// direct LUs solve exactly whatever it is.
const LINEAR_COEF: f64 = 0.05;
/// Divergence: an increment larger than this times the previous one.
const RATE_DIV: f64 = 2.0;
/// LU kept while `|c/c̄ − 1| ≤ DC_MAX` (CVODE's `dgmax`).
const DC_MAX: f64 = 0.3;
/// LU redone after this many accepted steps (CVODE's `msbp`).
const LU_MAX_AGE: u32 = 20;
/// Default Jacobian age limit in accepted steps (CVODE's `msbj` is 51).
const JAC_MAX_AGE: u32 = 50;
/// Safety factor of the step-size proposals (SciPy's `0.9·(2m+1)/(2m+iters)` rejected 14 % of
/// the steps of the paper's case study, 0.8 rejects 10 % and takes 5 % fewer steps).
const SAFETY: f64 = 0.8;
/// Step-size factor limits.
const MIN_FACTOR: f64 = 0.2;
const MAX_FACTOR: f64 = 10.0;
/// Step increases smaller than this at an order decision are not taken.
const MIN_GROWTH: f64 = 1.2;
/// Step factor after a Newton failure with a fresh Jacobian (CVODE's `etacf`).
const CONV_FAIL_FACTOR: f64 = 0.25;
/// Consecutive non-finite or singular failures before the step is given up.
const MAX_FAILURE_STREAK: u32 = 6;

/// NDF coefficients `κₖ` (Shampine & Reichelt, Table 1; `κ₅ = 0`: BDF5).
const KAPPA: [f64; MAX_ORDER + 1] = [0.0, -0.1850, -1.0 / 9.0, -0.0823, -0.0415, 0.0];

/// `γₖ = Σₘ₌₁ᵏ 1/m`.
fn gamma(k: usize) -> f64 {
    (1..=k).map(|m| 1.0 / m as f64).sum()
}

/// `αₖ = (1 − κₖ)·γₖ`.
fn alpha(k: usize) -> f64 {
    (1.0 - KAPPA[k]) * gamma(k)
}

/// Error constant `eₖ = κₖγₖ + 1/(k + 1)`.
fn error_const(k: usize) -> f64 {
    KAPPA[k] * gamma(k) + 1.0 / (k + 1) as f64
}

/// History and work arrays of the BDF method (all allocated once).
#[derive(Clone, Debug)]
pub(crate) struct Bdf {
    /// Differences `D₀..D_{k+2}`, `(MAX_ORDER + 3)·n`, row `j` at `j·n`.
    pub d: Vec<f64>,
    pub ypred: Vec<f64>,
    pub psi: Vec<f64>,
    /// Accumulated correction `y − y⁽⁰⁾`.
    pub corr: Vec<f64>,
    pub delta: Vec<f64>,
    /// `f` at the predictor, and at later iterates.
    pub f0: Vec<f64>,
    pub fy: Vec<f64>,
    /// Error weights `1/(atolᵢ + rtol·|yᵢ|)`.
    pub wt: Vec<f64>,
    pub order: usize,
    /// The step size `D` is scaled to.
    pub h: f64,
    pub n_equal: usize,
    /// `D` holds a valid history (false after a (re)start).
    pub ready: bool,
    /// `c̄` of the current LU (`NaN`: none).
    pub c_lu: f64,
    pub lu_age: u32,
    /// Newton convergence-rate estimate (kept across steps, reset by a new LU).
    pub rate: f64,
    pub err_fails: u32,
    /// Scratch rows of [`rescale`](Self::rescale), `(MAX_ORDER + 1)·n`.
    pub rescaled: Vec<f64>,
}

impl Bdf {
    pub(crate) fn new(n: usize) -> Self {
        let v = |len: usize| vec![0.0; len];
        Self {
            d: v((MAX_ORDER + 3) * n),
            ypred: v(n),
            psi: v(n),
            corr: v(n),
            delta: v(n),
            f0: v(n),
            fy: v(n),
            wt: v(n),
            rescaled: v((MAX_ORDER + 1) * n),
            order: 1,
            h: 0.0,
            n_equal: 0,
            ready: false,
            c_lu: f64::NAN,
            lu_age: 0,
            rate: 1.0,
            err_fails: 0,
        }
    }

    /// Forgets the history and the LU (start of a segment).
    pub(crate) fn reset(&mut self) {
        self.ready = false;
        self.order = 1;
        self.n_equal = 0;
        self.c_lu = f64::NAN;
        self.lu_age = 0;
        self.rate = 1.0;
        self.err_fails = 0;
    }

    /// Rescales `D₀..Dₖ` from step `h` to `factor·h` (Shampine & Reichelt's `R·U`).
    pub(crate) fn rescale(&mut self, factor: f64, n: usize) {
        let k = self.order;
        let r = r_matrix(k, factor);
        let u = r_matrix(k, 1.0);
        let mut ru = [[0.0; MAX_ORDER + 1]; MAX_ORDER + 1];
        for i in 0..=k {
            for j in 0..=k {
                ru[i][j] = (0..=k).map(|l| r[i][l] * u[l][j]).sum();
            }
        }
        // Row by row (D_j ← Σ_l (RU)_lj D_l), each a contiguous, vectorised pass; the sums
        // are taken in the same order l = 0..=k as before, so the result is unchanged.
        let out = &mut self.rescaled[..(k + 1) * n];
        for (j, row) in out.chunks_exact_mut(n).enumerate() {
            row.fill(0.0);
            for (l, dl) in self.d.chunks_exact(n).take(k + 1).enumerate() {
                let w = ru[l][j];
                for (r, &x) in row.iter_mut().zip(dl) {
                    *r += w * x;
                }
            }
        }
        self.d[..(k + 1) * n].copy_from_slice(out);
        self.h *= factor;
        self.n_equal = 0;
    }

    /// The interpolating polynomial at `tq` (`t`: the current time) into `out`.
    pub(crate) fn interpolate(&self, t: f64, tq: f64, out: &mut [f64]) {
        let n = out.len();
        out.copy_from_slice(&self.d[..n]);
        let mut p = 1.0;
        for j in 0..self.order {
            p *= (tq - (t - j as f64 * self.h)) / (self.h * (j + 1) as f64);
            let dj = &self.d[(j + 1) * n..(j + 2) * n];
            for (o, x) in out.iter_mut().zip(dj) {
                *o += p * x;
            }
        }
    }

    /// Weighted RMS norm of `v` with the weights `wt`.
    fn norm(&self, v: &[f64]) -> f64 {
        if v.is_empty() {
            return 0.0;
        }
        let s: f64 = v.iter().zip(&self.wt).map(|(x, w)| (x * w) * (x * w)).sum();
        (s / v.len() as f64).sqrt()
    }

    /// Weighted RMS norm of the difference row `j` times `scale`.
    fn row_norm(&self, j: usize, scale: f64, n: usize) -> f64 {
        scale.abs() * self.norm(&self.d[j * n..(j + 1) * n])
    }
}

/// `R(ρ)ᵢⱼ = Πₘ₌₁ⁱ (m − 1 − ρj)/m` (`R₀ⱼ = 1`), `0 ≤ i, j ≤ k`.
fn r_matrix(k: usize, rho: f64) -> [[f64; MAX_ORDER + 1]; MAX_ORDER + 1] {
    let mut r = [[0.0; MAX_ORDER + 1]; MAX_ORDER + 1];
    r[0][..=k].fill(1.0);
    for i in 1..=k {
        for j in 0..=k {
            r[i][j] = r[i - 1][j] * ((i as f64 - 1.0 - rho * j as f64) / i as f64);
        }
    }
    r
}

/// Outcome of one Newton solve.
enum Newton {
    Converged(u32),
    Failed,
    /// `f` or the increment became non-finite.
    NonFinite,
}

impl<L: LinearSolver> Solver<L> {
    /// Attempts BDF steps from the current state until one is accepted.
    pub(crate) fn step_bdf<S>(&mut self, system: &mut S) -> Result<StepOk, StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        let t_end = self.st.stop.unwrap_or(f64::INFINITY);
        self.st.has_step = false;
        let Some(mut bdf) = self.bdf.take() else {
            return Err(StepError::Uninitialised);
        };
        let result = self.step_bdf_inner(system, &mut bdf, n, t_end);
        if bdf.ready {
            self.st.h_next = Some(bdf.h);
        }
        self.bdf = Some(bdf);
        result
    }

    fn step_bdf_inner<S>(
        &mut self,
        system: &mut S,
        bdf: &mut Bdf,
        n: usize,
        t_end: f64,
    ) -> Result<StepOk, StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let max_jac_age = self.opts.jacobian_max_age().unwrap_or(JAC_MAX_AGE);
        if !bdf.ready {
            let h = match self.st.h_next {
                Some(h) => h,
                None => self
                    .initial_step(system, self.st.t, t_end, 2.0)
                    .map_err(StepError::RhsFailed)?,
            };
            bdf.d[..n].copy_from_slice(&self.y);
            for (d, f) in bdf.d[n..2 * n].iter_mut().zip(&self.f) {
                *d = h * f;
            }
            bdf.h = h;
            bdf.order = 1;
            bdf.n_equal = 0;
            bdf.ready = true;
        }
        bdf.err_fails = 0;
        loop {
            let t = self.st.t;
            if self.stats.steps >= self.st.max_steps {
                return Err(StepError::MaxStepsExceeded);
            }
            let mut h = bdf.h.min(self.opts.h_max());
            let h_wanted = h;
            let remaining = t_end - t;
            let last = 1.01 * h >= remaining;
            if last {
                h = remaining;
            }
            if h <= 16.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE / f64::EPSILON) {
                return Err(StepError::StepSizeUnderflow { h });
            }
            if h != bdf.h {
                bdf.rescale(h / bdf.h, n);
            }
            self.stats.steps += 1;
            let t_new = if last { t_end } else { t + h };
            let k = bdf.order;
            let c = h / alpha(k);
            // Predictor, ψ, weights, f at the predictor.
            // (Slice iterators instead of indices: no bounds checks, so the O(k·n) loops of
            // every step vectorise.)
            bdf.ypred.copy_from_slice(&bdf.d[..n]);
            bdf.psi.fill(0.0);
            for j in 1..=k {
                let g = gamma(j) / alpha(k);
                let dj = &bdf.d[j * n..(j + 1) * n];
                for ((yp, ps), &d) in bdf.ypred.iter_mut().zip(bdf.psi.iter_mut()).zip(dj) {
                    *yp += d;
                    *ps += g * d;
                }
            }
            let rtol = self.opts.rtol();
            for ((w, &a), &yp) in bdf.wt.iter_mut().zip(&self.atol).zip(&bdf.ypred) {
                *w = 1.0 / (a + rtol * yp.abs());
            }
            eval(system, &mut self.stats, t_new, &bdf.ypred, &mut bdf.f0)
                .map_err(StepError::RhsFailed)?;
            // Newton, retried once with a fresh Jacobian.
            let mut fail = None;
            let mut converged = None;
            if all_finite(&bdf.f0) {
                loop {
                    match self.bdf_newton(system, bdf, t_new, c) {
                        Ok(Newton::Converged(it)) => {
                            converged = Some(it);
                            break;
                        }
                        Ok(outcome) => {
                            self.stats.newton_failures += 1;
                            if self.jac_fresh {
                                if matches!(outcome, Newton::NonFinite) {
                                    fail = Some(StepFail::NonFinite);
                                }
                                break;
                            }
                            self.need_jac = true;
                            bdf.c_lu = f64::NAN;
                        }
                        Err(StepFail::Rhs(e)) => return Err(StepError::RhsFailed(e)),
                        Err(f) => {
                            fail = Some(f);
                            break;
                        }
                    }
                }
            } else {
                fail = Some(StepFail::NonFinite);
            }
            let Some(_iterations) = converged else {
                // Newton failed with a fresh Jacobian, or a non-finite / singular failure.
                self.stats.rejected += 1;
                if !self.jac_fresh {
                    self.need_jac = true;
                }
                bdf.c_lu = f64::NAN;
                let factor = match &fail {
                    Some(StepFail::Singular) | Some(StepFail::NonFinite) => {
                        self.st.fail_streak += 1;
                        if self.st.fail_streak >= MAX_FAILURE_STREAK {
                            return Err(match fail {
                                Some(StepFail::Singular) => StepError::SingularMatrix,
                                _ => StepError::NonFinite,
                            });
                        }
                        if matches!(fail, Some(StepFail::Singular)) {
                            0.25
                        } else {
                            0.1
                        }
                    }
                    _ => CONV_FAIL_FACTOR,
                };
                bdf.rescale(factor, n);
                continue;
            };
            // Error test with weights at the new state (y_new = y⁽⁰⁾ + d).
            for (((yn, w), &a), (&yp, &dc)) in self
                .y_new
                .iter_mut()
                .zip(bdf.wt.iter_mut())
                .zip(&self.atol)
                .zip(bdf.ypred.iter().zip(&bdf.corr))
            {
                *yn = yp + dc;
                *w = 1.0 / (a + rtol * yn.abs());
            }
            let err = error_const(k).abs() * bdf.norm(&bdf.corr);
            if !err.is_finite() || !all_finite(&self.y_new) {
                self.stats.rejected += 1;
                self.st.fail_streak += 1;
                if self.st.fail_streak >= MAX_FAILURE_STREAK {
                    return Err(StepError::NonFinite);
                }
                bdf.c_lu = f64::NAN;
                bdf.rescale(0.1, n);
                continue;
            }
            if err > 1.0 {
                self.stats.rejected += 1;
                bdf.err_fails += 1;
                let mut factor = (SAFETY * err.powf(-1.0 / (k + 1) as f64)).max(MIN_FACTOR);
                if bdf.err_fails >= 3 {
                    // CVODE: repeated error-test failures fall back to order 1 and h/10.
                    factor = 0.1;
                    bdf.rescale(factor, n);
                    bdf.order = 1;
                } else {
                    bdf.rescale(factor, n);
                }
                continue;
            }
            // Accepted: update the differences (D_{k+1} = d, D_{k+2} = d − old D_{k+1}).
            self.stats.accepted += 1;
            {
                let (lo, hi) = bdf.d.split_at_mut((k + 2) * n);
                let dk1 = &mut lo[(k + 1) * n..];
                let dk2 = &mut hi[..n];
                for ((a2, a1), &dc) in dk2.iter_mut().zip(dk1.iter_mut()).zip(&bdf.corr) {
                    *a2 = dc - *a1;
                    *a1 = dc;
                }
            }
            for j in (0..=k).rev() {
                let (lo, hi) = bdf.d.split_at_mut((j + 1) * n);
                for (a, b) in lo[j * n..].iter_mut().zip(&hi[..n]) {
                    *a += b;
                }
            }
            // The corrector's f(t_new, y_new) = (ψ + d)/c, for `Stepper::dy`.
            for ((fv, &ps), &dc) in self.f_new.iter_mut().zip(&bdf.psi).zip(&bdf.corr) {
                *fv = (ps + dc) / c;
            }
            self.accept(t, h, t_new);
            bdf.n_equal += 1;
            bdf.lu_age += 1;
            self.jac_fresh = false;
            self.jac_age += 1;
            if self.jac_age >= max_jac_age {
                self.need_jac = true;
            }
            // Order and step-size selection after k + 1 steps at constant h.
            if bdf.n_equal > k {
                let e_m = if k > 1 {
                    bdf.row_norm(k, error_const(k - 1), n)
                } else {
                    f64::INFINITY
                };
                let e_p = if k < MAX_ORDER {
                    bdf.row_norm(k + 2, error_const(k + 1), n)
                } else {
                    f64::INFINITY
                };
                let f_m = e_m.powf(-1.0 / k as f64);
                let f_0 = err.powf(-1.0 / (k + 1) as f64);
                let f_p = e_p.powf(-1.0 / (k + 2) as f64);
                let (mut new_order, mut best) = (k, f_0);
                if f_m > best {
                    (new_order, best) = (k - 1, f_m);
                }
                if f_p > best {
                    (new_order, best) = (k + 1, f_p);
                }
                let factor = (SAFETY * best).min(MAX_FACTOR);
                let keep = new_order == k && (1.0..MIN_GROWTH).contains(&factor);
                if !keep && factor.is_finite() && factor > 0.0 {
                    bdf.order = new_order;
                    bdf.rescale(factor, n);
                }
            }
            self.st.fail_streak = 0;
            if last {
                // A step shortened onto the stop time does not shrink the next one: the
                // history is rescaled back to the step the controller wanted (exact: the
                // same polynomial).
                if bdf.h < h_wanted && bdf.n_equal <= bdf.order {
                    bdf.rescale(h_wanted / bdf.h, n);
                }
                self.st.stop = None;
                return Ok(StepOk::ReachedStop);
            }
            return Ok(StepOk::Stepped);
        }
    }

    /// The simplified Newton iteration for `c·f(t_new, y) − ψ − (y − y⁽⁰⁾) = 0` from the
    /// predictor (`f0 = f(t_new, y⁽⁰⁾)`), refreshing J and the LU as needed.
    fn bdf_newton<S>(
        &mut self,
        system: &mut S,
        bdf: &mut Bdf,
        t_new: f64,
        c: f64,
    ) -> Result<Newton, StepFail<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        if self.need_jac {
            // J at (t_new, y⁽⁰⁾) with f(t_new, y⁽⁰⁾), through the shared Jacobian code.
            std::mem::swap(&mut self.y, &mut bdf.ypred);
            std::mem::swap(&mut self.f, &mut bdf.f0);
            let r = self.evaluate_jacobian(system, t_new, false);
            std::mem::swap(&mut self.y, &mut bdf.ypred);
            std::mem::swap(&mut self.f, &mut bdf.f0);
            r?;
            bdf.c_lu = f64::NAN;
        }
        if bdf.c_lu.is_nan() || (c / bdf.c_lu - 1.0).abs() > DC_MAX || bdf.lu_age >= LU_MAX_AGE {
            self.stats.lu_factorizations += 1;
            bdf.c_lu = f64::NAN;
            self.lin
                .factor(&self.jac, 1.0 / c)
                .map_err(|_| StepFail::Singular)?;
            bdf.c_lu = c;
            bdf.lu_age = 0;
            bdf.rate = 1.0;
        }
        let ratio = c / bdf.c_lu;
        // (I − c̄J)⁻¹ = c̄⁻¹(I/c̄ − J)⁻¹, and CVODE's 2/(1 + c/c̄) correction for a stale c̄.
        let scale = if ratio == 1.0 {
            1.0 / bdf.c_lu
        } else {
            2.0 / (1.0 + ratio) / bdf.c_lu
        };
        let tol = NEWTON_COEF / error_const(bdf.order).abs();
        // The system solved is (I/c̄ − J)Δ = b: its residual is that of (I − c̄J)Δ = c̄b
        // divided by c̄.
        let lin_tol = LINEAR_COEF * tol / bdf.c_lu;
        bdf.corr.fill(0.0);
        self.y_new.copy_from_slice(&bdf.ypred);
        let mut del_prev = 0.0;
        for m in 0..NEWTON_MAXITER {
            let f = if m == 0 {
                &bdf.f0
            } else {
                eval(system, &mut self.stats, t_new, &self.y_new, &mut bdf.fy)
                    .map_err(StepFail::Rhs)?;
                if !all_finite(&bdf.fy) {
                    return Ok(Newton::NonFinite);
                }
                &bdf.fy
            };
            for (((dl, &fv), &ps), &dc) in bdf.delta.iter_mut().zip(f).zip(&bdf.psi).zip(&bdf.corr)
            {
                *dl = (c * fv - ps - dc) * scale;
            }
            solve_counted(&self.lin, &mut self.stats, |lin| {
                lin.solve_in_place_to(&mut bdf.delta, &bdf.wt, lin_tol);
            });
            self.stats.newton_iterations += 1;
            let del = bdf.norm(&bdf.delta);
            if !del.is_finite() {
                return Ok(Newton::NonFinite);
            }
            for ((dc, yn), &dl) in bdf
                .corr
                .iter_mut()
                .zip(self.y_new.iter_mut())
                .zip(&bdf.delta)
            {
                *dc += dl;
                *yn += dl;
            }
            if m > 0 {
                bdf.rate = (RATE_DOWN * bdf.rate).max(del / del_prev);
            }
            if del * bdf.rate.min(1.0) <= tol || del == 0.0 {
                return Ok(Newton::Converged(m + 1));
            }
            if m > 0 && del > RATE_DIV * del_prev {
                return Ok(Newton::Failed);
            }
            del_prev = del;
        }
        Ok(Newton::Failed)
    }
}
