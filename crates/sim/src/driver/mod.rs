//! The one run driver: every command (run, compare, microgrid, envelope,
//! eavesdrop, sweep) integrates through [`drive`].
//!
//! One stepper ([`paboc_ode::Stepper`]) per run advances the model step by
//! step. Segments end at the model's breakpoints
//! ([`OdeSystem::next_breakpoint`], e.g. attack onsets), where the stepper
//! lands exactly and restarts with a fresh step-size estimate
//! ([`RestartStep::Estimate`]: bit for bit what a solver rebuilt at the
//! breakpoint would do), so no step straddles a jump. Rows are recorded on the
//! grid t₀ + kΔ (and at the end time) from the method's dense output.
//!
//! After every accepted step the driver checks, in this order: the stop flag
//! (a signal handler's; the run ends within one step, status `interrupted`,
//! with a last row at the current time), the state against the blow-up bound
//! and for non-finite values (the run ends *before* such a state is
//! recorded), then each [`Probe`]'s per-step hook (run-time diagnostics such
//! as [`StallProbe`]). At record times each probe's [`Probe::record`] runs
//! (metrics, recorders, [`PrecisionProbe`]); any probe may end the run with a
//! status.
//!
//! References: the stepping interface follows diffsol's `OdeSolverMethod`;
//! probes follow argmin's observers (<https://argmin-rs.org>).

mod probes;

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde::Serialize;

pub use probes::{PrecisionProbe, StallProbe};

use crate::SimError;
use crate::integrate::{
    AutoLu, LinearChoice, Method, OdeSystem, Options, RestartStep, Solver, Stats, StepError, StepOk,
};

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RunStatus {
    /// Reached the end time.
    Completed,
    /// Some state exceeded the blow-up bound (the state that did is not recorded).
    BlowUp {
        /// The bound.
        bound: f64,
        /// Index of the offending state in the layout.
        state: usize,
    },
    /// The state, its derivative or a measured quantity became non-finite
    /// (e.g. exp(ϑ) overflow); nothing non-finite is recorded.
    NonFinite {
        /// What the integrator or the model reported.
        message: String,
    },
    /// Stopped on request (Ctrl-C, SIGTERM, a stop flag).
    Interrupted,
    /// The step budget was used up.
    MaxSteps,
    /// The step size fell below round-off.
    StepSizeUnderflow {
        /// The step size.
        h: f64,
    },
    /// The integrator crawled: simulated time advanced slower than the
    /// floor (simulated seconds per wall second) over the last window.
    Stalled {
        /// Simulated seconds per wall second measured.
        rate: f64,
        /// The floor.
        floor: f64,
        /// Mean step size over the window (s).
        mean_step: f64,
        /// What to change, when the driver knows (e.g. `gains.beta_min`).
        hint: String,
    },
    /// From this time on the numbers are past f64's reach: the attack the
    /// compensator cancels is so large that its rounding error (ε·|γ|) is a
    /// stated fraction of the hull of the leaders' outputs.
    PrecisionLost {
        /// Largest attack magnitude |γ| at that time.
        attack: f64,
        /// ε·|γ| relative to the hull radius.
        relative_error: f64,
        /// The fraction that was exceeded.
        threshold: f64,
    },
}

impl RunStatus {
    /// A one-line human description.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            RunStatus::Completed => "completed".to_owned(),
            RunStatus::BlowUp { bound, state } => {
                format!("stopped: state {state} exceeded the blow-up bound {bound:e}")
            }
            RunStatus::NonFinite { message } => format!("stopped: {message}"),
            RunStatus::Interrupted => "interrupted".to_owned(),
            RunStatus::MaxSteps => "stopped: step budget used up".to_owned(),
            RunStatus::StepSizeUnderflow { h } => format!("stopped: step size {h:e} underflowed"),
            RunStatus::Stalled {
                rate,
                floor,
                mean_step,
                hint,
            } => format!(
                "stalled: {rate:.3e} simulated s per wall s (floor {floor:.3e}), mean step {mean_step:.3e} s{}",
                if hint.is_empty() {
                    String::new()
                } else {
                    format!("; {hint}")
                }
            ),
            RunStatus::PrecisionLost {
                attack,
                relative_error,
                threshold,
            } => format!(
                "precision lost: attack magnitude {attack:.3e}, ε·|γ| = {relative_error:.3e} of the hull radius (threshold {threshold:.0e}); later values would be rounding noise"
            ),
        }
    }

    /// Whether the run reached its end time.
    #[must_use]
    pub fn is_completed(&self) -> bool {
        matches!(self, RunStatus::Completed)
    }

    /// Whether the status says the numbers cannot be trusted or the run
    /// could not go on for a reason the user should fix (stalled, precision
    /// lost); the CLI exits 1 on these.
    #[must_use]
    pub fn is_diagnostic_failure(&self) -> bool {
        matches!(
            self,
            RunStatus::Stalled { .. } | RunStatus::PrecisionLost { .. }
        )
    }

    fn from_step_error<E: std::fmt::Display>(e: StepError<E>, t: f64) -> RunStatus {
        match e {
            StepError::MaxStepsExceeded => RunStatus::MaxSteps,
            StepError::StepSizeUnderflow { h } => RunStatus::StepSizeUnderflow { h },
            StepError::SingularMatrix => RunStatus::NonFinite {
                message: format!("singular iteration matrix at t = {t}"),
            },
            StepError::RhsFailed(e) => RunStatus::NonFinite {
                message: format!("at t = {t}: {e}"),
            },
            StepError::NonFinite => RunStatus::NonFinite {
                message: format!("non-finite state at t = {t}"),
            },
            other => RunStatus::NonFinite {
                message: format!("at t = {t}: {other}"),
            },
        }
    }
}

