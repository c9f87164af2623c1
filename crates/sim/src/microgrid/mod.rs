//! The DC-microgrid case study (the paper's Section V): the distributed
//! secondary layer on top of [`paboc_plant::microgrid::Microgrid`], its two
//! controllers, the EU-FDI attacks, the scenario file and the run driver.
//!
//! # Secondary layer (DG i, neighbours j of the cyber ring, a_ij = 1)
//! With I_i the inductor current, V_i the bus voltage, s_i = Σ_j a_ij
//! (R_vir,j I_j − R_vir,i I_i) the current-sharing term and V̇_i the bus
//! voltage's own derivative from the plant model:
//!
//! - conventional: V̄̇_i = V̇_i + Σ_j a_ij (V̄_j − V̄_i) + γᴼᴸ_i,
//!   v̇_i = g_i (V_ref − V̄_i) + s_i + γᵃ_i;
//! - proposed (the paper's eqs. 18/21 special case): V̄̇_i = V̇_i +
//!   exp(ϑ_i) ξ_i + γᴼᴸ_i, ϑ̇_i = q_i ξ_i², ξ_i = Σ_j a_ij (V̆̄_j − V̄_i) with
//!   the masked transmissions V̆̄_j = h_j(t, V̄_j); v̇_i = g_i (V_ref − V̄_i) +
//!   s_i + γᵃ_i − γ̂ᵃ_i with the CPL compensator γ̂ᵃ_i = w_i/(|w_i| + β(t))·
//!   exp(ρ̂_i), ρ̂̇_i = α_i |w_i|, w_i = (V_i − V_ref) − s_i (local error) and
//!   β(t) = max(exp(−c t²), β_min) (or the literal exp(−c t²)).
//!
//! The default mask is additive, zero-sum and decaying, V̆̄_j = V̄_j +
//! ℘_j e^{−δt} ([`AdditiveMask`]); the paper's multiplicative follower mask
//! (1 + φe^{−σt})(V̄_j + ℘_j e^{−ϑ_j}) ([`paboc_observer::FollowerMask`]) is
//! available as [`MaskChoice::Multiplicative`] to document that it makes the
//! anchor-free consensus observer blow up (its estimate passes 1 kV within a
//! few ms).
//!
//! # State layout of [`SecondaryLoop`] (N DGs)
//! `[plant (4N: i_L, v_C, z_v, z_i per DG) | v (N) | V̄ (N) | ϑ (N) | ρ̂ (N)]`;
//! for the conventional controller ϑ and ρ̂ stay 0.
//!
//! # Measures (every record interval)
//! average bus-voltage error mean_i V_i − V_ref, per-DG deviation V_i − V_ref
//! and the current-sharing error (max_i R_vir,i I_i − min_i R_vir,i I_i) /
//! mean_i R_vir,i I_i.
//!
//! References: the paper (Wang, Rajabinezhad, Zhang, Zuo), Section V;
//! dynamic-consensus average estimation: J. W. Simpson-Porco et al., "Secondary
//! frequency and voltage control of islanded microgrids via distributed
//! averaging", IEEE TIE 62(11), 2015, and V. Nasirian et al., "Distributed
//! adaptive droop control for DC distribution systems", IEEE TEC 29(4), 2014.
//!
//! # Example
//! Two seconds of the attack-free case study with the proposed controller:
//! ```
//! use paboc_sim::microgrid::{MicrogridScenario, MgController, MgRunConfig, run_microgrid};
//!
//! let mut scn = MicrogridScenario::case_study();
//! scn.attacks_enabled = false;
//! let mut cfg = MgRunConfig::new(MgController::Proposed);
//! cfg.t_end = Some(2.0);
//! let res = run_microgrid(&scn, &cfg)?;
//! assert!(res.summary.status.describe() == "completed");
//! # Ok::<(), paboc_sim::SimError>(())
//! ```

use std::path::PathBuf;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use std::sync::Arc;

pub use paboc_observer::AdditiveMask;
use paboc_plant::EuFdi;
use paboc_plant::microgrid::{MicrogridSpec, STATES_PER_DG};
use serde::{Deserialize, Serialize};

