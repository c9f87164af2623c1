//! Input validation and the structural checks of Assumptions 4 and 5.

use nalgebra::{Complex, DMatrix};
use serde::Serialize;

use crate::RegulatorError;
use crate::scaling::{balance_diag, columns_to, rows_div, ruiz, similarity};

/// Relative tolerance of every numerical rank decision: a singular value σᵢ counts
/// towards the rank when σᵢ > `RANK_RTOL` · σ_max of the tested matrix.
pub const RANK_RTOL: f64 = 1e-10;

/// Relative tolerance of the symmetry check of the weights Q and U:
/// ‖X − Xᵀ‖_F ≤ `SYMMETRY_RTOL` · ‖X‖_F.
pub const SYMMETRY_RTOL: f64 = 1e-10;

/// An eigenvalue λ of A counts as "not stable" (Re λ ≥ 0 in the PBH tests) when
/// Re λ ≥ −`STABILITY_RTOL` · |λ| − 100 ε ‖A_bal‖_F (A_bal: A balanced by a
/// diagonal similarity), a threshold that scales with A and does not depend on
/// the units of the states.
pub const STABILITY_RTOL: f64 = 1e-10;

/// A simple eigenvalue λ of A is uncontrollable when its controllability
/// measure max_j |wᴴb_j| / Σ_k |w_k||b_kj| (w the left eigenvector, b_j the
/// columns of B) is at most `MODE_RTOL`. The measure is invariant under
/// A → αA, B → BT_in (diagonal T_in) and every diagonal state similarity.
pub const MODE_RTOL: f64 = 1e-8;

/// Eigenvalues of A closer than `CLUSTER_RTOL` · ‖A_bal‖_F to another one are
/// treated as a cluster (possibly a multiple or defective eigenvalue) and
/// decided by the controllability staircase instead of the eigenvector test.
pub const CLUSTER_RTOL: f64 = 1e-5;

/// Assumption 5 nearly fails (a warning, [`NearTransmissionZero`]) when a
/// transmission zero of (A, B, C) lies within `NEAR_ZERO_RTOL` ·
/// max(‖A_bal‖_F, ‖S‖_F) of an eigenvalue of S.
pub const NEAR_ZERO_RTOL: f64 = 1e-6;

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
                    value: m[(i, j)],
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

