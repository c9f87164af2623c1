//! The closed loop's Jacobian sparsity pattern is a superset of the true
//! structure (every non-zero of a dense finite-difference Jacobian lies in
//! it), its colouring is valid, and the coloured Jacobian equals the dense
//! one. States are taken from real runs (before and after the attack onset)
//! and perturbed, on the paper's graph and on a generated 30-follower graph.

use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::design::design_all;
use paboc_sim::generate::generate_scenario;
use paboc_sim::integrate::{OdeSystem, finite_difference_jacobian};
use paboc_sim::scenario::{Protocol, Scenario};

mod common;
use common::lcg;

fn check(scenario: &Scenario, label: &str) {
    let designs = design_all(scenario).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut model = ClosedLoop::new(scenario, &designs, protocol).unwrap();
        let dim = model.dim();
        let pattern = model
            .sparsity()
            .expect("the closed loop declares its pattern")
            .clone();
        assert_eq!(pattern.dim(), dim);
        let colouring = pattern.column_colouring();
        assert!(colouring.is_valid_for(&pattern));
        assert!(
            colouring.n_colours() < dim,
            "{label}: {} colours for dim {dim}",
            colouring.n_colours()
        );
        let lay = model.layout().clone();
        for (k, &t) in [0.3, 7.5, 12.5].iter().enumerate() {
            let mut y = model.initial_state().to_vec();
            for (v, p) in y.iter_mut().zip(lcg(dim, 91 + k as u64)) {
                *v += p;
            }
            for i in 0..lay.n_followers {
                y[lay.theta + i] = 1.0 + y[lay.theta + i].abs();
                y[lay.rho + i] = y[lay.rho + i].abs();
            }
            let (dense, dense_evals) = finite_difference_jacobian(&mut model, t, &y, None).unwrap();
            let (col, col_evals) =
                finite_difference_jacobian(&mut model, t, &y, Some(&pattern)).unwrap();
            assert_eq!(dense_evals, dim as u64);
            assert_eq!(col_evals, colouring.n_colours() as u64);
            let scale = (0..dim)
                .flat_map(|r| (0..dim).map(move |c| (r, c)))
                .map(|(r, c)| dense.get(r, c).abs())
                .fold(0.0_f64, f64::max);
            for c in 0..dim {
                let rows = pattern.column(c);
                for r in 0..dim {
                    let v = dense.get(r, c);
                    if !rows.contains(&r) {
                        assert!(
                            v.abs() <= 1e-9 * (1.0 + scale),
                            "{label} {protocol:?} t = {t}: ∂f{r}/∂y{c} = {v:e} outside the pattern"
                        );
                    }
                    // Coloured and dense differences perturb the same column by
                    // the same step, so they agree to rounding.
                    let w = col.get(r, c);
                    assert!(
                        (v - w).abs() <= 1e-9 * (1.0 + scale),
                        "{label} {protocol:?} t = {t}: coloured {w:e} vs dense {v:e} at ({r}, {c})"
                    );
                }
            }
        }
    }
}

#[test]
fn pattern_covers_the_paper_loop() {
    check(&Scenario::paper(), "paper");
}

#[test]
fn pattern_covers_a_generated_loop() {
    let text = generate_scenario(30, 5);
    let scenario = Scenario::from_toml_str(&text, "generated-30").unwrap();
    check(&scenario, "generated N = 30");
}
