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

use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use std::sync::Arc;

use paboc_controller::ControllerError;
pub use paboc_observer::AdditiveMask;
use paboc_observer::{
    ConsensusObserver, DistributedObserver, FollowerMask, Mask, ObserverError, ResilientObserver,
};
use paboc_plant::microgrid::{Microgrid, MicrogridSpec, STATES_PER_DG};
use paboc_plant::{Attack, Dynamics, EuFdi, Window};
use serde::{Deserialize, Serialize};
use toml::Spanned;

use crate::SimError;
use crate::driver::{Control, DriverSettings, Probe, drive};
use crate::integrate::{Method, OdeSystem, RosenbrockScheme};
use crate::record::{
    ChannelSpec, CsvMcapRecorder, DataKind, McapExtras, MemoryRecorder, Progress, Recorder,
    RunMeta, atomic_write, units_block, write_json_atomic,
};
use crate::run::{ProgressProbe, RunStatus};
use crate::scenario::{ScenarioError, line_col};

/// The case-study scenario file `scenarios/microgrid.toml`, embedded.
pub const MICROGRID_TOML: &str = include_str!("../../../scenarios/microgrid.toml");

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
    /// Rosenbrock scheme.
    pub scheme: RosenbrockScheme,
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

/// The closed loop plant + secondary layer as an [`OdeSystem`].
pub struct SecondaryLoop {
    plant: Microgrid,
    ctl: MgController,
    n: usize,
    v_ref: f64,
    r_vir: Vec<f64>,
    nbrs: Vec<Vec<(usize, f64)>>,
    s: SecondarySettings,
    /// The mask on what DG j sends (proposed controller).
    masks: Vec<Arc<dyn Mask + Send + Sync>>,
    /// DG i's observer of the average voltage (paboc-observer): the exp(ϑ)
    /// observer for the proposed layer, the fixed-gain consensus observer for
    /// the conventional one, both with S = 0 and the local V̇ᵢ as input.
    observers: Vec<Arc<dyn DistributedObserver + Send + Sync>>,
    attack_u: Vec<EuFdi>,
    attack_ol: Vec<EuFdi>,
    /// Attacks are evaluated at min(t, cap) (segment ends just before an onset).
    cap: f64,
    dplant: Vec<f64>,
    sent: Vec<f64>,
}

impl std::fmt::Debug for SecondaryLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SecondaryLoop")
            .field("controller", &self.ctl)
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

/// Why the right-hand side could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MgRhsError {
    /// DG i's observer (exp(ϑ)·ξ overflow, non-finite values).
    #[error("DG {dg}: observer: {source}")]
    Observer {
        /// 1-based DG.
        dg: usize,
        /// The observer's error.
        source: ObserverError,
    },
    /// DG i's compensator (exp(ρ̂)·w/(|w| + β) overflow).
    #[error("DG {dg}: compensator: {source}")]
    Compensator {
        /// 1-based DG.
        dg: usize,
        /// The controller crate's error.
        source: ControllerError,
    },
    /// A mask failed.
    #[error("mask: {0}")]
    Mask(#[from] ObserverError),
}

