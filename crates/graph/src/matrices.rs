//! Graph matrices of the paper's Section II-A: A, Ā, D̄, L̄, Lˢ, G_r, Ḡ_r,
//! Φʳ, Φ̄_r and their sums, dense (nalgebra) and sparse (faer).
//!
//! Every matrix here is an affine combination
//! `c_deg·D̄ + c_adj·(A or Ā) + (pinning diagonal)`, described by a private
//! `Recipe`; the dense and the sparse assembly read the same recipe, so the
//! two cannot drift apart: each entry is computed by the same operations in
//! the same order, so dense and sparse agree bitwise. The sparse assembly runs
//! in O(N + |E|) (counting sort into compressed columns, no sorting).

use crate::SignedDigraph;
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use nalgebra::DMatrix;

/// Which pinning diagonal a matrix carries.
#[derive(Debug, Clone, Copy)]
enum Pins {
    /// No pinning term.
    None,
    /// diag(|g_ir|) for one leader r.
    Abs(usize),
    /// diag(g_ir) for one leader r.
    Signed(usize),
    /// Σ_r diag(|g_ir|).
    AbsAll,
}

/// `c_deg·D̄ + c_adj·(A or Ā) + pins`.
#[derive(Debug, Clone, Copy)]
struct Recipe {
    c_deg: f64,
    c_adj: f64,
    abs_adj: bool,
    pins: Pins,
}

impl Recipe {
    const fn new(c_deg: f64, c_adj: f64, abs_adj: bool, pins: Pins) -> Self {
        Self {
            c_deg,
            c_adj,
            abs_adj,
            pins,
        }
    }

    /// Whether the recipe has a (structurally) non-zero diagonal.
    fn has_diagonal(&self) -> bool {
        self.c_deg != 0.0 || !matches!(self.pins, Pins::None)
    }
}

impl SignedDigraph {
    /// Weighted absolute in-degree d̄_i = Σ_j |a_ij| of follower `i`.
    /// See the example on [`SignedDigraph::phi_sum`].
    ///
    /// # Panics
    /// If `i >= N`.
    #[must_use]
    pub fn abs_in_degree(&self, i: usize) -> f64 {
        self.in_neighbours(i).iter().map(|&(_, a)| a.abs()).sum()
    }

    /// The diagonal entry and the off-diagonal entries (j, value) of row `i`.
    fn row(&self, recipe: Recipe, i: usize) -> (f64, impl Iterator<Item = (usize, f64)> + '_) {
        let mut diag = recipe.c_deg * self.abs_in_degree(i);
        let pins = self.pinning_of(i);
        match recipe.pins {
            Pins::None => {}
            Pins::Abs(r) => {
                diag += pins
                    .iter()
                    .filter(|p| p.0 == r)
                    .map(|p| p.1.abs())
                    .sum::<f64>()
            }
            Pins::Signed(r) => diag += pins.iter().filter(|p| p.0 == r).map(|p| p.1).sum::<f64>(),
            Pins::AbsAll => diag += pins.iter().map(|p| p.1.abs()).sum::<f64>(),
        }
        let off = self
            .in_neighbours(i)
            .iter()
            .filter(move |_| recipe.c_adj != 0.0)
            .map(move |&(j, a)| {
                let a = if recipe.abs_adj { a.abs() } else { a };
                (j, recipe.c_adj * a)
            });
        (diag, off)
    }

    fn check_leader(&self, r: usize) {
        assert!(
            r < self.n_leaders(),
            "leader index {r} out of range (M = {})",
            self.n_leaders()
        );
    }

    fn dense(&self, recipe: Recipe) -> DMatrix<f64> {
        let n = self.n_followers();
        let mut out = DMatrix::zeros(n, n);
        for i in 0..n {
            let (diag, off) = self.row(recipe, i);
            if recipe.has_diagonal() {
                out[(i, i)] = diag;
            }
            for (j, v) in off {
                out[(i, j)] = v;
            }
        }
        out
    }

