//! The `[graph]` table: signed edges among followers and pinning edges from
//! leaders, each checked with its span before the digraph is built.

use std::collections::BTreeMap;

use paboc_graph::SignedDigraph;

use super::Ctx;
use crate::scenario::ScenarioError;
use crate::scenario::raw;

impl Ctx<'_> {
    pub(super) fn graph(
        &self,
        g: &raw::RawGraph,
        n: usize,
        m: usize,
    ) -> Result<SignedDigraph, ScenarioError> {
        let mut b = SignedDigraph::builder(n, m);
        let mut seen: BTreeMap<(i64, i64), usize> = BTreeMap::new();
        for (k, e) in g.edges.iter().enumerate() {
            let er = e.get_ref();
            let field = format!("graph.edges[{}]", k + 1);
            for (name, v) in [("from", er.from), ("to", er.to)] {
                if v < 1 || v > n as i64 {
                    return Err(self.err(
                        e.span(),
                        format!("{field}.{name}"),
                        format!("is {v}: followers are 1..{n}"),
                    ));
                }
            }
            if er.from == er.to {
                return Err(self.err(
                    e.span(),
                    field,
                    format!("self-loop on follower {}", er.from),
                ));
            }
            if !er.weight.is_finite() || er.weight == 0.0 {
                return Err(self.err(
                    e.span(),
                    format!("{field}.weight"),
                    format!("is {}: must be finite and non-zero", er.weight),
                ));
            }
            if let Some(prev) = seen.insert((er.from, er.to), k) {
                return Err(self.err(
                    e.span(),
                    field,
                    format!(
                        "duplicate edge {} -> {} (also graph.edges[{}])",
                        er.from,
                        er.to,
                        prev + 1
                    ),
                ));
            }
            b = b.edge((er.from - 1) as usize, (er.to - 1) as usize, er.weight);
        }
        let mut seen: BTreeMap<(i64, i64), usize> = BTreeMap::new();
        for (k, p) in g.pinning.iter().enumerate() {
            let pr = p.get_ref();
            let field = format!("graph.pinning[{}]", k + 1);
            if pr.leader < n as i64 + 1 || pr.leader > (n + m) as i64 {
                return Err(self.err(
                    p.span(),
                    format!("{field}.leader"),
                    format!("is {}: leaders are {}..{}", pr.leader, n + 1, n + m),
                ));
            }
            if pr.follower < 1 || pr.follower > n as i64 {
                return Err(self.err(
                    p.span(),
                    format!("{field}.follower"),
                    format!("is {}: followers are 1..{n}", pr.follower),
                ));
            }
            if !pr.gain.is_finite() || pr.gain == 0.0 {
                return Err(self.err(
                    p.span(),
                    format!("{field}.gain"),
                    format!("is {}: must be finite and non-zero", pr.gain),
                ));
            }
            if let Some(prev) = seen.insert((pr.leader, pr.follower), k) {
                return Err(self.err(
                    p.span(),
                    field,
                    format!(
                        "duplicate pinning {} -> {} (also graph.pinning[{}])",
                        pr.leader,
                        pr.follower,
                        prev + 1
                    ),
                ));
            }
            b = b.pin(
                (pr.leader - n as i64 - 1) as usize,
                (pr.follower - 1) as usize,
                pr.gain,
            );
        }
        // Everything the builder checks was checked above with spans; any
        // remaining rejection is reported against the whole table.
        b.build()
            .map_err(|e| self.err(0..0, "graph", e.to_string()))
    }
}
