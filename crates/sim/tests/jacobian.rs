//! The fast path's analytic Jacobian ∂f/∂y (closed_loop/kernel/jacobian.rs)
//! agrees entry by entry with central differences of the right-hand side on
//! the paper's loop and on a generated 30-follower loop, both protocols,
//! before and after the attack onset, on perturbed states; its entries lie
//! inside the declared sparsity pattern; it is withheld (finite differences
//! take over) without the fast path or when switched off; and a stiff run
//! with it gives the metrics of a run with finite differences to the
//! integrator's tolerance with fewer right-hand-side evaluations.

use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::design::design_all;
use paboc_sim::generate::generate_scenario;
use paboc_sim::integrate::{Jacobian, OdeSystem};
use paboc_sim::scenario::{Protocol, Scenario};

mod common;
use common::lcg;

/// Central difference of column `c`: (f(y + hₑ) − f(y − hₑ)) / 2h with
/// h = 1e-6·max(1, |y_c|); truncation error O(h²·f‴), rounding
/// O(ε·|f|/h) ≈ 2e-10·|f|.
fn central_column(model: &mut ClosedLoop, t: f64, y: &[f64], c: usize, out: &mut [f64]) {
    let h = 1e-6 * y[c].abs().max(1.0);
    let mut yp = y.to_vec();
    let mut fp = vec![0.0; y.len()];
    let mut fm = vec![0.0; y.len()];
    yp[c] = y[c] + h;
    let hp = yp[c] - y[c];
    model.rhs(t, &yp, &mut fp).unwrap();
    yp[c] = y[c] - h;
    let hm = y[c] - yp[c];
    model.rhs(t, &yp, &mut fm).unwrap();
    for ((o, a), b) in out.iter_mut().zip(&fp).zip(&fm) {
        *o = (a - b) / (hp + hm);
    }
}

fn check(scenario: &Scenario, label: &str) {
    let designs = design_all(scenario).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut model = ClosedLoop::new(scenario, &designs, protocol).unwrap();
        assert!(model.has_analytic_jacobian());
        let dim = model.dim();
        let pattern = model.sparsity().unwrap().clone();
        let lay = model.layout().clone();
        let mut f = vec![0.0; dim];
        let mut col = vec![0.0; dim];
        for (k, &t) in [0.0, 0.3, 7.5, 12.5, 19.9].iter().enumerate() {
            let mut y = model.initial_state().to_vec();
            for (v, p) in y.iter_mut().zip(lcg(dim, 301 + k as u64)) {
                *v += p;
            }
            for i in 0..lay.n_followers {
                y[lay.theta + i] = 1.0 + y[lay.theta + i].abs();
                y[lay.rho + i] = y[lay.rho + i].abs();
            }
            model.rhs(t, &y, &mut f).unwrap();
            let mut dense = Jacobian::zeros(dim);
            model
                .jacobian(t, &y, &mut dense)
                .expect("the fast path offers its Jacobian")
                .unwrap();
            let mut sparse = Jacobian::sparse(&pattern);
            model.jacobian(t, &y, &mut sparse).unwrap().unwrap();
            assert!(
                !sparse.outside_pattern(),
                "{label} {protocol:?}: an analytic entry lies outside the pattern"
            );
            for c in 0..dim {
                central_column(&mut model, t, &y, c, &mut col);
                for r in 0..dim {
                    let a = dense.get(r, c);
                    // Row scale: the derivative and the row's own Jacobian
                    // entries bound both error terms of the difference.
                    let scale = 1.0 + f[r].abs() + col[r].abs();
                    let err = (a - col[r]).abs() / scale;
                    // `<=` is false for NaN, so a non-finite entry fails too.
                    assert!(
                        err <= 1e-6,
                        "{label} {protocol:?} t = {t}: ∂f{r}/∂y{c} analytic {a:e} vs central {:e}",
                        col[r]
                    );
                    assert_eq!(a, sparse.get(r, c), "dense and sparse storage differ");
                }
            }
        }
    }
}

#[test]
fn analytic_jacobian_matches_central_differences_on_the_paper_loop() {
    check(&Scenario::paper(), "paper");
}

#[test]
fn analytic_jacobian_matches_central_differences_on_a_generated_loop() {
    let text = generate_scenario(30, 5);
    let scenario = Scenario::from_toml_str(&text, "generated-30").unwrap();
    check(&scenario, "generated N = 30");
}

#[test]
fn jacobian_is_withheld_without_the_fast_path_or_when_switched_off() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    let mut model = ClosedLoop::new(&scenario, &designs, Protocol::Proposed).unwrap();
    let y = model.initial_state().to_vec();
    let mut jac = Jacobian::zeros(model.dim());
    assert!(model.jacobian(1.0, &y, &mut jac).is_some());
    model.set_analytic_jacobian(false);
    assert!(!model.has_analytic_jacobian());
    assert!(model.jacobian(1.0, &y, &mut jac).is_none());
    model.set_analytic_jacobian(true);
    model.set_fast_path(false);
    assert!(model.jacobian(1.0, &y, &mut jac).is_none());
}

/// The paper's proposed run (ROS34PW2, rtol 1e-6) with the analytic
/// Jacobian and with finite differences: the case-study metrics agree within
/// 1 % (the accuracy test's criterion against a tight run), and the
/// analytic run spends right-hand sides only on ∂f/∂t (one per Jacobian).
#[test]
fn analytic_and_finite_difference_runs_agree() {
    use paboc_sim::run::{RunConfig, run};
    let mut scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    cfg.method = Some(paboc_sim::integrate::Method::Rosenbrock(
        paboc_sim::integrate::RosenbrockScheme::Ros34pw2,
    ));
    let analytic = run(&scenario, &designs, &cfg).unwrap();
    scenario.integrator.analytic_jacobian = false;
    let fd = run(&scenario, &designs, &cfg).unwrap();
    for r in [&analytic, &fd] {
        assert_eq!(r.summary.status.describe(), "completed");
    }
    let (sa, sf) = (
        &analytic.summary.integrator.stats,
        &fd.summary.integrator.stats,
    );
    assert_eq!(
        sa.jacobian_rhs_evals, sa.jacobian_evals,
        "one ∂f/∂t evaluation per Jacobian"
    );
    assert!(
        sf.jacobian_rhs_evals > 5 * sf.jacobian_evals,
        "coloured differences: several per Jacobian"
    );
    let windows = [(5.0, 8.0), (10.0, 20.0)];
    for (t0, t1) in windows {
        let (a, b) = (
            analytic.max_dist(t0, t1).unwrap(),
            fd.max_dist(t0, t1).unwrap(),
        );
        assert!(
            (a - b).abs() <= (0.01 * b.abs()).max(1e-6),
            "max dist [{t0}, {t1}]: analytic {a:e} vs finite differences {b:e}"
        );
    }
}

/// Where the closed form overflows (ϑ = 800: e^{ϑ} is not a finite f64) the
/// analytic Jacobian is withheld, so the integrator differences the checked
/// right-hand side instead of using infinities.
#[test]
fn non_finite_analytic_jacobian_is_withheld() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    let mut model = ClosedLoop::new(&scenario, &designs, Protocol::Proposed).unwrap();
    let lay = model.layout().clone();
    let mut y = model.initial_state().to_vec();
    y[lay.theta] = 800.0;
    y[lay.zeta] = 1.0;
    let mut jac = Jacobian::zeros(model.dim());
    assert!(model.jacobian(1.0, &y, &mut jac).is_none());
    y[lay.theta] = 1.0;
    assert!(model.jacobian(1.0, &y, &mut jac).is_some());
}