impl SecondaryLoop {
    /// Builds the loop for `ctl`.
    ///
    /// # Errors
    /// [`SimError::Plant`] for an invalid network or a secondary-layer
    /// vector (adjacency rows, g, q, α, mask offsets, attack gains) whose
    /// length differs from the number of DGs ([`paboc_plant::PlantError::Dimension`]);
    /// [`SimError::Observer`] for an invalid mask.
    pub fn new(scn: &MicrogridScenario, ctl: MgController) -> Result<Self, SimError> {
        let plant = Microgrid::from_spec(&scn.spec)?;
        let n = plant.n_dgs();
        let s = scn.secondary.clone();
        let check = |what: &'static str, got: usize| {
            if got == n {
                Ok(())
            } else {
                Err(SimError::Plant(paboc_plant::PlantError::Dimension {
                    what,
                    expected: n,
                    got,
                }))
            }
        };
        check("secondary adjacency rows", s.adjacency.len())?;
        for row in &s.adjacency {
            check("secondary adjacency columns", row.len())?;
        }
        check("pinning gains g", s.pinning.len())?;
        check("observer gains q", s.q.len())?;
        check("compensator gains alpha", s.alpha.len())?;
        match &s.mask {
            MaskChoice::Additive { offset, .. } | MaskChoice::Multiplicative { offset, .. } => {
                check("mask offsets", offset.len())?;
            }
            MaskChoice::None => {}
        }
        for a in &scn.attacks {
            check("attack gains k", a.signal.k().len())?;
        }
        let nbrs = s
            .adjacency
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|&(_, &a)| a != 0.0)
                    .map(|(j, &a)| (j, a))
                    .collect()
            })
            .collect();
        let masks: Vec<Arc<dyn Mask + Send + Sync>> = match &s.mask {
            MaskChoice::Additive { offset, decay } => offset
                .iter()
                .map(|&o| {
                    AdditiveMask::new(vec![o], *decay)
                        .map(|m| Arc::new(m) as Arc<dyn Mask + Send + Sync>)
                })
                .collect::<Result<_, _>>()?,
            MaskChoice::Multiplicative { phi, sigma, offset } => offset
                .iter()
                .map(|&o| {
                    FollowerMask::new(*phi, *sigma, vec![o])
                        .map(|m| Arc::new(m) as Arc<dyn Mask + Send + Sync>)
                })
                .collect::<Result<_, _>>()?,
            MaskChoice::None => (0..n)
                .map(|_| Arc::new(paboc_observer::NoMask::new(1)) as Arc<dyn Mask + Send + Sync>)
                .collect(),
        };
        let zero = nalgebra::DMatrix::zeros(1, 1);
        let observers: Vec<Arc<dyn DistributedObserver + Send + Sync>> = match ctl {
            MgController::Proposed => {
                s.q.iter()
                    .map(|&q| {
                        ResilientObserver::new(zero.clone(), q)
                            .map(|o| Arc::new(o) as Arc<dyn DistributedObserver + Send + Sync>)
                    })
                    .collect::<Result<_, _>>()?
            }
            MgController::Conventional => (0..n)
                .map(|_| {
                    ConsensusObserver::new(zero.clone(), 1.0)
                        .map(|o| Arc::new(o) as Arc<dyn DistributedObserver + Send + Sync>)
                })
                .collect::<Result<_, _>>()?,
        };
        let (mut attack_u, mut attack_ol) = (Vec::new(), Vec::new());
        if scn.attacks_enabled {
            for a in &scn.attacks {
                if a.on_input {
                    attack_u.push(a.signal.clone());
                } else {
                    attack_ol.push(a.signal.clone());
                }
            }
        }
        Ok(Self {
            v_ref: scn.spec.v_ref,
            r_vir: plant.virtual_resistances(),
            dplant: vec![0.0; plant.n_states()],
            sent: vec![0.0; n],
            plant,
            ctl,
            n,
            nbrs,
            s,
            masks,
            observers,
            attack_u,
            attack_ol,
            cap: f64::INFINITY,
        })
    }

    /// The plant.
    #[must_use]
    pub fn plant(&self) -> &Microgrid {
        &self.plant
    }

    /// Offset of block `k` (0 plant, 1 v, 2 V̄, 3 ϑ, 4 ρ̂) in the state.
    #[must_use]
    pub fn block(&self, k: usize) -> Range<usize> {
        let p = STATES_PER_DG * self.n;
        if k == 0 {
            0..p
        } else {
            p + (k - 1) * self.n..p + k * self.n
        }
    }

    /// Initial state: primary droop steady state with v = 0, V̄ = V(0), ϑ = ρ̂ = 0.
    ///
    /// # Errors
    /// [`SimError::Plant`] if the droop steady state does not exist.
    pub fn initial_state(&self) -> Result<Vec<f64>, SimError> {
        let x0 = self.plant.primary_steady_state_state(&vec![0.0; self.n])?;
        let mut y = vec![0.0; self.dim()];
        y[..x0.len()].copy_from_slice(&x0);
        let vb = self.block(2).start;
        for i in 0..self.n {
            y[vb + i] = x0[STATES_PER_DG * i + 1];
        }
        Ok(y)
    }

    fn attack(list: &[EuFdi], t: f64, i: usize) -> f64 {
        list.iter().map(|a| a.component(t, i)).sum()
    }

    /// The true attacks on DG i at t: (γᵃᵢ(t) on the secondary input,
    /// γᴼᴸᵢ(t) on the average observer), summed over the scenario's attacks;
    /// (0, 0) without attacks. Evaluated at t itself (not capped at a
    /// segment's left limit): at a switching time this is the value after
    /// the switch.
    #[must_use]
    pub fn attack_values(&self, i: usize, t: f64) -> (f64, f64) {
        (
            Self::attack(&self.attack_u, t, i),
            Self::attack(&self.attack_ol, t, i),
        )
    }

    /// β(t) of the compensator.
    #[must_use]
    pub fn beta(&self, t: f64) -> f64 {
        self.s.beta(t)
    }

    /// The sharing term s_i = Σ_j a_ij (R_vir,j I_j − R_vir,i I_i).
    fn sharing(&self, y: &[f64], i: usize) -> f64 {
        sharing_term(&self.nbrs[i], |k| self.r_vir[k] * y[STATES_PER_DG * k], i)
    }
}

