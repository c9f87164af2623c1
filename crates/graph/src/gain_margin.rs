//! How far a uniform scaling of the neighbours' data may go before the
//! follower coupling stops being a nonsingular M-matrix.
//!
//! A multiplicative privacy mask sends c·xⱼ instead of xⱼ on every
//! follower-to-follower link (the paper's follower mask, Section III-B, has
//! c(t) = 1 + φᶠe^{−σᶠt}). The observer's coupling matrix then is
//!
//! `M(c) = D̄ + Σ_r Ḡ_r − c·A`,
//!
//! which on a structurally balanced graph is similar (by the signature Q) to
//! `D̄ + Σ_r Ḡ_r − c·Ā`. Writing `Δ = D̄ + Σ_r Ḡ_r` (positive diagonal when
//! every follower has an in-neighbour or a pin), `M(c) = Δ(I − c·Δ⁻¹Ā)` is a
//! nonsingular M-matrix exactly when `c·ρ(Δ⁻¹Ā) < 1`, i.e. for
//! `0 ≤ c < c* = 1/ρ(Δ⁻¹Ā)`. For c ≥ c* the unmasked-error dynamics
//! −exp(ϑ)·M(c) have an eigenvalue with non-positive real part, and under the
//! adaptive exp(ϑ) gain such an unstable mode can blow up in finite time.
//! Since c(t) = 1 + φe^{−σt} decreases, the mask is safe from t = 0 on iff
//! 1 + φ < c*.
//!
//! ρ(Δ⁻¹Ā) is bracketed by Collatz–Wielandt bounds from a power iteration on
//! `(I + Δ⁻¹Ā)/2` (positive diagonal, so iterates stay positive): for any
//! x > 0, min_i (Bx)_i/x_i ≤ ρ(B) ≤ max_i (Bx)_i/x_i. O(N + |E|) per
//! iteration, no dense matrix, valid for reducible graphs too (the bracket
//! may then close slowly; the bounds are reported as they are).
//!
//! References: R. S. Varga, *Matrix Iterative Analysis*, 2nd ed., Springer
//! 2000, Thm. 3.18 (M = D − N nonsingular M-matrix iff ρ(D⁻¹N) < 1) and §2.1
//! (Collatz–Wielandt bounds); A. Berman, R. J. Plemmons, *Nonnegative
//! Matrices in the Mathematical Sciences*, SIAM 1994, Ch. 6.

use crate::SignedDigraph;

/// Bracket of the gain margin c* = 1/ρ(Δ⁻¹Ā).
#[derive(Debug, Clone, PartialEq)]
pub struct GainMargin {
    /// Lower bound of c*: every scaling c < `lower` keeps M(c) a nonsingular M-matrix.
    pub lower: f64,
    /// Upper bound of c*: every scaling c ≥ `upper` makes M(c) fail to be one.
    /// `f64::INFINITY` when there are no follower-to-follower links.
    pub upper: f64,
    /// Power iterations used.
    pub iterations: usize,
    /// Followers (0-based) with neither an in-neighbour nor a pin: Δᵢᵢ = 0, so
    /// M(c) is singular for every c and the margin is 0.
    pub isolated: Vec<usize>,
}

impl GainMargin {
    /// Whether a scaling `c` is certainly inside the margin (c < lower).
    /// See the example on [`SignedDigraph::gain_margin`].
    #[must_use]
    pub fn admits(&self, c: f64) -> bool {
        c < self.lower
    }

    /// Whether a scaling `c` is certainly outside the margin (c ≥ upper).
    /// See the example on [`SignedDigraph::gain_margin`].
    #[must_use]
    pub fn rejects(&self, c: f64) -> bool {
        c >= self.upper
    }
}

