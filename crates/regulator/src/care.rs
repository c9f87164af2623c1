//! The continuous-time algebraic Riccati equation
//! AᵀP + PA + Q − PBU⁻¹BᵀP = 0.

use faer::linalg::solvers::DenseSolveCore;
use nalgebra::{Complex, DMatrix, Schur};
use serde::Serialize;

use crate::RegulatorError;
use crate::checks::{
    check_nonempty, check_shape, check_square, check_stabilizable, eigenvalues_desc, symmetrized,
};
use crate::scaling::{pow2_near, symplectic_balance};

/// Largest number of matrix-sign-function iterations before
/// [`RegulatorError::NoConvergence`].
pub const MAX_SIGN_ITERATIONS: usize = 100;
/// The sign iteration stops when ‖Z_{k+1} − Z_k‖_F ≤ `SIGN_TOL` · ‖Z_{k+1}‖_F
/// (quadratic convergence: the error of Z_{k+1} is then about `SIGN_TOL`²).
pub const SIGN_TOL: f64 = 1e-9;
/// Largest number of Newton–Kleinman refinement steps.
pub const MAX_NEWTON_ITERATIONS: usize = 20;
/// Newton–Kleinman refinement stops once the relative residual is at most this.
pub const NEWTON_TARGET: f64 = 1e-14;
/// A solution whose relative residual exceeds this after refinement is
/// reported as [`RegulatorError::NoConvergence`] instead of being returned.
pub const ACCEPT_RESIDUAL: f64 = 1e-8;
/// Largest condition number λ_max/λ_min of U accepted
/// ([`RegulatorError::IllConditioned`] above it): G = BU⁻¹Bᵀ would carry less
/// than about four significant digits.
pub const MAX_WEIGHT_CONDITION: f64 = 1e12;
/// A Hamiltonian eigenvalue μ with |Re μ| ≤ `AXIS_RTOL` · (|μ| + 1000 ε ‖H_bal‖_F)
/// is on the imaginary axis: no stabilizing solution exists
/// ([`RegulatorError::HamiltonianAxisEigenvalue`]).
pub const AXIS_RTOL: f64 = 1e-10;
/// When the sign iteration or the verification of its result fails and the
/// Hamiltonian has an eigenvalue with |Re μ| ≤ `AXIS_SUSPECT_RTOL` · ‖H_bal‖_F
/// (e.g. a defective axis eigenvalue split by rounding), that eigenvalue is
/// reported as the cause.
pub const AXIS_SUSPECT_RTOL: f64 = 1e-6;
/// Sign iterations after which, without convergence, the Hamiltonian's
/// eigenvalues are tested for the imaginary axis before iterating on (the
/// bench systems converge in 3–7; an axis eigenvalue would otherwise cost up to
/// [`MAX_SIGN_ITERATIONS`] inversions before the test).
pub const SIGN_SLOW_ITERATIONS: usize = 15;
/// Order of the Hamiltonian (2n) from which the sign iteration uses faer's LU
/// instead of nalgebra's (measured crossover, see docs/regulator.md).
pub const FAER_LU_THRESHOLD: usize = 16;

/// Stabilizing solution of the CARE.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CareSolution {
    /// P, symmetric n × n; A − BU⁻¹BᵀP is Hurwitz.
    #[serde(serialize_with = "crate::design::serialize_rows")]
    pub p: DMatrix<f64>,
    /// Relative residual
    /// ‖AᵀP + PA + Q − PBU⁻¹BᵀP‖_F / (‖Q‖_F + 2‖A‖_F‖P‖_F + ‖PBU⁻¹BᵀP‖_F).
    pub residual: f64,
    /// Matrix-sign-function iterations used.
    pub sign_iterations: usize,
    /// Newton–Kleinman refinement steps taken.
    pub newton_iterations: usize,
    /// Spectral abscissa (largest real part of an eigenvalue) of the closed
    /// loop A − BU⁻¹BᵀP, always computed and verified negative.
    pub closed_loop_abscissa: f64,
}

