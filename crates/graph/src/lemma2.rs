//! Lemma 2, corrected: M-matrix properties of Φ̄_r, ΣΦ̄_r and their signed twins.
//!
//! As printed, Lemma 2 claims that each signed Φʳ = Lˢ/M + Ḡ_r is a
//! nonsingular M-matrix with Φʳ⁻¹ ≥ 0. That is false on signed graphs (the
//! paper's own graph is a counterexample; see `docs/lemmas.md`). What holds:
//!
//! * Under structural balance, Φ̄_r = QΦʳQ and ΣΦ̄ = Q(ΣΦʳ)Q (Q = diag(σ) of
//!   Lemma 1), so each signed matrix has the spectrum of its unsigned twin.
//! * ΣΦ̄ = L̄ + Σ_r Ḡ_r is a Z-matrix; under Assumption 1 it is a nonsingular
//!   M-matrix: all eigenvalues have positive real parts and (ΣΦ̄)⁻¹ ≥ 0.
//! * A single Φ̄_r is a (possibly singular) M-matrix, nonsingular iff every
//!   follower has a directed path from leader r.
//!
//! [`SignedDigraph::m_matrix_report`] checks each statement numerically and
//! cross-checks the structural criterion.
//!
//! # Tolerances
//! With n = N, ε = `f64::EPSILON`, ‖X‖ = ‖X‖_∞ and c = [`TOL_FACTOR`] = 100:
//! * Z-pattern: exact (entries are assembled without rounding of sign);
//! * eigenvalues positive: min Re λ > c·n·ε·‖X‖ (faer's dense eigensolver);
//! * nonsingular: σ_min / σ_max > c·n·ε (faer's singular value decomposition);
//! * inverse non-negative: min (X⁻¹)_ij ≥ −c·n·ε·‖X‖·‖X⁻¹‖² (first-order
//!   error bound of an LU-computed inverse; faer's partially pivoted LU);
//! * spectra agree (a diagnostic, not part of [`MMatrixReport::holds`]):
//!   greedy matching distance ≤ √(n·ε)·max(‖X‖, 1). A Jordan block of size k
//!   moves computed eigenvalues by O(ε^{1/k}) (the paper's ΣΦʳ has a double
//!   eigenvalue 2 that comes out as 2 ± 2·10⁻⁸), so the condition that counts
//!   is the exact one, Φ̄ = QΦQ entry by entry, which implies equal spectra.
//!
//! References: A. Berman and R. J. Plemmons, *Nonnegative Matrices in the
//! Mathematical Sciences* (SIAM 1994), Ch. 6 (Theorem 2.3: conditions for a
//! Z-matrix to be a nonsingular M-matrix); Harary 1953 / Altafini 2013 for Q.

use crate::SignedDigraph;
use crate::balance::{Bipartition, StructuralBalance};
use nalgebra::DMatrix;
use serde::Serialize;

/// Safety factor c of every tolerance in this module (see the module docs).
pub const TOL_FACTOR: f64 = 100.0;

/// An entry (row, column, value) of a matrix, 0-based.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Entry {
    /// Row index (0-based).
    pub row: usize,
    /// Column index (0-based).
    pub col: usize,
    /// The value.
    pub value: f64,
}

/// Numerical M-matrix checks of one square matrix X.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MatrixCheck {
    /// Dimension n.
    pub dim: usize,
    /// ‖X‖_∞ (maximum absolute row sum).
    pub norm_inf: f64,
    /// All off-diagonal entries ≤ 0 (exact).
    pub z_pattern: bool,
    /// The largest off-diagonal entry (a witness when positive); `None` when n = 1.
    pub max_off_diagonal: Option<Entry>,
    /// Eigenvalues as (re, im); `None` if the eigensolver did not converge.
    pub eigenvalues: Option<Vec<(f64, f64)>>,
    /// min Re λ; `None` if the eigensolver did not converge.
    pub min_real_eigenvalue: Option<f64>,
    /// Threshold c·n·ε·‖X‖ that min Re λ must exceed.
    pub eigenvalue_tolerance: f64,
    /// σ_min / σ_max (0 for the zero matrix); `None` if the SVD did not converge.
    pub singular_value_ratio: Option<f64>,
    /// Threshold c·n·ε that σ_min/σ_max must exceed.
    pub singular_tolerance: f64,
    /// Numerically nonsingular (singular-value ratio above its threshold).
    pub nonsingular: bool,
    /// The smallest entry of X⁻¹ with its position; `None` when singular.
    pub min_inverse_entry: Option<Entry>,
    /// Threshold c·n·ε·‖X‖·‖X⁻¹‖² below zero that the smallest entry may reach.
    pub inverse_tolerance: Option<f64>,
}

