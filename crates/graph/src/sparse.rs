//! Sparse Lemmas 2 and 4 (corrected) for large N: sparse LU (faer) of ΣΦʳ
//! and ΣΦ̄ instead of dense eigenvalues, SVDs and inverses.
//!
//! * Lemma 4: W = (ΣΦʳ)⁻¹[G_1·1, …, G_M·1] by one sparse LU with M·3
//!   right-hand sides; the backward error and the condition bound
//!   ‖ΣΦʳ‖_∞·‖(ΣΦ̄)⁻¹1‖_∞ as in the dense path ([`crate::lemma4`]).
//!   [`SignedDigraph::containment_weights`] takes this path for
//!   N > [`SPARSE_LEMMA_MIN`] and keeps the dense LU below.
//! * Lemma 2: [`SignedDigraph::m_matrix_certificate`]. A Z-matrix X is a
//!   nonsingular M-matrix iff some x > 0 has Xx > 0 (Berman & Plemmons 1994,
//!   Ch. 6, Theorem 2.3, condition I₂₇); then X⁻¹ ≥ 0 and every eigenvalue has
//!   a positive real part. The certificate is x = (ΣΦ̄)⁻¹·1 from the sparse
//!   LU: ΣΦ̄ is a nonsingular M-matrix when min xᵢ > 0 and
//!   ‖ΣΦ̄x − 1‖_∞ ≤ 1/2 (so ΣΦ̄x ≥ 1/2 > 0), both evaluated in floating point
//!   with a margin far above the rounding of the products. Each Φ̄_r gets the
//!   same certificate when every follower is reachable from leader r, and is
//!   structurally singular otherwise. Under balance, ΣΦ̄ = Q(ΣΦʳ)Q is checked
//!   entry by entry (exact).
//!
//! Cost: O(nnz(L + U)) per factorisation (COLAMD ordering), linear in N on
//! the sparse graphs of the scale studies.
//!
//! References: A. Berman and R. J. Plemmons, *Nonnegative Matrices in the
//! Mathematical Sciences* (SIAM 1994), Ch. 6; T. A. Davis, *Direct Methods for
//! Sparse Linear Systems* (SIAM 2006) for sparse LU; faer's `sp_lu`.

use faer::linalg::solvers::SolveCore;
use faer::sparse::SparseColMat;
use faer::{Conj, Mat};
use serde::Serialize;

use crate::lemma2::Entry;
use crate::{SignedDigraph, StructuralBalance};

/// Followers above which [`SignedDigraph::containment_weights`] uses the
/// sparse LU (the dense LU below, bit for bit as before).
pub const SPARSE_LEMMA_MIN: usize = 400;

/// ‖X‖_∞ of a sparse matrix.
pub(crate) fn norm_inf_sparse(a: &SparseColMat<usize, f64>) -> f64 {
    let mut rows = vec![0.0f64; a.nrows()];
    for t in a.triplet_iter() {
        rows[t.row] += t.val.abs();
    }
    rows.into_iter().fold(0.0, f64::max)
}

/// A·X for sparse A and dense X.
pub(crate) fn sparse_mul(a: &SparseColMat<usize, f64>, x: &Mat<f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), x.ncols());
    for t in a.triplet_iter() {
        for k in 0..x.ncols() {
            out[(t.row, k)] += *t.val * x[(t.col, k)];
        }
    }
    out
}