/// What a probe tells the driver.
#[derive(Debug, Clone, PartialEq)]
pub enum Control {
    /// Go on.
    Continue,
    /// End the run with this status (files keep what was recorded).
    Stop(RunStatus),
}

/// One accepted step, as the per-step probes see it.
#[derive(Debug)]
pub struct StepInfo<'a> {
    /// End of the step.
    pub t: f64,
    /// Size of the step.
    pub h: f64,
    /// State at `t`.
    pub y: &'a [f64],
    /// Work counters so far.
    pub stats: &'a Stats,
    /// Wall time since the run started.
    pub elapsed: Duration,
    /// Start and end time of the run.
    pub span: (f64, f64),
}

/// Something that watches a run: metrics, recorders, progress, run-time
/// diagnostics. Every method has a default, so a probe implements only what
/// it needs.
pub trait Probe<M> {
    /// Called once before the first step with the initial state.
    ///
    /// # Errors
    /// A set-up failure (e.g. an output file that cannot be opened).
    fn start(&mut self, model: &M, t0: f64, y0: &[f64]) -> Result<(), SimError> {
        let _ = (model, t0, y0);
        Ok(())
    }

    /// A record time: `y` is the (interpolated) state at `t`, finite and
    /// within the blow-up bound.
    ///
    /// # Errors
    /// A failure that makes the run's data unusable (I/O, a model error).
    fn record(&mut self, model: &M, t: f64, y: &[f64]) -> Result<Control, SimError> {
        let _ = (model, t, y);
        Ok(Control::Continue)
    }

    /// After every accepted step (keep it cheap).
    fn step(&mut self, model: &M, info: &StepInfo<'_>) -> Control {
        let _ = (model, info);
        Control::Continue
    }

    /// Once at the end, with the outcome.
    ///
    /// # Errors
    /// A failure to complete the outputs.
    fn finish(&mut self, model: &M, outcome: &DriverOutcome) -> Result<(), SimError> {
        let _ = (model, outcome);
        Ok(())
    }
}

/// Integrator settings of one run.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverSettings {
    /// Method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step.
    pub max_step: Option<f64>,
    /// First step of the adaptive methods (and after each breakpoint).
    pub initial_step: Option<f64>,
    /// Step budget of the whole run.
    pub max_steps: u64,
    /// Record interval Δ.
    pub record_interval: f64,
    /// A state whose magnitude exceeds this ends the run.
    pub blow_up: f64,
    /// Linear solver of the stiff methods (`Auto`: by dimension, [`AutoLu::for_dim`]).
    pub linear: LinearChoice,
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct DriverOutcome {
    /// Why.
    pub status: RunStatus,
    /// Last recorded time (t₀ if nothing was recorded).
    pub t_reached: f64,
    /// Work counters of the whole run.
    pub stats: Stats,
    /// Linear solver of the stiff methods (`dense`, `sparse-lu`, `gmres`; built for every
    /// method, used only by the implicit ones).
    pub linear_solver: &'static str,
    /// Segments integrated (breakpoints + 1 when completed).
    pub segments: usize,
    /// Wall time of the integration alone: the step loop (steps, dense
    /// output at the record times, restarts at breakpoints) less the time
    /// spent in the probes' `record` and `step` hooks (metrics, recorders,
    /// diagnostics). The timer itself (two clock reads per record time and
    /// per step) is included.
    pub integration_wall: Duration,
}