/// s_i = Σ_j a_ij (r_j − r_i) over DG i's neighbours `nbrs` (pairs (j, a_ij)),
/// with r_k = R_vir,k I_k given by `ri`.
fn sharing_term(nbrs: &[(usize, f64)], ri: impl Fn(usize) -> f64, i: usize) -> f64 {
    let r = ri(i);
    nbrs.iter().map(|&(j, a)| a * (ri(j) - r)).sum()
}

impl SecondarySettings {
    /// β(t) = max(exp(−c t²), floor), or exp(−c t²) for the literal law
    /// ([`paboc_controller::boundary_layer`]).
    #[must_use]
    pub fn beta(&self, t: f64) -> f64 {
        let floor = if self.literal { 0.0 } else { self.beta_floor };
        paboc_controller::boundary_layer(self.beta_c, floor, t)
    }
}

impl OdeSystem for SecondaryLoop {
    type Error = MgRhsError;

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.attack_u
            .iter()
            .chain(&self.attack_ol)
            .filter_map(|a| a.next_breakpoint(t))
            .filter(|&b| b > t)
            .min_by(f64::total_cmp)
    }

    /// Attacks are evaluated at their left limit at the segment's end.
    fn begin_segment(&mut self, t: f64, _y: &[f64]) {
        self.cap = self
            .next_breakpoint(t)
            .map_or(f64::INFINITY, f64::next_down);
    }

    fn dim(&self) -> usize {
        (STATES_PER_DG + 4) * self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), MgRhsError> {
        let n = self.n;
        let p = STATES_PER_DG * n;
        let (bv, bb, bt, br) = (p, p + n, p + 2 * n, p + 3 * n);
        self.plant
            .derivative(t, &y[..p], &y[bv..bv + n], &mut self.dplant);
        dy[..p].copy_from_slice(&self.dplant);
        let ta = t.min(self.cap);
        let vbar = &y[bb..bb + n];
        if self.ctl == MgController::Proposed {
            for j in 0..n {
                self.masks[j].apply(t, &vbar[j..=j], y[bt + j], &mut self.sent[j..=j])?;
            }
        }
        let beta = self.beta(t);
        for i in 0..n {
            let v_dot = self.dplant[STATES_PER_DG * i + 1];
            let s_i = self.sharing(y, i);
            let g_a = Self::attack(&self.attack_u, ta, i);
            let g_ol = Self::attack(&self.attack_ol, ta, i);
            let mut u = self.s.pinning[i] * (self.v_ref - vbar[i]) + s_i + g_a;
            // ξᵢ = Σⱼ aᵢⱼ (what j sends − V̄ᵢ): masked for the proposed layer.
            let sent: &[f64] = match self.ctl {
                MgController::Proposed => &self.sent,
                MgController::Conventional => vbar,
            };
            let xi: f64 = self.nbrs[i]
                .iter()
                .map(|&(j, a)| a * (sent[j] - vbar[i]))
                .sum();
            let mut dvbar = [0.0];
            dy[bt + i] = self.observers[i]
                .derivative(&vbar[i..=i], y[bt + i], &[xi], &[v_dot + g_ol], &mut dvbar)
                .map_err(|source| MgRhsError::Observer { dg: i + 1, source })?;
            dy[bb + i] = dvbar[0];
            match self.ctl {
                MgController::Conventional => dy[br + i] = 0.0,
                MgController::Proposed => {
                    // The CPL compensator on the local error wᵢ.
                    let mut g = [(y[STATES_PER_DG * i + 1] - self.v_ref) - s_i];
                    let w_norm = paboc_controller::compensate(&mut g, beta, y[br + i])
                        .map_err(|source| MgRhsError::Compensator { dg: i + 1, source })?;
                    u -= g[0];
                    dy[br + i] = self.s.alpha[i] * w_norm;
                }
            }
            dy[bv + i] = u;
        }
        Ok(())
    }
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
    let method = Method::Rosenbrock(scn.integrator.scheme);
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
                .mcap_extras(McapExtras::of_run(DataKind::Microgrid, &meta, &scn.source)),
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

