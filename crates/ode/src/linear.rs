//! The linear solver behind the Rosenbrock and BDF methods.
//!
//! A Rosenbrock step solves several systems with the one matrix `(1/(hγ))·I − J`; the
//! [`LinearSolver`] trait factorises that matrix once and solves in place. [`DenseLu`] is the
//! dense partial-pivoting LU used up to a few hundred unknowns; [`SparseLu`] (faer) serves large
//! swarms on a sparse [`Jacobian`]; [`AutoLu`] chooses between them by dimension.
//!
//! References: G. H. Golub, C. F. Van Loan, *Matrix Computations*, 4th ed., §3.4 (partial
//! pivoting); T. A. Davis, J. R. Gilbert, S. I. Larimore, E. G. Ng, "A column approximate
//! minimum degree ordering algorithm", ACM TOMS 30 (2004) 353–376 (faer's sparse LU).

use std::cell::RefCell;

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::linalg::lu::{LuRef, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

use crate::IluGmres;
use crate::Jacobian;
use crate::jacobian::Storage;

/// The matrix `shift·I − J` has a zero or non-finite pivot.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
#[error("matrix shift*I - J is singular (zero or non-finite pivot in column {column})")]
pub struct SingularMatrix {
    /// 0-based column where elimination broke down ([`DenseLu`]), or the first non-finite
    /// component of a probe solve ([`SparseLu`]; 0 when faer rejects the matrix outright).
    pub column: usize,
}

/// Factorises `shift·I − J` and solves with it, in place and without allocating per call.
pub trait LinearSolver {
    /// Factorises `shift·I − jac`, replacing any previous factorisation.
    ///
    /// # Errors
    /// [`SingularMatrix`] when a pivot is zero or not finite.
    fn factor(&mut self, jac: &Jacobian, shift: f64) -> Result<(), SingularMatrix>;

    /// Overwrites `rhs` with the solution `x` of `(shift·I − J)·x = rhs`, using the last
    /// [`factor`](Self::factor), which must have succeeded: after a failed factorisation the
    /// result is unspecified (the Rosenbrock solvers never solve then; they refactor).
    fn solve_in_place(&self, rhs: &mut [f64]);

    /// As [`solve_in_place`](Self::solve_in_place), but an iterative solver may stop as
    /// soon as the residual `r = rhs − (shift·I − J)·x` satisfies
    /// `sqrt(mean((weightsᵢ·rᵢ)²)) ≤ tol` (an inexact Newton step: the caller's own
    /// convergence test absorbs an error of that size), or when it meets its own relative
    /// tolerance, whichever comes first. Direct solvers solve exactly (the default).
    /// Weights that are not all positive and finite, or of the wrong length, are ignored.
    fn solve_in_place_to(&self, rhs: &mut [f64], weights: &[f64], tol: f64) {
        let _ = (weights, tol);
        self.solve_in_place(rhs);
    }

    /// Whether this solver wants the Jacobian stored sparse when the system declares a
    /// [`SparsityPattern`](crate::SparsityPattern) (the solver then allocates `nnz` values instead of `n²`).
    fn prefers_sparse(&self) -> bool {
        false
    }

    /// Iterations of an iterative solver over all solves so far (0 for a direct one).
    fn iterations(&self) -> u64 {
        0
    }

    /// Solves so far that missed their tolerance (their result was NaN; 0 for a direct one).
    fn failed_solves(&self) -> u64 {
        0
    }
}

/// Dense LU with partial (row) pivoting on a preallocated column-major buffer, with a
/// static-pattern fast path for sparse iteration matrices.
///
/// **Static-pattern path.** The entries of J that have been non-zero so far, plus the
/// diagonal, are closed under elimination without row exchanges (a symbolic pass, redone
/// only when a Jacobian has a non-zero outside the pattern). While that filled pattern holds
/// at most half the matrix, a factorisation copies and eliminates only its entries, with the
/// diagonal as pivot, accepted when `|a_kk| ≥ 0.1·max_{i>k} |a_ik|` at each step (threshold
/// pivoting as in SuperLU and UMFPACK); a rejected pivot redoes the factorisation with full
/// partial pivoting, and 16 rejections that are at least a quarter of the attempts switch
/// the path off. On the paper's loop (n = 44, 423 entries in the filled pattern) this cut
/// the instructions of a factorisation by 44 %.
///
/// **Partial pivoting.** Cost `n³/3` flops per factorisation; suited to `n` up to a few
/// hundred. After each
/// factorisation the non-zeros of L and U are gathered column by column, so a solve costs
/// `2·nnz(L + U)` flops instead of `2n²` (the closed loop's iteration matrix keeps ≈ 22 % of
/// its entries through elimination: 423–460 of 44² on the paper's loop). Zeros are skipped
/// exactly: for finite data the solution is bitwise the same as the dense triangular solves
/// (up to the sign of a zero: the dense path could turn −0 into +0 by subtracting 0·b).
#[derive(Clone, Debug, Default)]
pub struct DenseLu {
    n: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
    /// Strict lower part of L by columns: `l_ptr[k]..l_ptr[k+1]` index `l_row`/`l_val`.
    l_ptr: Vec<usize>,
    l_row: Vec<usize>,
    l_val: Vec<f64>,
    /// Strict upper part of U by columns, and U's diagonal.
    u_ptr: Vec<usize>,
    u_row: Vec<usize>,
    u_val: Vec<f64>,
    /// Reciprocals of U's diagonal (a multiply in the solve instead of a division on its
    /// critical path).
    u_inv: Vec<f64>,
    /// Whether the last factorisation exchanged rows (the static-pattern path never does).
    pivoted: bool,
    /// The static-pattern path (diagonal pivots on a precomputed fill pattern).
    fixed: FixedPattern,
}

/// Threshold of [`DenseLu`]'s static-pattern path: the diagonal pivot of step `k` is accepted
/// when `|a_kk| ≥ τ·max_{i>k} |a_ik|` (threshold partial pivoting with preference for the
/// diagonal, as in SuperLU's `diag_pivot_thresh` and UMFPACK's symmetric strategy; the
/// growth of the multipliers is then bounded by 1/τ per step).
const FIXED_PIVOT_THRESHOLD: f64 = 0.1;

/// The static-pattern path is used only while the filled pattern holds at most this
/// fraction of the n² entries (denser fill gains nothing over the dense elimination).
const FIXED_MAX_DENSITY: f64 = 0.5;

/// Symbolic data of [`DenseLu`]'s static-pattern path: the pattern of `shift·I − J` (every
/// entry that has been non-zero in a Jacobian so far, plus the diagonal) closed under
/// elimination without row exchanges, as index lists.
#[derive(Clone, Debug, Default)]
struct FixedPattern {
    /// No usable pattern (fill too dense, or the diagonal pivots were rejected too often).
    off: bool,
    /// `inside[p]`: the column-major position `p` lies in the filled pattern.
    inside: Vec<bool>,
    /// `u64::MAX` at the positions outside the pattern, 0 inside (for a branch-free,
    /// vectorised check that a Jacobian has no non-zero outside it).
    outside: Vec<u64>,
    /// The column-major positions of the pattern, diagonal included.
    pos: Vec<usize>,
    /// Rows below the diagonal of column `k`: `l_rows[l_start[k]..l_start[k + 1]]`.
    l_start: Vec<usize>,
    l_rows: Vec<usize>,
    /// Columns right of the diagonal of row `k`: `u_cols[u_start[k]..u_start[k + 1]]`.
    u_start: Vec<usize>,
    u_cols: Vec<usize>,
    /// Rows above the diagonal of column `k` (U by columns, for the solve).
    uc_start: Vec<usize>,
    uc_rows: Vec<usize>,
    /// Factorisations tried on the pattern, and those whose diagonal pivots were rejected.
    attempts: u64,
    rejections: u64,
}

impl FixedPattern {
    /// Rebuilds the filled pattern from `inside` (the entries that must be held): symbolic
    /// elimination in the natural order, `O(n·nnz)` on the boolean pattern.
    fn rebuild(&mut self, n: usize) {
        for k in 0..n {
            self.inside[k * n + k] = true;
        }
        let mut rows = Vec::with_capacity(n);
        let mut cols = Vec::with_capacity(n);
        for k in 0..n {
            rows.clear();
            cols.clear();
            rows.extend((k + 1..n).filter(|&i| self.inside[k * n + i]));
            cols.extend((k + 1..n).filter(|&j| self.inside[j * n + k]));
            for &j in &cols {
                for &i in &rows {
                    self.inside[j * n + i] = true;
                }
            }
        }
        let nnz = self.inside.iter().filter(|&&b| b).count();
        if nnz as f64 > FIXED_MAX_DENSITY * (n * n) as f64 {
            self.off = true;
            return;
        }
        self.outside.clear();
        self.outside
            .extend(self.inside.iter().map(|&b| if b { 0 } else { u64::MAX }));
        self.pos.clear();
        self.pos.extend(
            self.inside
                .iter()
                .enumerate()
                .filter(|(_, b)| **b)
                .map(|(p, _)| p),
        );
        self.l_start.clear();
        self.l_rows.clear();
        self.u_start.clear();
        self.u_cols.clear();
        self.uc_start.clear();
        self.uc_rows.clear();
        self.l_start.push(0);
        self.u_start.push(0);
        self.uc_start.push(0);
        for k in 0..n {
            let col = &self.inside[k * n..(k + 1) * n];
            self.l_rows.extend((k + 1..n).filter(|&i| col[i]));
            self.uc_rows.extend((0..k).filter(|&i| col[i]));
            self.u_cols
                .extend((k + 1..n).filter(|&j| self.inside[j * n + k]));
            self.l_start.push(self.l_rows.len());
            self.u_start.push(self.u_cols.len());
            self.uc_start.push(self.uc_rows.len());
        }
    }
}

impl DenseLu {
    /// Gathers the non-zeros of the factors (O(n²), no allocation once the buffers have grown).
    fn compress(&mut self) {
        let n = self.n;
        self.compress_by(|k| 0..k, |k| k + 1..n);
    }

    /// Gathers the factors' non-zeros among the candidate rows of each column `k`: `upper(k)`
    /// above the diagonal (for U), `lower(k)` below it (for L), each in increasing order.
    ///
    /// Branch-free compaction: every entry is written at the next free slot and the slot is
    /// kept only when the entry is non-zero (the buffers hold full triangles, so the write is
    /// always in range); a data-dependent branch per entry cost more than the eliminations.
    fn compress_by<A, B>(&mut self, upper: impl Fn(usize) -> A, lower: impl Fn(usize) -> B)
    where
        A: Iterator<Item = usize>,
        B: Iterator<Item = usize>,
    {
        let n = self.n;
        let lu = &self.lu;
        self.l_ptr.clear();
        self.u_ptr.clear();
        self.u_inv.clear();
        self.l_ptr.push(0);
        self.u_ptr.push(0);
        let (mut nl, mut nu) = (0, 0);
        for k in 0..n {
            let col = &lu[k * n..(k + 1) * n];
            for i in upper(k) {
                self.u_row[nu] = i;
                self.u_val[nu] = col[i];
                nu += usize::from(col[i] != 0.0);
            }
            for i in lower(k) {
                self.l_row[nl] = i;
                self.l_val[nl] = col[i];
                nl += usize::from(col[i] != 0.0);
            }
            self.u_inv.push(1.0 / col[k]);
            self.l_ptr.push(nl);
            self.u_ptr.push(nu);
        }
    }
}

impl DenseLu {
    /// The static-pattern path: `shift·I − J` from the column-major `j`, eliminated with
    /// diagonal pivots over the filled pattern only (no O(n²) pivot searches, column scans
    /// or compaction). Returns `false`, leaving `lu` unspecified for the caller's pivoting
    /// elimination from scratch, when a diagonal pivot fails the threshold test
    /// ([`FIXED_PIVOT_THRESHOLD`]) or the fill is too dense to gain.
    ///
    /// References: J. W. Demmel, S. C. Eisenstat, J. R. Gilbert, X. S. Li, J. W. H. Liu,
    /// "A supernodal approach to sparse partial pivoting", SIAM J. Matrix Anal. Appl. 20
    /// (1999) 720–755 (threshold pivoting with diagonal preference).
    fn factor_fixed(&mut self, j: &[f64], shift: f64) -> bool {
        let n = self.n;
        let fp = &mut self.fixed;
        if fp.inside.len() != n * n {
            *fp = FixedPattern {
                inside: vec![false; n * n],
                ..FixedPattern::default()
            };
        }
        // A non-zero of J outside the pattern widens it. (Branch-free OR over the bits
        // without the sign, so ±0 are zeros and the loop vectorises.)
        let stray = j
            .iter()
            .zip(&fp.outside)
            .fold(0_u64, |acc, (&v, &m)| acc | ((v.to_bits() << 1) & m));
        if stray != 0 || fp.l_start.len() != n + 1 {
            for (inn, &v) in fp.inside.iter_mut().zip(j) {
                *inn |= v != 0.0;
            }
            fp.rebuild(n);
            if fp.off {
                return false;
            }
        }
        fp.attempts += 1;
        // Only the pattern's entries are copied: the elimination below reads nothing else
        // (the pivoting path copies the whole matrix again if it is needed).
        let lu = &mut self.lu;
        for &p in &fp.pos {
            lu[p] = -j[p];
        }
        for k in 0..n {
            lu[k * n + k] += shift;
        }
        for k in 0..n {
            let rows = &fp.l_rows[fp.l_start[k]..fp.l_start[k + 1]];
            let (left, right) = lu.split_at_mut((k + 1) * n);
            let colk = &mut left[k * n..];
            let piv = colk[k];
            let big = rows.iter().fold(0.0_f64, |m, &i| m.max(colk[i].abs()));
            // (A NaN anywhere fails the comparison: the pivoting path then reports it.)
            if !(piv.is_finite() && piv != 0.0 && piv.abs() >= FIXED_PIVOT_THRESHOLD * big) {
                fp.rejections += 1;
                if fp.rejections >= 16 && fp.rejections * 4 >= fp.attempts {
                    fp.off = true;
                }
                return false;
            }
            let inv = 1.0 / piv;
            for &i in rows {
                colk[i] *= inv;
            }
            for &c in &fp.u_cols[fp.u_start[k]..fp.u_start[k + 1]] {
                let colj = &mut right[(c - k - 1) * n..(c - k) * n];
                let akj = colj[k];
                if akj != 0.0 {
                    for &i in rows {
                        colj[i] -= colk[i] * akj;
                    }
                }
            }
        }
        // The factors' non-zeros by the pattern's lists, rows in their natural order.
        let fp = std::mem::take(&mut self.fixed);
        self.compress_by(
            |k| {
                fp.uc_rows[fp.uc_start[k]..fp.uc_start[k + 1]]
                    .iter()
                    .copied()
            },
            |k| fp.l_rows[fp.l_start[k]..fp.l_start[k + 1]].iter().copied(),
        );
        self.fixed = fp;
        for (k, p) in self.piv.iter_mut().enumerate() {
            *p = k;
        }
        self.pivoted = false;
        true
    }

    /// Factorisations tried on the static-pattern path so far, and those among them whose
    /// diagonal pivots it rejected (they were redone with partial pivoting).
    pub fn fixed_pattern_stats(&self) -> (u64, u64) {
        (self.fixed.attempts, self.fixed.rejections)
    }

    /// An empty factorisation; buffers are sized on the first [`LinearSolver::factor`].
    pub fn new() -> Self {
        Self::default()
    }
}

impl LinearSolver for DenseLu {
    fn factor(&mut self, jac: &Jacobian, shift: f64) -> Result<(), SingularMatrix> {
        let n = jac.dim();
        if self.n != n {
            self.n = n;
            self.lu = vec![0.0; n * n];
            self.piv = vec![0; n];
            // Room for full triangles: later factorisations with more fill do
            // not reallocate (a step allocates nothing).
            let tri = n * n.saturating_sub(1) / 2;
            for v in [&mut self.l_row, &mut self.u_row] {
                *v = vec![0; tri];
            }
            for v in [&mut self.l_val, &mut self.u_val] {
                *v = vec![0.0; tri];
            }
            self.fixed = FixedPattern::default();
            self.l_ptr.reserve(n + 1);
            self.u_ptr.reserve(n + 1);
            self.u_inv.reserve(n);
        }
        if let Some(m) = jac.as_dense() {
            if !self.fixed.off && self.factor_fixed(m.as_slice(), shift) {
                return Ok(());
            }
            for (d, s) in self.lu.iter_mut().zip(m.as_slice()) {
                *d = -s;
            }
        } else {
            let m = jac.to_dense();
            for (d, s) in self.lu.iter_mut().zip(m.as_slice()) {
                *d = -s;
            }
        }
        for i in 0..n {
            self.lu[i * n + i] += shift;
        }
        let lu = &mut self.lu;
        for k in 0..n {
            // Pivot search in column k (contiguous).
            let col = &lu[k * n..(k + 1) * n];
            let mut p = k;
            let mut best = col[k].abs();
            for (i, v) in col.iter().enumerate().skip(k + 1) {
                let a = v.abs();
                if a > best {
                    best = a;
                    p = i;
                }
            }
            if best == 0.0 || !best.is_finite() {
                return Err(SingularMatrix { column: k });
            }
            self.piv[k] = p;
            if p != k {
                for j in 0..n {
                    lu.swap(j * n + k, j * n + p);
                }
            }
            let (left, right) = lu.split_at_mut((k + 1) * n);
            let colk = &mut left[k * n..];
            let inv = 1.0 / colk[k];
            for v in &mut colk[k + 1..] {
                *v *= inv;
            }
            let colk = &colk[k + 1..];
            for colj in right.chunks_exact_mut(n) {
                let akj = colj[k];
                if akj != 0.0 {
                    for (x, l) in colj[k + 1..].iter_mut().zip(colk) {
                        *x -= l * akj;
                    }
                }
            }
        }
        self.pivoted = self.piv.iter().enumerate().any(|(k, &p)| p != k);
        self.compress();
        Ok(())
    }

    fn solve_in_place(&self, b: &mut [f64]) {
        let n = self.n;
        if self.pivoted {
            for k in 0..n {
                b.swap(k, self.piv[k]);
            }
        }
        for (k, w) in self.l_ptr.windows(2).enumerate() {
            let bk = b[k];
            if bk != 0.0 {
                let (rows, vals) = (&self.l_row[w[0]..w[1]], &self.l_val[w[0]..w[1]]);
                for (&i, &l) in rows.iter().zip(vals) {
                    b[i] -= l * bk;
                }
            }
        }
        for (k, w) in self.u_ptr.windows(2).enumerate().rev() {
            let bk = b[k] * self.u_inv[k];
            b[k] = bk;
            if bk != 0.0 {
                let (rows, vals) = (&self.u_row[w[0]..w[1]], &self.u_val[w[0]..w[1]]);
                for (&i, &u) in rows.iter().zip(vals) {
                    b[i] -= u * bk;
                }
            }
        }
    }
}

/// Sparse LU of `shift·I − J` with faer (COLAMD column ordering, partial row pivoting;
/// simplicial or supernodal by faer's own threshold), for large systems whose Jacobian has a
/// declared [`SparsityPattern`](crate::SparsityPattern).
///
/// The structure of `shift·I − J` (the pattern plus the diagonal) and its symbolic
/// factorisation are computed on the first [`LinearSolver::factor`] and reused while the
/// Jacobian's structure stays the same; each factorisation then only redoes the numeric part.
/// Cost per solve is proportional to the fill of the factors instead of `n²`.
///
/// References: T. A. Davis, J. R. Gilbert, S. I. Larimore, E. G. Ng, "A column approximate
/// minimum degree ordering algorithm", ACM TOMS 30 (2004) 353–376; faer's sparse LU
/// (`faer::sparse::linalg::lu`).
pub struct SparseLu {
    n: usize,
    /// Structure of `shift·I − J`: the Jacobian's pattern with the diagonal added.
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    values: Vec<f64>,
    /// For each stored Jacobian value, its position in `values`.
    from_jac: Vec<usize>,
    /// Position of each diagonal entry in `values`.
    diag: Vec<usize>,
    /// The Jacobian structure the above was built for.
    jac_col_ptr: Vec<usize>,
    jac_row_idx: Vec<usize>,
    symbolic: Option<SymbolicLu<usize>>,
    numeric: NumericLu<usize, f64>,
    factored: bool,
    probe: Vec<f64>,
    factor_mem: MemBuffer,
    solve_mem: RefCell<MemBuffer>,
}

impl std::fmt::Debug for SparseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SparseLu")
            .field("n", &self.n)
            .field("nnz", &self.row_idx.len())
            .field("factored", &self.factored)
            .finish_non_exhaustive()
    }
}

