//! Helpers shared by the integration tests of paboc-sim.

/// Deterministic values in [−1, 1) from the project's seeded generator.
pub fn lcg(n: usize, seed: u64) -> Vec<f64> {
    let mut g = paboc_numeric::SplitMix64::new(seed);
    (0..n).map(|_| g.range(-1.0, 1.0)).collect()
}
