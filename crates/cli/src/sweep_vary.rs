//! What a sweep varies: `--vary KEY=SPEC` over any scenario key, or the
//! default random attacks and initial conditions; either way every sampled
//! value becomes a column of the sweep's CSV, named by its override key so a
//! row can be replayed with `paboc run --set KEY=VALUE …`.
//!
//! SPEC is one of
//! - `uniform(a,b)`: a draw from U[a, b) per seed;
//! - `loguniform(a,b)` (0 < a < b): exp of a draw from U[ln a, ln b);
//! - `normal(mu,sigma)` (sigma ≥ 0): a Box–Muller draw;
//! - `[v1, v2, …]`: a list of TOML values (numbers, arrays, strings);
//! - `a:b:n` (n ≥ 2): n evenly spaced values from a to b.
//!
//! Lists and ranges form a grid: the seed's index i = seed − first seed
//! enumerates it in mixed radix, the first `--vary` fastest, wrapping after
//! the last grid point. Random draws use a SplitMix64 stream seeded from the
//! seed, one draw per random key in the order given: deterministic per seed
//! and independent of the shard that runs it.

use anyhow::{Result, bail};
use paboc_sim::generate::SplitMix64;
use paboc_sim::scenario::overrides::{Override, parse_with};
use paboc_sim::scenario::{AttackParams, Scenario};

/// How one key is sampled.
#[derive(Debug, Clone, PartialEq)]
pub enum Draw {
    /// U[a, b).
    Uniform(f64, f64),
    /// exp(U[ln a, ln b)).
    LogUniform(f64, f64),
    /// N(μ, σ²).
    Normal(f64, f64),
    /// Grid values (TOML value text).
    Values(Vec<String>),
}

/// One `--vary KEY=SPEC`.
#[derive(Debug, Clone, PartialEq)]
pub struct Vary {
    /// The override key, e.g. `attack[0].kappa` or `gains.q`.
    pub key: String,
    /// How it is sampled.
    pub draw: Draw,
}

fn two_numbers(spec: &str, args: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = args.split(',').map(str::trim).collect();
    let [a, b] = parts[..] else {
        bail!("{spec:?}: expected two numbers");
    };
    let num = |s: &str| -> Result<f64> {
        match s.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => bail!("{spec:?}: {s:?} is not a finite number"),
        }
    };
    Ok((num(a)?, num(b)?))
}

/// The TOML value text of a grid point (shortest round-trip form, always with
/// a decimal point so integer fields still parse as floats).
fn value_text(v: f64) -> String {
    let s = format!("{v:?}");
    if s.contains(['.', 'e', 'E']) {
        s
    } else {
        format!("{s}.0")
    }
}

