//! Structural non-zeros of the closed loop's Jacobian `∂f/∂y`.
//!
//! Read off the equations (both protocols; the standard one has fewer
//! non-zeros, so the union serves both):
//!
//! - plant, eq. (4) with uᵢ = Kᵢxᵢ + Hᵢζᵢ − γ̂ᵢ(εᵢ, ρ̂ᵢ), εᵢ = BᵢᵀPᵢ(xᵢ − Πᵢζᵢ):
//!   ẋᵢ depends on xᵢ, ζᵢ, ρ̂ᵢ; so does ρ̂̇ᵢ = αᵢ‖εᵢ‖ (eqs. 23–24);
//! - observer, eq. (19): ζ̇ᵢ and ϑ̇ᵢ = qᵢξᵢᵀξᵢ depend on ζᵢ, ϑᵢ, on the masked
//!   ζⱼ of every in-neighbour j (the follower mask reads ζⱼ and ϑⱼ) and on the
//!   masked state x_r of every pinned leader r;
//! - leaders: ẋ_r = S x_r.
//!
//! Every block is taken dense (an over-approximation is safe: a listed entry
//! may be zero, an unlisted one must be). With it the Rosenbrock solvers
//! difference the Jacobian by Curtis–Powell–Reid colouring: one RHS per colour
//! instead of one per state, and the colour count depends on the in-degree,
//! not on N.
//!
//! References: A. R. Curtis, M. J. D. Powell, J. K. Reid, "On the estimation
//! of sparse Jacobian matrices", J. Inst. Math. Appl. 13 (1974) 117–119.

use paboc_graph::SignedDigraph;

use super::Layout;
use crate::integrate::SparsityPattern;

/// The Jacobian pattern of the closed loop laid out by `lay` on `graph`.
pub(super) fn jacobian_pattern(lay: &Layout, graph: &SignedDigraph) -> SparsityPattern {
    let mut entries: Vec<(usize, usize)> = Vec::new();
    let mut block = |rows: std::ops::Range<usize>, cols: std::ops::Range<usize>| {
        for r in rows {
            for c in cols.clone() {
                entries.push((r, c));
            }
        }
    };
    for i in 0..lay.n_followers {
        let x = lay.x_range(i);
        let z = lay.zeta_range(i);
        let th = lay.theta + i..lay.theta + i + 1;
        let rho = lay.rho + i..lay.rho + i + 1;
        // Plant and compensator rows.
        for rows in [x.clone(), rho.clone()] {
            block(rows.clone(), x.clone());
            block(rows.clone(), z.clone());
            block(rows, rho.clone());
        }
        // Observer rows (ζᵢ and ϑᵢ).
        for rows in [z.clone(), th.clone()] {
            block(rows.clone(), z.clone());
            block(rows.clone(), th.clone());
            for &(j, _) in graph.in_neighbours(i) {
                block(rows.clone(), lay.zeta_range(j));
                block(rows.clone(), lay.theta + j..lay.theta + j + 1);
            }
            for &(r, _) in graph.pinning_of(i) {
                block(rows.clone(), lay.leader_range(r));
            }
        }
    }
    for r in 0..lay.n_leaders {
        block(lay.leader_range(r), lay.leader_range(r));
    }
    SparsityPattern::from_entries(lay.dim, entries)
        .expect("every index comes from the layout, so lies inside dim × dim")
}