impl Default for SparseLu {
    fn default() -> Self {
        Self::new()
    }
}

impl SparseLu {
    /// An empty factorisation; structure and buffers are set up on the first factorisation.
    pub fn new() -> Self {
        Self {
            n: 0,
            col_ptr: Vec::new(),
            row_idx: Vec::new(),
            values: Vec::new(),
            from_jac: Vec::new(),
            diag: Vec::new(),
            jac_col_ptr: Vec::new(),
            jac_row_idx: Vec::new(),
            symbolic: None,
            numeric: NumericLu::new(),
            factored: false,
            probe: Vec::new(),
            factor_mem: MemBuffer::new(faer::dyn_stack::StackReq::EMPTY),
            solve_mem: RefCell::new(MemBuffer::new(faer::dyn_stack::StackReq::EMPTY)),
        }
    }

    /// Stored entries of `shift·I − J` (pattern plus diagonal) of the last factorisation.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Builds the structure of `shift·I − J` from the Jacobian's CSC structure.
    fn set_structure(
        &mut self,
        n: usize,
        jcp: &[usize],
        jri: &[usize],
    ) -> Result<(), SingularMatrix> {
        // Forget the old structure first: if the symbolic factorisation below
        // fails, the next `factor` rebuilds instead of pairing new values with
        // a stale symbolic factorisation.
        self.symbolic = None;
        self.jac_col_ptr.clear();
        self.jac_row_idx.clear();
        self.n = n;
        self.col_ptr.clear();
        self.row_idx.clear();
        self.from_jac.clear();
        self.diag.clear();
        self.col_ptr.push(0);
        for c in 0..n {
            let rows = &jri[jcp[c]..jcp[c + 1]];
            let mut diag_done = false;
            for &r in rows {
                if !diag_done && r > c {
                    self.diag.push(self.row_idx.len());
                    self.row_idx.push(c);
                    diag_done = true;
                }
                if r == c {
                    self.diag.push(self.row_idx.len());
                    diag_done = true;
                }
                self.from_jac.push(self.row_idx.len());
                self.row_idx.push(r);
            }
            if !diag_done {
                self.diag.push(self.row_idx.len());
                self.row_idx.push(c);
            }
            self.col_ptr.push(self.row_idx.len());
        }
        self.values = vec![0.0; self.row_idx.len()];
        self.jac_col_ptr = jcp.to_vec();
        self.jac_row_idx = jri.to_vec();
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let symbolic = factorize_symbolic_lu(sym, Default::default())
            .map_err(|_| SingularMatrix { column: 0 })?;
        self.factor_mem = MemBuffer::new(
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
        );
        self.solve_mem = RefCell::new(MemBuffer::new(
            symbolic.solve_in_place_scratch::<f64>(1, Par::Seq),
        ));
        self.symbolic = Some(symbolic);
        Ok(())
    }
}