// ---------------------------------------------------------------------------
// Scenario file.

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    version: Spanned<i64>,
    kind: Spanned<String>,
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    #[allow(dead_code, reason = "free text")]
    description: Option<String>,
    microgrid: Spanned<toml::Value>,
    secondary: Spanned<RawSecondary>,
    #[serde(default)]
    attack: Vec<Spanned<RawAttack>>,
    simulation: Spanned<RawSimulation>,
    integrator: Spanned<RawIntegrator>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSecondary {
    adjacency: Spanned<Vec<Vec<f64>>>,
    pinning: Spanned<Vec<f64>>,
    q: Spanned<Vec<f64>>,
    alpha: Spanned<Vec<f64>>,
    mask: Spanned<RawMask>,
    boundary_layer: Spanned<RawBoundary>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMask {
    kind: Spanned<String>,
    offset: Spanned<Vec<f64>>,
    #[serde(default)]
    decay: Option<Spanned<f64>>,
    #[serde(default)]
    phi: Option<Spanned<f64>>,
    #[serde(default)]
    sigma: Option<Spanned<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBoundary {
    c: Spanned<f64>,
    floor: Spanned<f64>,
    #[serde(default)]
    literal: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAttack {
    layer: Spanned<String>,
    onset: Spanned<f64>,
    k: Spanned<Vec<f64>>,
    kappa: Spanned<Vec<f64>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSimulation {
    t_end: Spanned<f64>,
    record_interval: Spanned<f64>,
    measure_from: Spanned<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntegrator {
    method: Spanned<String>,
    rtol: Spanned<f64>,
    atol: Spanned<f64>,
    max_step: Spanned<f64>,
    max_steps: Spanned<u64>,
}

struct Ctx<'a> {
    src: &'a str,
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, span: Range<usize>, field: &str, message: impl Into<String>) -> ScenarioError {
        let (line, column) = line_col(self.src, span.start);
        ScenarioError {
            file: self.file.to_owned(),
            line,
            column,
            field: field.to_owned(),
            message: message.into(),
        }
    }
    fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if x.is_finite() && x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(v.span(), field, format!("is {x}: must be finite and > 0")))
        }
    }
    fn vec_n(
        &self,
        v: &Spanned<Vec<f64>>,
        field: &str,
        n: usize,
        nonneg: bool,
    ) -> Result<Vec<f64>, ScenarioError> {
        let x = v.get_ref();
        if x.len() != n {
            return Err(self.err(
                v.span(),
                field,
                format!("has {} entries: expected one per DG ({n})", x.len()),
            ));
        }
        if let Some((k, e)) = x
            .iter()
            .enumerate()
            .find(|(_, e)| !e.is_finite() || (nonneg && **e < 0.0))
        {
            let req = if nonneg { "finite and ≥ 0" } else { "finite" };
            return Err(self.err(
                v.span(),
                field,
                format!("entry {} is {e}: must be {req}", k + 1),
            ));
        }
        Ok(x.clone())
    }
}

