//! Running one protocol on one scenario: integrate, measure, record.
//!
//! Every record interval the run measures, for each follower i, the
//! neighbourhood bipartite output containment error e^s_{yᵢ} (the paper's
//! eq. 17) and the exact Euclidean distance of yᵢ to the convex hull of
//! {±y_r} (Wolfe's algorithm, [`crate::hull`]). Attack switching times are
//! integration breakpoints: the integrator stops at each one and restarts, so
//! no step straddles a jump of the attack signal.
//!
//! A diverging run is a valid result: it stops cleanly at the blow-up bound,
//! a non-finite state, an exp(ϑ) overflow or a stop request, and every file
//! keeps what was recorded up to that time.

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use paboc_regulator::FollowerDesign;
use serde::Serialize;

use crate::SimError;
use crate::closed_loop::{ClosedLoop, Layout};
use crate::hull::HullProjector;
use crate::integrate::{AutoLu, Method, Options, RosenbrockScheme, Solver, Stats, Status};
use crate::metrics::containment_error_output;
use crate::record::{
    ChannelSpec, CsvMcapRecorder, DataKind, McapExtras, MemoryRecorder, Progress, Recorder,
    RunMeta, units_block, write_json_atomic,
};
use crate::scenario::{IntegratorMethod, Protocol, Scenario};

/// Settings of one run beyond the scenario's.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Protocol.
    pub protocol: Protocol,
    /// End time (default: the scenario's).
    pub t_end: Option<f64>,
    /// Output directory for `metrics.csv`, `trajectory.csv`, `run.mcap`,
    /// `summary.json`; `None`: in memory only.
    pub out_dir: Option<PathBuf>,
    /// Record the full trajectory channel (in memory and on disk).
    pub trajectory: bool,
    /// Show a progress line on stderr (only after 1 s, only on a terminal
    /// unless forced: [`crate::record::set_progress_forced`]).
    pub progress: bool,
    /// Set from another thread (e.g. a Ctrl-C handler) to stop the run cleanly.
    pub stop: Option<Arc<AtomicBool>>,
    /// Integrator override (default: the scenario's `[integrator]` method).
    pub method: Option<Method>,
    /// Relative tolerance override (default: the scenario's).
    pub rtol: Option<f64>,
    /// Absolute tolerance override (default: the scenario's).
    pub atol: Option<f64>,
}

impl RunConfig {
    /// In-memory run of `protocol` with the scenario's settings.
    #[must_use]
    pub fn new(protocol: Protocol) -> RunConfig {
        RunConfig {
            protocol,
            t_end: None,
            out_dir: None,
            trajectory: true,
            progress: false,
            stop: None,
            method: None,
            rtol: None,
            atol: None,
        }
    }
}

/// Why a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum RunStatus {
    /// Reached the end time.
    Completed,
    /// Some state exceeded the scenario's blow-up bound.
    BlowUp {
        /// The bound.
        bound: f64,
        /// Index of the largest state in the layout.
        state: usize,
    },
    /// The state or its derivative became non-finite (e.g. exp(ϑ) overflow).
    NonFinite {
        /// What the integrator or the model reported.
        message: String,
    },
    /// Stopped on request (Ctrl-C).
    Interrupted,
    /// The step budget was used up.
    MaxSteps,
    /// The step size fell below round-off.
    StepSizeUnderflow {
        /// The step size.
        h: f64,
    },
}

impl RunStatus {
    /// The run status for an integrator outcome ending at `t` (the drivers'
    /// shared mapping; a driver's own stop reasons, such as the blow-up
    /// bound, come through [`Status::Interrupted`] and are its to supply).
    pub fn from_integrator<E: std::fmt::Display>(status: Status<E>, t: f64) -> RunStatus {
        match status {
            Status::Completed => RunStatus::Completed,
            Status::Interrupted => RunStatus::Interrupted,
            Status::NonFinite => RunStatus::NonFinite {
                message: format!("non-finite state at t = {t}"),
            },
            Status::SingularMatrix => RunStatus::NonFinite {
                message: format!("singular iteration matrix at t = {t}"),
            },
            Status::RhsFailed(e) => RunStatus::NonFinite {
                message: format!("at t = {t}: {e}"),
            },
            Status::StepSizeUnderflow { h } => RunStatus::StepSizeUnderflow { h },
            Status::MaxStepsExceeded => RunStatus::MaxSteps,
        }
    }