impl MatrixCheck {
    /// Runs every check on `x`.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_graph::MatrixCheck;
    ///
    /// // [[2, −1], [−1, 2]]: eigenvalues 1 and 3, inverse [[2, 1], [1, 2]]/3 ≥ 0.
    /// let c = MatrixCheck::new(&DMatrix::from_row_slice(2, 2, &[2.0, -1.0, -1.0, 2.0]));
    /// assert!(c.z_pattern && c.nonsingular);
    /// assert!((c.min_real_eigenvalue.unwrap() - 1.0).abs() < 1e-12);
    /// assert!((c.min_inverse_entry.unwrap().value - 1.0 / 3.0).abs() < 1e-12);
    /// assert!(c.eigenvalues_positive() && c.inverse_nonnegative());
    /// assert!(c.is_nonsingular_m_matrix());
    ///
    /// // [[1, 2], [2, 1]]: positive off-diagonal (not a Z-matrix), eigenvalue −1.
    /// let c = MatrixCheck::new(&DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]));
    /// assert!(!c.z_pattern && !c.eigenvalues_positive() && !c.is_nonsingular_m_matrix());
    /// assert_eq!(c.max_off_diagonal.unwrap().value, 2.0);
    /// // Its inverse [[−1, 2], [2, −1]]/3 has negative entries.
    /// assert!(!c.inverse_nonnegative());
    /// ```
    ///
    /// # Panics
    /// If `x` is not square.
    #[must_use]
    pub fn new(x: &DMatrix<f64>) -> Self {
        assert!(x.is_square(), "MatrixCheck needs a square matrix");
        let n = x.nrows();
        let eps = f64::EPSILON;
        let nf = n as f64;
        let norm_inf = norm_inf(x);

        let mut max_off: Option<Entry> = None;
        for i in 0..n {
            for j in 0..n {
                if i != j && max_off.is_none_or(|e| x[(i, j)] > e.value) {
                    max_off = Some(Entry {
                        row: i,
                        col: j,
                        value: x[(i, j)],
                    });
                }
            }
        }
        let z_pattern = max_off.is_none_or(|e| e.value <= 0.0);

        // One faer copy serves the three dense factorisations below (blocked
        // and several times faster than nalgebra's at N in the thousands).
        let xf = faer::Mat::<f64>::from_fn(n, n, |i, j| x[(i, j)]);
        let eigenvalues = eigenvalues(&xf);
        let min_real_eigenvalue = eigenvalues
            .as_ref()
            .map(|ev| ev.iter().map(|l| l.0).fold(f64::INFINITY, f64::min));
        let eigenvalue_tolerance = TOL_FACTOR * nf * eps * norm_inf;

        let singular_value_ratio = singular_value_ratio(&xf);
        let singular_tolerance = TOL_FACTOR * nf * eps;
        let nonsingular = singular_value_ratio.is_some_and(|r| r > singular_tolerance);

        let (min_inverse_entry, inverse_tolerance) =
            match nonsingular.then(|| inverse(&xf)).flatten() {
                Some(inv) => {
                    let (k, v) = inv
                        .iter()
                        .enumerate()
                        .fold(
                            (0, f64::INFINITY),
                            |b, (k, &v)| if v < b.1 { (k, v) } else { b },
                        );
                    // Column-major storage: k = row + col·n.
                    let e = Entry {
                        row: k % n,
                        col: k / n,
                        value: v,
                    };
                    let ninv = self::norm_inf(&inv);
                    (
                        Some(e),
                        Some(TOL_FACTOR * nf * eps * norm_inf * ninv * ninv),
                    )
                }
                None => (None, None),
            };

        Self {
            dim: n,
            norm_inf,
            z_pattern,
            max_off_diagonal: max_off,
            eigenvalues,
            min_real_eigenvalue,
            eigenvalue_tolerance,
            singular_value_ratio,
            singular_tolerance,
            nonsingular,
            min_inverse_entry,
            inverse_tolerance,
        }
    }

