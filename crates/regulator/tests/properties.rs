//! Property tests on random systems (fixed proptest seed; the systems themselves
//! come from a SplitMix64 generator seeded by the drawn `seed`).

use nalgebra::{Complex, DMatrix};
use paboc_regulator::{
    RegulatorError, check_detectable, check_stabilizable, design_follower, solve_care,
    solve_regulator_equations,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};

/// Random matrices from the project's seeded generator (entries uniform on [−1, 1)).
struct Gen(paboc_numeric::SplitMix64);

impl Gen {
    fn new(seed: u64) -> Self {
        Self(paboc_numeric::SplitMix64::new(seed))
    }
    fn next(&mut self) -> f64 {
        self.0.range(-1.0, 1.0)
    }
    fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.next())
    }
    /// Symmetric positive definite: MMᵀ/n + I/2.
    fn spd(&mut self, n: usize) -> DMatrix<f64> {
        let m = self.matrix(n, n);
        &m * m.transpose() / n as f64 + DMatrix::identity(n, n) * 0.5
    }
    /// Well-conditioned invertible T = I + 0.4 M / √n (‖0.4 M/√n‖₂ ≲ 0.8 · √(1/3)·2).
    fn similarity(&mut self, n: usize) -> DMatrix<f64> {
        DMatrix::identity(n, n) + self.matrix(n, n) * (0.4 / (n as f64).sqrt())
    }
}

fn config(cases: u32) -> Config {
    Config {
        cases,
        rng_seed: RngSeed::Fixed(0x9A_B0C0),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/proptest-regressions/properties.txt"
        )))),
        ..Config::default()
    }
}

fn is_hurwitz(m: &DMatrix<f64>) -> bool {
    m.complex_eigenvalues().iter().all(|l| l.re < 0.0)
}

fn check_care(n: usize, m: usize, seed: u64) -> Result<(), TestCaseError> {
    let mut g = Gen::new(seed);
    let a = g.matrix(n, n) * (2.0 / (n as f64).sqrt());
    let b = g.matrix(n, m);
    let q = g.spd(n);
    let u = g.spd(m);
    let sol = solve_care(&a, &b, &q, &u).map_err(|e| TestCaseError::fail(e.to_string()))?;
    prop_assert!(sol.residual <= 1e-12, "residual {}", sol.residual);
    let p = &sol.p;
    prop_assert!((p - p.transpose()).norm() <= 1e-13 * p.norm());
    prop_assert!(p.clone().cholesky().is_some(), "P not positive definite");
    let k = -u.clone().cholesky().unwrap().solve(&(b.transpose() * p));
    prop_assert!(is_hurwitz(&(&a + &b * k)), "A + BK not Hurwitz");
    Ok(())
}

proptest! {
    #![proptest_config(config(40))]
    #[test]
    fn care_small(n in 1usize..=12, m in 1usize..=4, seed in any::<u64>()) {
        check_care(n, m, seed)?;
    }
}

proptest! {
    #![proptest_config(config(8))]
    #[test]
    fn care_large(n in 13usize..=40, m in 1usize..=6, seed in any::<u64>()) {
        check_care(n, m, seed)?;
    }
}

proptest! {
    #![proptest_config(config(30))]
    #[test]
    fn regulator_equations(n in 1usize..=20, extra in 0usize..=2, z in 1usize..=3, l in 1usize..=4, seed in any::<u64>()) {
        // m = z + extra ≥ z; random systems satisfy Assumption 5 generically.
        let m = z + extra;
        prop_assume!(n >= z);
        let mut g = Gen::new(seed);
        let a = g.matrix(n, n);
        let b = g.matrix(n, m);
        let c = g.matrix(z, n);
        let s = g.matrix(l, l);
        let r = g.matrix(z, l);
        let sol = solve_regulator_equations(&a, &b, &c, &s, &r)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(sol.residual <= 1e-10, "residual {}", sol.residual);
        prop_assert_eq!(sol.unique, extra == 0);
        let r1 = &a * &sol.pi + &b * &sol.gamma - &sol.pi * &s;
        prop_assert!(r1.norm() <= 1e-9 * (1.0 + sol.pi.norm() + sol.gamma.norm()));
    }
}

