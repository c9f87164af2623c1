//! The scenario file as written (TOML, `version = 1`), before validation.
//!
//! Every table rejects unknown keys. Fields that later validation may reject
//! are wrapped in [`Spanned`] so the error can name the line and column.

use serde::Deserialize;
use toml::Spanned;

/// A matrix as an array of rows.
pub type RawMatrix = Vec<Vec<f64>>;

/// The whole file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawScenario {
    /// Format version; must be 1.
    pub version: Spanned<i64>,
    /// Short name of the scenario.
    #[serde(default)]
    pub name: Option<String>,
    /// Free text.
    #[serde(default)]
    pub description: Option<String>,
    /// Common exosystem of all leaders.
    pub exosystem: Spanned<RawExosystem>,
    /// Leaders, `[[leader]]`.
    #[serde(default)]
    pub leader: Vec<Spanned<RawLeader>>,
    /// Named follower types, `[follower_type.NAME]`.
    #[serde(default)]
    pub follower_type: std::collections::BTreeMap<String, Spanned<RawFollowerType>>,
    /// Followers, `[[follower]]`.
    #[serde(default)]
    pub follower: Vec<Spanned<RawFollower>>,
    /// The signed digraph.
    pub graph: Spanned<RawGraph>,
    /// Default tuning gains.
    #[serde(default)]
    pub gains: Option<Spanned<RawGains>>,
    /// Privacy masks.
    #[serde(default)]
    pub masks: Option<Spanned<RawMasks>>,
    /// Attacks, `[[attack]]`.
    #[serde(default)]
    pub attack: Vec<Spanned<RawAttack>>,
    /// Run settings.
    #[serde(default)]
    pub simulation: Option<Spanned<RawSimulation>>,
    /// Integrator settings.
    #[serde(default)]
    pub integrator: Option<Spanned<RawIntegrator>>,
    /// Figure settings.
    #[serde(default)]
    pub figures: Option<Spanned<RawFigures>>,
}

/// A run of `[[follower]]` blocks cut out of a file by the split reader.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFollowers {
    /// The blocks, in file order.
    #[serde(default)]
    pub follower: Vec<Spanned<RawFollower>>,
}

/// A run of `[[attack]]` blocks cut out of a file by the split reader.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAttacks {
    /// The blocks, in file order.
    #[serde(default)]
    pub attack: Vec<Spanned<RawAttack>>,
}

/// `[exosystem]`: ẋ_r = S x_r, y_r = R x_r.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawExosystem {
    /// S (l × l).
    #[serde(rename = "S")]
    pub s: Spanned<RawMatrix>,
    /// R (z × l).
    #[serde(rename = "R")]
    pub r: Spanned<RawMatrix>,
}

/// `[[leader]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawLeader {
    /// The paper's label, N+1..N+M.
    pub id: Spanned<i64>,
    /// x_r(0).
    pub x0: Spanned<Vec<f64>>,
}

/// `[follower_type.NAME]`: matrices shared by several followers.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFollowerType {
    /// A (n × n).
    #[serde(rename = "A", default)]
    pub a: Option<Spanned<RawMatrix>>,
    /// B (n × m).
    #[serde(rename = "B", default)]
    pub b: Option<Spanned<RawMatrix>>,
    /// C (z × n).
    #[serde(rename = "C", default)]
    pub c: Option<Spanned<RawMatrix>>,
    /// Riccati weight Q (n × n).
    #[serde(rename = "Q", default)]
    pub q: Option<Spanned<RawMatrix>>,
    /// Riccati weight U (m × m).
    #[serde(rename = "U", default)]
    pub u: Option<Spanned<RawMatrix>>,
}

/// `[[follower]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFollower {
    /// The paper's label, 1..N.
    pub id: Spanned<i64>,
    /// Name of a `[follower_type.NAME]` to take matrices from.
    #[serde(rename = "type", default)]
    pub type_name: Option<Spanned<String>>,
    /// A, overriding the type's.
    #[serde(rename = "A", default)]
    pub a: Option<Spanned<RawMatrix>>,
    /// B, overriding the type's.
    #[serde(rename = "B", default)]
    pub b: Option<Spanned<RawMatrix>>,
    /// C, overriding the type's.
    #[serde(rename = "C", default)]
    pub c: Option<Spanned<RawMatrix>>,
    /// Q, overriding the type's.
    #[serde(rename = "Q", default)]
    pub q: Option<Spanned<RawMatrix>>,
    /// U, overriding the type's.
    #[serde(rename = "U", default)]
    pub u: Option<Spanned<RawMatrix>>,
    /// x_i(0).
    pub x0: Spanned<Vec<f64>>,
    /// Per-follower adaptive coupling gain q_i.
    #[serde(default)]
    pub q_gain: Option<Spanned<f64>>,
    /// Per-follower compensator gain α_i.
    #[serde(default)]
    pub alpha: Option<Spanned<f64>>,
    /// Per-follower smoothing rate c_i.
    #[serde(default)]
    pub c_gain: Option<Spanned<f64>>,
}