impl SignedDigraph {
    /// The gain margin c* = 1/ρ((D̄ + ΣḠ)⁻¹Ā) of the follower coupling,
    /// bracketed to relative width `rel_tol` or after `max_iter` power
    /// iterations (see the module docs).
    ///
    /// # Example
    /// ```
    /// use paboc_graph::SignedDigraph;
    ///
    /// // 1 ⇄ 2 with unit weights, leader 3 pins follower 1: Δ = diag(2, 1),
    /// // Δ⁻¹Ā = [[0, 1/2], [1, 0]], ρ = 1/√2, so c* = √2.
    /// let g = SignedDigraph::builder(2, 1)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 0, 1.0)
    ///     .pin(0, 0, 1.0)
    ///     .build()?;
    /// let gm = g.gain_margin(1e-9, 10_000);
    /// let c_star = 2f64.sqrt();
    /// assert!(gm.lower <= c_star * (1.0 + 1e-12) && c_star <= gm.upper * (1.0 + 1e-12));
    /// assert!(gm.upper - gm.lower <= 1e-8 * c_star);
    /// assert!(gm.isolated.is_empty() && gm.iterations > 0);
    /// assert!(gm.admits(1.4) && !gm.rejects(1.4));
    /// assert!(gm.rejects(1.5) && !gm.admits(1.5));
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn gain_margin(&self, rel_tol: f64, max_iter: usize) -> GainMargin {
        let n = self.n_followers();
        let delta: Vec<f64> = (0..n)
            .map(|i| {
                self.abs_in_degree(i)
                    + self
                        .pinning_of(i)
                        .iter()
                        .map(|&(_, g)| g.abs())
                        .sum::<f64>()
            })
            .collect();
        let isolated: Vec<usize> = (0..n).filter(|&i| delta[i] <= 0.0).collect();
        if !isolated.is_empty() {
            return GainMargin {
                lower: 0.0,
                upper: 0.0,
                iterations: 0,
                isolated,
            };
        }
        if self.follower_links_acyclic() {
            // Δ⁻¹Ā is nilpotent (a DAG): ρ = 0, every scaling is admissible.
            return GainMargin {
                lower: f64::INFINITY,
                upper: f64::INFINITY,
                iterations: 0,
                isolated,
            };
        }
        let mut x = vec![1.0_f64; n];
        let mut y = vec![0.0_f64; n];
        let (mut rho_lo, mut rho_hi) = (0.0_f64, f64::INFINITY);
        let mut iterations = 0;
        while iterations < max_iter.max(1) {
            iterations += 1;
            let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
            let mut top = 0.0_f64;
            for i in 0..n {
                let bx: f64 = self
                    .in_neighbours(i)
                    .iter()
                    .map(|&(j, a)| a.abs() * x[j])
                    .sum::<f64>()
                    / delta[i];
                y[i] = 0.5 * (x[i] + bx);
                let r = y[i] / x[i];
                lo = lo.min(r);
                hi = hi.max(r);
                top = top.max(y[i]);
            }
            // Bounds on ρ((I + B)/2) map to ρ(B) = 2ρ' − 1 (≥ 0).
            rho_lo = rho_lo.max(2.0 * lo - 1.0);
            rho_hi = rho_hi.min(2.0 * hi - 1.0);
            for (xi, &yi) in x.iter_mut().zip(&y) {
                // Keep the iterate positive and O(1) (underflow guard).
                *xi = (yi / top).max(f64::MIN_POSITIVE);
            }
            if iterations % 8 == 0 {
                rho_lo = rho_lo.max(self.lower_on_support(&x, &delta));
            }
            if rho_hi - rho_lo <= rel_tol * rho_hi {
                break;
            }
        }
        rho_lo = rho_lo.max(self.lower_on_support(&x, &delta));
        let inv = |r: f64| if r > 0.0 { 1.0 / r } else { f64::INFINITY };
        GainMargin {
            lower: inv(rho_hi),
            upper: inv(rho_lo.max(0.0)),
            iterations,
            isolated,
        }
    }
}

