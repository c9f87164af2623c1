//! Structural balance of the follower subgraph (the paper's Definition 1 and
//! Lemma 1).
//!
//! The follower subgraph is structurally balanced when the followers split
//! into two sides with a_ij ≥ 0 inside a side and a_ij ≤ 0 across sides;
//! equivalently (Harary 1953) every cycle of the underlying undirected graph
//! has a positive sign product; equivalently (Lemma 1) there is a signature
//! matrix Q = diag(σ), σ_i ∈ {+1, −1}, with Ā = QAQ.
//!
//! The test is one breadth-first search over the underlying undirected
//! multigraph propagating σ_j = sgn(a) σ_i along every edge, O(N + |E|). A
//! conflicting edge closes a semicycle (a cycle of the undirected graph, edge
//! directions ignored) of negative sign product with the two BFS-tree paths
//! to their lowest common ancestor: that semicycle is the witness.
//! Pinning signs play no part in Definition 1; whether each leader's pins
//! agree with the bipartition (the equality case of the corrected Lemma 4) is
//! reported separately by [`Bipartition::pinning_agreement`].
//!
//! References: F. Harary, "On the notion of balance of a signed graph",
//! Michigan Math. J. 2 (1953); C. Altafini, "Consensus problems on networks
//! with antagonistic interactions", IEEE TAC 58 (2013) (the gauge Q).

use crate::{FollowerEdge, PinningEdge, SignedDigraph};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use std::collections::VecDeque;
use std::fmt;

/// The outcome of the structural-balance test.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub enum StructuralBalance {
    /// Definition 1 holds: the bipartition and its signature.
    Balanced(Bipartition),
    /// Definition 1 fails: a semicycle (directions ignored) with negative sign product.
    Unbalanced(ImbalanceWitness),
}

impl StructuralBalance {
    /// Whether the follower subgraph is structurally balanced.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn is_balanced(&self) -> bool {
        matches!(self, Self::Balanced(_))
    }

    /// The bipartition, if balanced.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn bipartition(&self) -> Option<&Bipartition> {
        match self {
            Self::Balanced(b) => Some(b),
            Self::Unbalanced(_) => None,
        }
    }

    /// The witness cycle, if unbalanced.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn witness(&self) -> Option<&ImbalanceWitness> {
        match self {
            Self::Balanced(_) => None,
            Self::Unbalanced(w) => Some(w),
        }
    }
}

impl fmt::Display for StructuralBalance {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Balanced(b) => write!(f, "structurally balanced: {b}"),
            Self::Unbalanced(w) => write!(f, "not structurally balanced: {w}"),
        }
    }
}

/// A bipartition V₁ ∪ V₂ of the followers with signature σ (σ_i = +1 on V₁,
/// −1 on V₂) such that Ā = QAQ, Q = diag(σ).
///
/// Normalisation: in every connected component of the underlying undirected
/// follower graph the lowest-index follower has σ = +1 (so follower 1 is
/// always on the positive side). Components can be flipped independently
/// without breaking Ā = QAQ; [`Bipartition::n_components`] says how many there are.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bipartition {
    signs: Vec<f64>,
    component: Vec<usize>,
    n_components: usize,
}

impl Bipartition {
    /// σ_i ∈ {+1.0, −1.0} for each follower (0-based index).
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn signs(&self) -> &[f64] {
        &self.signs
    }

    /// σ_i of follower `i` (0-based).
    /// See the example on [`SignedDigraph::structural_balance`].
    ///
    /// # Panics
    /// If `i >= N`.
    #[must_use]
    pub fn sigma(&self, i: usize) -> f64 {
        self.signs[i]
    }

    /// The signature matrix Q = diag(σ).
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn signature(&self) -> DMatrix<f64> {
        DMatrix::from_diagonal(&DVector::from_column_slice(&self.signs))
    }