    /// Compressed-column assembly in O(N + |E|): a counting pass per column,
    /// then rows are visited in increasing order, so each column's row
    /// indices come out sorted (faer's invariant) without sorting.
    fn sparse(&self, recipe: Recipe) -> SparseColMat<usize, f64> {
        let n = self.n_followers();
        let with_diag = recipe.has_diagonal();
        let with_off = recipe.c_adj != 0.0;
        let mut col_ptr = vec![0usize; n + 1];
        for i in 0..n {
            if with_diag {
                col_ptr[i + 1] += 1;
            }
            if with_off {
                for &(j, _) in self.in_neighbours(i) {
                    col_ptr[j + 1] += 1;
                }
            }
        }
        for j in 0..n {
            col_ptr[j + 1] += col_ptr[j];
        }
        let nnz = col_ptr[n];
        let mut next = col_ptr[..n].to_vec();
        let mut row_idx = vec![0usize; nnz];
        let mut val = vec![0.0f64; nnz];
        for i in 0..n {
            let (diag, off) = self.row(recipe, i);
            if with_diag {
                row_idx[next[i]] = i;
                val[next[i]] = diag;
                next[i] += 1;
            }
            for (j, v) in off {
                row_idx[next[j]] = i;
                val[next[j]] = v;
                next[j] += 1;
            }
        }
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        SparseColMat::new(symbolic, val)
    }

    fn inv_m(&self) -> f64 {
        1.0 / self.n_leaders() as f64
    }

    // ---- recipes -------------------------------------------------------

    fn r_adjacency() -> Recipe {
        Recipe::new(0.0, 1.0, false, Pins::None)
    }
    fn r_abs_adjacency() -> Recipe {
        Recipe::new(0.0, 1.0, true, Pins::None)
    }
    fn r_degree() -> Recipe {
        Recipe::new(1.0, 0.0, true, Pins::None)
    }
    fn r_laplacian_abs() -> Recipe {
        Recipe::new(1.0, -1.0, true, Pins::None)
    }
    fn r_laplacian_signed() -> Recipe {
        Recipe::new(1.0, -1.0, false, Pins::None)
    }
    fn r_phi(&self, r: usize) -> Recipe {
        self.check_leader(r);
        Recipe::new(self.inv_m(), -self.inv_m(), false, Pins::Abs(r))
    }
    fn r_phi_abs(&self, r: usize) -> Recipe {
        self.check_leader(r);
        Recipe::new(self.inv_m(), -self.inv_m(), true, Pins::Abs(r))
    }
    fn r_phi_sum() -> Recipe {
        Recipe::new(1.0, -1.0, false, Pins::AbsAll)
    }
    fn r_phi_abs_sum() -> Recipe {
        Recipe::new(1.0, -1.0, true, Pins::AbsAll)
    }

    // ---- dense ---------------------------------------------------------

    /// Signed adjacency matrix A, A\[(i, j)\] = a_ij (N × N).
    /// See the example on [`SignedDigraph::phi_sum`].
    #[must_use]
    pub fn adjacency(&self) -> DMatrix<f64> {
        self.dense(Self::r_adjacency())
    }

    /// Absolute adjacency matrix Ā = \[|a_ij|\].
    /// See the example on [`SignedDigraph::phi_sum`].
    #[must_use]
    pub fn abs_adjacency(&self) -> DMatrix<f64> {
        self.dense(Self::r_abs_adjacency())
    }

    /// Degree matrix D̄ = diag(Σ_j |a_ij|).
    /// See the example on [`SignedDigraph::phi_sum`].
    #[must_use]
    pub fn degree(&self) -> DMatrix<f64> {
        self.dense(Self::r_degree())
    }

    /// Unsigned Laplacian L̄ = D̄ − Ā.
    /// See the example on [`SignedDigraph::phi_sum`].
    #[must_use]
    pub fn laplacian_abs(&self) -> DMatrix<f64> {
        self.dense(Self::r_laplacian_abs())
    }

    /// Signed Laplacian Lˢ = D̄ − A.
    /// See the example on [`SignedDigraph::phi_sum`].
    #[must_use]
    pub fn laplacian_signed(&self) -> DMatrix<f64> {
        self.dense(Self::r_laplacian_signed())
    }

