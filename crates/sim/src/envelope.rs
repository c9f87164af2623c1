//! The attack envelope: where does the proposed protocol keep containment?
//!
//! The paper's Assumption 6 admits exponentially unbounded false-data
//! injections γ(t) = k·e^{κt} (Definition 5), against which the adaptive
//! observer gain exp(ϑᵢ) (eq. 18, ϑ̇ᵢ = qᵢ‖ξ̆ᵢ‖²) and the compensator γ̂ᵢ
//! are designed. This module runs the proposed protocol on attacked copies of
//! a scenario (its `attacks` replaced, both layers of the chosen followers)
//! and measures max_{i, t ∈ window} dist(yᵢ(t), Co{±y_r}) after the onset
//! transient. Containment "holds" when the run completed and that maximum is
//! at most the threshold (default 1.0).
//!
//! Classes: exponential rates κ (inside Assumption 6), super-exponential
//! k·e^{ct²} (outside: faster than any exponential; the run is expected to
//! stop at the blow-up bound or at an exp(ϑ) overflow), fast sinusoids and
//! sign-switching exponentials (bounded or exponentially bounded magnitude,
//! but not of the constant-sign form the compensator is built for), on all
//! followers or on one or two.
//!
//! References: the paper (Wang, Rajabinezhad, Zhang, Zuo), Definition 5,
//! Assumption 6, Theorems 1–2.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use paboc_regulator::FollowerDesign;
use serde::Serialize;

use crate::SimError;
use crate::run::{RunConfig, RunStatus, run};
use crate::scenario::{
    AttackEntry, AttackLayer, AttackParams, IntegratorMethod, Protocol, Scenario,
};

/// One attacked case.
#[derive(Debug, Clone, PartialEq)]
pub struct AttackCase {
    /// Short name (table row).
    pub name: String,
    /// Attack class, for the table.
    pub class: &'static str,
    /// Inside the paper's Assumption 6.
    pub inside_assumption_6: bool,
    /// Attacked followers (0-based).
    pub followers: Vec<usize>,
    /// The signal put on both layers of each attacked follower.
    pub signal: AttackParams,
    /// End time override (s) for hopeless cases; `None`: the scenario's.
    pub t_end: Option<f64>,
}

/// Settings of the envelope study.
#[derive(Debug, Clone)]
pub struct EnvelopeConfig {
    /// Attack onset (s).
    pub onset: f64,
    /// Start of the after-transient window (s); it ends at the run's end.
    pub window_start: f64,
    /// Containment holds when max dist ≤ this.
    pub threshold: f64,
    /// Integrators every case is run with: `None` the scenario's, `Some(h)`
    /// fixed-step RK4 with step h. The literal compensator (β_min = 0)
    /// chatters once εᵢ → 0, which makes adaptive methods crawl (they hit
    /// the step budget); the explicit fixed step does not crawl but can go
    /// unstable when exp(ϑᵢ) makes the loop stiff. Both are reported.
    pub integrators: Vec<Option<f64>>,
    /// Set from another thread (e.g. a signal handler) to stop the study:
    /// the case running then is dropped and [`envelope`] returns the rows
    /// of the cases finished before.
    pub stop: Option<Arc<AtomicBool>>,
    /// Step budget (accepted + rejected steps) of an adaptive run; a run
    /// that uses it up stops with [`RunStatus::MaxSteps`] ("step budget").
    /// A fixed-step RK4 run gets the steps its horizon needs (twice
    /// t_end/h). Counted in steps, not wall time, so the verdicts are the
    /// same on every machine.
    pub step_budget: u64,
    /// The cases.
    pub cases: Vec<AttackCase>,
}

fn amplitudes(l: usize) -> Vec<f64> {
    (0..l)
        .map(|k| if k % 2 == 0 { 2.0 } else { -2.0 })
        .collect()
}