    /// QXQ computed by sign flips (exact in floating point): entry (i, j)
    /// becomes σ_i σ_j X_ij.
    /// See the example on [`SignedDigraph::structural_balance`].
    ///
    /// # Panics
    /// If `x` is not N × N.
    #[must_use]
    pub fn gauge(&self, x: &DMatrix<f64>) -> DMatrix<f64> {
        let n = self.signs.len();
        assert_eq!(x.shape(), (n, n), "gauge needs an N x N matrix");
        DMatrix::from_fn(n, n, |i, j| self.signs[i] * self.signs[j] * x[(i, j)])
    }

    /// 0-based indices of the positive side V₁ (σ = +1), increasing.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn positive_indices(&self) -> Vec<usize> {
        (0..self.signs.len())
            .filter(|&i| self.signs[i] > 0.0)
            .collect()
    }

    /// 0-based indices of the negative side V₂ (σ = −1), increasing.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn negative_indices(&self) -> Vec<usize> {
        (0..self.signs.len())
            .filter(|&i| self.signs[i] < 0.0)
            .collect()
    }

    /// The paper's 1-based labels of the positive side (contains follower 1).
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn positive_side(&self) -> Vec<usize> {
        self.positive_indices().into_iter().map(|i| i + 1).collect()
    }

    /// The paper's 1-based labels of the negative side.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn negative_side(&self) -> Vec<usize> {
        self.negative_indices().into_iter().map(|i| i + 1).collect()
    }

    /// Connected component (of the underlying undirected follower graph) of
    /// follower `i`, numbered 0.. in order of their lowest-index follower.
    /// See the example on [`SignedDigraph::structural_balance`].
    ///
    /// # Panics
    /// If `i >= N`.
    #[must_use]
    pub fn component(&self, i: usize) -> usize {
        self.component[i]
    }

    /// Number of connected components of the underlying undirected follower graph.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn n_components(&self) -> usize {
        self.n_components
    }

    /// For each leader, whether its pinning signs agree with the bipartition:
    /// within each component, σ_i·sgn(g_ir) is the same for all followers i
    /// that leader r pins (flip-invariant). This is the equality case
    /// Σ_r |W_ir| = 1 of the corrected Lemma 4; it is a report, not a failure.
    /// See the example on [`SignedDigraph::structural_balance`].
    ///
    /// # Panics
    /// If `graph` is not the graph this bipartition was computed from (N differs).
    #[must_use]
    pub fn pinning_agreement(&self, graph: &SignedDigraph) -> Vec<PinningAgreement> {
        assert_eq!(
            graph.n_followers(),
            self.signs.len(),
            "bipartition of another graph"
        );
        let m = graph.n_leaders();
        // first[r * n_components + c]: the first pin of leader r into component c.
        let mut first: Vec<Option<PinningEdge>> = vec![None; m * self.n_components];
        let mut out: Vec<PinningAgreement> = (0..m)
            .map(|r| PinningAgreement {
                leader: r,
                agrees: true,
                conflict: None,
            })
            .collect();
        for i in 0..graph.n_followers() {
            for &(r, g) in graph.pinning_of(i) {
                let pin = PinningEdge {
                    leader: r,
                    follower: i,
                    gain: g,
                };
                let slot = &mut first[r * self.n_components + self.component[i]];
                match slot {
                    None => *slot = Some(pin),
                    Some(p) => {
                        let s_prev = self.signs[p.follower] * p.gain.signum();
                        let s_here = self.signs[i] * g.signum();
                        if s_prev != s_here && out[r].agrees {
                            out[r].agrees = false;
                            out[r].conflict = Some((*p, pin));
                        }
                    }
                }
            }
        }
        out
    }
}

impl fmt::Display for Bipartition {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} / {}",
            fmt_set(&self.positive_side()),
            fmt_set(&self.negative_side())
        )
    }
}

pub(crate) fn fmt_set(labels: &[usize]) -> String {
    let inner: Vec<String> = labels.iter().map(ToString::to_string).collect();
    format!("{{{}}}", inner.join(", "))
}

/// Whether one leader's pinning signs agree with the bipartition.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PinningAgreement {
    /// Leader r (0-based; the paper's label is N + r + 1).
    pub leader: usize,
    /// σ_i·sgn(g_ir) is constant over the followers r pins, per component.
    pub agrees: bool,
    /// Two pins of this leader into the same component with opposite σ_i·sgn(g_ir).
    pub conflict: Option<(PinningEdge, PinningEdge)>,
}