/// ‖X‖_∞ of a dense faer matrix.
pub(crate) fn norm_inf_mat(x: &Mat<f64>) -> f64 {
    (0..x.nrows())
        .map(|i| (0..x.ncols()).map(|j| x[(i, j)].abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// X = A⁻¹·B by faer's sparse LU; `None` when the factorisation fails or the
/// result is not finite.
pub(crate) fn sparse_solve(a: &SparseColMat<usize, f64>, rhs: &Mat<f64>) -> Option<Mat<f64>> {
    let lu = a.sp_lu().ok()?;
    let mut x = rhs.clone();
    lu.solve_in_place_with_conj(Conj::No, x.as_mut());
    let finite = (0..x.ncols()).all(|j| (0..x.nrows()).all(|i| x[(i, j)].is_finite()));
    finite.then_some(x)
}

/// The positivity certificate of one Z-matrix: x = X⁻¹·1.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositivityCertificate {
    /// min xᵢ of x = X⁻¹·1 (`None` when the LU failed or X is structurally singular).
    pub min_x: Option<f64>,
    /// ‖Xx − 1‖_∞.
    pub residual: Option<f64>,
}

impl PositivityCertificate {
    fn of(a: &SparseColMat<usize, f64>) -> Self {
        let ones = Mat::<f64>::from_fn(a.nrows(), 1, |_, _| 1.0);
        match sparse_solve(a, &ones) {
            Some(x) => {
                let ax = sparse_mul(a, &x);
                let residual = (0..a.nrows())
                    .map(|i| (ax[(i, 0)] - 1.0).abs())
                    .fold(0.0, f64::max);
                let min_x = (0..a.nrows())
                    .map(|i| x[(i, 0)])
                    .fold(f64::INFINITY, f64::min);
                PositivityCertificate {
                    min_x: Some(min_x),
                    residual: Some(residual),
                }
            }
            None => PositivityCertificate {
                min_x: None,
                residual: None,
            },
        }
    }

    /// x > 0 and Xx ≥ 1/2 > 0: X is a nonsingular M-matrix (given the Z pattern).
    /// See the example on [`SignedDigraph::m_matrix_certificate`].
    #[must_use]
    pub fn certifies(&self) -> bool {
        matches!((self.min_x, self.residual), (Some(m), Some(r)) if m > 0.0 && r <= 0.5)
    }
}

/// Per leader r: Φ̄_r's certificate, or the followers not reachable from r.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaderCertificate {
    /// The leader's label.
    pub label: usize,
    /// Followers (0-based) without a directed path from leader r: Φ̄_r is
    /// then singular (structurally), and no certificate is computed.
    pub unreachable_from_leader: Vec<usize>,
    /// The certificate of Φ̄_r when every follower is reachable from r.
    pub certificate: Option<PositivityCertificate>,
}

/// The sparse check of the corrected Lemma 2 (see the module docs).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MMatrixCertificate {
    /// N.
    pub dim: usize,
    /// ΣΦ̄ has no positive off-diagonal entry (exact).
    pub z_pattern: bool,
    /// The largest off-diagonal entry of ΣΦ̄ (a witness when positive).
    pub max_off_diagonal: Option<Entry>,
    /// The certificate of ΣΦ̄.
    pub sum: PositivityCertificate,
    /// Under balance: ΣΦ̄ = Q(ΣΦʳ)Q entry by entry; `None` when unbalanced.
    pub twin_ok: Option<bool>,
    /// Per leader.
    pub leaders: Vec<LeaderCertificate>,
}

impl MMatrixCertificate {
    /// Why the corrected Lemma 2 fails (empty when it holds): ΣΦ̄ a
    /// nonsingular M-matrix (certified), its twin relation under balance, and
    /// each Φ̄_r certified when every follower is reachable from leader r.
    /// See the example on [`SignedDigraph::m_matrix_certificate`].
    #[must_use]
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        if !self.z_pattern {
            out.push(match self.max_off_diagonal {
                Some(e) => format!(
                    "ΣΦ̄ is not a Z-matrix: off-diagonal entry ({}, {}) = {:e} > 0",
                    e.row + 1,
                    e.col + 1,
                    e.value
                ),
                None => "ΣΦ̄ is not a Z-matrix".to_owned(),
            });
        }
        if !self.sum.certifies() {
            out.push(match (self.sum.min_x, self.sum.residual) {
                (Some(m), Some(r)) => format!(
                    "ΣΦ̄ is not certified a nonsingular M-matrix: x = (ΣΦ̄)⁻¹1 has min xᵢ = {m:.3e}, ‖ΣΦ̄x − 1‖_∞ = {r:.3e} (Assumption 1 fails or the matrix is ill-conditioned)"
                ),
                _ => "ΣΦ̄ is singular: the sparse LU failed (Assumption 1 fails)".to_owned(),
            });
        }
        if self.twin_ok == Some(false) {
            out.push("ΣΦ̄ ≠ Q(ΣΦʳ)Q".to_owned());
        }
        for l in &self.leaders {
            if let Some(c) = &l.certificate
                && !c.certifies()
            {
                out.push(format!(
                    "leader {}: every follower is reachable but Φ̄ is not certified nonsingular (min xᵢ {:.3e})",
                    l.label,
                    c.min_x.unwrap_or(f64::NAN)
                ));
            }
        }
        out
    }

    /// Whether the corrected Lemma 2 holds (no failures).
    /// See the example on [`SignedDigraph::m_matrix_certificate`].
    #[must_use]
    pub fn holds(&self) -> bool {
        self.failures().is_empty()
    }
}