/// Block-diagonal system whose last block (a real unstable mode or an unstable
/// complex pair) is not reached by B, then hidden by a similarity transform.
fn hidden_mode(n1: usize, complex: bool, seed: u64) -> (DMatrix<f64>, DMatrix<f64>, Complex<f64>) {
    let mut g = Gen::new(seed);
    let k = if complex { 2 } else { 1 };
    let n = n1 + k;
    let m = 1 + n1 / 3;
    let mut a = DMatrix::zeros(n, n);
    a.view_mut((0, 0), (n1, n1)).copy_from(&g.matrix(n1, n1));
    let re = 0.3 + 0.5 * (g.next() + 1.0);
    let lambda = if complex {
        let im = 1.0 + g.next().abs();
        a[(n1, n1)] = re;
        a[(n1 + 1, n1 + 1)] = re;
        a[(n1, n1 + 1)] = im;
        a[(n1 + 1, n1)] = -im;
        Complex::new(re, im)
    } else {
        a[(n1, n1)] = re;
        Complex::new(re, 0.0)
    };
    let mut b = DMatrix::zeros(n, m);
    b.view_mut((0, 0), (n1, m)).copy_from(&g.matrix(n1, m));
    let t = g.similarity(n);
    let tinv = t.clone().try_inverse().unwrap();
    (&t * a * &tinv, &t * b, lambda)
}

fn close(re: f64, im: f64, l: Complex<f64>) -> bool {
    // A conjugate pair may be reported by either member.
    (re - l.re).abs() <= 1e-6 && (im.abs() - l.im.abs()).abs() <= 1e-6
}

proptest! {
    #![proptest_config(config(30))]
    #[test]
    fn uncontrollable_unstable_mode_is_rejected(n1 in 1usize..=15, complex in any::<bool>(), seed in any::<u64>()) {
        let (a, b, lambda) = hidden_mode(n1, complex, seed);
        let n = a.nrows();
        match check_stabilizable(&a, &b) {
            Err(RegulatorError::NotStabilizable { re, im, rank, needed, .. }) => {
                prop_assert!(close(re, im, lambda), "reported {re}{im:+}i, hidden {lambda}");
                prop_assert_eq!(needed, n);
                prop_assert!(rank < n);
            }
            other => prop_assert!(false, "expected NotStabilizable, got {other:?}"),
        }
        // The Riccati solver refuses before iterating, with the same eigenvalue.
        let q = DMatrix::identity(n, n);
        let u = DMatrix::identity(b.ncols(), b.ncols());
        match solve_care(&a, &b, &q, &u) {
            Err(RegulatorError::NotStabilizable { re, im, .. }) => prop_assert!(close(re, im, lambda)),
            other => prop_assert!(false, "expected NotStabilizable, got {other:?}"),
        }
        // Dual: (Aᵀ, Bᵀ) is not detectable at the same eigenvalue.
        match check_detectable(&a.transpose(), &b.transpose()) {
            Err(RegulatorError::NotDetectable { re, im, .. }) => prop_assert!(close(re, im, lambda)),
            other => prop_assert!(false, "expected NotDetectable, got {other:?}"),
        }
    }
}

#[test]
fn uncontrollable_stable_mode_is_accepted() {
    // A hidden *stable* mode does not violate stabilizability.
    let (mut a, b, _) = hidden_mode(4, false, 7);
    let shift = 3.0;
    for i in 0..a.nrows() {
        a[(i, i)] -= shift; // the hidden mode re − 3 < 0
    }
    assert!(check_stabilizable(&a, &b).is_ok());
}

#[test]
fn undetectable_q_still_has_a_stabilizing_solution() {
    // Q = diag(1, 0) with the unstable mode 0.5 only seen by the zero part:
    // (A, Q^1/2) is not detectable, but the Hamiltonian has no imaginary-axis
    // eigenvalue (±√2, ±0.5), so the stabilizing solution exists:
    // p₁ = −1 + √2 (2ap + q − p² = 0 with a = −1, q = 1), p₂ = 2·0.5 = 1.
    let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, 0.5]);
    let b = DMatrix::identity(2, 2);
    let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, 0.0]);
    let u = DMatrix::identity(2, 2);
    let sol = solve_care(&a, &b, &q, &u).unwrap();
    let want = DMatrix::from_row_slice(2, 2, &[2f64.sqrt() - 1.0, 0.0, 0.0, 1.0]);
    assert!((&sol.p - want).norm() <= 1e-12, "P = {}", sol.p);
    assert!(sol.closed_loop_abscissa < 0.0);
}