/// `[graph]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGraph {
    /// Follower edges j → i.
    #[serde(default)]
    pub edges: Vec<Spanned<RawEdge>>,
    /// Leader pinning edges r → i.
    #[serde(default)]
    pub pinning: Vec<Spanned<RawPin>>,
}

/// One follower edge.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEdge {
    /// Sender j (1-based).
    pub from: i64,
    /// Receiver i (1-based).
    pub to: i64,
    /// a_ij.
    pub weight: f64,
}

/// One pinning edge.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPin {
    /// Leader label (N+1..N+M).
    pub leader: i64,
    /// Follower label (1..N).
    pub follower: i64,
    /// g_ir.
    pub gain: f64,
}

/// `[gains]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawGains {
    /// Adaptive coupling gain q.
    #[serde(default)]
    pub q: Option<Spanned<f64>>,
    /// Compensator gain α.
    #[serde(default)]
    pub alpha: Option<Spanned<f64>>,
    /// Smoothing rate c in exp(−c t²).
    #[serde(default)]
    pub c: Option<Spanned<f64>>,
    /// Boundary-layer floor β_min.
    #[serde(default)]
    pub beta_min: Option<Spanned<f64>>,
}

/// `[masks]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMasks {
    /// Leader mask.
    #[serde(default)]
    pub leader: Option<Spanned<RawMask>>,
    /// Follower mask.
    #[serde(default)]
    pub follower: Option<Spanned<RawMask>>,
    /// Mask kind: `paper` (default), `paper-secret`, `multi-exp`,
    /// `dp-laplace`, `dp-gaussian`.
    #[serde(default)]
    pub kind: Option<Spanned<String>>,
    /// Master key of the per-agent secrets (≥ 0; not published).
    #[serde(default)]
    pub key: Option<Spanned<i64>>,
    /// `multi-exp`: damped terms per component.
    #[serde(default)]
    pub terms: Option<Spanned<i64>>,
    /// `multi-exp`: smallest decay rate.
    #[serde(default)]
    pub rate_min: Option<Spanned<f64>>,
    /// `multi-exp`: largest decay rate.
    #[serde(default)]
    pub rate_max: Option<Spanned<f64>>,
    /// `dp-*`: sample grid Δ (s).
    #[serde(default)]
    pub noise_grid: Option<Spanned<f64>>,
    /// `dp-*`: initial noise scale b₀.
    #[serde(default)]
    pub noise_scale: Option<Spanned<f64>>,
    /// `dp-*`: decay rate λ of the scale.
    #[serde(default)]
    pub noise_decay: Option<Spanned<f64>>,
    /// `dp-*`: adjacency radius α of the stated budget (‖x − x'‖ ≤ α).
    #[serde(default)]
    pub sensitivity: Option<Spanned<f64>>,
    /// `dp-gaussian`: δ of the (ε, δ) budget.
    #[serde(default)]
    pub dp_delta: Option<Spanned<f64>>,
}

/// One mask's parameters.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawMask {
    /// φ > 0.
    pub phi: Spanned<f64>,
    /// σ > 0.
    pub sigma: Spanned<f64>,
    /// δ > 0 (leader mask only).
    #[serde(default)]
    pub delta: Option<Spanned<f64>>,
    /// ℘ (component-wise non-zero).
    pub offset: Spanned<Vec<f64>>,
}