    /// Every eigenvalue has real part > [`MatrixCheck::eigenvalue_tolerance`].
    /// See the example on [`MatrixCheck::new`].
    #[must_use]
    pub fn eigenvalues_positive(&self) -> bool {
        self.min_real_eigenvalue
            .is_some_and(|m| m > self.eigenvalue_tolerance)
    }

    /// Nonsingular and X⁻¹ ≥ −tolerance entrywise.
    /// See the example on [`MatrixCheck::new`].
    #[must_use]
    pub fn inverse_nonnegative(&self) -> bool {
        match (self.min_inverse_entry, self.inverse_tolerance) {
            (Some(e), Some(t)) => e.value >= -t,
            _ => false,
        }
    }

    /// A Z-matrix whose eigenvalues all have positive real parts and which is
    /// numerically nonsingular: a nonsingular M-matrix (Berman & Plemmons,
    /// Thm 6.2.3).
    /// See the example on [`MatrixCheck::new`].
    #[must_use]
    pub fn is_nonsingular_m_matrix(&self) -> bool {
        self.z_pattern && self.eigenvalues_positive() && self.nonsingular
    }
}

/// A signed matrix (Φʳ or ΣΦʳ) with its unsigned twin (Φ̄_r or ΣΦ̄).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PhiPair {
    /// Checks of the signed matrix Φʳ = Lˢ/M + Ḡ_r (or ΣΦʳ).
    pub signed: MatrixCheck,
    /// Checks of the unsigned twin Φ̄_r = L̄/M + Ḡ_r (or ΣΦ̄).
    pub abs: MatrixCheck,
    /// Under balance: whether unsigned = Q·signed·Q holds exactly, entry by
    /// entry. `None` when the graph is not structurally balanced.
    pub gauge_similar: Option<bool>,
    /// Under balance: greedy matching distance between the two spectra.
    /// `None` when unbalanced or an eigenvalue iteration failed.
    pub spectrum_distance: Option<f64>,
    /// Threshold √(n·ε)·max(‖X‖_∞, 1) for [`PhiPair::spectra_agree`].
    pub spectrum_tolerance: f64,
}

impl PhiPair {
    fn new(signed: &DMatrix<f64>, abs: &DMatrix<f64>, bip: Option<&Bipartition>) -> Self {
        let s = MatrixCheck::new(signed);
        let a = MatrixCheck::new(abs);
        let n = signed.nrows() as f64;
        let spectrum_tolerance = (n * f64::EPSILON).sqrt() * s.norm_inf.max(1.0);
        let gauge_similar = bip.map(|b| b.gauge(signed) == *abs);
        let spectrum_distance = match (bip, &s.eigenvalues, &a.eigenvalues) {
            (Some(_), Some(x), Some(y)) => Some(spectrum_distance(x, y)),
            _ => None,
        };
        Self {
            signed: s,
            abs: a,
            gauge_similar,
            spectrum_distance,
            spectrum_tolerance,
        }
    }

    /// Under balance: the spectra agree within tolerance. `None` when unbalanced.
    /// See the example on [`SignedDigraph::m_matrix_report`].
    #[must_use]
    pub fn spectra_agree(&self) -> Option<bool> {
        self.gauge_similar?;
        Some(
            self.spectrum_distance
                .is_some_and(|d| d <= self.spectrum_tolerance),
        )
    }

    /// True when unbalanced (nothing to check) or the exact similarity
    /// unsigned = Q·signed·Q holds. The numerical spectral distance is a
    /// diagnostic only: defective eigenvalues (unit weights on a chain give
    /// Jordan blocks) move by O(ε^{1/k}), which no fixed tolerance separates
    /// from a genuine mismatch, whereas the exact similarity proves equality.
    fn twin_ok(&self) -> bool {
        self.gauge_similar != Some(false)
    }
}