/// Record times t₀ + kΔ; when 1/Δ is an integer n they are computed as
/// t₀ + k/n, so decimal grids (Δ = 0.01) give correctly rounded times.
#[derive(Debug, Clone, Copy)]
struct Grid {
    t0: f64,
    dt: f64,
    per_unit: Option<f64>,
}

impl Grid {
    fn new(t0: f64, dt: f64) -> Grid {
        let inv = 1.0 / dt;
        let per_unit = ((1.0..1e9).contains(&inv) && (inv - inv.round()).abs() <= 1e-9 * inv)
            .then(|| inv.round());
        Grid { t0, dt, per_unit }
    }
    fn at(&self, k: u64) -> f64 {
        #[allow(
            clippy::cast_precision_loss,
            reason = "record indices stay far below 2^53"
        )]
        let k = k as f64;
        match self.per_unit {
            Some(n) => self.t0 + k / n,
            None => self.t0 + k * self.dt,
        }
    }
}

/// Records (t, y) with every probe; returns a stop status if one asks.
fn record_all<M>(
    model: &M,
    probes: &mut [&mut dyn Probe<M>],
    t: f64,
    y: &[f64],
    outcome: &mut DriverOutcome,
    in_probes: &mut Duration,
) -> Result<Option<RunStatus>, SimError> {
    let entered = Instant::now();
    let mut stop_with = None;
    for p in probes.iter_mut() {
        if let Control::Stop(s) = p.record(model, t, y)? {
            stop_with.get_or_insert(s);
        }
    }
    outcome.t_reached = t;
    *in_probes += entered.elapsed();
    Ok(stop_with)
}

fn over_bound(y: &[f64], bound: f64) -> Option<(usize, bool)> {
    y.iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite() || v.abs() > bound)
        .map(|(k, v)| (k, v.is_finite()))
}

