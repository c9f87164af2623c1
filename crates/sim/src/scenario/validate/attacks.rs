//! One `[[attack]]` entry: follower, layer, window and the parameters its
//! kind takes (and no others).

use toml::Spanned;

use super::{AttackEntry, AttackLayer, AttackParams, Ctx, FollowerSpec};
use crate::scenario::ScenarioError;
use crate::scenario::raw;

impl Ctx<'_> {
    pub(super) fn attack(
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
