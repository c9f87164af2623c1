//! LTI follower and exosystem: hand-computed values for the paper's follower
//! types (paper.md table), validation errors, and exp(S t) against the closed
//! form.

use nalgebra::DMatrix;
use paboc_plant::{Dims, Dynamics, Exosystem, LtiFollower, PlantError};

fn follower_12() -> LtiFollower {
    LtiFollower::new(
        DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]),
        DMatrix::identity(2, 2),
        DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]),
    )
    .unwrap()
}

fn follower_34() -> LtiFollower {
    LtiFollower::new(
        DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -2.0]),
        DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]),
        DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.5, 1.0]),
    )
    .unwrap()
}

fn follower_56() -> LtiFollower {
    LtiFollower::new(
        DMatrix::from_diagonal(&nalgebra::DVector::from_column_slice(&[-1.0, -2.0, -3.0])),
        DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 1.0, 0.0]),
        DMatrix::from_row_slice(2, 3, &[1.0, 0.0, -1.0, 0.0, 1.0, 1.0]),
    )
    .unwrap()
}

fn leader() -> Exosystem {
    Exosystem::new(
        DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]),
        DMatrix::identity(2, 2),
    )
    .unwrap()
}

fn assert_close(got: &[f64], want: &[f64], tol: f64) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!((g - w).abs() <= tol, "entry {i}: got {g}, want {w}");
    }
}

#[test]
fn follower_1_2_derivative_and_output() {
    let f = follower_12();
    assert_eq!(
        f.dims(),
        Dims {
            states: 2,
            inputs: 2,
            outputs: 2
        }
    );
    // x = [1, −1], u = [0.5, 2]: Ax = [−3, 3], Bu = u. The buffer's old
    // contents (NaN here) must not leak into the result.
    let mut dx = [f64::NAN; 2];
    f.derivative(0.0, &[1.0, -1.0], &[0.5, 2.0], &mut dx);
    assert_close(&dx, &[-2.5, 5.0], 1e-15);
    let mut y = [f64::NAN; 2];
    f.output(&[1.0, -1.0], &mut y);
    assert_close(&y, &[-0.5, 0.5], 1e-15);
}

#[test]
fn follower_3_4_derivative_output_and_attacked_input() {
    let f = follower_34();
    // x = [2, 1], u = [1, −2]: Ax = [−2, −2], Bu = [−1.5, 0].
    let mut dx = [0.0; 2];
    f.derivative(3.0, &[2.0, 1.0], &[1.0, -2.0], &mut dx);
    assert_close(&dx, &[-3.5, -2.0], 1e-15);
    // γ = [0.5, 1]: B(u + γ) = B[1.5, −1] = [−0.25, 1].
    f.derivative_attacked(&[2.0, 1.0], &[1.0, -2.0], &[0.5, 1.0], &mut dx);
    assert_close(&dx, &[-2.25, -1.0], 1e-15);
    let mut y = [0.0; 2];
    f.output(&[2.0, 1.0], &mut y);
    assert_close(&y, &[2.5, 2.0], 1e-15);
}

#[test]
fn follower_5_6_derivative_output_and_jacobian() {
    let f = follower_56();
    assert_eq!((f.n_states(), f.n_inputs(), f.n_outputs()), (3, 2, 2));
    // x = [1, 1, −1], u = [2, −1]: Ax = [−1, −2, 3], Bu = [2, −1, 2].
    let mut dx = [0.0; 3];
    f.derivative(0.0, &[1.0, 1.0, -1.0], &[2.0, -1.0], &mut dx);
    assert_close(&dx, &[1.0, -3.0, 5.0], 1e-15);
    let mut y = [0.0; 2];
    f.output(&[1.0, 1.0, -1.0], &mut y);
    assert_close(&y, &[2.0, 0.0], 1e-15);
    let mut jac = [0.0; 9];
    assert!(f.state_jacobian(0.0, &[0.0; 3], &[0.0; 2], &mut jac));
    assert_close(&jac, &[-1.0, 0.0, 0.0, 0.0, -2.0, 0.0, 0.0, 0.0, -3.0], 0.0);
    // Row-major layout on a non-symmetric A.
    let mut jac2 = [0.0; 4];
    assert!(follower_12().state_jacobian(0.0, &[0.0; 2], &[0.0; 2], &mut jac2));
    assert_close(&jac2, &[-2.0, 1.0, 0.0, -3.0], 0.0);
}

#[test]
fn works_as_trait_object() {
    let plants: Vec<Box<dyn Dynamics>> = vec![Box::new(follower_12()), Box::new(leader())];
    let mut dx = [0.0; 2];
    plants[1].derivative(0.0, &[1.0, 0.5], &[], &mut dx);
    // S x = [−2·0.5, 1].
    assert_close(&dx, &[-1.0, 1.0], 1e-15);
    assert_eq!(plants[1].n_inputs(), 0);
    let mut y = [0.0; 2];
    plants[1].output(&[1.0, 0.5], &mut y);
    assert_close(&y, &[1.0, 0.5], 0.0);
}

