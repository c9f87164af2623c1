//! The privacy study: every mask kind × both eavesdroppers, one table
//! (docs/privacy.md).
//!
//! Per mask kind the scenario is run once (proposed protocol, the scenario's
//! integrator, trajectory recorded); the eavesdroppers work on the recorded
//! transmissions (`sent_x_r_k`, `sent_zeta_j_k`):
//!
//! - **naive**: x̂_r(0) = e^{−ST}h_r(T) (every recorded T); ζ̂_j(0) = h_j(0);
//! - **model fit**: [`super::models::fit_leader`] and
//!   [`super::models::fit_follower`] at the study's windows.
//!
//! Errors are relative: ‖x̂_r(0) − x_r(0)‖/‖x_r(0)‖ and
//! ‖ζ̂_j(0) − ζ_j(0)‖/max(‖ζ_j(0)‖, max_r‖x_r(0)‖) (ζ_j(0) = 0 in the case
//! study, so the leaders' scale normalises), worst over the agents.
//! Containment cost: max over followers and recorded t ∈ [10, 20] s of
//! dist(yᵢ, Co{±y_r}), against the same run without masks.
//!
//! DP budget of the noise masks (per leader, adjacency ‖x_r(0) − x_r'(0)‖ ≤ α
//! in ℓ1 for Laplace, ℓ2 for Gaussian; the record is a post-processing of the
//! samples x_r(t_n) + w_n): Laplace ε(T) = α Σ_{t_n ≤ T} ‖e^{St_n}‖₁/b_n
//! (basic composition of Laplace mechanisms); Gaussian: zero-concentrated DP
//! ρ(T) = Σ (α‖e^{St_n}‖₂)²/(2b_n²), ε = ρ + 2√(ρ ln(1/δ)) (Bun & Steinke
//! 2016, Prop. 1.3 and Lemma 2.5).

use std::path::Path;

use nalgebra::DMatrix;
use paboc_plant::Exosystem;
use paboc_regulator::FollowerDesign;
use serde::Serialize;

use super::models::{FollowerRecord, MaskModel, fit_follower, fit_leader};
use super::{col, row_at, settle_time, study as study_error};
use crate::SimError;
use crate::record::{atomic_write, write_json_atomic};
use crate::run::{RunConfig, run};
use crate::scenario::{MaskKind, Masking, Protocol, Scenario};

/// The mask kinds of the study, in table order.
pub const STUDY_KINDS: [&str; 6] = [
    "none",
    "paper",
    "paper-secret",
    "multi-exp",
    "dp-laplace",
    "dp-gaussian",
];

/// Settings of the privacy study.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyConfig {
    /// Mask kinds ([`STUDY_KINDS`] names).
    pub kinds: Vec<String>,
    /// Master key of the per-agent secrets.
    pub key: u64,
    /// Horizon (s).
    pub horizon: f64,
    /// Windows of the leaders' model fit (s).
    pub leader_windows: Vec<f64>,
    /// Windows of the followers' model fit (s; capped at the first attack onset).
    pub follower_windows: Vec<f64>,
    /// Random restarts besides the first start.
    pub restarts: usize,
    /// Seed of the restarts.
    pub seed: u64,
    /// At most this many rows per fit (evenly strided).
    pub max_samples: usize,
    /// Iterations per descent.
    pub max_iter: usize,
    /// Containment-cost window (s).
    pub containment_window: (f64, f64),
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            kinds: STUDY_KINDS.iter().map(|s| (*s).to_owned()).collect(),
            key: 0x0005_ec2e_7c0d,
            horizon: 20.0,
            leader_windows: vec![0.5, 1.0, 2.0, 5.0, 10.0, 15.0, 20.0],
            follower_windows: vec![0.5, 1.0, 2.0, 4.0, 8.0],
            restarts: 3,
            seed: 0x5eed_ea5d,
            max_samples: 200,
            max_iter: 150,
            containment_window: (10.0, 20.0),
        }
    }
}

