//! Jacobian storage ([`Jacobian`], dense or on a sparsity pattern) and forward-difference
//! Jacobians: dense (`n` evaluations) or Curtis–Powell–Reid coloured (one evaluation per
//! colour of a [`ColumnColouring`]).
//!
//! References: A. R. Curtis, M. J. D. Powell, J. K. Reid, "On the estimation of sparse Jacobian
//! matrices", J. Inst. Math. Appl. 13 (1974) 117–119; the perturbation δⱼ follows Hairer's
//! `rodas.f` (E. Hairer, G. Wanner, *Solving Ordinary Differential Equations II*, §IV.7).

use nalgebra::DMatrix;

use crate::solver::{Stats, eval};
use crate::{ColumnColouring, IntegrateError, OdeSystem, SparsityPattern};

/// An `n × n` Jacobian `∂f/∂y`, written by analytic Jacobians and finite differences.
///
/// Dense column-major storage ([`Jacobian::zeros`]) or compressed sparse columns on a fixed
/// [`SparsityPattern`] ([`Jacobian::sparse`]); the accessors are the same for both. Writing a
/// non-zero outside a sparse Jacobian's pattern does not panic: the value is dropped and
/// [`Jacobian::outside_pattern`] reports it (the Rosenbrock solvers then ignore that analytic
/// Jacobian and difference on the pattern instead).
#[derive(Clone, Debug, PartialEq)]
pub struct Jacobian {
    pub(crate) storage: Storage,
}

#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Storage {
    Dense(DMatrix<f64>),
    Sparse {
        n: usize,
        col_ptr: Vec<usize>,
        row_idx: Vec<usize>,
        values: Vec<f64>,
        outside: bool,
    },
}

impl Jacobian {
    /// The zero Jacobian of dimension `n` (dense storage, `n²` values).
    pub fn zeros(n: usize) -> Self {
        Self {
            storage: Storage::Dense(DMatrix::zeros(n, n)),
        }
    }

    /// The zero Jacobian on `pattern` (sparse storage, `nnz` values).
    pub fn sparse(pattern: &SparsityPattern) -> Self {
        let n = pattern.dim();
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::with_capacity(pattern.nnz());
        col_ptr.push(0);
        for c in 0..n {
            row_idx.extend_from_slice(pattern.column(c));
            col_ptr.push(row_idx.len());
        }
        let nnz = row_idx.len();
        Self {
            storage: Storage::Sparse {
                n,
                col_ptr,
                row_idx,
                values: vec![0.0; nnz],
                outside: false,
            },
        }
    }

    /// Dimension `n`.
    pub fn dim(&self) -> usize {
        match &self.storage {
            Storage::Dense(m) => m.nrows(),
            Storage::Sparse { n, .. } => *n,
        }
    }

    /// Whether the storage is sparse exactly on `pattern`.
    pub(crate) fn has_pattern(&self, pattern: &SparsityPattern) -> bool {
        match &self.storage {
            Storage::Dense(_) => false,
            Storage::Sparse {
                n,
                col_ptr,
                row_idx,
                ..
            } => {
                *n == pattern.dim()
                    && row_idx.len() == pattern.nnz()
                    && (0..*n).all(|c| &row_idx[col_ptr[c]..col_ptr[c + 1]] == pattern.column(c))
            }
        }
    }

    /// Whether the storage is sparse.
    pub fn is_sparse(&self) -> bool {
        matches!(self.storage, Storage::Sparse { .. })
    }

    /// Position of `(row, col)` in a sparse Jacobian's values.
    #[inline]
    fn position(col_ptr: &[usize], row_idx: &[usize], row: usize, col: usize) -> Option<usize> {
        let (lo, hi) = (col_ptr[col], col_ptr[col + 1]);
        row_idx[lo..hi].binary_search(&row).ok().map(|k| lo + k)
    }

    /// Applies `op` to the stored entry `(row, col)`; outside a sparse pattern a non-zero
    /// `value` only marks the Jacobian as having entries outside it.
    #[inline]
    fn update(&mut self, row: usize, col: usize, value: f64, op: impl FnOnce(&mut f64, f64)) {
        match &mut self.storage {
            Storage::Dense(m) => op(&mut m[(row, col)], value),
            Storage::Sparse {
                n,
                col_ptr,
                row_idx,
                values,
                outside,
            } => {
                assert!(row < *n && col < *n, "({row}, {col}) outside {n} x {n}");
                match Self::position(col_ptr, row_idx, row, col) {
                    Some(k) => op(&mut values[k], value),
                    None => *outside |= value != 0.0,
                }
            }
        }
    }

