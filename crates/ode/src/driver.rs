//! The whole-interval driver: [`integrate`] and [`Solver::run`], built on the stepping core.
//! It delivers an exact record grid through the methods' dense output and restarts at the
//! system's breakpoints.

use std::ops::ControlFlow;

use crate::linear::LinearSolver;
use crate::options::{Method, Options};
use crate::solver::{Solver, Stats};
use crate::stepper::{RestartStep, StepError, StepOk};
use crate::{IntegrateError, OdeSystem};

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

impl<E> From<StepError<E>> for Status<E> {
    /// The run status a failed step ends a run with ([`StepError::Setup`] and
    /// [`StepError::Uninitialised`], which a run reports before stepping, map to
    /// [`Status::NonFinite`]).
    fn from(e: StepError<E>) -> Self {
        match e {
            StepError::RhsFailed(e) => Status::RhsFailed(e),
            StepError::SingularMatrix => Status::SingularMatrix,
            StepError::StepSizeUnderflow { h } => Status::StepSizeUnderflow { h },
            StepError::MaxStepsExceeded => Status::MaxStepsExceeded,
            StepError::NonFinite | StepError::Setup(_) | StepError::Uninitialised => {
                Status::NonFinite
            }
        }
    }
}

/// Integrates `system` from `t0` to `t_end` starting at `y0`, calling `observer(t, y)` on the
/// record grid (see [`OptionsBuilder::record_interval`](crate::OptionsBuilder::record_interval)).
///
/// Builds a [`Solver`] with a [`DenseLu`](crate::DenseLu) and runs it; reuse a [`Solver`] to
/// avoid reallocating the work arrays between runs.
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

impl<L: LinearSolver> Solver<L> {
    /// Integrates `system` on `[t0, t_end]` from `y0`; see [`integrate`]. Calls `observer` at
    /// `t0` and then on the record grid (or after every accepted step when no record interval
    /// is set). At every [`OdeSystem::next_breakpoint`] inside the interval the solver stops
    /// exactly and restarts with [`RestartStep::Estimate`]. Counters restart at zero.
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
        match self.init_core(system, t0, y0) {
            Ok(()) => {}
            Err(StepError::Setup(e)) => return Err(e),
            Err(e) => return Ok(self.outcome(e.into())),
        }
        let mut grid = Grid::new(t0, t_end, self.opts.record_interval());
        if grid.has_points() {
            grid.k_next = 1;
        }
        if observer(t0, &self.y).is_break() {
            return Ok(self.outcome(Status::Interrupted));
        }
        loop {
            let t = self.st.t;
            if t >= t_end {
                return Ok(self.outcome(Status::Completed));
            }
            if self.st.stop.is_none() {
                let seg_end = system
                    .next_breakpoint(t)
                    .filter(|&b| b > t && b < t_end)
                    .unwrap_or(t_end);
                self.st.stop = Some(seg_end);
            }
            let reached = match self.step_core(system) {
                Ok(r) => r == StepOk::ReachedStop,
                Err(StepError::Setup(e)) => return Err(e),
                Err(e) => return Ok(self.outcome(e.into())),
            };
            if self.deliver(&mut grid, &mut observer) {
                // The observer stopped at a record point: report that point.
                return Ok(Outcome {
                    status: Status::Interrupted,
                    t: grid.last_delivered,
                    y: self.out.clone(),
                    last_step: self.st.h_last,
                    stats: self.stats,
                });
            }
            if reached && self.st.t < t_end {
                // A breakpoint: start a new segment from the current state.
                let t = self.st.t;
                match self.begin_segment(system, t, None, RestartStep::Estimate) {
                    Ok(()) => {}
                    Err(StepError::Setup(e)) => return Err(e),
                    Err(e) => return Ok(self.outcome(e.into())),
                }
            }
        }
    }

    fn outcome<E>(&self, status: Status<E>) -> Outcome<E> {
        Outcome {
            status,
            t: self.st.t,
            y: self.y.clone(),
            last_step: self.st.h_last,
            stats: self.stats,
        }
    }

    /// Delivers the record points in `(t_prev, t]` of the last step (or the step end when there
    /// is no grid). Returns `true` when the observer asked to stop.
    fn deliver<O>(&mut self, grid: &mut Grid, observer: &mut O) -> bool
    where
        O: FnMut(f64, &[f64]) -> ControlFlow<()>,
    {
        let (t_new, h) = (self.st.t, self.st.h_last);
        if grid.dt.is_none() {
            self.out.copy_from_slice(&self.y);
            grid.last_delivered = t_new;
            return observer(t_new, &self.out).is_break();
        }
        let snap = 1e-9 * h;
        let mut out = std::mem::take(&mut self.out);
        let mut stop = false;
        while grid.k_next <= grid.k_last {
            let tk = grid.time(grid.k_next);
            if tk > t_new + snap {
                break;
            }
            if self.interpolate_core(tk, &mut out).is_err() {
                // Unreachable: tk lies in the last step. Deliver the step end rather than panic.
                out.copy_from_slice(&self.y);
            }
            grid.k_next += 1;
            grid.last_delivered = tk;
            if observer(tk, &out).is_break() {
                stop = true;
                break;
            }
        }
        self.out = out;
        stop
    }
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