use crate::SimError;
use crate::driver::{Control, DriverSettings, Probe, drive};
use crate::integrate::Method;
use crate::record::{
    ChannelSpec, CsvMcapRecorder, DataKind, McapExtras, MemoryRecorder, Progress, Recorder,
    RunMeta, atomic_write, units_block, write_json_atomic,
};
use crate::run::{ProgressProbe, RunStatus};

mod file;
mod secondary;

use secondary::sharing_term;
pub use secondary::{MgRhsError, SecondaryLoop};
/// The case-study scenario file `scenarios/microgrid.toml`, embedded.
pub const MICROGRID_TOML: &str = include_str!("../../../../scenarios/microgrid.toml");

/// The file name used in messages for the embedded case study.
pub const MICROGRID_NAME: &str = "<embedded scenarios/microgrid.toml>";

/// Which secondary controller runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MgController {
    /// Dynamic-consensus observer and the plain u_i.
    Conventional,
    /// exp(ϑ) observer with masked transmissions and the CPL compensator.
    Proposed,
}

impl MgController {
    /// `"conventional"` or `"proposed"`.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Conventional => "conventional",
            Self::Proposed => "proposed",
        }
    }
}

/// The mask the proposed observer uses.
#[derive(Debug, Clone, PartialEq)]
pub enum MaskChoice {
    /// V̆̄_j = V̄_j + ℘_j e^{−δt} (the default).
    Additive {
        /// ℘ per DG.
        offset: Vec<f64>,
        /// δ.
        decay: f64,
    },
    /// The paper's (1 + φe^{−σt})(V̄_j + ℘_j e^{−ϑ_j}) (documented negative result).
    Multiplicative {
        /// φ.
        phi: f64,
        /// σ.
        sigma: f64,
        /// ℘ per DG.
        offset: Vec<f64>,
    },
    /// No mask (V̆̄_j = V̄_j).
    None,
}

/// Settings of the secondary layer.
#[derive(Debug, Clone, PartialEq)]
pub struct SecondarySettings {
    /// Cyber adjacency a_ij (row i: what DG i receives), N × N, zero diagonal.
    pub adjacency: Vec<Vec<f64>>,
    /// Pinning gains g_i.
    pub pinning: Vec<f64>,
    /// Observer adaptation gains q_i.
    pub q: Vec<f64>,
    /// Compensator adaptation gains α_i.
    pub alpha: Vec<f64>,
    /// The mask of the proposed observer.
    pub mask: MaskChoice,
    /// c of β(t) = max(exp(−c t²), β_min).
    pub beta_c: f64,
    /// β_min (the boundary-layer floor).
    pub beta_floor: f64,
    /// Use the literal β = exp(−c t²) (no floor).
    pub literal: bool,
}

/// One EU-FDI attack vector of the scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct MgAttack {
    /// γᵃ on u_i (`true`) or γᴼᴸ on V̄_i (`false`).
    pub on_input: bool,
    /// The signal (absolute time, as the paper).
    pub signal: EuFdi,
}

/// Integrator settings of a microgrid run.
#[derive(Debug, Clone, PartialEq)]
pub struct MgIntegrator {
    /// Integration method (a stiff one: Rosenbrock or BDF).
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Largest step (s).
    pub max_step: f64,
    /// Step budget (whole run).
    pub max_steps: u64,
}

/// A validated microgrid scenario.
#[derive(Debug, Clone, PartialEq)]
pub struct MicrogridScenario {
    /// Name.
    pub name: String,
    /// File (for messages).
    pub file: String,
    /// The text it was parsed from (recorded with a run, see
    /// [`crate::record::RunMeta`]).
    pub source: String,
    /// The electrical network, DGs and primary design.
    pub spec: MicrogridSpec,
    /// The secondary layer.
    pub secondary: SecondarySettings,
    /// The attacks.
    pub attacks: Vec<MgAttack>,
    /// Whether the attacks are applied (tests switch them off).
    pub attacks_enabled: bool,
    /// End time (s).
    pub t_end: f64,
    /// Record interval (s).
    pub record_interval: f64,
    /// Start of the window the summary's maxima are taken over (s).
    pub measure_from: f64,
    /// The integrator.
    pub integrator: MgIntegrator,
}

