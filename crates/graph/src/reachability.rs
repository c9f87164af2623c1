//! Leader reachability (the paper's Assumption 1): every follower has a
//! directed path from at least one leader.
//!
//! A breadth-first search along follower edges j → i from every pinned
//! follower, O(N + |E|). The same search from the followers pinned by one
//! leader r gives the followers reachable from r alone; Φ̄_r = L̄/M + Ḡ_r is
//! nonsingular exactly when that is all of them (see [`crate::lemma2`]).
//!
//! References: standard graph search (e.g. Cormen et al., *Introduction to
//! Algorithms*, §22.2).

use crate::SignedDigraph;
use crate::balance::fmt_set;
use serde::Serialize;
use std::collections::VecDeque;
use std::fmt;

/// The outcome of the Assumption 1 check.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Reachability {
    reachable: Vec<bool>,
    unreachable: Vec<usize>,
}

impl Reachability {
    /// Whether Assumption 1 holds (every follower reachable from some leader).
    /// See the example on [`SignedDigraph::reachability`].
    #[must_use]
    pub fn holds(&self) -> bool {
        self.unreachable.is_empty()
    }

    /// Per follower (0-based): reachable from at least one leader.
    /// See the example on [`SignedDigraph::reachability`].
    #[must_use]
    pub fn reachable(&self) -> &[bool] {
        &self.reachable
    }

    /// The followers with no directed path from any leader (0-based, increasing).
    /// See the example on [`SignedDigraph::reachability`].
    #[must_use]
    pub fn unreachable(&self) -> &[usize] {
        &self.unreachable
    }

    /// The same followers as the paper's 1-based labels.
    /// See the example on [`SignedDigraph::reachability`].
    #[must_use]
    pub fn unreachable_labels(&self) -> Vec<usize> {
        self.unreachable.iter().map(|i| i + 1).collect()
    }
}

impl fmt::Display for Reachability {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.holds() {
            write!(f, "every follower has a directed path from a leader")
        } else {
            write!(
                f,
                "followers {} have no directed path from any leader",
                fmt_set(&self.unreachable_labels())
            )
        }
    }
}

impl SignedDigraph {
    /// Assumption 1: which followers have a directed path from some leader.
    ///
    /// # Example
    /// ```
    /// use paboc_graph::SignedDigraph;
    ///
    /// // Leader 4 pins follower 1, 1 → 2; follower 3 hears nobody.
    /// let g = SignedDigraph::builder(3, 1).edge(0, 1, -1.0).pin(0, 0, 1.0).build()?;
    /// let r = g.reachability();
    /// assert!(!r.holds());
    /// assert_eq!(r.reachable(), &[true, true, false]);
    /// assert_eq!(r.unreachable(), &[2]);
    /// assert_eq!(r.unreachable_labels(), vec![3]);
    /// assert_eq!(g.reachable_from_leader(0), vec![true, true, false]);
    /// assert_eq!(r.to_string(), "followers {3} have no directed path from any leader");
    ///
    /// // Pinning follower 3 too restores Assumption 1.
    /// let g = SignedDigraph::builder(3, 1).edge(0, 1, -1.0).pin(0, 0, 1.0).pin(0, 2, 1.0).build()?;
    /// assert!(g.reachability().holds());
    /// # Ok::<(), paboc_graph::GraphError>(())
    /// ```
    #[must_use]
    pub fn reachability(&self) -> Reachability {
        let seeds = (0..self.n_followers()).filter(|&i| !self.pinning_of(i).is_empty());
        let reachable = self.forward_closure(seeds);
        let unreachable = (0..self.n_followers()).filter(|&i| !reachable[i]).collect();
        Reachability {
            reachable,
            unreachable,
        }
    }

    /// Per follower (0-based): whether it has a directed path from leader `r`.
    /// See the example on [`SignedDigraph::reachability`].
    ///
    /// # Panics
    /// If `r >= M`.
    #[must_use]
    pub fn reachable_from_leader(&self, r: usize) -> Vec<bool> {
        assert!(
            r < self.n_leaders(),
            "leader index {r} out of range (M = {})",
            self.n_leaders()
        );
        let seeds =
            (0..self.n_followers()).filter(|&i| self.pinning_of(i).iter().any(|p| p.0 == r));
        self.forward_closure(seeds)
    }

    fn forward_closure(&self, seeds: impl Iterator<Item = usize>) -> Vec<bool> {
        let out = self.out_lists();
        let mut seen = vec![false; self.n_followers()];
        let mut queue = VecDeque::new();
        for s in seeds {
            if !seen[s] {
                seen[s] = true;
                queue.push_back(s);
            }
        }
        while let Some(j) = queue.pop_front() {
            for &i in out.of(j) {
                if !seen[i] {
                    seen[i] = true;
                    queue.push_back(i);
                }
            }
        }
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chain_and_unreachable() {
        // 1 → 2 → 3, 4 → 3 (4 unpinned, nothing reaches 4), leader 5 pins 1, leader 6 pins 3.
        let g = SignedDigraph::builder(4, 2)
            .edge(0, 1, 1.0)
            .edge(1, 2, -1.0)
            .edge(3, 2, 1.0)
            .pin(0, 0, 1.0)
            .pin(1, 2, 1.0)
            .build()
            .unwrap();
        let r = g.reachability();
        assert!(!r.holds());
        assert_eq!(r.unreachable(), &[3]);
        assert_eq!(r.unreachable_labels(), vec![4]);
        assert_eq!(
            r.to_string(),
            "followers {4} have no directed path from any leader"
        );
        assert_eq!(g.reachable_from_leader(0), vec![true, true, true, false]);
        assert_eq!(g.reachable_from_leader(1), vec![false, false, true, false]);
        // Direction matters: an edge 3 → 4 would fix it, 4 → 3 does not.
        let g = SignedDigraph::builder(2, 1)
            .edge(1, 0, 1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        assert_eq!(g.reachability().unreachable(), &[1]);
        let g = SignedDigraph::builder(2, 1)
            .edge(0, 1, 1.0)
            .pin(0, 0, 1.0)
            .build()
            .unwrap();
        assert!(g.reachability().holds());
    }
}
