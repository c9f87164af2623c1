//! Scale invariance of the structural tests and the CARE cases of issue 13
//! (rescaled systems, a stabilizing solution without detectability of
//! (A, Q^{1/2}), ill-conditioned U, near violations of Assumption 5).
//!
//! Reference values: the diagonal cases decouple into scalar CAREs
//! 2ap + q − b²p²/u = 0 with the stabilizing root p = u(a + √(a² + b²q/u))/b²;
//! SciPy 1.x `scipy.linalg.solve_continuous_are` returns these roots (it solves
//! both rescaled cases; e.g. for A = diag(1, −1), B = I, Q = diag(0, 1), U = I
//! it returns diag(2, 0.41421356...)).

use nalgebra::{DMatrix, DVector};
use paboc_regulator::{
    RegulatorError, check_detectable, check_rank_condition, check_stabilizable, design_follower,
    rank_condition_margin, solve_care,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence, RngSeed};

fn diag(v: &[f64]) -> DMatrix<f64> {
    DMatrix::from_diagonal(&DVector::from_column_slice(v))
}

/// Stabilizing root of 2ap + q − b²p²/u = 0, p = (a + r)/g with
/// g = b²/u, r = √(a² + gq). For a < 0 that form cancels catastrophically
/// when gq ≪ a² (B = 1e-11: r rounds to |a| and the formula gives 0 instead
/// of q/(2|a|)), so the rationalised p = q/(r − a) is used there.
fn scalar_care(a: f64, b: f64, q: f64, u: f64) -> f64 {
    let g = b * b / u;
    let r = (a * a + g * q).sqrt();
    if a > 0.0 { (a + r) / g } else { q / (r - a) }
}

#[test]
fn stiff_a_with_unit_b_is_stabilizable_and_solves() {
    let a = diag(&[1e10, -1.0]);
    let b = DMatrix::identity(2, 2);
    check_stabilizable(&a, &b).unwrap();
    let sol = solve_care(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(2, 2)).unwrap();
    for (i, &ai) in [1e10, -1.0].iter().enumerate() {
        let want = scalar_care(ai, 1.0, 1.0, 1.0);
        let rel = (sol.p[(i, i)] - want).abs() / want;
        assert!(rel <= 1e-9, "P[{i}{i}] = {} want {want}", sol.p[(i, i)]);
    }
    assert!(sol.closed_loop_abscissa < 0.0);
}

/// B = 1e-11·I: P = diag(≈2e32, ≈0.5). The solver was right all along; the
/// reference formula used to cancel to 0 for the stable mode (see
/// `scalar_care`).
#[test]
fn tiny_b_is_stabilizable_and_solves() {
    let a = diag(&[1e10, -1.0]);
    let b = DMatrix::identity(2, 2) * 1e-11;
    check_stabilizable(&a, &b).unwrap();
    let sol = solve_care(&a, &b, &DMatrix::identity(2, 2), &DMatrix::identity(2, 2)).unwrap();
    for (i, &ai) in [1e10, -1.0].iter().enumerate() {
        let want = scalar_care(ai, 1e-11, 1.0, 1.0);
        let rel = (sol.p[(i, i)] - want).abs() / want;
        assert!(rel <= 1e-8, "P[{i}{i}] = {:e} want {want:e}", sol.p[(i, i)]);
    }
    // Also with a moderate A: the scaled unit case.
    let a2 = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 0.0, -1.0]);
    check_stabilizable(&a2, &b).unwrap();
    let s2 = solve_care(&a2, &b, &DMatrix::identity(2, 2), &DMatrix::identity(2, 2)).unwrap();
    assert!(s2.residual <= 1e-10, "residual {}", s2.residual);
}