impl SignedDigraph {
    /// The corrected Lemma 2 by sparse LU certificates (see
    /// [`crate::sparse`]): O(nnz) memory, for any N. The dense
    /// [`SignedDigraph::m_matrix_report`] (eigenvalues, SVD, inverse) is
    /// O(M·N³) and meant for small N.
    ///
    /// # Example
    /// ```
    /// use paboc_graph::SignedDigraph;
    ///
    /// // Chain 1 → 2 → 3 (a_21 = +1, a_32 = −2); leader 4 pins 1, leader 5 pins 3.
    /// let g = SignedDigraph::builder(3, 2)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, -2.0)
    ///     .pin(0, 0, 2.0)
    ///     .pin(1, 2, -0.5)
    ///     .build()?;
    /// let c = g.m_matrix_certificate();
    /// assert!(c.z_pattern && c.twin_ok == Some(true));
    /// // x = (ΣΦ̄)⁻¹1 > 0 with a small residual: ΣΦ̄ is a nonsingular M-matrix.
    /// assert!(c.sum.certifies() && c.sum.min_x.unwrap() > 0.0);
    /// assert!(c.holds() && c.failures().is_empty());
    /// // Leader 4 reaches every follower (certified); leader 5 only follower 3.
    /// assert!(c.leaders[0].certificate.as_ref().is_some_and(|x| x.certifies()));
    /// assert_eq!(c.leaders[1].unreachable_from_leader, vec![0, 1]);
    /// // The dense report agrees.
    /// assert_eq!(c.holds(), g.m_matrix_report().holds());
    ///
    /// // Without Assumption 1 (follower 2 unreachable) ΣΦ̄ is singular: a failure.
    /// let g = SignedDigraph::builder(2, 1).pin(0, 0, 1.0).build()?;
    /// let c = g.m_matrix_certificate();
    /// assert!(!c.holds() && !c.sum.certifies());
    /// assert!(c.failures()[0].contains("ΣΦ̄"));
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn m_matrix_certificate(&self) -> MMatrixCertificate {
        let n = self.n_followers();
        let abs = self.phi_abs_sum_sparse();
        let mut max_off: Option<Entry> = None;
        for t in abs.triplet_iter() {
            if t.row != t.col && max_off.is_none_or(|e| *t.val > e.value) {
                max_off = Some(Entry {
                    row: t.row,
                    col: t.col,
                    value: *t.val,
                });
            }
        }
        let z_pattern = max_off.is_none_or(|e| e.value <= 0.0);
        let twin_ok = match self.structural_balance() {
            StructuralBalance::Balanced(b) => {
                let signed = self.phi_sum_sparse();
                let s = b.signs();
                let mut ok = signed.compute_nnz() == abs.compute_nnz();
                if ok {
                    for (x, y) in signed.triplet_iter().zip(abs.triplet_iter()) {
                        if x.row != y.row || x.col != y.col || s[x.row] * s[x.col] * x.val != *y.val
                        {
                            ok = false;
                            break;
                        }
                    }
                }
                Some(ok)
            }
            StructuralBalance::Unbalanced(_) => None,
        };
        let leaders = (0..self.n_leaders())
            .map(|r| {
                let reach = self.reachable_from_leader(r);
                let unreachable: Vec<usize> = (0..n).filter(|&i| !reach[i]).collect();
                let certificate = unreachable
                    .is_empty()
                    .then(|| PositivityCertificate::of(&self.phi_abs_sparse(r)));
                LeaderCertificate {
                    label: self.leader_label(r),
                    unreachable_from_leader: unreachable,
                    certificate,
                }
            })
            .collect();
        MMatrixCertificate {
            dim: n,
            z_pattern,
            max_off_diagonal: max_off,
            sum: PositivityCertificate::of(&abs),
            twin_ok,
            leaders,
        }
    }
}