/// Residual matrix and relative residual of P; `w` = L⁻¹Bᵀ with U = LLᵀ, so
/// BU⁻¹Bᵀ = WᵀW.
fn residual(
    a: &DMatrix<f64>,
    w: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> (DMatrix<f64>, f64) {
    let pa = p * a;
    let wp = w * p;
    let pgp = wp.tr_mul(&wp);
    let mut res = &pa + pa.transpose() + q - &pgp;
    // Exact symmetrisation (rounding makes the parts slightly asymmetric).
    res = (&res + res.transpose()) * 0.5;
    let den = q.norm() + 2.0 * a.norm() * p.norm() + pgp.norm();
    let rel = if den == 0.0 {
        res.norm()
    } else {
        res.norm() / den
    };
    (res, rel)
}

/// Relative CARE residual of a candidate `p` (same formula as
/// [`CareSolution::residual`]). See the example on [`solve_care`].
///
/// # Errors
/// Shape errors, [`RegulatorError::NotPositiveDefinite`] for U.
pub fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    u: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Result<f64, RegulatorError> {
    let n = check_square("A", a)?;
    check_shape("P", p, n, n)?;
    let (q, w) = prepare(a, b, q, u)?;
    Ok(residual(a, &w, &q, p).1)
}

/// Smallest eigenvalue of a symmetric matrix with a unit eigenvector, and the
/// largest eigenvalue.
pub(crate) fn eig_extremes(m: &DMatrix<f64>) -> (f64, Vec<f64>, f64) {
    let eig = m.clone().symmetric_eigen();
    let (k, min) = eig
        .eigenvalues
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |acc, (i, &v)| if v < acc.1 { (i, v) } else { acc },
        );
    let max = eig
        .eigenvalues
        .iter()
        .copied()
        .fold(f64::NEG_INFINITY, f64::max);
    (
        min,
        eig.eigenvectors.column(k).iter().copied().collect(),
        max,
    )
}

/// Smallest and largest eigenvalue of a symmetric matrix, without
/// eigenvectors (nalgebra below [`FAER_LU_THRESHOLD`], faer from it on); the
/// witness of a failed test comes from [`eig_extremes`].
pub(crate) fn eig_bounds(m: &DMatrix<f64>) -> (f64, f64) {
    let n = m.nrows();
    let ev: Vec<f64> = if n < FAER_LU_THRESHOLD {
        m.clone().symmetric_eigenvalues().iter().copied().collect()
    } else {
        let mf = faer::MatRef::from_column_major_slice(m.as_slice(), n, n);
        match mf.self_adjoint_eigenvalues(faer::Side::Lower) {
            Ok(ev) => ev,
            Err(_) => m.clone().symmetric_eigenvalues().iter().copied().collect(),
        }
    };
    let min = ev.iter().copied().fold(
        f64::INFINITY,
        |acc, v| if v < acc || v.is_nan() { v } else { acc },
    );
    let max = ev.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (min, max)
}

/// Checks that the symmetric U is positive definite and well conditioned.
pub(crate) fn check_weight_u(u: &DMatrix<f64>) -> Result<(), RegulatorError> {
    let (min, max) = eig_bounds(u);
    if min.is_nan() || min <= 0.0 {
        let (min, vec, _) = eig_extremes(u);
        return Err(RegulatorError::NotPositiveDefinite {
            name: "U",
            min_eigenvalue: min,
            eigenvector: vec,
        });
    }
    let condition = max / min;
    if condition.is_nan() || condition > MAX_WEIGHT_CONDITION {
        return Err(RegulatorError::IllConditioned {
            name: "U",
            condition,
            min_eigenvalue: min,
            max_eigenvalue: max,
            max_condition: MAX_WEIGHT_CONDITION,
        });
    }
    Ok(())
}

/// Validates the inputs; returns the symmetrised Q and W = L⁻¹Bᵀ.
fn prepare(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    u: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty("B", b)?;
    check_shape("B", b, n, b.ncols())?;
    let m = b.ncols();
    check_shape("Q", q, n, n)?;
    check_shape("U", u, m, m)?;
    let q = symmetrized("Q", q)?;
    let u = symmetrized("U", u)?;
    check_weight_u(&u)?;
    let chol = u.clone().cholesky().ok_or_else(|| {
        let (min, vec, _) = eig_extremes(&u);
        RegulatorError::NotPositiveDefinite {
            name: "U",
            min_eigenvalue: min,
            eigenvector: vec,
        }
    })?;
    let l = chol.l();
    let w = l
        .solve_lower_triangular(&b.transpose())
        .ok_or_else(|| RegulatorError::Singular {
            what: "Cholesky factor of U",
            rcond: diag_rcond(&l),
        })?;
    Ok((q, w))
}

