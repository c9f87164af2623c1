//! Input validation and the structural checks of Assumptions 4 and 5.

use nalgebra::{Complex, DMatrix};

use crate::RegulatorError;

/// Relative tolerance of every numerical rank decision: a singular value σᵢ counts
/// towards the rank when σᵢ > `RANK_RTOL` · σ_max of the tested matrix.
pub const RANK_RTOL: f64 = 1e-10;

/// Relative tolerance of the symmetry check of the weights Q and U:
/// ‖X − Xᵀ‖_F ≤ `SYMMETRY_RTOL` · ‖X‖_F.
pub const SYMMETRY_RTOL: f64 = 1e-10;

/// An eigenvalue λ of A counts as "not stable" (Re λ ≥ 0 in the PBH tests) when
/// Re λ ≥ −`STABILITY_RTOL` · max(1, ‖A‖_F).
pub const STABILITY_RTOL: f64 = 1e-10;

pub(crate) fn check_shape(
    name: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), RegulatorError> {
    if m.nrows() != rows || m.ncols() != cols {
        return Err(RegulatorError::Shape {
            name,
            expected_rows: rows,
            expected_cols: cols,
            found_rows: m.nrows(),
            found_cols: m.ncols(),
        });
    }
    check_finite(name, m)
}

pub(crate) fn check_nonempty(name: &'static str, m: &DMatrix<f64>) -> Result<(), RegulatorError> {
    if m.nrows() == 0 || m.ncols() == 0 {
        return Err(RegulatorError::Empty {
            name,
            rows: m.nrows(),
            cols: m.ncols(),
        });
    }
    check_finite(name, m)
}

pub(crate) fn check_square(name: &'static str, m: &DMatrix<f64>) -> Result<usize, RegulatorError> {
    check_nonempty(name, m)?;
    check_shape(name, m, m.nrows(), m.nrows())?;
    Ok(m.nrows())
}

fn check_finite(name: &'static str, m: &DMatrix<f64>) -> Result<(), RegulatorError> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(RegulatorError::NonFinite {
                    name,
                    row: i,
                    col: j,
                });
            }
        }
    }
    Ok(())
}

/// Checks symmetry within [`SYMMETRY_RTOL`] and returns the symmetric part.
pub(crate) fn symmetrized(
    name: &'static str,
    m: &DMatrix<f64>,
) -> Result<DMatrix<f64>, RegulatorError> {
    let norm = m.norm();
    let asym = (m - m.transpose()).norm();
    if asym > SYMMETRY_RTOL * norm {
        return Err(RegulatorError::NotSymmetric {
            name,
            asymmetry: asym / norm,
            tolerance: SYMMETRY_RTOL,
        });
    }
    Ok((m + m.transpose()) * 0.5)
}

/// Numerical rank of a complex matrix: number of singular values above
/// [`RANK_RTOL`] · σ_max.
pub(crate) fn complex_rank(m: DMatrix<Complex<f64>>) -> usize {
    if m.nrows() == 0 || m.ncols() == 0 {
        return 0;
    }
    let sv = m.singular_values();
    let smax = sv.iter().cloned().fold(0.0_f64, f64::max);
    if smax == 0.0 {
        return 0;
    }
    sv.iter().filter(|&&s| s > RANK_RTOL * smax).count()
}

fn to_complex(m: &DMatrix<f64>) -> DMatrix<Complex<f64>> {
    m.map(|x| Complex::new(x, 0.0))
}

/// rank [A − λI, B] computed in complex arithmetic (SVD).
pub(crate) fn pbh_rank(a: &DMatrix<f64>, b: &DMatrix<f64>, lambda: Complex<f64>) -> usize {
    let n = a.nrows();
    let m = b.ncols();
    let mut mat = DMatrix::<Complex<f64>>::zeros(n, n + m);
    mat.view_mut((0, 0), (n, n)).copy_from(&to_complex(a));
    for i in 0..n {
        mat[(i, i)] -= lambda;
    }
    mat.view_mut((0, n), (n, m)).copy_from(&to_complex(b));
    complex_rank(mat)
}

/// Eigenvalues of a real square matrix, sorted deterministically: by real part
/// descending, then imaginary part descending.
pub(crate) fn eigenvalues_desc(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    if m.nrows() == 0 {
        return Vec::new();
    }
    let mut ev: Vec<Complex<f64>> = m.complex_eigenvalues().iter().cloned().collect();
    ev.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
    ev
}

