//! Signed digraphs for bipartite output containment: the graph theory of the
//! paper's Section II (Definition 1, Lemmas 1, 2 and 4, Assumption 1).
//!
//! Followers 1..N exchange data over a signed digraph with weights a_ij ≠ 0
//! (follower j → follower i); leaders N+1..N+M pin followers with signed
//! gains g_ir ≠ 0. The API is 0-based; messages use the paper's labels.
//!
//! # Governing equations
//!
//! ```text
//! A = [a_ij],  Ā = [|a_ij|],  D̄ = diag(Σ_j |a_ij|),
//! L̄ = D̄ − Ā,  Lˢ = D̄ − A,  G_r = diag(g_ir),  Ḡ_r = diag(|g_ir|),
//! Φʳ = Lˢ/M + Ḡ_r,   Φ̄_r = L̄/M + Ḡ_r,
//! ΣΦʳ = Lˢ + Σ_r Ḡ_r,   ΣΦ̄ = L̄ + Σ_r Ḡ_r,
//! W = (ΣΦʳ)⁻¹ [G_1·1, …, G_M·1],   y*_i = Σ_r W_ir y_r.
//! ```
//!
//! * **Definition 1 / Lemma 1** (structural balance, [`balance`]): the
//!   followers split into V₁ ∪ V₂ with a_ij ≥ 0 inside and ≤ 0 across sides,
//!   iff Ā = QAQ for Q = diag(σ), σ_i = ±1, iff every cycle of the underlying
//!   undirected graph has a positive sign product. Decided in O(N + |E|);
//!   otherwise a negative semicycle (edge directions ignored) is returned as the witness.
//!   References: Harary (1953), Michigan Math. J. 2; Altafini (2013), IEEE TAC 58.
//! * **Assumption 1** (reachability, [`reachability`]): every follower has a
//!   directed path from some leader; O(N + |E|) graph search.
//!   References: breadth-first search (Cormen et al., §22.2).
//! * **Lemma 2, corrected** ([`lemma2`]): the printed claim that every signed
//!   Φʳ is a nonsingular M-matrix with Φʳ⁻¹ ≥ 0 is false on signed graphs.
//!   True: Φ̄_r = QΦʳQ under balance (same spectra); ΣΦ̄ is a nonsingular
//!   M-matrix with (ΣΦ̄)⁻¹ ≥ 0 under Assumption 1; Φ̄_r alone is nonsingular
//!   iff every follower is reachable from leader r.
//!   References: Berman & Plemmons, *Nonnegative Matrices in the Mathematical
//!   Sciences* (SIAM 1994), Ch. 6.
//! * **Lemma 4, corrected** ([`lemma4`]): the printed weights (ΣΦʳ)⁻¹M_r1,
//!   (ΣΦʳ)⁻¹N_r1 can be negative; true is Σ_r |W_ir| ≤ 1 (equality when
//!   the leaders' pinning signs agree with the bipartition), so y*_i lies in
//!   the convex hull of {±y_r}, with explicit non-negative coefficients.
//!   References: Ostrowski (1937), Comment. Math. Helv. 10 (|A⁻¹| ≤ ⟨A⟩⁻¹).
//! * **Gain margin** ([`gain_margin`], not in the paper): D̄ + ΣḠ_r − c·Ā is a
//!   nonsingular M-matrix iff c < c* = 1/ρ((D̄ + ΣḠ)⁻¹Ā); a multiplicative
//!   mask on follower links must keep its factor below c* (docs/masks.md).
//!   References: Varga, *Matrix Iterative Analysis*, Thm. 3.18.
//!
//! References (the paper): Wang, Rajabinezhad, Zhang, Zuo, "Cyber-physical
//! Defense for Heterogeneous Multi-agent Systems Against Exponentially
//! Unbounded Attacks on Signed Digraphs", IEEE TNSE 2025 (arXiv:2501.00990),
//! Section II (Definition 1, Lemmas 1, 2, 4, Assumption 1) and eq. (18).
//!
//! Matrices come dense ([`nalgebra::DMatrix`], e.g. [`SignedDigraph::phi_sum`])
//! and sparse ([`faer::sparse::SparseColMat`], e.g.
//! [`SignedDigraph::phi_sum_sparse`], assembled in O(N + |E|)). The statements
//! and the counterexamples on the paper's graph are in `docs/lemmas.md`.
//!
//! # Example: the paper's graph
//!
//! ```
//! use paboc_graph::{SignedDigraph, StructuralBalance};
//!
//! // Followers 1..6 are indices 0..5; leaders 7, 8, 9 are indices 0, 1, 2.
//! let g = SignedDigraph::builder(6, 3)
//!     .edge(0, 1, 1.0)   // 1 → 2, a_21 = +1
//!     .edge(1, 2, -1.0)  // 2 → 3
//!     .edge(2, 3, 1.0)   // 3 → 4
//!     .edge(1, 4, 1.0)   // 2 → 5
//!     .edge(4, 5, -1.0)  // 5 → 6
//!     .edge(5, 0, -1.0)  // 6 → 1
//!     .edge(5, 3, 1.0)   // 6 → 4
//!     .pin(0, 0, 1.0)    // 7 → 1
//!     .pin(0, 4, 1.0)    // 7 → 5
//!     .pin(1, 2, -1.0)   // 8 → 3
//!     .pin(2, 5, -1.0)   // 9 → 6
//!     .pin(2, 1, 1.0)    // 9 → 2
//!     .build()?;
//!
//! let StructuralBalance::Balanced(bip) = g.structural_balance() else { panic!("unbalanced") };
//! assert_eq!(bip.positive_side(), vec![1, 2, 5]);
//! assert_eq!(bip.negative_side(), vec![3, 4, 6]);
//! println!("bipartition {bip}");
//!
//! assert!(g.reachability().holds());
//! let report = g.m_matrix_report();
//! assert!(report.holds());                  // the corrected Lemma 2
//! assert!(!report.printed_lemma_2_holds()); // the printed one fails here
//!
//! let cw = g.containment_weights()?;
//! println!("W = {}", cw.w());
//! assert!(cw.bound_holds());                // Σ_r |W_ir| ≤ 1
//! for c in cw.coefficients() {
//!     assert!(c.a.iter().chain(&c.b).all(|&v| v >= 0.0));
//!     assert!((c.sum() - 1.0).abs() < 1e-12);
//! }
//! # Ok::<(), paboc_graph::GraphError>(())
//! ```