/// min |d_ii| / max |d_ii| of a triangular matrix (a reciprocal condition estimate).
fn diag_rcond(t: &DMatrix<f64>) -> f64 {
    let d: Vec<f64> = (0..t.nrows().min(t.ncols()))
        .map(|i| t[(i, i)].abs())
        .collect();
    let max = d.iter().copied().fold(0.0, f64::max);
    if max == 0.0 {
        0.0
    } else {
        d.iter().copied().fold(f64::INFINITY, f64::min) / max
    }
}

/// log|det| from the diagonal of an LU factor; `None` for a zero or
/// non-finite pivot.
fn logdet_of(diag: impl Iterator<Item = f64>) -> Option<f64> {
    let mut logdet = 0.0;
    for d in diag {
        let d = d.abs();
        if d == 0.0 || !d.is_finite() {
            return None;
        }
        logdet += d.ln();
    }
    Some(logdet)
}

/// Z ← Z/(2c) + c Z⁻¹/2 in place, column by column (`zinv(j)` is column j of
/// Z⁻¹); returns ‖Z_new − Z‖_F / ‖Z_new‖_F.
fn sign_step<'a>(z: &mut DMatrix<f64>, c: f64, zinv: impl Fn(usize) -> &'a [f64]) -> f64 {
    let nn = z.nrows();
    let (a, b) = (0.5 / c, 0.5 * c);
    let (mut diff2, mut norm2) = (0.0, 0.0);
    for j in 0..nn {
        let col = &mut z.as_mut_slice()[j * nn..(j + 1) * nn];
        for (x, &y) in col.iter_mut().zip(zinv(j)) {
            let new = *x * a + y * b;
            diff2 += (new - *x) * (new - *x);
            norm2 += new * new;
            *x = new;
        }
    }
    diff2.sqrt() / norm2.sqrt()
}

/// One step of the scaled sign iteration on Z (LU with partial pivoting:
/// nalgebra below [`FAER_LU_THRESHOLD`], faer from it on); returns the relative
/// step, `None` when Z is singular.
fn sign_iteration(z: &mut DMatrix<f64>, scaling: bool) -> Option<f64> {
    let nn = z.nrows();
    let scale = |logdet: f64| {
        if scaling {
            (logdet / nn as f64).exp()
        } else {
            1.0
        }
    };
    if nn < FAER_LU_THRESHOLD {
        let lu = z.clone().lu();
        let u = lu.u();
        let c = scale(logdet_of((0..nn).map(|i| u[(i, i)]))?);
        let inv = lu.try_inverse()?;
        Some(sign_step(z, c, |j| &inv.as_slice()[j * nn..(j + 1) * nn]))
    } else {
        let zf = faer::MatRef::from_column_major_slice(z.as_slice(), nn, nn);
        let lu = zf.partial_piv_lu();
        let u = lu.U();
        let c = scale(logdet_of((0..nn).map(|i| u[(i, i)]))?);
        let inv = lu.inverse();
        Some(sign_step(z, c, |j| inv.col_as_slice(j)))
    }
}

