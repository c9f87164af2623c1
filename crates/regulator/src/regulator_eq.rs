//! The output-regulator equations of Lemma 3.

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use crate::RegulatorError;
use crate::checks::{
    NearTransmissionZero, RANK_RTOL, check_nonempty, check_shape, check_square,
    rank_condition_margin,
};

/// Solution (Π, Γ) of the regulator equations AΠ + BΓ = ΠS, CΠ = R.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RegulatorSolution {
    /// Π, n × l.
    #[serde(serialize_with = "crate::design::serialize_rows")]
    pub pi: DMatrix<f64>,
    /// Γ, m × l.
    #[serde(serialize_with = "crate::design::serialize_rows")]
    pub gamma: DMatrix<f64>,
    /// Relative residual
    /// (‖AΠ + BΓ − ΠS‖_F² + ‖CΠ − R‖_F²)^{1/2} / (‖A‖‖Π‖ + ‖B‖‖Γ‖ + ‖Π‖‖S‖ + ‖C‖‖Π‖ + ‖R‖)
    /// (Frobenius norms).
    pub residual: f64,
    /// Whether the solution is unique (the vectorised system has full column
    /// rank; under Assumption 5 this holds exactly when m = z). When `false`,
    /// (Π, Γ) is the minimum-norm solution.
    pub unique: bool,
    /// Eigenvalues of S where Assumption 5 nearly fails (a transmission zero
    /// within [`NEAR_ZERO_RTOL`](crate::NEAR_ZERO_RTOL)); Γ is then large.
    pub near_zeros: Vec<NearTransmissionZero>,
}

/// Relative residual of (Π, Γ) in the regulator equations.
pub(crate) fn regulator_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
    pi: &DMatrix<f64>,
    gamma: &DMatrix<f64>,
) -> f64 {
    let r1 = a * pi + b * gamma - pi * s;
    let r2 = c * pi - r;
    let num = (r1.norm_squared() + r2.norm_squared()).sqrt();
    let pn = pi.norm();
    let den = a.norm() * pn + b.norm() * gamma.norm() + pn * s.norm() + c.norm() * pn + r.norm();
    if den == 0.0 { num } else { num / den }
}

/// Solves the output-regulator equations (Lemma 3)
///
/// AΠ + BΓ = ΠS,  CΠ = R
///
/// for Π (n × l) and Γ (m × l), after checking Assumption 5 with
/// [`rank_condition_margin`](crate::rank_condition_margin) (whose near
/// violations are returned in [`RegulatorSolution::near_zeros`]).
///
/// Method: the vectorised (Kronecker) system
/// `[[I⊗A − Sᵀ⊗I, I⊗B], [I⊗C, 0]] [vec Π; vec Γ] = [0; vec R]`
/// of size (n+z)l × (n+m)l is solved by an SVD (minimum-norm least squares,
/// singular values below [`RANK_RTOL`](crate::RANK_RTOL) · σ_max dropped),
/// followed by one step of iterative refinement. This is meant for per-agent
/// sizes (the SVD costs O(((n+m)l)³)).
///
/// # Errors
/// Shape errors naming the matrix, [`RegulatorError::RankCondition`] when
/// Assumption 5 fails.
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use paboc_regulator::solve_regulator_equations;
///
/// // Follower 1 of the paper's case study tracking the oscillator S.
/// let a = DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]);
/// let b = DMatrix::identity(2, 2);
/// let c = DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]);
/// let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
/// let r = DMatrix::identity(2, 2);
/// let sol = solve_regulator_equations(&a, &b, &c, &s, &r)?;
/// assert!(sol.unique); // m = z = 2
/// assert!(sol.residual <= 1e-12);
/// // The equations themselves, to rounding:
/// assert!((&a * &sol.pi + &b * &sol.gamma - &sol.pi * &s).amax() < 1e-12);
/// assert!((&c * &sol.pi - &r).amax() < 1e-12);
///
/// // Scalar check by hand: a = 1, b = c = r = 1, s = 0 gives Π = 1, Γ = −1.
/// let one = DMatrix::from_element(1, 1, 1.0);
/// let sol = solve_regulator_equations(&one, &one, &one, &DMatrix::zeros(1, 1), &one)?;
/// assert!((sol.pi[(0, 0)] - 1.0).abs() < 1e-14 && (sol.gamma[(0, 0)] + 1.0).abs() < 1e-14);
/// # Ok::<(), paboc_regulator::RegulatorError>(())
/// ```
pub fn solve_regulator_equations(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    s: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RegulatorSolution, RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty("B", b)?;
    check_shape("B", b, n, b.ncols())?;
    check_nonempty("C", c)?;
    check_shape("C", c, c.nrows(), n)?;
    let l = check_square("S", s)?;
    let (m, z) = (b.ncols(), c.nrows());
    check_shape("R", r, z, l)?;
    let near_zeros = rank_condition_margin(a, b, c, s)?;

    let rows = (n + z) * l;
    let cols = (n + m) * l;
    let mut mat = DMatrix::<f64>::zeros(rows, cols);
    // Block (k, j) of I⊗A − Sᵀ⊗I is δ_kj A − S[j, k] I (column-major vec).
    for k in 0..l {
        mat.view_mut((k * n, k * n), (n, n)).copy_from(a);
        for j in 0..l {
            let sjk = s[(j, k)];
            if sjk != 0.0 {
                for i in 0..n {
                    mat[(k * n + i, j * n + i)] -= sjk;
                }
            }
        }
        mat.view_mut((k * n, n * l + k * m), (n, m)).copy_from(b);
        mat.view_mut((n * l + k * z, k * n), (z, n)).copy_from(c);
    }
    let mut rhs = DVector::<f64>::zeros(rows);
    for k in 0..l {
        for i in 0..z {
            rhs[n * l + k * z + i] = r[(i, k)];
        }
    }
    let svd = mat.clone().svd(true, true);
    let smax = svd.singular_values.max();
    let eps = RANK_RTOL * smax;
    let rank = svd.rank(eps);
    let smin = svd.singular_values.min();
    let solve = |v: &DVector<f64>| {
        svd.solve(v, eps).map_err(|_| RegulatorError::Singular {
            what: "regulator-equation system",
            rcond: if smax > 0.0 { smin / smax } else { 0.0 },
        })
    };
    let mut x = solve(&rhs)?;
    // One step of iterative refinement.
    let corr = solve(&(&rhs - &mat * &x))?;
    x += corr;

    let pi = DMatrix::from_column_slice(n, l, &x.as_slice()[..n * l]);
    let gamma = DMatrix::from_column_slice(m, l, &x.as_slice()[n * l..]);
    let residual = regulator_residual(a, b, c, s, r, &pi, &gamma);
    Ok(RegulatorSolution {
        pi,
        gamma,
        residual,
        unique: rank == cols,
        near_zeros,
    })
}