#[test]
fn shape_errors_name_the_matrix() {
    let e = LtiFollower::new(
        DMatrix::zeros(2, 3),
        DMatrix::zeros(2, 1),
        DMatrix::zeros(1, 2),
    )
    .unwrap_err();
    assert!(matches!(
        e,
        PlantError::Shape {
            matrix: "A",
            rows: 2,
            cols: 3,
            ..
        }
    ));
    let e = LtiFollower::new(
        DMatrix::zeros(2, 2),
        DMatrix::zeros(3, 1),
        DMatrix::zeros(1, 2),
    )
    .unwrap_err();
    assert!(matches!(
        e,
        PlantError::Shape {
            matrix: "B",
            rows: 3,
            cols: 1,
            ..
        }
    ));
    assert!(e.to_string().contains("expected 2 × m"), "{e}");
    // (shape of A, B, C) → the matrix named in the error.
    for (a, b, c, name) in [
        ((2, 2), (2, 1), (1, 3), "C"),
        ((0, 0), (0, 1), (1, 0), "A"),
        ((2, 2), (2, 0), (1, 2), "B"),
    ] {
        let z = |(rows, cols): (usize, usize)| DMatrix::zeros(rows, cols);
        let e = LtiFollower::new(z(a), z(b), z(c)).unwrap_err();
        assert!(
            matches!(e, PlantError::Shape { matrix, .. } if matrix == name),
            "{name}: {e}"
        );
    }
    let e = Exosystem::new(DMatrix::zeros(2, 2), DMatrix::zeros(2, 3)).unwrap_err();
    assert!(matches!(e, PlantError::Shape { matrix: "R", .. }));
}

#[test]
fn non_finite_entries_rejected() {
    let mut b = DMatrix::identity(2, 2);
    b[(1, 0)] = f64::NAN;
    let e = LtiFollower::new(DMatrix::identity(2, 2), b, DMatrix::identity(2, 2)).unwrap_err();
    assert!(matches!(
        e,
        PlantError::NonFiniteMatrix {
            matrix: "B",
            row: 1,
            col: 0,
            ..
        }
    ));
    let mut s = DMatrix::identity(2, 2);
    s[(0, 1)] = f64::INFINITY;
    let e = Exosystem::new(s, DMatrix::identity(2, 2)).unwrap_err();
    assert!(matches!(e, PlantError::NonFiniteMatrix { matrix: "S", .. }));
}

/// x(t) = [x1 cos(√2 t) − √2 x2 sin(√2 t), x1 sin(√2 t)/√2 + x2 cos(√2 t)]
/// solves ẋ1 = −2 x2, ẋ2 = x1 with x(0) = [x1, x2].
fn closed_form(t: f64, x0: [f64; 2]) -> [f64; 2] {
    let w = 2f64.sqrt();
    let (s, c) = (w * t).sin_cos();
    [x0[0] * c - w * x0[1] * s, x0[0] * s / w + x0[1] * c]
}

#[test]
fn exosystem_state_at_matches_closed_form() {
    let l = leader();
    // The paper's three leader initial states, over the 20 s horizon and beyond.
    for x0 in [[1.0, 0.0], [0.0, 1.2], [-0.8, 0.6]] {
        for &t in &[0.0, 0.1, 1.0, 7.99, 8.0, 13.0, 20.0, -3.0, 100.0] {
            let mut x = [0.0; 2];
            l.state_at(t, &x0, &mut x).unwrap();
            let want = closed_form(t, x0);
            // Relative accuracy of the Padé exponential ≈ ε·‖S t‖₁ (≤ 200 here).
            assert_close(&x, &want, 1e-12 * (1.0 + t.abs()));
        }
    }
}

#[test]
fn exosystem_state_at_is_consistent_with_its_derivative() {
    // Central difference of state_at against derivative(): residual O(h²).
    let l = leader();
    let x0 = [-0.8, 0.6];
    let (t, h) = (2.5, 1e-5);
    let (mut xp, mut xm, mut x, mut dx) = ([0.0; 2], [0.0; 2], [0.0; 2], [0.0; 2]);
    l.state_at(t + h, &x0, &mut xp).unwrap();
    l.state_at(t - h, &x0, &mut xm).unwrap();
    l.state_at(t, &x0, &mut x).unwrap();
    l.derivative(t, &x, &[], &mut dx);
    for i in 0..2 {
        let fd = (xp[i] - xm[i]) / (2.0 * h);
        assert!(
            (fd - dx[i]).abs() < 1e-8,
            "component {i}: {fd} vs {}",
            dx[i]
        );
    }
}

#[test]
fn exosystem_state_at_errors() {
    let l = leader();
    let mut out = [0.0; 2];
    assert!(matches!(
        l.state_at(1.0, &[1.0], &mut out),
        Err(PlantError::Dimension {
            what: "x0",
            expected: 2,
            got: 1
        })
    ));
    assert!(matches!(
        l.state_at(1.0, &[1.0, 0.0], &mut [0.0; 3]),
        Err(PlantError::Dimension { what: "out", .. })
    ));
    assert!(matches!(
        l.state_at(f64::NAN, &[1.0, 0.0], &mut out),
        Err(PlantError::InvalidTime { .. })
    ));
    assert!(matches!(
        l.state_at(1.0, &[f64::INFINITY, 0.0], &mut out),
        Err(PlantError::NonFiniteVector {
            what: "x0",
            index: 0,
            ..
        })
    ));
    assert!(matches!(
        l.state_at(1e7, &[1.0, 0.0], &mut out),
        Err(PlantError::ExpArgumentTooLarge { .. })
    ));
    // An unstable generator overflows: reported, not returned as inf.
    let unstable = Exosystem::new(
        DMatrix::from_row_slice(1, 1, &[800.0]),
        DMatrix::from_row_slice(1, 1, &[1.0]),
    )
    .unwrap();
    assert!(matches!(
        unstable.state_at(1.0, &[1.0], &mut [0.0]),
        Err(PlantError::NonFiniteResult { .. })
    ));
    let mut one = [0.0];
    unstable.state_at(0.5, &[1.0], &mut one).unwrap();
    assert!((one[0] / 400f64.exp() - 1.0).abs() < 1e-13);
}
