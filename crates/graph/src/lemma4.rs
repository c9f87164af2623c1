//! Lemma 4, corrected: the containment weights W of the equilibrium y* = (W ⊗ I) y_L.
//!
//! Setting the neighbourhood output error e^s_y to zero gives
//! (ΣΦʳ ⊗ I) y* = Σ_r (G_r 1 ⊗ y_r), so
//!
//! ```text
//!     W = (ΣΦʳ)⁻¹ [G_1·1, …, G_M·1]      (N × M),      y*_i = Σ_r W_ir y_r.
//! ```
//!
//! The printed Lemma 4 splits G_r = M_r − N_r into its positive and negative
//! parts (M_r = diag(max(g_ir, 0)), N_r = diag(max(−g_ir, 0))) and claims the
//! weights (ΣΦʳ)⁻¹M_r1 of y_r and (ΣΦʳ)⁻¹N_r1 of −y_r are non-negative and
//! sum to one. On signed graphs they can be negative (they are on the paper's
//! graph). What holds under Assumption 1 is
//!
//! ```text
//!     Σ_r |W_ir| ≤ 1   for every follower i,
//! ```
//!
//! with equality when every leader's pinning signs agree with the
//! bipartition, so y*_i is in the convex hull of {±y_r}: with
//! s_i = 1 − Σ_r |W_ir|, the coefficients
//! a_ir = max(W_ir, 0) + s_i/(2M) of y_r and b_ir = max(−W_ir, 0) + s_i/(2M)
//! of −y_r are ≥ 0, sum to one and give Σ_r (a_ir − b_ir) y_r = y*_i.
//!
//! Proof sketch (docs/lemmas.md): the comparison matrix of ΣΦʳ is ΣΦ̄, a
//! nonsingular M-matrix under Assumption 1, so |(ΣΦʳ)⁻¹| ≤ (ΣΦ̄)⁻¹
//! entrywise (Ostrowski 1937); and ΣΦ̄·1 = ΣḠ·1 because L̄·1 = 0. Hence
//! Σ_r |W_ir| ≤ ((ΣΦ̄)⁻¹ ΣḠ 1)_i = 1. Under balance ΣΦʳ = Q·ΣΦ̄·Q gives
//! W = Q(ΣΦ̄)⁻¹QG·1 and equality when σ_i sgn(g_ir) is constant per leader.
//!
//! # Tolerances
//! The solve uses LU with partial pivoting on the dense ΣΦʳ (no explicit
//! inverse) up to [`SPARSE_LEMMA_MIN`](crate::SPARSE_LEMMA_MIN) followers and
//! faer's sparse LU above ([`crate::sparse`]). Its normwise backward error
//! ‖ΣΦʳ·X − B‖_∞ / (‖ΣΦʳ‖_∞‖X‖_∞ + ‖B‖_∞) must be ≤ c·n·ε (c = 100), else
//! [`GraphError::IllConditioned`]. The bound Σ_r|W_ir| ≤ 1 is checked with
//! slack c·n·ε·κ, where κ = ‖ΣΦʳ‖_∞·‖(ΣΦ̄)⁻¹1‖_∞ ≥ κ_∞(ΣΦʳ) is a rigorous
//! condition-number bound from one extra solve.
//!
//! References: A. M. Ostrowski, "Über die Determinanten mit überwiegender
//! Hauptdiagonale", Comment. Math. Helv. 10 (1937); Berman & Plemmons (1994), Ch. 6.

use crate::lemma2::{TOL_FACTOR, norm_inf};
use crate::{GraphError, SignedDigraph};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// Non-negative coefficients of follower i's equilibrium in the hull of {±y_r}.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HullCoefficients {
    /// Follower i (0-based).
    pub follower: usize,
    /// a_ir ≥ 0: the coefficient of y_r, per leader r.
    pub a: Vec<f64>,
    /// b_ir ≥ 0: the coefficient of −y_r, per leader r.
    pub b: Vec<f64>,
    /// s_i = 1 − Σ_r |W_ir| (before clamping at 0), spread evenly over a and b.
    pub slack: f64,
}

