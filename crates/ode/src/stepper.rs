//! The stepping API: a [`Stepper`] owns a [`Solver`] and the system, advances one accepted step
//! per [`Stepper::step`], stops exactly on a stop time, interpolates inside the last step and
//! restarts after a discontinuity without reallocating.
//!
//! References: the interface follows diffsol's `OdeSolverMethod` (`step`, `set_stop_time`,
//! `interpolate`), <https://github.com/martinjrobins/diffsol>.

use crate::linear::{DenseLu, LinearSolver};
use crate::options::Method;
use crate::solver::{Solver, Stats};
use crate::{IntegrateError, OdeSystem};

/// Why [`Stepper::step`] returned successfully.
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepOk {
    /// One step was accepted; the stop time (if any) lies ahead.
    Stepped,
    /// The stepper stands exactly on the stop time (the step was shortened to land on it, or
    /// the stepper was already there). The stop time is then cleared.
    ReachedStop,
}

/// Why [`Stepper::step`] (or [`Solver::init`] / [`Stepper::restart`]) failed. The stepper keeps
/// the last accepted state ([`Stepper::t`], [`Stepper::y`]).
#[non_exhaustive]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum StepError<E> {
    /// Invalid set-up or arguments (dimensions, non-finite state, options).
    #[error(transparent)]
    Setup(#[from] IntegrateError),
    /// The system reported an error.
    #[error("right-hand side failed: {0}")]
    RhsFailed(E),
    /// Trial states or derivatives stayed non-finite after repeated step reductions (or
    /// `f(t, y)` is not finite at the start of a segment).
    #[error("non-finite state or derivative")]
    NonFinite,
    /// `I/(hγ) − J` stayed singular after repeated step reductions.
    #[error("iteration matrix I/(h*gamma) - J stayed singular")]
    SingularMatrix,
    /// The step size fell below `16·ε·|t|`.
    #[error("step size underflow (h = {h})")]
    StepSizeUnderflow {
        /// The rejected step size.
        h: f64,
    },
    /// The budget of attempted steps ([`Stepper::set_max_steps`]) is used up; raise it to go on.
    #[error("step budget exhausted")]
    MaxStepsExceeded,
    /// The last [`Solver::init`] or [`Stepper::restart`] failed: restart before stepping.
    #[error("no valid state: the last init or restart failed")]
    Uninitialised,
}

/// The first step size after [`Stepper::restart`].
#[non_exhaustive]
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RestartStep {
    /// Keep the step size (and the controller's memory) proposed by the last accepted step;
    /// estimate one if there is none.
    Keep,
    /// Start as a freshly built solver would: the option `h0` if set, otherwise Hairer's
    /// starting-step estimate (one extra evaluation), with a fresh PI controller. A restart with
    /// `Estimate` reproduces bit for bit a new [`Solver`] run from the same `(t, y)`.
    Estimate,
    /// Start with this step size (`> 0`) and a fresh PI controller.
    Given(f64),
}

impl<L: LinearSolver> Solver<L> {
    /// Starts stepping `system` from `(t0, y0)`: calls [`OdeSystem::begin_segment`], evaluates
    /// `f(t0, y0)` and returns the [`Stepper`] that owns the solver and the system (pass
    /// `&mut system` to keep ownership). Counters start at zero, no stop time is set and the
    /// step budget is the option `max_steps`.
    ///
    /// # Errors
    /// [`StepError::Setup`] for a dimension mismatch or a non-finite `t0`/`y0`;
    /// [`StepError::RhsFailed`] / [`StepError::NonFinite`] when `f(t0, y0)` fails.
    pub fn init<S: OdeSystem>(
        mut self,
        mut system: S,
        t0: f64,
        y0: &[f64],
    ) -> Result<Stepper<S, L>, StepError<S::Error>> {
        self.init_core(&mut system, t0, y0)?;
        Ok(Stepper {
            solver: self,
            system,
        })
    }
}

/// A [`Solver`] bound to a system and a current state; see the crate docs for an example.
///
/// Between two calls of [`step`](Self::step) the last step `[t_prev, t]` can be interpolated
/// ([`interpolate`](Self::interpolate)); `y()` is the state at `t`.
#[derive(Debug)]
pub struct Stepper<S: OdeSystem, L: LinearSolver = DenseLu> {
    solver: Solver<L>,
    system: S,
}

impl<S: OdeSystem, L: LinearSolver> Stepper<S, L> {
    /// Advances one accepted step (rejected attempts are retried internally), never past the
    /// stop time.
    ///
    /// # Errors
    /// See [`StepError`]; the state stays at the last accepted step, and
    /// [`interpolate`](Self::interpolate) then only serves `t()`.
    pub fn step(&mut self) -> Result<StepOk, StepError<S::Error>> {
        self.solver.step_core(&mut self.system)
    }