#[test]
fn rank_condition_failure_names_lambda() {
    // A transmission zero of (A, B, C) at λ = j√2 (an eigenvalue of S):
    // scalar plant with B = 0 → rank [[A − λI, 0], [C, 0]] = 1 < n + z = 2.
    let a = DMatrix::from_element(1, 1, -1.0);
    let b = DMatrix::zeros(1, 1);
    let c = DMatrix::from_element(1, 1, 1.0);
    let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
    let r = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
    match solve_regulator_equations(&a, &b, &c, &s, &r) {
        Err(RegulatorError::RankCondition {
            re,
            im,
            rank,
            needed,
            ..
        }) => {
            assert!(re.abs() < 1e-12 && (im.abs() - 2f64.sqrt()).abs() < 1e-12);
            assert_eq!((rank, needed), (1, 2));
        }
        other => panic!("expected RankCondition, got {other:?}"),
    }
}

#[test]
fn shape_errors_name_the_matrix() {
    let a = DMatrix::identity(3, 3) * -1.0;
    let b = DMatrix::zeros(2, 1);
    match solve_care(&a, &b, &DMatrix::identity(3, 3), &DMatrix::identity(1, 1)) {
        Err(RegulatorError::Shape {
            name,
            expected_rows,
            found_rows,
            ..
        }) => {
            assert_eq!((name, expected_rows, found_rows), ("B", 3, 2));
        }
        other => panic!("expected Shape, got {other:?}"),
    }
    let q = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
    let a2 = DMatrix::identity(2, 2);
    let b2 = DMatrix::identity(2, 2);
    assert!(matches!(
        solve_care(&a2, &b2, &q, &DMatrix::identity(2, 2)),
        Err(RegulatorError::NotSymmetric { name: "Q", .. })
    ));
    let u = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
    assert!(matches!(
        solve_care(&a2, &b2, &DMatrix::identity(2, 2), &u),
        Err(RegulatorError::NotPositiveDefinite { name: "U", .. })
    ));
    let mut nan = DMatrix::identity(2, 2);
    nan[(1, 0)] = f64::NAN;
    assert!(matches!(
        solve_care(
            &nan,
            &b2,
            &DMatrix::identity(2, 2),
            &DMatrix::identity(2, 2)
        ),
        Err(RegulatorError::NonFinite {
            name: "A",
            row: 1,
            col: 0,
            ..
        })
    ));
}

#[test]
fn non_unique_regulator_solution_is_minimum_norm() {
    // m = 2 > z = 1: a family of solutions. The minimum-norm one is orthogonal to
    // the null space of the vectorised operator, built here independently with
    // nalgebra's Kronecker product.
    let mut g = Gen::new(11);
    let (n, m, z, l) = (3, 2, 1, 2);
    let a = g.matrix(n, n);
    let b = g.matrix(n, m);
    let c = g.matrix(z, n);
    let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
    let r = g.matrix(z, l);
    let sol = solve_regulator_equations(&a, &b, &c, &s, &r).unwrap();
    assert!(!sol.unique);
    assert!(sol.residual <= 1e-12);
    let il = DMatrix::<f64>::identity(l, l);
    let top_left = il.kronecker(&a) - s.transpose().kronecker(&DMatrix::<f64>::identity(n, n));
    let mut op = DMatrix::<f64>::zeros((n + z) * l, (n + m) * l);
    op.view_mut((0, 0), (n * l, n * l)).copy_from(&top_left);
    op.view_mut((0, n * l), (n * l, m * l))
        .copy_from(&il.kronecker(&b));
    op.view_mut((n * l, 0), (z * l, n * l))
        .copy_from(&il.kronecker(&c));
    let mut x = sol.pi.as_slice().to_vec();
    x.extend_from_slice(sol.gamma.as_slice());
    let x = nalgebra::DVector::from_vec(x);
    // Null space: right singular vectors of opᵀop with zero eigenvalue.
    let eig = (op.transpose() * &op).symmetric_eigen();
    let mut null_dims = 0;
    for (k, &ev) in eig.eigenvalues.iter().enumerate() {
        if ev.abs() <= 1e-10 * eig.eigenvalues.amax() {
            null_dims += 1;
            let v = eig.eigenvectors.column(k);
            assert!(v.dot(&x).abs() <= 1e-10 * x.norm(), "not minimum norm");
        }
    }
    assert_eq!(null_dims, (m - z) * l);
    // The design routine still works (K, H from the minimum-norm Π, Γ).
    let d = design_follower(
        &a,
        &b,
        &c,
        &s,
        &r,
        &DMatrix::identity(n, n),
        &DMatrix::identity(m, m),
    )
    .unwrap();
    assert!(!d.regulator_unique);
    assert!(d.closed_loop_eigenvalues.iter().all(|&(re, _)| re < 0.0));
}