impl HullCoefficients {
    /// Σ_r (a_ir + b_ir); 1 up to rounding (and up to a clamped negative slack).
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn sum(&self) -> f64 {
        self.a.iter().chain(&self.b).sum()
    }

    /// The point Σ_r a_ir y_r + Σ_r b_ir (−y_r) for leader outputs `y_leaders`
    /// (M × p, row r = y_rᵀ).
    /// See the example on [`SignedDigraph::containment_weights`].
    ///
    /// # Panics
    /// If `y_leaders` does not have M rows.
    #[must_use]
    pub fn combine(&self, y_leaders: &DMatrix<f64>) -> DVector<f64> {
        assert_eq!(y_leaders.nrows(), self.a.len(), "one row per leader");
        let mut out = DVector::zeros(y_leaders.ncols());
        for r in 0..self.a.len() {
            out += y_leaders.row(r).transpose() * self.a[r];
            out -= y_leaders.row(r).transpose() * self.b[r];
        }
        out
    }
}

/// The corrected Lemma 4 on a graph: W, the printed weights, and the hull coefficients.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ContainmentWeights {
    #[serde(serialize_with = "rows")]
    w: DMatrix<f64>,
    #[serde(serialize_with = "rows")]
    printed_positive: DMatrix<f64>,
    #[serde(serialize_with = "rows")]
    printed_negative: DMatrix<f64>,
    residual: f64,
    residual_tolerance: f64,
    condition_bound: f64,
    bound_tolerance: f64,
    row_abs_sums: Vec<f64>,
    coefficients: Vec<HullCoefficients>,
}

impl ContainmentWeights {
    /// W = (ΣΦʳ)⁻¹[G_1·1, …, G_M·1], N × M.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn w(&self) -> &DMatrix<f64> {
        &self.w
    }

    /// The printed Lemma 4's weights of y_r: column r is (ΣΦʳ)⁻¹M_r·1
    /// (M_r = positive part of G_r). Can be negative.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn printed_positive(&self) -> &DMatrix<f64> {
        &self.printed_positive
    }

    /// The printed Lemma 4's weights of −y_r: column r is (ΣΦʳ)⁻¹N_r·1
    /// (N_r = negative part of G_r, G_r = M_r − N_r). Can be negative.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn printed_negative(&self) -> &DMatrix<f64> {
        &self.printed_negative
    }

    /// Row sums of the printed weights, Σ_r ((ΣΦʳ)⁻¹(M_r + N_r)1)_i = ((ΣΦʳ)⁻¹ΣḠ1)_i.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn printed_row_sums(&self) -> Vec<f64> {
        (0..self.w.nrows())
            .map(|i| self.printed_positive.row(i).sum() + self.printed_negative.row(i).sum())
            .collect()
    }

    /// Normwise backward error of the solve (see the module docs).
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn residual(&self) -> f64 {
        self.residual
    }

    /// The threshold c·n·ε the residual passed.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn residual_tolerance(&self) -> f64 {
        self.residual_tolerance
    }

    /// κ = ‖ΣΦʳ‖_∞·‖(ΣΦ̄)⁻¹‖_∞, an upper bound on the condition number κ_∞(ΣΦʳ).
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn condition_bound(&self) -> f64 {
        self.condition_bound
    }

    /// Slack c·n·ε·κ allowed in Σ_r |W_ir| ≤ 1 and in the coefficient sums.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn bound_tolerance(&self) -> f64 {
        self.bound_tolerance
    }

    /// Σ_r |W_ir| for each follower i.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn row_abs_sums(&self) -> &[f64] {
        &self.row_abs_sums
    }

    /// Every row satisfies Σ_r |W_ir| ≤ 1 + [`ContainmentWeights::bound_tolerance`].
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn bound_holds(&self) -> bool {
        self.row_abs_sums
            .iter()
            .all(|&s| s <= 1.0 + self.bound_tolerance)
    }

    /// Per follower, the coefficients (a_r, b_r) of y_r and −y_r.
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn coefficients(&self) -> &[HullCoefficients] {
        &self.coefficients
    }

    /// Whether the printed Lemma 4 holds: its weights are non-negative and
    /// each row sums to one (within [`ContainmentWeights::bound_tolerance`]).
    /// See the example on [`SignedDigraph::containment_weights`].
    #[must_use]
    pub fn printed_lemma_4_holds(&self) -> bool {
        let t = self.bound_tolerance;
        self.printed_positive
            .iter()
            .chain(self.printed_negative.iter())
            .all(|&v| v >= -t)
            && self.printed_row_sums().iter().all(|s| (s - 1.0).abs() <= t)
    }

    /// The equilibrium y* = W·Y_L for leader outputs `y_leaders` (M × p, row r
    /// = y_rᵀ); row i of the result is y*_iᵀ.
    /// See the example on [`SignedDigraph::containment_weights`].
    ///
    /// # Panics
    /// If `y_leaders` does not have M rows.
    #[must_use]
    pub fn equilibrium(&self, y_leaders: &DMatrix<f64>) -> DMatrix<f64> {
        assert_eq!(y_leaders.nrows(), self.w.ncols(), "one row per leader");
        &self.w * y_leaders
    }
}