impl SignedDigraph {
    /// Whether the follower-to-follower links form no directed cycle (Kahn's
    /// algorithm, O(N + |E|)); also true without any link.
    fn follower_links_acyclic(&self) -> bool {
        let n = self.n_followers();
        // out-degree counts by reversing the in-lists: indeg here is the
        // number of in-neighbours still to be removed.
        let mut indeg: Vec<usize> = (0..n).map(|i| self.in_neighbours(i).len()).collect();
        let mut out: Vec<Vec<usize>> = vec![Vec::new(); n];
        for i in 0..n {
            for &(j, _) in self.in_neighbours(i) {
                out[j].push(i);
            }
        }
        let mut queue: Vec<usize> = (0..n).filter(|&i| indeg[i] == 0).collect();
        let mut removed = 0;
        while let Some(j) = queue.pop() {
            removed += 1;
            for &i in &out[j] {
                indeg[i] -= 1;
                if indeg[i] == 0 {
                    queue.push(i);
                }
            }
        }
        removed == n
    }

    /// Collatz–Wielandt lower bound of ρ(Δ⁻¹Ā) on the support of the iterate:
    /// with x̃ = x where x ≥ 10⁻⁹·max x and 0 elsewhere (x̃ ≥ 0, x̃ ≠ 0),
    /// B'x̃ ≥ μx̃ holds for μ = min over the support of (B'x̃)ᵢ/x̃ᵢ, hence
    /// ρ(B') ≥ μ. On a reducible graph the rows outside the dominant class
    /// decay, and the plain bound over all rows would stay at 0.
    fn lower_on_support(&self, x: &[f64], delta: &[f64]) -> f64 {
        let top = x.iter().copied().fold(0.0_f64, f64::max);
        let thr = 1e-9 * top;
        let keep = |v: f64| if v >= thr { v } else { 0.0 };
        let mut mu = f64::INFINITY;
        for i in 0..x.len() {
            let xi = keep(x[i]);
            if xi == 0.0 {
                continue;
            }
            let bx: f64 = self
                .in_neighbours(i)
                .iter()
                .map(|&(j, a)| a.abs() * keep(x[j]))
                .sum::<f64>()
                / delta[i];
            mu = mu.min(0.5 * (xi + bx) / xi);
        }
        if mu.is_finite() { 2.0 * mu - 1.0 } else { 0.0 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    /// Dense reference: the largest c on a fine grid with M(c) having all
    /// eigenvalues in the open right half-plane.
    fn min_real_eig(g: &SignedDigraph, c: f64) -> f64 {
        let n = g.n_followers();
        let abs_a = g.abs_adjacency();
        let mut m = DMatrix::zeros(n, n);
        for i in 0..n {
            let pins: f64 = g.pinning_of(i).iter().map(|&(_, p)| p.abs()).sum();
            m[(i, i)] = g.abs_in_degree(i) + pins;
            for j in 0..n {
                m[(i, j)] -= c * abs_a[(i, j)];
            }
        }
        m.complex_eigenvalues()
            .iter()
            .map(|z| z.re)
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn ring_with_one_pin_matches_dense_spectrum() {
        // Directed ring 1 → 2 → … → 5 → 1 with weights ±1 and one pin of gain 1:
        // Δ = diag(2, 1, 1, 1, 1), B = Δ⁻¹Ā is a weighted cycle with ρ(B) = (1/2)^{1/5}.
        let mut b = SignedDigraph::builder(5, 1);
        for i in 0..5 {
            let w = if i % 2 == 0 { 1.0 } else { -1.0 };
            b = b.edge(i, (i + 1) % 5, w);
        }
        let g = b.pin(0, 0, 1.0).build().unwrap();
        let m = g.gain_margin(1e-12, 100_000);
        let exact = 1.0 / 0.5_f64.powf(0.2);
        assert!(m.lower <= exact * (1.0 + 1e-9) && m.upper >= exact * (1.0 - 1e-9));
        assert!((m.upper - m.lower) <= 1e-9 * exact, "{m:?}");
        // The dense spectrum changes sign at c*.
        assert!(min_real_eig(&g, exact * 0.99) > 0.0);
        assert!(min_real_eig(&g, exact * 1.01) < 0.0);
        assert!(m.admits(exact * 0.99) && m.rejects(exact * 1.01));
    }

    use proptest::prelude::*;
    use proptest::test_runner::{FileFailurePersistence, RngSeed};

    proptest! {
        #![proptest_config(ProptestConfig {
            cases: 64,
            rng_seed: RngSeed::Fixed(0x6a1_0a26),
            failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
                "proptest-regressions/gain_margin.txt",
            ))),
            ..ProptestConfig::default()
        })]

        /// The bracket contains the dense spectral value 1/ρ(Δ⁻¹Ā) (nalgebra
        /// eigenvalues), with a tolerance scaled by n.
        #[test]
        fn bracket_contains_dense_margin(
            n in 2usize..12,
            edges in proptest::collection::vec((0usize..12, 0usize..12, -2.0f64..2.0), 1..40),
            pins in proptest::collection::vec((0usize..12, 0.1f64..2.0), 1..4),
        ) {
            let mut b = SignedDigraph::builder(n, 1);
            for &(f, t, w) in &edges {
                let (f, t) = (f % n, t % n);
                if f != t && w.abs() > 0.05 {
                    b = b.edge(f, t, w);
                }
            }
            for &(i, g) in &pins {
                b = b.pin(0, i % n, g);
            }
            let Ok(g) = b.build() else { return Ok(()) };
            let m = g.gain_margin(1e-10, 200_000);
            prop_assume!(m.isolated.is_empty());
            let abs_a = g.abs_adjacency();
            let mut bm = DMatrix::zeros(n, n);
            for i in 0..n {
                let pins: f64 = g.pinning_of(i).iter().map(|&(_, p)| p.abs()).sum();
                let d = g.abs_in_degree(i) + pins;
                for j in 0..n {
                    bm[(i, j)] = abs_a[(i, j)] / d;
                }
            }
            let rho = bm
                .complex_eigenvalues()
                .iter()
                .map(|z| z.norm())
                .fold(0.0_f64, f64::max);
            let tol = 1e-8 * n as f64;
            // Nilpotent B (acyclic links): the dense spectrum is only rounding
            // noise (≈ ε^{1/k}), the exact margin is ∞.
            let mut p = bm.clone();
            for _ in 1..n {
                p = &p * &bm;
            }
            if p.amax() == 0.0 {
                prop_assert!(m.lower.is_infinite() && m.upper.is_infinite(), "{m:?}");
            } else if rho > 1e-12 {
                let c = 1.0 / rho;
                prop_assert!(m.lower <= c * (1.0 + tol), "{m:?} vs {c}");
                prop_assert!(m.upper >= c * (1.0 - tol), "{m:?} vs {c}");
            } else {
                prop_assert!(m.upper.is_infinite() || m.upper > 1e6, "{m:?}");
            }
        }
    }

    #[test]
    fn isolated_follower_has_zero_margin() {
        let g = SignedDigraph::builder(3, 1)
            .edge(0, 1, 1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        let m = g.gain_margin(1e-9, 1000);
        assert_eq!(m.isolated, vec![2]);
        assert_eq!((m.lower, m.upper), (0.0, 0.0));
    }

    #[test]
    fn acyclic_links_mean_unbounded_margin_without_iterating() {
        // A chain 1 → 2 → … → 2000 pinned at its root: ρ(Δ⁻¹Ā) = 0.
        let n = 2000;
        let mut b = SignedDigraph::builder(n, 1).pin(0, 0, 1.0);
        for i in 0..n - 1 {
            b = b.edge(i, i + 1, if i % 3 == 0 { -1.0 } else { 1.0 });
        }
        let m = b.build().unwrap().gain_margin(1e-9, 100_000);
        assert!(m.lower.is_infinite() && m.upper.is_infinite(), "{m:?}");
        assert_eq!(m.iterations, 0);
    }

    #[test]
    fn only_pins_means_unbounded_margin() {
        let g = SignedDigraph::builder(2, 1)
            .pin(0, 0, 1.0)
            .pin(0, 1, -2.0)
            .build()
            .unwrap();
        let m = g.gain_margin(1e-9, 1000);
        assert!(m.lower.is_infinite() && m.upper.is_infinite());
    }
}