impl EnvelopeConfig {
    /// The default study for a scenario with `n` followers and `l` exosystem
    /// states (attack dimension l on the observer layer; the actuator layer
    /// uses the follower's input dimension, taken from the scenario when run).
    #[must_use]
    pub fn standard(n: usize, l: usize) -> EnvelopeConfig {
        let onset = 8.0;
        let all: Vec<usize> = (0..n).collect();
        let k = amplitudes(l);
        let exp = |kappa: f64| AttackParams::Exponential {
            k: k.clone(),
            kappa: vec![kappa; l],
            from_onset: false,
            onset,
            end: None,
        };
        let mut cases = vec![AttackCase {
            name: "no attack".into(),
            class: "none",
            inside_assumption_6: true,
            followers: Vec::new(),
            signal: exp(0.0),
            t_end: None,
        }];
        for kappa in [0.05, 0.1, 0.2, 0.5, 1.0] {
            cases.push(AttackCase {
                name: format!("k·e^{{{kappa}t}}, all followers"),
                class: "exponential",
                inside_assumption_6: true,
                followers: all.clone(),
                signal: exp(kappa),
                t_end: None,
            });
        }
        for few in [vec![0], vec![0, 1]] {
            let labels: Vec<String> = few.iter().map(|i| (i + 1).to_string()).collect();
            cases.push(AttackCase {
                name: format!("k·e^{{0.2t}}, follower(s) {}", labels.join(", ")),
                class: "exponential",
                inside_assumption_6: true,
                followers: few.clone(),
                signal: exp(0.2),
                t_end: None,
            });
        }
        for rate in [0.05, 0.5] {
            cases.push(AttackCase {
                name: format!("k·e^{{{rate}t²}}, all followers"),
                class: "super-exponential",
                inside_assumption_6: false,
                followers: all.clone(),
                signal: AttackParams::SuperExponential {
                    k: k.clone(),
                    rate: vec![rate; l],
                    onset,
                    end: None,
                },
                t_end: None,
            });
        }
        for omega in [10.0, 50.0] {
            cases.push(AttackCase {
                name: format!("5·sin({omega}t), all followers"),
                class: "fast sinusoid",
                inside_assumption_6: false,
                followers: all.clone(),
                signal: AttackParams::Sinusoid {
                    amplitude: vec![5.0; l],
                    omega: vec![omega; l],
                    phase: vec![0.0; l],
                    onset,
                    end: None,
                },
                t_end: None,
            });
        }
        for period in [1.0, 0.1] {
            cases.push(AttackCase {
                name: format!("±k·e^{{0.2t}}, period {period} s, all followers"),
                class: "sign-switching",
                inside_assumption_6: false,
                followers: all.clone(),
                signal: AttackParams::SignSwitching {
                    k: k.clone(),
                    kappa: vec![0.2; l],
                    period,
                    onset,
                    end: None,
                },
                t_end: None,
            });
        }
        EnvelopeConfig {
            onset,
            window_start: 12.0,
            threshold: 1.0,
            integrators: vec![None, Some(1e-3)],
            step_budget: ENVELOPE_STEP_BUDGET,
            cases,
            stop: None,
        }
    }
}

/// The default [`EnvelopeConfig::step_budget`]: 200 000 steps, about 45
/// times the 4 422 steps of the proposed protocol's attacked case study.
pub const ENVELOPE_STEP_BUDGET: u64 = 200_000;

/// One run of one case with one integrator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseRun {
    /// Integrator used.
    pub integrator: String,
    /// Run status.
    pub status: RunStatus,
    /// Last recorded time (s).
    pub t_reached: f64,
    /// max dist over the after-transient window (None: no row in it).
    pub max_dist_after: Option<f64>,
    /// max dist over the whole run.
    pub max_dist_all: Option<f64>,
    /// Wall time (s).
    pub wall_s: f64,
}

/// One row of the envelope table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeRow {
    /// Case name.
    pub name: String,
    /// Attack class.
    pub class: String,
    /// Inside Assumption 6.
    pub inside_assumption_6: bool,
    /// Attacked followers (1-based labels).
    pub followers: Vec<usize>,
    /// End time requested (s).
    pub t_end: f64,
    /// One run per integrator of the configuration.
    pub runs: Vec<CaseRun>,
    /// Containment holds: some run completed with max dist ≤ threshold over
    /// the window and no completed run exceeded it.
    pub holds: bool,
    /// `holds`, `fails`, or `inconclusive` (no run completed).
    pub verdict: String,
}