fn rows<S: serde::Serializer>(m: &DMatrix<f64>, s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeSeq;
    let mut seq = s.serialize_seq(Some(m.nrows()))?;
    for i in 0..m.nrows() {
        let row: Vec<f64> = m.row(i).iter().copied().collect();
        seq.serialize_element(&row)?;
    }
    seq.end()
}

/// The sparse path: X = (ΣΦʳ)⁻¹·rhs, its normwise backward error and the
/// condition bound ‖ΣΦʳ‖_∞·‖(ΣΦ̄)⁻¹1‖_∞; `None` when a factorisation fails.
fn sparse_solves(g: &SignedDigraph, rhs: &DMatrix<f64>) -> Option<(DMatrix<f64>, f64, f64)> {
    use crate::sparse::{norm_inf_mat, norm_inf_sparse, sparse_mul, sparse_solve};
    let (n, k) = (rhs.nrows(), rhs.ncols());
    let a = g.phi_sum_sparse();
    let b = faer::Mat::<f64>::from_fn(n, k, |i, j| rhs[(i, j)]);
    let x = sparse_solve(&a, &b)?;
    let ax = sparse_mul(&a, &x);
    let res = faer::Mat::<f64>::from_fn(n, k, |i, j| ax[(i, j)] - b[(i, j)]);
    let an = norm_inf_sparse(&a);
    let denom = an * norm_inf_mat(&x) + norm_inf_mat(&b);
    let residual = if denom > 0.0 {
        norm_inf_mat(&res) / denom
    } else {
        0.0
    };
    let ones = faer::Mat::<f64>::from_fn(n, 1, |_, _| 1.0);
    let z = sparse_solve(&g.phi_abs_sum_sparse(), &ones)?;
    let zmax = (0..n).map(|i| z[(i, 0)].abs()).fold(0.0, f64::max);
    Some((
        DMatrix::from_fn(n, k, |i, j| x[(i, j)]),
        residual,
        an * zmax,
    ))
}