/// Scaled Newton iteration for the matrix sign function (Byers 1987,
/// determinant scaling): Z ← (Z/c + c Z⁻¹)/2, c = |det Z|^{1/N}, scaling
/// switched off once the relative step is below 1e-2.
///
/// `slow`: called once if the iteration has not converged after
/// [`SIGN_SLOW_ITERATIONS`] steps; an error it returns ends the iteration (an
/// eigenvalue on the imaginary axis, which it cannot converge past).
fn matrix_sign(
    h: DMatrix<f64>,
    slow: &dyn Fn() -> Option<RegulatorError>,
) -> Result<(DMatrix<f64>, usize), RegulatorError> {
    let mut z = h;
    let mut scaling = true;
    let mut prev = f64::INFINITY;
    let mut diff = f64::INFINITY;
    for k in 1..=MAX_SIGN_ITERATIONS {
        if k == SIGN_SLOW_ITERATIONS + 1
            && let Some(e) = slow()
        {
            return Err(e);
        }
        diff = sign_iteration(&mut z, scaling).ok_or(RegulatorError::Singular {
            what: "Hamiltonian matrix (eigenvalue on the imaginary axis) in the sign iteration",
            rcond: 0.0,
        })?;
        if !diff.is_finite() {
            break;
        }
        if diff <= SIGN_TOL {
            return Ok((z, k));
        }
        // Rounding floor reached: the unscaled iteration stopped contracting.
        if !scaling && diff < 1e-6 && diff >= prev {
            return Ok((z, k));
        }
        if diff < 1e-2 {
            scaling = false;
        }
        prev = diff;
    }
    Err(RegulatorError::NoConvergence {
        method: "matrix sign function",
        iterations: MAX_SIGN_ITERATIONS,
        residual: diff,
    })
}

/// Least-squares solution of `lhs` X = `rhs` (lhs of full column rank) by
/// Householder QR: nalgebra for fewer than [`FAER_LU_THRESHOLD`] rows, faer
/// (blocked, without forming Q) from it on. `Err(rcond)` when R has a zero
/// diagonal entry (rcond: [`diag_rcond`] of R).
fn least_squares(lhs: &DMatrix<f64>, rhs: &DMatrix<f64>) -> Result<DMatrix<f64>, f64> {
    let (rows, cols) = lhs.shape();
    if rows < FAER_LU_THRESHOLD {
        let qr = lhs.clone().qr();
        let r = qr.r();
        return r
            .solve_upper_triangular(&qr.q().tr_mul(rhs))
            .ok_or_else(|| diag_rcond(&r));
    }
    use faer::linalg::solvers::SolveLstsqCore;
    let qr = faer::MatRef::from_column_major_slice(lhs.as_slice(), rows, cols).qr();
    let r = qr.thin_R();
    if (0..cols).any(|i| r[(i, i)] == 0.0) {
        return Err(diag_rcond(&DMatrix::from_fn(cols, cols, |i, j| r[(i, j)])));
    }
    let mut x = faer::Mat::<f64>::from_fn(rows, rhs.ncols(), |i, j| rhs[(i, j)]);
    qr.solve_lstsq_in_place_with_conj(faer::Conj::No, x.as_mut());
    Ok(DMatrix::from_fn(cols, rhs.ncols(), |i, j| x[(i, j)]))
}

