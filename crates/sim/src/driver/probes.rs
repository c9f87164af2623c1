//! Run-time diagnostics as probes of the driver.

use std::time::Duration;

use super::{Control, Probe, RunStatus, StepInfo};
use crate::SimError;
use crate::closed_loop::ClosedLoop;

/// What to change when a run crawls at time t.
type HintFn = Box<dyn Fn(f64) -> String + Send>;
/// Where a crawl warning goes.
type WarnFn = Box<dyn FnMut(&str) + Send>;

/// Stops a run that crawls: every `window` of wall time it measures the
/// simulated time advanced per wall second; below `floor` the run ends with
/// [`RunStatus::Stalled`]. Before that, when the mean step falls below
/// 10⁻⁷ of the run's span it calls the warning sink once (a crawl the user
/// should know about while it happens).
///
/// The default floor is span/600 simulated seconds per wall second: a run
/// that, at its current pace, would need more than ten minutes. Set it to 0
/// to disable the stop (large networks that are legitimately slow).
pub struct StallProbe {
    floor: Option<f64>,
    window: Duration,
    hint: Option<HintFn>,
    warn: Option<WarnFn>,
    warned: bool,
    last: Option<(Duration, f64, u64)>,
}

impl std::fmt::Debug for StallProbe {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StallProbe")
            .field("floor", &self.floor)
            .field("window", &self.window)
            .finish_non_exhaustive()
    }
}

impl Default for StallProbe {
    fn default() -> Self {
        StallProbe::new(None)
    }
}

impl StallProbe {
    /// A stall probe with the given floor (simulated s per wall s; `None`:
    /// span/600), a 5 s window, no hint, no warning sink.
    #[must_use]
    pub fn new(floor: Option<f64>) -> StallProbe {
        StallProbe {
            floor,
            window: Duration::from_secs(5),
            hint: None,
            warn: None,
            warned: false,
            last: None,
        }
    }

    /// The wall-time window over which the pace is measured.
    #[must_use]
    pub fn window(mut self, window: Duration) -> StallProbe {
        self.window = window;
        self
    }

    /// What to change when the run crawls at time t (e.g. "β(t) = 1e-9:
    /// raise gains.beta_min"; an empty string when nothing is known).
    #[must_use]
    pub fn hint(mut self, hint: impl Fn(f64) -> String + Send + 'static) -> StallProbe {
        self.hint = Some(Box::new(hint));
        self
    }

    /// Where the crawl warning goes (e.g. stderr).
    #[must_use]
    pub fn on_warning(mut self, sink: impl FnMut(&str) + Send + 'static) -> StallProbe {
        self.warn = Some(Box::new(sink));
        self
    }
}

impl<M> Probe<M> for StallProbe {
    fn step(&mut self, _model: &M, info: &StepInfo<'_>) -> Control {
        let (t0, t1) = info.span;
        let Some((w0, s0, n0)) = self.last else {
            self.last = Some((info.elapsed, info.t, info.stats.steps));
            return Control::Continue;
        };
        let dw = info.elapsed.saturating_sub(w0);
        if dw < self.window {
            return Control::Continue;
        }
        self.last = Some((info.elapsed, info.t, info.stats.steps));
        let advanced = info.t - s0;
        let steps = info.stats.steps.saturating_sub(n0).max(1);
        #[allow(
            clippy::cast_precision_loss,
            reason = "step counts stay far below 2^53"
        )]
        let mean_step = advanced / steps as f64;
        let rate = advanced / dw.as_secs_f64();
        let span = t1 - t0;
        let hint = self.hint.as_ref().map_or_else(String::new, |h| h(info.t));
        if !self.warned && mean_step < 1e-7 * span {
            self.warned = true;
            if let Some(w) = self.warn.as_mut() {
                w(&format!(
                    "the integrator is crawling at t = {:.4} s: mean step {mean_step:.3e} s over the last {:.0} s ({rate:.3e} simulated s per wall s){}",
                    info.t,
                    dw.as_secs_f64(),
                    if hint.is_empty() {
                        String::new()
                    } else {
                        format!("; {hint}")
                    }
                ));
            }
        }
        let floor = self.floor.unwrap_or(span / 600.0);
        if floor > 0.0 && rate < floor {
            return Control::Stop(RunStatus::Stalled {
                rate,
                floor,
                mean_step,
                hint,
            });
        }
        Control::Continue
    }
}

/// Ends a run whose numbers pass f64's reach: the compensator cancels the
/// attack γ, so the control input carries a rounding error of about ε·|γ|;
/// when that exceeds `threshold` times the radius of the hull of the
/// leaders' outputs, containment can no longer be resolved and the run ends
/// with [`RunStatus::PrecisionLost`] at that record time.
///
/// The default threshold is 10⁻³.
#[derive(Debug, Clone)]
pub struct PrecisionProbe {
    threshold: f64,
    act: Vec<f64>,
    obs: Vec<f64>,
    yr: Vec<f64>,
}

impl Default for PrecisionProbe {
    fn default() -> Self {
        PrecisionProbe::new(crate::precision::PRECISION_THRESHOLD)
    }
}

impl PrecisionProbe {
    /// A probe with this threshold (a fraction of the hull radius).
    #[must_use]
    pub fn new(threshold: f64) -> PrecisionProbe {
        PrecisionProbe {
            threshold,
            act: Vec::new(),
            obs: Vec::new(),
            yr: Vec::new(),
        }
    }
}

impl Probe<ClosedLoop> for PrecisionProbe {
    fn start(&mut self, model: &ClosedLoop, _t0: f64, _y0: &[f64]) -> Result<(), SimError> {
        let lay = model.layout();
        let m = (0..lay.n_followers)
            .map(|i| model.n_inputs(i))
            .max()
            .unwrap_or(0);
        self.act = vec![0.0; m];
        self.obs = vec![0.0; lay.l];
        self.yr = vec![0.0; model.output_dim()];
        Ok(())
    }

    fn record(&mut self, model: &ClosedLoop, t: f64, y: &[f64]) -> Result<Control, SimError> {
        let lay = model.layout();
        let mut attack = 0.0_f64;
        for i in 0..lay.n_followers {
            let mi = model.n_inputs(i);
            model.attack_values(i, t, &mut self.act[..mi], &mut self.obs);
            for v in self.act[..mi].iter().chain(&self.obs) {
                attack = attack.max(v.abs());
            }
        }
        if attack == 0.0 {
            return Ok(Control::Continue);
        }
        let r = model.exosystem().r();
        let mut radius = 0.0_f64;
        for k in 0..lay.n_leaders {
            let xr = &y[lay.leader_range(k)];
            for (a, out) in self.yr.iter_mut().enumerate() {
                *out = (0..xr.len()).map(|b| r[(a, b)] * xr[b]).sum();
            }
            radius = radius.max(paboc_numeric::norm2(&self.yr));
        }
        let relative_error = crate::precision::relative_rounding_error(attack, radius);
        if relative_error > self.threshold {
            return Ok(Control::Stop(RunStatus::PrecisionLost {
                attack,
                relative_error,
                threshold: self.threshold,
            }));
        }
        Ok(Control::Continue)
    }
}
