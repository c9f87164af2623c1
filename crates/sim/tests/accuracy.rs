//! Accuracy of the default integrator settings: the case study's metrics
//! (max distance to the hull over [5, 8] s and [10, 20] s, distance at 20 s)
//! of the default run agree with a tight-tolerance run (rtol 1e-9,
//! atol 1e-12) within 1 %, or within an absolute floor of 1e-6 for values
//! near 0, for both protocols; and so does the BDF method at the default
//! tolerances (same tight reference).

use paboc_sim::design::design_all;
use paboc_sim::integrate::Method;
use paboc_sim::run::{RunConfig, RunResult, run};
use paboc_sim::scenario::{Protocol, Scenario};

fn close(what: &str, got: f64, reference: f64) {
    let ok = (got - reference).abs() <= (0.01 * reference.abs()).max(1e-6);
    assert!(ok, "{what}: default {got:e} vs tight {reference:e}");
}

fn metrics(r: &RunResult) -> Vec<(String, f64)> {
    let mut v = vec![
        ("max dist [5, 8]".to_owned(), r.max_dist(5.0, 8.0).unwrap()),
        (
            "max dist [10, 20]".to_owned(),
            r.max_dist(10.0, 20.0).unwrap(),
        ),
    ];
    for (i, d) in r.dist_at(20.0).unwrap().into_iter().enumerate() {
        v.push((format!("dist_{} at 20 s", i + 1), d));
    }
    v
}

#[test]
fn default_tolerances_are_within_one_percent_of_a_tight_run() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    // The standard protocol diverges and is stopped by the blow-up bound:
    // only the proposed protocol's whole horizon is compared.
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    let default = run(&scenario, &designs, &cfg).unwrap();
    cfg.rtol = Some(1e-9);
    cfg.atol = Some(1e-12);
    let tight = run(&scenario, &designs, &cfg).unwrap();
    assert_eq!(default.summary.status.describe(), "completed");
    assert_eq!(tight.summary.status.describe(), "completed");
    for ((name, a), (_, b)) in metrics(&default).into_iter().zip(metrics(&tight)) {
        close(&name, a, b);
    }
}

#[test]
fn standard_protocol_pre_attack_phase_matches_a_tight_run() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    let mut cfg = RunConfig::new(Protocol::Standard);
    cfg.trajectory = false;
    cfg.t_end = Some(8.0);
    let default = run(&scenario, &designs, &cfg).unwrap();
    cfg.rtol = Some(1e-9);
    cfg.atol = Some(1e-12);
    let tight = run(&scenario, &designs, &cfg).unwrap();
    close(
        "standard: max dist [5, 8]",
        default.max_dist(5.0, 8.0).unwrap(),
        tight.max_dist(5.0, 8.0).unwrap(),
    );
}

#[test]
fn bdf_at_default_tolerances_is_within_one_percent_of_a_tight_run() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    cfg.rtol = Some(1e-9);
    cfg.atol = Some(1e-12);
    let tight = run(&scenario, &designs, &cfg).unwrap();
    cfg.rtol = None;
    cfg.atol = None;
    cfg.method = Some(Method::Bdf);
    let bdf = run(&scenario, &designs, &cfg).unwrap();
    assert_eq!(bdf.summary.status.describe(), "completed");
    for ((name, a), (_, b)) in metrics(&bdf).into_iter().zip(metrics(&tight)) {
        close(&format!("bdf: {name}"), a, b);
    }
}
