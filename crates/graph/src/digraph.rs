//! The signed digraph 𝒢 of N followers and M leaders (the paper's Section II-A).

use crate::GraphError;
use serde::{Deserialize, Serialize};

/// A directed signed edge between followers: follower `from` (j) sends to
/// follower `to` (i) with weight a_ij = `weight` ≠ 0.
///
/// Indices are 0-based; the paper numbers followers 1..N.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FollowerEdge {
    /// Sending follower j (0-based).
    pub from: usize,
    /// Receiving follower i (0-based).
    pub to: usize,
    /// Signed weight a_ij (positive: cooperative, negative: antagonistic).
    pub weight: f64,
}

/// A signed pinning edge: leader `leader` (r) sends to follower `follower` (i)
/// with pinning gain g_ir = `gain` ≠ 0.
///
/// Indices are 0-based; the paper numbers leaders N+1..N+M.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PinningEdge {
    /// Leader r (0-based among the M leaders).
    pub leader: usize,
    /// Pinned follower i (0-based).
    pub follower: usize,
    /// Signed pinning gain g_ir.
    pub gain: f64,
}

/// A validated signed digraph of `N` followers and `M` leaders.
///
/// Built with [`SignedDigraph::builder`]; once built, every weight is finite
/// and non-zero, there are no self-loops and no duplicate edges, and all
/// indices are in range. Neighbour lists are stored in compressed (CSR) form,
/// sorted by sender index, so iteration order is deterministic.
#[derive(Debug, Clone, PartialEq)]
pub struct SignedDigraph {
    n_followers: usize,
    n_leaders: usize,
    follower_edges: Vec<FollowerEdge>,
    pinning_edges: Vec<PinningEdge>,
    /// CSR offsets into `in_list`, length N + 1.
    in_offsets: Vec<usize>,
    /// (j, a_ij) for each receiving follower i, sorted by j.
    in_list: Vec<(usize, f64)>,
    /// CSR offsets into `pin_list`, length N + 1.
    pin_offsets: Vec<usize>,
    /// (r, g_ir) for each pinned follower i, sorted by r.
    pin_list: Vec<(usize, f64)>,
}

/// Builder for [`SignedDigraph`]; [`SignedDigraphBuilder::build`] validates.
#[derive(Debug, Clone, Default)]
pub struct SignedDigraphBuilder {
    n_followers: usize,
    n_leaders: usize,
    follower_edges: Vec<FollowerEdge>,
    pinning_edges: Vec<PinningEdge>,
}

impl SignedDigraphBuilder {
    /// Adds the follower edge j → i with weight a_ij (0-based indices).
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn edge(mut self, from: usize, to: usize, weight: f64) -> Self {
        self.follower_edges.push(FollowerEdge { from, to, weight });
        self
    }

    /// Adds the pinning edge leader r → follower i with gain g_ir (0-based indices).
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn pin(mut self, leader: usize, follower: usize, gain: f64) -> Self {
        self.pinning_edges.push(PinningEdge {
            leader,
            follower,
            gain,
        });
        self
    }

    /// Adds many follower edges.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn edges(mut self, edges: impl IntoIterator<Item = FollowerEdge>) -> Self {
        self.follower_edges.extend(edges);
        self
    }

    /// Adds many pinning edges.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn pins(mut self, pins: impl IntoIterator<Item = PinningEdge>) -> Self {
        self.pinning_edges.extend(pins);
        self
    }

    /// Validates and builds the graph. See the example on
    /// [`SignedDigraph::builder`].
    ///
    /// # Errors
    /// [`GraphError::Empty`] when N = 0 or M = 0, [`GraphError::SelfLoop`],
    /// [`GraphError::DuplicateEdge`], [`GraphError::FollowerOutOfRange`],
    /// [`GraphError::LeaderOutOfRange`], [`GraphError::InvalidWeight`].
    pub fn build(self) -> Result<SignedDigraph, GraphError> {
        let n = self.n_followers;
        let m = self.n_leaders;
        if n == 0 || m == 0 {
            return Err(GraphError::Empty {
                n_followers: n,
                n_leaders: m,
            });
        }
        for e in &self.follower_edges {
            for idx in [e.from, e.to] {
                if idx >= n {
                    return Err(GraphError::FollowerOutOfRange {
                        index: idx,
                        n_followers: n,
                    });
                }
            }
            if e.from == e.to {
                return Err(GraphError::SelfLoop { follower: e.from });
            }
            if !e.weight.is_finite() || e.weight == 0.0 {
                return Err(GraphError::InvalidWeight {
                    edge: format!("follower {} -> follower {}", e.from + 1, e.to + 1),
                    value: e.weight,
                });
            }
        }
        for p in &self.pinning_edges {
            if p.leader >= m {
                return Err(GraphError::LeaderOutOfRange {
                    index: p.leader,
                    n_leaders: m,
                });
            }
            if p.follower >= n {
                return Err(GraphError::FollowerOutOfRange {
                    index: p.follower,
                    n_followers: n,
                });
            }
            if !p.gain.is_finite() || p.gain == 0.0 {
                return Err(GraphError::InvalidWeight {
                    edge: format!("leader {} -> follower {}", n + p.leader + 1, p.follower + 1),
                    value: p.gain,
                });
            }
        }

        let mut in_lists: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for e in &self.follower_edges {
            in_lists[e.to].push((e.from, e.weight));
        }
        let mut pin_lists: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n];
        for p in &self.pinning_edges {
            pin_lists[p.follower].push((p.leader, p.gain));
        }
        let (in_offsets, in_list) = compress(&mut in_lists, |w| GraphError::DuplicateEdge {
            edge: format!("follower {} -> follower {}", w.0 + 1, w.1 + 1),
        })?;
        let (pin_offsets, pin_list) = compress(&mut pin_lists, |w| GraphError::DuplicateEdge {
            edge: format!("leader {} -> follower {}", n + w.0 + 1, w.1 + 1),
        })?;

        Ok(SignedDigraph {
            n_followers: n,
            n_leaders: m,
            follower_edges: self.follower_edges,
            pinning_edges: self.pinning_edges,
            in_offsets,
            in_list,
            pin_offsets,
            pin_list,
        })
    }
}