/// Householder vector for x (length ≥ 1): returns (v, beta, alpha) with
/// (I − beta v vᵀ) x = alpha e₁, v[0] = 1.
fn householder(x: &[f64]) -> (Vec<f64>, f64, f64) {
    let norm = x.iter().map(|v| v * v).sum::<f64>().sqrt();
    let mut v = x.to_vec();
    if norm == 0.0 {
        return (v, 0.0, 0.0);
    }
    let alpha = if x[0] >= 0.0 { -norm } else { norm };
    v[0] -= alpha;
    let v0 = v[0];
    for vi in v.iter_mut() {
        *vi /= v0;
    }
    let vtv: f64 = v.iter().map(|t| t * t).sum();
    (v, 2.0 / vtv, alpha)
}

/// Applies H = I − beta v vᵀ (acting on rows/cols `off..off+v.len()`) from the
/// left to `m`.
fn apply_left(m: &mut DMatrix<f64>, v: &[f64], beta: f64, off: usize) {
    if beta == 0.0 {
        return;
    }
    for j in 0..m.ncols() {
        let mut s = 0.0;
        for (k, vk) in v.iter().enumerate() {
            s += vk * m[(off + k, j)];
        }
        s *= beta;
        for (k, vk) in v.iter().enumerate() {
            m[(off + k, j)] -= s * vk;
        }
    }
}

/// Applies H from the right to `m`.
fn apply_right(m: &mut DMatrix<f64>, v: &[f64], beta: f64, off: usize) {
    if beta == 0.0 {
        return;
    }
    let nr = m.nrows();
    let mut s = vec![0.0; nr];
    for (k, vk) in v.iter().enumerate() {
        let col = m.column(off + k);
        for i in 0..nr {
            s[i] += col[i] * vk;
        }
    }
    for (k, vk) in v.iter().enumerate() {
        let mut col = m.column_mut(off + k);
        for i in 0..nr {
            col[i] -= beta * s[i] * vk;
        }
    }
}

/// Orthogonal controllability staircase (SLICOT AB01OD style): returns the
/// uncontrollable block A_uc, a matrix orthogonally similar to the restriction
/// of A to the quotient by the controllable subspace. Its eigenvalues are the
/// uncontrollable modes. O(n³) regardless of the number of inputs.
pub(crate) fn uncontrollable_block(a: &DMatrix<f64>, b: &DMatrix<f64>) -> DMatrix<f64> {
    let scale = a.norm().max(b.norm()).max(f64::MIN_POSITIVE);
    let tol = RANK_RTOL * scale;
    let mut t = a.clone();
    let mut bk = b.clone();
    loop {
        let r = t.nrows();
        if r == 0 {
            return t;
        }
        // Householder QR with column pivoting of bk (r × mk), applied to t.
        let mk = bk.ncols();
        let mut rank = 0;
        let mut norms: Vec<f64> = (0..mk).map(|j| bk.column(j).norm()).collect();
        while rank < r.min(mk) {
            // Pivot: column with the largest remaining norm (rows rank..r).
            let (jmax, nmax) =
                norms
                    .iter()
                    .enumerate()
                    .skip(rank)
                    .fold(
                        (rank, -1.0),
                        |acc, (j, &v)| if v > acc.1 { (j, v) } else { acc },
                    );
            if nmax <= tol {
                break;
            }
            bk.swap_columns(rank, jmax);
            norms.swap(rank, jmax);
            let x: Vec<f64> = (rank..r).map(|i| bk[(i, rank)]).collect();
            let (v, beta, _) = householder(&x);
            apply_left(&mut bk, &v, beta, rank);
            apply_left(&mut t, &v, beta, rank);
            apply_right(&mut t, &v, beta, rank);
            rank += 1;
            for j in rank..mk {
                norms[j] = (rank..r).map(|i| bk[(i, j)].powi(2)).sum::<f64>().sqrt();
            }
        }
        if rank == 0 {
            return t;
        }
        if rank == r {
            return DMatrix::zeros(0, 0);
        }
        bk = t.view((rank, 0), (r - rank, rank)).into_owned();
        t = t.view((rank, rank), (r - rank, r - rank)).into_owned();
    }
}