pub mod balance;
mod digraph;
pub mod gain_margin;
pub mod lemma2;
pub mod lemma4;
mod lists;
pub mod matrices;
pub mod reachability;
pub mod sparse;

pub use balance::{Bipartition, ImbalanceWitness, PinningAgreement, StructuralBalance};
pub use digraph::{FollowerEdge, PinningEdge, SignedDigraph, SignedDigraphBuilder};
pub use gain_margin::GainMargin;
pub use lemma2::{Entry, LeaderMMatrix, MMatrixReport, MatrixCheck, PhiPair};
pub use lemma4::{ContainmentWeights, HullCoefficients};
pub use matrices::sparse_to_dense;
pub use reachability::Reachability;
pub use sparse::{LeaderCertificate, MMatrixCertificate, PositivityCertificate, SPARSE_LEMMA_MIN};

/// Formats 0-based follower indices as the paper's 1-based label set, e.g. `{1, 4}`.
fn label_set(followers: &[usize]) -> String {
    let labels: Vec<usize> = followers.iter().map(|i| i + 1).collect();
    balance::fmt_set(&labels)
}

/// Errors of graph construction and analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GraphError {
    /// A graph needs at least one follower and one leader.
    #[error(
        "a graph needs at least one follower and one leader (got N = {n_followers}, M = {n_leaders})"
    )]
    Empty {
        /// N given.
        n_followers: usize,
        /// M given.
        n_leaders: usize,
    },
    /// An edge from a follower to itself.
    #[error("self-loop on follower {}", follower + 1)]
    SelfLoop {
        /// The follower (0-based).
        follower: usize,
    },
    /// The same edge given twice.
    #[error("duplicate edge {edge}")]
    DuplicateEdge {
        /// The edge, with the paper's 1-based labels.
        edge: String,
    },
    /// A follower index ≥ N.
    #[error("follower index {index} out of range (N = {n_followers}, indices are 0-based)")]
    FollowerOutOfRange {
        /// The index given (0-based).
        index: usize,
        /// N.
        n_followers: usize,
    },
    /// A leader index ≥ M.
    #[error("leader index {index} out of range (M = {n_leaders}, indices are 0-based)")]
    LeaderOutOfRange {
        /// The index given (0-based).
        index: usize,
        /// M.
        n_leaders: usize,
    },
    /// A zero, NaN or infinite weight or gain.
    #[error("edge {edge} has invalid weight {value} (must be finite and non-zero)")]
    InvalidWeight {
        /// The edge, with the paper's 1-based labels.
        edge: String,
        /// The rejected value.
        value: f64,
    },
    /// Assumption 1 fails: some followers have no directed path from any
    /// leader, so ΣΦʳ and ΣΦ̄ are singular.
    #[error(
        "Assumption 1 fails: followers {} have no directed path from any leader (ΣΦʳ is singular)",
        label_set(followers)
    )]
    Unreachable {
        /// The unreachable followers (0-based, increasing).
        followers: Vec<usize>,
    },
    /// A dense solve failed or its backward error exceeds the tolerance.
    #[error(
        "{what}: normwise backward error {residual:e} exceeds tolerance {tolerance:e} (ill-conditioned)"
    )]
    IllConditioned {
        /// What was being solved.
        what: String,
        /// The backward error reached (∞ when the factorisation broke down).
        residual: f64,
        /// The tolerance.
        tolerance: f64,
    },
}
