//! Dense LU of the paper loop's iteration matrix `shift·I − J` (n = 44):
//! paboc-ode's hand-written [`DenseLu`] (partial pivoting, solves on the
//! factors' non-zeros) against faer's `lu_in_place` with `MemStack`
//! scratch and its triangular solves (issue 17: keep the faster).
//!
//! J is the analytic Jacobian at the state of a default run at t = 12 s
//! (attack active, gains adapted); shift = 1/(hγ) with a typical accepted
//! step h = 5·10⁻³ and ROS34PW2's γ = 0.4358665. Both factorisations copy
//! J into their own buffer first, so each timing includes that copy. The
//! solutions are compared before timing.
//!
//! Run with `cargo bench -p paboc-sim --bench lu`.

use std::ops::ControlFlow;

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, Par};
use nalgebra::DMatrix;
use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::design::design_all;
use paboc_sim::integrate::{
    DenseLu, Jacobian, LinearSolver, Method, OdeSystem, Options, integrate,
};
use paboc_sim::scenario::{Protocol, Scenario};

fn iteration_matrix() -> (Jacobian, f64, usize) {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).expect("paper design");
    let mut model = ClosedLoop::new(&scenario, &designs, Protocol::Proposed).expect("loop");
    let y0 = model.initial_state().to_vec();
    let options = Options::builder()
        .rtol(1e-6)
        .atol(1e-9)
        .record_interval(0.5)
        .build()
        .expect("options");
    let mut y12 = Vec::new();
    integrate(
        &mut model,
        Method::Dopri5,
        0.0,
        12.0,
        &y0,
        &options,
        |_, y| {
            y12 = y.to_vec();
            ControlFlow::Continue(())
        },
    )
    .expect("run");
    let n = model.dim();
    let mut jac = Jacobian::zeros(n);
    model
        .jacobian(12.0, &y12, &mut jac)
        .expect("analytic")
        .expect("finite");
    (jac, 1.0 / (5e-3 * 0.435_866_5), n)
}

/// faer's dense partial-pivoting LU with its scratch, factoring
/// shift·I − J copied from a dense J.
struct FaerLu {
    a: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    fbuf: MemBuffer,
    sbuf: MemBuffer,
    b: Mat<f64>,
}

impl FaerLu {
    fn new(n: usize) -> Self {
        FaerLu {
            a: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            fbuf: MemBuffer::new(factor::lu_in_place_scratch::<usize, f64>(
                n,
                n,
                Par::Seq,
                Default::default(),
            )),
            sbuf: MemBuffer::new(solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq)),
            b: Mat::zeros(n, 1),
        }
    }

    fn factor(&mut self, jac: &DMatrix<f64>, shift: f64) {
        let n = jac.nrows();
        for j in 0..n {
            for i in 0..n {
                let d = if i == j { shift } else { 0.0 };
                self.a[(i, j)] = d - jac[(i, j)];
            }
        }
        let _ = factor::lu_in_place(
            self.a.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.fbuf),
            Default::default(),
        );
    }

    /// Solves with the last factorisation; the solution is left in `self.b`.
    fn solve(&mut self, rhs: &[f64]) {
        for (i, &v) in rhs.iter().enumerate() {
            self.b[(i, 0)] = v;
        }
        let p = faer::perm::PermRef::new_checked(&self.perm, &self.perm_inv, rhs.len());
        solve::solve_in_place(
            self.a.as_ref(),
            self.a.as_ref(),
            p,
            self.b.as_mut(),
            Par::Seq,
            MemStack::new(&mut self.sbuf),
        );
    }
}

fn bench_lu(c: &mut Criterion) {
    let (jac, shift, n) = iteration_matrix();
    let dense = jac.to_dense();
    let rhs: Vec<f64> = (0..n).map(|i| ((i * 7919) % 13) as f64 - 6.0).collect();

    let mut ours = DenseLu::new();
    ours.factor(&jac, shift).expect("nonsingular");
    let mut x_ours = rhs.clone();
    ours.solve_in_place(&mut x_ours);

    let mut theirs = FaerLu::new(n);
    theirs.factor(&dense, shift);
    theirs.solve(&rhs);
    let err = (0..n)
        .map(|i| (theirs.b[(i, 0)] - x_ours[i]).abs())
        .fold(0.0_f64, f64::max);
    let scale = x_ours.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    assert!(
        err <= 1e-10 * scale.max(1.0),
        "faer and DenseLu disagree by {err:e}"
    );
    println!(
        "n = {n}, shift = {shift:.1}: solutions agree to {:.1e} relative",
        err / scale.max(1.0)
    );

    let mut group = c.benchmark_group("lu_paper_n44");
    group.bench_function("paboc_dense_lu/factor", |bch| {
        bch.iter(|| ours.factor(black_box(&jac), shift).expect("nonsingular"));
    });
    group.bench_function("paboc_dense_lu/solve", |bch| {
        let mut x = rhs.clone();
        bch.iter(|| {
            x.copy_from_slice(&rhs);
            ours.solve_in_place(black_box(&mut x));
        });
    });
    group.bench_function("faer_lu_in_place/factor", |bch| {
        bch.iter(|| theirs.factor(black_box(&dense), shift));
    });
    theirs.factor(&dense, shift);
    group.bench_function("faer_lu_in_place/solve", |bch| {
        bch.iter(|| theirs.solve(black_box(&rhs)));
    });
    group.finish();
}

criterion_group!(benches, bench_lu);
criterion_main!(benches);
