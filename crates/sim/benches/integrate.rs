//! Integration only: the paper's closed loop (proposed protocol, 20 s,
//! rtol 1e-6 / atol 1e-9, the record grid every 0.01 s visited by an
//! observer that only reads the state), with `paboc_ode`'s driver and no
//! recording, metrics or files — what a peer's in-process timing of its
//! solver call measures (issue 17). Each method with the analytic Jacobian
//! of the fast path and with coloured finite differences.
//!
//! Run with `cargo bench -p paboc-sim --bench integrate`; the work counters
//! of one run of each are printed first.

use std::ops::ControlFlow;

use criterion::{Criterion, criterion_group, criterion_main};
use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::design::design_all;
use paboc_sim::integrate::{Method, Options, RosenbrockScheme, Solver, Stats};
use paboc_sim::scenario::{Protocol, Scenario};

fn methods() -> Vec<(&'static str, Method)> {
    vec![
        ("ros34pw2", Method::Rosenbrock(RosenbrockScheme::Ros34pw2)),
        ("rodas4", Method::Rosenbrock(RosenbrockScheme::Rodas4)),
        ("bdf", Method::Bdf),
    ]
}

fn one_run(model: &mut ClosedLoop, solver: &mut Solver, y0: &[f64]) -> (f64, Stats) {
    let mut acc = 0.0;
    let out = solver
        .run(model, 0.0, 20.0, y0, |_, y| {
            acc += y[0];
            ControlFlow::Continue(())
        })
        .expect("valid set-up");
    assert!(
        out.status.is_completed(),
        "run did not complete: {:?}",
        out.status
    );
    (acc, out.stats)
}

fn bench_integrate(c: &mut Criterion) {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).expect("paper design");
    let options = Options::builder()
        .rtol(1e-6)
        .atol(1e-9)
        .record_interval(0.01)
        .build()
        .expect("options");
    let mut group = c.benchmark_group("integrate_paper_20s");
    group.sample_size(20);
    for (mname, method) in methods() {
        for (jname, analytic) in [("analytic", true), ("fd", false)] {
            let mut model = ClosedLoop::new(&scenario, &designs, Protocol::Proposed).expect("loop");
            model.set_analytic_jacobian(analytic);
            let y0 = model.initial_state().to_vec();
            let mut solver = Solver::new(method, y0.len(), &options).expect("solver");
            let (_, s) = one_run(&mut model, &mut solver, &y0);
            println!(
                "{mname}/{jname}: steps {} (rejected {}), rhs {} (for J {}), J {}, LU {}",
                s.steps,
                s.rejected,
                s.rhs_evals,
                s.jacobian_rhs_evals,
                s.jacobian_evals,
                s.lu_factorizations
            );
            group.bench_function(format!("proposed/{mname}/{jname}"), |b| {
                b.iter(|| one_run(&mut model, &mut solver, &y0));
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench_integrate);
criterion_main!(benches);
