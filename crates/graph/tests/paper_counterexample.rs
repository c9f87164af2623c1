//! The printed Lemmas 2 and 4 fail on the paper's own graph
//! (scenarios/paper.toml); the corrected statements hold. Kept so the
//! corrections in docs/lemmas.md stay justified.

use nalgebra::DMatrix;
use paboc_graph::{SignedDigraph, StructuralBalance};

/// The paper's graph from the edge table: followers 1..6 = indices 0..5,
/// leaders 7, 8, 9 = indices 0, 1, 2. Each row: (j, i, a_ij) for j → i.
fn paper_graph() -> SignedDigraph {
    let follower_edges = [
        (1, 2, 1.0),
        (2, 3, -1.0),
        (3, 4, 1.0),
        (2, 5, 1.0),
        (5, 6, -1.0),
        (6, 1, -1.0),
        (6, 4, 1.0),
    ];
    let pinning_edges = [
        (7, 1, 1.0),
        (7, 5, 1.0),
        (8, 3, -1.0),
        (9, 6, -1.0),
        (9, 2, 1.0),
    ];
    let mut b = SignedDigraph::builder(6, 3);
    for (j, i, a) in follower_edges {
        b = b.edge(j - 1, i - 1, a);
    }
    for (r, i, g) in pinning_edges {
        b = b.pin(r - 7, i - 1, g);
    }
    b.build().expect("the paper's graph is valid")
}

#[test]
fn bipartition_and_reachability() {
    let g = paper_graph();
    let StructuralBalance::Balanced(bip) = g.structural_balance() else {
        panic!("paper graph must be balanced")
    };
    assert_eq!(bip.positive_side(), vec![1, 2, 5]);
    assert_eq!(bip.negative_side(), vec![3, 4, 6]);
    assert_eq!(bip.gauge(&g.adjacency()), g.abs_adjacency());
    assert!(bip.pinning_agreement(&g).iter().all(|a| a.agrees));
    assert!(g.reachability().holds());
}

#[test]
fn printed_lemma_2_fails() {
    let g = paper_graph();
    let rep = g.m_matrix_report();

    // Φ⁷ (leader index 0) has positive off-diagonal entries: a_16 = −1 gives
    // Lˢ_16 = +1, so Φ⁷_16 = 1/3.
    let phi7 = g.phi(0);
    assert!((phi7[(0, 5)] - 1.0 / 3.0).abs() < 1e-15);
    let l7 = &rep.leaders[0];
    assert_eq!(l7.label, 7);
    assert!(!l7.phi.signed.z_pattern);
    assert!(l7.phi.signed.max_off_diagonal.unwrap().value > 0.0);
    // …and its inverse has negative entries although it is nonsingular.
    assert!(l7.phi.signed.nonsingular);
    assert!(l7.phi.signed.min_inverse_entry.unwrap().value < -1.0);

    // Φ⁸ is singular: followers 1, 2, 5, 6 have no path from leader 8.
    let l8 = &rep.leaders[1];
    assert!(!l8.phi.signed.nonsingular && !l8.phi.abs.nonsingular);
    assert_eq!(l8.unreachable_from_leader, vec![0, 1, 4, 5]);
    assert!(g.phi(1).determinant().abs() < 1e-15);

    // (ΣΦʳ)⁻¹ has negative entries.
    let inv = g.phi_sum().try_inverse().unwrap();
    assert!(inv.min() < -0.2, "min entry {}", inv.min());
    assert_eq!(rep.sum.signed.min_inverse_entry.unwrap().value, inv.min());
    assert!(!rep.printed_lemma_2_holds());
}

