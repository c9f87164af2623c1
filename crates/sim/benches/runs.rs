//! Full 20 s runs of the paper's case study, both protocols, with each
//! integrator, in memory (metrics only, no trajectory channel, no files).
//!
//! Run with `cargo bench -p paboc-sim --bench runs`.

use criterion::{Criterion, criterion_group, criterion_main};
use paboc_sim::design::design_all;
use paboc_sim::integrate::{Method, RosenbrockScheme};
use paboc_sim::run::{RunConfig, run};
use paboc_sim::scenario::{Protocol, Scenario};

fn bench_runs(c: &mut Criterion) {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).expect("paper design");
    let mut group = c.benchmark_group("run_paper_20s");
    group.sample_size(10);
    let methods = [
        ("ros34pw2", Method::Rosenbrock(RosenbrockScheme::Ros34pw2)),
        ("rodas4", Method::Rosenbrock(RosenbrockScheme::Rodas4)),
        ("dopri5", Method::Dopri5),
        ("bdf", Method::Bdf),
        ("rk4_h1e-4", Method::Rk4 { step: 1e-4 }),
    ];
    for (pname, protocol) in [
        ("proposed", Protocol::Proposed),
        ("standard", Protocol::Standard),
    ] {
        for (mname, method) in methods {
            let mut cfg = RunConfig::new(protocol);
            cfg.trajectory = false;
            cfg.method = Some(method);
            group.bench_function(format!("{pname}/{mname}"), |b| {
                b.iter(|| run(&scenario, &designs, &cfg).expect("run"));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_runs);
criterion_main!(benches);
