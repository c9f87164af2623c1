//! Jacobian sparsity patterns and Curtis–Powell–Reid column colouring.
//!
//! Two columns of a Jacobian may be differenced together (one right-hand-side evaluation for
//! both) when they are *structurally orthogonal*: no row has a non-zero in both. Grouping the
//! columns into such sets is a distance-2 colouring of the column-intersection graph; the greedy
//! colouring in natural column order used here is optimal (`lower + upper + 1` colours) for
//! banded patterns.
//!
//! References: A. R. Curtis, M. J. D. Powell, J. K. Reid, "On the estimation of sparse Jacobian
//! matrices", J. Inst. Math. Appl. 13 (1974) 117–119.

use crate::IntegrateError;

/// The structural non-zeros of an `n × n` Jacobian, stored by columns (compressed sparse column).
///
/// Row indices inside each column are sorted and unique. An entry that is absent is a promise by
/// the system that `∂fᵢ/∂yⱼ ≡ 0`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SparsityPattern {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
}

impl SparsityPattern {
    /// Builds a pattern from `(row, col)` pairs (0-based, any order, duplicates allowed).
    ///
    /// # Errors
    /// [`IntegrateError::InvalidSparsity`] when an index is `≥ n`.
    pub fn from_entries(
        n: usize,
        entries: impl IntoIterator<Item = (usize, usize)>,
    ) -> Result<Self, IntegrateError> {
        let mut cols: Vec<Vec<usize>> = vec![Vec::new(); n];
        for (row, col) in entries {
            if row >= n || col >= n {
                return Err(IntegrateError::InvalidSparsity {
                    reason: format!("entry ({row}, {col}) lies outside a {n} x {n} matrix"),
                });
            }
            cols[col].push(row);
        }
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for mut rows in cols {
            rows.sort_unstable();
            rows.dedup();
            row_idx.extend_from_slice(&rows);
            col_ptr.push(row_idx.len());
        }
        Ok(Self {
            n,
            col_ptr,
            row_idx,
        })
    }

    /// The banded pattern with `lower` sub-diagonals and `upper` super-diagonals.
    pub fn banded(n: usize, lower: usize, upper: usize) -> Self {
        let mut col_ptr = Vec::with_capacity(n + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for j in 0..n {
            let lo = j.saturating_sub(upper);
            let hi = j.saturating_add(lower).min(n - 1);
            row_idx.extend(lo..=hi);
            col_ptr.push(row_idx.len());
        }
        Self {
            n,
            col_ptr,
            row_idx,
        }
    }

    /// The full (dense) pattern.
    pub fn dense(n: usize) -> Self {
        Self {
            n,
            col_ptr: (0..=n).map(|j| j * n).collect(),
            row_idx: (0..n * n).map(|k| k % n).collect(),
        }
    }

    /// Matrix dimension `n`.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Number of structural non-zeros.
    pub fn nnz(&self) -> usize {
        self.row_idx.len()
    }

    /// Sorted row indices of the non-zeros of column `col`.
    ///
    /// # Panics
    /// If `col >= self.dim()`.
    pub fn column(&self, col: usize) -> &[usize] {
        &self.row_idx[self.col_ptr[col]..self.col_ptr[col + 1]]
    }

    /// Greedy distance-2 colouring of the columns in natural order (Curtis–Powell–Reid groups).
    pub fn column_colouring(&self) -> ColumnColouring {
        let n = self.n;
        // Row-wise view: for each row, the columns having a non-zero in it.
        let mut row_ptr = vec![0usize; n + 1];
        for &i in &self.row_idx {
            row_ptr[i + 1] += 1;
        }
        for i in 0..n {
            row_ptr[i + 1] += row_ptr[i];
        }
        let mut fill = row_ptr.clone();
        let mut col_of = vec![0usize; self.row_idx.len()];
        for j in 0..n {
            for &i in self.column(j) {
                col_of[fill[i]] = j;
                fill[i] += 1;
            }
        }
        const NONE: usize = usize::MAX;
        let mut colour = vec![NONE; n];
        // forbidden[c] == j marks colour c as used by a neighbour of column j.
        let mut forbidden: Vec<usize> = Vec::new();
        let mut n_colours = 0;
        for j in 0..n {
            for &i in self.column(j) {
                for &k in &col_of[row_ptr[i]..row_ptr[i + 1]] {
                    let c = colour[k];
                    if c != NONE {
                        forbidden[c] = j;
                    }
                }
            }
            let c = (0..n_colours)
                .find(|&c| forbidden[c] != j)
                .unwrap_or(n_colours);
            if c == n_colours {
                n_colours += 1;
                forbidden.push(NONE);
            }
            colour[j] = c;
        }
        // Group the columns by colour (counting sort keeps each group in ascending order).
        let mut group_ptr = vec![0usize; n_colours + 1];
        for &c in &colour {
            group_ptr[c + 1] += 1;
        }
        for c in 0..n_colours {
            group_ptr[c + 1] += group_ptr[c];
        }
        let mut fill = group_ptr.clone();
        let mut columns = vec![0usize; n];
        for (j, &c) in colour.iter().enumerate() {
            columns[fill[c]] = j;
            fill[c] += 1;
        }
        ColumnColouring {
            colour,
            group_ptr,
            columns,
        }
    }
}

/// A partition of the Jacobian's columns into structurally orthogonal groups.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ColumnColouring {
    colour: Vec<usize>,
    group_ptr: Vec<usize>,
    columns: Vec<usize>,
}

impl ColumnColouring {
    /// Number of colours (= right-hand-side evaluations per finite-difference Jacobian).
    pub fn n_colours(&self) -> usize {
        self.group_ptr.len() - 1
    }

    /// Colour of each column.
    pub fn colours(&self) -> &[usize] {
        &self.colour
    }

    /// The columns of colour `c`, ascending.
    ///
    /// # Panics
    /// If `c >= self.n_colours()`.
    pub fn group(&self, c: usize) -> &[usize] {
        &self.columns[self.group_ptr[c]..self.group_ptr[c + 1]]
    }

    /// Whether no two columns of one colour share a row of `pattern` (the CPR condition).
    pub fn is_valid_for(&self, pattern: &SparsityPattern) -> bool {
        if self.colour.len() != pattern.dim() {
            return false;
        }
        let mut owner = vec![usize::MAX; pattern.dim()];
        for c in 0..self.n_colours() {
            for &j in self.group(c) {
                for &i in pattern.column(j) {
                    if owner[i] == c {
                        return false;
                    }
                    owner[i] = c;
                }
            }
        }
        true
    }
}