    /// A one-line human description.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            RunStatus::Completed => "completed".to_owned(),
            RunStatus::BlowUp { bound, .. } => {
                format!("stopped: a state exceeded the blow-up bound {bound:e}")
            }
            RunStatus::NonFinite { message } => format!("stopped: {message}"),
            RunStatus::Interrupted => "interrupted".to_owned(),
            RunStatus::MaxSteps => "stopped: step budget used up".to_owned(),
            RunStatus::StepSizeUnderflow { h } => format!("stopped: step size {h:e} underflowed"),
        }
    }
}

/// Maximum distance and error over a time window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhaseSummary {
    /// What the window is (`"before the attacks, t ∈ [0, 8] s"`, `"whole run"`).
    pub name: String,
    /// Window start.
    pub t0: f64,
    /// Window end.
    pub t1: f64,
    /// Rows recorded in the window.
    pub rows: usize,
    /// max over followers and recorded times of dist(yᵢ, Co{±y_r}).
    pub max_dist: Option<f64>,
    /// max over followers and recorded times of ‖e^s_{yᵢ}‖.
    pub max_esy_norm: Option<f64>,
}

/// The integrator's part of the summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntegratorSummary {
    /// Method name.
    pub method: String,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Work counters, summed over segments.
    pub stats: Stats,
    /// Number of segments (attack switching times are breakpoints).
    pub segments: usize,
}

/// What `summary.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub scenario_file: String,
    /// Protocol.
    pub protocol: Protocol,
    /// Why the run ended.
    pub status: RunStatus,
    /// Requested end time.
    pub t_end: f64,
    /// Last recorded time.
    pub t_reached: f64,
    /// Integrator settings and statistics.
    pub integrator: IntegratorSummary,
    /// Wall time of the integration and recording (s).
    pub wall_time_s: f64,
    /// Per-phase maxima (the scenario's phases, plus the whole run).
    pub phases: Vec<PhaseSummary>,
    /// dist(yᵢ, Co{±y_r}) at the last recorded time, per follower (in
    /// `summary.json`: `{"followers": [1, …], "values": [...]}`).
    #[serde(serialize_with = "crate::record::serialize_labelled_followers")]
    pub final_dist: Vec<f64>,
    /// What produced the run (also the MCAP file's metadata record).
    pub meta: RunMeta,
    /// Units of every recorded column and of the summary's quantities.
    pub units: serde_json::Value,
}

/// The result of a run.
#[derive(Debug)]
pub struct RunResult {
    /// The summary (also written as `summary.json`).
    pub summary: Summary,
    /// Everything recorded, in memory (channels `metrics` and, if enabled, `trajectory`).
    pub memory: MemoryRecorder,
    /// The layout of the state.
    pub layout: Layout,
}

impl RunResult {
    /// max dist over [t0, t1] (recorded rows with t0 ≤ t ≤ t1), over every follower.
    #[must_use]
    pub fn max_dist(&self, t0: f64, t1: f64) -> Option<f64> {
        window_max(&self.memory, "dist_", t0, t1).0
    }

    /// dist of every follower at the recorded time closest to `t`.
    #[must_use]
    pub fn dist_at(&self, t: f64) -> Option<Vec<f64>> {
        let ch = self.memory.channel("metrics")?;
        let k = nearest_row(ch.t.as_slice(), t)?;
        let n = self.layout.n_followers;
        Some(
            (1..=n)
                .filter_map(|i| ch.column(&format!("dist_{i}")).map(|c| c[k]))
                .collect(),
        )
    }
}

fn nearest_row(ts: &[f64], t: f64) -> Option<usize> {
    ts.iter()
        .enumerate()
        .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))
        .map(|(k, _)| k)
}

/// (max over columns starting with `prefix` and rows in [t0, t1], rows counted).
fn window_max(mem: &MemoryRecorder, prefix: &str, t0: f64, t1: f64) -> (Option<f64>, usize) {
    let Some(ch) = mem.channel("metrics") else {
        return (None, 0);
    };
    let rows: Vec<usize> = (0..ch.t.len())
        .filter(|&k| ch.t[k] >= t0 - 1e-12 && ch.t[k] <= t1 + 1e-12)
        .collect();
    let mut best: Option<f64> = None;
    for (c, name) in ch.spec.columns.iter().enumerate() {
        if !name.starts_with(prefix) {
            continue;
        }
        for &k in &rows {
            let v = ch.columns[c][k];
            // NaN (a non-finite output) counts as infinitely far.
            let v = if v.is_nan() { f64::INFINITY } else { v };
            best = Some(best.map_or(v, |b: f64| b.max(v)));
        }
    }
    (best, rows.len())
}