/// One line of the table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyRow {
    /// Mask kind.
    pub mask: String,
    /// `naive` or `model fit`.
    pub eavesdropper: String,
    /// Disclosure of x_r(0) at 10 % and 1 % (first T after which the worst
    /// error stays below; `None`: not within the horizon).
    pub leader_disclosure: [Option<f64>; 2],
    /// The same for ζ_j(0).
    pub follower_disclosure: [Option<f64>; 2],
    /// Worst leader error with all data up to the horizon.
    pub leader_error_end: f64,
    /// Worst follower error with all data up to the horizon.
    pub follower_error_end: f64,
    /// Model fit only: worst (lowest) Jacobian rank / unknowns and the largest
    /// Fisher condition number over the leaders at the largest window.
    pub identifiability: Option<(usize, usize, f64)>,
}

/// One mask kind's run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MaskRun {
    /// Mask kind.
    pub mask: String,
    /// Run status.
    pub status: String,
    /// Containment cost: max dist over the window.
    pub containment: Option<f64>,
    /// DP budget (ε at 1 s, ε at the horizon) for the noise kinds.
    pub epsilon: Option<(f64, f64)>,
    /// (window, worst leader error) of the model fit.
    pub leader_fit: Vec<(f64, f64)>,
    /// (window, worst follower error) of the model fit.
    pub follower_fit: Vec<(f64, f64)>,
    /// (t, worst naive leader error) every recorded row.
    #[serde(skip)]
    pub leader_naive: (Vec<f64>, Vec<f64>),
}

/// The study's result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyReport {
    /// Settings.
    pub config: StudyConfig,
    /// Table rows (mask × eavesdropper).
    pub rows: Vec<StudyRow>,
    /// Per mask.
    pub runs: Vec<MaskRun>,
}

/// The scenario with mask kind `kind` (`none`: unmasked; `paper`: the
/// scenario's published masks).
///
/// # Errors
/// [`SimError::Study`] for an unknown kind or `paper` on a scenario without
/// masks.
pub fn with_mask_kind(base: &Scenario, kind: &str, key: u64) -> Result<Scenario, SimError> {
    let mut s = base.clone();
    match kind {
        "none" => {
            s.leader_mask = None;
            s.follower_mask = None;
            s.masking = Masking::default();
        }
        "paper" => {
            if s.masking.kind != MaskKind::Paper || s.leader_mask.is_none() {
                return Err(study_error(
                    "kind \"paper\" needs the scenario's [masks.leader] and [masks.follower]",
                ));
            }
        }
        other => {
            let k = MaskKind::from_name(other).ok_or_else(|| {
                study_error(format!(
                    "unknown mask kind {other:?} (one of {})",
                    STUDY_KINDS.join(", ")
                ))
            })?;
            s.leader_mask = None;
            s.follower_mask = None;
            s.masking = Masking { kind: k, key };
        }
    }
    Ok(s)
}

/// DP budget ε(T) of one leader's noise mask (see the module docs), `None`
/// for other kinds.
///
/// # Errors
/// [`SimError::Plant`] if e^{St} cannot be formed.
pub fn dp_budget(s: &Scenario, t_end: f64) -> Result<Option<f64>, SimError> {
    let MaskKind::Noise {
        distribution,
        grid,
        scale,
        decay,
        sensitivity,
        dp_delta,
    } = &s.masking.kind
    else {
        return Ok(None);
    };
    let exo = Exosystem::new(s.s.clone(), s.r.clone())?;
    let (mut eps, mut rho) = (0.0, 0.0);
    let mut n = 0u64;
    loop {
        let t = n as f64 * grid;
        if t > t_end + 1e-12 {
            break;
        }
        let phi = exo.transition(t)?;
        let b = scale * (-decay * t).exp();
        match distribution {
            paboc_observer::NoiseKind::Laplace => {
                let n1 = (0..phi.ncols())
                    .map(|c| phi.column(c).iter().map(|v| v.abs()).sum::<f64>())
                    .fold(0.0, f64::max);
                eps += sensitivity * n1 / b;
            }
            paboc_observer::NoiseKind::Gaussian => {
                let n2 = phi.clone().svd(false, false).singular_values.max();
                rho += (sensitivity * n2).powi(2) / (2.0 * b * b);
            }
        }
        n += 1;
    }
    Ok(Some(match distribution {
        paboc_observer::NoiseKind::Laplace => eps,
        paboc_observer::NoiseKind::Gaussian => rho + 2.0 * (rho * (1.0 / dp_delta).ln()).sqrt(),
    }))
}

