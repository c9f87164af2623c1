//! Criterion bench of `solve_care` for n = 2, 10, 50, 100, 200 on the systems that
//! bench/scipy/time_care.py times with SciPy (same generator: SplitMix64 seeded
//! with 0x5EED0000 + n, doubles ((z >> 11)·2⁻⁵³)·2 − 1, A then B row by row,
//! m = max(1, n/4), Q = Iₙ, U = Iₘ).
//!
//! Run: `cargo bench -p paboc-regulator --bench riccati -- --warm-up-time 1 --measurement-time 3`

use std::hint::black_box;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use nalgebra::DMatrix;
use paboc_regulator::solve_care;

use paboc_numeric::SplitMix64;

/// (A, B, Q, U) of the shared bench system of order n.
fn bench_system(n: usize) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    // `range(-1, 1)` = ((z >> 11)·2⁻⁵³)·2 − 1 bit for bit, as in time_care.py.
    let mut g = SplitMix64::new(0x5EED_0000 + n as u64);
    let m = (n / 4).max(1);
    let mut a = DMatrix::zeros(n, n);
    for i in 0..n {
        for j in 0..n {
            a[(i, j)] = g.range(-1.0, 1.0);
        }
    }
    let mut b = DMatrix::zeros(n, m);
    for i in 0..n {
        for j in 0..m {
            b[(i, j)] = g.range(-1.0, 1.0);
        }
    }
    (a, b, DMatrix::identity(n, n), DMatrix::identity(m, m))
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("solve_care");
    for n in [2usize, 10, 50, 100, 200] {
        let (a, b, q, u) = bench_system(n);
        let sol = solve_care(&a, &b, &q, &u).expect("bench system is stabilizable");
        eprintln!(
            "n={n} m={} residual={:.2e} trace(P)={:.12e} sign_iterations={} newton_iterations={}",
            b.ncols(),
            sol.residual,
            sol.p.trace(),
            sol.sign_iterations,
            sol.newton_iterations
        );
        if n >= 200 {
            group.sample_size(10);
        }
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |bch, _| {
            bch.iter(|| {
                solve_care(black_box(&a), black_box(&b), black_box(&q), black_box(&u)).unwrap()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