    /// Sets entry `∂fᵢ/∂yⱼ` (`row = i`, `col = j`).
    ///
    /// # Panics
    /// If an index is out of range.
    #[inline]
    pub fn set(&mut self, row: usize, col: usize, value: f64) {
        self.update(row, col, value, |e, v| *e = v);
    }

    /// Adds to entry `(row, col)`.
    ///
    /// # Panics
    /// If an index is out of range.
    #[inline]
    pub fn add(&mut self, row: usize, col: usize, value: f64) {
        self.update(row, col, value, |e, v| *e += v);
    }

    /// Entry `(row, col)` (zero outside a sparse pattern).
    ///
    /// # Panics
    /// If an index is out of range.
    #[inline]
    pub fn get(&self, row: usize, col: usize) -> f64 {
        match &self.storage {
            Storage::Dense(m) => m[(row, col)],
            Storage::Sparse {
                n,
                col_ptr,
                row_idx,
                values,
                ..
            } => {
                assert!(row < *n && col < *n, "({row}, {col}) outside {n} x {n}");
                Self::position(col_ptr, row_idx, row, col).map_or(0.0, |k| values[k])
            }
        }
    }

    /// Sets every entry to zero (and clears [`Jacobian::outside_pattern`]).
    pub fn fill_zero(&mut self) {
        match &mut self.storage {
            Storage::Dense(m) => m.fill(0.0),
            Storage::Sparse {
                values, outside, ..
            } => {
                values.fill(0.0);
                *outside = false;
            }
        }
    }

    /// The dense matrix, `None` for sparse storage (see [`Jacobian::to_dense`]).
    pub fn as_dense(&self) -> Option<&DMatrix<f64>> {
        match &self.storage {
            Storage::Dense(m) => Some(m),
            Storage::Sparse { .. } => None,
        }
    }

    /// A dense copy (allocates `n²`; for checks and small systems).
    pub fn to_dense(&self) -> DMatrix<f64> {
        match &self.storage {
            Storage::Dense(m) => m.clone(),
            Storage::Sparse {
                n,
                col_ptr,
                row_idx,
                values,
                ..
            } => {
                let mut m = DMatrix::zeros(*n, *n);
                for c in 0..*n {
                    for k in col_ptr[c]..col_ptr[c + 1] {
                        m[(row_idx[k], c)] = values[k];
                    }
                }
                m
            }
        }
    }

    /// Column `col` as a mutable slice: `Some` for dense storage (column-major) only.
    pub(crate) fn column_mut(&mut self, col: usize) -> Option<&mut [f64]> {
        let n = self.dim();
        match &mut self.storage {
            Storage::Dense(m) => Some(&mut m.as_mut_slice()[col * n..(col + 1) * n]),
            Storage::Sparse { .. } => None,
        }
    }

    /// The values of column `col` of a sparse Jacobian, in the pattern's row order.
    pub(crate) fn sparse_column_mut(&mut self, col: usize) -> Option<&mut [f64]> {
        match &mut self.storage {
            Storage::Dense(_) => None,
            Storage::Sparse {
                col_ptr, values, ..
            } => Some(&mut values[col_ptr[col]..col_ptr[col + 1]]),
        }
    }

    /// Whether a non-zero was written outside a sparse Jacobian's pattern since the last
    /// [`Jacobian::fill_zero`] (always `false` for dense storage).
    pub fn outside_pattern(&self) -> bool {
        matches!(self.storage, Storage::Sparse { outside: true, .. })
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        match &self.storage {
            Storage::Dense(m) => crate::solver::all_finite(m.as_slice()),
            Storage::Sparse { values, .. } => crate::solver::all_finite(values),
        }
    }
}

/// Perturbation for column `j` (Hairer's `rodas.f`): `δ = sqrt(ε · max(10⁻⁵, |yⱼ|))`.
#[inline]
fn fd_delta(yj: f64) -> f64 {
    (f64::EPSILON * yj.abs().max(1e-5)).sqrt()
}

