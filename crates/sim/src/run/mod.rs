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
//! a non-finite state, an exp(ϑ) overflow, a stall, the precision horizon or
//! a stop request, and every file keeps what was recorded up to that time
//! (see [`crate::driver`]).

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use paboc_regulator::FollowerDesign;
use serde::Serialize;

use crate::SimError;
use crate::closed_loop::{ClosedLoop, Layout};
use crate::driver::{DriverSettings, PrecisionProbe, Probe, StallProbe, drive};
use crate::integrate::{LinearChoice, Method, RosenbrockScheme, Stats};
use crate::record::{
    ChannelSpec, CsvMcapRecorder, DataKind, McapExtras, MemoryRecorder, Progress, Recorder,
    RunMeta, units_block, write_json_atomic,
};
use crate::scenario::{IntegratorMethod, Protocol, Scenario};

mod meter;

pub(crate) use meter::ProgressProbe;
use meter::{Meter, nearest_row, phase, phase_name, window_max};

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
    /// Keep every recorded row in [`RunResult::memory`] (default); `false` keeps only the
    /// last one there (the files still get every row, the summary's phase maxima are
    /// the same): for large swarms, whose rows would otherwise fill the memory
    /// (2N values per row, 2001 rows for 20 s).
    pub rows_in_memory: bool,
    /// Show a progress line on stderr (only on a terminal, only after 1 s).
    pub progress: bool,
    /// Set from another thread (e.g. a Ctrl-C handler) to stop the run cleanly.
    pub stop: Option<Arc<AtomicBool>>,
    /// Integrator override (default: the scenario's `[integrator]` method).
    pub method: Option<Method>,
    /// Relative tolerance override (default: the scenario's).
    pub rtol: Option<f64>,
    /// Absolute tolerance override (default: the scenario's).
    pub atol: Option<f64>,
    /// Stall floor in simulated s per wall s (default: span/600; 0 disables
    /// the stop), see [`StallProbe`].
    pub min_speed: Option<f64>,
    /// Print run-time warnings (a crawling integrator) to stderr as they happen.
    pub warn: bool,
    /// Assumption checks that failed and were overridden
    /// (`--allow-failed-checks`), one line each; written to `summary.json`
    /// as `failed_checks`.
    pub failed_checks: Vec<String>,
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
            rows_in_memory: true,
            progress: false,
            stop: None,
            method: None,
            rtol: None,
            atol: None,
            min_speed: None,
            warn: false,
            failed_checks: Vec::new(),
        }
    }
}

pub use crate::driver::RunStatus;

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
    /// Linear solver of the stiff methods (`dense`, `sparse-lu`, `gmres`; unused by the
    /// explicit ones).
    pub linear_solver: String,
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
    /// Protocol (`None` for a network of user-defined layers).
    pub protocol: Option<Protocol>,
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
    /// Wall time of the integration alone (s): the driver's step loop less
    /// the probes (metrics, recorders, diagnostics); see
    /// [`DriverOutcome::integration_wall`](crate::driver::DriverOutcome::integration_wall).
    pub wall_integration_s: f64,
    /// Per-phase maxima (the scenario's phases, plus the whole run).
    pub phases: Vec<PhaseSummary>,
    /// dist(yᵢ, Co{±y_r}) at the last recorded time, per follower (in
    /// `summary.json`: `{"followers": [1, …], "values": [...]}`).
    #[serde(serialize_with = "crate::record::serialize_labelled_followers")]
    pub final_dist: Vec<f64>,
    /// Assumption checks that failed but were overridden with
    /// `--allow-failed-checks` (absent when every check held).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub failed_checks: Vec<String>,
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

impl Summary {
    /// The protocol's name, or `custom` for a network of user-defined layers.
    #[must_use]
    pub fn protocol_name(&self) -> &'static str {
        self.protocol.map_or("custom", Protocol::as_str)
    }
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