/// `[[attack]]`: one signal on one follower's layer; signals on the same
/// follower and layer add up.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawAttack {
    /// Follower label (1-based).
    pub follower: Spanned<i64>,
    /// `actuator` (γᵃ, the CPL) or `observer` (γᴼᴸ, the OL).
    pub layer: Spanned<String>,
    /// Signal class.
    pub kind: Spanned<String>,
    /// Onset time (default 0).
    #[serde(default)]
    pub onset: Option<Spanned<f64>>,
    /// End time (default: never).
    #[serde(default)]
    pub end: Option<Spanned<f64>>,
    /// `exponential`: amplitudes kⱼ.
    #[serde(default)]
    pub k: Option<Spanned<Vec<f64>>>,
    /// `exponential`: rates κⱼ.
    #[serde(default)]
    pub kappa: Option<Spanned<Vec<f64>>>,
    /// `exponential`: `absolute` (the paper's literal form) or `onset`.
    #[serde(default)]
    pub time_origin: Option<Spanned<String>>,
    /// `constant`: the bias; `sinusoid`, `bounded_derivative`: amplitude.
    #[serde(default)]
    pub value: Option<Spanned<Vec<f64>>>,
    /// `ramp`: slope per component.
    #[serde(default)]
    pub slope: Option<Spanned<Vec<f64>>>,
    /// `polynomial`: coefficients per component, lowest power first.
    #[serde(default)]
    pub coefficients: Option<Spanned<Vec<Vec<f64>>>>,
    /// `sinusoid`: amplitude per component.
    #[serde(default)]
    pub amplitude: Option<Spanned<Vec<f64>>>,
    /// `sinusoid`, `sign_switching`: angular frequency (rad/s).
    #[serde(default)]
    pub omega: Option<Spanned<Vec<f64>>>,
    /// `sinusoid`: phase (rad).
    #[serde(default)]
    pub phase: Option<Spanned<Vec<f64>>>,
    /// `bounded_derivative`: bound on |γ̇|.
    #[serde(default)]
    pub bound: Option<Spanned<f64>>,
    /// `random_walk`: standard deviation of the increments per √s.
    #[serde(default)]
    pub sigma: Option<Spanned<Vec<f64>>>,
    /// `random_walk`: seed.
    #[serde(default)]
    pub seed: Option<Spanned<i64>>,
    /// `random_walk`: grid step (s).
    #[serde(default)]
    pub step: Option<Spanned<f64>>,
    /// `sign_switching`: period of the sign switch (s).
    #[serde(default)]
    pub period: Option<Spanned<f64>>,
    /// `super_exponential`: rate c in k·exp(c t²).
    #[serde(default)]
    pub rate: Option<Spanned<Vec<f64>>>,
}

/// `[simulation]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSimulation {
    /// `proposed` or `standard`.
    #[serde(default)]
    pub protocol: Option<Spanned<String>>,
    /// Start time (default 0).
    #[serde(default)]
    pub t_start: Option<Spanned<f64>>,
    /// End time.
    #[serde(default)]
    pub t_end: Option<Spanned<f64>>,
    /// Record interval (default 0.01 s).
    #[serde(default)]
    pub record_interval: Option<Spanned<f64>>,
    /// Stop when any |state| exceeds this.
    #[serde(default)]
    pub blow_up: Option<Spanned<f64>>,
    /// Time windows for the summary's max distance, `[[t0, t1], ...]`.
    #[serde(default)]
    pub phases: Option<Spanned<Vec<Vec<f64>>>>,
}

/// `[integrator]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIntegrator {
    /// `rosenbrock`, `bdf`, `dopri5` or `rk4`.
    #[serde(default)]
    pub method: Option<Spanned<String>>,
    /// Relative tolerance.
    #[serde(default)]
    pub rtol: Option<Spanned<f64>>,
    /// Absolute tolerance.
    #[serde(default)]
    pub atol: Option<Spanned<f64>>,
    /// Fixed step (rk4) or initial step.
    #[serde(default)]
    pub step: Option<Spanned<f64>>,
    /// Largest step.
    #[serde(default)]
    pub max_step: Option<Spanned<f64>>,
    /// Step budget.
    #[serde(default)]
    pub max_steps: Option<Spanned<i64>>,
    /// `analytic` (default) or `finite-differences`: where the stiff
    /// methods take ∂f/∂y from.
    #[serde(default)]
    pub jacobian: Option<Spanned<String>>,
    /// `auto` (default), `dense`, `sparse-lu` or `gmres`.
    #[serde(default)]
    pub linear_solver: Option<Spanned<String>>,
}

/// `[figures]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFigures {
    /// Snapshot times for the standard protocol.
    #[serde(default)]
    pub snapshots_standard: Option<Spanned<Vec<f64>>>,
    /// Snapshot times for the proposed protocol.
    #[serde(default)]
    pub snapshots_proposed: Option<Spanned<Vec<f64>>>,
    /// Leader whose masked and unmasked state is plotted (label).
    #[serde(default)]
    pub mask_leader: Option<Spanned<i64>>,
    /// Follower whose masked and unmasked ζ is plotted (label).
    #[serde(default)]
    pub mask_follower: Option<Spanned<i64>>,
}