/// Bartels–Stewart solution of AᵀX + XA = F (F symmetric) via the real Schur
/// form A = UTUᵀ. Returns X and the eigenvalues' largest real part of A.
fn lyapunov(a: &DMatrix<f64>, f: &DMatrix<f64>) -> Result<(DMatrix<f64>, f64), RegulatorError> {
    let n = a.nrows();
    // A bounded Schur iteration (nalgebra's unbounded one would not return on
    // a non-finite iterate).
    let not_converged = RegulatorError::NoConvergence {
        method: "real Schur decomposition of A - BU^-1B^T P (Newton-Kleinman)",
        iterations: 0,
        residual: f64::NAN,
    };
    if a.iter().any(|x| !x.is_finite()) {
        return Err(not_converged);
    }
    let (u, t) = Schur::try_new(a.clone(), f64::EPSILON, 1000 * n.max(1))
        .ok_or(not_converged)?
        .unpack();
    let ft = u.tr_mul(&(f * &u));
    // Diagonal blocks of the quasi-triangular T.
    let mut starts = Vec::with_capacity(n);
    let mut i = 0;
    while i < n {
        starts.push(i);
        i += if i + 1 < n && t[(i + 1, i)] != 0.0 {
            2
        } else {
            1
        };
    }
    let size = |k: usize| {
        if k + 1 < starts.len() {
            starts[k + 1] - starts[k]
        } else {
            n - starts[k]
        }
    };
    let mut max_re = f64::NEG_INFINITY;
    for k in 0..starts.len() {
        let (s, p) = (starts[k], size(k));
        let re = if p == 1 {
            t[(s, s)]
        } else {
            let tr = 0.5 * (t[(s, s)] + t[(s + 1, s + 1)]);
            let det = t[(s, s)] * t[(s + 1, s + 1)] - t[(s, s + 1)] * t[(s + 1, s)];
            let disc = tr * tr - det;
            if disc >= 0.0 { tr + disc.sqrt() } else { tr }
        };
        max_re = max_re.max(re);
    }
    let mut y = DMatrix::<f64>::zeros(n, n);
    for lb in 0..starts.len() {
        let (sl, pl) = (starts[lb], size(lb));
        for kb in 0..=lb {
            let (sk, pk) = (starts[kb], size(kb));
            // rhs = F̃_kl − T[0..sk, Ik]ᵀ Y[0..sk, Il] − Y[Ik, 0..sl] T[0..sl, Il]
            let mut rhs = ft.view((sk, sl), (pk, pl)).into_owned();
            if sk > 0 {
                rhs -= t.view((0, sk), (sk, pk)).tr_mul(&y.view((0, sl), (sk, pl)));
            }
            if sl > 0 {
                rhs -= y.view((sk, 0), (pk, sl)) * t.view((0, sl), (sl, pl));
            }
            // T_kkᵀ Y + Y T_ll = rhs as a (pk·pl)-dimensional linear system.
            let d = pk * pl;
            let mut mat = DMatrix::<f64>::zeros(d, d);
            for jj in 0..pl {
                for ii in 0..pk {
                    let row = jj * pk + ii;
                    for kk in 0..pk {
                        mat[(row, jj * pk + kk)] += t[(sk + kk, sk + ii)];
                    }
                    for kk in 0..pl {
                        mat[(row, kk * pk + ii)] += t[(sl + kk, sl + jj)];
                    }
                }
            }
            let sol = mat
                .lu()
                .solve(&nalgebra::DVector::from_column_slice(rhs.as_slice()))
                .ok_or(RegulatorError::Singular {
                    what: "Lyapunov operator (eigenvalues with lambda_i + lambda_j = 0)",
                    rcond: 0.0,
                })?;
            for jj in 0..pl {
                for ii in 0..pk {
                    let v = sol[jj * pk + ii];
                    y[(sk + ii, sl + jj)] = v;
                    y[(sl + jj, sk + ii)] = v;
                }
            }
        }
    }
    let x = &u * y * u.transpose();
    Ok(((&x + x.transpose()) * 0.5, max_re))
}