/// Integrator method of a scenario.
#[must_use]
pub fn method_of(scenario: &Scenario) -> Method {
    match scenario.integrator.method {
        IntegratorMethod::Rosenbrock => Method::Rosenbrock(RosenbrockScheme::Ros34pw2),
        IntegratorMethod::Dopri5 => Method::Dopri5,
        IntegratorMethod::Bdf => Method::Bdf,
        IntegratorMethod::Rk4 => Method::Rk4 {
            step: scenario.integrator.step.unwrap_or(1e-3),
        },
    }
}

/// Runs one protocol on a scenario: [`simulation`] of the scenario's closed
/// loop, then [`Simulation::run`].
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
    let model = ClosedLoop::new(scenario, designs, cfg.protocol)?;
    simulation(scenario, model, cfg).run()
}

/// A [`Simulation`] of `model` with the scenario's settings (time span,
/// record interval, integrator, blow-up bound, phases) and `cfg`'s overrides.
#[must_use]
pub fn simulation(scenario: &Scenario, model: ClosedLoop, cfg: &RunConfig) -> Simulation {
    let t_end = cfg.t_end.unwrap_or(scenario.simulation.t_end);
    let mut sim = Simulation::new(model, t_end)
        .name(&scenario.name, &scenario.file)
        .protocol(cfg.protocol)
        .start_time(scenario.simulation.t_start)
        .record_interval(scenario.simulation.record_interval)
        .method(cfg.method.unwrap_or_else(|| method_of(scenario)))
        .tolerances(
            cfg.rtol.unwrap_or(scenario.integrator.rtol),
            cfg.atol.unwrap_or(scenario.integrator.atol),
        )
        .max_steps(scenario.integrator.max_steps)
        .linear_solver(scenario.integrator.linear_solver)
        .blow_up(scenario.simulation.blow_up)
        .phases(scenario.simulation.phases.clone())
        .trajectory(cfg.trajectory)
        .rows_in_memory(cfg.rows_in_memory)
        .progress(cfg.progress);
    if let Some(h) = scenario.integrator.max_step {
        sim = sim.max_step(h);
    }
    if let Some(h) = scenario.integrator.step {
        sim = sim.initial_step(h);
    }
    if let Some(dir) = &cfg.out_dir {
        sim = sim.out_dir(dir);
    }
    if let Some(stop) = &cfg.stop {
        sim = sim.stop_flag(Arc::clone(stop));
    }
    // The proposed compensator's boundary layer β(t): when it is thin the
    // control law becomes a stiff sliding mode; say which setting to raise.
    let layers: Vec<f64> = scenario.followers.iter().map(|f| f.c_gain).collect();
    let beta_min = scenario.beta_min;
    let proposed = cfg.protocol == Protocol::Proposed;
    let mut stall = StallProbe::new(cfg.min_speed).hint(move |t| {
        let beta = layers
            .iter()
            .map(|&c| paboc_controller::boundary_layer(c, beta_min, t))
            .fold(f64::INFINITY, f64::min);
        if proposed && beta < 1e-3 {
            format!(
                "the compensator's boundary layer β(t) = {beta:.1e} is thin (a sliding mode): raise gains.beta_min (now {beta_min:e})"
            )
        } else {
            String::new()
        }
    });
    if cfg.warn {
        stall = stall.on_warning(|m| eprintln!("warning: {m}"));
    }
    sim.stall(stall)
        .failed_checks(cfg.failed_checks.clone())
        .source(std::sync::Arc::clone(&scenario.source))
}