impl LinearSolver for SparseLu {
    fn factor(&mut self, jac: &Jacobian, shift: f64) -> Result<(), SingularMatrix> {
        self.factored = false;
        let n = jac.dim();
        let dense_copy;
        let (jcp, jri, jv): (&[usize], &[usize], &[f64]) = match &jac.storage {
            Storage::Sparse {
                col_ptr,
                row_idx,
                values,
                ..
            } => (col_ptr, row_idx, values),
            Storage::Dense(m) => {
                // Dense input: every entry is structural (correct, but no sparsity to exploit).
                let cp: Vec<usize> = (0..=n).map(|c| c * n).collect();
                let ri: Vec<usize> = (0..n * n).map(|k| k % n).collect();
                dense_copy = (cp, ri);
                (&dense_copy.0, &dense_copy.1, m.as_slice())
            }
        };
        if self.symbolic.is_none()
            || self.n != n
            || self.jac_col_ptr != jcp
            || self.jac_row_idx != jri
        {
            self.set_structure(n, jcp, jri)?;
        }
        self.values.fill(0.0);
        for (&pos, &v) in self.from_jac.iter().zip(jv) {
            self.values[pos] = -v;
        }
        for &d in &self.diag {
            self.values[d] += shift;
        }
        if self.values.iter().any(|v| !v.is_finite()) {
            return Err(SingularMatrix { column: 0 });
        }
        let Some(symbolic) = self.symbolic.as_ref() else {
            return Err(SingularMatrix { column: 0 });
        };
        let sym = SymbolicSparseColMatRef::new_checked(n, n, &self.col_ptr, None, &self.row_idx);
        let a = SparseColMatRef::new(sym, &self.values);
        let stack = MemStack::new(&mut self.factor_mem);
        symbolic
            .factorize_numeric_lu(&mut self.numeric, a, Par::Seq, stack, Default::default())
            .map_err(|_| SingularMatrix { column: 0 })?;
        self.factored = true;
        // faer completes the numeric factorisation even with a zero pivot; a probe solve with
        // b = 1 finds it (one extra solve per factorisation, no allocation).
        let mut probe = std::mem::take(&mut self.probe);
        probe.clear();
        probe.resize(n, 1.0);
        self.solve_in_place(&mut probe);
        let bad = probe.iter().position(|v| !v.is_finite());
        self.probe = probe;
        if let Some(column) = bad {
            self.factored = false;
            return Err(SingularMatrix { column });
        }
        Ok(())
    }