#[test]
fn stabilizing_solution_without_detectable_q() {
    // (A, Q^1/2) is not detectable (the unstable mode 1 is not seen by Q),
    // but the Hamiltonian has eigenvalues ±1, ±√2 (none on the axis) and
    // (A, B) is stabilizable: P = diag(2, √2 − 1) (SciPy returns the same).
    let a = diag(&[1.0, -1.0]);
    let b = DMatrix::identity(2, 2);
    let q = diag(&[0.0, 1.0]);
    let sol = solve_care(&a, &b, &q, &DMatrix::identity(2, 2)).unwrap();
    let want = diag(&[2.0, 2f64.sqrt() - 1.0]);
    assert!((&sol.p - &want).norm() <= 1e-12, "P = {}", sol.p);
    assert!((sol.closed_loop_abscissa + 1.0).abs() <= 1e-12);
}

#[test]
fn hamiltonian_axis_eigenvalue_is_the_witness() {
    // A = 0 (scalar), Q = 0: H = [[0, −1], [0, 0]] has the double eigenvalue 0.
    let a = DMatrix::zeros(1, 1);
    let b = DMatrix::identity(1, 1);
    match solve_care(&a, &b, &DMatrix::zeros(1, 1), &DMatrix::identity(1, 1)) {
        Err(RegulatorError::HamiltonianAxisEigenvalue { re, im, .. }) => {
            assert!(re.abs() <= 1e-12 && im.abs() <= 1e-12);
        }
        other => panic!("expected HamiltonianAxisEigenvalue, got {other:?}"),
    }
    // An undamped oscillator with Q = 0: eigenvalues ±i (twice).
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    match solve_care(&a, &b, &DMatrix::zeros(2, 2), &DMatrix::identity(1, 1)) {
        Err(e @ RegulatorError::HamiltonianAxisEigenvalue { .. }) => {
            let RegulatorError::HamiltonianAxisEigenvalue { re, im, .. } = e.clone() else {
                unreachable!()
            };
            assert!(re.abs() <= 1e-6 && (im.abs() - 1.0).abs() <= 1e-6, "{e}");
            assert!(!e.to_string().contains("Some("));
        }
        other => panic!("expected HamiltonianAxisEigenvalue, got {other:?}"),
    }
}