    /// Makes the solver land exactly on `t_stop` (`≥ t()`): the step that would pass it is
    /// shortened (a step within 1 % of it is stretched onto it) and [`step`](Self::step)
    /// returns [`StepOk::ReachedStop`] there. Replaces any previous stop time.
    ///
    /// # Errors
    /// [`IntegrateError::InvalidStopTime`] when `t_stop` is not finite or lies before `t()`.
    pub fn set_stop_time(&mut self, t_stop: f64) -> Result<(), IntegrateError> {
        let t = self.solver.st.t;
        if !(t_stop.is_finite() && t_stop >= t) {
            return Err(IntegrateError::InvalidStopTime { stop: t_stop, t });
        }
        self.solver.st.stop = Some(t_stop);
        Ok(())
    }

    /// Removes the stop time.
    pub fn clear_stop_time(&mut self) {
        self.solver.st.stop = None;
    }

    /// The stop time, if one is set.
    pub fn stop_time(&self) -> Option<f64> {
        self.solver.st.stop
    }

    /// Dense output at `t ∈ [t_prev(), t()]` into `out` (length `n`), with the method's
    /// interpolant (cubic Hermite for RK4 and ROS34PW2, Shampine's 4th-order extension for
    /// DOPRI5, RODAS's own for RODAS4, the interpolating polynomial of the history for BDF). Within `10⁻⁹·h` of `t()` the state itself is returned,
    /// so a grid point on the step end is bitwise `y()`.
    ///
    /// # Errors
    /// [`IntegrateError::InterpolationOutOfRange`] outside the last step (after `init`,
    /// `restart` or a failed step only `t()` itself is served);
    /// [`IntegrateError::DimensionMismatch`] for a wrong `out` length.
    pub fn interpolate(&mut self, t: f64, out: &mut [f64]) -> Result<(), IntegrateError> {
        self.solver.interpolate_core(t, out)
    }

    /// Continues from a new state `(t, y)` after a discontinuity of the right-hand side: calls
    /// [`OdeSystem::begin_segment`], re-reads the sparsity pattern and autonomy, discards the
    /// Jacobian and its LU, evaluates `f(t, y)` and applies `step` to the first step size.
    /// Counters, the step budget and the work arrays are kept; a stop time before `t` is
    /// cleared. With [`RestartStep::Estimate`] the continuation is bit for bit what a freshly
    /// built solver would compute from `(t, y)`.
    ///
    /// # Errors
    /// [`StepError::Setup`] for a wrong length or non-finite `t`/`y`;
    /// [`StepError::RhsFailed`] / [`StepError::NonFinite`] when `f(t, y)` fails (the stepper
    /// then needs another restart before it can step).
    pub fn restart(
        &mut self,
        t: f64,
        y: &[f64],
        step: RestartStep,
    ) -> Result<(), StepError<S::Error>> {
        if !t.is_finite() {
            return Err(StepError::Setup(IntegrateError::InvalidInterval {
                t0: t,
                t_end: t,
            }));
        }
        self.solver.check_state(y).map_err(StepError::Setup)?;
        self.solver
            .begin_segment(&mut self.system, t, Some(y), step)
    }

    /// Current time (end of the last accepted step).
    pub fn t(&self) -> f64 {
        self.solver.st.t
    }

    /// Start of the last accepted step (`= t()` after `init`/`restart`).
    pub fn t_prev(&self) -> f64 {
        if self.solver.st.has_step {
            self.solver.st.t_prev
        } else {
            self.solver.st.t
        }
    }

    /// State at `t()`.
    pub fn y(&self) -> &[f64] {
        &self.solver.y
    }

    /// `f(t(), y())` (BDF: the corrector's value of it, exact to the Newton tolerance; no extra
    /// evaluation is spent).
    pub fn dy(&self) -> &[f64] {
        &self.solver.f
    }

    /// Size of the last accepted step (`0` before the first).
    pub fn last_step_size(&self) -> f64 {
        self.solver.st.h_last
    }

    /// Step size the next attempt will use before clipping to `h_max` and the stop time;
    /// `None` when it will be estimated at the next [`step`](Self::step).
    pub fn next_step_size(&self) -> Option<f64> {
        self.solver.st.h_next
    }

    /// Work counters since [`Solver::init`].
    pub fn stats(&self) -> &Stats {
        &self.solver.stats
    }

    /// Budget of attempted steps counted since [`Solver::init`] (`stats().steps`); reaching it
    /// makes [`step`](Self::step) fail with [`StepError::MaxStepsExceeded`].
    pub fn set_max_steps(&mut self, max_steps: u64) {
        self.solver.st.max_steps = max_steps;
    }

    /// The step budget.
    pub fn max_steps(&self) -> u64 {
        self.solver.st.max_steps
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.solver.method
    }

    /// The system.
    pub fn system(&self) -> &S {
        &self.system
    }

    /// The system, mutably (e.g. to switch a mode before a [`restart`](Self::restart)).
    pub fn system_mut(&mut self) -> &mut S {
        &mut self.system
    }

    /// The solver and the system, for reuse.
    pub fn into_parts(self) -> (Solver<L>, S) {
        (self.solver, self.system)
    }
}