    fn solve_in_place(&self, rhs: &mut [f64]) {
        let (Some(symbolic), true) = (self.symbolic.as_ref(), self.factored) else {
            return;
        };
        let lu = LuRef::new_unchecked(symbolic, &self.numeric);
        let n = rhs.len();
        let mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        let mut mem = self.solve_mem.borrow_mut();
        lu.solve_in_place_with_conj(Conj::No, mat, Par::Seq, MemStack::new(&mut mem));
    }

    fn prefers_sparse(&self) -> bool {
        true
    }
}

/// Which linear solver [`AutoLu::choose`] builds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LinearChoice {
    /// By dimension: [`AutoLu::for_dim`].
    #[default]
    Auto,
    /// [`DenseLu`] at any size.
    Dense,
    /// [`SparseLu`] at any size.
    SparseLu,
    /// [`IluGmres`] at any size.
    Gmres,
}

impl LinearChoice {
    /// The scenario-file name (`auto`, `dense`, `sparse-lu`, `gmres`).
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Dense => "dense",
            Self::SparseLu => "sparse-lu",
            Self::Gmres => "gmres",
        }
    }

    /// The choice named `name` ([`LinearChoice::name`]), `None` for any other text.
    pub fn from_name(name: &str) -> Option<Self> {
        [Self::Auto, Self::Dense, Self::SparseLu, Self::Gmres]
            .into_iter()
            .find(|c| c.name() == name)
    }
}