/// CSR offsets (length N + 1) and the flattened (sender, weight) pairs.
type CompressedLists = (Vec<usize>, Vec<(usize, f64)>);

/// Sorts each list by sender, rejects duplicates, and flattens into CSR.
/// `dup((sender, receiver))` builds the duplicate-edge error.
fn compress(
    lists: &mut [Vec<(usize, f64)>],
    dup: impl Fn((usize, usize)) -> GraphError,
) -> Result<CompressedLists, GraphError> {
    let mut offsets = Vec::with_capacity(lists.len() + 1);
    let mut flat = Vec::with_capacity(lists.iter().map(Vec::len).sum());
    offsets.push(0);
    for (i, list) in lists.iter_mut().enumerate() {
        list.sort_by_key(|&(s, _)| s);
        if let Some(w) = list.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(dup((w[0].0, i)));
        }
        flat.extend_from_slice(list);
        offsets.push(flat.len());
    }
    Ok((offsets, flat))
}

impl SignedDigraph {
    /// Starts a builder for `n_followers` followers and `n_leaders` leaders.
    ///
    /// # Example
    /// ```
    /// use paboc_graph::{FollowerEdge, GraphError, PinningEdge, SignedDigraph};
    ///
    /// // Followers 1, 2, 3 (indices 0..3), leaders 4, 5 (indices 0, 1).
    /// let g = SignedDigraph::builder(3, 2)
    ///     .edge(0, 1, 1.0) // 1 → 2, a_21 = +1
    ///     .edges([FollowerEdge { from: 1, to: 2, weight: -2.0 }]) // a_32 = −2
    ///     .pin(0, 0, 1.0) // leader 4 → follower 1
    ///     .pins([PinningEdge { leader: 1, follower: 2, gain: -0.5 }])
    ///     .build()?;
    /// assert_eq!((g.n_followers(), g.n_leaders()), (3, 2));
    /// assert_eq!(g.follower_edges().len(), 2);
    /// assert_eq!(g.pinning_edges()[1].gain, -0.5);
    /// assert_eq!(g.in_neighbours(2), &[(1, -2.0)]); // (j, a_ij)
    /// assert_eq!(g.pinning_of(2), &[(1, -0.5)]); // (r, g_ir)
    /// assert!(g.in_neighbours(0).is_empty());
    /// assert_eq!(g.follower_label(0), 1);
    /// assert_eq!(g.leader_label(1), 5); // N + r + 1
    ///
    /// // Validation: a self-loop, a zero weight, an out-of-range index, N = 0.
    /// assert!(SignedDigraph::builder(2, 1).edge(1, 1, 1.0).build().is_err());
    /// assert!(SignedDigraph::builder(2, 1).edge(0, 1, 0.0).build().is_err());
    /// assert!(SignedDigraph::builder(2, 1).edge(0, 5, 1.0).build().is_err());
    /// assert!(SignedDigraph::builder(0, 1).build().is_err());
    /// # Ok::<(), GraphError>(())
    /// ```
    #[must_use]
    pub fn builder(n_followers: usize, n_leaders: usize) -> SignedDigraphBuilder {
        SignedDigraphBuilder {
            n_followers,
            n_leaders,
            ..SignedDigraphBuilder::default()
        }
    }

    /// Number of followers N.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn n_followers(&self) -> usize {
        self.n_followers
    }

    /// Number of leaders M.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn n_leaders(&self) -> usize {
        self.n_leaders
    }

    /// The follower edges, in the order given to the builder.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn follower_edges(&self) -> &[FollowerEdge] {
        &self.follower_edges
    }

    /// The pinning edges, in the order given to the builder.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn pinning_edges(&self) -> &[PinningEdge] {
        &self.pinning_edges
    }

    /// In-neighbours of follower `i`: pairs (j, a_ij), sorted by j.
    /// See the example on [`SignedDigraph::builder`].
    ///
    /// # Panics
    /// If `i >= N`.
    #[must_use]
    pub fn in_neighbours(&self, i: usize) -> &[(usize, f64)] {
        &self.in_list[self.in_offsets[i]..self.in_offsets[i + 1]]
    }

    /// Leaders pinning follower `i`: pairs (r, g_ir), sorted by r.
    /// See the example on [`SignedDigraph::builder`].
    ///
    /// # Panics
    /// If `i >= N`.
    #[must_use]
    pub fn pinning_of(&self, i: usize) -> &[(usize, f64)] {
        &self.pin_list[self.pin_offsets[i]..self.pin_offsets[i + 1]]
    }

    /// The paper's 1-based label of follower `i` (0-based): `i + 1`.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn follower_label(&self, i: usize) -> usize {
        i + 1
    }

    /// The paper's 1-based label of leader `r` (0-based): `N + r + 1`.
    ///
    /// See the example on [`SignedDigraph::builder`].
    #[must_use]
    pub fn leader_label(&self, r: usize) -> usize {
        self.n_followers + r + 1
    }
}