impl Vary {
    /// Parses `KEY=SPEC` (see the module docs).
    ///
    /// # Errors
    /// No `=`, a key with a comma (it would break the CSV), an unknown or
    /// malformed SPEC; the message names the `--vary` argument.
    pub fn parse(arg: &str) -> Result<Vary> {
        let Some((key, spec)) = arg.split_once('=') else {
            bail!("--vary {arg:?}: expected KEY=SPEC, e.g. attack[0].kappa=uniform(0.05,0.45)");
        };
        let (key, spec) = (key.trim(), spec.trim());
        if key.is_empty() || key.contains([',', '"', ' ']) {
            bail!("--vary {arg:?}: the key must be non-empty, without commas, quotes or spaces");
        }
        // The key must be a valid override key.
        Override::new(key, "0").map_err(|e| anyhow::anyhow!("--vary {arg:?}: {e}"))?;
        let ctx = |e: anyhow::Error| anyhow::anyhow!("--vary {arg:?}: {e}");
        let draw = if let Some(args) = spec
            .strip_prefix("uniform(")
            .and_then(|s| s.strip_suffix(')'))
        {
            let (a, b) = two_numbers(spec, args).map_err(ctx)?;
            if b <= a {
                bail!("--vary {arg:?}: uniform(a,b) needs a < b");
            }
            Draw::Uniform(a, b)
        } else if let Some(args) = spec
            .strip_prefix("loguniform(")
            .and_then(|s| s.strip_suffix(')'))
        {
            let (a, b) = two_numbers(spec, args).map_err(ctx)?;
            if !(a > 0.0 && b > a) {
                bail!("--vary {arg:?}: loguniform(a,b) needs 0 < a < b");
            }
            Draw::LogUniform(a, b)
        } else if let Some(args) = spec
            .strip_prefix("normal(")
            .and_then(|s| s.strip_suffix(')'))
        {
            let (mu, sigma) = two_numbers(spec, args).map_err(ctx)?;
            if sigma < 0.0 {
                bail!("--vary {arg:?}: normal(mu,sigma) needs sigma >= 0");
            }
            Draw::Normal(mu, sigma)
        } else if spec.starts_with('[') {
            let doc: toml::Table = toml::from_str(&format!("v = {spec}"))
                .map_err(|e| anyhow::anyhow!("--vary {arg:?}: not a TOML list: {e}"))?;
            let Some(toml::Value::Array(items)) = doc.get("v") else {
                bail!("--vary {arg:?}: not a TOML list");
            };
            if items.is_empty() {
                bail!("--vary {arg:?}: the list is empty");
            }
            let texts: Vec<String> = items
                .iter()
                .map(|v| match v {
                    toml::Value::Float(x) => value_text(*x),
                    other => other.to_string(),
                })
                .collect();
            if let Some(t) = texts
                .iter()
                .find(|t| t.contains(',') && !t.starts_with('['))
            {
                bail!("--vary {arg:?}: the value {t} has a comma (it would break the CSV)");
            }
            Draw::Values(texts)
        } else if spec.matches(':').count() == 2 {
            let p: Vec<&str> = spec.split(':').map(str::trim).collect();
            let (a, b) = two_numbers(spec, &format!("{},{}", p[0], p[1])).map_err(ctx)?;
            let n: usize = match p[2].parse() {
                Ok(n) if n >= 2 => n,
                _ => bail!("--vary {arg:?}: a:b:n needs an integer n >= 2"),
            };
            Draw::Values(
                (0..n)
                    .map(|k| value_text(a + (b - a) * k as f64 / (n - 1) as f64))
                    .collect(),
            )
        } else {
            bail!(
                "--vary {arg:?}: SPEC must be uniform(a,b), loguniform(a,b), normal(mu,sigma), [v1, v2, ...] or a:b:n"
            );
        };
        Ok(Vary {
            key: key.to_owned(),
            draw,
        })
    }
}

/// The sampled scenario of one seed and its sampled values `(column, text)`.
pub struct Sample {
    /// The scenario to run.
    pub scenario: Scenario,
    /// The sampled values, in column order.
    pub values: Vec<(String, String)>,
}

/// The default sweep: every exponential attack gets random |kⱼ| ∈ [0.8, 4.5)
/// (sign kept) and κⱼ ∈ [0.05, 0.45); every follower a random x(0) ∈ [−2, 2).
#[must_use]
pub fn default_sample(base: &Scenario, seed: u64) -> Sample {
    let mut rng = SplitMix64::new(seed ^ 0x5EED_5EED_5EED_5EED);
    let mut s = base.clone();
    let mut values = Vec::new();
    for (i, a) in s.attacks.iter_mut().enumerate() {
        if let AttackParams::Exponential { k, kappa, .. } = &mut a.signal {
            for (j, v) in k.iter_mut().enumerate() {
                *v = v.signum() * rng.range(0.8, 4.5);
                values.push((format!("attack[{i}].k[{j}]"), format!("{v:e}")));
            }
            for (j, v) in kappa.iter_mut().enumerate() {
                *v = rng.range(0.05, 0.45);
                values.push((format!("attack[{i}].kappa[{j}]"), format!("{v:e}")));
            }
        }
    }
    for (i, f) in s.followers.iter_mut().enumerate() {
        for (j, v) in f.x0.iter_mut().enumerate() {
            *v = rng.range(-2.0, 2.0);
            values.push((format!("follower[{i}].x0[{j}]"), format!("{v:e}")));
        }
    }
    Sample {
        scenario: s,
        values,
    }
}

