//! The ILU(0)-preconditioned GMRES solver ([`IluGmres`]) solves `(shift·I − J)x = b` to its
//! residual tolerance on random sparse patterns (with and without structural diagonals, and
//! on a dense Jacobian), agrees with the direct LU, refactors on the same structure, reports
//! a solve that misses its budget as NaN (counted), and drives a stiff Rosenbrock run to the
//! result of the sparse direct LU.

use std::ops::ControlFlow;

use paboc_numeric::SplitMix64;
use paboc_ode::{
    DenseLu, IluGmres, Jacobian, LinearSolver, Method, OdeSystem, Options, Outcome,
    RosenbrockScheme, Solver, SparseLu, SparsityPattern,
};

fn random_pattern(n: usize, per_row: usize, seed: u64, diag: bool) -> SparsityPattern {
    let mut g = SplitMix64::new(seed);
    let mut entries = Vec::new();
    for r in 0..n {
        for _ in 0..per_row {
            let c = ((g.range(0.0, 1.0) * n as f64) as usize).min(n - 1);
            entries.push((r, c));
        }
        if diag && r % 3 != 0 {
            entries.push((r, r));
        }
    }
    SparsityPattern::from_entries(n, entries).unwrap()
}

fn residual(jac: &Jacobian, shift: f64, x: &[f64], b: &[f64]) -> f64 {
    let m = jac.to_dense();
    let n = b.len();
    let mut worst = 0.0_f64;
    for i in 0..n {
        let mut r = shift * x[i] - b[i];
        for j in 0..n {
            r -= m[(i, j)] * x[j];
        }
        worst = worst.max(r * r);
    }
    worst.sqrt()
}

#[test]
fn gmres_matches_direct_lu_on_random_sparse_matrices() {
    for (k, n) in [1usize, 2, 9, 60, 300].into_iter().enumerate() {
        for diag in [true, false] {
            let pattern = random_pattern(n, 3, 11 + k as u64, diag);
            let mut g = SplitMix64::new(100 + k as u64);
            let mut jac = Jacobian::sparse(&pattern);
            let mut dense = Jacobian::zeros(n);
            for c in 0..n {
                for &r in pattern.column(c) {
                    let v = g.range(-3.0, 3.0);
                    jac.set(r, c, v);
                    dense.set(r, c, v);
                }
            }
            // A shift a stiff step would use: well above the Jacobian's row sums.
            let shift = 12.0;
            let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.5).collect();
            let bn = b.iter().map(|v| v * v).sum::<f64>().sqrt();
            let mut it = IluGmres::new();
            it.factor(&jac, shift).unwrap();
            let mut x = b.clone();
            it.solve_in_place(&mut x);
            let res = residual(&jac, shift, &x, &b);
            // Tolerance 1e-10 on the recurrence; the true residual is checked by the solver
            // too, so allow rounding on top of it (scaled with n).
            assert!(
                res <= 1e-10 * bn + 1e-14 * n as f64 * bn,
                "n = {n}, diag {diag}: residual {res:e} of ‖b‖ = {bn:e}"
            );
            let mut lu = DenseLu::new();
            lu.factor(&dense, shift).unwrap();
            let mut xd = b.clone();
            lu.solve_in_place(&mut xd);
            for (a, d) in x.iter().zip(&xd) {
                assert!(
                    (a - d).abs() <= 1e-8 * (1.0 + d.abs()),
                    "n = {n}: {a} vs {d}"
                );
            }
            // The dense storage path gives the same solution.
            let mut itd = IluGmres::new();
            itd.factor(&dense, shift).unwrap();
            let mut x2 = b.clone();
            itd.solve_in_place(&mut x2);
            for (a, d) in x2.iter().zip(&xd) {
                assert!((a - d).abs() <= 1e-8 * (1.0 + d.abs()));
            }
            // Refactoring new values on the same structure.
            jac.fill_zero();
            it.factor(&jac, 4.0).unwrap();
            let mut x3 = b.clone();
            it.solve_in_place(&mut x3);
            for (a, bb) in x3.iter().zip(&b) {
                assert!((a - bb / 4.0).abs() <= 1e-13 * (1.0 + bb.abs()));
            }
            assert_eq!(it.failures(), 0);
        }
    }
}

