//! Step-size control of the adaptive methods: the weighted RMS error norm, Gustafsson's PI
//! controller, Hairer's starting step, rejection and failure handling, and the Jacobian-reuse
//! policy of the Rosenbrock W-methods.
//!
//! ```text
//! ‖e‖ = sqrt(1/n · Σ (eᵢ / (atolᵢ + rtol·max(|yₙ,ᵢ|, |yₙ₊₁,ᵢ|)))²)      accept when ‖e‖ ≤ 1
//! accepted:  h ← h · clamp(0.9 · ‖e‖ₙ^(−0.7/q) · ‖e‖ₙ₋₁^(0.4/q), 0.2, fac_max)   (≤ 1 after a rejection)
//! rejected:  h ← h · clamp(0.9 · ‖e‖^(−1/q), 0.2, 1)
//! ```
//! with `q = min(p, p̂) + 1` (5 for DOPRI5, 3 for ROS34PW2, 4 for RODAS4), `fac_max` 10
//! (explicit) or 6 (Rosenbrock). A non-finite trial or a singular iteration matrix cuts `h` by
//! 10 (4 when singular) and, for W-methods, forces a fresh Jacobian; six failures in a row end
//! the run. For Rosenbrock methods a step size that would grow by less than 20 % is kept, so
//! the LU of `I/(hγ) − J` is reused.
//!
//! References: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations
//! I*, 2nd ed., Springer 1993, §II.4 (starting step, error norm) and §IV.2 (K. Gustafsson's PI
//! controller); E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*, §IV.7
//! (Rosenbrock step control).

use crate::OdeSystem;
use crate::linear::LinearSolver;
use crate::solver::{Solver, StepFail, all_finite, eval};
use crate::stepper::{StepError, StepOk};

/// Consecutive failed attempts (non-finite or singular) before a run is stopped.
const MAX_FAILURE_STREAK: u32 = 6;
/// Step-size controller: safety factor.
const SAFETY: f64 = 0.9;
/// Step-size controller: smallest factor per step.
const FAC_MIN: f64 = 0.2;

