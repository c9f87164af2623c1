//! The microgrid scenario file (`kind = "microgrid"`, `version = 1`):
//! parsing and validation into a [`MicrogridScenario`], every error naming
//! file, line, column and field.

use std::ops::Range;
use std::path::Path;

use paboc_plant::microgrid::{Microgrid, MicrogridSpec};
use paboc_plant::{EuFdi, Window};
use serde::Deserialize;
use toml::Spanned;

use super::{
    MICROGRID_NAME, MICROGRID_TOML, MaskChoice, MgAttack, MgIntegrator, MicrogridScenario,
    SecondarySettings,
};
use crate::integrate::{Method, RosenbrockScheme};
use crate::scenario::{ScenarioError, line_col};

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
        let method = match ig.method.get_ref().as_str() {
            "ros34pw2" => Method::Rosenbrock(RosenbrockScheme::Ros34pw2),
            "rodas4" => Method::Rosenbrock(RosenbrockScheme::Rodas4),
            "bdf" => Method::Bdf,
            other => {
                return Err(ctx.err(
                    ig.method.span(),
                    "integrator.method",
                    format!("is \"{other}\": must be ros34pw2, rodas4 or bdf (the plant is stiff)"),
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
                method,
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