/// A semicycle (a cycle of the underlying undirected follower graph: edge
/// directions ignored) whose sign product is negative: the proof that
/// Definition 1 fails.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ImbalanceWitness {
    /// The cycle's vertices v₀, v₁, …, v_{k−1} (0-based, distinct); the cycle
    /// returns to v₀.
    pub vertices: Vec<usize>,
    /// The edges in cycle order: `edges[t]` joins `vertices[t]` and
    /// `vertices[(t + 1) % k]` (in either direction).
    pub edges: Vec<FollowerEdge>,
}

impl ImbalanceWitness {
    /// Π sgn(a) over the cycle's edges (−1 for a genuine witness).
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn sign_product(&self) -> f64 {
        self.edges.iter().map(|e| e.weight.signum()).product()
    }

    /// The paper's 1-based labels of the cycle's vertices.
    /// See the example on [`SignedDigraph::structural_balance`].
    #[must_use]
    pub fn labels(&self) -> Vec<usize> {
        self.vertices.iter().map(|v| v + 1).collect()
    }
}

impl fmt::Display for ImbalanceWitness {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "semicycle (edge directions ignored) with negative sign product through edges "
        )?;
        for (t, e) in self.edges.iter().enumerate() {
            if t > 0 {
                write!(f, ", ")?;
            }
            write!(f, "{} -> {} ({:+})", e.from + 1, e.to + 1, e.weight)?;
        }
        Ok(())
    }
}

impl SignedDigraph {
    /// Tests Definition 1 on the follower subgraph in O(N + |E|).
    ///
    /// Two opposite edges i → j, j → i of opposite signs are a negative
    /// 2-cycle. Pinning edges are ignored (see [`Bipartition::pinning_agreement`]).
    ///
    /// # Example
    /// ```
    /// use paboc_graph::{SignedDigraph, StructuralBalance};
    ///
    /// // Chain 1 → 2 → 3 (a_21 = +1, a_32 = −2) and an isolated follower 4.
    /// let g = SignedDigraph::builder(4, 2)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, -2.0)
    ///     .pin(0, 0, 1.0)
    ///     .pin(0, 2, -1.0) // σ₃·sgn(g) = (−1)(−1) = +1 = σ₁·sgn(g): agrees
    ///     .pin(1, 0, 1.0)
    ///     .pin(1, 1, -1.0) // σ₂·sgn(g) = −1 ≠ +1: conflicts
    ///     .pin(1, 3, 1.0)
    ///     .build()?;
    /// let sb = g.structural_balance();
    /// assert!(sb.is_balanced() && sb.witness().is_none());
    /// let bip = sb.bipartition().unwrap();
    /// assert_eq!(bip.signs(), &[1.0, 1.0, -1.0, 1.0]);
    /// assert_eq!(bip.sigma(2), -1.0);
    /// assert_eq!(bip.positive_indices(), vec![0, 1, 3]);
    /// assert_eq!(bip.negative_indices(), vec![2]);
    /// assert_eq!(bip.positive_side(), vec![1, 2, 4]); // 1-based labels
    /// assert_eq!(bip.negative_side(), vec![3]);
    /// assert_eq!((bip.n_components(), bip.component(2), bip.component(3)), (2, 0, 1));
    /// // Lemma 1: Ā = QAQ, both by sign flips and by the product with Q = diag(σ).
    /// assert_eq!(bip.gauge(&g.adjacency()), g.abs_adjacency());
    /// let q = bip.signature();
    /// assert_eq!(&q * g.adjacency() * &q, g.abs_adjacency());
    /// let agree = bip.pinning_agreement(&g);
    /// assert!(agree[0].agrees && agree[0].conflict.is_none());
    /// assert!(!agree[1].agrees && agree[1].conflict.is_some());
    ///
    /// // A triangle with one negative edge has sign product −1: unbalanced.
    /// let t = SignedDigraph::builder(3, 1)
    ///     .edge(0, 1, 1.0)
    ///     .edge(1, 2, 1.0)
    ///     .edge(2, 0, -1.0)
    ///     .pin(0, 0, 1.0)
    ///     .build()?;
    /// let StructuralBalance::Unbalanced(w) = t.structural_balance() else { panic!() };
    /// assert_eq!(w.sign_product(), -1.0);
    /// let mut labels = w.labels();
    /// labels.sort_unstable();
    /// assert_eq!(labels, vec![1, 2, 3]);
    /// assert!(t.structural_balance().bipartition().is_none());
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn structural_balance(&self) -> StructuralBalance {
        let n = self.n_followers();
        let edges = self.follower_edges();
        let und = self.undirected_lists();
        let mut sign = vec![0.0f64; n];
        let mut component = vec![usize::MAX; n];
        // BFS tree: the edge index to the parent, and depth.
        let mut parent_edge = vec![usize::MAX; n];
        let mut parent = vec![usize::MAX; n];
        let mut depth = vec![0usize; n];
        let mut queue = VecDeque::new();
        let mut n_components = 0;
        for root in 0..n {
            if component[root] != usize::MAX {
                continue;
            }
            sign[root] = 1.0;
            component[root] = n_components;
            queue.push_back(root);
            while let Some(u) = queue.pop_front() {
                for inc in und.of(u) {
                    let v = inc.other;
                    let s = edges[inc.edge].weight.signum();
                    if component[v] == usize::MAX {
                        component[v] = n_components;
                        sign[v] = s * sign[u];
                        parent[v] = u;
                        parent_edge[v] = inc.edge;
                        depth[v] = depth[u] + 1;
                        queue.push_back(v);
                    } else if sign[v] != s * sign[u] {
                        return StructuralBalance::Unbalanced(witness(
                            edges,
                            &parent,
                            &parent_edge,
                            &depth,
                            u,
                            v,
                            inc.edge,
                        ));
                    }
                }
            }
            n_components += 1;
        }
        StructuralBalance::Balanced(Bipartition {
            signs: sign,
            component,
            n_components,
        })
    }
}

