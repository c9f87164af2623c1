//! The follower mask must stay inside the observer's gain margin
//! (docs/masks.md, "Follower mask and observer stability").
//!
//! On a generated 30-follower graph with 6 pinned followers the gain margin
//! is c* ≈ 1.1308 (checked here against a dense eigenvalue computation), so
//! the paper's follower mask factor 1 + φᶠ = 1.5 makes the masked observer's
//! coupling fail to be a nonsingular M-matrix: the proposed protocol's
//! exp(ϑ) observer blows up before t = 1 s (long before the attack at 8 s).
//! With φᶠ = 0.1 (1.1 < c*) the same scenario runs cleanly.

use paboc_sim::check::follower_mask_margin;
use paboc_sim::design::design_all;
use paboc_sim::run::{RunConfig, RunStatus, run};
use paboc_sim::scenario::{Protocol, Scenario};

const FIXTURE: &str = include_str!("data/generated_n30_seed1.toml");

fn scenario(phi: f64, beta_min: f64) -> Scenario {
    let mut s = Scenario::from_toml_str(FIXTURE, "generated_n30_seed1.toml").unwrap();
    s.follower_mask.as_mut().unwrap().phi = phi;
    s.beta_min = beta_min;
    s
}

/// 1/ρ(Δ⁻¹Ā) from the dense spectrum (nalgebra), Δ = D̄ + ΣḠ_r.
fn dense_margin(s: &Scenario) -> f64 {
    let g = &s.graph;
    let n = g.n_followers();
    let a = g.abs_adjacency();
    let mut b = nalgebra::DMatrix::zeros(n, n);
    for i in 0..n {
        let pins: f64 = g.pinning_of(i).iter().map(|&(_, p)| p.abs()).sum();
        let d = g.abs_in_degree(i) + pins;
        for j in 0..n {
            b[(i, j)] = a[(i, j)] / d;
        }
    }
    let rho = b
        .complex_eigenvalues()
        .iter()
        .map(|z| z.norm())
        .fold(0.0_f64, f64::max);
    1.0 / rho
}

#[test]
fn paper_mask_outside_the_margin_blows_up_the_observer() {
    let s = scenario(0.5, 0.0);
    let c_dense = dense_margin(&s);
    let m = s.graph.gain_margin(1e-12, 100_000);
    assert!(
        m.lower <= c_dense * (1.0 + 1e-9) && m.upper >= c_dense * (1.0 - 1e-9),
        "{m:?} vs dense {c_dense}"
    );
    assert!((c_dense - 1.1308).abs() < 1e-3, "{c_dense}");
    let mask = s.follower_mask.as_ref().unwrap();
    let item = follower_mask_margin(&s.graph, mask.phi, mask.sigma);
    assert!(!item.holds, "{}", item.detail);
    assert!(
        item.detail.contains("not a nonsingular M-matrix"),
        "{}",
        item.detail
    );

    let designs = design_all(&s).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    cfg.t_end = Some(2.0);
    let r = run(&s, &designs, &cfg).unwrap();
    assert!(
        !matches!(r.summary.status, RunStatus::Completed),
        "{:?}",
        r.summary.status
    );
    assert!(
        r.summary.t_reached < 1.0,
        "stopped at {}",
        r.summary.t_reached
    );
}

#[test]
fn mask_inside_the_margin_runs() {
    let s = scenario(0.1, 0.0);
    let mask = s.follower_mask.as_ref().unwrap();
    let item = follower_mask_margin(&s.graph, mask.phi, mask.sigma);
    assert!(item.holds, "{}", item.detail);
    let designs = design_all(&s).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    cfg.t_end = Some(2.0);
    let r = run(&s, &designs, &cfg).unwrap();
    assert_eq!(r.summary.status, RunStatus::Completed);
}

/// Above `NUMERIC_CHECK_MAX` followers the check decides Lemmas 2 and 4
/// (corrected) from Assumption 1 without dense matrices (a 10⁵-follower
/// check used to abort allocating an 80 GB matrix); between
/// `SPECTRAL_CHECK_MAX` and `NUMERIC_CHECK_MAX` Lemma 2 is certified by sparse
/// LU and W computed; the verdicts agree with the dense analysis on the same
/// kind of graph below the limits.
#[test]
fn large_scenarios_are_checked_without_dense_matrices() {
    use paboc_sim::check::{NUMERIC_CHECK_MAX, SPECTRAL_CHECK_MAX, assumption_report};
    use paboc_sim::generate::generated_scenario;
    let big = generated_scenario(NUMERIC_CHECK_MAX + 500, 4, "big.toml").unwrap();
    let r = assumption_report(&big);
    assert!(
        r.m_matrix.is_none() && r.m_matrix_certificate.is_none() && r.containment_weights.is_none()
    );
    let lemma = |r: &paboc_sim::check::AssumptionReport, tag: &str| {
        r.items
            .iter()
            .find(|i| i.name.starts_with(tag))
            .map(|i| i.holds)
            .unwrap()
    };
    assert!(
        lemma(&r, "Lemma 2") && lemma(&r, "Lemma 4"),
        "{:?}",
        r.items
    );
    assert!(
        r.holds(),
        "{:?}",
        r.items.iter().filter(|i| !i.holds).collect::<Vec<_>>()
    );
    let mid = generated_scenario(SPECTRAL_CHECK_MAX + 200, 4, "mid.toml").unwrap();
    let c = assumption_report(&mid);
    assert!(c.m_matrix.is_none() && c.containment_weights.is_some());
    let cert = c.m_matrix_certificate.as_ref().unwrap();
    assert!(cert.holds() && cert.sum.certifies(), "{cert:?}");
    assert!(
        lemma(&c, "Lemma 2") && lemma(&c, "Lemma 4"),
        "{:?}",
        c.items
    );
    let small = generated_scenario(SPECTRAL_CHECK_MAX - 50, 4, "small.toml").unwrap();
    let d = assumption_report(&small);
    assert!(d.m_matrix.is_some() && d.m_matrix_certificate.is_none());
    assert!(lemma(&d, "Lemma 2") && lemma(&d, "Lemma 4"));
}
