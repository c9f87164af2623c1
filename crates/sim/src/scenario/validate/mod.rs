//! Validation of a parsed scenario into [`Scenario`], one section at a time:
//! the exosystem, followers and leaders (`agents`), the graph, the masks, the
//! attacks and the run settings (`settings`), on the checks of `ctx`.

use nalgebra::{DMatrix, DVector};
use paboc_graph::SignedDigraph;
use serde::Serialize;
use toml::Spanned;

pub use super::mask_kind::{MaskKind, Masking};
use super::raw;
use super::split::{Chunk, Split};
use super::{ScenarioError, line_col};

mod agents;
mod attacks;
mod ctx;
mod graph;
mod masks;
mod settings;

/// Which protocol a run uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Protocol {
    /// The paper's proposed protocol: masked data, exp(ϑ) observer, compensator.
    Proposed,
    /// The standard protocol of the paper's comparison (eq. 31).
    Standard,
}

impl Protocol {
    /// The name used in files and on the command line.
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Protocol::Proposed => "proposed",
            Protocol::Standard => "standard",
        }
    }
}

/// Integration methods.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum IntegratorMethod {
    /// Linearly implicit Rosenbrock method (stiff).
    Rosenbrock,
    /// Adaptive Dormand–Prince 5(4).
    Dopri5,
    /// Fixed-step classic Runge–Kutta 4.
    Rk4,
    /// Variable-order BDF/NDF (stiff, implicit, Jacobian and LU reuse).
    Bdf,
}

/// Where an attack enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum AttackLayer {
    /// γᵃᵢ on the plant input (the cyber-physical layer).
    Actuator,
    /// γᴼᴸᵢ on the observer dynamics (the observer layer).
    Observer,
}

/// The leaders' common exosystem and one leader.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaderSpec {
    /// The paper's label (N+1..N+M).
    pub id: usize,
    /// x_r(0).
    pub x0: DVector<f64>,
}

/// One follower as described in the file.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FollowerSpec {
    /// The paper's label (1..N).
    pub id: usize,
    /// The follower type name, if any.
    pub type_name: Option<String>,
    /// Aᵢ (n × n).
    pub a: DMatrix<f64>,
    /// Bᵢ (n × m).
    pub b: DMatrix<f64>,
    /// Cᵢ (z × n).
    pub c: DMatrix<f64>,
    /// Qᵢ (n × n), symmetric positive definite (checked by the regulator).
    pub q: DMatrix<f64>,
    /// Uᵢ (m × m), symmetric positive definite (checked by the regulator).
    pub u: DMatrix<f64>,
    /// xᵢ(0).
    pub x0: DVector<f64>,
    /// Adaptive coupling gain qᵢ > 0.
    pub q_gain: f64,
    /// Compensator gain αᵢ > 0.
    pub alpha: f64,
    /// Smoothing rate cᵢ > 0 in exp(−cᵢt²).
    pub c_gain: f64,
    /// Where A, B, C, Q, U were given: (field path, line, column), in this order.
    #[serde(skip)]
    pub origins: [(String, usize, usize); 5],
}

impl FollowerSpec {
    /// `file:line:column: field` of matrix `name` ("A", "B", "C", "Q" or
    /// "U") as given in the scenario file (the follower's own entry or its
    /// `follower_type`).
    #[must_use]
    pub fn location(&self, name: &str, file: &str) -> String {
        let k = ["A", "B", "C", "Q", "U"]
            .iter()
            .position(|n| *n == name)
            .unwrap_or(0);
        let (field, line, column) = &self.origins[k];
        format!("{file}:{line}:{column}: {field}")
    }
}

/// Parameters of a privacy mask (φ, σ, δ, ℘).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaskSpec {
    /// φ > 0.
    pub phi: f64,
    /// σ > 0.
    pub sigma: f64,
    /// δ > 0 (leader mask only).
    pub delta: Option<f64>,
    /// ℘, one entry per exosystem state, each non-zero.
    pub offset: Vec<f64>,
}