/// Evenly strided row indices 0..=last, at most `max` (always with `last`).
fn strided(last: usize, max: usize) -> Vec<usize> {
    let stride = (last + 1).div_ceil(max.max(1)).max(1);
    let mut idx: Vec<usize> = (0..=last).step_by(stride).collect();
    if idx.last() != Some(&last) {
        idx.push(last);
    }
    idx
}

/// First window from which the errors stay ≤ level (windows ascending).
fn disclosed(windows: &[(f64, f64)], level: f64) -> Option<f64> {
    let t: Vec<f64> = windows.iter().map(|w| w.0).collect();
    let e: Vec<f64> = windows.iter().map(|w| w.1).collect();
    settle_time(&t, &e, level)
}

/// Runs the study.
///
/// # Errors
/// [`SimError::Study`] for an unknown kind or a run that stops before the
/// horizon; errors of the runs.
pub fn privacy_study(
    base: &Scenario,
    designs: &[FollowerDesign],
    cfg: &StudyConfig,
    progress: &mut dyn FnMut(&str),
) -> Result<StudyReport, SimError> {
    let n = base.followers.len();
    let l = base.s.nrows();
    let exo = Exosystem::new(base.s.clone(), base.r.clone())?;
    let onset = base
        .attacks
        .iter()
        .map(|a| a.signal.window().0)
        .fold(f64::INFINITY, f64::min);
    let leader_scale = base
        .leaders
        .iter()
        .map(|ld| ld.x0.norm())
        .fold(0.0, f64::max)
        .max(1e-12);
    let mut rows = Vec::new();
    let mut runs = Vec::new();
    for kind in &cfg.kinds {
        let s = with_mask_kind(base, kind, cfg.key)?;
        let mut rc = RunConfig::new(Protocol::Proposed);
        rc.t_end = Some(cfg.horizon);
        rc.trajectory = true;
        let result = run(&s, designs, &rc)?;
        let traj = result
            .memory
            .channel("trajectory")
            .ok_or_else(|| study_error("the run recorded no trajectory"))?;
        let ts = traj.t.as_slice();
        if ts.last().is_none_or(|&t| t < cfg.horizon - 1e-9) {
            return Err(study_error(format!(
                "mask {kind}: the run stopped at t = {:.3} s ({})",
                ts.last().copied().unwrap_or(0.0),
                result.summary.status.describe()
            )));
        }
        let containment = result.max_dist(cfg.containment_window.0, cfg.containment_window.1);
        let lmodel = MaskModel::of(&s, true);
        let fmodel = MaskModel::of(&s, false);

        // Leaders.
        let mut naive = vec![0.0_f64; ts.len()];
        let mut lfit: Vec<(f64, f64)> = cfg.leader_windows.iter().map(|&w| (w, 0.0)).collect();
        let mut ident: Option<(usize, usize, f64)> = None;
        for (r, ld) in s.leaders.iter().enumerate() {
            let label = n + r + 1;
            let x0 = ld.x0.as_slice();
            let x0n = ld.x0.norm().max(1e-12);
            let sent: Vec<&[f64]> = (1..=l)
                .map(|k| col(traj, &format!("sent_x_{label}_{k}")))
                .collect::<Result<_, _>>()?;
            let at = |k: usize| -> Vec<f64> { sent.iter().map(|c| c[k]).collect() };
            let mut phis = Vec::with_capacity(ts.len());
            for &t in ts {
                phis.push(exo.transition(t)?);
            }
            let err = |est: &[f64]| -> f64 {
                est.iter()
                    .zip(x0)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
                    / x0n
            };
            for (k, &t) in ts.iter().enumerate() {
                let back = exo.transition(-t)?;
                let est: Vec<f64> = (0..l)
                    .map(|a| (0..l).map(|b| back[(a, b)] * sent[b][k]).sum())
                    .collect();
                naive[k] = naive[k].max(err(&est));
            }
            for (w, (tw, worst)) in lfit.iter_mut().enumerate() {
                let Some(kt) = row_at(ts, *tw) else {
                    continue;
                };
                let idx = strided(kt, cfg.max_samples);
                let times: Vec<f64> = idx.iter().map(|&k| ts[k]).collect();
                let ph: Vec<DMatrix<f64>> = idx.iter().map(|&k| phis[k].clone()).collect();
                let data: Vec<Vec<f64>> = idx.iter().map(|&k| at(k)).collect();
                let back = exo.transition(-ts[kt])?;
                let h = at(kt);
                let simple: Vec<f64> = (0..l)
                    .map(|a| (0..l).map(|b| back[(a, b)] * h[b]).sum())
                    .collect();
                let seed = cfg.seed ^ ((label as u64) << 32) ^ w as u64;
                let e = match fit_leader(
                    &lmodel,
                    &ph,
                    &times,
                    &data,
                    &simple,
                    cfg.restarts,
                    seed,
                    cfg.max_iter,
                ) {
                    Some(f) => {
                        if w + 1 == cfg.leader_windows.len() {
                            let id = &f.fit.identifiability;
                            ident = Some(match ident {
                                None => (id.rank, id.n_params, id.fisher_condition),
                                Some((rk, np, c)) => {
                                    (rk.min(id.rank), np, c.max(id.fisher_condition))
                                }
                            });
                        }
                        err(&f.x0)
                    }
                    None => f64::INFINITY,
                };
                *worst = worst.max(e);
            }
        }

        // Followers.
        let t_cap = onset.min(cfg.horizon);
        let mut ffit: Vec<(f64, f64)> = cfg
            .follower_windows
            .iter()
            .map(|&w| (w.min(t_cap), 0.0))
            .collect();
        let mut fnaive = 0.0_f64;
        for j in 0..n {
            let label = j + 1;
            let sent_of = |lab: &str| -> Result<Vec<&[f64]>, SimError> {
                (1..=l).map(|k| col(traj, &format!("{lab}_{k}"))).collect()
            };
            let own = sent_of(&format!("sent_zeta_{label}"))?;
            let zeta = sent_of(&format!("zeta_{label}"))?;
            let z0: Vec<f64> = zeta.iter().map(|c| c[0]).collect();
            let norm = z0
                .iter()
                .map(|v| v * v)
                .sum::<f64>()
                .sqrt()
                .max(leader_scale);
            let err = |est: &[f64]| -> f64 {
                est.iter()
                    .zip(&z0)
                    .map(|(a, b)| (a - b).powi(2))
                    .sum::<f64>()
                    .sqrt()
                    / norm
            };
            let h0: Vec<f64> = own.iter().map(|c| c[0]).collect();
            fnaive = fnaive.max(err(&h0));
            let Some(kcap) = row_at(ts, t_cap) else {
                continue;
            };
            let mut inputs: Vec<(f64, Vec<&[f64]>)> = Vec::new();
            for &(i, a) in s.graph.in_neighbours(j) {
                inputs.push((a, sent_of(&format!("sent_zeta_{}", i + 1))?));
            }
            for &(r, g) in s.graph.pinning_of(j) {
                inputs.push((g, sent_of(&format!("sent_x_{}", n + r + 1))?));
            }
            let degree: f64 = s
                .graph
                .in_neighbours(j)
                .iter()
                .map(|(_, a)| a.abs())
                .sum::<f64>()
                + s.graph
                    .pinning_of(j)
                    .iter()
                    .map(|(_, g)| g.abs())
                    .sum::<f64>();
            let rec = FollowerRecord {
                times: ts[..=kcap].to_vec(),
                input: (0..=kcap)
                    .map(|k| {
                        (0..l)
                            .map(|a| inputs.iter().map(|(w, c)| w * c[a][k]).sum())
                            .collect()
                    })
                    .collect(),
                sent: (0..=kcap)
                    .map(|k| own.iter().map(|c| c[k]).collect())
                    .collect(),
                degree,
                q: s.followers[j].q_gain,
                s: s.s.clone(),
            };
            for (w, (tw, worst)) in ffit.iter_mut().enumerate() {
                let Some(kt) = row_at(&rec.times, *tw) else {
                    continue;
                };
                let idx = strided(kt, cfg.max_samples);
                let seed = cfg.seed ^ ((label as u64) << 40) ^ w as u64;
                let e = fit_follower(&fmodel, &rec, &idx, cfg.restarts, seed, cfg.max_iter)
                    .map_or(f64::INFINITY, |f| err(&f.x0));
                *worst = worst.max(e);
            }
        }
        // Windows beyond the cap repeat the capped fit: keep one entry each.
        ffit.dedup_by(|a, b| a.0 == b.0);

        let epsilon = match dp_budget(&s, 1.0)? {
            Some(e1) => Some((e1, dp_budget(&s, cfg.horizon)?.unwrap_or(f64::NAN))),
            None => None,
        };
        let naive_series: Vec<(f64, f64)> = ts.iter().copied().zip(naive.iter().copied()).collect();
        let last = |v: &[(f64, f64)]| v.last().map_or(f64::NAN, |x| x.1);
        let fnaive_series = [(0.0, fnaive), (cfg.horizon, fnaive)];
        rows.push(StudyRow {
            mask: kind.clone(),
            eavesdropper: "naive".into(),
            leader_disclosure: [
                disclosed(&naive_series, 0.1),
                disclosed(&naive_series, 0.01),
            ],
            follower_disclosure: [
                disclosed(&fnaive_series, 0.1),
                disclosed(&fnaive_series, 0.01),
            ],
            leader_error_end: last(&naive_series),
            follower_error_end: fnaive,
            identifiability: None,
        });
        rows.push(StudyRow {
            mask: kind.clone(),
            eavesdropper: "model fit".into(),
            leader_disclosure: [disclosed(&lfit, 0.1), disclosed(&lfit, 0.01)],
            follower_disclosure: [disclosed(&ffit, 0.1), disclosed(&ffit, 0.01)],
            leader_error_end: last(&lfit),
            follower_error_end: last(&ffit),
            identifiability: ident,
        });
        runs.push(MaskRun {
            mask: kind.clone(),
            status: result.summary.status.describe(),
            containment,
            epsilon,
            leader_fit: lfit,
            follower_fit: ffit,
            leader_naive: (ts.to_vec(), naive),
        });
        progress(kind);
    }
    Ok(StudyReport {
        config: cfg.clone(),
        rows,
        runs,
    })
}