/// Eigenvalues of a real square matrix, sorted deterministically: by real part
/// descending, then imaginary part descending.
pub(crate) fn eigenvalues_desc(m: &DMatrix<f64>) -> Vec<Complex<f64>> {
    if m.nrows() == 0 {
        return Vec::new();
    }
    // faer's multishift QR (blocked, with aggressive early deflation); nalgebra's
    // unblocked Schur iteration as the fallback if it reports non-convergence.
    let n = m.nrows();
    let faer_ev = faer::Mat::<f64>::from_fn(n, n, |i, j| m[(i, j)]).eigenvalues();
    let mut ev: Vec<Complex<f64>> = match faer_ev {
        Ok(ev) => ev.iter().map(|z| Complex::new(z.re, z.im)).collect(),
        Err(_) => m.complex_eigenvalues().iter().copied().collect(),
    };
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

/// An uncontrollable mode that is not stable, with its witness.
struct Mode {
    lambda: Complex<f64>,
    rank: usize,
    measure: f64,
}

/// Controllability measure of a simple eigenvalue λ of A: w the left
/// singular vector of A − λI of the smallest singular value (the left
/// eigenvector), measure [`measure_of`]`(w, B)`. Exactly invariant under
/// diagonal state similarities. O(n³) per eigenvalue (a complex SVD with U):
/// the fallback of [`LeftEigenvectors`].
fn mode_measure(a: &DMatrix<f64>, b: &DMatrix<f64>, lambda: Complex<f64>) -> f64 {
    let n = a.nrows();
    let mut m = to_complex(a);
    for i in 0..n {
        m[(i, i)] -= lambda;
    }
    let svd = m.svd(true, false);
    let Some(u) = svd.u else {
        return 0.0;
    };
    let k = svd
        .singular_values
        .iter()
        .enumerate()
        .fold(
            (0, f64::INFINITY),
            |acc, (i, &s)| if s < acc.1 { (i, s) } else { acc },
        )
        .0;
    let w: Vec<Complex<f64>> = u.column(k).iter().copied().collect();
    measure_of(&w, b)
}

/// max_j |wᴴb_j| / Σ_k |w_k||b_kj| (0 when every product w_k b_kj vanishes):
/// invariant under scaling and phase of w and under scaling of each column of B.
fn measure_of(w: &[Complex<f64>], b: &DMatrix<f64>) -> f64 {
    let mut best = 0.0_f64;
    // |w_k| once, not once per column of B.
    let wabs: Vec<f64> = w.iter().map(|wi| wi.norm()).collect();
    for j in 0..b.ncols() {
        let mut dot = Complex::new(0.0, 0.0);
        let mut den = 0.0;
        for (i, (wi, wa)) in w.iter().zip(&wabs).enumerate() {
            dot += wi.conj() * b[(i, j)];
            den += wa * b[(i, j)].abs();
        }
        if den > 0.0 {
            best = best.max(dot.norm() / den);
        }
    }
    best
}

/// All left eigenvectors of A at once, from one eigendecomposition of Aᵀ
/// (faer): Aᵀv = μv transposes to vᵀA = μvᵀ, so w = v̄ is the left eigenvector
/// (wᴴA = μwᴴ) of the eigenvalue μ. One O(n³) decomposition instead of a
/// complex SVD per not-stable eigenvalue (n = 200: about 100 SVDs of 200 × 200).
struct LeftEigenvectors {
    values: Vec<Complex<f64>>,
    vectors: faer::Mat<faer::c64>,
}

impl LeftEigenvectors {
    fn of(a: &DMatrix<f64>) -> Option<Self> {
        let n = a.nrows();
        let at = faer::Mat::<f64>::from_fn(n, n, |i, j| a[(j, i)]);
        let e = at.eigen().ok()?;
        let s = e.S();
        let values = (0..n)
            .map(|k| {
                let z = s[k];
                Complex::new(z.re, z.im)
            })
            .collect();
        Some(Self {
            values,
            vectors: e.U().to_owned(),
        })
    }

    /// The left eigenvector of the eigenvalue nearest λ, if within `radius`.
    fn near(&self, lambda: Complex<f64>, radius: f64) -> Option<Vec<Complex<f64>>> {
        let (k, d) = self
            .values
            .iter()
            .enumerate()
            .map(|(k, m)| (k, (m - lambda).norm()))
            .min_by(|x, y| x.1.total_cmp(&y.1))?;
        (d <= radius).then(|| {
            (0..self.vectors.nrows())
                .map(|i| {
                    let z = self.vectors[(i, k)];
                    // w = v̄.
                    Complex::new(z.re, -z.im)
                })
                .collect()
        })
    }
}

/// A necessary condition for a Hurwitz A fails: the characteristic
/// polynomial sⁿ + c₁sⁿ⁻¹ + c₂sⁿ⁻² + … of a Hurwitz matrix has every cᵢ > 0,
/// and c₁ = −tr A, c₂ = ((tr A)² − tr A²)/2 (O(n²)). `true` means A has an
/// eigenvalue with Re λ ≥ 0; `false` decides nothing. Only chooses the order
/// of the computations in [`unstabilizable_mode`], never a verdict.
fn surely_not_hurwitz(a: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    let tr = a.trace();
    let mut tr2 = 0.0;
    for i in 0..n {
        for j in 0..n {
            tr2 += a[(i, j)] * a[(j, i)];
        }
    }
    tr >= 0.0 || (n >= 2 && tr * tr - tr2 <= 0.0)
}

/// σ_min / σ_max of a complex matrix (0 for a zero matrix).
fn relative_sigma_min(m: DMatrix<Complex<f64>>, k: usize) -> f64 {
    let mut sv: Vec<f64> = m.singular_values().iter().copied().collect();
    sv.sort_by(|x, y| y.total_cmp(x));
    let smax = sv.first().copied().unwrap_or(0.0);
    if smax == 0.0 || k == 0 {
        return 0.0;
    }
    sv.get(k - 1).copied().unwrap_or(0.0) / smax
}

/// The first uncontrollable mode of (A, B) that is not stable, if any.
///
/// A is balanced by a diagonal similarity (powers of two, exact), B's rows
/// follow. Each not-stable eigenvalue that is simple (no other eigenvalue
/// within [`CLUSTER_RTOL`] · ‖A_bal‖_F) is decided by [`mode_measure`]; the
/// eigenvalues of a cluster by the orthogonal staircase on (A_bal, B̂), B̂ the
/// columns of B_bal scaled to ‖A_bal‖_F, with rank decisions at
/// [`RANK_RTOL`] relative.
fn unstabilizable_mode(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Option<Mode> {
    let n = a.nrows();
    let d = balance_diag(a);
    let ab = similarity(a, &d);
    let bb = rows_div(b, &d);
    let anorm = ab.norm();
    // When A surely has an eigenvalue with Re λ ≥ 0 (a left eigenvector will
    // be needed unless it is clustered), the one eigendecomposition gives the
    // eigenvalues too; otherwise the eigenvalues alone come first and the
    // eigenvectors only if a simple not-stable eigenvalue turns up.
    let mut left: Option<Option<LeftEigenvectors>> = None;
    let ev = if surely_not_hurwitz(&ab) {
        let l = LeftEigenvectors::of(&ab);
        let ev = l.as_ref().map(|l| {
            let mut ev = l.values.clone();
            ev.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
            ev
        });
        left = Some(l);
        ev.unwrap_or_else(|| eigenvalues_desc(&ab))
    } else {
        eigenvalues_desc(&ab)
    };
    let eps_abs = 100.0 * f64::EPSILON * anorm;
    let radius = CLUSTER_RTOL * anorm;
    let bhat = columns_to(&bb, if anorm > 0.0 { anorm } else { 1.0 });
    let mut block_ev: Option<Vec<Complex<f64>>> = None;
    for (i, l) in ev.iter().enumerate() {
        if l.re < -(STABILITY_RTOL * l.norm()) - eps_abs {
            continue;
        }
        let clustered = ev
            .iter()
            .enumerate()
            .any(|(j, m)| j != i && (m - l).norm() <= radius);
        if !clustered {
            // A simple eigenvalue: its left eigenvector from the one
            // decomposition (it lies within rounding of the eigenvalue of
            // the same matrix), else by SVD.
            let left = left.get_or_insert_with(|| LeftEigenvectors::of(&ab));
            let measure = match left.as_ref().and_then(|e| e.near(*l, 0.5 * radius)) {
                Some(w) => measure_of(&w, &bb),
                None => mode_measure(&ab, &bb, *l),
            };
            if measure <= MODE_RTOL {
                return Some(Mode {
                    lambda: *l,
                    rank: n - 1,
                    measure,
                });
            }
        } else {
            let blk =
                block_ev.get_or_insert_with(|| eigenvalues_desc(&uncontrollable_block(&ab, &bhat)));
            if blk
                .iter()
                .any(|m| (m - l).norm() <= 10.0 * radius.max(eps_abs))
            {
                let mut mat = DMatrix::<Complex<f64>>::zeros(n, n + b.ncols());
                mat.view_mut((0, 0), (n, n)).copy_from(&to_complex(&ab));
                for k in 0..n {
                    mat[(k, k)] -= *l;
                }
                mat.view_mut((0, n), (n, b.ncols()))
                    .copy_from(&to_complex(&bhat));
                let measure = relative_sigma_min(mat.clone(), n);
                return Some(Mode {
                    lambda: *l,
                    rank: complex_rank(mat).min(n - 1),
                    measure,
                });
            }
        }
    }
    None
}

/// Checks that (A, B) is stabilizable (Assumption 4): every eigenvalue λ of A
/// with Re λ ≥ 0 satisfies rank [A − λI, B] = n (PBH test).
///
/// The test does not depend on the units: A is first balanced by a diagonal
/// similarity; a simple not-stable eigenvalue λ (Re λ ≥ −[`STABILITY_RTOL`]·|λ|
/// − 100ε‖A_bal‖_F) is uncontrollable when its measure
/// max_j |wᴴb_j| / Σ_k |w_k||b_kj| ≤ [`MODE_RTOL`] (w its left eigenvector),
/// which is invariant under A → αA, B → BT (T diagonal) and diagonal state
/// similarities; eigenvalues in a cluster (within [`CLUSTER_RTOL`]) are
/// decided by an orthogonal controllability staircase on the balanced pair
/// with B's columns scaled to ‖A_bal‖_F (rank decisions at [`RANK_RTOL`]).
/// Among several offending eigenvalues the one with the largest real part is
/// reported, with its measure (the relative smallest singular value of the
/// scaled [A − λI, B] for a cluster).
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
        Some(m) => Err(RegulatorError::NotStabilizable {
            re: m.lambda.re,
            im: m.lambda.im,
            rank: m.rank,
            needed: n,
            measure: m.measure,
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
        Some(m) => Err(RegulatorError::NotDetectable {
            pair,
            // The eigenvalues of Aᵀ are those of A; report λ of A.
            re: m.lambda.re,
            im: m.lambda.im,
            rank: m.rank,
            needed: n,
            measure: m.measure,
        }),
    }
}

/// Checks that (A, C) is detectable (Assumption 4): every eigenvalue λ of A
/// with Re λ ≥ 0 satisfies rank [A − λI; C] = n (the dual of
/// [`check_stabilizable`] on (Aᵀ, Cᵀ), same scale-invariant tests).
/// See the example on [`check_stabilizable`].
///
/// # Errors
/// [`RegulatorError::NotDetectable`] naming the eigenvalue; shape errors.
pub fn check_detectable(a: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<(), RegulatorError> {
    check_detectable_named("(A, C)", "C", a, c)
}

/// A transmission zero of (A, B, C) close to an eigenvalue of S: Assumption 5
/// holds, but barely, and Γ of the regulator equations is large (of the
/// order of 1/distance).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NearTransmissionZero {
    /// The eigenvalue λ of S, (re, im).
    pub eigenvalue: (f64, f64),
    /// The transmission zero found near it, (re, im).
    pub zero: (f64, f64),
    /// |zero − λ|.
    pub distance: f64,
    /// |zero − λ| / max(‖A_bal‖_F, ‖S‖_F).
    pub relative_distance: f64,
    /// The bound [`NEAR_ZERO_RTOL`] the relative distance is below.
    pub tolerance: f64,
}

/// The Rosenbrock matrix [[A − λI, B], [C, 0]] in complex arithmetic.
fn rosenbrock(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    lambda: Complex<f64>,
) -> DMatrix<Complex<f64>> {
    let (n, m, z) = (a.nrows(), b.ncols(), c.nrows());
    let mut mat = DMatrix::<Complex<f64>>::zeros(n + z, n + m);
    mat.view_mut((0, 0), (n, n)).copy_from(&to_complex(a));
    for i in 0..n {
        mat[(i, i)] -= lambda;
    }
    mat.view_mut((0, n), (n, m)).copy_from(&to_complex(b));
    mat.view_mut((n, 0), (z, n)).copy_from(&to_complex(c));
    mat
}

/// Newton's iteration for a zero of the pencil P(s) = [[A − sI, B], [C, 0]]
/// from s = λ, on the row/column scaling (r, c) fixed at λ: with (σ, u, v) the
/// smallest singular triplet of P(s), s ← s + σ / (uᴴ E v), E = r·diag(I, 0)·c.
/// Quadratic for a simple zero; `None` when it does not settle in 30 steps or
/// the zero runs off to infinity.
fn locate_zero(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    lambda: Complex<f64>,
    rs: &[f64],
    cs: &[f64],
    scale: f64,
) -> Option<Complex<f64>> {
    let n = a.nrows();
    let k = n + c.nrows();
    let mut s = lambda;
    for _ in 0..30 {
        let mut p = rosenbrock(a, b, c, s);
        for i in 0..p.nrows() {
            for j in 0..p.ncols() {
                p[(i, j)] *= rs[i] * cs[j];
            }
        }
        let svd = p.svd(true, true);
        let (u, vt) = (svd.u?, svd.v_t?);
        let mut idx: Vec<usize> = (0..svd.singular_values.len()).collect();
        idx.sort_by(|&x, &y| svd.singular_values[y].total_cmp(&svd.singular_values[x]));
        let j = *idx.get(k - 1)?;
        let sigma = svd.singular_values[j];
        let mut uev = Complex::new(0.0, 0.0);
        for i in 0..n {
            // (uᴴ E v) with E = diag(rs) [I 0; 0 0] diag(cs); v = conj(row j of Vᴴ).
            uev += u[(i, j)].conj() * rs[i] * cs[i] * vt[(j, i)].conj();
        }
        if uev.norm() <= 1e-14 {
            return None;
        }
        let delta = Complex::new(sigma, 0.0) / uev;
        s += delta;
        if !s.re.is_finite() || !s.im.is_finite() || (s - lambda).norm() > 1e3 * scale {
            return None;
        }
        if delta.norm() <= 1e-15 * scale.max(s.norm()) || sigma == 0.0 {
            return Some(s);
        }
    }
    None
}

/// Checks the rank condition of Assumption 5:
/// rank [[A − λI, B], [C, 0]] = n + z for every eigenvalue λ of S, and
/// returns the eigenvalues where it nearly fails.
/// See the example on [`check_stabilizable`].
///
/// The rank is computed in complex arithmetic from an SVD of the
/// Ruiz-equilibrated matrix (row and column scalings by powers of two, so the
/// decision does not depend on the units of states, inputs and outputs),
/// counting singular values above [`RANK_RTOL`] · σ_max. (With fewer inputs
/// than outputs, m < z, the condition fails at every λ.) Where the relative
/// smallest singular value is below 1e-3, the nearest transmission zero is
/// located by Newton's iteration on the smallest singular triplet; a zero
/// within [`NEAR_ZERO_RTOL`] · max(‖A_bal‖_F, ‖S‖_F) of λ is returned as a
/// [`NearTransmissionZero`].
///
/// # Errors
/// [`RegulatorError::RankCondition`] naming λ, the rank found and n + z; shape errors.
pub fn rank_condition_margin(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<Vec<NearTransmissionZero>, RegulatorError> {
    let n = check_square("A", a)?;
    check_nonempty("B", b)?;
    check_shape("B", b, n, b.ncols())?;
    check_nonempty("C", c)?;
    check_shape("C", c, c.nrows(), n)?;
    check_square("S", s)?;
    let z = c.nrows();
    let mut seen: Vec<Complex<f64>> = Vec::new();
    let snorm = s.norm();
    let abal = similarity(a, &balance_diag(a)).norm();
    let scale = abal.max(snorm).max(f64::MIN_POSITIVE);
    let mut near = Vec::new();
    for l in eigenvalues_desc(s) {
        if seen
            .iter()
            .any(|x| (x - l).norm() <= 1e-12 * snorm.max(1.0))
        {
            continue;
        }
        seen.push(l);
        let (eq, rs, cs) = ruiz(&rosenbrock(a, b, c, l));
        let sigma_min = relative_sigma_min(eq.clone(), n + z);
        let rank = complex_rank(eq);
        if rank < n + z {
            return Err(RegulatorError::RankCondition {
                re: l.re,
                im: l.im,
                rank,
                needed: n + z,
                sigma_min,
            });
        }
        if sigma_min < 1e-3
            && let Some(zero) = locate_zero(a, b, c, l, &rs, &cs, scale)
        {
            let distance = (zero - l).norm();
            if distance <= NEAR_ZERO_RTOL * scale {
                near.push(NearTransmissionZero {
                    eigenvalue: (l.re, l.im),
                    zero: (zero.re, zero.im),
                    distance,
                    relative_distance: distance / scale,
                    tolerance: NEAR_ZERO_RTOL,
                });
            }
        }
    }
    Ok(near)
}

/// Checks the rank condition of Assumption 5 (see [`rank_condition_margin`],
/// which also returns the near violations).
///
/// # Example
/// ```
/// use nalgebra::DMatrix;
/// use paboc_regulator::check_rank_condition;
///
/// // ẋ = −x + u, y = x; S with eigenvalues ±2i: rank [[A − λI, B], [C, 0]] = 2.
/// let (a, b, c) = (-DMatrix::identity(1, 1), DMatrix::identity(1, 1), DMatrix::identity(1, 1));
/// let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
/// check_rank_condition(&a, &b, &c, &s)?;
/// // With C = 0 the output cannot track anything: the rank drops at every λ.
/// assert!(check_rank_condition(&a, &b, &DMatrix::zeros(1, 1), &s).is_err());
/// # Ok::<(), paboc_regulator::RegulatorError>(())
/// ```
///
/// # Errors
/// [`RegulatorError::RankCondition`] naming λ, the rank found and n + z; shape errors.
pub fn check_rank_condition(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    c: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<(), RegulatorError> {
    rank_condition_margin(a, b, c, s).map(|_| ())
}

/// The first eigenvalue of `ev` that is not stable: Re λ ≥ −[`STABILITY_RTOL`]·|λ|
/// − 100 ε·`scale` (`scale`: a norm of the matrix), or NaN. Relative to each
/// eigenvalue's own magnitude, so a stiff stable spectrum such as
/// {−1e10, −1} passes on every scaling.
pub(crate) fn first_not_stable(
    ev: &[nalgebra::Complex<f64>],
    scale: f64,
) -> Option<nalgebra::Complex<f64>> {
    let eps_abs = 100.0 * f64::EPSILON * scale;
    ev.iter()
        .copied()
        .find(|l| l.re.is_nan() || l.re >= -(STABILITY_RTOL * l.norm()) - eps_abs)
}