impl SignedDigraph {
    /// The corrected Lemma 4: W = (ΣΦʳ)⁻¹[G_1·1, …, G_M·1] with its checks
    /// and hull coefficients (see the [module docs](crate::lemma4)). Dense LU
    /// (O(N³)) up to [`SPARSE_LEMMA_MIN`](crate::SPARSE_LEMMA_MIN) followers,
    /// sparse LU of ΣΦʳ and ΣΦ̄ (faer, [`crate::sparse`]) above, with the same
    /// backward-error and condition-bound checks.
    ///
    /// # Errors
    /// [`GraphError::Unreachable`] when Assumption 1 fails (ΣΦʳ is then
    /// singular), naming the followers without a path from any leader;
    /// [`GraphError::IllConditioned`] when the LU solve fails or its backward
    /// error exceeds the tolerance.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_graph::SignedDigraph;
    ///
    /// // Chain 1 → 2 → 3 (a_21 = +1, a_32 = −2); leader 4 pins 1 (g = 1), leader 5
    /// // pins 3 (g = −0.5). By hand: W = [[1, 0], [1, 0], [−0.8, −0.2]].
    /// let g = SignedDigraph::builder(3, 2)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, -2.0)
    ///     .pin(0, 0, 1.0)
    ///     .pin(1, 2, -0.5)
    ///     .build()?;
    /// let cw = g.containment_weights()?;
    /// let w = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 1.0, 0.0, -0.8, -0.2]);
    /// assert!((cw.w() - &w).amax() < 1e-14);
    /// assert!(cw.residual() <= cw.residual_tolerance());
    /// assert!(cw.condition_bound() >= 1.0 && cw.bound_tolerance() > 0.0);
    /// // Σ_r |W_ir| = 1 for every follower (the pins agree with the bipartition).
    /// assert!(cw.row_abs_sums().iter().all(|s| (s - 1.0).abs() < 1e-14));
    /// assert!(cw.bound_holds());
    ///
    /// // Equilibrium y* = W·y_L for scalar leader outputs y_4 = 2, y_5 = −3 ...
    /// let y_l = DMatrix::from_row_slice(2, 1, &[2.0, -3.0]);
    /// let y = cw.equilibrium(&y_l);
    /// assert!((y[(2, 0)] - (-1.0)).abs() < 1e-14);
    /// // ... and each y*_i is a convex combination of {±y_r}.
    /// for (i, c) in cw.coefficients().iter().enumerate() {
    ///     assert!(c.a.iter().chain(&c.b).all(|&v| v >= 0.0));
    ///     assert!((c.sum() - 1.0).abs() < 1e-14 && c.slack.abs() < 1e-14);
    ///     assert!((c.combine(&y_l)[0] - y[(i, 0)]).abs() < 1e-14);
    /// }
    ///
    /// // The printed Lemma 4 fails here: the weight of y_4 at follower 3 is −0.8.
    /// assert!((cw.printed_positive()[(2, 0)] + 0.8).abs() < 1e-14);
    /// assert!((cw.printed_negative()[(2, 1)] - 0.2).abs() < 1e-14);
    /// assert!((cw.printed_row_sums()[2] + 0.6).abs() < 1e-14);
    /// assert!(!cw.printed_lemma_4_holds());
    ///
    /// // Without Assumption 1 there is no W.
    /// assert!(SignedDigraph::builder(2, 1).pin(0, 0, 1.0).build()?.containment_weights().is_err());
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    pub fn containment_weights(&self) -> Result<ContainmentWeights, GraphError> {
        let reach = self.reachability();
        if !reach.holds() {
            return Err(GraphError::Unreachable {
                followers: reach.unreachable().to_vec(),
            });
        }
        let n = self.n_followers();
        let m = self.n_leaders();
        let eps = f64::EPSILON;
        let c = TOL_FACTOR * n as f64 * eps;

        // Right-hand sides [G·1 | M·1 | N·1], N × 3M.
        let mut rhs = DMatrix::zeros(n, 3 * m);
        for r in 0..m {
            for (i, g) in self.pinning_vector(r).into_iter().enumerate() {
                rhs[(i, r)] = g;
                rhs[(i, m + r)] = g.max(0.0);
                rhs[(i, 2 * m + r)] = (-g).max(0.0);
            }
        }
        let ill = |residual: f64, tolerance: f64| GraphError::IllConditioned {
            what: "solving ΣΦʳ·X = [G_1·1, …, G_M·1]".to_owned(),
            residual,
            tolerance,
        };
        let (x, residual, condition_bound) = if n > crate::sparse::SPARSE_LEMMA_MIN {
            sparse_solves(self, &rhs).ok_or_else(|| ill(f64::INFINITY, c))?
        } else {
            let a = self.phi_sum();
            let x = a
                .clone()
                .lu()
                .solve(&rhs)
                .ok_or_else(|| ill(f64::INFINITY, c))?;
            let res = &a * &x - &rhs;
            let denom = norm_inf(&a) * norm_inf(&x) + norm_inf(&rhs);
            let residual = if denom > 0.0 {
                norm_inf(&res) / denom
            } else {
                0.0
            };
            // ‖(ΣΦ̄)⁻¹‖_∞ = ‖(ΣΦ̄)⁻¹·1‖_∞ since (ΣΦ̄)⁻¹ ≥ 0 (abs() guards rounding).
            let ones = DVector::from_element(n, 1.0);
            let z = self
                .phi_abs_sum()
                .lu()
                .solve(&ones)
                .ok_or_else(|| ill(f64::INFINITY, c))?;
            (x, residual, norm_inf(&a) * z.amax())
        };
        if residual.is_nan() || residual > c {
            return Err(ill(residual, c));
        }
        let bound_tolerance = c * condition_bound.max(1.0);

        let w = x.columns(0, m).into_owned();
        let printed_positive = x.columns(m, m).into_owned();
        let printed_negative = x.columns(2 * m, m).into_owned();
        let row_abs_sums: Vec<f64> = (0..n)
            .map(|i| w.row(i).iter().map(|v| v.abs()).sum())
            .collect();
        let coefficients = (0..n)
            .map(|i| {
                let slack = 1.0 - row_abs_sums[i];
                let share = slack.max(0.0) / (2.0 * m as f64);
                HullCoefficients {
                    follower: i,
                    a: (0..m).map(|r| w[(i, r)].max(0.0) + share).collect(),
                    b: (0..m).map(|r| (-w[(i, r)]).max(0.0) + share).collect(),
                    slack,
                }
            })
            .collect();
        Ok(ContainmentWeights {
            w,
            printed_positive,
            printed_negative,
            residual,
            residual_tolerance: c,
            condition_bound,
            bound_tolerance,
            row_abs_sums,
            coefficients,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_hand_computed() {
        // 1 → 2 (−1); leader 3 pins 1 (+1). ΣΦʳ = [[1, 0], [1, 1]], G·1 = (1, 0):
        // W = (1, −1): follower 2 sits at −y_3, row sums 1 (pin agrees).
        let g = SignedDigraph::builder(2, 1)
            .edge(0, 1, -1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        let cw = g.containment_weights().unwrap();
        assert_eq!(cw.w().as_slice(), &[1.0, -1.0]);
        assert_eq!(cw.row_abs_sums(), &[1.0, 1.0]);
        assert!(cw.bound_holds());
        let c1 = &cw.coefficients()[1];
        assert_eq!(
            (c1.a.as_slice(), c1.b.as_slice(), c1.slack),
            (&[0.0][..], &[1.0][..], 0.0)
        );
        let y = DMatrix::from_row_slice(1, 2, &[3.0, -4.0]);
        assert_eq!(cw.equilibrium(&y).row(1).transpose(), c1.combine(&y));
        // Printed Lemma 4: weight of y_3 for follower 2 is ((ΣΦʳ)⁻¹M·1)_2 = −1 < 0.
        assert_eq!(cw.printed_positive().as_slice(), &[1.0, -1.0]);
        assert!(!cw.printed_lemma_4_holds());
    }

    #[test]
    fn partial_pinning_leaves_slack() {
        // 1 → 2 (+1), 1 → 3 (+1), 2 → 3 (−1): unbalanced triangle; leader 4 pins 1 (+1).
        // ΣΦʳ = [[1,0,0],[−1,1,0],[−1,1,2]], G·1 = (1,0,0) ⇒ W = (1, 1, 0).
        let g = SignedDigraph::builder(3, 1)
            .edge(0, 1, 1.0)
            .edge(0, 2, 1.0)
            .edge(1, 2, -1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        let cw = g.containment_weights().unwrap();
        let w = cw.w();
        assert!(
            (w[(0, 0)] - 1.0).abs() < 1e-15
                && (w[(1, 0)] - 1.0).abs() < 1e-15
                && w[(2, 0)].abs() < 1e-15
        );
        let c2 = &cw.coefficients()[2];
        assert!((c2.slack - 1.0).abs() < 1e-15);
        assert!((c2.a[0] - 0.5).abs() < 1e-15 && (c2.b[0] - 0.5).abs() < 1e-15);
        assert!(cw.residual() <= cw.residual_tolerance());
    }

    #[test]
    fn unreachable_is_an_error_naming_followers() {
        let g = SignedDigraph::builder(3, 1)
            .edge(0, 1, 1.0)
            .edge(2, 1, 1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        let e = g.containment_weights().unwrap_err();
        assert_eq!(e, GraphError::Unreachable { followers: vec![2] });
        assert!(e.to_string().contains("{3}"), "{e}");
    }
}