/// Lemma 2 checks for one leader r.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LeaderMMatrix {
    /// Leader r (0-based).
    pub leader: usize,
    /// The paper's label N + r + 1.
    pub label: usize,
    /// Φʳ and Φ̄_r.
    pub phi: PhiPair,
    /// Followers (0-based) with no directed path from leader r.
    pub unreachable_from_leader: Vec<usize>,
    /// Structural criterion (all reachable from r) equals numerical
    /// nonsingularity of Φ̄_r.
    pub nonsingularity_agrees: bool,
}

impl LeaderMMatrix {
    /// Whether Φ̄_r is nonsingular by the structural criterion (every follower
    /// reachable from leader r).
    /// See the example on [`SignedDigraph::m_matrix_report`].
    #[must_use]
    pub fn abs_nonsingular(&self) -> bool {
        self.unreachable_from_leader.is_empty()
    }
}

/// The corrected Lemma 2, checked on a graph: per leader and for the sum.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MMatrixReport {
    /// The follower subgraph is structurally balanced (Definition 1).
    pub balanced: bool,
    /// Assumption 1 holds (every follower reachable from some leader).
    pub assumption_1: bool,
    /// Per-leader results, in leader order.
    pub leaders: Vec<LeaderMMatrix>,
    /// ΣΦʳ = Lˢ + ΣḠ_r and ΣΦ̄ = L̄ + ΣḠ_r.
    pub sum: PhiPair,
}

impl MMatrixReport {
    /// The corrected Lemma 2's conclusions hold on this graph:
    /// ΣΦ̄ is a nonsingular M-matrix with (ΣΦ̄)⁻¹ ≥ 0; for every leader the
    /// structural and numerical nonsingularity of Φ̄_r agree; and, when the
    /// graph is balanced, every unsigned matrix equals Q·(its signed twin)·Q
    /// exactly, so the spectra agree ([`PhiPair::spectra_agree`] reports the
    /// numerical comparison as a diagnostic, not a condition). (Requires Assumption 1 for the first part; a single
    /// singular Φ̄_r is allowed.) Balance itself is not required.
    /// See the example on [`SignedDigraph::m_matrix_report`].
    #[must_use]
    pub fn holds(&self) -> bool {
        self.failures().is_empty()
    }

    /// Human-readable reasons why [`MMatrixReport::holds`] is false (empty when it holds).
    /// See the example on [`SignedDigraph::m_matrix_report`].
    #[must_use]
    pub fn failures(&self) -> Vec<String> {
        let mut out = Vec::new();
        let a = &self.sum.abs;
        if !a.z_pattern {
            out.push("ΣΦ̄ is not a Z-matrix".to_owned());
        }
        if !a.eigenvalues_positive() {
            out.push(match a.min_real_eigenvalue {
                Some(re) => format!(
                    "ΣΦ̄ has an eigenvalue with real part {re:.3e} ≤ tolerance {:.3e}",
                    a.eigenvalue_tolerance
                ),
                None => "ΣΦ̄: the eigensolver did not converge".to_owned(),
            });
        }
        if !a.nonsingular {
            out.push(
                "ΣΦ̄ is singular (Assumption 1 fails or the matrix is ill-conditioned)".to_owned(),
            );
        } else if !a.inverse_nonnegative() {
            out.push(match a.min_inverse_entry {
                Some(e) => format!(
                    "(ΣΦ̄)⁻¹ has a negative entry {:.3e} at ({}, {}) (1-based)",
                    e.value,
                    e.row + 1,
                    e.col + 1
                ),
                None => "(ΣΦ̄)⁻¹ could not be formed".to_owned(),
            });
        }
        if !self.sum.twin_ok() {
            out.push("ΣΦ̄ ≠ Q(ΣΦʳ)Q".to_owned());
        }
        for l in &self.leaders {
            if !l.nonsingularity_agrees {
                out.push(format!(
                    "leader {}: Φ̄ nonsingular numerically = {}, by reachability = {}",
                    l.label,
                    l.phi.abs.nonsingular,
                    l.abs_nonsingular()
                ));
            }
            if !l.phi.twin_ok() {
                out.push(format!(
                    "leader {}: Φ̄ ≠ QΦQ or their spectra differ",
                    l.label
                ));
            }
        }
        out
    }