/// Measures e^s_y and the hull distance at record times, and writes rows.
struct Meter {
    model: ClosedLoop,
    hull: HullProjector,
    n: usize,
    m: usize,
    l: usize,
    z: usize,
    y_followers: Vec<f64>,
    y_leaders: Vec<f64>,
    esy: Vec<f64>,
    leaders_sent: Vec<f64>,
    followers_sent: Vec<f64>,
    u: Vec<f64>,
    /// γᵃᵢ, γᴼᴸᵢ and γ̂ᵢ of one follower (recorded in the trajectory).
    gamma_a: Vec<f64>,
    gamma_ol: Vec<f64>,
    gamma_hat: Vec<f64>,
    metrics_row: Vec<f64>,
    traj_row: Vec<f64>,
    trajectory: bool,
}

impl Meter {
    fn new(model: ClosedLoop, z: usize, trajectory: bool) -> Result<Meter, SimError> {
        let lay = model.layout().clone();
        let (n, m, l) = (lay.n_followers, lay.n_leaders, lay.l);
        let hull = HullProjector::new(z, 2 * m)?;
        let max_m = (0..n).map(|i| model.n_inputs(i)).max().unwrap_or(0);
        let mut meter = Meter {
            hull,
            n,
            m,
            l,
            z,
            y_followers: vec![0.0; n * z],
            y_leaders: vec![0.0; m * z],
            esy: vec![0.0; n * z],
            leaders_sent: vec![0.0; m * l],
            followers_sent: vec![0.0; n * l],
            u: vec![0.0; max_m],
            gamma_a: vec![0.0; max_m],
            gamma_ol: vec![0.0; l],
            gamma_hat: vec![0.0; max_m],
            metrics_row: vec![0.0; 2 * n],
            traj_row: Vec::new(),
            trajectory,
            model,
        };
        meter.traj_row = vec![0.0; meter.trajectory_columns().len()];
        Ok(meter)
    }

    fn metrics_columns(&self) -> Vec<String> {
        let mut c: Vec<String> = (1..=self.n).map(|i| format!("esy_norm_{i}")).collect();
        c.extend((1..=self.n).map(|i| format!("dist_{i}")));
        c
    }

