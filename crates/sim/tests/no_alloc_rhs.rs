//! No allocation per closed-loop RHS evaluation: a counting global allocator
//! (`stats_alloc`) around many `rhs` calls of the paper's loop, both
//! protocols, at times before and after the attack onset, and of a generated
//! 5000-follower loop on rayon's parallel path. Runs without
//! libtest's harness (`harness = false`), so no harness thread allocates
//! while the counting region is open.

use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::design::design_all;
use paboc_sim::integrate::OdeSystem;
use paboc_sim::scenario::{Protocol, Scenario};
use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use std::alloc::System;
use std::hint::black_box;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

fn main() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut model = ClosedLoop::new(&scenario, &designs, protocol).unwrap();
        let y = model.initial_state().to_vec();
        let mut dy = vec![0.0; y.len()];
        let region = Region::new(GLOBAL);
        for k in 0..10_000 {
            let t = f64::from(k) * 2e-3;
            model.rhs(black_box(t), black_box(&y), &mut dy).unwrap();
            model.rhs(black_box(t), black_box(&y), &mut dy).unwrap();
            black_box(&dy);
        }
        let stats = region.change();
        assert_eq!(
            stats.allocations + stats.reallocations,
            0,
            "{protocol:?}: rhs allocated: {stats:?}"
        );
    }
    // The parallel path (N ≥ 4096 followers, rayon): after warm-up calls
    // (rayon starts its threads on first use), no allocation either.
    let big = paboc_sim::generate::generated_scenario(5000, 3, "generated.toml").unwrap();
    let mut model = ClosedLoop::from_scenario(&big, Protocol::Proposed).unwrap();
    model.set_parallel(true);
    let y = model.initial_state().to_vec();
    let mut dy = vec![0.0; y.len()];
    for k in 0..5 {
        model.rhs(12.0 + f64::from(k), &y, &mut dy).unwrap();
    }
    // Called from inside a rayon worker (as `run` does for large loops): the
    // jobs go to the worker's own deque. From outside the pool rayon's global
    // injector allocates a 1.5 KB block per 63 injected jobs (≈ one per 21
    // RHS): rayon's, not ours.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    let stats = pool.install(|| {
        for k in 0..5 {
            model.rhs(12.0 + f64::from(k), &y, &mut dy).unwrap();
        }
        let region = Region::new(GLOBAL);
        for k in 0..2000 {
            let t = 9.0 + f64::from(k) * 1e-3;
            model.rhs(black_box(t), black_box(&y), &mut dy).unwrap();
            black_box(&dy);
        }
        region.change()
    });
    assert_eq!(
        stats.allocations + stats.reallocations,
        0,
        "parallel rhs (N = 5000) allocated: {stats:?}"
    );
    println!("no_alloc_rhs: 2 passed, 0 failed");
}
