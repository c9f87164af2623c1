//! Validation of a parsed scenario into [`Scenario`].

use std::collections::BTreeMap;
use std::ops::Range;

use nalgebra::{DMatrix, DVector};
use paboc_graph::SignedDigraph;
use serde::Serialize;
use toml::Spanned;

pub use super::mask_kind::{MaskKind, Masking};
use super::raw::{self, RawMatrix};
use super::{ScenarioError, line_col};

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
    #[serde(skip)]
    pub source: String,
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
    /// # Errors
    /// A [`ScenarioError`] naming file, line, column and field.
    pub fn from_toml_str(src: &str, file: &str) -> Result<Scenario, ScenarioError> {
        let ctx = Ctx { src, file };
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
        ctx.scenario(raw)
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

pub(super) struct Ctx<'a> {
    pub(super) src: &'a str,
    pub(super) file: &'a str,
}

impl Ctx<'_> {
    /// (field, line, column) of a span.
    fn origin(&self, span: Range<usize>, field: String) -> (String, usize, usize) {
        let (line, column) = line_col(self.src, span.start);
        (field, line, column)
    }

    pub(super) fn err(
        &self,
        span: Range<usize>,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> ScenarioError {
        let (line, column) = line_col(self.src, span.start);
        ScenarioError {
            file: self.file.to_owned(),
            line,
            column,
            field: field.into(),
            message: message.into(),
        }
    }

    fn matrix(
        &self,
        m: &Spanned<RawMatrix>,
        field: &str,
        rows: Option<usize>,
        cols: Option<usize>,
    ) -> Result<DMatrix<f64>, ScenarioError> {
        let span = m.span();
        let data = m.get_ref();
        let nr = data.len();
        if nr == 0 {
            return Err(self.err(span, field, "matrix has no rows"));
        }
        let nc = data[0].len();
        if nc == 0 {
            return Err(self.err(span, field, "matrix has empty rows"));
        }
        if let Some((k, row)) = data.iter().enumerate().find(|(_, r)| r.len() != nc) {
            return Err(self.err(
                span,
                field,
                format!(
                    "row {} has {} entries, row 1 has {nc}: rows must have equal length",
                    k + 1,
                    row.len()
                ),
            ));
        }
        let want_r = rows.map_or_else(|| "any".to_owned(), |r| r.to_string());
        let want_c = cols.map_or_else(|| "any".to_owned(), |c| c.to_string());
        if rows.is_some_and(|r| r != nr) || cols.is_some_and(|c| c != nc) {
            return Err(self.err(
                span,
                field,
                format!("matrix is {nr}×{nc}, expected {want_r}×{want_c}"),
            ));
        }
        if let Some((i, j, v)) = data
            .iter()
            .enumerate()
            .flat_map(|(i, r)| r.iter().enumerate().map(move |(j, v)| (i, j, *v)))
            .find(|(_, _, v)| !v.is_finite())
        {
            return Err(self.err(
                span,
                field,
                format!("entry ({}, {}) is {v}: must be finite", i + 1, j + 1),
            ));
        }
        Ok(DMatrix::from_fn(nr, nc, |i, j| data[i][j]))
    }

    fn vector(
        &self,
        v: &Spanned<Vec<f64>>,
        field: &str,
        len: usize,
    ) -> Result<Vec<f64>, ScenarioError> {
        let data = v.get_ref();
        if data.len() != len {
            return Err(self.err(
                v.span(),
                field,
                format!("has {} entries, expected {len}", data.len()),
            ));
        }
        if let Some((k, x)) = data.iter().enumerate().find(|(_, x)| !x.is_finite()) {
            return Err(self.err(
                v.span(),
                field,
                format!("entry {} is {x}: must be finite", k + 1),
            ));
        }
        Ok(data.clone())
    }

    pub(super) fn positive(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if !(x.is_finite() && x > 0.0) {
            return Err(self.err(v.span(), field, format!("is {x}: must be finite and > 0")));
        }
        Ok(x)
    }

    pub(super) fn finite(&self, v: &Spanned<f64>, field: &str) -> Result<f64, ScenarioError> {
        let x = *v.get_ref();
        if !x.is_finite() {
            return Err(self.err(v.span(), field, format!("is {x}: must be finite")));
        }
        Ok(x)
    }

    fn scenario(&self, raw: raw::RawScenario) -> Result<Scenario, ScenarioError> {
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

        // Exosystem.
        let exo = raw.exosystem.get_ref();
        let s = self.matrix(&exo.s, "exosystem.S", None, None)?;
        if s.nrows() != s.ncols() {
            return Err(self.err(
                exo.s.span(),
                "exosystem.S",
                format!("matrix is {}×{}, expected square", s.nrows(), s.ncols()),
            ));
        }
        let l = s.nrows();
        let r = self.matrix(&exo.r, "exosystem.R", None, Some(l))?;
        let z = r.nrows();

        // Followers first: their count N fixes the leaders' labels.
        let n = raw.follower.len();
        if n == 0 {
            return Err(self.err(
                0..0,
                "follower",
                "no [[follower]] given: at least one is needed",
            ));
        }
        let gains = raw.gains.as_ref().map(Spanned::get_ref);
        let default_q = match gains.and_then(|g| g.q.as_ref()) {
            Some(v) => self.positive(v, "gains.q")?,
            None => 1.0,
        };
        let default_alpha = match gains.and_then(|g| g.alpha.as_ref()) {
            Some(v) => self.positive(v, "gains.alpha")?,
            None => 1.0,
        };
        let default_c = match gains.and_then(|g| g.c.as_ref()) {
            Some(v) => self.positive(v, "gains.c")?,
            None => 0.1,
        };
        let beta_min = match gains.and_then(|g| g.beta_min.as_ref()) {
            Some(v) => {
                let b = self.finite(v, "gains.beta_min")?;
                if b < 0.0 {
                    return Err(self.err(
                        v.span(),
                        "gains.beta_min",
                        format!("is {b}: must be ≥ 0"),
                    ));
                }
                b
            }
            None => 0.0,
        };

        let mut followers: Vec<Option<FollowerSpec>> = vec![None; n];
        for (k, f) in raw.follower.iter().enumerate() {
            let fr = f.get_ref();
            let id = *fr.id.get_ref();
            let label = format!("follower[{}]", k + 1);
            if id < 1 || id as usize > n {
                return Err(self.err(
                    fr.id.span(),
                    format!("{label}.id"),
                    format!("is {id}: follower ids must be 1..{n} (N = {n} followers)"),
                ));
            }
            let idx = (id - 1) as usize;
            if followers[idx].is_some() {
                return Err(self.err(
                    fr.id.span(),
                    format!("{label}.id"),
                    format!("follower {id} given twice"),
                ));
            }
            let ty: Option<&raw::RawFollowerType> = match &fr.type_name {
                Some(t) => Some(
                    raw.follower_type
                        .get(t.get_ref())
                        .map(Spanned::get_ref)
                        .ok_or_else(|| {
                            let known: Vec<&str> =
                                raw.follower_type.keys().map(String::as_str).collect();
                            self.err(
                                t.span(),
                                format!("{label}.type"),
                                format!(
                                    "unknown follower type `{}` (known: {})",
                                    t.get_ref(),
                                    known.join(", ")
                                ),
                            )
                        })?,
                ),
                None => None,
            };
            let pick = |own: &Option<Spanned<RawMatrix>>,
                        of_type: Option<&Option<Spanned<RawMatrix>>>,
                        name: &str|
             -> Result<(Spanned<RawMatrix>, String), ScenarioError> {
                if let Some(m) = own {
                    return Ok((m.clone(), format!("{label}.{name}")));
                }
                if let (Some(Some(m)), Some(t)) = (of_type, &fr.type_name) {
                    return Ok((m.clone(), format!("follower_type.{}.{name}", t.get_ref())));
                }
                Err(self.err(
                    f.span(),
                    format!("{label}.{name}"),
                    format!(
                        "follower {id} has no matrix {name} (give it, or a `type` that has it)"
                    ),
                ))
            };
            let (a_raw, a_field) = pick(&fr.a, ty.map(|t| &t.a), "A")?;
            let a = self.matrix(&a_raw, &a_field, None, None)?;
            let ns = a.nrows();
            if a.ncols() != ns {
                return Err(self.err(
                    a_raw.span(),
                    a_field,
                    format!("matrix is {}×{}, expected square", ns, a.ncols()),
                ));
            }
            let (b_raw, b_field) = pick(&fr.b, ty.map(|t| &t.b), "B")?;
            let b = self.matrix(&b_raw, &b_field, Some(ns), None)?;
            let m = b.ncols();
            let (c_raw, c_field) = pick(&fr.c, ty.map(|t| &t.c), "C")?;
            let c = self.matrix(&c_raw, &c_field, Some(z), Some(ns))?;
            let (q_raw, q_field) = pick(&fr.q, ty.map(|t| &t.q), "Q")?;
            let q = self.matrix(&q_raw, &q_field, Some(ns), Some(ns))?;
            let (u_raw, u_field) = pick(&fr.u, ty.map(|t| &t.u), "U")?;
            let u = self.matrix(&u_raw, &u_field, Some(m), Some(m))?;
            let x0 = DVector::from_vec(self.vector(&fr.x0, &format!("{label}.x0"), ns)?);
            let q_gain = match &fr.q_gain {
                Some(v) => self.positive(v, &format!("{label}.q_gain"))?,
                None => default_q,
            };
            let alpha = match &fr.alpha {
                Some(v) => self.positive(v, &format!("{label}.alpha"))?,
                None => default_alpha,
            };
            let c_gain = match &fr.c_gain {
                Some(v) => self.positive(v, &format!("{label}.c_gain"))?,
                None => default_c,
            };
            followers[idx] = Some(FollowerSpec {
                id: id as usize,
                type_name: fr.type_name.as_ref().map(|t| t.get_ref().clone()),
                a,
                b,
                c,
                q,
                u,
                x0,
                q_gain,
                alpha,
                c_gain,
                origins: [
                    self.origin(a_raw.span(), a_field),
                    self.origin(b_raw.span(), b_field),
                    self.origin(c_raw.span(), c_field),
                    self.origin(q_raw.span(), q_field),
                    self.origin(u_raw.span(), u_field),
                ],
            });
        }
        let followers: Vec<FollowerSpec> = followers.into_iter().flatten().collect();
        debug_assert_eq!(followers.len(), n, "ids 1..N are each given once");

        // Leaders: labels N+1..N+M.
        let m_leaders = raw.leader.len();
        if m_leaders == 0 {
            return Err(self.err(
                0..0,
                "leader",
                "no [[leader]] given: at least one is needed",
            ));
        }
        let mut leaders: Vec<Option<LeaderSpec>> = vec![None; m_leaders];
        for (k, ld) in raw.leader.iter().enumerate() {
            let lr = ld.get_ref();
            let id = *lr.id.get_ref();
            let label = format!("leader[{}]", k + 1);
            let lo = n as i64 + 1;
            let hi = (n + m_leaders) as i64;
            if id < lo || id > hi {
                return Err(self.err(
                    lr.id.span(),
                    format!("{label}.id"),
                    format!("is {id}: leader ids must be {lo}..{hi} (the paper numbers leaders after the N = {n} followers)"),
                ));
            }
            let idx = (id - lo) as usize;
            if leaders[idx].is_some() {
                return Err(self.err(
                    lr.id.span(),
                    format!("{label}.id"),
                    format!("leader {id} given twice"),
                ));
            }
            let x0 = DVector::from_vec(self.vector(&lr.x0, &format!("{label}.x0"), l)?);
            leaders[idx] = Some(LeaderSpec {
                id: id as usize,
                x0,
            });
        }
        let leaders: Vec<LeaderSpec> = leaders.into_iter().flatten().collect();

        // Graph.
        let graph = self.graph(raw.graph.get_ref(), n, m_leaders)?;

        // Masks.
        let masks = raw.masks.as_ref().map(Spanned::get_ref);
        let leader_mask = match masks.and_then(|m| m.leader.as_ref()) {
            Some(mk) => Some(self.mask(mk, "masks.leader", l, true)?),
            None => None,
        };
        let follower_mask = match masks.and_then(|m| m.follower.as_ref()) {
            Some(mk) => Some(self.mask(mk, "masks.follower", l, false)?),
            None => None,
        };
        let masking = match raw.masks.as_ref() {
            Some(m) => self.masking(m, l)?,
            None => Masking::default(),
        };

        // Attacks.
        let mut attacks = Vec::with_capacity(raw.attack.len());
        for (k, at) in raw.attack.iter().enumerate() {
            attacks.push(self.attack(at, k, &followers, l)?);
        }

        // Simulation.
        let sim = raw.simulation.as_ref().map(Spanned::get_ref);
        let protocol = match sim.and_then(|s| s.protocol.as_ref()) {
            Some(p) => match p.get_ref().as_str() {
                "proposed" => Protocol::Proposed,
                "standard" => Protocol::Standard,
                other => {
                    return Err(self.err(
                        p.span(),
                        "simulation.protocol",
                        format!("unknown protocol `{other}` (expected `proposed` or `standard`)"),
                    ));
                }
            },
            None => Protocol::Proposed,
        };
        let t_start = match sim.and_then(|s| s.t_start.as_ref()) {
            Some(v) => {
                let t = self.finite(v, "simulation.t_start")?;
                if t < 0.0 {
                    return Err(self.err(
                        v.span(),
                        "simulation.t_start",
                        format!("is {t}: time must be ≥ 0"),
                    ));
                }
                t
            }
            None => 0.0,
        };
        let t_end = match sim.and_then(|s| s.t_end.as_ref()) {
            Some(v) => {
                let t = self.finite(v, "simulation.t_end")?;
                if t <= t_start {
                    return Err(self.err(
                        v.span(),
                        "simulation.t_end",
                        format!("is {t}: must be > t_start = {t_start}"),
                    ));
                }
                t
            }
            None => t_start + 20.0,
        };
        let record_interval = match sim.and_then(|s| s.record_interval.as_ref()) {
            Some(v) => self.positive(v, "simulation.record_interval")?,
            None => 0.01,
        };
        let blow_up = match sim.and_then(|s| s.blow_up.as_ref()) {
            Some(v) => self.positive(v, "simulation.blow_up")?,
            None => 1e12,
        };
        let phases = match sim.and_then(|s| s.phases.as_ref()) {
            Some(p) => {
                let mut out = Vec::new();
                for (k, w) in p.get_ref().iter().enumerate() {
                    if w.len() != 2 || !w.iter().all(|x| x.is_finite()) || w[0] >= w[1] {
                        return Err(self.err(
                            p.span(),
                            "simulation.phases",
                            format!(
                                "window {} is {w:?}: expected [t0, t1] with t0 < t1, finite",
                                k + 1
                            ),
                        ));
                    }
                    out.push([w[0], w[1]]);
                }
                out
            }
            None => Vec::new(),
        };

        // Integrator.
        let integ = raw.integrator.as_ref().map(Spanned::get_ref);
        let method = match integ.and_then(|s| s.method.as_ref()) {
            Some(p) => {
                match p.get_ref().as_str() {
                    "rosenbrock" => IntegratorMethod::Rosenbrock,
                    "dopri5" => IntegratorMethod::Dopri5,
                    "rk4" => IntegratorMethod::Rk4,
                    other => {
                        return Err(self.err(
                        p.span(),
                        "integrator.method",
                        format!("unknown method `{other}` (expected `rosenbrock`, `dopri5` or `rk4`)"),
                    ));
                    }
                }
            }
            None => IntegratorMethod::Rosenbrock,
        };
        let rtol = match integ.and_then(|s| s.rtol.as_ref()) {
            Some(v) => self.positive(v, "integrator.rtol")?,
            None => 1e-6,
        };
        let atol = match integ.and_then(|s| s.atol.as_ref()) {
            Some(v) => self.positive(v, "integrator.atol")?,
            None => 1e-9,
        };
        let step = match integ.and_then(|s| s.step.as_ref()) {
            Some(v) => Some(self.positive(v, "integrator.step")?),
            None => None,
        };
        if method == IntegratorMethod::Rk4 && step.is_none() {
            let span = raw.integrator.as_ref().map_or(0..0, Spanned::span);
            return Err(self.err(span, "integrator.step", "method `rk4` needs a fixed `step`"));
        }
        let max_step = match integ.and_then(|s| s.max_step.as_ref()) {
            Some(v) => Some(self.positive(v, "integrator.max_step")?),
            None => None,
        };
        let max_steps = match integ.and_then(|s| s.max_steps.as_ref()) {
            Some(v) => {
                let x = *v.get_ref();
                if x <= 0 {
                    return Err(self.err(
                        v.span(),
                        "integrator.max_steps",
                        format!("is {x}: must be > 0"),
                    ));
                }
                x as u64
            }
            None => 50_000_000,
        };

        // Figures.
        let fig = raw.figures.as_ref().map(Spanned::get_ref);
        let times = |v: Option<&Spanned<Vec<f64>>>,
                     field: &str,
                     default: Vec<f64>|
         -> Result<Vec<f64>, ScenarioError> {
            match v {
                Some(v) => {
                    if let Some(t) = v
                        .get_ref()
                        .iter()
                        .find(|t| !(t.is_finite() && **t >= t_start && **t <= t_end))
                    {
                        return Err(self.err(
                            v.span(),
                            field,
                            format!("time {t} is outside the run [{t_start}, {t_end}]"),
                        ));
                    }
                    Ok(v.get_ref().clone())
                }
                None => Ok(default),
            }
        };
        let snapshots_standard = times(
            fig.and_then(|f| f.snapshots_standard.as_ref()),
            "figures.snapshots_standard",
            vec![t_start],
        )?;
        let snapshots_proposed = times(
            fig.and_then(|f| f.snapshots_proposed.as_ref()),
            "figures.snapshots_proposed",
            vec![t_start],
        )?;
        let mask_leader = match fig.and_then(|f| f.mask_leader.as_ref()) {
            Some(v) => {
                let id = *v.get_ref();
                if id < n as i64 + 1 || id > (n + m_leaders) as i64 {
                    return Err(self.err(
                        v.span(),
                        "figures.mask_leader",
                        format!("leader {id} does not exist"),
                    ));
                }
                (id - n as i64 - 1) as usize
            }
            None => 0,
        };
        let mask_follower = match fig.and_then(|f| f.mask_follower.as_ref()) {
            Some(v) => {
                let id = *v.get_ref();
                if id < 1 || id > n as i64 {
                    return Err(self.err(
                        v.span(),
                        "figures.mask_follower",
                        format!("follower {id} does not exist"),
                    ));
                }
                (id - 1) as usize
            }
            None => 0,
        };

        Ok(Scenario {
            name: raw.name.unwrap_or_else(|| "unnamed".to_owned()),
            description: raw.description.unwrap_or_default(),
            file: self.file.to_owned(),
            source: self.src.to_owned(),
            s,
            r,
            leaders,
            followers,
            graph,
            beta_min,
            leader_mask,
            follower_mask,
            masking,
            attacks,
            simulation: SimulationSettings {
                protocol,
                t_start,
                t_end,
                record_interval,
                blow_up,
                phases,
            },
            integrator: IntegratorSettings {
                method,
                rtol,
                atol,
                step,
                max_step,
                max_steps,
            },
            figures: FigureSettings {
                snapshots_standard,
                snapshots_proposed,
                mask_leader,
                mask_follower,
            },
        })
    }

    fn graph(&self, g: &raw::RawGraph, n: usize, m: usize) -> Result<SignedDigraph, ScenarioError> {
        let mut b = SignedDigraph::builder(n, m);
        let mut seen: BTreeMap<(i64, i64), usize> = BTreeMap::new();
        for (k, e) in g.edges.iter().enumerate() {
            let er = e.get_ref();
            let field = format!("graph.edges[{}]", k + 1);
            for (name, v) in [("from", er.from), ("to", er.to)] {
                if v < 1 || v > n as i64 {
                    return Err(self.err(
                        e.span(),
                        format!("{field}.{name}"),
                        format!("is {v}: followers are 1..{n}"),
                    ));
                }
            }
            if er.from == er.to {
                return Err(self.err(
                    e.span(),
                    field,
                    format!("self-loop on follower {}", er.from),
                ));
            }
            if !er.weight.is_finite() || er.weight == 0.0 {
                return Err(self.err(
                    e.span(),
                    format!("{field}.weight"),
                    format!("is {}: must be finite and non-zero", er.weight),
                ));
            }
            if let Some(prev) = seen.insert((er.from, er.to), k) {
                return Err(self.err(
                    e.span(),
                    field,
                    format!(
                        "duplicate edge {} -> {} (also graph.edges[{}])",
                        er.from,
                        er.to,
                        prev + 1
                    ),
                ));
            }
            b = b.edge((er.from - 1) as usize, (er.to - 1) as usize, er.weight);
        }
        let mut seen: BTreeMap<(i64, i64), usize> = BTreeMap::new();
        for (k, p) in g.pinning.iter().enumerate() {
            let pr = p.get_ref();
            let field = format!("graph.pinning[{}]", k + 1);
            if pr.leader < n as i64 + 1 || pr.leader > (n + m) as i64 {
                return Err(self.err(
                    p.span(),
                    format!("{field}.leader"),
                    format!("is {}: leaders are {}..{}", pr.leader, n + 1, n + m),
                ));
            }
            if pr.follower < 1 || pr.follower > n as i64 {
                return Err(self.err(
                    p.span(),
                    format!("{field}.follower"),
                    format!("is {}: followers are 1..{n}", pr.follower),
                ));
            }
            if !pr.gain.is_finite() || pr.gain == 0.0 {
                return Err(self.err(
                    p.span(),
                    format!("{field}.gain"),
                    format!("is {}: must be finite and non-zero", pr.gain),
                ));
            }
            if let Some(prev) = seen.insert((pr.leader, pr.follower), k) {
                return Err(self.err(
                    p.span(),
                    field,
                    format!(
                        "duplicate pinning {} -> {} (also graph.pinning[{}])",
                        pr.leader,
                        pr.follower,
                        prev + 1
                    ),
                ));
            }
            b = b.pin(
                (pr.leader - n as i64 - 1) as usize,
                (pr.follower - 1) as usize,
                pr.gain,
            );
        }
        // Everything the builder checks was checked above with spans; any
        // remaining rejection is reported against the whole table.
        b.build()
            .map_err(|e| self.err(0..0, "graph", e.to_string()))
    }

    fn mask(
        &self,
        mk: &Spanned<raw::RawMask>,
        field: &str,
        l: usize,
        leader: bool,
    ) -> Result<MaskSpec, ScenarioError> {
        let r = mk.get_ref();
        let phi = self.positive(&r.phi, &format!("{field}.phi"))?;
        let sigma = self.positive(&r.sigma, &format!("{field}.sigma"))?;
        let delta = match (&r.delta, leader) {
            (Some(d), true) => Some(self.positive(d, &format!("{field}.delta"))?),
            (None, true) => {
                return Err(self.err(
                    mk.span(),
                    format!("{field}.delta"),
                    "the leader mask needs δ (`delta`)",
                ));
            }
            (Some(d), false) => {
                return Err(self.err(
                    d.span(),
                    format!("{field}.delta"),
                    "the follower mask has no δ: its offset decays as exp(−ϑⱼ(t))",
                ));
            }
            (None, false) => None,
        };
        let offset = self.vector(&r.offset, &format!("{field}.offset"), l)?;
        if let Some(k) = offset.iter().position(|x| *x == 0.0) {
            return Err(self.err(
                r.offset.span(),
                format!("{field}.offset"),
                format!("entry {} is 0: every entry of ℘ must be non-zero", k + 1),
            ));
        }
        Ok(MaskSpec {
            phi,
            sigma,
            delta,
            offset,
        })
    }

    fn attack(
        &self,
        at: &Spanned<raw::RawAttack>,
        k: usize,
        followers: &[FollowerSpec],
        l: usize,
    ) -> Result<AttackEntry, ScenarioError> {
        let a = at.get_ref();
        let field = format!("attack[{}]", k + 1);
        let n = followers.len();
        let id = *a.follower.get_ref();
        if id < 1 || id > n as i64 {
            return Err(self.err(
                a.follower.span(),
                format!("{field}.follower"),
                format!("is {id}: followers are 1..{n}"),
            ));
        }
        let fi = (id - 1) as usize;
        let layer = match a.layer.get_ref().as_str() {
            "actuator" => AttackLayer::Actuator,
            "observer" => AttackLayer::Observer,
            other => {
                return Err(self.err(
                    a.layer.span(),
                    format!("{field}.layer"),
                    format!("unknown layer `{other}` (expected `actuator` or `observer`)"),
                ));
            }
        };
        // Dimension: the plant's input count for actuator attacks, l for observer attacks.
        let dim = match layer {
            AttackLayer::Actuator => followers[fi].b.ncols(),
            AttackLayer::Observer => l,
        };
        let onset = match &a.onset {
            Some(v) => self.finite(v, &format!("{field}.onset"))?,
            None => 0.0,
        };
        let end = match &a.end {
            Some(v) => {
                let e = self.finite(v, &format!("{field}.end"))?;
                if e <= onset {
                    return Err(self.err(
                        v.span(),
                        format!("{field}.end"),
                        format!("is {e}: must be > onset = {onset}"),
                    ));
                }
                Some(e)
            }
            None => None,
        };
        let kind = a.kind.get_ref().as_str();
        let vec_of =
            |v: &Option<Spanned<Vec<f64>>>, name: &str| -> Result<Vec<f64>, ScenarioError> {
                match v {
                    Some(v) => self.vector(v, &format!("{field}.{name}"), dim),
                    None => Err(self.err(
                        at.span(),
                        format!("{field}.{name}"),
                        format!("attack kind `{kind}` needs `{name}` ({dim} entries)"),
                    )),
                }
            };
        let scalar_pos = |v: &Option<Spanned<f64>>, name: &str| -> Result<f64, ScenarioError> {
            match v {
                Some(v) => self.positive(v, &format!("{field}.{name}")),
                None => Err(self.err(
                    at.span(),
                    format!("{field}.{name}"),
                    format!("attack kind `{kind}` needs `{name}`"),
                )),
            }
        };
        // Reject parameters that the kind does not use, so typos do not pass silently.
        let given: Vec<(&str, bool)> = vec![
            ("k", a.k.is_some()),
            ("kappa", a.kappa.is_some()),
            ("time_origin", a.time_origin.is_some()),
            ("value", a.value.is_some()),
            ("slope", a.slope.is_some()),
            ("coefficients", a.coefficients.is_some()),
            ("amplitude", a.amplitude.is_some()),
            ("omega", a.omega.is_some()),
            ("phase", a.phase.is_some()),
            ("bound", a.bound.is_some()),
            ("sigma", a.sigma.is_some()),
            ("seed", a.seed.is_some()),
            ("step", a.step.is_some()),
            ("period", a.period.is_some()),
            ("rate", a.rate.is_some()),
        ];
        let uses: &[&str] = match kind {
            "exponential" => &["k", "kappa", "time_origin"],
            "constant" => &["value"],
            "ramp" => &["slope"],
            "polynomial" => &["coefficients"],
            "sinusoid" => &["amplitude", "omega", "phase"],
            "bounded_derivative" => &["amplitude", "omega", "bound"],
            "random_walk" => &["sigma", "seed", "step"],
            "super_exponential" => &["k", "rate"],
            "sign_switching" => &["k", "kappa", "period"],
            other => {
                return Err(self.err(
                    a.kind.span(),
                    format!("{field}.kind"),
                    format!(
                        "unknown attack kind `{other}` (expected one of exponential, constant, ramp, polynomial, \
                         sinusoid, bounded_derivative, random_walk, super_exponential, sign_switching)"
                    ),
                ));
            }
        };
        if let Some((name, _)) = given.iter().find(|(name, g)| *g && !uses.contains(name)) {
            return Err(self.err(
                at.span(),
                format!("{field}.{name}"),
                format!(
                    "attack kind `{kind}` does not take `{name}` (it takes: {})",
                    uses.join(", ")
                ),
            ));
        }
        let signal = match kind {
            "exponential" => {
                let from_onset = match &a.time_origin {
                    Some(t) => {
                        match t.get_ref().as_str() {
                            "absolute" => false,
                            "onset" => true,
                            other => {
                                return Err(self.err(
                                t.span(),
                                format!("{field}.time_origin"),
                                format!("unknown time origin `{other}` (expected `absolute` or `onset`)"),
                            ));
                            }
                        }
                    }
                    None => false,
                };
                AttackParams::Exponential {
                    k: vec_of(&a.k, "k")?,
                    kappa: vec_of(&a.kappa, "kappa")?,
                    from_onset,
                    onset,
                    end,
                }
            }
            "constant" => AttackParams::Constant {
                value: vec_of(&a.value, "value")?,
                onset,
                end,
            },
            "ramp" => AttackParams::Ramp {
                slope: vec_of(&a.slope, "slope")?,
                onset,
                end,
            },
            "polynomial" => {
                let Some(c) = &a.coefficients else {
                    return Err(self.err(
                        at.span(),
                        format!("{field}.coefficients"),
                        format!("attack kind `polynomial` needs `coefficients` ({dim} arrays)"),
                    ));
                };
                let rows = c.get_ref();
                if rows.len() != dim
                    || rows
                        .iter()
                        .any(|r| r.is_empty() || r.iter().any(|x| !x.is_finite()))
                {
                    return Err(self.err(
                        c.span(),
                        format!("{field}.coefficients"),
                        format!("expected {dim} non-empty arrays of finite coefficients, lowest power first"),
                    ));
                }
                AttackParams::Polynomial {
                    coefficients: rows.clone(),
                    onset,
                    end,
                }
            }
            "sinusoid" => AttackParams::Sinusoid {
                amplitude: vec_of(&a.amplitude, "amplitude")?,
                omega: vec_of(&a.omega, "omega")?,
                phase: match &a.phase {
                    Some(_) => vec_of(&a.phase, "phase")?,
                    None => vec![0.0; dim],
                },
                onset,
                end,
            },
            "bounded_derivative" => AttackParams::BoundedDerivative {
                amplitude: vec_of(&a.amplitude, "amplitude")?,
                omega: vec_of(&a.omega, "omega")?,
                bound: scalar_pos(&a.bound, "bound")?,
                onset,
                end,
            },
            "random_walk" => {
                let seed = match &a.seed {
                    Some(s) => {
                        let v = *s.get_ref();
                        if v < 0 {
                            return Err(self.err(
                                s.span(),
                                format!("{field}.seed"),
                                format!("is {v}: must be ≥ 0"),
                            ));
                        }
                        v as u64
                    }
                    None => 0,
                };
                let step = match &a.step {
                    Some(_) => scalar_pos(&a.step, "step")?,
                    None => 0.01,
                };
                AttackParams::RandomWalk {
                    sigma: vec_of(&a.sigma, "sigma")?,
                    seed,
                    step,
                    onset,
                    end,
                }
            }
            "super_exponential" => AttackParams::SuperExponential {
                k: vec_of(&a.k, "k")?,
                rate: vec_of(&a.rate, "rate")?,
                onset,
                end,
            },
            "sign_switching" => AttackParams::SignSwitching {
                k: vec_of(&a.k, "k")?,
                kappa: vec_of(&a.kappa, "kappa")?,
                period: scalar_pos(&a.period, "period")?,
                onset,
                end,
            },
            _ => unreachable!("kinds are matched above"),
        };
        Ok(AttackEntry {
            follower: fi,
            layer,
            kind: kind.to_owned(),
            signal,
        })
    }
}