/// Dense forward-difference Jacobian: `n` evaluations.
pub(crate) fn fd_jacobian_dense<S: OdeSystem + ?Sized>(
    system: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    f0: &[f64],
    ypert: &mut [f64],
    fpert: &mut [f64],
    jac: &mut Jacobian,
) -> Result<(), S::Error> {
    ypert.copy_from_slice(y);
    for j in 0..y.len() {
        let yj = y[j];
        ypert[j] = yj + fd_delta(yj);
        let d = ypert[j] - yj;
        if let Some(col) = jac.column_mut(j) {
            eval(system, stats, t, ypert, col)?;
            for (c, f) in col.iter_mut().zip(f0) {
                *c = (*c - f) / d;
            }
        } else {
            // Sparse storage without a pattern to colour by: difference column by column.
            eval(system, stats, t, ypert, fpert)?;
            for i in 0..f0.len() {
                jac.set(i, j, (fpert[i] - f0[i]) / d);
            }
        }
        ypert[j] = yj;
    }
    Ok(())
}

/// Curtis–Powell–Reid forward-difference Jacobian: one evaluation per colour.
pub(crate) fn fd_jacobian_coloured<S: OdeSystem + ?Sized>(
    system: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    f0: &[f64],
    ypert: &mut [f64],
    fpert: &mut [f64],
    jac: &mut Jacobian,
    pattern: &SparsityPattern,
    colouring: &ColumnColouring,
) -> Result<(), S::Error> {
    jac.fill_zero();
    ypert.copy_from_slice(y);
    for c in 0..colouring.n_colours() {
        let group = colouring.group(c);
        for &j in group {
            ypert[j] = y[j] + fd_delta(y[j]);
        }
        eval(system, stats, t, ypert, fpert)?;
        for &j in group {
            let d = ypert[j] - y[j];
            let rows = pattern.column(j);
            match jac.sparse_column_mut(j) {
                // Sparse storage built on this pattern (the solver builds it from the same
                // pattern): write the column's values in order.
                Some(vals) if vals.len() == rows.len() => {
                    for (v, &i) in vals.iter_mut().zip(rows) {
                        *v = (fpert[i] - f0[i]) / d;
                    }
                }
                _ => {
                    for &i in rows {
                        jac.set(i, j, (fpert[i] - f0[i]) / d);
                    }
                }
            }
            ypert[j] = y[j];
        }
    }
    Ok(())
}

/// Finite-difference Jacobian `∂f/∂y` at `(t, y)`, computed exactly as the Rosenbrock methods
/// do: Curtis–Powell–Reid coloured when `pattern` is given, dense otherwise. Returns the
/// Jacobian and the number of right-hand-side evaluations spent on the differences (one more
/// evaluates `f(t, y)` itself). Allocates; meant for checks and diagnostics, not hot loops.
///
/// # Errors
/// [`FdError::Dimension`] when `y` or `pattern` does not match `system.dim()`;
/// [`FdError::Rhs`] when the system fails.
pub fn finite_difference_jacobian<S: OdeSystem + ?Sized>(
    system: &mut S,
    t: f64,
    y: &[f64],
    pattern: Option<&SparsityPattern>,
) -> Result<(Jacobian, u64), FdError<S::Error>> {
    let n = system.dim();
    if y.len() != n || pattern.is_some_and(|p| p.dim() != n) {
        return Err(FdError::Dimension(IntegrateError::DimensionMismatch {
            what: if y.len() != n {
                "y"
            } else {
                "sparsity pattern"
            },
            expected: n,
            found: if y.len() != n {
                y.len()
            } else {
                pattern.map_or(0, |p| p.dim())
            },
        }));
    }
    let mut stats = Stats::default();
    let mut f0 = vec![0.0; n];
    let mut ypert = vec![0.0; n];
    let mut fpert = vec![0.0; n];
    let mut jac = Jacobian::zeros(n);
    system.rhs(t, y, &mut f0).map_err(FdError::Rhs)?;
    match pattern {
        Some(p) => {
            let colouring = p.column_colouring();
            fd_jacobian_coloured(
                system, &mut stats, t, y, &f0, &mut ypert, &mut fpert, &mut jac, p, &colouring,
            )
        }
        None => fd_jacobian_dense(
            system, &mut stats, t, y, &f0, &mut ypert, &mut fpert, &mut jac,
        ),
    }
    .map_err(FdError::Rhs)?;
    Ok((jac, stats.rhs_evals))
}

/// Failure of [`finite_difference_jacobian`].
#[derive(Clone, Debug, PartialEq)]
pub enum FdError<E> {
    /// Wrong length of `y` or of the pattern.
    Dimension(IntegrateError),
    /// The system failed.
    Rhs(E),
}