/// Dense LU for small systems, sparse LU (faer) for large ones with a declared pattern, and
/// ILU(0)-preconditioned GMRES for very large ones: the default linear solver of the
/// simulation driver.
#[derive(Debug)]
pub enum AutoLu {
    /// [`DenseLu`] (boxed, like the sparse variant: the enum stays one pointer wide).
    Dense(Box<DenseLu>),
    /// [`SparseLu`] (boxed: it is much larger than the dense variant).
    Sparse(Box<SparseLu>),
    /// [`IluGmres`] (boxed).
    Gmres(Box<IluGmres>),
}

impl AutoLu {
    /// From this dimension on, [`AutoLu::for_dim`] picks the sparse LU.
    pub const SPARSE_FROM: usize = 400;

    /// From this dimension on, [`AutoLu::for_dim`] picks [`IluGmres`].
    pub const GMRES_FROM: usize = 1_500;

    /// Dense below [`AutoLu::SPARSE_FROM`] unknowns, sparse LU from there, GMRES from
    /// [`AutoLu::GMRES_FROM`] on.
    pub fn for_dim(dim: usize) -> Self {
        Self::choose(LinearChoice::Auto, dim)
    }

    /// The solver `choice` names (`Auto`: as [`AutoLu::for_dim`]).
    pub fn choose(choice: LinearChoice, dim: usize) -> Self {
        match choice {
            LinearChoice::Dense => Self::Dense(Box::default()),
            LinearChoice::SparseLu => Self::Sparse(Box::default()),
            LinearChoice::Gmres => Self::Gmres(Box::default()),
            LinearChoice::Auto if dim >= Self::GMRES_FROM => Self::Gmres(Box::default()),
            LinearChoice::Auto if dim >= Self::SPARSE_FROM => Self::Sparse(Box::default()),
            LinearChoice::Auto => Self::Dense(Box::default()),
        }
    }

