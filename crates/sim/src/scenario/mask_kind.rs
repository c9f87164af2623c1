//! The `[masks]` table's `kind` and `key`: which privacy masks the proposed
//! protocol applies, and the per-agent masks built from them
//! (docs/scenario-format.md, docs/privacy.md).

use std::sync::Arc;

use paboc_observer::{
    MultiExpMask, NoiseKind, NoiseMask, secret_follower_mask, secret_leader_mask,
};
use serde::Serialize;
use toml::Spanned;

use super::raw;
use super::validate::Ctx;
use super::{Scenario, ScenarioError};
use crate::SimError;
use crate::closed_loop::SharedMask;

/// Which masks the proposed protocol applies.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum MaskKind {
    /// The paper's masks with the published parameters of `[masks.leader]`,
    /// `[masks.follower]` (no secret).
    Paper,
    /// The paper's masks, parameters drawn per agent from the key
    /// ([`paboc_observer::secret_leader_mask`], [`paboc_observer::secret_follower_mask`]).
    PaperSecret,
    /// Sums of damped oscillations with secret terms ([`MultiExpMask::secret`]).
    MultiExp {
        /// Terms per component K ≥ 1.
        terms: usize,
        /// Smallest decay rate.
        rate_min: f64,
        /// Largest decay rate.
        rate_max: f64,
    },
    /// Differentially private noise ([`NoiseMask`]).
    Noise {
        /// Laplace or Gaussian.
        #[serde(skip)]
        distribution: NoiseKind,
        /// Sample grid Δ (s).
        grid: f64,
        /// Initial scale b₀.
        scale: f64,
        /// Decay rate λ ≥ 0 of the scale.
        decay: f64,
        /// Adjacency radius α of the stated budget.
        sensitivity: f64,
        /// δ of the Gaussian (ε, δ) budget (unused for Laplace).
        dp_delta: f64,
    },
}

impl MaskKind {
    /// The name used in scenario files and on the command line.
    #[must_use]
    pub fn name(&self) -> &'static str {
        match self {
            MaskKind::Paper => "paper",
            MaskKind::PaperSecret => "paper-secret",
            MaskKind::MultiExp { .. } => "multi-exp",
            MaskKind::Noise {
                distribution: NoiseKind::Laplace,
                ..
            } => "dp-laplace",
            MaskKind::Noise {
                distribution: NoiseKind::Gaussian,
                ..
            } => "dp-gaussian",
        }
    }

    /// The kind of that name with its default hyper-parameters (K = 3 terms
    /// with rates in [0.2, 0.8]; noise Δ = 0.05 s, b₀ = 0.5, λ = 0.2, α = 0.1,
    /// δ = 10⁻⁵), or `None`.
    #[must_use]
    pub fn from_name(name: &str) -> Option<MaskKind> {
        let noise = |distribution| MaskKind::Noise {
            distribution,
            grid: 0.05,
            scale: 0.5,
            decay: 0.2,
            sensitivity: 0.1,
            dp_delta: 1e-5,
        };
        Some(match name {
            "paper" => MaskKind::Paper,
            "paper-secret" => MaskKind::PaperSecret,
            "multi-exp" => MaskKind::MultiExp {
                terms: 3,
                rate_min: 0.2,
                rate_max: 0.8,
            },
            "dp-laplace" => noise(NoiseKind::Laplace),
            "dp-gaussian" => noise(NoiseKind::Gaussian),
            _ => return None,
        })
    }
}

/// `[masks] kind` and `key`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Masking {
    /// The mask kind.
    pub kind: MaskKind,
    /// Master key of the per-agent secrets (agent a's secrets are seeded by
    /// [`paboc_observer::agent_seed`]`(key, a)`); not part of what the
    /// eavesdropper knows.
    #[serde(skip)]
    pub key: u64,
}

impl Default for Masking {
    fn default() -> Self {
        Masking {
            kind: MaskKind::Paper,
            key: 0,
        }
    }
}

const KINDS: &str = "paper, paper-secret, multi-exp, dp-laplace, dp-gaussian";