/// The sampled values of `vary` for the seed with index `index` (seed −
/// first seed) and the seed itself.
fn vary_values(vary: &[Vary], seed: u64, index: u64) -> Vec<(String, String)> {
    let mut rng = SplitMix64::new(seed ^ 0x7A47_5EED_0F5E_ED5A);
    let mut radix_left = index;
    vary.iter()
        .map(|v| {
            let text = match &v.draw {
                Draw::Uniform(a, b) => value_text(rng.range(*a, *b)),
                Draw::LogUniform(a, b) => value_text(rng.range(a.ln(), b.ln()).exp()),
                Draw::Normal(mu, sigma) => {
                    let (u1, u2) = (rng.open01(), rng.unit());
                    let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
                    value_text(mu + sigma * z)
                }
                Draw::Values(list) => {
                    let n = list.len() as u64;
                    let k = radix_left % n;
                    radix_left /= n;
                    list[usize::try_from(k).unwrap_or(0)].clone()
                }
            };
            (v.key.clone(), text)
        })
        .collect()
}

/// The scenario of one seed: the default random attacks and initial
/// conditions without `vary`, else `base` with the sampled overrides applied
/// (through the scenario's own validation: a bad value is an error naming the
/// key).
///
/// # Errors
/// An override the scenario refuses.
pub fn sample(base: &Scenario, vary: &[Vary], seed: u64, index: u64) -> Result<Sample> {
    if vary.is_empty() {
        return Ok(default_sample(base, seed));
    }
    let values = vary_values(vary, seed, index);
    let overrides = values
        .iter()
        .map(|(k, v)| Override::new(k, v))
        .collect::<Result<Vec<_>, _>>()
        .map_err(|e| anyhow::anyhow!("--vary: {e}"))?;
    let scenario = parse_with(
        &base.source,
        &base.file,
        &overrides,
        Scenario::from_toml_str,
    )
    .map_err(|e| {
        let text = e
            .to_string()
            .replace("(from --set ", "(from the --vary sample ");
        anyhow::anyhow!("seed {seed}: {text}")
    })?;
    Ok(Sample { scenario, values })
}