/// Stabilizing solution of the continuous-time algebraic Riccati equation
///
/// AᵀP + PA + Q − PBU⁻¹BᵀP = 0,
///
/// with U symmetric positive definite and Q symmetric positive semidefinite
/// (positive definite in the paper; then P is positive definite).
///
/// A stabilizing solution exists iff (A, B) is stabilizable and the
/// Hamiltonian H = [[A, −G], [−Q, −Aᵀ]], G = BU⁻¹Bᵀ, has no eigenvalue on
/// the imaginary axis; exactly these two conditions are tested (detectability
/// of (A, Q^{1/2}) is sufficient, not necessary, and not required).
///
/// Steps:
/// 1. validation: shapes, finiteness, symmetry of Q and U
///    ([`SYMMETRY_RTOL`](crate::SYMMETRY_RTOL)), U positive definite with
///    condition number ≤ [`MAX_WEIGHT_CONDITION`], Q positive semidefinite;
/// 2. (A, B) stabilizable ([`check_stabilizable`](crate::check_stabilizable),
///    scale-invariant);
/// 3. scaling: Q/σ and σG with σ the power of two nearest √(‖Q‖_F/‖G‖_F),
///    then the symplectic balancing diag(D, D⁻¹) of H (Benner 2001, as SciPy);
///    all factors powers of two;
/// 4. no eigenvalue μ of the balanced H on the imaginary axis: one with
///    |Re μ| ≤ [`AXIS_RTOL`] · (|μ| + 1000 ε ‖H_bal‖_F) is reported
///    ([`RegulatorError::HamiltonianAxisEigenvalue`]). The test is decided after
///    steps 5–7: a verified stabilizing P certifies eig(H) = eig(A − GP) ∪
///    −eig(A − GP), so when every closed-loop eigenvalue keeps a relative real
///    part above [`AXIS_SUSPECT_RTOL`] it passes without the 2n × 2n eigenvalue
///    problem; otherwise, and whenever steps 5–7 fail, the eigenvalues of
///    H_bal are computed and tested first, so a failure is reported as if the
///    test had come before the solve;
/// 5. scaled matrix sign function of the balanced H (Byers 1987), P from the
///    least-squares (QR) solve of [Z₁₂; Z₂₂ + I] P = −[Z₁₁ + I; Z₂₁] (SLICOT
///    SB02RD/SB02PD), undone scaling;
/// 6. Newton–Kleinman refinement in correction form (Kleinman 1968; Benner &
///    Byers 1998): (A − GP)ᵀX + X(A − GP) = −Res(P), P ← P + X, solved by
///    Bartels–Stewart on the real Schur form, until the relative residual is
///    ≤ [`NEWTON_TARGET`] or stops decreasing (at most
///    [`MAX_NEWTON_ITERATIONS`] steps);
/// 7. the closed loop A − GP is verified Hurwitz (eigenvalues, any n), its
///    spectral abscissa returned.
///
/// # Errors
/// Shape/symmetry/definiteness/conditioning errors naming the matrix with a
/// witness, [`RegulatorError::NotStabilizable`] naming the eigenvalue,
/// [`RegulatorError::HamiltonianAxisEigenvalue`] naming the Hamiltonian's
/// eigenvalue, [`RegulatorError::NotStabilizing`] naming the closed-loop
/// eigenvalue, [`RegulatorError::NoConvergence`] when an iteration hits its
/// bound or the final relative residual exceeds [`ACCEPT_RESIDUAL`].
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use paboc_regulator::{care_residual, solve_care};
///
/// // Scalar CARE 2ap + q − p²b²/u = 0 with a = b = q = u = 1: p = 1 + √2.
/// let one = DMatrix::from_element(1, 1, 1.0);
/// let sol = solve_care(&one, &one, &one, &one)?;
/// assert!((sol.p[(0, 0)] - (1.0 + 2f64.sqrt())).abs() < 1e-14);
/// assert!(sol.residual <= 1e-14); // NEWTON_TARGET
/// assert!(sol.sign_iterations > 0);
/// // Stabilizing: a − b²p/u = −√2 < 0.
/// assert!(1.0 - sol.p[(0, 0)] < 0.0);
///
/// // `care_residual` evaluates any candidate: the root is exact to rounding, the
/// // anti-stabilizing root 1 − √2 solves the CARE too, and p = 2 does not.
/// assert!(care_residual(&one, &one, &one, &one, &sol.p)? <= 1e-14);
/// let p_anti = DMatrix::from_element(1, 1, 1.0 - 2f64.sqrt());
/// assert!(care_residual(&one, &one, &one, &one, &p_anti)? <= 1e-14);
/// let p_two = DMatrix::from_element(1, 1, 2.0);
/// assert!(care_residual(&one, &one, &one, &one, &p_two)? > 0.1);
///
/// // (A, B) not stabilizable: a = 1, b = 0 is rejected, naming the eigenvalue.
/// let zero = DMatrix::zeros(1, 1);
/// assert!(solve_care(&one, &zero, &one, &one).is_err());
/// # Ok::<(), paboc_regulator::RegulatorError>(())
/// ```
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    u: &DMatrix<f64>,
) -> Result<CareSolution, RegulatorError> {
    solve_care_checked(a, b, q, u, false)
}