/// One simulation of a closed loop, however it was built (a scenario file,
/// [`ClosedLoop::builder`] with user-defined layers): settings with defaults,
/// then [`Simulation::run`].
///
/// ```
/// use paboc_sim::closed_loop::ClosedLoop;
/// use paboc_sim::run::Simulation;
/// use paboc_sim::scenario::{Protocol, Scenario};
///
/// let scenario = Scenario::paper();
/// let model = ClosedLoop::from_scenario(&scenario, Protocol::Proposed)?;
/// let result = Simulation::new(model, 2.0).record_interval(0.1).run()?;
/// assert_eq!(result.memory.channel("metrics").map(|c| c.t.len()), Some(21));
/// # Ok::<(), paboc_sim::SimError>(())
/// ```
pub struct Simulation {
    model: ClosedLoop,
    name: String,
    file: String,
    protocol: Option<Protocol>,
    t0: f64,
    t_end: f64,
    record_interval: f64,
    method: Method,
    rtol: f64,
    atol: f64,
    max_step: Option<f64>,
    initial_step: Option<f64>,
    max_steps: u64,
    linear: LinearChoice,
    blow_up: f64,
    phases: Vec<[f64; 2]>,
    out_dir: Option<PathBuf>,
    trajectory: bool,
    rows_in_memory: bool,
    progress: bool,
    stop: Option<Arc<AtomicBool>>,
    stall: Option<StallProbe>,
    precision: Option<PrecisionProbe>,
    extra: Vec<Box<dyn Probe<ClosedLoop> + Send>>,
    failed_checks: Vec<String>,
    source: std::sync::Arc<str>,
}

impl std::fmt::Debug for Simulation {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Simulation")
            .field("name", &self.name)
            .field("t0", &self.t0)
            .field("t_end", &self.t_end)
            .field("record_interval", &self.record_interval)
            .field("method", &self.method)
            .field("probes", &self.extra.len())
            .finish_non_exhaustive()
    }
}

impl Simulation {
    /// `model` from t = 0 to `t_end`, recorded every 0.01 s, ROS34PW2 at
    /// rtol 1e-6 / atol 1e-9, 5·10⁷ steps at most, blow-up bound 1e12, the
    /// trajectory channel on, in memory only.
    #[must_use]
    pub fn new(model: ClosedLoop, t_end: f64) -> Simulation {
        Simulation {
            model,
            name: "custom".to_owned(),
            file: String::new(),
            protocol: None,
            t0: 0.0,
            t_end,
            record_interval: 0.01,
            method: Method::Bdf,
            rtol: 1e-6,
            atol: 1e-9,
            max_step: None,
            initial_step: None,
            max_steps: 50_000_000,
            linear: LinearChoice::Auto,
            blow_up: 1e12,
            phases: Vec::new(),
            out_dir: None,
            trajectory: true,
            rows_in_memory: true,
            progress: false,
            stop: None,
            stall: None,
            precision: Some(PrecisionProbe::default()),
            extra: Vec::new(),
            failed_checks: Vec::new(),
            source: std::sync::Arc::from(""),
        }
    }

    /// The name and source file written to the summary.
    #[must_use]
    pub fn name(mut self, name: &str, file: &str) -> Simulation {
        name.clone_into(&mut self.name);
        file.clone_into(&mut self.file);
        self
    }

    /// The protocol the closed loop implements, for the summary (`None`
    /// for networks of user-defined layers).
    #[must_use]
    pub fn protocol(mut self, protocol: Protocol) -> Simulation {
        self.protocol = Some(protocol);
        self
    }

    /// Start time t₀ (the model's initial state is taken at t₀).
    #[must_use]
    pub fn start_time(mut self, t0: f64) -> Simulation {
        self.t0 = t0;
        self
    }

    /// Rows are recorded at t₀ + kΔ and at the end time.
    #[must_use]
    pub fn record_interval(mut self, dt: f64) -> Simulation {
        self.record_interval = dt;
        self
    }

    /// Integration method.
    #[must_use]
    pub fn method(mut self, method: Method) -> Simulation {
        self.method = method;
        self
    }

    /// Relative and absolute tolerances of the adaptive methods.
    #[must_use]
    pub fn tolerances(mut self, rtol: f64, atol: f64) -> Simulation {
        self.rtol = rtol;
        self.atol = atol;
        self
    }

    /// Largest step size.
    #[must_use]
    pub fn max_step(mut self, h: f64) -> Simulation {
        self.max_step = Some(h);
        self
    }