/// A lightly damped oscillator ẋ₁ = −d x₁ + x₂, ẋ₂ = −x₁ − d x₂ + u with Q = 0:
/// P = 0 is the stabilizing solution, the closed loop is A itself (eigenvalues
/// −d ± i) and the Hamiltonian's eigenvalues are ±(−d ± i), relative real part
/// about d. The axis test is decided from the closed loop only when d exceeds
/// AXIS_SUSPECT_RTOL; for smaller d the eigenvalues of H are computed, and
/// only d ≤ AXIS_RTOL is on the axis.
fn damped_oscillator(d: f64) -> Result<paboc_regulator::CareSolution, RegulatorError> {
    let a = DMatrix::from_row_slice(2, 2, &[-d, 1.0, -1.0, -d]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    solve_care(&a, &b, &DMatrix::zeros(2, 2), &DMatrix::identity(1, 1))
}

#[test]
fn lightly_damped_closed_loop_is_decided_by_the_hamiltonian() {
    // d = 1e-3 (above AXIS_SUSPECT_RTOL) and d = 1e-8 (between the two
    // tolerances): solved, P = 0, abscissa −d.
    for d in [1e-3, 1e-8] {
        let sol = damped_oscillator(d).unwrap_or_else(|e| panic!("d = {d}: {e}"));
        assert!(sol.p.norm() <= 1e-9, "d = {d}: P = {}", sol.p);
        assert!(
            (sol.closed_loop_abscissa + d).abs() <= 1e-3 * d,
            "d = {d}: abscissa {}",
            sol.closed_loop_abscissa
        );
    }
    // d = 1e-12 (below AXIS_RTOL): on the axis, whatever the solve does.
    match damped_oscillator(1e-12) {
        Err(RegulatorError::HamiltonianAxisEigenvalue {
            re,
            im,
            relative_real_part,
            tolerance,
        }) => {
            assert!(re.abs() <= 1e-9 && (im.abs() - 1.0).abs() <= 1e-9);
            assert!(relative_real_part <= tolerance);
            assert_eq!(tolerance, paboc_regulator::AXIS_RTOL);
        }
        other => panic!("expected HamiltonianAxisEigenvalue, got {other:?}"),
    }
}

#[test]
fn ill_conditioned_u_is_named() {
    let a = diag(&[-1.0, -2.0]);
    let b = DMatrix::identity(2, 2);
    let u = diag(&[1.0, 1e-300]);
    match solve_care(&a, &b, &DMatrix::identity(2, 2), &u) {
        Err(e @ RegulatorError::IllConditioned { .. }) => {
            let text = e.to_string();
            assert!(text.contains("matrix U is ill-conditioned"), "{text}");
            assert!(
                text.contains("1e300") || text.contains("1e+300") || text.contains("e300"),
                "{text}"
            );
        }
        other => panic!("expected IllConditioned, got {other:?}"),
    }
}

#[test]
fn not_positive_definite_carries_the_eigenvector() {
    let a = diag(&[-1.0, -2.0]);
    let b = DMatrix::identity(2, 2);
    let u = diag(&[1.0, -3.0]);
    match solve_care(&a, &b, &DMatrix::identity(2, 2), &u) {
        Err(RegulatorError::NotPositiveDefinite {
            name,
            min_eigenvalue,
            eigenvector,
        }) => {
            assert_eq!(name, "U");
            assert!((min_eigenvalue + 3.0).abs() <= 1e-12);
            assert!(eigenvector[0].abs() <= 1e-12 && (eigenvector[1].abs() - 1.0).abs() <= 1e-12);
        }
        other => panic!("expected NotPositiveDefinite, got {other:?}"),
    }
    let q = diag(&[1.0, -0.5]);
    match solve_care(&a, &b, &q, &DMatrix::identity(2, 2)) {
        Err(RegulatorError::NotPositiveSemidefinite {
            min_eigenvalue,
            eigenvector,
            ..
        }) => {
            assert!((min_eigenvalue + 0.5).abs() <= 1e-12);
            assert!((eigenvector[1].abs() - 1.0).abs() <= 1e-12);
        }
        other => panic!("expected NotPositiveSemidefinite, got {other:?}"),
    }
}

/// A SISO plant (s − z0)/((s + 1)(s + 2)) in controllable form.
fn plant_with_zero(z0: f64) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
    let b = DMatrix::from_column_slice(2, 1, &[0.0, 1.0]);
    let c = DMatrix::from_row_slice(1, 2, &[-z0, 1.0]);
    (a, b, c)
}

#[test]
fn near_violation_of_assumption_5_is_a_warning() {
    // S = [0] (a constant leader), zero 5e-7 from its eigenvalue 0.
    let (a, b, c) = plant_with_zero(5e-7);
    let s = DMatrix::zeros(1, 1);
    let r = DMatrix::identity(1, 1);
    let near = rank_condition_margin(&a, &b, &c, &s).unwrap();
    assert_eq!(near.len(), 1, "{near:?}");
    assert!((near[0].zero.0 - 5e-7).abs() <= 1e-12, "{near:?}");
    assert!((near[0].distance - 5e-7).abs() <= 1e-12);
    let d = design_follower(
        &a,
        &b,
        &c,
        &s,
        &r,
        &DMatrix::identity(2, 2),
        &DMatrix::identity(1, 1),
    )
    .unwrap();
    assert_eq!(d.warnings.len(), 1);
    let w = &d.warnings[0];
    assert!(w.gamma_norm > 1e6, "{}", w.message);
    assert!(
        w.message.contains("Assumption 5 nearly fails"),
        "{}",
        w.message
    );
    assert!(!w.message.contains("Some("));
    // A zero far away: no warning.
    let (a, b, c) = plant_with_zero(0.5);
    assert!(rank_condition_margin(&a, &b, &c, &s).unwrap().is_empty());
    // A zero exactly at the eigenvalue: the rank condition fails.
    let (a, b, c) = plant_with_zero(0.0);
    assert!(matches!(
        check_rank_condition(&a, &b, &c, &s),
        Err(RegulatorError::RankCondition { .. })
    ));
}