    fn trajectory_columns(&self) -> Vec<String> {
        let lay = self.model.layout();
        let n = self.n;
        let mut c = Vec::new();
        for i in 0..n {
            for k in 0..lay.x_range(i).len() {
                c.push(format!("x_{}_{}", i + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.l {
                c.push(format!("zeta_{}_{}", i + 1, k + 1));
            }
        }
        c.extend((1..=n).map(|i| format!("theta_{i}")));
        c.extend((1..=n).map(|i| format!("rho_{i}")));
        for r in 0..self.m {
            for k in 0..self.l {
                c.push(format!("x_{}_{}", n + r + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.z {
                c.push(format!("y_{}_{}", i + 1, k + 1));
            }
        }
        for r in 0..self.m {
            for k in 0..self.z {
                c.push(format!("y_{}_{}", n + r + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.z {
                c.push(format!("esy_{}_{}", i + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.model.n_inputs(i) {
                c.push(format!("u_{}_{}", i + 1, k + 1));
            }
        }
        for r in 0..self.m {
            for k in 0..self.l {
                c.push(format!("sent_x_{}_{}", n + r + 1, k + 1));
            }
        }
        for i in 0..n {
            for k in 0..self.l {
                c.push(format!("sent_zeta_{}_{}", i + 1, k + 1));
            }
        }
        // The attacks and the compensator's estimate (crate::record::units).
        for (prefix, per) in [("gamma_a", false), ("gamma_ol", true), ("gamma_hat", false)] {
            for i in 0..n {
                let dim = if per { self.l } else { self.model.n_inputs(i) };
                for k in 0..dim {
                    c.push(format!("{prefix}_{}_{}", i + 1, k + 1));
                }
            }
        }
        c
    }

    /// Computes outputs, e^s_y and distances at (t, y) into the rows.
    fn measure(&mut self, t: f64, y: &[f64]) -> Result<(), SimError> {
        let lay = self.model.layout().clone();
        let (n, m, z) = (self.n, self.m, self.z);
        for i in 0..n {
            self.model
                .output(i, y, &mut self.y_followers[i * z..(i + 1) * z]);
        }
        let r_mat = self.model.exosystem().r();
        for r in 0..m {
            let xr = &y[lay.leader_range(r)];
            for a in 0..z {
                self.y_leaders[r * z + a] = (0..xr.len()).map(|b| r_mat[(a, b)] * xr[b]).sum();
            }
        }
        let graph = self.model.graph();
        for i in 0..n {
            containment_error_output(
                graph.in_neighbours(i),
                graph.pinning_of(i),
                i,
                &self.y_followers,
                &self.y_leaders,
                z,
                &mut self.esy[i * z..(i + 1) * z],
            )?;
            let e = &self.esy[i * z..(i + 1) * z];
            self.metrics_row[i] = e.iter().map(|v| v * v).sum::<f64>().sqrt();
            let yi = &self.y_followers[i * z..(i + 1) * z];
            self.metrics_row[n + i] = if yi.iter().chain(&self.y_leaders).all(|v| v.is_finite()) {
                self.hull
                    .symmetric_hull_distance(&self.y_leaders, yi)?
                    .distance
            } else {
                f64::NAN
            };
        }
        if self.trajectory {
            self.model
                .transmissions(t, y, &mut self.leaders_sent, &mut self.followers_sent)?;
            let mut k = 0;
            let mut push = |row: &mut Vec<f64>, vals: &[f64]| {
                row[k..k + vals.len()].copy_from_slice(vals);
                k += vals.len();
            };
            let row = &mut self.traj_row;
            push(row, &y[..lay.leaders]);
            push(row, &y[lay.leader_block()]);
            push(row, &self.y_followers);
            push(row, &self.y_leaders);
            push(row, &self.esy);
            for i in 0..n {
                let mi = self.model.n_inputs(i);
                self.model.control_of(i, t, y, &mut self.u[..mi])?;
                push(row, &self.u[..mi]);
            }
            push(row, &self.leaders_sent);
            push(row, &self.followers_sent);
            for i in 0..n {
                let mi = self.model.n_inputs(i);
                self.model
                    .attack_values(i, t, &mut self.gamma_a[..mi], &mut self.gamma_ol);
                push(row, &self.gamma_a[..mi]);
            }
            for i in 0..n {
                let mi = self.model.n_inputs(i);
                self.model
                    .attack_values(i, t, &mut self.gamma_a[..mi], &mut self.gamma_ol);
                push(row, &self.gamma_ol);
            }
            for i in 0..n {
                let mi = self.model.n_inputs(i);
                self.model
                    .compensation_of(i, t, y, &mut self.gamma_hat[..mi])?;
                push(row, &self.gamma_hat[..mi]);
            }
        }
        Ok(())
    }
}

/// Integrator method of a scenario.
#[must_use]
pub fn method_of(scenario: &Scenario) -> Method {
    match scenario.integrator.method {
        IntegratorMethod::Rosenbrock => Method::Rosenbrock(RosenbrockScheme::Ros34pw2),
        IntegratorMethod::Dopri5 => Method::Dopri5,
        IntegratorMethod::Rk4 => Method::Rk4 {
            step: scenario.integrator.step.unwrap_or(1e-3),
        },
    }
}

/// Runs one protocol on a scenario.
///
/// # Errors
/// Invalid set-up (a layer crate rejects the scenario, the output directory
/// cannot be written). A run that diverges is not an error: see
/// [`RunResult::summary`]'s status.
pub fn run(
    scenario: &Scenario,
    designs: &[FollowerDesign],
    cfg: &RunConfig,
) -> Result<RunResult, SimError> {
    let started = Instant::now();
    let mut model = ClosedLoop::new(scenario, designs, cfg.protocol)?;
    let layout = model.layout().clone();
    let t0 = scenario.simulation.t_start;
    let t_end = cfg.t_end.unwrap_or(scenario.simulation.t_end);
    if !(t_end.is_finite() && t_end > t0) {
        return Err(SimError::InvalidTime {
            what: "t_end",
            value: t_end,
            requirement: format!("> t_start = {t0}"),
        });
    }
    let dt = scenario.simulation.record_interval;
    let blow_up = scenario.simulation.blow_up;

    let method = cfg.method.unwrap_or_else(|| method_of(scenario));
    let rtol = cfg.rtol.unwrap_or(scenario.integrator.rtol);
    let atol = cfg.atol.unwrap_or(scenario.integrator.atol);
    let meta = RunMeta::new(&scenario.file, &scenario.source, method.name(), rtol, atol);
    let mut meter = Meter::new(model.clone(), scenario.output_dim(), cfg.trajectory)?;
    let mut channels = vec![ChannelSpec::new("metrics", meter.metrics_columns())];
    if cfg.trajectory {
        channels.push(ChannelSpec::new("trajectory", meter.trajectory_columns()));
    }
    let mut memory = MemoryRecorder::new();
    memory.start(&channels)?;
    let mut disk: Vec<Box<dyn Recorder>> = Vec::new();
    if let Some(dir) = &cfg.out_dir {
        std::fs::create_dir_all(dir).map_err(|e| SimError::Io {
            path: dir.clone(),
            message: e.to_string(),
        })?;
        // trajectory/metrics CSV and run.mcap from one formatting pass, written on a
        // background thread so the integration does not wait for the disk.
        disk.push(Box::new(
            CsvMcapRecorder::new(dir)
                .background(true)
                .mcap_extras(McapExtras::of_run(DataKind::Paper, &meta, &scenario.source)),
        ));
        write_scenario_copy(dir, &scenario.source)?;
    }
    for d in &mut disk {
        d.start(&channels)?;
    }

    // Segments between attack switching times.
    let mut cuts: Vec<f64> = Vec::new();
    let mut at = t0;
    while let Some(b) = model.next_breakpoint(at).filter(|&b| b < t_end) {
        cuts.push(b);
        at = b;
    }
    cuts.push(t_end);
    let mut progress = if cfg.progress {
        Some(Progress::new(
            format!("{} run", cfg.protocol.as_str()),
            t_end - t0,
        ))
    } else {
        None
    };

    let mut stats = Stats::default();
    let mut y = model.initial_state().to_vec();
    let mut a = t0;
    let mut last_t = f64::NEG_INFINITY;
    let mut status = RunStatus::Completed;
    let mut failure: Option<SimError> = None;
    let mut segments = 0;
    let mut steps_left = scenario.integrator.max_steps;
    for &b in &cuts {
        segments += 1;
        model.begin_segment(a, b);
        let mut opts = Options::builder()
            .rtol(rtol)
            .atol(atol)
            .max_steps(steps_left.max(1))
            .record_interval(dt);
        if let Some(h) = scenario.integrator.max_step {
            opts = opts.h_max(h);
        }
        if let (Some(h), false) = (
            scenario.integrator.step,
            matches!(method, Method::Rk4 { .. }),
        ) {
            opts = opts.h0(h.min(b - a));
        }
        let opts = opts.build()?;
        // Dense LU for small loops, faer's sparse LU on the Jacobian pattern for large ones.
        let mut solver =
            Solver::with_linear_solver(method, layout.dim, &opts, AutoLu::for_dim(layout.dim))?;
        let mut stop_reason: Option<RunStatus> = None;
        let outcome = solver.run(&mut model, a, b, &y, |t, ys| {
            // Segment boundaries are recorded once.
            if t <= last_t + 1e-9 * dt {
                return ControlFlow::Continue(());
            }
            if let Some((k, _)) = ys
                .iter()
                .enumerate()
                .find(|(_, v)| !v.is_finite() || v.abs() > blow_up)
            {
                stop_reason = Some(RunStatus::BlowUp {
                    bound: blow_up,
                    state: k,
                });
            }
            if let Err(e) = meter.measure(t, ys) {
                failure = Some(e);
                return ControlFlow::Break(());
            }
            let mut rec = |ch: usize, vals: &[f64]| -> Result<(), SimError> {
                memory.record(ch, t, vals)?;
                for d in &mut disk {
                    d.record(ch, t, vals)?;
                }
                Ok(())
            };
            let r = rec(0, &meter.metrics_row).and_then(|()| {
                if cfg.trajectory {
                    rec(1, &meter.traj_row)
                } else {
                    Ok(())
                }
            });
            if let Err(e) = r {
                failure = Some(e);
                return ControlFlow::Break(());
            }
            last_t = t;
            if let Some(p) = progress.as_mut() {
                p.update(t - t0);
            }
            if stop_reason.is_some() {
                return ControlFlow::Break(());
            }
            if cfg.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed)) {
                stop_reason = Some(RunStatus::Interrupted);
                return ControlFlow::Break(());
            }
            ControlFlow::Continue(())
        })?;
        stats += outcome.stats;
        steps_left = steps_left.saturating_sub(outcome.stats.steps);
        if let Some(e) = failure.take() {
            for d in &mut disk {
                let _ = d.finish();
            }
            return Err(e);
        }
        match RunStatus::from_integrator(outcome.status, outcome.t) {
            RunStatus::Completed => {}
            RunStatus::Interrupted => status = stop_reason.unwrap_or(RunStatus::Interrupted),
            other => status = other,
        }
        if status != RunStatus::Completed {
            break;
        }
        y = outcome.y;
        a = b;
    }
    if let Some(p) = progress.as_mut() {
        p.finish();
    }
    memory.finish()?;
    for d in &mut disk {
        d.finish()?;
    }

    let onset = scenario
        .attacks
        .iter()
        .map(|a| a.signal.window().0)
        .min_by(f64::total_cmp);
    let mut phases: Vec<PhaseSummary> = scenario
        .simulation
        .phases
        .iter()
        .map(|&[p0, p1]| phase(&memory, phase_name(p0, p1, onset), p0, p1))
        .collect();
    phases.push(phase(&memory, "whole run".to_owned(), t0, t_end));
    let final_dist = memory
        .channel("metrics")
        .map(|ch| {
            (1..=layout.n_followers)
                .filter_map(|i| {
                    ch.column(&format!("dist_{i}"))
                        .and_then(|c| c.last().copied())
                })
                .collect()
        })
        .unwrap_or_default();
    let summary = Summary {
        scenario: scenario.name.clone(),
        scenario_file: scenario.file.clone(),
        protocol: cfg.protocol,
        status,
        t_end,
        t_reached: if last_t.is_finite() { last_t } else { t0 },
        integrator: IntegratorSummary {
            method: method.name().to_owned(),
            rtol,
            atol,
            stats,
            segments,
        },
        wall_time_s: started.elapsed().as_secs_f64(),
        phases,
        final_dist,
        meta,
        units: units_block(DataKind::Paper, &channels, SUMMARY_UNITS),
    };
    if let Some(dir) = &cfg.out_dir {
        write_summary(dir, &summary)?;
    }
    Ok(RunResult {
        summary,
        memory,
        layout,
    })
}

/// Units of the quantities of `summary.json` (the `units.quantities` block).
const SUMMARY_UNITS: &[(&str, &str)] = &[
    ("t_end", "s"),
    ("t_reached", "s"),
    ("wall_time_s", "s"),
    ("phases.t0", "s"),
    ("phases.t1", "s"),
    ("phases.max_dist", "1"),
    ("phases.max_esy_norm", "1"),
    ("final_dist.values", "1"),
];

/// A phase's name from its window and the first attack onset.
fn phase_name(t0: f64, t1: f64, onset: Option<f64>) -> String {
    let span = format!("t ∈ [{t0}, {t1}] s");
    match onset {
        Some(o) if t1 <= o => format!("before the attacks, {span}"),
        Some(o) if t0 >= o => format!("under attack, {span}"),
        Some(_) => format!("across the attack onset, {span}"),
        None => span,
    }
}

/// Writes the scenario's text as `<dir>/scenario.toml` (what `paboc report`
/// shows), atomically.
fn write_scenario_copy(dir: &Path, source: &str) -> Result<(), SimError> {
    crate::record::atomic_write(dir.join("scenario.toml"), source.as_bytes())?;
    Ok(())
}

fn phase(memory: &MemoryRecorder, name: String, t0: f64, t1: f64) -> PhaseSummary {
    let (max_dist, rows) = window_max(memory, "dist_", t0, t1);
    let (max_esy_norm, _) = window_max(memory, "esy_norm_", t0, t1);
    PhaseSummary {
        name,
        t0,
        t1,
        rows,
        max_dist,
        max_esy_norm,
    }
}

/// Writes `summary.json` atomically.
///
/// # Errors
/// I/O.
pub fn write_summary(dir: &Path, summary: &Summary) -> Result<(), SimError> {
    let v = serde_json::to_value(summary).map_err(|e| SimError::Io {
        path: dir.join("summary.json"),
        message: e.to_string(),
    })?;
    write_json_atomic(dir.join("summary.json"), &v)?;
    Ok(())
}