/// The attacked copy of `base` for one case: its attacks replaced by the
/// case's signal on both layers of each attacked follower (the signal's
/// dimension adapted to each layer: l on the observer layer, the follower's
/// input dimension on the actuator layer).
#[must_use]
pub fn attacked_scenario(base: &Scenario, case: &AttackCase) -> Scenario {
    let mut s = base.clone();
    s.attacks.clear();
    let l = base.s.nrows();
    for &i in &case.followers {
        let Some(f) = base.followers.get(i) else {
            continue;
        };
        for (layer, dim) in [
            (AttackLayer::Actuator, f.b.ncols()),
            (AttackLayer::Observer, l),
        ] {
            s.attacks.push(AttackEntry {
                follower: i,
                layer,
                kind: kind_name(&case.signal).to_owned(),
                signal: resize(&case.signal, dim),
            });
        }
    }
    if let Some(t) = case.t_end {
        s.simulation.t_end = t;
    }
    s
}

fn with_integrator(mut s: Scenario, rk4_step: Option<f64>, step_budget: u64) -> Scenario {
    if let Some(h) = rk4_step {
        s.integrator.method = IntegratorMethod::Rk4;
        s.integrator.step = Some(h);
        s.integrator.max_steps = ((s.simulation.t_end - s.simulation.t_start) / h) as u64 * 2;
    } else {
        s.integrator.max_steps = step_budget;
    }
    s
}

fn kind_name(p: &AttackParams) -> &'static str {
    match p {
        AttackParams::Exponential { .. } => "exponential",
        AttackParams::Constant { .. } => "constant",
        AttackParams::Ramp { .. } => "ramp",
        AttackParams::Polynomial { .. } => "polynomial",
        AttackParams::Sinusoid { .. } => "sinusoid",
        AttackParams::BoundedDerivative { .. } => "bounded_derivative",
        AttackParams::RandomWalk { .. } => "random_walk",
        AttackParams::SuperExponential { .. } => "super_exponential",
        AttackParams::SignSwitching { .. } => "sign_switching",
    }
}

/// Cycles a per-component vector to length `dim`.
fn fit(v: &[f64], dim: usize) -> Vec<f64> {
    (0..dim).map(|k| v[k % v.len().max(1)]).collect()
}

fn resize(p: &AttackParams, dim: usize) -> AttackParams {
    let mut p = p.clone();
    match &mut p {
        AttackParams::Exponential { k, kappa, .. }
        | AttackParams::SignSwitching { k, kappa, .. } => {
            *k = fit(k, dim);
            *kappa = fit(kappa, dim);
        }
        AttackParams::SuperExponential { k, rate, .. } => {
            *k = fit(k, dim);
            *rate = fit(rate, dim);
        }
        AttackParams::Sinusoid {
            amplitude,
            omega,
            phase,
            ..
        } => {
            *amplitude = fit(amplitude, dim);
            *omega = fit(omega, dim);
            *phase = fit(phase, dim);
        }
        AttackParams::BoundedDerivative {
            amplitude, omega, ..
        } => {
            *amplitude = fit(amplitude, dim);
            *omega = fit(omega, dim);
        }
        AttackParams::Constant { value, .. } => *value = fit(value, dim),
        AttackParams::Ramp { slope, .. } => *slope = fit(slope, dim),
        AttackParams::Polynomial { coefficients, .. } => {
            *coefficients = (0..dim)
                .map(|k| coefficients[k % coefficients.len().max(1)].clone())
                .collect();
        }
        AttackParams::RandomWalk { sigma, .. } => *sigma = fit(sigma, dim),
    }
    p
}