    /// The printed (uncorrected) Lemma 2: every signed Φʳ is a nonsingular
    /// M-matrix with a non-negative inverse. False on the paper's graph.
    /// See the example on [`SignedDigraph::m_matrix_report`].
    #[must_use]
    pub fn printed_lemma_2_holds(&self) -> bool {
        self.leaders
            .iter()
            .all(|l| l.phi.signed.is_nonsingular_m_matrix() && l.phi.signed.inverse_nonnegative())
    }
}

impl SignedDigraph {
    /// Checks the corrected Lemma 2 (see the [module docs](crate::lemma2)).
    /// Never fails: every outcome is reported. Cost O(M·N³) time and O(N²)
    /// memory (dense): for large N use the sparse
    /// [`SignedDigraph::m_matrix_certificate`].
    ///
    /// # Example
    /// ```
    /// use paboc_graph::SignedDigraph;
    ///
    /// // Chain 1 → 2 → 3 (a_21 = +1, a_32 = −2); leader 4 pins 1, leader 5 pins 3.
    /// // (Distinct diagonals: the triangular Φ's are diagonalisable.)
    /// let g = SignedDigraph::builder(3, 2)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, -2.0)
    ///     .pin(0, 0, 2.0)
    ///     .pin(1, 2, -0.5)
    ///     .build()?;
    /// let rep = g.m_matrix_report();
    /// assert!(rep.balanced && rep.assumption_1);
    /// assert!(rep.holds() && rep.failures().is_empty()); // corrected Lemma 2
    /// assert!(rep.sum.abs.is_nonsingular_m_matrix() && rep.sum.abs.inverse_nonnegative());
    /// assert_eq!(rep.sum.gauge_similar, Some(true)); // ΣΦ̄ = Q(ΣΦʳ)Q exactly
    /// // Leader 5 reaches only follower 3, so Φ̄_5 is singular, as is Φ⁵:
    /// assert!(rep.leaders[0].abs_nonsingular());
    /// assert!(!rep.leaders[1].abs_nonsingular() && !rep.leaders[1].phi.abs.nonsingular);
    /// assert!(!rep.printed_lemma_2_holds()); // the printed lemma claims Φ⁵ nonsingular
    /// // On a balanced graph the spectra of the signed and unsigned twins agree.
    /// assert_eq!(rep.leaders[0].phi.gauge_similar, Some(true));
    /// assert_eq!(rep.leaders[0].phi.spectra_agree(), Some(true));
    ///
    /// // Without Assumption 1 (follower 2 unreachable) ΣΦ̄ is singular: a failure.
    /// let g = SignedDigraph::builder(2, 1).pin(0, 0, 1.0).build()?;
    /// let rep = g.m_matrix_report();
    /// assert!(!rep.holds() && !rep.failures().is_empty());
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn m_matrix_report(&self) -> MMatrixReport {
        let balance = self.structural_balance();
        let bip = match &balance {
            StructuralBalance::Balanced(b) => Some(b),
            StructuralBalance::Unbalanced(_) => None,
        };
        let leaders = (0..self.n_leaders())
            .map(|r| {
                let phi = PhiPair::new(&self.phi(r), &self.phi_abs(r), bip);
                let reach = self.reachable_from_leader(r);
                let unreachable_from_leader: Vec<usize> =
                    (0..self.n_followers()).filter(|&i| !reach[i]).collect();
                let nonsingularity_agrees =
                    phi.abs.nonsingular == unreachable_from_leader.is_empty();
                LeaderMMatrix {
                    leader: r,
                    label: self.leader_label(r),
                    phi,
                    unreachable_from_leader,
                    nonsingularity_agrees,
                }
            })
            .collect();
        MMatrixReport {
            balanced: bip.is_some(),
            assumption_1: self.reachability().holds(),
            leaders,
            sum: PhiPair::new(&self.phi_sum(), &self.phi_abs_sum(), bip),
        }
    }
}

