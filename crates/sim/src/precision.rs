//! The precision horizon of a scenario, predicted before the run: the first
//! time at which f64 can no longer resolve containment because the
//! compensator cancels an attack much larger than the leaders' outputs.
//!
//! The compensated input uᵢ + γ̂ᵢ carries a rounding error of about ε·|γ(t)|
//! (ε = 2⁻⁵²), so containment to within a fraction θ of the hull's size is
//! out of f64's reach once
//!
//! ε · maxⱼ sup_{s ≤ t} |γⱼ(s)| > θ · max_r ‖R e^{St} x_r(0)‖,
//!
//! the criterion the run driver's [`PrecisionProbe`](crate::driver::PrecisionProbe)
//! applies to the recorded state (θ = [`PRECISION_THRESHOLD`]). Here the left
//! side comes from each attack's [`Attack::bound_hint`] (exact suprema or
//! tight over-estimates) and the right side from the leaders' exosystem
//! trajectories, on a grid of 4000 points over [t_start, 10·t_end], refined
//! by bisection to 10⁻⁶ relative (the attack that crosses first is chosen on
//! the grid: another one crossing within the same grid cell, 1/400 of the
//! span, may be missed by less than that cell). The prediction can only be early (the
//! bounds over-estimate), and it is the probe, on the true state, that stops
//! a run.
//!
//! References: the EU-FDI attack γ = k e^{κt} of the paper's eq. (11); IEEE
//! 754 double precision, ε = 2⁻⁵².

use nalgebra::DMatrix;
use paboc_plant::Attack;
use serde::Serialize;

use crate::scenario::{AttackLayer, Scenario, attack_signal};

/// The fraction θ of the hull radius (the leaders' largest output norm) that
/// the attack's rounding error may reach; the run driver's default too.
pub const PRECISION_THRESHOLD: f64 = 1e-3;

/// When and why a scenario passes f64's reach.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PrecisionHorizon {
    /// The predicted time (s).
    pub t: f64,
    /// The follower of the attack that gets there first (1-based label).
    pub follower: usize,
    /// Its layer (`actuator` or `observer`).
    pub layer: String,
    /// The bound on |γ| at `t`.
    pub attack_bound: f64,
    /// The leaders' largest output norm at `t`.
    pub hull_radius: f64,
}

/// ε·|γ| relative to the hull radius (a radius of 0, every leader output
/// vanishing, counts as 1): the quantity both this prediction and the run
/// driver's [`PrecisionProbe`](crate::driver::PrecisionProbe) compare with
/// the threshold.
#[must_use]
pub fn relative_rounding_error(attack: f64, radius: f64) -> f64 {
    let radius = if radius > 0.0 { radius } else { 1.0 };
    f64::EPSILON * attack / radius
}

/// e^A by nalgebra's `exp` (scaling and squaring with Padé approximants).
/// For n ≤ 4 it runs on a fixed-size copy: the same generic code, hence the
/// same operations in the same order and bit-identical results (tested),
/// without the dynamic version's heap allocations — about 9× faster on the
/// paper's 2 × 2 exosystem, whose exponential the prediction evaluates at
/// 4000 grid points.
fn expm(a: &DMatrix<f64>) -> DMatrix<f64> {
    macro_rules! fixed {
        ($n:literal) => {{
            let e = nalgebra::SMatrix::<f64, $n, $n>::from_column_slice(a.as_slice()).exp();
            DMatrix::from_column_slice($n, $n, e.as_slice())
        }};
    }
    match (a.nrows(), a.ncols()) {
        (2, 2) => fixed!(2),
        (3, 3) => fixed!(3),
        (4, 4) => fixed!(4),
        _ => a.exp(),
    }
}

/// max_r ‖R e^{St} x_r(0)‖ (1 when every leader output vanishes).
fn hull_radius(s: &Scenario, t: f64) -> f64 {
    let e = expm(&(&s.s * (t - s.simulation.t_start)));
    let radius = s
        .leaders
        .iter()
        .map(|l| (&s.r * (&e * &l.x0)).norm())
        .fold(0.0, f64::max);
    if radius > 0.0 { radius } else { 1.0 }
}