/// The exact values quoted in docs/lemmas.md (verified there in rational arithmetic).
#[test]
fn numbers_quoted_in_docs() {
    let g = paper_graph();
    let rep = g.m_matrix_report();
    let close = |a: f64, b: f64| (a - b).abs() < 1e-14;
    let e7 = rep.leaders[0].phi.signed.min_inverse_entry.unwrap();
    assert!((e7.row, e7.col) == (2, 1) && close(e7.value, -3.2));
    let e9 = rep.leaders[2].phi.signed.min_inverse_entry.unwrap();
    assert!((e9.row, e9.col) == (2, 0) && close(e9.value, -0.8));
    let inv = g.phi_sum().try_inverse().unwrap();
    let inv60 = [
        [32, 4, 0, 0, 8, -16],
        [16, 32, 0, 0, 4, -8],
        [-8, -16, 30, 0, -2, 4],
        [-6, -12, 15, 30, -9, 18],
        [8, 16, 0, 0, 32, -4],
        [-4, -8, 0, 0, -16, 32],
    ];
    for i in 0..6 {
        for j in 0..6 {
            assert!(
                close(inv[(i, j)], f64::from(inv60[i][j]) / 60.0),
                "({i}, {j})"
            );
        }
    }
    assert_eq!(inv.iter().filter(|&&v| v < -1e-14).count(), 12);
    let e = rep.sum.signed.min_inverse_entry.unwrap();
    assert!((e.row, e.col) == (2, 1) && close(e.value, -4.0 / 15.0));
    let ev = rep.sum.abs.eigenvalues.clone().unwrap();
    for (re, im) in [
        (1.0, 0.0),
        (2.0, 1.0),
        (2.0, -1.0),
        (3.0, 0.0),
        (2.0, 0.0),
        (2.0, 0.0),
    ] {
        assert!(
            ev.iter().any(|l| (l.0 - re).hypot(l.1 - im) < 1e-7),
            "{re} + {im}i in {ev:?}"
        );
    }

    let cw = g.containment_weights().unwrap();
    let w = [
        [2.0 / 3.0, 0.0, 1.0 / 3.0],
        [1.0 / 3.0, 0.0, 2.0 / 3.0],
        [-1.0 / 6.0, -0.5, -1.0 / 3.0],
    ];
    let w2 = [
        [-0.25, -0.25, -0.5],
        [2.0 / 3.0, 0.0, 1.0 / 3.0],
        [-1.0 / 3.0, 0.0, -2.0 / 3.0],
    ];
    for (i, row) in w.iter().chain(&w2).enumerate() {
        for r in 0..3 {
            assert!(close(cw.w()[(i, r)], row[r]), "W({i}, {r})");
        }
    }
    let negatives = cw
        .printed_positive()
        .iter()
        .chain(cw.printed_negative().iter())
        .filter(|&&v| v < -1e-14);
    assert_eq!(negatives.count(), 9);
    let sums = [
        7.0 / 15.0,
        11.0 / 15.0,
        2.0 / 15.0,
        0.1,
        13.0 / 15.0,
        1.0 / 15.0,
    ];
    for (s, t) in cw.printed_row_sums().iter().zip(sums) {
        assert!(close(*s, t), "printed row sum {s} vs {t}");
    }
    assert!(close(cw.condition_bound(), 6.0));
}

#[test]
fn corrected_lemma_2_holds() {
    let g = paper_graph();
    let rep = g.m_matrix_report();
    assert!(rep.balanced && rep.assumption_1);
    assert!(rep.holds(), "{:?}", rep.failures());
    assert!(rep.sum.abs.is_nonsingular_m_matrix() && rep.sum.abs.inverse_nonnegative());
    // Φ̄₈ is singular exactly as reachability says; Φ̄₇, Φ̄₉ are nonsingular M-matrices.
    for l in &rep.leaders {
        assert!(l.nonsingularity_agrees);
        assert_eq!(l.phi.gauge_similar, Some(true));
        assert_eq!(l.phi.spectra_agree(), Some(true));
        assert_eq!(l.phi.abs.is_nonsingular_m_matrix(), l.label != 8);
    }
}

#[test]
fn printed_lemma_4_fails_corrected_holds() {
    let g = paper_graph();
    let cw = g.containment_weights().unwrap();
    // The printed weights (ΣΦʳ)⁻¹M_r1 and (ΣΦʳ)⁻¹N_r1 have negative entries.
    assert!(cw.printed_positive().min() < -0.1);
    assert!(cw.printed_negative().min() < -0.1);
    assert!(!cw.printed_lemma_4_holds());
    // They recombine to W (G_r = M_r − N_r).
    assert!((cw.printed_positive() - cw.printed_negative() - cw.w()).amax() < 1e-14);

    // Corrected: W solves ΣΦʳ·W = [G_r·1] and equals Q(ΣΦ̄)⁻¹Q·G (balance).
    let n = 6;
    let gmat = DMatrix::from_fn(n, 3, |i, r| g.pinning_vector(r)[i]);
    assert!((g.phi_sum() * cw.w() - &gmat).amax() < 1e-14);
    let bip = g.structural_balance().bipartition().cloned().unwrap();
    let w_gauge = bip.gauge(&g.phi_abs_sum().try_inverse().unwrap()) * &gmat;
    assert!((&w_gauge - cw.w()).amax() < 1e-14);
    // Every leader's pinning agrees with the bipartition: equality Σ_r |W_ir| = 1.
    for &s in cw.row_abs_sums() {
        assert!((s - 1.0).abs() < 1e-14, "row sum {s}");
    }
    // Signs of W follow the bipartition: σ_i W_ir ≥ 0.
    for i in 0..n {
        for r in 0..3 {
            assert!(bip.sigma(i) * cw.w()[(i, r)] >= -1e-15);
        }
    }
    // Hull coefficients reproduce y* for the leaders' initial outputs (y = x here).
    let y = DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.2, -0.8, 0.6]);
    let ystar = cw.equilibrium(&y);
    for c in cw.coefficients() {
        assert!(c.a.iter().chain(&c.b).all(|&v| v >= 0.0));
        assert!((c.sum() - 1.0).abs() < 1e-14);
        assert!((c.combine(&y) - ystar.row(c.follower).transpose()).amax() < 1e-14);
    }
}

#[test]
fn sparse_equals_dense_on_paper_graph() {
    let g = paper_graph();
    assert_eq!(
        paboc_graph::sparse_to_dense(&g.phi_sum_sparse()),
        g.phi_sum()
    );
    assert_eq!(
        paboc_graph::sparse_to_dense(&g.laplacian_signed_sparse()),
        g.laplacian_signed()
    );
    for r in 0..3 {
        assert_eq!(paboc_graph::sparse_to_dense(&g.phi_sparse(r)), g.phi(r));
    }
}