/// The first uncontrollable mode of (A, B) that is not stable, if any:
/// (λ, rank [A − λI, B]).
fn unstabilizable_mode(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<(Complex<f64>, usize)> {
    let block = uncontrollable_block(a, b);
    let thresh = -STABILITY_RTOL * a.norm().max(1.0);
    eigenvalues_desc(&block)
        .into_iter()
        .find(|l| l.re >= thresh)
        .map(|l| (l, pbh_rank(a, b, l)))
}

/// Checks that (A, B) is stabilizable (Assumption 4): every eigenvalue λ of A
/// with Re λ ≥ 0 satisfies rank [A − λI, B] = n (PBH test).
///
/// The uncontrollable modes are found with an orthogonal controllability
/// staircase (rank decisions at [`RANK_RTOL`] relative to max(‖A‖_F, ‖B‖_F));
/// the reported rank is the complex-SVD rank of [A − λI, B] at the offending
/// eigenvalue. Among several offending eigenvalues the one with the largest real
/// part is reported.
///
/// # Errors
/// [`RegulatorError::NotStabilizable`] naming the eigenvalue; shape errors if A
/// is not square or B has a different number of rows.
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use paboc_regulator::{check_detectable, check_rank_condition, check_stabilizable};
///
/// // A = diag(1, −1): the mode λ = 1 is unstable and must be reached by B / seen by C.
/// let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -1.0]);
/// let e1 = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
/// let e2 = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
/// assert!(check_stabilizable(&a, &e1).is_ok());
/// assert!(check_stabilizable(&a, &e2).is_err()); // λ = 1 uncontrollable
/// assert!(check_detectable(&a, &e1.transpose()).is_ok());
/// assert!(check_detectable(&a, &e2.transpose()).is_err()); // λ = 1 unobservable
///
/// // Assumption 5 with the paper's oscillator S (λ = ±i): holds for B = C = I,
/// // fails with one input for two outputs (m < z).
/// let a = DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]);
/// let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
/// let i2 = DMatrix::identity(2, 2);
/// assert!(check_rank_condition(&a, &i2, &i2, &s).is_ok());
/// assert!(check_rank_condition(&a, &e1, &i2, &s).is_err());
/// ```
pub fn check_stabilizable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<(), RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty("B", b)?;
    check_shape("B", b, n, b.ncols())?;
    match unstabilizable_mode(a, b) {
        None => Ok(()),
        Some((l, rank)) => Err(RegulatorError::NotStabilizable {
            re: l.re,
            im: l.im,
            rank,
            needed: n,
        }),
    }
}

pub(crate) fn check_detectable_named(
    pair: &'static str,
    cname: &'static str,
    a: &DMatrix<f64>,
    c: &DMatrix<f64>,
) -> Result<(), RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty(cname, c)?;
    check_shape(cname, c, c.nrows(), n)?;
    match unstabilizable_mode(&a.transpose(), &c.transpose()) {
        None => Ok(()),
        Some((l, rank)) => Err(RegulatorError::NotDetectable {
            pair,
            // The eigenvalues of Aᵀ are those of A; report λ of A.
            re: l.re,
            im: l.im,
            rank,
            needed: n,
        }),
    }
}

/// Checks that (A, C) is detectable (Assumption 4): every eigenvalue λ of A
/// with Re λ ≥ 0 satisfies rank [A − λI; C] = n (dual PBH test, same
/// tolerances as [`check_stabilizable`]). See the example on
/// [`check_stabilizable`].
///
/// # Errors
/// [`RegulatorError::NotDetectable`] naming the eigenvalue; shape errors.
pub fn check_detectable(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<(), RegulatorError> {
    check_detectable_named("(A, C)", "C", a, c)
}

/// Checks the rank condition of Assumption 5:
/// rank [[A − λI, B], [C, 0]] = n + z for every eigenvalue λ of S.
/// See the example on [`check_stabilizable`].
///
/// The rank is computed in complex arithmetic from an SVD, counting singular
/// values above [`RANK_RTOL`] · σ_max. (With fewer inputs than outputs, m < z,
/// the condition fails at every λ.)
///
/// # Errors
/// [`RegulatorError::RankCondition`] naming λ, the rank found and n + z; shape errors.
pub fn check_rank_condition(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<(), RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty("B", b)?;
    check_shape("B", b, n, b.ncols())?;
    check_nonempty("C", c)?;
    check_shape("C", c, c.nrows(), n)?;
    check_square("S", s)?;
    let (m, z) = (b.ncols(), c.nrows());
    let mut seen: Vec<Complex<f64>> = Vec::new();
    let snorm = s.norm().max(1.0);
    for l in eigenvalues_desc(s) {
        if seen.iter().any(|x| (x - l).norm() <= 1e-12 * snorm) {
            continue;
        }
        seen.push(l);
        let mut mat = DMatrix::<Complex<f64>>::zeros(n + z, n + m);
        mat.view_mut((0, 0), (n, n)).copy_from(&to_complex(a));
        for i in 0..n {
            mat[(i, i)] -= l;
        }
        mat.view_mut((0, n), (n, m)).copy_from(&to_complex(b));
        mat.view_mut((n, 0), (z, n)).copy_from(&to_complex(c));
        let rank = complex_rank(mat);
        if rank < n + z {
            return Err(RegulatorError::RankCondition {
                re: l.re,
                im: l.im,
                rank,
                needed: n + z,
            });
        }
    }
    Ok(())
}
