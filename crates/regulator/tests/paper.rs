//! The paper's design table (as printed, to two decimals).

use nalgebra::DMatrix;

/// Row-major literal to matrix.
fn mat<const R: usize, const C: usize>(rows: [[f64; C]; R]) -> DMatrix<f64> {
    DMatrix::from_fn(R, C, |i, j| rows[i][j])
}
use paboc_regulator::{FollowerDesign, design_follower};

fn s() -> DMatrix<f64> {
    mat([[0.0, -2.0], [1.0, 0.0]])
}

/// The case study's design of a follower (A, B, C) against the leaders' S, R = I,
/// with Q = 3I and U = I.
fn design(a: DMatrix<f64>, b: DMatrix<f64>, c: DMatrix<f64>) -> FollowerDesign {
    let (n, m) = (a.nrows(), b.ncols());
    design_follower(
        &a,
        &b,
        &c,
        &s(),
        &DMatrix::identity(2, 2),
        &(DMatrix::identity(n, n) * 3.0),
        &DMatrix::identity(m, m),
    )
    .unwrap()
}

/// Followers 1 and 2 of the case study.
fn design_1_2() -> FollowerDesign {
    design(
        mat([[-2.0, 1.0], [0.0, -3.0]]),
        DMatrix::identity(2, 2),
        mat([[0.5, 1.0], [1.0, 0.5]]),
    )
}

fn assert_table(name: &str, got: &DMatrix<f64>, want: &DMatrix<f64>) {
    assert_eq!(got.shape(), want.shape(), "{name} shape");
    for i in 0..want.nrows() {
        for j in 0..want.ncols() {
            // The table is rounded to two decimals: |diff| ≤ 0.005, plus 1e-4 of slack
            // for the paper's own rounding: H[0,1] of followers 1, 2 is 5.454965 here
            // and printed as 5.46 (diff 0.005035).
            let d = (got[(i, j)] - want[(i, j)]).abs();
            assert!(
                d <= 0.005 + 1e-4,
                "{name}[{i},{j}] = {} vs paper {} (diff {d})\n{got}",
                got[(i, j)],
                want[(i, j)]
            );
        }
    }
}

fn check_common(d: &FollowerDesign) {
    assert!(
        d.riccati_residual <= 1e-12,
        "riccati residual {}",
        d.riccati_residual
    );
    assert!(
        d.regulator_residual <= 1e-10,
        "regulator residual {}",
        d.regulator_residual
    );
    assert!(
        d.regulator_unique,
        "m = z, so the regulator solution is unique"
    );
    assert!(d.closed_loop_eigenvalues.iter().all(|&(re, _)| re < 0.0));
    // P symmetric positive definite.
    assert!((&d.p - d.p.transpose()).norm() <= 1e-14 * d.p.norm());
    assert!(d.p.clone().cholesky().is_some());
}

#[test]
fn followers_1_2() {
    let d = design_1_2();
    check_common(&d);
    assert_table("Pi", &d.pi, &mat([[-0.67, 1.33], [1.33, -0.67]]));
    assert_table("Gamma", &d.gamma, &mat([[-1.33, 4.67], [3.33, -4.67]]));
    assert_table("K", &d.k, &mat([[-0.64, -0.10], [-0.10, -0.49]]));
    assert_table("H", &d.h, &mat([[-1.62, 5.46], [3.92, -4.86]]));
}

#[test]
fn followers_3_4() {
    let d = design(
        mat([[-1.0, 0.0], [0.0, -2.0]]),
        mat([[0.5, 1.0], [1.0, 0.5]]),
        mat([[1.0, 0.5], [0.5, 1.0]]),
    );
    check_common(&d);
    assert_table("Pi", &d.pi, &mat([[1.33, -0.67], [-0.67, 1.33]]));
    assert_table("Gamma", &d.gamma, &mat([[-0.44, 7.56], [0.89, -7.11]]));
    assert_table("K", &d.k, &mat([[-0.37, -0.59], [-0.93, -0.19]]));
    assert_table("H", &d.h, &mat([[-0.35, 8.09], [2.00, -7.47]]));
}

#[test]
fn followers_5_6() {
    let d = design(
        mat([[-1.0, 0.0, 0.0], [0.0, -2.0, 0.0], [0.0, 0.0, -3.0]]),
        mat([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]]),
        mat([[1.0, 0.0, -1.0], [0.0, 1.0, 1.0]]),
    );
    check_common(&d);
    assert_table(
        "Pi",
        &d.pi,
        &mat([[1.50, -1.00], [-0.50, 2.00], [0.50, -1.00]]),
    );
    assert_table("Gamma", &d.gamma, &mat([[0.50, -4.00], [1.00, 5.00]]));
    assert_table("K", &d.k, &mat([[-0.95, 0.0, -0.38], [0.0, -0.65, 0.0]]));
    // The structural zeros of K (state 2 is decoupled from input 1 and states 1, 3
    // from input 2) come out as exact zeros up to rounding.
    for (i, j) in [(0, 1), (1, 0), (1, 2)] {
        assert!(d.k[(i, j)].abs() <= 1e-12, "K[{i},{j}] = {}", d.k[(i, j)]);
    }
    assert_table("H", &d.h, &mat([[2.12, -5.34], [0.68, 6.29]]));
}

#[test]
fn design_serialises_with_cli_keys() {
    let d = design_1_2();
    let v = serde_json::to_value(&d).unwrap();
    for key in [
        "Pi",
        "Gamma",
        "P",
        "K",
        "H",
        "closed_loop_eigenvalues",
        "riccati_residual",
        "regulator_residual",
        "regulator_unique",
    ] {
        assert!(v.get(key).is_some(), "missing {key}");
    }
    // Row-major arrays of rows.
    assert_eq!(v["K"][0][1].as_f64().unwrap(), d.k[(0, 1)]);
    assert_eq!(v["K"][1][0].as_f64().unwrap(), d.k[(1, 0)]);
    assert_eq!(v["closed_loop_eigenvalues"].as_array().unwrap().len(), 2);
}