/// The predicted precision horizon within [t_start, 10·t_end], or `None`
/// when no attack gets there (or none has a bound).
///
/// Cost: one bound per attack and grid point only for the attacks that can
/// cross first: each attack's earliest possible crossing (against the
/// smallest radius on the grid, a monotone test, found by bisection over
/// the grid) orders the candidates, and the scan stops at the first
/// candidate that cannot beat the best crossing found. A 10⁵-follower
/// scenario with 2·10⁵ attacks costs a few million bound evaluations.
#[must_use]
pub fn precision_horizon(s: &Scenario) -> Option<PrecisionHorizon> {
    const GRID: usize = 4000;
    let (t0, t_end) = (s.simulation.t_start, s.simulation.t_end);
    let t_max = t0 + 10.0 * (t_end - t0);
    let times: Vec<f64> = (0..=GRID)
        .map(|k| t0 + (t_max - t0) * k as f64 / GRID as f64)
        .collect();
    let radii: Vec<f64> = times.iter().map(|&t| hull_radius(s, t)).collect();
    let r_min = radii.iter().copied().fold(f64::INFINITY, f64::min);
    let lost_at = |b: Option<f64>, r: f64| {
        b.is_some_and(|b| relative_rounding_error(b, r) > PRECISION_THRESHOLD)
    };
    // Per attack: the first grid index where it could cross (against r_min).
    let mut candidates: Vec<(usize, usize, _)> = Vec::new();
    for (i, a) in s.attacks.iter().enumerate() {
        let Ok(sig) = attack_signal(&a.signal, t_max) else {
            continue;
        };
        let bound = |k: usize| sig.bound_hint(t0, times[k]).filter(|b| !b.is_nan());
        if !lost_at(bound(GRID), r_min) {
            continue;
        }
        let (mut lo, mut hi) = (0, GRID);
        while lo < hi {
            let mid = (lo + hi) / 2;
            if lost_at(bound(mid), r_min) {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        candidates.push((lo, i, sig));
    }
    candidates.sort_by_key(|c| (c.0, c.1));
    let mut best: Option<(usize, usize)> = None;
    for (lb, i, sig) in &candidates {
        let stop = best.map_or(GRID, |b| b.0.saturating_sub(1));
        if *lb > stop {
            break;
        }
        if let Some(k) = (*lb..=stop).find(|&k| lost_at(sig.bound_hint(t0, times[k]), radii[k])) {
            best = Some((k, *i));
        }
    }
    let (k, i) = best?;
    let sig = &candidates.iter().find(|c| c.1 == i)?.2;
    let lost = |t: f64| lost_at(sig.bound_hint(t0, t), hull_radius(s, t));
    let (mut lo, mut hi) = (times[k.saturating_sub(1)], times[k]);
    while hi - lo > 1e-6 * hi.abs().max(1.0) {
        let mid = 0.5 * (lo + hi);
        if lost(mid) {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    let a = &s.attacks[i];
    Some(PrecisionHorizon {
        t: hi,
        follower: a.follower + 1,
        layer: match a.layer {
            AttackLayer::Actuator => "actuator",
            AttackLayer::Observer => "observer",
        }
        .to_owned(),
        attack_bound: sig.bound_hint(t0, hi)?,
        hull_radius: hull_radius(s, hi),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_paper_case_loses_precision_near_80_s_not_within_20_s() {
        let s = Scenario::paper();
        let h = precision_horizon(&s).expect("the EU-FDI attacks grow without bound");
        assert!(h.t > s.simulation.t_end, "{h:?}");
        // The fastest attack, κ = 0.45 on follower 1's observer layer with
        // k = 2.1 (absolute time): ε·2.1·e^{0.45t} = θ·radius in closed form.
        assert_eq!((h.follower, h.layer.as_str()), (1, "observer"));
        let closed_form = (PRECISION_THRESHOLD * h.hull_radius / (f64::EPSILON * 2.1)).ln() / 0.45;
        assert!(
            (h.t - closed_form).abs() < 1e-4 * closed_form,
            "{h:?} vs {closed_form}"
        );
        assert!((h.attack_bound / (2.1 * (0.45 * h.t).exp()) - 1.0).abs() < 1e-9);
    }

    /// The fixed-size exponential is nalgebra's dynamic one, bit for bit:
    /// on the paper's exosystem over the prediction's grid and on random
    /// matrices of every fixed size, with norms from 10⁻³ to 10³.
    #[test]
    fn fixed_size_exponential_is_bit_identical_to_the_dynamic_one() {
        let bits = |m: &DMatrix<f64>| m.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        let s = Scenario::paper();
        for k in 0..=4000 {
            let a = &s.s * (200.0 * f64::from(k) / 4000.0);
            assert_eq!(bits(&expm(&a)), bits(&a.exp()), "t index {k}");
        }
        let mut g = paboc_numeric::SplitMix64::new(7);
        for n in 1..=5 {
            for trial in 0..300 {
                let scale = 10f64.powf(g.range(-3.0, 3.0));
                let a = DMatrix::from_fn(n, n, |_, _| scale * g.range(-1.0, 1.0));
                assert_eq!(bits(&expm(&a)), bits(&a.exp()), "n = {n}, trial {trial}");
            }
        }
    }

    #[test]
    fn no_attack_means_no_horizon() {
        let mut s = Scenario::paper();
        s.attacks.clear();
        assert_eq!(precision_horizon(&s), None);
    }
}