/// One attack signal on one follower's layer, with its parameters.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct AttackEntry {
    /// Follower (0-based).
    pub follower: usize,
    /// Layer.
    pub layer: AttackLayer,
    /// The signal class name as written (`exponential`, `constant`, …).
    pub kind: String,
    /// The validated signal.
    pub signal: AttackParams,
}

/// Validated parameters of one attack signal; the simulation turns them into
/// `paboc_plant` attack signals.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum AttackParams {
    /// kⱼ·exp(κⱼ·t) (Definition 5).
    Exponential {
        /// Amplitudes kⱼ.
        k: Vec<f64>,
        /// Rates κⱼ.
        kappa: Vec<f64>,
        /// Exponent uses absolute time (the paper) or time since onset.
        from_onset: bool,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// Constant bias.
    Constant {
        /// Bias.
        value: Vec<f64>,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// slope·(t − onset).
    Ramp {
        /// Slopes.
        slope: Vec<f64>,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// Σ_k c_k (t − onset)^k per component.
    Polynomial {
        /// Coefficients per component, lowest power first.
        coefficients: Vec<Vec<f64>>,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// amplitude·sin(ω t + phase).
    Sinusoid {
        /// Amplitudes.
        amplitude: Vec<f64>,
        /// Angular frequencies.
        omega: Vec<f64>,
        /// Phases.
        phase: Vec<f64>,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// amplitude·sin(ω(t − onset)) with |amplitude|·ω ≤ bound, so |γ̇| ≤ bound.
    BoundedDerivative {
        /// Amplitudes.
        amplitude: Vec<f64>,
        /// Angular frequencies.
        omega: Vec<f64>,
        /// Bound on |γ̇|.
        bound: f64,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// Seeded random walk.
    RandomWalk {
        /// Increment standard deviation per √s.
        sigma: Vec<f64>,
        /// Seed.
        seed: u64,
        /// Grid step.
        step: f64,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// k·exp(c·t²) growth.
    SuperExponential {
        /// Amplitudes.
        k: Vec<f64>,
        /// Rates c.
        rate: Vec<f64>,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
    /// k·exp(κ t) multiplied by a square wave of the given period.
    SignSwitching {
        /// Amplitudes.
        k: Vec<f64>,
        /// Rates.
        kappa: Vec<f64>,
        /// Period of the sign switch.
        period: f64,
        /// Onset.
        onset: f64,
        /// End.
        end: Option<f64>,
    },
}

/// Run settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulationSettings {
    /// Protocol (the CLI may override it).
    pub protocol: Protocol,
    /// Start time.
    pub t_start: f64,
    /// End time.
    pub t_end: f64,
    /// Record interval (s).
    pub record_interval: f64,
    /// Stop when any |state| exceeds this bound.
    pub blow_up: f64,
    /// Windows [t0, t1] for the summary's max distance per phase.
    pub phases: Vec<[f64; 2]>,
}

/// Integrator settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct IntegratorSettings {
    /// Method.
    pub method: IntegratorMethod,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance.
    pub atol: f64,
    /// Fixed step (rk4) or initial step (adaptive methods; `None`: automatic).
    pub step: Option<f64>,
    /// Largest step (`None`: the record interval is no limit, the horizon is).
    pub max_step: Option<f64>,
    /// Step budget.
    pub max_steps: u64,
    /// Whether the stiff methods use the fast path's analytic Jacobian
    /// (`integrator.jacobian = "analytic"`, the default) or finite
    /// differences on the sparsity pattern (`"finite-differences"`).
    pub analytic_jacobian: bool,
    /// Linear solver of the stiff methods (`integrator.linear_solver`).
    pub linear_solver: crate::integrate::LinearChoice,
}

/// Figure settings.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FigureSettings {
    /// Snapshot times for the standard protocol.
    pub snapshots_standard: Vec<f64>,
    /// Snapshot times for the proposed protocol.
    pub snapshots_proposed: Vec<f64>,
    /// Leader whose masked and unmasked state is plotted (0-based).
    pub mask_leader: usize,
    /// Follower whose masked and unmasked ζ is plotted (0-based).
    pub mask_follower: usize,
}

/// A validated scenario: every shape agrees, every number is finite and in
/// range, the graph is well formed. (Control-theoretic assumptions are the
/// business of `paboc check`, not of parsing.)
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scenario {
    /// Name of the scenario.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file it came from, as given.
    pub file: String,
    /// The text it was parsed from (recorded with a run: its SHA-256 in the
    /// metadata, the text itself as `scenario.toml` and an MCAP attachment).
    /// Shared (not copied) by the run's recorders.
    #[serde(skip)]
    pub source: std::sync::Arc<str>,
    /// Exosystem S (l × l).
    pub s: DMatrix<f64>,
    /// Exosystem output R (z × l).
    pub r: DMatrix<f64>,
    /// Leaders, in label order.
    pub leaders: Vec<LeaderSpec>,
    /// Followers, in label order.
    pub followers: Vec<FollowerSpec>,
    /// The signed digraph.
    #[serde(skip)]
    pub graph: SignedDigraph,
    /// Boundary-layer floor β_min of the compensator.
    pub beta_min: f64,
    /// Leader mask (`None`: unmasked).
    pub leader_mask: Option<MaskSpec>,
    /// Follower mask (`None`: unmasked).
    pub follower_mask: Option<MaskSpec>,
    /// Which masks the proposed protocol applies (`[masks] kind`, `key`).
    /// For [`MaskKind::Paper`] the masks are `leader_mask` / `follower_mask`;
    /// for the other kinds those are `None` and every agent's mask is built
    /// from the kind and the key ([`Scenario::agent_masks`]).
    pub masking: Masking,
    /// Attacks.
    pub attacks: Vec<AttackEntry>,
    /// Run settings.
    pub simulation: SimulationSettings,
    /// Integrator settings.
    pub integrator: IntegratorSettings,
    /// Figure settings.
    pub figures: FigureSettings,
}

impl Scenario {
    /// Parses and validates a scenario; `file` is used in error messages.
    ///
    /// A file with `[[follower]]` / `[[attack]]` blocks or a `[graph]`
    /// `edges` array is read by the split reader (the header document parsed
    /// whole, the blocks and the array elements in bounded chunks: peak
    /// memory holds no parse tree of the whole file); on any error the file
    /// is parsed whole again, and that parse's error is returned, so messages
    /// are those of [`Scenario::from_toml_str_whole`].
    ///
    /// # Errors
    /// A [`ScenarioError`] naming file, line, column and field.
    pub fn from_toml_str(src: &str, file: &str) -> Result<Scenario, ScenarioError> {
        if let Some(split) = super::split::split(src) {
            let ctx = Ctx::new(src, file);
            if let Ok(s) = ctx.scenario_split(&split) {
                return Ok(s);
            }
        }
        Scenario::from_toml_str_whole(src, file)
    }

    /// Parses and validates a scenario as one TOML document (the reference
    /// of [`Scenario::from_toml_str`]'s split reader, and its error path).
    ///
    /// # Errors
    /// A [`ScenarioError`] naming file, line, column and field.
    pub fn from_toml_str_whole(src: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let ctx = Ctx::new(src, file);
        let raw: raw::RawScenario = toml::from_str(src).map_err(|e| {
            let (line, column) = e.span().map_or((0, 0), |s| line_col(src, s.start));
            // The parser gives a position; the field path is read off the
            // text there ("missing field `x`" names the key inside the table).
            let msg = e.message();
            let missing = msg
                .strip_prefix("missing field `")
                .and_then(|r| r.split('`').next());
            let field = match e.span() {
                Some(s) => super::locate::field_at(src, s.start, missing),
                None => missing.unwrap_or("<top level>").to_owned(),
            };
            ScenarioError {
                file: file.to_owned(),
                line,
                column,
                field,
                message: msg.trim().to_owned(),
            }
        })?;
        ctx.scenario(raw, None)
    }

    /// Reads and validates a scenario file.
    ///
    /// # Errors
    /// A [`ScenarioError`] (I/O errors have line 0).
    pub fn from_file(path: &std::path::Path) -> Result<Scenario, ScenarioError> {
        let (src, file) = crate::scenario::read_scenario_file(path)?;
        Scenario::from_toml_str(&src, &file)
    }

    /// The embedded default (the paper's case study).
    ///
    /// # Panics
    /// Never in a released build: the embedded file is validated by the test suite.
    #[must_use]
    pub fn paper() -> Scenario {
        #[allow(clippy::expect_used, reason = "the embedded file is checked by tests")]
        Scenario::from_toml_str(super::PAPER_TOML, super::PAPER_NAME)
            .expect("the embedded paper scenario is valid")
    }

    /// Number of followers N.
    #[must_use]
    pub fn n_followers(&self) -> usize {
        self.followers.len()
    }

    /// Number of leaders M.
    #[must_use]
    pub fn n_leaders(&self) -> usize {
        self.leaders.len()
    }

    /// Dimension l of the exosystem state.
    #[must_use]
    pub fn leader_dim(&self) -> usize {
        self.s.nrows()
    }

    /// Output dimension z.
    #[must_use]
    pub fn output_dim(&self) -> usize {
        self.r.nrows()
    }
}

/// What the spans a [`Ctx`] checks refer to.
#[derive(Clone, Copy)]
pub(super) enum SpanMap<'a> {
    /// The file itself.
    File,
    /// The split reader's header document.
    Header(&'a Split),
    /// A chunk of the file starting at byte `start`, a line start of line `line`.
    Chunk { start: usize, line: usize },
}

pub(super) struct Ctx<'a> {
    /// The file's text.
    pub(super) src: &'a str,
    pub(super) file: &'a str,
    /// What spans refer to.
    pub(super) map: SpanMap<'a>,
}

/// The error of the split route when its parts do not fit together; never
/// shown (the whole-document parse reports the file's error).
fn split_mismatch(what: &str) -> ScenarioError {
    ScenarioError {
        file: String::new(),
        line: 0,
        column: 0,
        field: String::new(),
        message: format!("split reader: {what}"),
    }
}

/// A TOML parse error of a chunk of the split route (never shown, see
/// [`split_mismatch`]).
fn chunk_error(e: &toml::de::Error) -> ScenarioError {
    split_mismatch(e.message())
}

impl<'a> Ctx<'a> {
    pub(in crate::scenario) fn new(src: &'a str, file: &'a str) -> Ctx<'a> {
        Ctx {
            src,
            file,
            map: SpanMap::File,
        }
    }

    /// The context of chunk `c` of the file.
    fn chunk(&self, c: &Chunk) -> Ctx<'a> {
        Ctx {
            src: self.src,
            file: self.file,
            map: SpanMap::Chunk {
                start: c.range.start,
                line: c.line,
            },
        }
    }

    /// The scenario of a split file: the header document parsed whole, the
    /// `[[follower]]` and `[[attack]]` blocks and the `edges` elements chunk
    /// by chunk, with the checks of the whole-document route. Any error
    /// sends the file to that route.
    pub(in crate::scenario) fn scenario_split(
        &self,
        split: &Split,
    ) -> Result<Scenario, ScenarioError> {
        let header = Ctx {
            src: self.src,
            file: self.file,
            map: SpanMap::Header(split),
        };
        let mut raw: raw::RawScenario =
            toml::from_str(&split.header).map_err(|e| chunk_error(&e))?;
        if (split.n_followers > 0 && !raw.follower.is_empty())
            || (!split.attacks.is_empty() && !raw.attack.is_empty())
        {
            return Err(split_mismatch("blocks in the header document"));
        }
        for c in &split.edges {
            let text = format!("[{}]", &self.src[c.range.clone()]);
            let de = toml::de::ValueDeserializer::parse(&text).map_err(|e| chunk_error(&e))?;
            let edges: Vec<Spanned<raw::RawEdge>> =
                serde::Deserialize::deserialize(de).map_err(|e| chunk_error(&e))?;
            raw.graph.get_mut().edges.extend(edges);
        }
        header.scenario(raw, Some((self, split)))
    }

    /// Validates a parsed scenario; `split` (the file's context and its
    /// split) supplies the followers and attacks when they were cut out.
    fn scenario(
        &self,
        raw: raw::RawScenario,
        split: Option<(&Ctx<'_>, &Split)>,
    ) -> Result<Scenario, ScenarioError> {
        if *raw.version.get_ref() != 1 {
            return Err(self.err(
                raw.version.span(),
                "version",
                format!(
                    "unsupported version {}: this build reads version 1",
                    raw.version.get_ref()
                ),
            ));
        }
        let (s, r) = self.exosystem(raw.exosystem.get_ref())?;
        let l = s.nrows();
        let z = r.nrows();

        // Followers first: their count N fixes the leaders' labels.
        let blocks = split.filter(|(_, sp)| sp.n_followers > 0);
        let n = blocks.map_or(raw.follower.len(), |(_, sp)| sp.n_followers);
        if n == 0 {
            return Err(self.err(
                0..0,
                "follower",
                "no [[follower]] given: at least one is needed",
            ));
        }
        let gains = self.gains(raw.gains.as_ref().map(Spanned::get_ref))?;
        let followers = match blocks {
            None => self.followers(&raw, &gains, z)?,
            Some((file, sp)) => {
                let types = agents::Types {
                    ctx: self,
                    types: &raw.follower_type,
                };
                let mut seen = vec![false; n];
                let mut followers = Vec::with_capacity(n);
                for c in &sp.followers {
                    let part: raw::RawFollowers =
                        toml::from_str(&file.src[c.range.clone()]).map_err(|e| chunk_error(&e))?;
                    let ctx = file.chunk(c);
                    for f in &part.follower {
                        if followers.len() == n {
                            return Err(split_mismatch("more followers than blocks"));
                        }
                        let k = followers.len();
                        followers.push(ctx.follower(k, f, &types, &gains, z, &mut seen)?);
                    }
                }
                if followers.len() != n {
                    return Err(split_mismatch("fewer followers than blocks"));
                }
                followers.sort_unstable_by_key(|f| f.id);
                followers
            }
        };
        let leaders = self.leaders(&raw.leader, n, l)?;
        let m_leaders = raw.leader.len();
        let graph = self.graph(raw.graph.get_ref(), n, m_leaders)?;
        let (leader_mask, follower_mask, masking) = self.masks(raw.masks.as_ref(), l)?;
        let mut attacks = Vec::with_capacity(raw.attack.len());
        for (k, at) in raw.attack.iter().enumerate() {
            attacks.push(self.attack(at, k, &followers, l)?);
        }
        if let Some((file, sp)) = split {
            for c in &sp.attacks {
                let part: raw::RawAttacks =
                    toml::from_str(&file.src[c.range.clone()]).map_err(|e| chunk_error(&e))?;
                let ctx = file.chunk(c);
                for at in &part.attack {
                    attacks.push(ctx.attack(at, attacks.len(), &followers, l)?);
                }
            }
        }
        let simulation = self.simulation(raw.simulation.as_ref())?;
        let integrator = self.integrator(raw.integrator.as_ref())?;
        let figures = self.figures(raw.figures.as_ref(), &simulation, n, m_leaders)?;

        Ok(Scenario {
            name: raw.name.unwrap_or_else(|| "unnamed".to_owned()),
            description: raw.description.unwrap_or_default(),
            file: self.file.to_owned(),
            source: std::sync::Arc::from(self.src),
            s,
            r,
            leaders,
            followers,
            graph,
            beta_min: gains.beta_min,
            leader_mask,
            follower_mask,
            masking,
            attacks,
            simulation,
            integrator,
            figures,
        })
    }
}