/// Runs every case of `cfg` with the proposed protocol (in memory, metrics
/// only) and tabulates the envelope; `progress` is called after each case
/// with its row and wall time (s).
///
/// # Errors
/// Errors of a run's set-up (a diverging run is a row, not an error).
pub fn envelope(
    base: &Scenario,
    designs: &[FollowerDesign],
    cfg: &EnvelopeConfig,
    progress: &mut dyn FnMut(&EnvelopeRow, f64),
) -> Result<Vec<EnvelopeRow>, SimError> {
    let mut rows = Vec::new();
    let stopped = || cfg.stop.as_ref().is_some_and(|s| s.load(Ordering::Relaxed));
    for case in &cfg.cases {
        if stopped() {
            break;
        }
        let start = Instant::now();
        let row = envelope_case(base, designs, cfg, case)?;
        if stopped() {
            // The case was cut short by the stop request: its verdict would
            // be a wall-budget artefact, so it is not reported.
            break;
        }
        progress(&row, start.elapsed().as_secs_f64());
        rows.push(row);
    }
    Ok(rows)
}

/// Runs one case. An adaptive run that uses up `cfg.step_budget` steps is
/// stopped and reported as [`RunStatus::MaxSteps`].
///
/// # Errors
/// Errors of the run's set-up.
pub fn envelope_case(
    base: &Scenario,
    designs: &[FollowerDesign],
    cfg: &EnvelopeConfig,
    case: &AttackCase,
) -> Result<EnvelopeRow, SimError> {
    let attacked = attacked_scenario(base, case);
    let t_end = attacked.simulation.t_end;
    let mut runs = Vec::new();
    for &choice in &cfg.integrators {
        let s = with_integrator(attacked.clone(), choice, cfg.step_budget);
        runs.push(one_run(&s, designs, cfg, choice)?);
    }
    let completed: Vec<&CaseRun> = runs
        .iter()
        .filter(|r| r.status == RunStatus::Completed)
        .collect();
    let ok = |r: &&CaseRun| r.max_dist_after.is_some_and(|d| d <= cfg.threshold);
    let holds = completed.iter().any(ok) && completed.iter().all(ok);
    let verdict = if completed.is_empty()
        && runs
            .iter()
            .all(|r| matches!(r.status, RunStatus::Interrupted | RunStatus::MaxSteps))
    {
        "inconclusive"
    } else if holds {
        "holds"
    } else {
        "fails"
    };
    Ok(EnvelopeRow {
        name: case.name.clone(),
        class: case.class.to_owned(),
        inside_assumption_6: case.inside_assumption_6,
        followers: case.followers.iter().map(|i| i + 1).collect(),
        t_end,
        runs,
        holds,
        verdict: verdict.to_owned(),
    })
}

fn one_run(
    s: &Scenario,
    designs: &[FollowerDesign],
    cfg: &EnvelopeConfig,
    choice: Option<f64>,
) -> Result<CaseRun, SimError> {
    let mut rc = RunConfig::new(Protocol::Proposed);
    rc.trajectory = false;
    let start = Instant::now();
    // A stop request ends the case; the step budget (not the wall clock, nor
    // the stall detector) bounds slow cases, so verdicts are machine-independent.
    rc.stop = cfg.stop.clone();
    rc.min_speed = Some(0.0);
    let r = run(s, designs, &rc)?;
    let t_reached = r.summary.t_reached;
    let t_end = s.simulation.t_end;
    Ok(CaseRun {
        integrator: choice.map_or_else(
            || r.summary.integrator.method.clone(),
            |h| format!("rk4 h={h}"),
        ),
        status: r.summary.status.clone(),
        t_reached,
        max_dist_after: if t_reached >= cfg.window_start {
            r.max_dist(cfg.window_start, t_end)
        } else {
            None
        },
        max_dist_all: r.max_dist(s.simulation.t_start, t_end),
        wall_s: start.elapsed().as_secs_f64(),
    })
}