    /// Absolute pinning matrix of leader `r`: Ḡ_r = diag(|g_ir|).
    /// See the example on [`SignedDigraph::phi_sum`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn pinning_abs(&self, r: usize) -> DMatrix<f64> {
        self.check_leader(r);
        self.dense(Recipe::new(0.0, 0.0, true, Pins::Abs(r)))
    }

    /// Signed pinning matrix of leader `r`: G_r = diag(g_ir).
    /// See the example on [`SignedDigraph::phi_sum`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn pinning_signed(&self, r: usize) -> DMatrix<f64> {
        self.check_leader(r);
        self.dense(Recipe::new(0.0, 0.0, true, Pins::Signed(r)))
    }

    /// Φʳ = Lˢ/M + Ḡ_r (signed Laplacian, absolute pinning gains).
    /// See the example on [`SignedDigraph::phi_sum`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn phi(&self, r: usize) -> DMatrix<f64> {
        self.dense(self.r_phi(r))
    }

    /// Φ̄_r = L̄/M + Ḡ_r (unsigned twin of Φʳ; Φ̄_r = QΦʳQ under balance).
    /// See the example on [`SignedDigraph::phi_sum`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn phi_abs(&self, r: usize) -> DMatrix<f64> {
        self.dense(self.r_phi_abs(r))
    }

    /// ΣΦʳ = Lˢ + Σ_r Ḡ_r.
    ///
    /// # Example
    /// ```
    /// use nalgebra::{DMatrix, DVector};
    /// use paboc_graph::SignedDigraph;
    ///
    /// // Chain 1 → 2 → 3 with a_21 = +1, a_32 = −2; leader 4 pins 1, leader 5 pins 3.
    /// let g = SignedDigraph::builder(3, 2)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, -2.0)
    ///     .pin(0, 0, 1.0)
    ///     .pin(1, 2, -0.5)
    ///     .build()?;
    /// let a = g.adjacency();
    /// assert_eq!((a[(1, 0)], a[(2, 1)]), (1.0, -2.0));
    /// assert_eq!(g.abs_adjacency(), a.abs());
    /// assert_eq!(g.degree(), DMatrix::from_diagonal(&DVector::from_vec(vec![0.0, 1.0, 2.0])));
    /// assert_eq!(g.abs_in_degree(2), 2.0);
    /// assert_eq!(g.laplacian_abs(), g.degree() - g.abs_adjacency()); // L̄ = D̄ − Ā
    /// assert_eq!(g.laplacian_signed(), g.degree() - &a); // Lˢ = D̄ − A
    /// assert_eq!(g.pinning_vector(1), vec![0.0, 0.0, -0.5]); // G_r·1
    /// assert_eq!(g.pinning_signed(1)[(2, 2)], -0.5); // G_r
    /// assert_eq!(g.pinning_abs(1)[(2, 2)], 0.5); // Ḡ_r
    ///
    /// // Φʳ = Lˢ/M + Ḡ_r, and ΣΦʳ = Σ_r Φʳ = Lˢ + Σ_r Ḡ_r (to rounding).
    /// let m = g.n_leaders() as f64;
    /// let phi0 = g.laplacian_signed() / m + g.pinning_abs(0);
    /// assert!((g.phi(0) - phi0).amax() < 1e-15);
    /// assert!((g.phi(0) + g.phi(1) - g.phi_sum()).amax() < 1e-15);
    /// assert!((g.phi_abs(0) + g.phi_abs(1) - g.phi_abs_sum()).amax() < 1e-15);
    /// assert_eq!(g.phi_abs_sum(), g.laplacian_abs() + g.pinning_abs(0) + g.pinning_abs(1));
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn phi_sum(&self) -> DMatrix<f64> {
        self.dense(Self::r_phi_sum())
    }

    /// ΣΦ̄_r = L̄ + Σ_r Ḡ_r.
    /// See the example on [`SignedDigraph::phi_sum`].
    #[must_use]
    pub fn phi_abs_sum(&self) -> DMatrix<f64> {
        self.dense(Self::r_phi_abs_sum())
    }

    /// The pinning gains of leader `r` as a vector: G_r·1 = (g_1r, …, g_Nr).
    /// See the example on [`SignedDigraph::phi_sum`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn pinning_vector(&self, r: usize) -> Vec<f64> {
        self.check_leader(r);
        (0..self.n_followers())
            .map(|i| {
                self.pinning_of(i)
                    .iter()
                    .filter(|p| p.0 == r)
                    .map(|p| p.1)
                    .sum()
            })
            .collect()
    }

    // ---- sparse --------------------------------------------------------

    /// Sparse A (compressed columns, sorted row indices, no explicit zeros).
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    #[must_use]
    pub fn adjacency_sparse(&self) -> SparseColMat<usize, f64> {
        self.sparse(Self::r_adjacency())
    }

    /// Sparse Ā.
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    #[must_use]
    pub fn abs_adjacency_sparse(&self) -> SparseColMat<usize, f64> {
        self.sparse(Self::r_abs_adjacency())
    }

    /// Sparse L̄ = D̄ − Ā (the diagonal is always stored, possibly as 0).
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    #[must_use]
    pub fn laplacian_abs_sparse(&self) -> SparseColMat<usize, f64> {
        self.sparse(Self::r_laplacian_abs())
    }

    /// Sparse Lˢ = D̄ − A (the diagonal is always stored, possibly as 0).
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    #[must_use]
    pub fn laplacian_signed_sparse(&self) -> SparseColMat<usize, f64> {
        self.sparse(Self::r_laplacian_signed())
    }

    /// Sparse Φʳ = Lˢ/M + Ḡ_r.
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn phi_sparse(&self, r: usize) -> SparseColMat<usize, f64> {
        self.sparse(self.r_phi(r))
    }

    /// Sparse Φ̄_r = L̄/M + Ḡ_r.
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn phi_abs_sparse(&self, r: usize) -> SparseColMat<usize, f64> {
        self.sparse(self.r_phi_abs(r))
    }

    /// Sparse ΣΦʳ = Lˢ + Σ_r Ḡ_r.
    ///
    /// # Example
    /// ```
    /// use paboc_graph::{sparse_to_dense, SignedDigraph};
    ///
    /// let g = SignedDigraph::builder(3, 2)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, -2.0)
    ///     .pin(0, 0, 1.0)
    ///     .pin(1, 2, -0.5)
    ///     .build()?;
    /// // Dense and sparse read the same recipe: they agree bitwise.
    /// assert_eq!(sparse_to_dense(&g.phi_sum_sparse()), g.phi_sum());
    /// assert_eq!(sparse_to_dense(&g.phi_abs_sum_sparse()), g.phi_abs_sum());
    /// assert_eq!(sparse_to_dense(&g.adjacency_sparse()), g.adjacency());
    /// assert_eq!(sparse_to_dense(&g.abs_adjacency_sparse()), g.abs_adjacency());
    /// assert_eq!(sparse_to_dense(&g.laplacian_abs_sparse()), g.laplacian_abs());
    /// assert_eq!(sparse_to_dense(&g.laplacian_signed_sparse()), g.laplacian_signed());
    /// for r in 0..2 {
    ///     assert_eq!(sparse_to_dense(&g.phi_sparse(r)), g.phi(r));
    ///     assert_eq!(sparse_to_dense(&g.phi_abs_sparse(r)), g.phi_abs(r));
    /// }
    /// // O(N + |E|) storage: 2 off-diagonal entries + 3 stored diagonals.
    /// assert_eq!(g.phi_sum_sparse().compute_nnz(), 5);
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn phi_sum_sparse(&self) -> SparseColMat<usize, f64> {
        self.sparse(Self::r_phi_sum())
    }

    /// Sparse ΣΦ̄_r = L̄ + Σ_r Ḡ_r.
    /// See the example on [`SignedDigraph::phi_sum_sparse`].
    #[must_use]
    pub fn phi_abs_sum_sparse(&self) -> SparseColMat<usize, f64> {
        self.sparse(Self::r_phi_abs_sum())
    }
}