#[test]
fn budget_miss_is_nan_and_counted_and_singular_pivot_is_an_error() {
    // A 1-iteration budget on a matrix that needs more.
    let n = 50;
    let pattern = random_pattern(n, 4, 5, true);
    let mut g = SplitMix64::new(9);
    let mut jac = Jacobian::sparse(&pattern);
    for c in 0..n {
        for &r in pattern.column(c) {
            jac.set(r, c, g.range(-3.0, 3.0));
        }
    }
    let mut it = IluGmres::new().restart(1, 1);
    it.factor(&jac, 3.0).unwrap();
    let mut x = vec![1.0; n];
    it.solve_in_place(&mut x);
    assert!(x.iter().all(|v| v.is_nan()));
    assert_eq!(it.failures(), 1);
    assert_eq!(it.solves(), 1);
    // shift·I − J = 0: a zero pivot.
    let diag = SparsityPattern::from_entries(2, [(0, 0), (1, 1)]).unwrap();
    let mut j2 = Jacobian::sparse(&diag);
    j2.set(0, 0, 1.0);
    j2.set(1, 1, 1.0);
    assert!(IluGmres::new().factor(&j2, 1.0).is_err());
    assert!(IluGmres::new().factor(&j2, f64::NAN).is_err());
}

/// A stiff reaction–diffusion chain with random long-range couplings (a pattern whose
/// direct LU fills): Rosenbrock with IluGmres follows the sparse-direct run to the
/// integrator's tolerance.
struct Chain {
    pattern: SparsityPattern,
    weights: Vec<(usize, usize, f64)>,
}

impl Chain {
    fn new(n: usize) -> Self {
        let mut g = SplitMix64::new(77);
        let mut weights = Vec::new();
        let mut entries = Vec::new();
        for i in 0..n {
            entries.push((i, i));
            for j in [i.wrapping_sub(1), i + 1] {
                if j < n {
                    entries.push((i, j));
                    weights.push((i, j, 400.0));
                }
            }
            let j = ((g.range(0.0, 1.0) * n as f64) as usize).min(n - 1);
            entries.push((i, j));
            weights.push((i, j, g.range(-2.0, 2.0)));
        }
        Self {
            pattern: SparsityPattern::from_entries(n, entries).unwrap(),
            weights,
        }
    }
}

