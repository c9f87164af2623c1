//! The sparse Lemma 2/4 paths agree with the dense ones, and witnesses read
//! "semicycle" where edge directions are ignored.

use nalgebra::DMatrix;
use paboc_graph::{SPARSE_LEMMA_MIN, SignedDigraph, StructuralBalance};

struct SplitMix64(u64);

impl SplitMix64 {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn below(&mut self, k: usize) -> usize {
        (self.next_u64() % k as u64) as usize
    }
    fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A structurally balanced random graph: a spanning in-tree from follower 0
/// plus `extra` random edges, signs from a random bipartition; leaders pin
/// random followers (follower 0 always pinned by leader 0).
fn balanced(n: usize, m: usize, extra: usize, seed: u64) -> SignedDigraph {
    let mut g = SplitMix64(seed);
    let side: Vec<f64> = (0..n)
        .map(|_| if g.unit() < 0.5 { 1.0 } else { -1.0 })
        .collect();
    let mut b = SignedDigraph::builder(n, m);
    let mut seen = std::collections::HashSet::new();
    for i in 1..n {
        let j = g.below(i);
        seen.insert((j, i));
        b = b.edge(j, i, side[i] * side[j] * (0.5 + g.unit()));
    }
    for _ in 0..extra {
        let (j, i) = (g.below(n), g.below(n));
        if i != j && seen.insert((j, i)) {
            b = b.edge(j, i, side[i] * side[j] * (0.5 + g.unit()));
        }
    }
    b = b.pin(0, 0, side[0]);
    let mut pins = std::collections::HashSet::from([(0, 0)]);
    for r in 0..m {
        for _ in 0..3 {
            let i = g.below(n);
            if pins.insert((r, i)) {
                let sign = if r % 2 == 0 { 1.0 } else { -1.0 };
                b = b.pin(r, i, side[i] * (0.5 + g.unit()) * sign);
            }
        }
    }
    b.build().unwrap()
}

#[test]
fn sparse_containment_weights_match_a_dense_solve() {
    let n = SPARSE_LEMMA_MIN + 200;
    let g = balanced(n, 3, 2 * n, 5);
    let cw = g.containment_weights().unwrap();
    // Independent dense reference: W = (ΣΦʳ)⁻¹ [G_r·1].
    let a = g.phi_sum();
    let mut rhs = DMatrix::zeros(n, 3);
    for r in 0..3 {
        for (i, v) in g.pinning_vector(r).into_iter().enumerate() {
            rhs[(i, r)] = v;
        }
    }
    let w = a.lu().solve(&rhs).unwrap();
    let diff = (cw.w() - &w).amax() / w.amax();
    assert!(diff <= 1e-10, "sparse vs dense W: {diff:e}");
    assert!(cw.residual() <= cw.residual_tolerance());
    assert!(
        cw.bound_holds(),
        "max row sum {:?}",
        cw.row_abs_sums().iter().copied().fold(0.0, f64::max)
    );
}

#[test]
fn certificate_agrees_with_the_dense_report() {
    for seed in 0..4 {
        let g = balanced(60, 2, 80, seed);
        let dense = g.m_matrix_report();
        let cert = g.m_matrix_certificate();
        assert_eq!(
            dense.holds(),
            cert.holds(),
            "seed {seed}: {:?}",
            cert.failures()
        );
        assert!(cert.holds());
        assert_eq!(cert.twin_ok, Some(true));
    }
    // An unreachable follower: follower 3 has no in-edge from anyone.
    let mut b = SignedDigraph::builder(3, 1);
    b = b.edge(0, 1, 1.0).pin(0, 0, 1.0);
    let g = b.build().unwrap();
    let cert = g.m_matrix_certificate();
    assert!(!cert.holds(), "follower 3 is unreachable");
    assert!(!g.m_matrix_report().holds());
    assert_eq!(cert.leaders[0].unreachable_from_leader, vec![2]);
    for f in cert.failures() {
        assert!(!f.contains("Some("), "{f}");
    }
}

#[test]
fn odd_undirected_cycle_is_a_semicycle() {
    // 1 → 2 (+), 2 → 3 (+), 1 → 3 (−): no directed cycle, but the
    // underlying undirected triangle has a negative sign product.
    let g = SignedDigraph::builder(3, 1)
        .edge(0, 1, 1.0)
        .edge(1, 2, 1.0)
        .edge(0, 2, -1.0)
        .pin(0, 0, 1.0)
        .build()
        .unwrap();
    match g.structural_balance() {
        StructuralBalance::Unbalanced(w) => {
            let text = w.to_string();
            assert!(
                text.starts_with("semicycle (edge directions ignored)"),
                "{text}"
            );
            assert_eq!(w.sign_product(), -1.0);
        }
        StructuralBalance::Balanced(_) => panic!("the triangle is unbalanced"),
    }
}