    /// First step size of the adaptive methods (RK4's step is in its [`Method`]).
    #[must_use]
    pub fn initial_step(mut self, h: f64) -> Simulation {
        self.initial_step = Some(h);
        self
    }

    /// Step budget of the whole run.
    #[must_use]
    pub fn max_steps(mut self, n: u64) -> Simulation {
        self.max_steps = n;
        self
    }

    /// Linear solver of the stiff methods (default [`LinearChoice::Auto`]: dense LU,
    /// sparse LU or ILU(0)-GMRES by the state's dimension).
    #[must_use]
    pub fn linear_solver(mut self, choice: LinearChoice) -> Simulation {
        self.linear = choice;
        self
    }

    /// The run stops (status `blow_up`) when a state's magnitude exceeds this.
    #[must_use]
    pub fn blow_up(mut self, bound: f64) -> Simulation {
        self.blow_up = bound;
        self
    }

    /// Time windows [t₀, t₁] whose maxima the summary reports (the whole
    /// run is always added last).
    #[must_use]
    pub fn phases(mut self, phases: Vec<[f64; 2]>) -> Simulation {
        self.phases = phases;
        self
    }

    /// Also write `metrics.csv`, `trajectory.csv`, `run.mcap` and
    /// `summary.json` to this directory.
    #[must_use]
    pub fn out_dir(mut self, dir: impl Into<PathBuf>) -> Simulation {
        self.out_dir = Some(dir.into());
        self
    }

    /// Record the full trajectory channel (default on).
    #[must_use]
    pub fn trajectory(mut self, on: bool) -> Simulation {
        self.trajectory = on;
        self
    }

    /// Keep every recorded row in [`RunResult::memory`] (default on). Off, only the last
    /// row is kept there ([`RunResult::max_dist`] and [`RunResult::dist_at`] then see that
    /// row alone); the files get every row and the summary's phase maxima are the same,
    /// taken as the rows pass. For large swarms: 2N metrics values per row.
    #[must_use]
    pub fn rows_in_memory(mut self, on: bool) -> Simulation {
        self.rows_in_memory = on;
        self
    }

    /// A progress line on stderr (only on a terminal, only after 1 s).
    #[must_use]
    pub fn progress(mut self, on: bool) -> Simulation {
        self.progress = on;
        self
    }

    /// Set from another thread (e.g. a signal handler) to stop the run cleanly.
    #[must_use]
    pub fn stop_flag(mut self, stop: Arc<AtomicBool>) -> Simulation {
        self.stop = Some(stop);
        self
    }

    /// The stall detector (default: [`StallProbe::default`], a floor of
    /// span/600 simulated s per wall s).
    #[must_use]
    pub fn stall(mut self, probe: StallProbe) -> Simulation {
        self.stall = Some(probe);
        self
    }

    /// The precision-horizon check (default on, threshold 10⁻³ of the hull
    /// radius; `None` disables it).
    #[must_use]
    pub fn precision(mut self, probe: Option<PrecisionProbe>) -> Simulation {
        self.precision = probe;
        self
    }

    /// A probe of your own, run after the built-in ones at every record
    /// time and step.
    #[must_use]
    pub fn probe(mut self, probe: impl Probe<ClosedLoop> + Send + 'static) -> Simulation {
        self.extra.push(Box::new(probe));
        self
    }

    /// The scenario text the model was built from: its SHA-256 goes into the
    /// summary's `meta`, the text into `scenario.toml` and the MCAP file.
    #[must_use]
    pub fn source(mut self, text: impl Into<std::sync::Arc<str>>) -> Simulation {
        self.source = text.into();
        self
    }

    /// Assumption checks that failed and were overridden, for the summary.
    #[must_use]
    pub fn failed_checks(mut self, failed: Vec<String>) -> Simulation {
        self.failed_checks = failed;
        self
    }