/// Converts a faer sparse matrix to a dense nalgebra matrix (entries summed
/// if repeated). Intended for tests and small reports. See the example on
/// [`SignedDigraph::phi_sum_sparse`].
#[must_use]
pub fn sparse_to_dense(s: &SparseColMat<usize, f64>) -> DMatrix<f64> {
    let mut out = DMatrix::zeros(s.nrows(), s.ncols());
    for t in s.triplet_iter() {
        out[(t.row, t.col)] += *t.val;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 3 followers, 2 leaders: 1 → 2 (+2), 2 → 3 (−1), 3 → 1 (−0.5), 1 → 3 (+1);
    /// leader 4 → 1 (+1), leader 5 → 3 (−3), leader 5 → 1 (+2).
    fn small() -> SignedDigraph {
        SignedDigraph::builder(3, 2)
            .edge(0, 1, 2.0)
            .edge(1, 2, -1.0)
            .edge(2, 0, -0.5)
            .edge(0, 2, 1.0)
            .pin(0, 0, 1.0)
            .pin(1, 2, -3.0)
            .pin(1, 0, 2.0)
            .build()
            .unwrap()
    }

    #[test]
    fn hand_computed_small_graph() {
        let g = small();
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 0.0, -0.5, 2.0, 0.0, 0.0, 1.0, -1.0, 0.0]);
        assert_eq!(g.adjacency(), a);
        assert_eq!(g.abs_adjacency(), a.abs());
        assert_eq!(
            g.degree(),
            DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![0.5, 2.0, 2.0]))
        );
        let ls = DMatrix::from_row_slice(3, 3, &[0.5, 0.0, 0.5, -2.0, 2.0, 0.0, -1.0, 1.0, 2.0]);
        assert_eq!(g.laplacian_signed(), ls);
        let lb = DMatrix::from_row_slice(3, 3, &[0.5, 0.0, -0.5, -2.0, 2.0, 0.0, -1.0, -1.0, 2.0]);
        assert_eq!(g.laplacian_abs(), lb);
        let g1 = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![2.0, 0.0, -3.0]));
        assert_eq!(g.pinning_signed(1), g1);
        assert_eq!(g.pinning_abs(1), g1.abs());
        assert_eq!(g.pinning_vector(1), vec![2.0, 0.0, -3.0]);
        // Φ¹ (leader index 1) = Lˢ/2 + diag(2, 0, 3).
        let phi1 =
            &ls / 2.0 + DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![2.0, 0.0, 3.0]));
        assert_eq!(g.phi(1), phi1);
        assert_eq!(g.phi_abs(1), &lb / 2.0 + g1.abs());
        let sum_pins = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![3.0, 0.0, 3.0]));
        assert_eq!(g.phi_sum(), &ls + &sum_pins);
        assert_eq!(g.phi_abs_sum(), &lb + &sum_pins);
        // ΣΦʳ equals the sum of the Φʳ (up to the rounding of /M, exact here).
        assert_eq!(g.phi(0) + g.phi(1), g.phi_sum());
    }

    #[test]
    fn sparse_matches_dense_small() {
        let g = small();
        assert_eq!(sparse_to_dense(&g.adjacency_sparse()), g.adjacency());
        assert_eq!(
            sparse_to_dense(&g.abs_adjacency_sparse()),
            g.abs_adjacency()
        );
        assert_eq!(
            sparse_to_dense(&g.laplacian_abs_sparse()),
            g.laplacian_abs()
        );
        assert_eq!(
            sparse_to_dense(&g.laplacian_signed_sparse()),
            g.laplacian_signed()
        );
        assert_eq!(sparse_to_dense(&g.phi_sum_sparse()), g.phi_sum());
        assert_eq!(sparse_to_dense(&g.phi_abs_sum_sparse()), g.phi_abs_sum());
        for r in 0..2 {
            assert_eq!(sparse_to_dense(&g.phi_sparse(r)), g.phi(r));
            assert_eq!(sparse_to_dense(&g.phi_abs_sparse(r)), g.phi_abs(r));
        }
        // 4 off-diagonal entries + 3 diagonal.
        assert_eq!(g.laplacian_signed_sparse().compute_nnz(), 7);
        assert_eq!(g.adjacency_sparse().compute_nnz(), 4);
    }
}