/// The number of grid points of `vary` (1 without lists).
#[must_use]
pub fn grid_size(vary: &[Vary]) -> u64 {
    vary.iter()
        .map(|v| match &v.draw {
            Draw::Values(l) => l.len() as u64,
            _ => 1,
        })
        .product()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Scenario {
        Scenario::paper()
    }

    #[test]
    fn specs_parse_and_bad_ones_are_named() {
        assert_eq!(
            Vary::parse("gains.q=uniform(1, 3)").unwrap().draw,
            Draw::Uniform(1.0, 3.0)
        );
        assert_eq!(
            Vary::parse("attack[0].kappa=0.1:0.3:3").unwrap().draw,
            Draw::Values(vec!["0.1".into(), "0.2".into(), "0.3".into()])
        );
        assert_eq!(
            Vary::parse("simulation.protocol=[\"standard\", \"proposed\"]")
                .unwrap()
                .draw,
            Draw::Values(vec!["\"standard\"".into(), "\"proposed\"".into()])
        );
        for (bad, why) in [
            ("gains.q", "KEY=SPEC"),
            ("gains.q=uniform(3,1)", "a < b"),
            ("gains.q=loguniform(0,1)", "0 < a < b"),
            ("gains.q=normal(1,-1)", "sigma >= 0"),
            ("gains.q=uniform(1,x)", "not a finite number"),
            ("gains.q=[]", "empty"),
            ("gains.q=0:1:1", "n >= 2"),
            ("gains.q=beta(1,2)", "SPEC must be"),
            ("a,b=uniform(0,1)", "without commas"),
        ] {
            let e = Vary::parse(bad).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains("--vary"), "{bad}: {e}");
        }
    }

    #[test]
    fn grid_is_enumerated_in_mixed_radix_and_draws_are_deterministic() {
        let v = vec![
            Vary::parse("attack[0].kappa=[0.1, 0.2]").unwrap(),
            Vary::parse("gains.q=[1.0, 2.0, 3.0]").unwrap(),
            Vary::parse("attack[1].kappa=uniform(0.05,0.45)").unwrap(),
        ];
        assert_eq!(grid_size(&v), 6);
        let grid: Vec<(String, String)> = (0..7)
            .map(|i| {
                let vals = vary_values(&v, 100 + i, i);
                (vals[0].1.clone(), vals[1].1.clone())
            })
            .collect();
        let want = [
            ("0.1", "1.0"),
            ("0.2", "1.0"),
            ("0.1", "2.0"),
            ("0.2", "2.0"),
            ("0.1", "3.0"),
            ("0.2", "3.0"),
            ("0.1", "1.0"),
        ];
        for (g, w) in grid.iter().zip(want) {
            assert_eq!((g.0.as_str(), g.1.as_str()), w);
        }
        let draw = |seed| vary_values(&v, seed, 0)[2].1.parse::<f64>().unwrap();
        assert_eq!(draw(7), draw(7));
        assert_ne!(draw(7), draw(8));
        assert!((0.05..0.45).contains(&draw(7)));
    }

    #[test]
    fn sampled_values_reach_the_scenario_and_bad_values_name_the_key() {
        let base = paper();
        let v = vec![Vary::parse("attack[0].kappa=[0.1, 0.3]").unwrap()];
        let s = sample(&base, &v, 5, 1).unwrap();
        match &s.scenario.attacks[0].signal {
            AttackParams::Exponential { kappa, .. } => assert_eq!(kappa, &vec![0.3, 0.3]),
            other => panic!("{other:?}"),
        }
        assert_eq!(s.values, vec![("attack[0].kappa".into(), "0.3".into())]);
        // A value the validator refuses (a negative gain) names the key.
        let v = vec![Vary::parse("gains.q=[-1.0]").unwrap()];
        let e = sample(&base, &v, 0, 0).err().map(|e| e.to_string());
        assert!(e.as_ref().is_some_and(|e| e.contains("gains.q")), "{e:?}");
    }

    #[test]
    fn default_sample_records_every_sampled_value() {
        let base = paper();
        let s = default_sample(&base, 3);
        let n_exp: usize = base
            .attacks
            .iter()
            .map(|a| match &a.signal {
                AttackParams::Exponential { k, kappa, .. } => k.len() + kappa.len(),
                _ => 0,
            })
            .sum();
        let n_x0: usize = base.followers.iter().map(|f| f.x0.len()).sum();
        assert_eq!(s.values.len(), n_exp + n_x0);
        // Each column's value is the scenario's value.
        let (key, text) = &s.values[0];
        assert_eq!(key, "attack[0].k[0]");
        match &s.scenario.attacks[0].signal {
            AttackParams::Exponential { k, .. } => {
                assert_eq!(k[0], text.parse::<f64>().unwrap());
            }
            other => panic!("{other:?}"),
        }
        let last = s.values.last().unwrap();
        let f = base.followers.len() - 1;
        let j = base.followers[f].x0.len() - 1;
        assert_eq!(last.0, format!("follower[{f}].x0[{j}]"));
        assert_eq!(
            s.scenario.followers[f].x0[j],
            last.1.parse::<f64>().unwrap()
        );
    }
}