impl<L: LinearSolver> Solver<L> {
    /// Attempts steps from the current state until one is accepted (DOPRI5 or Rosenbrock).
    pub(crate) fn step_adaptive<S>(&mut self, system: &mut S) -> Result<StepOk, StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let t_end = self.st.stop.unwrap_or(f64::INFINITY);
        let (q, fac_max) = match &self.ros {
            None => (5.0, 10.0),
            Some(tab) => (tab.q, 6.0),
        };
        let max_age = match &self.ros {
            Some(tab) => self.opts.jacobian_max_age().unwrap_or(tab.default_max_age),
            None => 0,
        };
        // Gustafsson PI controller exponents (Hairer–Nørsett–Wanner I, §IV.2).
        let k_i = 0.7 / q;
        let k_p = 0.4 / q;
        // From here on the buffers of the last step are overwritten.
        self.st.has_step = false;
        let mut h = match self.st.h_next {
            Some(h) => h,
            None => {
                let h = self
                    .initial_step(system, self.st.t, t_end, q)
                    .map_err(StepError::RhsFailed)?;
                self.st.h_next = Some(h);
                h
            }
        };
        loop {
            let t = self.st.t;
            if self.stats.steps >= self.st.max_steps {
                self.st.h_next = Some(h);
                return Err(StepError::MaxStepsExceeded);
            }
            h = h.min(self.opts.h_max());
            let remaining = t_end - t;
            let last = 1.01 * h >= remaining;
            if last {
                h = remaining;
            }
            if h <= 16.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE / f64::EPSILON) {
                self.st.h_next = Some(h);
                return Err(StepError::StepSizeUnderflow { h });
            }
            self.stats.steps += 1;
            let result = match self.ros.is_some() {
                false => self.dopri5_step(system, t, h),
                true => self.ros_step(system, t, h),
            };
            let err = match result {
                Ok(err) => err,
                Err(StepFail::Rhs(e)) => {
                    self.st.h_next = Some(h);
                    return Err(StepError::RhsFailed(e));
                }
                Err(fail) => {
                    self.stats.rejected += 1;
                    self.st.fail_streak += 1;
                    if !self.jac_fresh {
                        self.need_jac = true;
                    }
                    if self.st.fail_streak >= MAX_FAILURE_STREAK {
                        self.st.h_next = Some(h);
                        return Err(match fail {
                            StepFail::Singular => StepError::SingularMatrix,
                            _ => StepError::NonFinite,
                        });
                    }
                    h *= match fail {
                        StepFail::Singular => 0.25,
                        _ => 0.1,
                    };
                    self.st.last_rejected = true;
                    continue;
                }
            };
            if err <= 1.0 {
                if self.ros.is_some() {
                    // f(t+h, y₁): first stage of the next step and Hermite data.
                    if let Err(e) =
                        eval(system, &mut self.stats, t + h, &self.y_new, &mut self.f_new)
                    {
                        self.st.h_next = Some(h);
                        return Err(StepError::RhsFailed(e));
                    }
                    if !all_finite(&self.f_new) {
                        self.stats.rejected += 1;
                        self.st.fail_streak += 1;
                        if self.st.fail_streak >= MAX_FAILURE_STREAK {
                            self.st.h_next = Some(h);
                            return Err(StepError::NonFinite);
                        }
                        h *= 0.1;
                        self.st.last_rejected = true;
                        continue;
                    }
                }
                self.stats.accepted += 1;
                let t_new = if last { t_end } else { t + h };
                self.accept(t, h, t_new);
                // PI step-size proposal.
                let e = err.max(1e-10);
                let mut fac = SAFETY * e.powf(-k_i) * self.st.err_old.powf(k_p);
                fac = fac.clamp(FAC_MIN, fac_max);
                if self.st.last_rejected {
                    fac = fac.min(1.0);
                }
                self.st.err_old = err.max(1e-4);
                self.st.last_rejected = false;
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
                self.st.h_next = Some(h * fac);
                if last {
                    self.st.stop = None;
                    return Ok(StepOk::ReachedStop);
                }
                return Ok(StepOk::Stepped);
            } else {
                self.stats.rejected += 1;
                let fac = (SAFETY * err.powf(-1.0 / q)).clamp(FAC_MIN, 1.0);
                h *= fac;
                self.st.last_rejected = true;
                if self.ros.is_some() && !self.jac_fresh {
                    self.need_jac = true;
                }
            }
        }
    }

    /// Hairer's starting step (Hairer–Nørsett–Wanner I, §II.4), one extra evaluation.
    pub(crate) fn initial_step<S>(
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
            let sc = self.atol[i] + self.opts.rtol() * self.y[i].abs();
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
        h0 = h0.min(self.opts.h_max()).min(span);
        for i in 0..self.n {
            self.tmp[i] = self.y[i] + h0 * self.f[i];
        }
        eval(system, &mut self.stats, t + h0, &self.tmp, &mut self.f_new)?;
        let mut d2 = 0.0;
        for i in 0..self.n {
            let sc = self.atol[i] + self.opts.rtol() * self.y[i].abs();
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
            .min(self.opts.h_max())
            .min(span)
            .max(1e-300))
    }

    /// Weighted RMS norm of `self.err`; NaN if `y_new` or the error is not finite.
    pub(crate) fn error_norm(&self) -> f64 {
        let mut acc = 0.0;
        let mut finite = true;
        for i in 0..self.n {
            let yn = self.y_new[i];
            finite &= yn.is_finite();
            let sc = self.atol[i] + self.opts.rtol() * self.y[i].abs().max(yn.abs());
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

    /// [`Self::error_norm`], or [`StepFail::NonFinite`] when it is not finite.
    pub(crate) fn checked_error_norm<E>(&self) -> Result<f64, StepFail<E>> {
        let err = self.error_norm();
        if err.is_finite() {
            Ok(err)
        } else {
            Err(StepFail::NonFinite)
        }
    }
}