/// Settings of one microgrid run beyond the scenario's.
#[derive(Debug, Clone)]
pub struct MgRunConfig {
    /// The controller.
    pub controller: MgController,
    /// End time (default: the scenario's).
    pub t_end: Option<f64>,
    /// Record interval (default: the scenario's).
    pub record_interval: Option<f64>,
    /// Output directory (`trajectory.csv`, `metrics.csv`, `secondary.csv`,
    /// `run.mcap`, `summary.json`, `scenario.toml`).
    pub out_dir: Option<PathBuf>,
    /// Set from another thread (e.g. a signal handler) to stop the run cleanly.
    pub stop: Option<Arc<AtomicBool>>,
    /// Show a progress line on stderr (only on a terminal, only after 1 s).
    pub progress: bool,
}

impl MgRunConfig {
    /// In-memory run with the scenario's settings.
    #[must_use]
    pub fn new(controller: MgController) -> Self {
        Self {
            controller,
            t_end: None,
            record_interval: None,
            out_dir: None,
            stop: None,
            progress: false,
        }
    }
}

/// Maxima of the measures over a window.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MgWindow {
    /// Start (s).
    pub t0: f64,
    /// End (s).
    pub t1: f64,
    /// max |mean_i V_i − V_ref| (V).
    pub max_abs_average_error: f64,
    /// max_i |V_i − V_ref| (V).
    pub max_abs_deviation: f64,
    /// max sharing error (fraction).
    pub max_sharing_error: f64,
}

/// The integrator's part of a microgrid summary: the same record as a
/// closed-loop run's (`summary.json` has the same `integrator` object).
pub type MgIntegratorSummary = crate::run::IntegratorSummary;

/// `summary.json` of a microgrid run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MgSummary {
    /// Scenario name.
    pub scenario: String,
    /// Controller.
    pub controller: MgController,
    /// Literal compensator (no floor).
    pub literal: bool,
    /// Attacks applied.
    pub attacked: bool,
    /// Why the run ended.
    pub status: RunStatus,
    /// Requested end.
    pub t_end: f64,
    /// Last recorded time.
    pub t_reached: f64,
    /// Integrator.
    pub integrator: MgIntegratorSummary,
    /// Wall time (s).
    pub wall_time_s: f64,
    /// Maxima over [measure_from, t_end].
    pub window: MgWindow,
    /// Sharing error at the last recorded time (a fraction: 0.05 = 5 %).
    pub final_sharing_error: f64,
    /// Bus voltages at the last recorded time (V); in `summary.json`
    /// `{"dgs": [1, …], "values": [...]}`.
    #[serde(serialize_with = "crate::record::serialize_labelled_dgs")]
    pub final_bus_voltages: Vec<f64>,
    /// Inductor currents at the last recorded time (A), labelled as above.
    #[serde(serialize_with = "crate::record::serialize_labelled_dgs")]
    pub final_currents: Vec<f64>,
    /// What produced the run (also the MCAP file's metadata record).
    pub meta: RunMeta,
    /// Units of every recorded column and of the summary's quantities.
    pub units: serde_json::Value,
}

/// Channel names of a microgrid run (the CSV file stems and MCAP topics,
/// named like a paper run's: `metrics` for the measures, `trajectory` for
/// the states).
pub const MG_TRAJECTORY: &str = "trajectory";
/// The measures channel (see [`MG_TRAJECTORY`]).
pub const MG_METRICS: &str = "metrics";
/// The secondary layer's internals and the attacks (see [`MG_TRAJECTORY`]).
pub const MG_SECONDARY: &str = "secondary";