fn short_status(st: &RunStatus) -> String {
    match st {
        RunStatus::Completed => "completed".to_owned(),
        RunStatus::Interrupted => "interrupted".to_owned(),
        RunStatus::BlowUp { .. } => "blow-up bound".to_owned(),
        RunStatus::NonFinite { message } if message.contains("overflow") => {
            "overflow (stopped)".to_owned()
        }
        RunStatus::NonFinite { .. } => "non-finite (stopped)".to_owned(),
        RunStatus::MaxSteps => "step budget".to_owned(),
        RunStatus::StepSizeUnderflow { .. } => "step-size underflow".to_owned(),
        RunStatus::Stalled { .. } => "stalled".to_owned(),
        RunStatus::PrecisionLost { .. } => "precision lost".to_owned(),
    }
}

/// The envelope table as Markdown (one column group per integrator).
#[must_use]
pub fn markdown_table(rows: &[EnvelopeRow], cfg: &EnvelopeConfig) -> String {
    let names: Vec<String> = rows
        .first()
        .map(|r| r.runs.iter().map(|x| x.integrator.clone()).collect())
        .unwrap_or_default();
    let mut s = String::from("| attack | class | inside A6 | followers |");
    let mut sep = String::from("|---|---|---|---|");
    for n in &names {
        s.push_str(&format!(
            " {n}: status | {n}: t reached (s) | {n}: max dist [{}, end] s |",
            cfg.window_start
        ));
        sep.push_str("---|---:|---:|");
    }
    s.push_str(&format!(" containment (≤ {}) |\n", cfg.threshold));
    sep.push_str("---|\n");
    s.push_str(&sep);
    let fmt = |v: Option<f64>| v.map_or_else(|| "—".to_owned(), |x| format!("{x:.3e}"));
    for r in rows {
        let who = if r.followers.is_empty() {
            "—".to_owned()
        } else {
            r.followers
                .iter()
                .map(usize::to_string)
                .collect::<Vec<_>>()
                .join(", ")
        };
        s.push_str(&format!(
            "| {} | {} | {} | {} |",
            r.name,
            r.class,
            if r.inside_assumption_6 { "yes" } else { "no" },
            who
        ));
        for x in &r.runs {
            s.push_str(&format!(
                " {} | {:.2} | {} |",
                short_status(&x.status),
                x.t_reached,
                fmt(x.max_dist_after)
            ));
        }
        s.push_str(&format!(" {} |\n", r.verdict));
    }
    s
}

/// The envelope table as CSV (one line per case and integrator).
#[must_use]
pub fn csv_table(rows: &[EnvelopeRow]) -> String {
    let mut s = String::from(
        "name,class,inside_assumption_6,followers,integrator,status,t_reached,t_end,max_dist_after,max_dist_all,wall_s,verdict\n",
    );
    let opt = |v: Option<f64>| v.map_or_else(String::new, |x| format!("{x:e}"));
    for r in rows {
        let who = r
            .followers
            .iter()
            .map(usize::to_string)
            .collect::<Vec<_>>()
            .join(" ");
        for x in &r.runs {
            s.push_str(&format!(
                "\"{}\",{},{},{},{},\"{}\",{},{},{},{},{:.3},{}\n",
                r.name.replace('"', "'"),
                r.class,
                r.inside_assumption_6,
                who,
                x.integrator,
                x.status.describe().replace('"', "'"),
                x.t_reached,
                r.t_end,
                opt(x.max_dist_after),
                opt(x.max_dist_all),
                x.wall_s,
                r.verdict
            ));
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attacked_scenario_puts_both_layers_with_the_right_dimensions() {
        let base = Scenario::paper();
        let cfg = EnvelopeConfig::standard(base.followers.len(), base.s.nrows());
        let case = &cfg.cases[1];
        let s = attacked_scenario(&base, case);
        assert_eq!(s.attacks.len(), 2 * base.followers.len());
        for a in &s.attacks {
            let dim = match (&a.signal, a.layer) {
                (AttackParams::Exponential { k, .. }, AttackLayer::Actuator) => {
                    assert_eq!(k.len(), base.followers[a.follower].b.ncols());
                    continue;
                }
                (AttackParams::Exponential { k, .. }, AttackLayer::Observer) => k.len(),
                _ => panic!("unexpected signal"),
            };
            assert_eq!(dim, base.s.nrows());
        }
    }
}