impl Ctx<'_> {
    pub(super) fn masking(
        &self,
        m: &Spanned<raw::RawMasks>,
        _l: usize,
    ) -> Result<Masking, ScenarioError> {
        let r = m.get_ref();
        let mut kind = match &r.kind {
            None => MaskKind::Paper,
            Some(k) => MaskKind::from_name(k.get_ref()).ok_or_else(|| {
                self.err(
                    k.span(),
                    "masks.kind",
                    format!("unknown mask kind {:?} (one of {KINDS})", k.get_ref()),
                )
            })?,
        };
        let name = kind.name();
        // Keys that belong to other kinds are rejected, naming the field.
        let only =
            |present: bool, span: Option<std::ops::Range<usize>>, field: &str, kinds: &str| {
                if present {
                    Err(self.err(
                        span.unwrap_or(m.span()),
                        format!("masks.{field}"),
                        format!("only used by kind {kinds}, not by kind = \"{name}\""),
                    ))
                } else {
                    Ok(())
                }
            };
        let is_multi = matches!(kind, MaskKind::MultiExp { .. });
        let is_noise = matches!(kind, MaskKind::Noise { .. });
        only(
            !is_multi && r.terms.is_some(),
            r.terms.as_ref().map(Spanned::span),
            "terms",
            "multi-exp",
        )?;
        for (v, f) in [(&r.rate_min, "rate_min"), (&r.rate_max, "rate_max")] {
            only(
                !is_multi && v.is_some(),
                v.as_ref().map(Spanned::span),
                f,
                "multi-exp",
            )?;
        }
        for (v, f) in [
            (&r.noise_grid, "noise_grid"),
            (&r.noise_scale, "noise_scale"),
            (&r.noise_decay, "noise_decay"),
            (&r.sensitivity, "sensitivity"),
        ] {
            only(
                !is_noise && v.is_some(),
                v.as_ref().map(Spanned::span),
                f,
                "dp-laplace, dp-gaussian",
            )?;
        }
        only(
            name != "dp-gaussian" && r.dp_delta.is_some(),
            r.dp_delta.as_ref().map(Spanned::span),
            "dp_delta",
            "dp-gaussian",
        )?;
        if kind == MaskKind::Paper {
            only(
                r.key.is_some(),
                r.key.as_ref().map(Spanned::span),
                "key",
                "paper-secret, multi-exp, dp-laplace, dp-gaussian (the paper kind has no secret)",
            )?;
        } else {
            for (t, f) in [(&r.leader, "leader"), (&r.follower, "follower")] {
                if let Some(t) = t {
                    return Err(self.err(
                        t.span(),
                        format!("masks.{f}"),
                        format!(
                            "kind = \"{name}\" draws every agent's mask from `key`; remove [masks.{f}] (it is used by kind = \"paper\" only)"
                        ),
                    ));
                }
            }
        }
        let key = match &r.key {
            Some(k) if *k.get_ref() < 0 => {
                return Err(self.err(
                    k.span(),
                    "masks.key",
                    format!("is {}: must be ≥ 0", k.get_ref()),
                ));
            }
            Some(k) => *k.get_ref() as u64,
            None if kind != MaskKind::Paper => {
                return Err(self.err(
                    m.span(),
                    "masks.key",
                    format!(
                        "kind = \"{name}\" needs the master key `key` of the per-agent secrets"
                    ),
                ));
            }
            None => 0,
        };
        match &mut kind {
            MaskKind::MultiExp {
                terms,
                rate_min,
                rate_max,
            } => {
                if let Some(t) = &r.terms {
                    if !(1..=16).contains(t.get_ref()) {
                        return Err(self.err(
                            t.span(),
                            "masks.terms",
                            format!("is {}: must be in 1..=16", t.get_ref()),
                        ));
                    }
                    *terms = *t.get_ref() as usize;
                }
                if let Some(v) = &r.rate_min {
                    *rate_min = self.positive(v, "masks.rate_min")?;
                }
                if let Some(v) = &r.rate_max {
                    *rate_max = self.positive(v, "masks.rate_max")?;
                }
                if *rate_max < *rate_min {
                    let span = r
                        .rate_max
                        .as_ref()
                        .or(r.rate_min.as_ref())
                        .map_or(m.span(), Spanned::span);
                    return Err(self.err(
                        span,
                        "masks.rate_max",
                        format!("{rate_max} < rate_min = {rate_min}"),
                    ));
                }
            }
            MaskKind::Noise {
                grid,
                scale,
                decay,
                sensitivity,
                dp_delta,
                ..
            } => {
                if let Some(v) = &r.noise_grid {
                    *grid = self.positive(v, "masks.noise_grid")?;
                }
                if let Some(v) = &r.noise_scale {
                    *scale = self.positive(v, "masks.noise_scale")?;
                }
                if let Some(v) = &r.noise_decay {
                    let x = self.finite(v, "masks.noise_decay")?;
                    if x < 0.0 {
                        return Err(self.err(
                            v.span(),
                            "masks.noise_decay",
                            format!("is {x}: must be ≥ 0"),
                        ));
                    }
                    *decay = x;
                }
                if let Some(v) = &r.sensitivity {
                    *sensitivity = self.positive(v, "masks.sensitivity")?;
                }
                if let Some(v) = &r.dp_delta {
                    let x = self.positive(v, "masks.dp_delta")?;
                    if x >= 1.0 {
                        return Err(self.err(
                            v.span(),
                            "masks.dp_delta",
                            format!("is {x}: must be in (0, 1)"),
                        ));
                    }
                    *dp_delta = x;
                }
            }
            MaskKind::Paper | MaskKind::PaperSecret => {}
        }
        Ok(Masking { kind, key })
    }
}