/// Units of the quantities of a microgrid `summary.json`.
const MG_SUMMARY_UNITS: &[(&str, &str)] = &[
    ("t_end", "s"),
    ("t_reached", "s"),
    ("wall_time_s", "s"),
    ("window.t0", "s"),
    ("window.t1", "s"),
    ("window.max_abs_average_error", "V"),
    ("window.max_abs_deviation", "V"),
    ("window.max_sharing_error", "1"),
    ("final_sharing_error", "1"),
    ("final_bus_voltages.values", "V"),
    ("final_currents.values", "A"),
];

/// The result of a microgrid run.
#[derive(Debug)]
pub struct MgResult {
    /// The summary.
    pub summary: MgSummary,
    /// Channels `trajectory` (v_i, i_i, vbar_i), `metrics`
    /// (avg_error, dev_i, sharing_error) and `secondary` (theta_i, rho_hat_i,
    /// w_i, gamma_hat_i: the adaptive gains, the compensator's local error and
    /// its output, zero for the conventional layer; gamma_a_i, gamma_ol_i: the
    /// true attacks on the secondary input and the average observer).
    pub memory: MemoryRecorder,
}

impl MgResult {
    /// Maxima of the measures over recorded rows with t0 ≤ t ≤ t1.
    #[must_use]
    pub fn window(&self, t0: f64, t1: f64) -> MgWindow {
        window(&self.memory, t0, t1)
    }

    /// Sharing error at the recorded time closest to `t`.
    #[must_use]
    pub fn sharing_error_at(&self, t: f64) -> Option<f64> {
        let ch = self.memory.channel(MG_METRICS)?;
        let k =
            ch.t.iter()
                .enumerate()
                .min_by(|a, b| (a.1 - t).abs().total_cmp(&(b.1 - t).abs()))?
                .0;
        ch.column("sharing_error").map(|c| c[k])
    }
}

fn window(mem: &MemoryRecorder, t0: f64, t1: f64) -> MgWindow {
    let mut w = MgWindow {
        t0,
        t1,
        max_abs_average_error: f64::NAN,
        max_abs_deviation: f64::NAN,
        max_sharing_error: f64::NAN,
    };
    let Some(ch) = mem.channel(MG_METRICS) else {
        return w;
    };
    let nan_inf = |v: f64| if v.is_nan() { f64::INFINITY } else { v.abs() };
    for k in 0..ch.t.len() {
        if ch.t[k] < t0 - 1e-9 || ch.t[k] > t1 + 1e-9 {
            continue;
        }
        for (c, name) in ch.spec.columns.iter().enumerate() {
            let v = nan_inf(ch.columns[c][k]);
            let slot = if name == "avg_error" {
                &mut w.max_abs_average_error
            } else if name == "sharing_error" {
                &mut w.max_sharing_error
            } else {
                &mut w.max_abs_deviation
            };
            *slot = if slot.is_nan() { v } else { slot.max(v) };
        }
    }
    w
}

/// Sharing error (max R I − min R I)/mean R I of `ri` (the values R_vir,i I_i).
#[must_use]
pub fn sharing_error(ri: &[f64]) -> f64 {
    let (lo, hi) = ri
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &v| {
            (l.min(v), h.max(v))
        });
    let mean = ri.iter().sum::<f64>() / ri.len() as f64;
    (hi - lo) / mean
}