impl OdeSystem for Chain {
    type Error = std::convert::Infallible;
    fn dim(&self) -> usize {
        self.pattern.dim()
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
        for (d, &v) in dy.iter_mut().zip(y) {
            *d = -1000.0 * v - v * v * v;
        }
        for &(i, j, w) in &self.weights {
            dy[i] += w * (y[j] - y[i]).tanh();
        }
        Ok(())
    }
    fn sparsity(&self) -> Option<&SparsityPattern> {
        Some(&self.pattern)
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// `Chain::new(800)` from y₀ = sin(0.05 i) to `t_end` with `method` (rtol 1e-7, atol 1e-10),
/// once with `IluGmres` and once with the sparse LU: the two solutions, the largest
/// |y| of the direct one and the largest difference between them.
fn gmres_vs_sparse_lu(method: Method, t_end: f64) -> (Outcome<std::convert::Infallible>, f64, f64) {
    let n = 800;
    let opts = Options::builder().rtol(1e-7).atol(1e-10).build().unwrap();
    let y0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
    let mut krylov = Solver::with_linear_solver(method, n, &opts, IluGmres::new()).unwrap();
    let mut direct = Solver::with_linear_solver(method, n, &opts, SparseLu::new()).unwrap();
    let go = |_: f64, _: &[f64]| ControlFlow::Continue(());
    let a = krylov.run(&mut Chain::new(n), 0.0, t_end, &y0, go).unwrap();
    let b = direct.run(&mut Chain::new(n), 0.0, t_end, &y0, go).unwrap();
    assert!(a.status.is_completed() && b.status.is_completed());
    let scale = b.y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let d =
        a.y.iter()
            .zip(&b.y)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
    (a, scale, d)
}

#[test]
fn rosenbrock_with_gmres_matches_sparse_lu() {
    let (_, scale, d) = gmres_vs_sparse_lu(Method::Rosenbrock(RosenbrockScheme::Ros34pw2), 0.05);
    // Both runs carry errors of order rtol·|y|; their difference is bounded by that.
    assert!(
        d <= 1e-6 * scale.max(1e-12),
        "difference {d:e} (scale {scale:e})"
    );
}

#[test]
fn auto_choice_by_dimension_and_names_round_trip() {
    use paboc_ode::{AutoLu, LinearChoice};
    assert_eq!(AutoLu::for_dim(AutoLu::SPARSE_FROM - 1).name(), "dense");
    assert_eq!(AutoLu::for_dim(AutoLu::SPARSE_FROM).name(), "sparse-lu");
    assert_eq!(AutoLu::for_dim(AutoLu::GMRES_FROM - 1).name(), "sparse-lu");
    assert_eq!(AutoLu::for_dim(AutoLu::GMRES_FROM).name(), "gmres");
    for c in [
        LinearChoice::Auto,
        LinearChoice::Dense,
        LinearChoice::SparseLu,
        LinearChoice::Gmres,
    ] {
        assert_eq!(LinearChoice::from_name(c.name()), Some(c));
    }
    assert_eq!(LinearChoice::from_name("lu"), None);
    assert_eq!(AutoLu::choose(LinearChoice::Gmres, 3).name(), "gmres");
    assert_eq!(
        AutoLu::choose(LinearChoice::Dense, 10_000_000).name(),
        "dense"
    );
}

/// The inexact solve (`solve_in_place_to`): with a loose weighted tolerance GMRES stops
/// earlier than at its relative 1e-10, and the weighted RMS residual it returns meets the
/// bound asked for; with tolerance 0 (or unusable weights) it is the full solve.
#[test]
fn inexact_solve_meets_its_weighted_residual_bound() {
    let n = 400;
    let pattern = random_pattern(n, 6, 23, true);
    let mut g = SplitMix64::new(31);
    let mut jac = Jacobian::sparse(&pattern);
    for c in 0..n {
        for &r in pattern.column(c) {
            jac.set(r, c, g.range(-3.0, 3.0));
        }
    }
    let shift = 9.0;
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.91).cos()).collect();
    let weights: Vec<f64> = (0..n).map(|i| 1.0 + 1e3 * ((i % 7) as f64)).collect();
    let wrms = |x: &[f64]| {
        let m = jac.to_dense();
        let mut s = 0.0;
        for i in 0..n {
            let mut r = b[i] - shift * x[i];
            for j in 0..n {
                r += m[(i, j)] * x[j];
            }
            s += (weights[i] * r) * (weights[i] * r);
        }
        (s / n as f64).sqrt()
    };
    let mut full = IluGmres::new();
    full.factor(&jac, shift).unwrap();
    let mut x_full = b.clone();
    full.solve_in_place(&mut x_full);
    let it_full = full.iterations();
    assert!(
        it_full >= 3,
        "the test matrix should need several iterations: {it_full}"
    );
    let r_full = wrms(&x_full);
    for frac in [1e-1, 1e-3] {
        let tol = frac * wrms(&vec![0.0; n]);
        let mut loose = IluGmres::new();
        loose.factor(&jac, shift).unwrap();
        let mut x = b.clone();
        loose.solve_in_place_to(&mut x, &weights, tol);
        let r = wrms(&x);
        assert!(
            r <= tol * (1.0 + 1e-9),
            "frac {frac}: residual {r:e} > {tol:e}"
        );
        assert!(
            loose.iterations() < it_full,
            "frac {frac}: {} iterations, the full solve took {it_full}",
            loose.iterations()
        );
        assert_eq!(loose.failures(), 0);
    }
    // Weights that cannot be used: the unweighted full solve, bit for bit.
    for w in [vec![0.0; n], vec![1.0; 3], vec![f64::NAN; n]] {
        let mut s = IluGmres::new();
        s.factor(&jac, shift).unwrap();
        let mut x = b.clone();
        s.solve_in_place_to(&mut x, &w, 1.0);
        assert_eq!(x, x_full);
    }
    // Tolerance 0: the weighted system to the relative 1e-10, the same solution.
    let mut s = IluGmres::new();
    s.factor(&jac, shift).unwrap();
    let mut x = b.clone();
    s.solve_in_place_to(&mut x, &weights, 0.0);
    for (a, f) in x.iter().zip(&x_full) {
        assert!((a - f).abs() <= 1e-8 * (1.0 + f.abs()), "{a} vs {f}");
    }
    assert!(r_full.is_finite());
    // A direct solver ignores the tolerance: the exact answer.
    let mut lu = SparseLu::new();
    lu.factor(&jac, shift).unwrap();
    let mut x_lu = b.clone();
    lu.solve_in_place_to(&mut x_lu, &weights, 1e6);
    let mut x_lu2 = b.clone();
    lu.solve_in_place(&mut x_lu2);
    assert_eq!(x_lu, x_lu2);
}

/// BDF, whose Newton iteration asks GMRES only for an inexact solve, follows the run with
/// the sparse direct LU to the integrator's tolerance.
#[test]
fn bdf_with_inexact_gmres_matches_sparse_lu() {
    let (a, scale, d) = gmres_vs_sparse_lu(Method::Bdf, 0.003);
    assert!(a.stats.linear_iterations > 0 && a.stats.linear_failures == 0);
    // At t = 0.003 the states are still O(0.1) (decay rate 1000): both runs carry
    // errors of order rtol·|y| + atol, and so does their difference.
    assert!(scale > 0.01, "scale {scale:e}");
    assert!(
        d <= 1e-5 * scale + 1e-9,
        "difference {d:e} (scale {scale:e})"
    );
}