    /// Integrates, measures and records.
    ///
    /// # Errors
    /// Invalid settings ([`SimError::InvalidTime`]: an end time not after the
    /// start, a record interval that is not positive), an unwritable output
    /// directory, a model error. A run that diverges is not an error: see
    /// the summary's status.
    #[allow(clippy::too_many_lines, reason = "one linear driver loop")]
    pub fn run(self) -> Result<RunResult, SimError> {
        let started = Instant::now();
        let Simulation {
            mut model,
            name,
            file,
            protocol,
            t0,
            t_end,
            record_interval: dt,
            method,
            rtol,
            atol,
            max_step,
            initial_step,
            max_steps,
            linear,
            blow_up,
            phases,
            out_dir,
            trajectory,
            rows_in_memory,
            progress,
            stop,
            stall,
            precision,
            mut extra,
            failed_checks,
            source,
        } = self;
        if !(t_end.is_finite() && t_end > t0) {
            return Err(SimError::InvalidTime {
                what: "t_end",
                value: t_end,
                requirement: format!("> t_start = {t0}"),
            });
        }
        if !(dt.is_finite() && dt > 0.0) {
            return Err(SimError::InvalidTime {
                what: "record_interval",
                value: dt,
                requirement: "finite and > 0".to_owned(),
            });
        }
        if let Method::Rk4 { step } = method {
            // A fixed step that cannot reach the end within the step budget
            // (e.g. 1e-300) would only spin: refuse it up front.
            #[allow(clippy::cast_precision_loss, reason = "a bound")]
            let budget = max_steps as f64;
            if !(step.is_finite() && step > 0.0 && (t_end - t0) / step <= budget) {
                return Err(SimError::InvalidTime {
                    what: "integrator.step",
                    value: step,
                    requirement: format!(
                        "> 0 and ≥ (t_end − t_start)/max_steps = {:e} (the fixed step must reach t_end within the step budget)",
                        (t_end - t0) / budget
                    ),
                });
            }
        }
        let layout = model.layout().clone();
        let z = model.output_dim();
        let mut windows = phases.clone();
        windows.push([t0, t_end]);
        let mut meter = Meter::new(&model, z, trajectory, windows, rows_in_memory)?;
        let mut channels = vec![ChannelSpec::new("metrics", meter.metrics_columns())];
        if trajectory {
            channels.push(ChannelSpec::new("trajectory", meter.trajectory_columns()));
        }
        check_output_size(out_dir.as_deref(), &channels, t_end - t0, dt)?;
        let meta = RunMeta::new(&file, &source, method.name(), rtol, atol);
        meter.memory.start(&channels)?;
        if let Some(dir) = &out_dir {
            std::fs::create_dir_all(dir).map_err(|e| SimError::Io {
                path: dir.clone(),
                message: e.to_string(),
            })?;
            // trajectory/metrics CSV and run.mcap from one formatting pass, written on a
            // background thread so the integration does not wait for the disk.
            let mut disk =
                CsvMcapRecorder::new(dir)
                    .background(true)
                    .mcap_extras(McapExtras::of_run(
                        DataKind::Paper,
                        &meta,
                        std::sync::Arc::clone(&source),
                    ));
            if !source.is_empty() {
                crate::record::atomic_write(dir.join("scenario.toml"), source.as_bytes())?;
            }
            disk.start(&channels)?;
            meter.disk = Some(Box::new(disk));
        }
        let mut progress = progress.then(|| {
            ProgressProbe(
                Progress::new(
                    match protocol {
                        Some(p) => format!("{} run", p.as_str()),
                        None => format!("{name} run"),
                    },
                    t_end - t0,
                ),
                t0,
            )
        });
        let mut stall = stall.unwrap_or_default();
        let mut precision = precision;
        let settings = DriverSettings {
            method,
            rtol,
            atol,
            max_step,
            initial_step,
            max_steps,
            record_interval: dt,
            blow_up,
            linear,
        };
        let y0 = model.initial_state().to_vec();
        let outcome = {
            let mut probes: Vec<&mut dyn Probe<ClosedLoop>> = vec![&mut meter];
            if let Some(p) = progress.as_mut() {
                probes.push(p);
            }
            probes.push(&mut stall);
            if let Some(p) = precision.as_mut() {
                probes.push(p);
            }
            for p in &mut extra {
                probes.push(p.as_mut());
            }
            drive(
                &mut model,
                t0,
                &y0,
                t_end,
                &settings,
                &mut probes,
                stop.as_deref(),
            )
        };
        let outcome = match outcome {
            Ok(o) => o,
            Err(e) => {
                // Keep what was recorded: close the files before reporting.
                if let Some(d) = meter.disk.as_mut() {
                    let _ = d.finish();
                }
                return Err(e);
            }
        };
        let maxima = meter.close()?;
        let Meter {
            mut memory, disk, ..
        } = meter;
        memory.finish()?;
        if let Some(mut d) = disk {
            d.finish()?;
        }

        let onset = ClosedLoop::next_breakpoint(&model, -f64::MAX);
        let mut maxima = maxima.into_iter();
        let mut phases: Vec<PhaseSummary> = phases
            .iter()
            .zip(maxima.by_ref())
            .map(|(&[p0, p1], acc)| phase(phase_name(p0, p1, onset), p0, p1, acc))
            .collect();
        phases.push(phase(
            "whole run".to_owned(),
            t0,
            t_end,
            maxima.next().unwrap_or_default(),
        ));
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
            scenario: name,
            scenario_file: file,
            protocol,
            status: outcome.status,
            t_end,
            t_reached: outcome.t_reached,
            integrator: IntegratorSummary {
                method: method.name().to_owned(),
                linear_solver: outcome.linear_solver.to_owned(),
                rtol,
                atol,
                stats: outcome.stats,
                segments: outcome.segments,
            },
            wall_time_s: started.elapsed().as_secs_f64(),
            wall_integration_s: outcome.integration_wall.as_secs_f64(),
            phases,
            final_dist,
            failed_checks,
            meta,
            units: units_block(DataKind::Paper, &channels, SUMMARY_UNITS),
        };
        if let Some(dir) = &out_dir {
            write_summary(dir, &summary)?;
        }
        Ok(RunResult {
            summary,
            memory,
            layout,
        })
    }
}