/// Runs one controller on a microgrid scenario.
///
/// # Errors
/// Invalid set-up (plant, masks, integrator options, output directory). A
/// run that diverges is not an error: see the summary's status.
#[allow(clippy::too_many_lines, reason = "one linear driver, as run::run")]
pub fn run_microgrid(scn: &MicrogridScenario, cfg: &MgRunConfig) -> Result<MgResult, SimError> {
    let started = Instant::now();
    let mut sys = SecondaryLoop::new(scn, cfg.controller)?;
    let n = sys.n;
    let t_end = cfg.t_end.unwrap_or(scn.t_end);
    if !(t_end.is_finite() && t_end > 0.0) {
        return Err(SimError::InvalidTime {
            what: "t_end",
            value: t_end,
            requirement: "finite and > 0".to_owned(),
        });
    }
    let dt = cfg.record_interval.unwrap_or(scn.record_interval);
    let mut cols: Vec<String> = (1..=n).map(|i| format!("v_{i}")).collect();
    cols.extend((1..=n).map(|i| format!("i_{i}")));
    cols.extend((1..=n).map(|i| format!("vbar_{i}")));
    let mut mcols = vec!["avg_error".to_owned()];
    mcols.extend((1..=n).map(|i| format!("dev_{i}")));
    mcols.push("sharing_error".to_owned());
    let mut scols: Vec<String> = Vec::with_capacity(6 * n);
    for name in ["theta", "rho_hat", "w", "gamma_hat", "gamma_a", "gamma_ol"] {
        scols.extend((1..=n).map(|i| format!("{name}_{i}")));
    }
    let channels = [
        ChannelSpec::new(MG_TRAJECTORY, cols),
        ChannelSpec::new(MG_METRICS, mcols),
        ChannelSpec::new(MG_SECONDARY, scols),
    ];
    let method = scn.integrator.method;
    let meta = RunMeta::new(
        &scn.file,
        &scn.source,
        method.name(),
        scn.integrator.rtol,
        scn.integrator.atol,
    );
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
                .mcap_extras(McapExtras::of_run(
                    DataKind::Microgrid,
                    &meta,
                    scn.source.as_str(),
                )),
        ));
        atomic_write(dir.join("scenario.toml"), scn.source.as_bytes())?;
    }
    for d in &mut disk {
        d.start(&channels)?;
    }
    let y0 = sys.initial_state()?;
    let mut meter = MgMeter {
        n,
        bb: sys.block(2).start,
        bt: sys.block(3).start,
        br: sys.block(4).start,
        r_vir: sys.r_vir.clone(),
        v_ref: scn.spec.v_ref,
        nbrs: sys.nbrs.clone(),
        secondary: scn.secondary.clone(),
        proposed: cfg.controller == MgController::Proposed,
        row: vec![0.0; 3 * n],
        mrow: vec![0.0; n + 2],
        srow: vec![0.0; 6 * n],
        ri: vec![0.0; n],
        memory,
        disk,
    };
    let settings = DriverSettings {
        method,
        rtol: scn.integrator.rtol,
        atol: scn.integrator.atol,
        max_step: Some(scn.integrator.max_step),
        initial_step: None,
        max_steps: scn.integrator.max_steps,
        record_interval: dt,
        blow_up: f64::INFINITY,
        linear: crate::integrate::LinearChoice::Auto,
    };
    let mut progress = cfg.progress.then(|| {
        ProgressProbe(
            Progress::new(format!("microgrid {}", cfg.controller.as_str()), t_end),
            0.0,
        )
    });
    let outcome = {
        let mut probes: Vec<&mut dyn Probe<SecondaryLoop>> = vec![&mut meter];
        if let Some(p) = progress.as_mut() {
            probes.push(p);
        }
        drive(
            &mut sys,
            0.0,
            &y0,
            t_end,
            &settings,
            &mut probes,
            cfg.stop.as_deref(),
        )
    };
    let MgMeter {
        mut memory,
        mut disk,
        ..
    } = meter;
    let outcome = match outcome {
        Ok(o) => o,
        Err(e) => {
            for d in &mut disk {
                let _ = d.finish();
            }
            return Err(e);
        }
    };
    let (status, stats, segments, last_t) = (
        outcome.status,
        outcome.stats,
        outcome.segments,
        outcome.t_reached,
    );
    memory.finish()?;
    for d in &mut disk {
        d.finish()?;
    }
    let last = memory
        .channel(MG_TRAJECTORY)
        .and_then(|c| c.row(c.len().wrapping_sub(1)));
    let (final_bus_voltages, final_currents) = last.map_or((vec![], vec![]), |(_, r)| {
        (r[..n].to_vec(), r[n..2 * n].to_vec())
    });
    let final_sharing_error = memory
        .channel(MG_METRICS)
        .and_then(|c| c.column("sharing_error").and_then(|s| s.last().copied()))
        .unwrap_or(f64::NAN);
    let summary = MgSummary {
        scenario: scn.name.clone(),
        controller: cfg.controller,
        literal: scn.secondary.literal,
        attacked: scn.attacks_enabled && !scn.attacks.is_empty(),
        status,
        t_end,
        t_reached: last_t,
        integrator: MgIntegratorSummary {
            method: method.name().to_owned(),
            linear_solver: outcome.linear_solver.to_owned(),
            rtol: scn.integrator.rtol,
            atol: scn.integrator.atol,
            stats,
            segments,
        },
        wall_time_s: started.elapsed().as_secs_f64(),
        window: window(&memory, scn.measure_from.min(t_end), t_end),
        final_sharing_error,
        final_bus_voltages,
        final_currents,
        meta,
        units: units_block(DataKind::Microgrid, &channels, MG_SUMMARY_UNITS),
    };
    if let Some(dir) = &cfg.out_dir {
        let v = serde_json::to_value(&summary).map_err(|e| SimError::Io {
            path: dir.join("summary.json"),
            message: e.to_string(),
        })?;
        write_json_atomic(dir.join("summary.json"), &v)?;
    }
    Ok(MgResult { summary, memory })
}