impl Scenario {
    /// Every agent's mask under the scenario's [`Masking`] for a kind other
    /// than [`MaskKind::Paper`]: (leaders in label order, followers in label
    /// order); `None` for the paper kind (its two shared masks are
    /// `leader_mask` / `follower_mask`). Agent a's secrets are seeded by
    /// `agent_seed(key, a)` with a its label.
    ///
    /// # Errors
    /// [`SimError::Observer`] if a mask constructor rejects its parameters
    /// (e.g. l > 16 for the noise masks).
    #[allow(clippy::type_complexity)]
    pub fn agent_masks(&self) -> Result<Option<(Vec<SharedMask>, Vec<SharedMask>)>, SimError> {
        let l = self.s.nrows();
        let key = self.masking.key;
        let s_flat: Vec<f64> = (0..l * l).map(|k| self.s[(k / l, k % l)]).collect();
        let phi_max = crate::generate::follower_mask_phi(&self.graph);
        let make = |label: usize, leader: bool| -> Result<SharedMask, SimError> {
            let a = label as u64;
            Ok(match &self.masking.kind {
                MaskKind::Paper => {
                    return Err(SimError::Study {
                        study: "masks",
                        message: "kind = \"paper\" has two shared masks, not per-agent ones".into(),
                    });
                }
                MaskKind::PaperSecret => {
                    if leader {
                        Arc::new(secret_leader_mask(key, a, l)?)
                    } else {
                        Arc::new(secret_follower_mask(key, a, l, phi_max)?)
                    }
                }
                MaskKind::MultiExp {
                    terms,
                    rate_min,
                    rate_max,
                } => Arc::new(MultiExpMask::secret(
                    key, a, l, *terms, *rate_min, *rate_max,
                )?),
                MaskKind::Noise {
                    distribution,
                    grid,
                    scale,
                    decay,
                    ..
                } => Arc::new(NoiseMask::new(
                    l,
                    s_flat.clone(),
                    *grid,
                    *scale,
                    *decay,
                    *distribution,
                    paboc_observer::agent_seed(key, a),
                )?),
            })
        };
        if self.masking.kind == MaskKind::Paper {
            return Ok(None);
        }
        let leaders = self
            .leaders
            .iter()
            .map(|ld| make(ld.id, true))
            .collect::<Result<Vec<_>, _>>()?;
        let followers = self
            .followers
            .iter()
            .map(|f| make(f.id, false))
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Some((leaders, followers)))
    }
}