    /// Name of the solver in use (`dense`, `sparse-lu`, `gmres`).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Dense(_) => LinearChoice::Dense.name(),
            Self::Sparse(_) => LinearChoice::SparseLu.name(),
            Self::Gmres(_) => LinearChoice::Gmres.name(),
        }
    }
}

impl LinearSolver for AutoLu {
    fn factor(&mut self, jac: &Jacobian, shift: f64) -> Result<(), SingularMatrix> {
        match self {
            Self::Dense(l) => l.factor(jac, shift),
            Self::Sparse(l) => l.factor(jac, shift),
            Self::Gmres(l) => l.factor(jac, shift),
        }
    }

    fn solve_in_place(&self, rhs: &mut [f64]) {
        match self {
            Self::Dense(l) => l.solve_in_place(rhs),
            Self::Sparse(l) => l.solve_in_place(rhs),
            Self::Gmres(l) => l.solve_in_place(rhs),
        }
    }

    fn solve_in_place_to(&self, rhs: &mut [f64], weights: &[f64], tol: f64) {
        match self {
            Self::Dense(l) => l.solve_in_place_to(rhs, weights, tol),
            Self::Sparse(l) => l.solve_in_place_to(rhs, weights, tol),
            Self::Gmres(l) => l.solve_in_place_to(rhs, weights, tol),
        }
    }

    fn prefers_sparse(&self) -> bool {
        match self {
            Self::Dense(l) => l.prefers_sparse(),
            Self::Sparse(l) => l.prefers_sparse(),
            Self::Gmres(l) => l.prefers_sparse(),
        }
    }

    fn iterations(&self) -> u64 {
        match self {
            Self::Gmres(l) => l.iterations(),
            _ => 0,
        }
    }

    fn failed_solves(&self) -> u64 {
        match self {
            Self::Gmres(l) => l.failures(),
            _ => 0,
        }
    }
}