/// Refuses a run whose records would not fit: rows × columns × ~24 bytes
/// per value (CSV text and the MCAP copy) against the free space of `dir`
/// (when writing files), and any run of more than 10⁹ rows (the in-memory
/// channels alone would not fit).
fn check_output_size(
    dir: Option<&Path>,
    channels: &[ChannelSpec],
    span: f64,
    dt: f64,
) -> Result<(), SimError> {
    let rows = (span / dt).ceil() + 1.0;
    let cols: usize = channels.iter().map(|c| c.columns.len() + 1).sum();
    #[allow(clippy::cast_precision_loss, reason = "an estimate")]
    let bytes = rows * cols as f64 * 24.0;
    let too_many_rows = rows > 1e9;
    let free = dir.and_then(crate::record::free_space);
    #[allow(clippy::cast_precision_loss, reason = "an estimate")]
    let short = free.is_some_and(|f| bytes > f as f64);
    if too_many_rows || short {
        return Err(SimError::Io {
            path: dir.map_or_else(|| PathBuf::from("(memory)"), Path::to_path_buf),
            message: format!(
                "the run would record {rows:.3e} rows of {cols} values (about {:.3e} bytes){}; raise the record interval ({dt:e} s) or shorten the run",
                bytes,
                free.map_or(String::new(), |f| format!(", but only {f} bytes are free"))
            ),
        });
    }
    Ok(())
}

/// Units of the quantities of `summary.json` (the `units.quantities` block).
const SUMMARY_UNITS: &[(&str, &str)] = &[
    ("t_end", "s"),
    ("t_reached", "s"),
    ("wall_time_s", "s"),
    ("wall_integration_s", "s"),
    ("phases.t0", "s"),
    ("phases.t1", "s"),
    ("phases.max_dist", "1"),
    ("phases.max_esy_norm", "1"),
    ("final_dist.values", "1"),
];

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