fn opt_t(v: Option<f64>, horizon: f64) -> String {
    v.map_or_else(|| format!("> {horizon:.0} s"), |t| format!("{t:.2} s"))
}

impl StudyReport {
    /// The table (Markdown).
    #[must_use]
    pub fn markdown(&self) -> String {
        let h = self.config.horizon;
        let nomask = self
            .runs
            .iter()
            .find(|r| r.mask == "none")
            .and_then(|r| r.containment);
        let mut s = String::from(
            "| mask | eavesdropper | x_r(0) 10 % | x_r(0) 1 % | ζ_j(0) 10 % | ζ_j(0) 1 % | x_r(0) error at horizon | ζ_j(0) error at horizon | identifiability (rank/unknowns, cond F) | max dist 10–20 s (no mask) |\n\
             |---|---|---:|---:|---:|---:|---:|---:|---|---:|\n",
        );
        for r in &self.rows {
            let run = self.runs.iter().find(|m| m.mask == r.mask);
            let cost = run.and_then(|m| m.containment).map_or("-".to_owned(), |c| {
                format!(
                    "{c:.2e} ({})",
                    nomask.map_or("-".to_owned(), |n| format!("{n:.2e}"))
                )
            });
            let id = r
                .identifiability
                .map_or("-".to_owned(), |(rk, np, c)| format!("{rk}/{np}, {c:.1e}"));
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {:.2e} | {:.2e} | {} | {} |\n",
                r.mask,
                r.eavesdropper,
                opt_t(r.leader_disclosure[0], h),
                opt_t(r.leader_disclosure[1], h),
                opt_t(r.follower_disclosure[0], h),
                opt_t(r.follower_disclosure[1], h),
                r.leader_error_end,
                r.follower_error_end,
                id,
                cost
            ));
        }
        s
    }

    /// Writes `privacy_study.csv`, `privacy_study.json` and the figure
    /// `privacy_study.{svg,png}` into `dir` (atomically).
    ///
    /// # Errors
    /// [`SimError::Io`], [`SimError::Record`].
    pub fn write(&self, dir: &Path) -> Result<(), SimError> {
        std::fs::create_dir_all(dir).map_err(|e| SimError::Io {
            path: dir.to_path_buf(),
            message: e.to_string(),
        })?;
        let f = |v: Option<f64>| v.map_or(String::new(), |x| format!("{x:e}"));
        let mut csv = String::from(
            "mask,eavesdropper,leader_t10,leader_t1,follower_t10,follower_t1,leader_error_end,follower_error_end,rank,unknowns,fisher_condition,containment,epsilon_1s,epsilon_end\n",
        );
        for r in &self.rows {
            let run = self.runs.iter().find(|m| m.mask == r.mask);
            csv.push_str(&format!(
                "{},{},{},{},{},{},{:e},{:e},{},{},{},{},{},{}\n",
                r.mask,
                r.eavesdropper,
                f(r.leader_disclosure[0]),
                f(r.leader_disclosure[1]),
                f(r.follower_disclosure[0]),
                f(r.follower_disclosure[1]),
                r.leader_error_end,
                r.follower_error_end,
                r.identifiability.map_or(String::new(), |x| x.0.to_string()),
                r.identifiability.map_or(String::new(), |x| x.1.to_string()),
                f(r.identifiability.map(|x| x.2)),
                f(run.and_then(|m| m.containment)),
                f(run.and_then(|m| m.epsilon.map(|e| e.0))),
                f(run.and_then(|m| m.epsilon.map(|e| e.1))),
            ));
        }
        atomic_write(dir.join("privacy_study.csv"), csv.as_bytes())?;
        let json = serde_json::to_value(self).map_err(|e| study_error(e.to_string()))?;
        write_json_atomic(dir.join("privacy_study.json"), &json)?;
        crate::figures::privacy_study_figure(self, dir)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// With S = 0 (‖e^{St}‖ = 1) the Laplace budget is the closed form
    /// α Σ_{n=0}^{N} e^{λnΔ}/b₀ (to 1e-12 relative), and the Gaussian one is
    /// ρ + 2√(ρ ln 1/δ) with ρ = Σ α²e^{2λnΔ}/(2b₀²).
    #[test]
    fn dp_budget_matches_the_closed_form_for_a_static_exosystem() {
        let mut s = Scenario::paper();
        s.s = DMatrix::zeros(2, 2);
        let t_end = 1.0;
        for dist in [
            paboc_observer::NoiseKind::Laplace,
            paboc_observer::NoiseKind::Gaussian,
        ] {
            s.masking = Masking {
                kind: MaskKind::Noise {
                    distribution: dist,
                    grid: 0.1,
                    scale: 0.5,
                    decay: 0.2,
                    sensitivity: 0.1,
                    dp_delta: 1e-5,
                },
                key: 1,
            };
            let got = dp_budget(&s, t_end).expect("budget").expect("noise kind");
            let terms = (0..=10).map(|n| (0.2 * n as f64 * 0.1_f64).exp());
            let want = match dist {
                paboc_observer::NoiseKind::Laplace => terms.map(|e| 0.1 * e / 0.5).sum::<f64>(),
                paboc_observer::NoiseKind::Gaussian => {
                    let rho: f64 = terms.map(|e| 0.01 * e * e / (2.0 * 0.25)).sum();
                    rho + 2.0 * (rho * 1e5_f64.ln()).sqrt()
                }
            };
            assert!(
                (got - want).abs() <= 1e-12 * want,
                "{dist:?}: {got} vs {want}"
            );
        }
        s.masking = Masking::default();
        assert_eq!(dp_budget(&s, t_end).expect("ok"), None);
    }

    #[test]
    fn unknown_kind_is_a_typed_error() {
        let s = Scenario::paper();
        assert!(matches!(
            with_mask_kind(&s, "rot13", 1),
            Err(SimError::Study { .. })
        ));
        let none = with_mask_kind(&s, "none", 1).expect("none");
        assert!(none.leader_mask.is_none() && none.follower_mask.is_none());
    }
}
