//! Explicit Runge–Kutta methods: classic RK4 with a fixed step and Dormand–Prince 5(4) with
//! Shampine's continuous extension. The step-size control of Dormand–Prince is in `control.rs`.
//!
//! References: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations
//! I*, 2nd ed., Springer 1993, §II.1 (RK4), §II.5 and §II.6 (DOPRI5 and its dense output);
//! J. R. Dormand, P. J. Prince, J. Comput. Appl. Math. 6 (1980) 19–26; L. F. Shampine, Math.
//! Comp. 46 (1986) 135–150.

use crate::OdeSystem;
use crate::linear::LinearSolver;
use crate::solver::{Solver, StepFail, accumulate, all_finite, combine, eval};
use crate::stepper::{StepError, StepOk};

/// Dormand–Prince 5(4) nodes `c₂..c₇`.
const DP_C: [f64; 7] = [0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0];

/// Dormand–Prince 5(4) coupling coefficients; row `i` holds `a_{i+1, j}` (row 6 = the 5th-order
/// weights `b`, which makes stage 7 the FSAL evaluation `f(t+h, y₁)`).
const DP_A: [[f64; 6]; 7] = [
    [0.0; 6],
    [1.0 / 5.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];

/// Dormand–Prince error weights `b − b̂` over the seven stages.
const DP_E: [f64; 7] = [
    71.0 / 57600.0,
    0.0,
    -71.0 / 16695.0,
    71.0 / 1920.0,
    -17253.0 / 339200.0,
    22.0 / 525.0,
    -1.0 / 40.0,
];

/// Shampine's (1986) 4th-order continuous extension of Dormand–Prince, in Hairer's DOPRI5 form.
const DP_D: [f64; 7] = [
    -12715105075.0 / 11282082432.0,
    0.0,
    87487479700.0 / 32700410799.0,
    -10690763975.0 / 1880347072.0,
    701980252875.0 / 199316789632.0,
    -1453857185.0 / 822651844.0,
    69997945.0 / 29380423.0,
];

impl<L: LinearSolver> Solver<L> {
    /// One fixed RK4 step on the grid `t_seg0 + k·step` of the current segment (the last step
    /// is shortened to end on the stop time).
    pub(crate) fn step_rk4<S>(
        &mut self,
        system: &mut S,
        step: f64,
    ) -> Result<StepOk, StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        if self.stats.steps >= self.st.max_steps {
            return Err(StepError::MaxStepsExceeded);
        }
        let (t0, i, t) = (self.st.seg_t0, self.st.seg_steps, self.st.t);
        let (t_new, last) = match self.st.stop {
            Some(stop) => {
                let span = stop - t0;
                let n_steps = ((span / step) * (1.0 - 1e-12)).ceil().max(1.0) as u64;
                if i + 1 >= n_steps {
                    (stop, true)
                } else {
                    (t0 + (i + 1) as f64 * step, false)
                }
            }
            None => (t0 + (i + 1) as f64 * step, false),
        };
        let h = t_new - t;
        self.st.has_step = false;
        self.stats.steps += 1;
        match self.rk4_step(system, t, h) {
            Ok(()) => {}
            Err(StepFail::Rhs(e)) => return Err(StepError::RhsFailed(e)),
            Err(_) => return Err(StepError::NonFinite),
        }
        if !all_finite(&self.y_new) || !all_finite(&self.f_new) {
            return Err(StepError::NonFinite);
        }
        self.stats.accepted += 1;
        self.accept(t, h, t_new);
        self.st.seg_steps += 1;
        self.st.h_next = Some(step);
        if last {
            self.st.stop = None;
            return Ok(StepOk::ReachedStop);
        }
        Ok(StepOk::Stepped)
    }

    pub(crate) fn rk4_step<S>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
    ) -> Result<(), StepFail<S::Error>>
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
    pub(crate) fn dopri5_step<S>(
        &mut self,
        system: &mut S,
        t: f64,
        h: f64,
    ) -> Result<f64, StepFail<S::Error>>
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
        accumulate(&mut self.err, h, &DP_E[..6], &self.stages, n);
        self.checked_error_norm()
    }

    /// `d₅ = h Σ dᵢkᵢ` of Shampine's extension for the last step (k₇ = f at the step end) in
    /// `dense[..n]`.
    pub(crate) fn prepare_dense_dopri(&mut self, h: f64) {
        let n = self.n;
        // After the accepted step, f(t_new, y_new) = k₇ is in `f`.
        for i in 0..n {
            self.dense[i] = h * DP_D[6] * self.f[i];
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
}
