//! The neighbourhood bipartite state containment error ξᵢ (eq. 18) and its
//! masked form ξ̆ᵢ (eq. 21).

use crate::ObserverError;
use crate::error::check_len;
use paboc_graph::SignedDigraph;

/// Computes follower `i`'s neighbourhood bipartite state containment error
///
/// ```text
/// out = Σ_j a_ij f_j − (Σ_j |a_ij|) own + Σ_r g_ir x_r − (Σ_r |g_ir|) own
/// ```
///
/// where f_j = `followers_sent[j*l..(j+1)*l]` is what follower j transmits
/// and x_r = `leaders_sent[r*l..(r+1)*l]` what leader r transmits, and `own`
/// is follower i's own (unmasked) ζᵢ, l = `own.len()`.
///
/// * With the true ζⱼ and x_r in the buffers this is ξᵢ of eq. (18); stacked,
///   ξ = −(ΣΦʳ ⊗ I_l) ζ + Σ_r (G_r 1 ⊗ x_r), ΣΦʳ = Lˢ + Σ_r Ḡ_r.
/// * With masked transmissions hᶠ(t, ζⱼ) and hˡ(t, x_r) (see
///   [`crate::mask_all`]) this is ξ̆ᵢ of eq. (21).
///
/// Only the rows of senders that are in-neighbours of i are read. Sums run in
/// the graph's sorted order (deterministic). Allocation-free.
///
/// # Errors
/// [`ObserverError::FollowerOutOfRange`] if `i >= N`;
/// [`ObserverError::DimensionMismatch`] if `followers_sent.len() != N*l`,
/// `leaders_sent.len() != M*l`, `out.len() != l`, or l = 0.
pub fn containment_error(
    graph: &SignedDigraph,
    i: usize,
    own: &[f64],
    followers_sent: &[f64],
    leaders_sent: &[f64],
    out: &mut [f64],
) -> Result<(), ObserverError> {
    let n = graph.n_followers();
    let m = graph.n_leaders();
    let l = own.len();
    if i >= n {
        return Err(ObserverError::FollowerOutOfRange {
            index: i,
            n_followers: n,
        });
    }
    if l == 0 {
        return Err(ObserverError::DimensionMismatch {
            what: "own state",
            expected: 1,
            got: 0,
        });
    }
    check_len("followers_sent (N*l)", n * l, followers_sent.len())?;
    check_len("leaders_sent (M*l)", m * l, leaders_sent.len())?;
    check_len("containment error output (l)", l, out.len())?;

    let mut degree = 0.0;
    out.fill(0.0);
    for &(j, a) in graph.in_neighbours(i) {
        degree += a.abs();
        for (o, &f) in out.iter_mut().zip(&followers_sent[j * l..(j + 1) * l]) {
            *o += a * f;
        }
    }
    for &(r, g) in graph.pinning_of(i) {
        degree += g.abs();
        for (o, &x) in out.iter_mut().zip(&leaders_sent[r * l..(r + 1) * l]) {
            *o += g * x;
        }
    }
    for (o, &z) in out.iter_mut().zip(own) {
        *o -= degree * z;
    }
    Ok(())
}