/// The cycle u → … → lca → … → v → u closed by the conflicting edge `closing`.
fn witness(
    edges: &[FollowerEdge],
    parent: &[usize],
    parent_edge: &[usize],
    depth: &[usize],
    u: usize,
    v: usize,
    closing: usize,
) -> ImbalanceWitness {
    // Climb from both ends to the lowest common ancestor.
    let (mut a, mut b) = (u, v);
    let mut up_from_u = Vec::new(); // (vertex, edge to its parent)
    let mut up_from_v = Vec::new();
    while depth[a] > depth[b] {
        up_from_u.push((a, parent_edge[a]));
        a = parent[a];
    }
    while depth[b] > depth[a] {
        up_from_v.push((b, parent_edge[b]));
        b = parent[b];
    }
    while a != b {
        up_from_u.push((a, parent_edge[a]));
        a = parent[a];
        up_from_v.push((b, parent_edge[b]));
        b = parent[b];
    }
    let lca = a;
    let mut vertices = Vec::new();
    let mut cyc = Vec::new();
    for &(x, e) in &up_from_u {
        vertices.push(x);
        cyc.push(edges[e]);
    }
    vertices.push(lca);
    for &(x, e) in up_from_v.iter().rev() {
        cyc.push(edges[e]);
        vertices.push(x);
    }
    // If u == lca or v == lca the pushes above already handled it; a
    // 2-cycle (u and v joined by a tree edge and the closing edge) gives
    // vertices [u, v] or [v, u] — both distinct.
    cyc.push(edges[closing]);
    ImbalanceWitness {
        vertices,
        edges: cyc,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_witness(g: &SignedDigraph, w: &ImbalanceWitness) {
        let k = w.vertices.len();
        assert_eq!(w.edges.len(), k);
        assert!(k >= 2);
        let mut seen = w.vertices.clone();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), k, "vertices distinct");
        for t in 0..k {
            let (x, y) = (w.vertices[t], w.vertices[(t + 1) % k]);
            let e = w.edges[t];
            assert!(
                (e.from == x && e.to == y) || (e.from == y && e.to == x),
                "edge {t} joins {x},{y}"
            );
            assert!(g.follower_edges().contains(&e));
        }
        assert_eq!(w.sign_product(), -1.0);
    }

    #[test]
    fn triangle_balanced_and_unbalanced() {
        // 1 → 2 (−), 2 → 3 (+), 3 → 1 (−): product +, balanced {1}/{2,3}.
        let g = SignedDigraph::builder(3, 1)
            .edge(0, 1, -1.0)
            .edge(1, 2, 2.0)
            .edge(2, 0, -0.5)
            .build()
            .unwrap();
        let b = g.structural_balance();
        let bp = b.bipartition().unwrap();
        assert_eq!(bp.positive_side(), vec![1]);
        assert_eq!(bp.negative_side(), vec![2, 3]);
        assert_eq!(bp.gauge(&g.adjacency()), g.abs_adjacency());
        assert_eq!(bp.to_string(), "{1} / {2, 3}");
        // Flip 2 → 3: product −.
        let g = SignedDigraph::builder(3, 1)
            .edge(0, 1, -1.0)
            .edge(1, 2, -2.0)
            .edge(2, 0, -0.5)
            .build()
            .unwrap();
        let w = g.structural_balance().witness().cloned().unwrap();
        assert_eq!(w.vertices.len(), 3);
        check_witness(&g, &w);
    }

    #[test]
    fn opposite_signed_two_cycle_is_a_witness() {
        let g = SignedDigraph::builder(2, 1)
            .edge(0, 1, 1.0)
            .edge(1, 0, -1.0)
            .build()
            .unwrap();
        let w = g.structural_balance().witness().cloned().unwrap();
        assert_eq!(w.vertices, vec![0, 1]);
        check_witness(&g, &w);
        // Same signs: balanced, together.
        let g = SignedDigraph::builder(2, 1)
            .edge(0, 1, -1.0)
            .edge(1, 0, -3.0)
            .build()
            .unwrap();
        assert_eq!(
            g.structural_balance()
                .bipartition()
                .unwrap()
                .negative_side(),
            vec![2]
        );
    }

    #[test]
    fn components_normalised_and_pinning_agreement() {
        // {1,2} joined by −; {3,4} joined by −; two components.
        let g = SignedDigraph::builder(4, 2)
            .edge(1, 0, -1.0)
            .edge(3, 2, -1.0)
            .pin(0, 0, 1.0)
            .pin(0, 1, -1.0) // σ·sgn: (+1)(+1), (−1)(−1): agree
            .pin(0, 3, 1.0) // other component: free to differ
            .pin(1, 0, 1.0)
            .pin(1, 1, 1.0) // (+1)(+1), (−1)(+1): conflict
            .build()
            .unwrap();
        let bp = g.structural_balance().bipartition().cloned().unwrap();
        assert_eq!(bp.signs(), &[1.0, -1.0, 1.0, -1.0]);
        assert_eq!(bp.n_components(), 2);
        assert_eq!(bp.component(3), 1);
        let ag = bp.pinning_agreement(&g);
        assert!(ag[0].agrees);
        assert!(!ag[1].agrees);
        let (p, q) = ag[1].conflict.unwrap();
        assert_eq!((p.follower, q.follower), (0, 1));
    }

    #[test]
    fn long_witness_through_lca() {
        // Square 1-2-3-4-1 with one negative edge; BFS from 1 meets at 3.
        let g = SignedDigraph::builder(5, 1)
            .edge(0, 1, 1.0)
            .edge(1, 2, 1.0)
            .edge(3, 2, -1.0)
            .edge(0, 3, 1.0)
            .edge(4, 0, 1.0)
            .build()
            .unwrap();
        let w = g.structural_balance().witness().cloned().unwrap();
        assert_eq!(w.vertices.len(), 4);
        check_witness(&g, &w);
    }
}