/// [`solve_care`]; `stabilizable_checked`: the caller has already passed
/// (A, B) through [`check_stabilizable`] (the design does, before the
/// regulator equations), which is then not repeated.
pub(crate) fn solve_care_checked(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    u: &DMatrix<f64>,
    stabilizable_checked: bool,
) -> Result<CareSolution, RegulatorError> {
    let (q, w) = prepare(a, b, q, u)?;
    let n = a.nrows();
    if eig_bounds(&q).0 < -crate::SYMMETRY_RTOL * q.norm() {
        let (min_eig, vec, _) = eig_extremes(&q);
        return Err(RegulatorError::NotPositiveSemidefinite {
            name: "Q",
            min_eigenvalue: min_eig,
            eigenvector: vec,
        });
    }
    if !stabilizable_checked {
        check_stabilizable(a, b)?;
    }

    let g = w.tr_mul(&w);
    let (gn, qn) = (g.norm(), q.norm());
    let sigma = if gn > 0.0 && qn > 0.0 {
        pow2_near((qn / gn).sqrt())
    } else {
        1.0
    };
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(&g * -sigma));
    h.view_mut((n, 0), (n, n)).copy_from(&(&q * (-1.0 / sigma)));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    // diag(D, D⁻¹) H diag(D⁻¹, D): entry (i, j) times s_i / s_j.
    let d = symplectic_balance(&h);
    let sc: Vec<f64> = d.iter().copied().chain(d.iter().map(|x| 1.0 / x)).collect();
    for j in 0..2 * n {
        for i in 0..2 * n {
            h[(i, j)] *= sc[i] / sc[j];
        }
    }
    let hnorm = h.norm();
    // |Re μ| relative to |μ| (and to the rounding level of H_bal) of the
    // eigenvalue of H_bal nearest the imaginary axis.
    let relative_real_part = |mu: Complex<f64>| {
        if hnorm > 0.0 {
            mu.re.abs() / (mu.norm() + 1e3 * f64::EPSILON * hnorm)
        } else {
            0.0
        }
    };
    // The eigenvalue of H_bal itself nearest the axis, with its relative real
    // part: computed only where it can change the outcome (see below).
    let nearest_cell = std::cell::OnceCell::new();
    let nearest_axis = || {
        *nearest_cell.get_or_init(|| {
            eigenvalues_desc(&h)
                .into_iter()
                .map(|mu| (mu, relative_real_part(mu)))
                .min_by(|x, y| x.1.total_cmp(&y.1))
        })
    };
    let axis_error = |nearest: Option<(Complex<f64>, f64)>, tolerance: f64| {
        nearest.and_then(|(mu, rel)| {
            (rel <= tolerance).then_some(RegulatorError::HamiltonianAxisEigenvalue {
                re: mu.re,
                im: mu.im,
                relative_real_part: rel,
                tolerance,
            })
        })
    };
    // A slowly converging sign iteration stops at an axis eigenvalue.
    let slow = || axis_error(nearest_axis(), AXIS_RTOL);
    match stabilizing_solution(a, &w, &q, h.clone(), sigma, &d, &slow) {
        Ok((sol, closed_loop)) => {
            // A verified stabilizing P certifies the spectrum of H: with
            // T = [[I, 0], [P, I]], T⁻¹HT = [[A − GP, −G], [−Res(P), −(A − GP)ᵀ]],
            // so eig(H) = eig(A − GP) ∪ −eig(A − GP) up to the (accepted) residual,
            // and H_bal is similar to H. When every closed-loop eigenvalue keeps a
            // relative real part above AXIS_SUSPECT_RTOL no eigenvalue of H_bal can
            // be within AXIS_RTOL of the axis, and H_bal's own eigenvalues (a
            // 2n × 2n problem, the largest cost of the solve) are not needed.
            let margin = closed_loop
                .iter()
                .map(|&mu| relative_real_part(mu))
                .fold(f64::INFINITY, f64::min);
            if margin > AXIS_SUSPECT_RTOL {
                return Ok(sol);
            }
            match axis_error(nearest_axis(), AXIS_RTOL) {
                Some(e) => Err(e),
                None => Ok(sol),
            }
        }
        // Exactly the order of the full test: an eigenvalue of H_bal within
        // AXIS_RTOL of the axis is the error; otherwise a failure with a
        // near-axis eigenvalue (AXIS_SUSPECT_RTOL) is blamed on it.
        Err(e) => {
            let nearest = nearest_axis();
            Err(axis_error(nearest, AXIS_RTOL)
                .or_else(|| axis_error(nearest, AXIS_SUSPECT_RTOL))
                .unwrap_or(e))
        }
    }
}

