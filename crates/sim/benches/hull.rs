//! Benchmarks of the convex-hull distance (Wolfe's algorithm): the paper's case
//! (z = 2, three leaders, K = 6 points ±y_r) and a larger one (z = 8, K = 20).
//!
//! Run with `cargo bench -p paboc-sim --bench hull`.

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use paboc_sim::hull::HullProjector;

/// Deterministic points in [−1, 1) from the project's seeded generator.
fn lcg_points(n: usize, seed: u64) -> Vec<f64> {
    let mut g = paboc_numeric::SplitMix64::new(seed);
    (0..n).map(|_| g.range(-1.0, 1.0)).collect()
}

fn bench_hull(c: &mut Criterion) {
    let mut group = c.benchmark_group("hull");

    // The paper's leaders y7, y8, y9 at t = 0 (y_r = x_r(0), R = I).
    let leaders = [1.0, 0.0, 0.0, 1.2, -0.8, 0.6];
    let mut paper = HullProjector::new(2, 6).expect("valid sizes");
    for (name, y) in [("z2_k6_outside", [2.0, 1.5]), ("z2_k6_inside", [0.1, 0.2])] {
        group.bench_function(name, |b| {
            b.iter(|| {
                paper
                    .symmetric_hull_distance(black_box(&leaders), black_box(&y))
                    .expect("converges")
                    .distance
            })
        });
    }

    // z = 8, K = 20 random points in the unit cube, y outside.
    let points = lcg_points(20 * 8, 0x0123_4567_89AB_CDEF);
    let y: Vec<f64> = lcg_points(8, 42).iter().map(|v| 2.0 * v + 1.0).collect();
    let mut big = HullProjector::new(8, 20).expect("valid sizes");
    group.bench_function("z8_k20_outside", |b| {
        b.iter(|| {
            big.distance(black_box(&points), black_box(&y))
                .expect("converges")
                .distance
        })
    });
    // The same points, y inside (the centroid).
    let centroid: Vec<f64> = (0..8)
        .map(|i| (0..20).map(|k| points[k * 8 + i]).sum::<f64>() / 20.0)
        .collect();
    group.bench_function("z8_k20_inside", |b| {
        b.iter(|| {
            big.distance(black_box(&points), black_box(&centroid))
                .expect("converges")
                .distance
        })
    });
    group.finish();
}

criterion_group!(benches, bench_hull);
criterion_main!(benches);