impl MicrogridScenario {
    /// Parses and validates a microgrid scenario; `file` names it in messages.
    ///
    /// # Errors
    /// A [`ScenarioError`] naming file, line, column and field.
    #[allow(clippy::too_many_lines, reason = "one pass over the file's tables")]
    pub fn from_toml_str(src: &str, file: &str) -> Result<Self, ScenarioError> {
        let ctx = Ctx { src, file };
        let raw: RawFile = toml::from_str(src).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_col(src, s.start));
            ScenarioError {
                file: file.to_owned(),
                line,
                column,
                field: e.message().split('`').nth(1).unwrap_or("").to_owned(),
                message: e.message().trim().to_owned(),
            }
        })?;
        if *raw.version.get_ref() != 1 {
            return Err(ctx.err(raw.version.span(), "version", "must be 1"));
        }
        if raw.kind.get_ref() != "microgrid" {
            return Err(ctx.err(
                raw.kind.span(),
                "kind",
                format!("is \"{}\": must be \"microgrid\"", raw.kind.get_ref()),
            ));
        }
        let mg_span = raw.microgrid.span();
        let spec: MicrogridSpec =
            raw.microgrid
                .get_ref()
                .clone()
                .try_into()
                .map_err(|e: toml::de::Error| {
                    ctx.err(mg_span.clone(), "microgrid", e.message().trim().to_owned())
                })?;
        Microgrid::from_spec(&spec)
            .map_err(|e| ctx.err(mg_span.clone(), "microgrid", e.to_string()))?;
        let n = spec.dgs.len();
        let sec = raw.secondary.get_ref();
        let adj = sec.adjacency.get_ref();
        if adj.len() != n || adj.iter().any(|r| r.len() != n) {
            return Err(ctx.err(
                sec.adjacency.span(),
                "secondary.adjacency",
                format!("must be {n} × {n} (one row and column per DG)"),
            ));
        }
        for (i, r) in adj.iter().enumerate() {
            for (j, &a) in r.iter().enumerate() {
                if !(a.is_finite() && a >= 0.0) || (i == j && a != 0.0) {
                    return Err(ctx.err(
                        sec.adjacency.span(),
                        "secondary.adjacency",
                        format!(
                            "a_{}{} = {a}: entries must be finite and ≥ 0, diagonal 0",
                            i + 1,
                            j + 1
                        ),
                    ));
                }
            }
        }
        let pinning = ctx.vec_n(&sec.pinning, "secondary.pinning", n, true)?;
        let q = ctx.vec_n(&sec.q, "secondary.q", n, true)?;
        let alpha = ctx.vec_n(&sec.alpha, "secondary.alpha", n, true)?;
        let m = sec.mask.get_ref();
        let offset = ctx.vec_n(&m.offset, "secondary.mask.offset", n, false)?;
        let need = |v: &Option<Spanned<f64>>, f: &str| -> Result<f64, ScenarioError> {
            v.as_ref().map_or_else(
                || Err(ctx.err(sec.mask.span(), f, "missing for this mask kind")),
                |x| ctx.positive(x, f),
            )
        };
        let mask = match m.kind.get_ref().as_str() {
            "additive" => MaskChoice::Additive {
                offset,
                decay: need(&m.decay, "secondary.mask.decay")?,
            },
            "multiplicative" => MaskChoice::Multiplicative {
                phi: need(&m.phi, "secondary.mask.phi")?,
                sigma: need(&m.sigma, "secondary.mask.sigma")?,
                offset,
            },
            "none" => MaskChoice::None,
            other => {
                return Err(ctx.err(
                    m.kind.span(),
                    "secondary.mask.kind",
                    format!("is \"{other}\": must be additive, multiplicative or none"),
                ));
            }
        };
        let bl = sec.boundary_layer.get_ref();
        let secondary = SecondarySettings {
            adjacency: adj.clone(),
            pinning,
            q,
            alpha,
            mask,
            beta_c: ctx.positive(&bl.c, "secondary.boundary_layer.c")?,
            beta_floor: ctx.positive(&bl.floor, "secondary.boundary_layer.floor")?,
            literal: bl.literal,
        };
        let mut attacks = Vec::new();
        for (k, a) in raw.attack.iter().enumerate() {
            let a = a.get_ref();
            let f = |s: &str| format!("attack[{}].{s}", k + 1);
            let on_input = match a.layer.get_ref().as_str() {
                "input" => true,
                "observer" => false,
                other => {
                    return Err(ctx.err(
                        a.layer.span(),
                        &f("layer"),
                        format!("is \"{other}\": must be input or observer"),
                    ));
                }
            };
            let kk = ctx.vec_n(&a.k, &f("k"), n, false)?;
            let kappa = ctx.vec_n(&a.kappa, &f("kappa"), n, false)?;
            let onset = *a.onset.get_ref();
            let window = Window::from_onset(onset)
                .map_err(|e| ctx.err(a.onset.span(), &f("onset"), e.to_string()))?;
            let signal = EuFdi::new(kk, kappa, window)
                .map_err(|e| ctx.err(a.k.span(), &f("k"), e.to_string()))?;
            attacks.push(MgAttack { on_input, signal });
        }
        let sim = raw.simulation.get_ref();
        let t_end = ctx.positive(&sim.t_end, "simulation.t_end")?;
        let record_interval = ctx.positive(&sim.record_interval, "simulation.record_interval")?;
        let measure_from = *sim.measure_from.get_ref();
        if !(measure_from.is_finite() && (0.0..=t_end).contains(&measure_from)) {
            return Err(ctx.err(
                sim.measure_from.span(),
                "simulation.measure_from",
                format!("is {measure_from}: must lie in [0, t_end]"),
            ));
        }
        let ig = raw.integrator.get_ref();
        let scheme = match ig.method.get_ref().as_str() {
            "ros34pw2" => RosenbrockScheme::Ros34pw2,
            "rodas4" => RosenbrockScheme::Rodas4,
            other => {
                return Err(ctx.err(
                    ig.method.span(),
                    "integrator.method",
                    format!("is \"{other}\": must be ros34pw2 or rodas4 (the plant is stiff)"),
                ));
            }
        };
        let atol = *ig.atol.get_ref();
        if !(atol.is_finite() && atol >= 0.0) {
            return Err(ctx.err(ig.atol.span(), "integrator.atol", "must be finite and ≥ 0"));
        }
        if *ig.max_steps.get_ref() == 0 {
            return Err(ctx.err(ig.max_steps.span(), "integrator.max_steps", "must be ≥ 1"));
        }
        Ok(Self {
            name: raw.name.unwrap_or_else(|| "microgrid".to_owned()),
            file: file.to_owned(),
            source: src.to_owned(),
            spec,
            secondary,
            attacks,
            attacks_enabled: true,
            t_end,
            record_interval,
            measure_from,
            integrator: MgIntegrator {
                scheme,
                rtol: ctx.positive(&ig.rtol, "integrator.rtol")?,
                atol,
                max_step: ctx.positive(&ig.max_step, "integrator.max_step")?,
                max_steps: *ig.max_steps.get_ref(),
            },
        })
    }

    /// Reads and validates a scenario file.
    ///
    /// # Errors
    /// A [`ScenarioError`] (I/O errors have line 0).
    pub fn from_file(path: &Path) -> Result<Self, ScenarioError> {
        let (src, file) = crate::scenario::read_scenario_file(path)?;
        Self::from_toml_str(&src, &file)
    }

    /// The embedded case study (`scenarios/microgrid.toml`).
    ///
    /// # Panics
    /// Never in a released build: the embedded file is validated by the tests.
    #[must_use]
    pub fn case_study() -> Self {
        #[allow(clippy::expect_used, reason = "the embedded file is checked by tests")]
        Self::from_toml_str(MICROGRID_TOML, MICROGRID_NAME)
            .expect("the embedded microgrid scenario is valid")
    }

    /// The earliest attack onset, if any attack is enabled.
    #[must_use]
    pub fn attack_onset(&self) -> Option<f64> {
        if !self.attacks_enabled {
            return None;
        }
        self.attacks
            .iter()
            .map(|a| a.signal.window().onset())
            .min_by(f64::total_cmp)
    }
}