/// Steps 5–7 of [`solve_care`] on the balanced Hamiltonian `h` (scalings σ and
/// D): the sign function, the subspace solve, Newton–Kleinman refinement and
/// the verification of the closed loop, whose eigenvalues are returned with
/// the solution.
fn stabilizing_solution(
    a: &DMatrix<f64>,
    w: &DMatrix<f64>,
    q: &DMatrix<f64>,
    h: DMatrix<f64>,
    sigma: f64,
    d: &[f64],
    slow: &dyn Fn() -> Option<RegulatorError>,
) -> Result<(CareSolution, Vec<Complex<f64>>), RegulatorError> {
    let n = a.nrows();
    let (z, sign_iterations) = matrix_sign(h, slow)?;

    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&z.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&z.view((n, n), (n, n)));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-z.view((0, 0), (n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-z.view((n, 0), (n, n))));
    for i in 0..n {
        lhs[(n + i, i)] += 1.0;
        rhs[(i, i)] -= 1.0;
    }
    let ps = least_squares(&lhs, &rhs).map_err(|rcond| RegulatorError::Singular {
        what: "stable invariant subspace basis [Z12; Z22 + I]",
        rcond,
    })?;
    // Undo the scalings: P = σ D P̂ D.
    let mut p = DMatrix::from_fn(n, n, |i, j| sigma * d[i] * ps[(i, j)] * d[j]);
    p = (&p + p.transpose()) * 0.5;

    let (mut res, mut rel) = residual(a, w, q, &p);
    let mut newton_iterations = 0;
    while rel > NEWTON_TARGET && newton_iterations < MAX_NEWTON_ITERATIONS {
        let ak = a - w.tr_mul(&(w * &p));
        let (x, max_re) = lyapunov(&ak, &(-&res))?;
        // Rounding level: an iterate is stabilizing unless an eigenvalue is
        // within 100 ε ‖A_k‖ of the axis (a relative-to-spectral-radius test
        // would reject stiff loops such as eig = {−1e10, −1}).
        if max_re >= -100.0 * f64::EPSILON * ak.norm() {
            return Err(RegulatorError::NoConvergence {
                method: "Newton-Kleinman (iterate not stabilizing)",
                iterations: newton_iterations,
                residual: rel,
            });
        }
        let pn = &p + x;
        let (resn, reln) = residual(a, w, q, &pn);
        newton_iterations += 1;
        if reln.is_nan() || reln >= rel {
            break;
        }
        p = pn;
        res = resn;
        rel = reln;
    }
    // The closed loop is verified for every n.
    let acl = a - w.tr_mul(&(w * &p));
    let ev = eigenvalues_desc(&acl);
    let worst = ev.first().copied().unwrap_or_default();
    if let Some(bad) = crate::checks::first_not_stable(&ev, acl.norm()) {
        return Err(RegulatorError::NotStabilizing {
            what: "A - BU^-1B^T P",
            re: bad.re,
            im: bad.im,
        });
    }
    if rel.is_nan() || rel > ACCEPT_RESIDUAL {
        return Err(RegulatorError::NoConvergence {
            method: "Newton-Kleinman",
            iterations: newton_iterations,
            residual: rel,
        });
    }
    Ok((
        CareSolution {
            p,
            residual: rel,
            sign_iterations,
            newton_iterations,
            closed_loop_abscissa: worst.re,
        },
        ev,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lyapunov_solves_with_complex_blocks() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                -1.0, 3.0, 0.2, 0.0, -3.0, -1.0, 0.5, 0.1, 0.0, 0.3, -2.0, 1.0, 0.4, 0.0, -2.0,
                -0.5,
            ],
        );
        let f = DMatrix::from_row_slice(
            4,
            4,
            &[
                2.0, 0.1, 0.3, 0.0, 0.1, 1.0, 0.2, 0.5, 0.3, 0.2, 3.0, 0.1, 0.0, 0.5, 0.1, 1.5,
            ],
        );
        let (x, max_re) = lyapunov(&a, &f).unwrap();
        let r = a.transpose() * &x + &x * &a - &f;
        assert!(r.norm() < 1e-12 * f.norm(), "residual {}", r.norm());
        assert!(max_re < 0.0);
    }
}