/// Integrates `model` from (t₀, y₀) to `t_end`, recording on the grid and
/// running the probes; see the module docs.
///
/// # Errors
/// Invalid settings, or a probe's error (I/O). A run that diverges, stalls
/// or is interrupted is not an error: see [`DriverOutcome::status`].
#[allow(clippy::too_many_lines, reason = "the one linear step loop")]
pub fn drive<M>(
    model: &mut M,
    t0: f64,
    y0: &[f64],
    t_end: f64,
    settings: &DriverSettings,
    probes: &mut [&mut dyn Probe<M>],
    stop: Option<&AtomicBool>,
) -> Result<DriverOutcome, SimError>
where
    M: OdeSystem,
    M::Error: std::fmt::Display,
{
    let started = Instant::now();
    let dim = model.dim();
    let dt = settings.record_interval;
    let grid = Grid::new(t0, dt);
    let eps_t = 1e-9 * dt;
    for p in probes.iter_mut() {
        p.start(model, t0, y0)?;
    }
    let loop_started = Instant::now();
    let mut outcome = DriverOutcome {
        status: RunStatus::Completed,
        t_reached: t0,
        stats: Stats::default(),
        segments: 1,
        linear_solver: AutoLu::choose(settings.linear, dim).name(),
        integration_wall: Duration::ZERO,
    };
    let mut in_probes = Duration::ZERO;
    let mut yb = y0.to_vec();
    // The initial state itself must be recordable.
    if let Some((k, _)) = over_bound(y0, settings.blow_up) {
        outcome.status = RunStatus::BlowUp {
            bound: settings.blow_up,
            state: k,
        };
        for p in probes.iter_mut() {
            p.finish(model, &outcome)?;
        }
        return Ok(outcome);
    }
    if let Some(s) = record_all(model, probes, t0, y0, &mut outcome, &mut in_probes)? {
        outcome.status = s;
        for p in probes.iter_mut() {
            p.finish(model, &outcome)?;
        }
        return Ok(outcome);
    }

    let mut opts = Options::builder()
        .rtol(settings.rtol)
        .atol(settings.atol)
        .max_steps(settings.max_steps.max(1));
    if let Some(h) = settings.max_step {
        opts = opts.h_max(h);
    }
    let fixed_step = matches!(settings.method, Method::Rk4 { .. });
    let mut seg_end = model
        .next_breakpoint(t0)
        .filter(|&b| b < t_end)
        .unwrap_or(t_end);
    if let (Some(h), false) = (settings.initial_step, fixed_step) {
        opts = opts.h0(h.min(seg_end - t0));
    }
    let opts = opts.build()?;
    // Dense LU for small loops, faer's sparse LU on the Jacobian pattern for large ones,
    // ILU(0)-GMRES for very large ones (or what the settings name).
    let solver = Solver::with_linear_solver(
        settings.method,
        dim,
        &opts,
        AutoLu::choose(settings.linear, dim),
    )?;
    let mut stepper = match solver.init(&mut *model, t0, y0) {
        Ok(s) => s,
        Err(StepError::Setup(e)) => return Err(e.into()),
        Err(e) => {
            outcome.status = RunStatus::from_step_error(e, t0);
            for p in probes.iter_mut() {
                p.finish(model, &outcome)?;
            }
            return Ok(outcome);
        }
    };
    stepper.set_stop_time(seg_end)?;
    let mut k_next: u64 = 1;
    let mut t_rec = grid.at(1).min(t_end);
    'run: loop {
        let step = stepper.step();
        let t = stepper.t();
        let reached_stop = match step {
            Ok(StepOk::ReachedStop) => true,
            Ok(_) => false,
            Err(e) => {
                outcome.status = RunStatus::from_step_error(e, t);
                break 'run;
            }
        };
        if stop.is_some_and(|s| s.load(Ordering::Relaxed)) {
            // A last, off-grid row at the current time.
            yb.copy_from_slice(stepper.y());
            if over_bound(&yb, settings.blow_up).is_none() && t > outcome.t_reached + eps_t {
                let m: &M = stepper.system();
                let _ = record_all(m, probes, t, &yb, &mut outcome, &mut in_probes)?;
            }
            outcome.status = RunStatus::Interrupted;
            break 'run;
        }
        let blown = over_bound(stepper.y(), settings.blow_up);
        // Record the grid points inside the step (all of them, or those before a blow-up).
        while t_rec <= t + eps_t {
            stepper.interpolate(t_rec.min(t), &mut yb)?;
            if let Some((k, finite)) = over_bound(&yb, settings.blow_up) {
                outcome.status = if finite {
                    RunStatus::BlowUp {
                        bound: settings.blow_up,
                        state: k,
                    }
                } else {
                    RunStatus::NonFinite {
                        message: format!("non-finite state {k} at t = {t_rec}"),
                    }
                };
                break 'run;
            }
            let m: &M = stepper.system();
            if let Some(s) = record_all(m, probes, t_rec, &yb, &mut outcome, &mut in_probes)? {
                outcome.status = s;
                break 'run;
            }
            if t_rec >= t_end {
                break;
            }
            k_next += 1;
            t_rec = grid.at(k_next);
            if t_rec > t_end - eps_t {
                t_rec = t_end;
            }
        }
        if let Some((k, finite)) = blown {
            outcome.status = if finite {
                RunStatus::BlowUp {
                    bound: settings.blow_up,
                    state: k,
                }
            } else {
                RunStatus::NonFinite {
                    message: format!("non-finite state {k} at t = {t}"),
                }
            };
            break 'run;
        }
        let info = StepInfo {
            t,
            h: stepper.last_step_size(),
            y: stepper.y(),
            stats: stepper.stats(),
            elapsed: started.elapsed(),
            span: (t0, t_end),
        };
        let m: &M = stepper.system();
        let entered = Instant::now();
        let stopped = probes.iter_mut().find_map(|p| match p.step(m, &info) {
            Control::Stop(s) => Some(s),
            Control::Continue => None,
        });
        in_probes += entered.elapsed();
        if let Some(s) = stopped {
            outcome.status = s;
            break 'run;
        }
        if reached_stop {
            if seg_end >= t_end {
                break 'run;
            }
            // A breakpoint: restart there as a fresh solver would.
            let b = seg_end;
            yb.copy_from_slice(stepper.y());
            seg_end = stepper
                .system()
                .next_breakpoint(b)
                .filter(|&c| c < t_end)
                .unwrap_or(t_end);
            let first = match (settings.initial_step, fixed_step) {
                (Some(h), false) => RestartStep::Given(h.min(seg_end - b)),
                _ => RestartStep::Estimate,
            };
            if let Err(e) = stepper.restart(b, &yb, first) {
                if let StepError::Setup(e) = e {
                    return Err(e.into());
                }
                outcome.status = RunStatus::from_step_error(e, b);
                break 'run;
            }
            stepper.set_stop_time(seg_end)?;
            outcome.segments += 1;
        }
    }
    outcome.stats = *stepper.stats();
    outcome.integration_wall = loop_started.elapsed().saturating_sub(in_probes);
    drop(stepper);
    for p in probes.iter_mut() {
        p.finish(model, &outcome)?;
    }
    Ok(outcome)
}