/// The microgrid's measures at record times, written to memory and disk.
struct MgMeter {
    n: usize,
    bb: usize,
    bt: usize,
    br: usize,
    r_vir: Vec<f64>,
    v_ref: f64,
    nbrs: Vec<Vec<(usize, f64)>>,
    secondary: SecondarySettings,
    proposed: bool,
    row: Vec<f64>,
    mrow: Vec<f64>,
    srow: Vec<f64>,
    ri: Vec<f64>,
    memory: MemoryRecorder,
    disk: Vec<Box<dyn Recorder>>,
}

impl Probe<SecondaryLoop> for MgMeter {
    fn record(&mut self, model: &SecondaryLoop, t: f64, ys: &[f64]) -> Result<Control, SimError> {
        let n = self.n;
        let (row, mrow, srow, ri) = (&mut self.row, &mut self.mrow, &mut self.srow, &mut self.ri);
        for i in 0..n {
            let v = ys[STATES_PER_DG * i + 1];
            let il = ys[STATES_PER_DG * i];
            row[i] = v;
            row[n + i] = il;
            row[2 * n + i] = ys[self.bb + i];
            mrow[1 + i] = v - self.v_ref;
            ri[i] = self.r_vir[i] * il;
        }
        #[allow(clippy::cast_precision_loss, reason = "a handful of DGs")]
        let nf = n as f64;
        mrow[0] = row[..n].iter().sum::<f64>() / nf - self.v_ref;
        mrow[n + 1] = sharing_error(ri);
        // Secondary-layer internals: ϑ_i, ρ̂_i, the compensator's local
        // error w_i and its output γ̂_i (0 for the conventional layer).
        let beta = self.secondary.beta(t);
        for i in 0..n {
            let s_i = sharing_term(&self.nbrs[i], |k| ri[k], i);
            let w = (row[i] - self.v_ref) - s_i;
            srow[i] = ys[self.bt + i];
            srow[n + i] = ys[self.br + i];
            srow[2 * n + i] = if self.proposed { w } else { 0.0 };
            srow[3 * n + i] = if self.proposed {
                let mut g = [w];
                paboc_controller::compensate(&mut g, beta, ys[self.br + i])
                    .map_or(f64::INFINITY.copysign(w), |_| g[0])
            } else {
                0.0
            };
            // The true attacks at t itself (after a switch at a switching time).
            let (ga, gol) = model.attack_values(i, t);
            srow[4 * n + i] = ga;
            srow[5 * n + i] = gol;
        }
        for (ch, vals) in [(0, &*row), (1, &*mrow), (2, &*srow)] {
            self.memory.record(ch, t, vals)?;
            for d in &mut self.disk {
                d.record(ch, t, vals)?;
            }
        }
        Ok(Control::Continue)
    }
}

pub use crate::figures::microgrid::write_figures;