/// ‖X‖_∞: the maximum absolute row sum.
pub(crate) fn norm_inf(x: &DMatrix<f64>) -> f64 {
    x.row_iter()
        .map(|r| r.iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Eigenvalues (re, im) by faer's dense non-symmetric eigensolver (Hessenberg
/// reduction and multishift QR with aggressive early deflation); `None` if it
/// reports non-convergence. (nalgebra's Schur iteration was tried first and
/// failed to converge on some random 40 × 40 ΣΦ̄, see docs/lemmas.md.)
fn eigenvalues(x: &faer::Mat<f64>) -> Option<Vec<(f64, f64)>> {
    if x.nrows() == 0 {
        return Some(Vec::new());
    }
    let ev = x.eigenvalues().ok()?;
    Some(ev.iter().map(|c| (c.re, c.im)).collect())
}

/// σ_min / σ_max by faer's singular value decomposition (values only; 0 for
/// the zero matrix, 1 for the empty one); `None` if it reports non-convergence.
fn singular_value_ratio(x: &faer::Mat<f64>) -> Option<f64> {
    if x.nrows() == 0 {
        return Some(1.0);
    }
    // Sorted in non-increasing order.
    let s = x.singular_values().ok()?;
    let (max, min) = (s[0], s[s.len() - 1]);
    Some(if max > 0.0 { min / max } else { 0.0 })
}

/// X⁻¹ from faer's partially pivoted LU, `None` unless every entry is finite
/// (called only once the singular values say X is nonsingular).
fn inverse(x: &faer::Mat<f64>) -> Option<DMatrix<f64>> {
    use faer::linalg::solvers::DenseSolveCore;
    let inv = x.partial_piv_lu().inverse();
    let n = x.nrows();
    let out = DMatrix::from_fn(n, n, |i, j| inv[(i, j)]);
    out.iter().all(|v| v.is_finite()).then_some(out)
}

/// Greedy bottleneck matching distance between two multisets of complex
/// numbers of equal size: each element of `x` in turn takes the nearest
/// unused element of `y`. An upper bound on the optimal bottleneck distance.
fn spectrum_distance(x: &[(f64, f64)], y: &[(f64, f64)]) -> f64 {
    if x.len() != y.len() {
        return f64::INFINITY;
    }
    let mut used = vec![false; y.len()];
    let mut worst = 0.0f64;
    for a in x {
        let mut best = (usize::MAX, f64::INFINITY);
        for (k, b) in y.iter().enumerate() {
            let d = (a.0 - b.0).hypot(a.1 - b.1);
            if !used[k] && d < best.1 {
                best = (k, d);
            }
        }
        if best.0 == usize::MAX {
            return f64::INFINITY;
        }
        used[best.0] = true;
        worst = worst.max(best.1);
    }
    worst
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hand_computed_matrix_checks() {
        // [[2, −1], [−1, 2]]: M-matrix, eigenvalues 1, 3, inverse [[2,1],[1,2]]/3.
        let x = DMatrix::from_row_slice(2, 2, &[2.0, -1.0, -1.0, 2.0]);
        let c = MatrixCheck::new(&x);
        assert!(
            c.z_pattern && c.nonsingular && c.eigenvalues_positive() && c.inverse_nonnegative()
        );
        assert!(c.is_nonsingular_m_matrix());
        assert!((c.min_real_eigenvalue.unwrap() - 1.0).abs() < 1e-14);
        assert!((c.min_inverse_entry.unwrap().value - 1.0 / 3.0).abs() < 1e-14);
        assert!((c.singular_value_ratio.unwrap() - 1.0 / 3.0).abs() < 1e-14);
        // [[1, 1], [0, 1]]: not a Z-matrix; inverse [[1, −1], [0, 1]].
        let c = MatrixCheck::new(&DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]));
        assert!(!c.z_pattern);
        assert_eq!(
            c.max_off_diagonal,
            Some(Entry {
                row: 0,
                col: 1,
                value: 1.0
            })
        );
        assert_eq!(c.min_inverse_entry.map(|e| (e.row, e.col)), Some((0, 1)));
        assert!(!c.inverse_nonnegative());
        // Laplacian [[1, −1], [−1, 1]]: singular M-matrix.
        let c = MatrixCheck::new(&DMatrix::from_row_slice(2, 2, &[1.0, -1.0, -1.0, 1.0]));
        assert!(c.z_pattern && !c.nonsingular && !c.eigenvalues_positive());
        assert!(c.min_inverse_entry.is_none() && !c.inverse_nonnegative());
        // Rotation-like [[1, −2], [2, 1]]: eigenvalues 1 ± 2i, positive real parts, not Z.
        let c = MatrixCheck::new(&DMatrix::from_row_slice(2, 2, &[1.0, -2.0, 2.0, 1.0]));
        assert!(c.eigenvalues_positive() && !c.z_pattern && !c.is_nonsingular_m_matrix());
        let ev = c.eigenvalues.unwrap();
        assert!(
            ev.iter()
                .all(|l| (l.0 - 1.0).abs() < 1e-14 && (l.1.abs() - 2.0).abs() < 1e-14)
        );
    }

    #[test]
    fn spectrum_distance_matches_permuted() {
        let x = [(1.0, 0.0), (2.0, 1.0), (2.0, -1.0)];
        let y = [(2.0, -1.0), (1.0, 1e-9), (2.0, 1.0)];
        assert!((spectrum_distance(&x, &y) - 1e-9).abs() < 1e-15);
        assert_eq!(spectrum_distance(&x, &y[..2]), f64::INFINITY);
    }

    #[test]
    fn chain_report_balanced() {
        // 1 → 2 (−1), leader 3 pins 1 (+1), leader 4 pins 2 (+2).
        // Φ for leader 3 (index 0): Lˢ/2 + diag(1, 0) = [[1, 0], [1/2, 1/2]];
        // Φ̄ = [[1, 0], [−1/2, 1/2]]; both nonsingular, eigenvalues 1 and 1/2.
        // Φ for leader 4: [[0, 0], [1/2, 5/2]]: singular (follower 1 unreachable from 4).
        let g = SignedDigraph::builder(2, 2)
            .edge(0, 1, -1.0)
            .pin(0, 0, 1.0)
            .pin(1, 1, 2.0)
            .build()
            .unwrap();
        let rep = g.m_matrix_report();
        assert!(rep.balanced && rep.assumption_1);
        assert!(rep.holds(), "{:?}", rep.failures());
        let l0 = &rep.leaders[0];
        assert!(
            l0.abs_nonsingular() && l0.phi.abs.nonsingular && l0.phi.abs.is_nonsingular_m_matrix()
        );
        assert!(!l0.phi.signed.z_pattern);
        assert_eq!(l0.phi.gauge_similar, Some(true));
        assert_eq!(l0.phi.spectra_agree(), Some(true));
        let l1 = &rep.leaders[1];
        assert_eq!(l1.unreachable_from_leader, vec![0]);
        assert!(!l1.phi.abs.nonsingular && l1.nonsingularity_agrees);
        assert!(!rep.printed_lemma_2_holds());
        // ΣΦ̄ = [[1, 0], [−1, 3]], inverse [[1, 0], [1/3, 1/3]] ≥ 0.
        assert!(rep.sum.abs.is_nonsingular_m_matrix() && rep.sum.abs.inverse_nonnegative());
        assert_eq!(rep.sum.abs.min_inverse_entry.unwrap().value, 0.0);
    }

    #[test]
    fn unit_chain_jordan_block_still_holds() {
        // 1 → 2 → 3 → 4 with unit weights (+, −, +), leader 5 pins 1: ΣΦʳ has
        // the eigenvalue 1 in a Jordan block of size 4; the exact similarity
        // decides, whatever the eigensolver's O(ε^{1/4}) scatter.
        let g = SignedDigraph::builder(4, 1)
            .edge(0, 1, 1.0)
            .edge(1, 2, -1.0)
            .edge(2, 3, 1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        let rep = g.m_matrix_report();
        assert!(rep.holds(), "{:?}", rep.failures());
        assert_eq!(rep.sum.gauge_similar, Some(true));
        let ev = rep.sum.abs.eigenvalues.as_ref().unwrap();
        assert!(ev.iter().all(|l| (l.0 - 1.0).hypot(l.1) < 1e-3), "{ev:?}");
    }

    #[test]
    fn unreachable_breaks_the_sum() {
        let g = SignedDigraph::builder(2, 1)
            .edge(1, 0, 1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        let rep = g.m_matrix_report();
        assert!(!rep.assumption_1);
        assert!(!rep.holds());
        assert!(!rep.sum.abs.nonsingular);
    }
}