struct SplitMix64(u64);

impl SplitMix64 {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64) * (1.0 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    fn matrix(&mut self, r: usize, c: usize) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.next())
    }
    /// 2^k with k uniform in −e..=e.
    fn pow2(&mut self, e: i32) -> f64 {
        let k = ((self.next() + 1.0) * 0.5 * f64::from(2 * e + 1)).floor() as i32 - e;
        2f64.powi(k.clamp(-e, e))
    }
}

/// A random (A, B), with probability 1/2 an unstable mode hidden from B by a
/// similarity; sometimes A is diagonal (decoupled states).
/// A random pair (A, B) and whether it hides an unstable mode from B (then
/// it is not stabilizable, by construction).
fn random_pair(g: &mut SplitMix64, n: usize) -> (DMatrix<f64>, DMatrix<f64>, bool) {
    let m = 1 + (n / 3);
    let hidden = g.next() > 0.0;
    let diagonal = g.next() > 0.5;
    let mut a = if diagonal {
        DMatrix::from_fn(n, n, |i, j| if i == j { 2.0 * g.next() } else { 0.0 })
    } else {
        g.matrix(n, n)
    };
    let mut b = g.matrix(n, m);
    if hidden {
        // Last state: unstable, not reached by B and not feeding the others.
        for j in 0..n {
            a[(n - 1, j)] = 0.0;
        }
        a[(n - 1, n - 1)] = 0.2 + (g.next() + 1.0);
        for j in 0..m {
            b[(n - 1, j)] = 0.0;
        }
    }
    if !diagonal {
        let t = DMatrix::identity(n, n) + g.matrix(n, n) * (0.3 / (n as f64).sqrt());
        let ti = t.clone().try_inverse().unwrap();
        a = &t * a * &ti;
        b = &t * b;
    }
    (a, b, hidden)
}

fn verdict(a: &DMatrix<f64>, b: &DMatrix<f64>) -> bool {
    check_stabilizable(a, b).is_ok()
}

proptest! {
    #![proptest_config(Config {
        cases: 200,
        rng_seed: RngSeed::Fixed(0x5CA1E),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/proptest-regressions/scale_invariance.txt"
        )))),
        ..Config::default()
    })]
    #[test]
    fn rescaling_never_changes_the_verdict(n in 1usize..=8, seed in any::<u64>()) {
        let mut g = SplitMix64(seed);
        let (a, b, hidden) = random_pair(&mut g, n);
        let v = verdict(&a, &b);
        // A hidden unstable mode is found (the verdict is checked against the
        // construction, not only against itself under rescaling).
        if hidden {
            prop_assert!(!v, "hidden unstable mode not detected");
        }
        // The dual test sees the same verdict on (Aᵀ, Bᵀ).
        prop_assert_eq!(check_detectable(&a.transpose(), &b.transpose()).is_ok(), v);
        for _ in 0..4 {
            // Time scaling α, input scaling (per column), state scaling D (diagonal
            // similarity), each over up to 2^±30 (about 1e±9).
            let alpha = g.pow2(30) * if g.next() > 0.9 { 3.0 } else { 1.0 };
            let d: Vec<f64> = (0..n).map(|_| g.pow2(30)).collect();
            let t: Vec<f64> = (0..b.ncols()).map(|_| g.pow2(30)).collect();
            let a2 = DMatrix::from_fn(n, n, |i, j| alpha * a[(i, j)] * d[i] / d[j]);
            let b2 = DMatrix::from_fn(n, b.ncols(), |i, j| b[(i, j)] * d[i] * t[j]);
            prop_assert_eq!(verdict(&a2, &b2), v, "alpha {} d {:?} t {:?}", alpha, d, t);
        }
    }
}
