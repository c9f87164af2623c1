//! Tests of the variable-order BDF/NDF method (`Method::Bdf`): stiff reference problems,
//! tolerance proportionality, dense output, restarts, stop times, dense vs sparse LU, order
//! selection and the work counters.

mod common;

use common::{Robertson, VanDerPol};
use paboc_ode::*;
use std::convert::Infallible;
use std::ops::ControlFlow;

const BDF: Method = Method::Bdf;
const RODAS4: Method = Method::Rosenbrock(RosenbrockScheme::Rodas4);

/// Non-autonomous stiff linear system y' = A(y − g(t)) + g'(t), g(t) = (sin t, cos 2t, e^{−t/2}),
/// A = P·diag(−1, −10³, −10⁶)·P⁻¹ with P = [[1, 1, 0], [1, −1, 1], [0, 1, 1]]; exact
/// solution y = g(t) + P·diag(e^{λᵢt})·P⁻¹·(y₀ − g(0)).
struct StiffLinear {
    a: [[f64; 3]; 3],
    p: [[f64; 3]; 3],
    pinv: [[f64; 3]; 3],
}
const LAMBDA: [f64; 3] = [-1.0, -1e3, -1e6];
impl StiffLinear {
    fn new() -> Self {
        let p = [[1.0, 1.0, 0.0], [1.0, -1.0, 1.0], [0.0, 1.0, 1.0]];
        // det P = 1·(−1 − 1) − 1·(1 − 0) = −3; P⁻¹ = adj(P)/det.
        let pinv = [
            [2.0 / 3.0, 1.0 / 3.0, -1.0 / 3.0],
            [1.0 / 3.0, -1.0 / 3.0, 1.0 / 3.0],
            [-1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0],
        ];
        let mut a = [[0.0; 3]; 3];
        for (i, row) in a.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = (0..3).map(|k| p[i][k] * LAMBDA[k] * pinv[k][j]).sum();
            }
        }
        Self { a, p, pinv }
    }
    fn g(t: f64) -> [f64; 3] {
        [t.sin(), (2.0 * t).cos(), (-0.5 * t).exp()]
    }
    fn dg(t: f64) -> [f64; 3] {
        [t.cos(), -2.0 * (2.0 * t).sin(), -0.5 * (-0.5 * t).exp()]
    }
    fn exact(&self, t: f64, y0: &[f64; 3]) -> [f64; 3] {
        let g0 = Self::g(0.0);
        let d: Vec<f64> = (0..3).map(|i| y0[i] - g0[i]).collect();
        let z: Vec<f64> = (0..3)
            .map(|k| (LAMBDA[k] * t).exp() * (0..3).map(|j| self.pinv[k][j] * d[j]).sum::<f64>())
            .collect();
        let g = Self::g(t);
        let mut y = [0.0; 3];
        for i in 0..3 {
            y[i] = g[i] + (0..3).map(|k| self.p[i][k] * z[k]).sum::<f64>();
        }
        y
    }
}
impl OdeSystem for StiffLinear {
    type Error = Infallible;
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        let (g, dg) = (Self::g(t), Self::dg(t));
        for i in 0..3 {
            dy[i] = dg[i] + (0..3).map(|j| self.a[i][j] * (y[j] - g[j])).sum::<f64>();
        }
        Ok(())
    }
}

/// A stiff banded reaction–diffusion chain uᵢ' = D(uᵢ₋₁ − 2uᵢ + uᵢ₊₁) − uᵢ³ + sin(t + i), with
/// its tridiagonal pattern (optionally hidden, to force dense storage).
struct Chain {
    n: usize,
    pattern: Option<SparsityPattern>,
}
impl OdeSystem for Chain {
    type Error = Infallible;
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        let n = self.n;
        let d = 1e3;
        for i in 0..n {
            let l = if i > 0 { y[i - 1] } else { 0.0 };
            let r = if i + 1 < n { y[i + 1] } else { 0.0 };
            dy[i] = d * (l - 2.0 * y[i] + r) - y[i].powi(3) + (t + i as f64).sin();
        }
        Ok(())
    }
    fn sparsity(&self) -> Option<&SparsityPattern> {
        self.pattern.as_ref()
    }
}

/// y' = −(y − cos t) / ε for t < 1, and −(y + 1)/ε after; a breakpoint at t = 1.
struct Switched {
    after: bool,
}
impl OdeSystem for Switched {
    type Error = Infallible;
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        let target = if self.after { -1.0 } else { t.cos() };
        dy[0] = -(y[0] - target) * 100.0;
        Ok(())
    }
}

/// Damped oscillator y'' + 10y' + y = 0 that records the latest time it was evaluated at.
struct Bounded {
    max_t: f64,
}
impl OdeSystem for Bounded {
    type Error = Infallible;
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        self.max_t = self.max_t.max(t);
        dy[0] = y[1];
        dy[1] = -y[0] - 10.0 * y[1];
        Ok(())
    }
}

fn run_end<S: OdeSystem>(
    sys: &mut S,
    method: Method,
    t_end: f64,
    y0: &[f64],
    opts: &Options,
) -> Outcome<S::Error> {
    integrate(sys, method, 0.0, t_end, y0, opts, |_, _| {
        ControlFlow::Continue(())
    })
    .unwrap()
}

#[test]
fn robertson_matches_reference_at_t40() {
    // Hairer & Wanner II, §IV.1 (ROBER): y(40) = (0.7158271, 9.185535e-6, 0.2841729); the
    // digits below are a tight-tolerance RODAS4 value (the same as `tests/solvers.rs`),
    // checked here against RODAS4 at rtol 1e-10 as well.
    let reference = [0.7158270687193772, 9.185534764557954e-6, 0.2841637457458565];
    let tight = Options::builder()
        .rtol(1e-10)
        .atol_vector(vec![1e-14, 1e-18, 1e-14])
        .build()
        .unwrap();
    let r = run_end(&mut Robertson, RODAS4, 40.0, &[1.0, 0.0, 0.0], &tight);
    for i in 0..3 {
        assert!((r.y[i] - reference[i]).abs() <= 1e-7 * reference[i]);
    }
    let opts = Options::builder()
        .rtol(1e-6)
        .atol_vector(vec![1e-10, 1e-14, 1e-10])
        .build()
        .unwrap();
    let o = run_end(&mut Robertson, BDF, 40.0, &[1.0, 0.0, 0.0], &opts);
    assert!(o.status.is_completed(), "{:?}", o.status);
    for i in 0..3 {
        // rtol 1e-6 per step; the global error of a dissipative problem stays within a few
        // tolerances: 2e-5 relative.
        let rel = (o.y[i] - r.y[i]).abs() / r.y[i];
        assert!(rel <= 2e-5, "y{i} = {} vs {} (rel {rel:e})", o.y[i], r.y[i]);
    }
    // Mass conservation y₁ + y₂ + y₃ = 1 is linear: BDF keeps it to rounding and Newton error.
    assert!((o.y.iter().sum::<f64>() - 1.0).abs() < 1e-9);
    assert!(o.stats.accepted < 1000, "{:?}", o.stats);
}

#[test]
fn van_der_pol_mu_1000_agrees_with_rodas4_and_reuses_jacobians() {
    let y0 = [2.0, 0.0];
    let t_end = 10.0;
    let tight = Options::builder().rtol(1e-10).atol(1e-12).build().unwrap();
    let reference = run_end(
        &mut VanDerPol {
            mu: 1000.0,
            analytic: true,
        },
        RODAS4,
        t_end,
        &y0,
        &tight,
    );
    let opts = Options::builder().rtol(1e-6).atol(1e-8).build().unwrap();
    for analytic in [true, false] {
        let o = run_end(
            &mut VanDerPol {
                mu: 1000.0,
                analytic,
            },
            BDF,
            t_end,
            &y0,
            &opts,
        );
        assert!(o.status.is_completed());
        // y₁ ≈ 1.9 − O(1) changes slowly here; 1e-4 absolute = 100 rtol of the per-step
        // tolerance, the global-error scale of a run at rtol 1e-6 over ≈ 1 relaxation period.
        assert!(
            (o.y[0] - reference.y[0]).abs() < 1e-4,
            "{} vs {}",
            o.y[0],
            reference.y[0]
        );
        let s = o.stats;
        assert_eq!(s.steps, s.accepted + s.rejected);
        // Jacobian and LU reuse: far fewer than one per step.
        assert!(s.jacobian_evals * 5 < s.accepted, "{s:?}");
        assert!(s.lu_factorizations * 2 < s.accepted, "{s:?}");
        assert!(s.newton_iterations >= s.accepted);
        if analytic {
            assert_eq!(s.jacobian_rhs_evals, 0);
        } else {
            // Dense finite differences: n = 2 evaluations per Jacobian.
            assert_eq!(s.jacobian_rhs_evals, 2 * s.jacobian_evals);
        }
        // At most one evaluation per Newton iteration, besides the Jacobians' and the two of
        // the start (f(t₀, y₀) and the starting-step estimate); no evaluation at the accepted
        // state.
        assert!(
            s.rhs_evals <= s.newton_iterations + s.jacobian_rhs_evals + 2,
            "{s:?}"
        );
    }
}

#[test]
fn stiff_linear_error_is_proportional_to_the_tolerance() {
    let sys = StiffLinear::new();
    let y0 = [2.0, -1.0, 0.5];
    let t_end = 5.0;
    let mut errs = Vec::new();
    for &tol in &[1e-4, 1e-6, 1e-8] {
        let opts = Options::builder().rtol(tol).atol(tol).build().unwrap();
        let mut s = StiffLinear::new();
        let o = run_end(&mut s, BDF, t_end, &y0, &opts);
        assert!(o.status.is_completed());
        let exact = sys.exact(t_end, &y0);
        let err = (0..3)
            .map(|i| (o.y[i] - exact[i]).abs() / (1.0 + exact[i].abs()))
            .fold(0.0, f64::max);
        errs.push((tol, err, o.stats));
    }
    for (tol, err, stats) in &errs {
        // Tolerance proportionality: the global error stays within 30 tolerances.
        assert!(*err < 30.0 * tol, "tol {tol:e}: err {err:e} {stats:?}");
    }
    // And it decreases with the tolerance (at least 10× over the 10⁴ range).
    assert!(errs[2].1 * 10.0 < errs[0].1, "{errs:?}");
    // The stiff modes (10³, 10⁶) do not limit the step: far fewer steps than 10⁶·t_end.
    assert!(errs[1].2.accepted < 2000, "{errs:?}");
}

#[test]
fn order_rises_above_one_on_a_smooth_problem() {
    // A smooth non-stiff oscillator at tight tolerance: order 1 would need ~10⁵ steps.
    let opts = Options::builder().rtol(1e-9).atol(1e-12).build().unwrap();
    let sys = Bounded { max_t: 0.0 };
    let solver = Solver::new(BDF, 2, &opts).unwrap();
    let mut st = solver.init(sys, 0.0, &[1.0, 0.0]).unwrap();
    st.set_stop_time(10.0).unwrap();
    while st.step().unwrap() != StepOk::ReachedStop {}
    let exact = exact_damped(10.0);
    assert!(
        (st.y()[0] - exact[0]).abs() < 1e-7,
        "{} vs {}",
        st.y()[0],
        exact[0]
    );
    // A first-order method at rtol 1e-9 takes ≳ 10⁴ steps; higher orders far fewer.
    assert!(st.stats().accepted < 2000, "{:?}", st.stats());
}

/// y'' + 10y' + y = 0, y(0) = 1, y'(0) = 0: roots r = −5 ± √24.
fn exact_damped(t: f64) -> [f64; 2] {
    let s = 24f64.sqrt();
    let (r1, r2) = (-5.0 + s, -5.0 - s);
    // y = a e^{r1 t} + b e^{r2 t}, a + b = 1, r1 a + r2 b = 0.
    let a = -r2 / (r1 - r2);
    let b = r1 / (r1 - r2);
    [
        a * (r1 * t).exp() + b * (r2 * t).exp(),
        a * r1 * (r1 * t).exp() + b * r2 * (r2 * t).exp(),
    ]
}

#[test]
fn dense_output_is_accurate_inside_every_step() {
    let opts = Options::builder().rtol(1e-8).atol(1e-10).build().unwrap();
    let sys = Bounded { max_t: 0.0 };
    let solver = Solver::new(BDF, 2, &opts).unwrap();
    let mut st = solver.init(sys, 0.0, &[1.0, 0.0]).unwrap();
    st.set_stop_time(8.0).unwrap();
    let mut out = [0.0; 2];
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    loop {
        let r = st.step().unwrap();
        let (a, b) = (st.t_prev(), st.t());
        for q in 0..=4 {
            let tq = a + (b - a) * f64::from(q) / 4.0;
            st.interpolate(tq, &mut out).unwrap();
            let ex = exact_damped(tq);
            worst = worst.max((out[0] - ex[0]).abs());
            checked += 1;
        }
        // The end of the step is the state itself.
        st.interpolate(b, &mut out).unwrap();
        assert_eq!(out[0], st.y()[0]);
        // Outside the step: an error, not an extrapolation.
        assert!(st.interpolate(b + (b - a), &mut out).is_err());
        if r == StepOk::ReachedStop {
            break;
        }
    }
    assert!(checked > 50);
    // Interpolation error of the same order as the step error: within 100 tolerances of the
    // solution's scale 1.
    assert!(worst < 1e-6, "worst interpolation error {worst:e}");
}

#[test]
fn stop_time_is_hit_exactly_and_never_passed() {
    let opts = Options::builder().rtol(1e-6).atol(1e-9).build().unwrap();
    let sys = Bounded { max_t: 0.0 };
    let solver = Solver::new(BDF, 2, &opts).unwrap();
    let mut st = solver.init(sys, 0.0, &[1.0, 0.0]).unwrap();
    for stop in [0.3, 0.3000001, 1.7, 5.0] {
        st.set_stop_time(stop).unwrap();
        loop {
            let r = st.step().unwrap();
            assert!(st.t() <= stop);
            assert!(
                st.system().max_t <= stop,
                "evaluated at {} > {stop}",
                st.system().max_t
            );
            if r == StepOk::ReachedStop {
                break;
            }
        }
        assert_eq!(st.t(), stop);
    }
    let exact = exact_damped(5.0);
    assert!((st.y()[0] - exact[0]).abs() < 1e-5);
}

#[test]
fn restart_at_a_breakpoint_starts_a_fresh_history() {
    let opts = Options::builder().rtol(1e-7).atol(1e-10).build().unwrap();
    let solver = Solver::new(BDF, 1, &opts).unwrap();
    let mut st = solver.init(Switched { after: false }, 0.0, &[1.0]).unwrap();
    st.set_stop_time(1.0).unwrap();
    while st.step().unwrap() != StepOk::ReachedStop {}
    assert_eq!(st.t(), 1.0);
    // Before the switch y tracks cos t with lag (the transient e^{−100t} has died out):
    // y = (10⁴ cos t + 100 sin t)/10001.
    let y1 = st.y()[0];
    let quasi = (1e4 * 1f64.cos() + 100.0 * 1f64.sin()) / 10001.0;
    assert!((y1 - quasi).abs() < 1e-5, "{y1} vs {quasi}");
    st.system_mut().after = true;
    let before = st.stats().steps;
    st.restart(1.0, &[y1], RestartStep::Estimate).unwrap();
    // Only t() is served until the next step.
    let mut out = [0.0];
    assert!(st.interpolate(0.9, &mut out).is_err());
    st.set_stop_time(1.5).unwrap();
    while st.step().unwrap() != StepOk::ReachedStop {}
    assert!(st.stats().steps > before);
    // After the switch y = −1 + (y1 + 1) e^{−100 (t − 1)}.
    let exact = -1.0 + (y1 + 1.0) * (-50f64).exp();
    assert!((st.y()[0] - exact).abs() < 1e-7, "{} vs {exact}", st.y()[0]);
}

#[test]
fn dense_and_sparse_lu_give_the_same_result() {
    let n = 60;
    let y0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).sin()).collect();
    let opts = Options::builder().rtol(1e-7).atol(1e-9).build().unwrap();
    let t_end = 2.0;
    let run = |sparse: bool, pattern: bool| {
        let sys = Chain {
            n,
            pattern: pattern.then(|| SparsityPattern::banded(n, 1, 1)),
        };
        let mut y = y0.clone();
        let stats = if sparse {
            let s = Solver::with_linear_solver(BDF, n, &opts, SparseLu::new()).unwrap();
            let mut st = s.init(sys, 0.0, &y0).unwrap();
            st.set_stop_time(t_end).unwrap();
            while st.step().unwrap() != StepOk::ReachedStop {}
            y.copy_from_slice(st.y());
            *st.stats()
        } else {
            let s = Solver::new(BDF, n, &opts).unwrap();
            let mut st = s.init(sys, 0.0, &y0).unwrap();
            st.set_stop_time(t_end).unwrap();
            while st.step().unwrap() != StepOk::ReachedStop {}
            y.copy_from_slice(st.y());
            *st.stats()
        };
        (y, stats)
    };
    let (yd, sd) = run(false, true);
    let (ys, ss) = run(true, true);
    let (yf, sf) = run(false, false);
    let scale = yd.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for i in 0..n {
        // Same steps, LU results equal to rounding: 1e-9 of the solution scale.
        assert!(
            (yd[i] - ys[i]).abs() <= 1e-9 * scale,
            "{i}: {} vs {}",
            yd[i],
            ys[i]
        );
        // Dense FD (n columns) vs coloured FD (3 colours): the same Jacobian to rounding of
        // the differences; the runs agree to the tolerance.
        assert!(
            (yd[i] - yf[i]).abs() <= 1e-6 * scale,
            "{i}: {} vs {}",
            yd[i],
            yf[i]
        );
    }
    assert_eq!(sd.accepted, ss.accepted);
    // Coloured differences: 3 evaluations per Jacobian instead of n.
    assert_eq!(sd.jacobian_rhs_evals, 3 * sd.jacobian_evals);
    assert_eq!(sf.jacobian_rhs_evals, n as u64 * sf.jacobian_evals);
}

#[test]
fn failing_rhs_and_non_finite_states_are_errors_not_panics() {
    struct Blow;
    impl OdeSystem for Blow {
        type Error = Infallible;
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
            // Finite-time blow-up at t = 1: y' = y², y(0) = 1.
            dy[0] = y[0] * y[0];
            Ok(())
        }
    }
    let opts = Options::builder().rtol(1e-6).atol(1e-9).build().unwrap();
    let o = integrate(&mut Blow, BDF, 0.0, 2.0, &[1.0], &opts, |_, _| {
        ControlFlow::Continue(())
    })
    .unwrap();
    assert!(!o.status.is_completed(), "{:?}", o.status);
    assert!(o.t < 1.0 + 1e-3, "stopped at {}", o.t);
    // Bad input is an error.
    let s = Solver::new(BDF, 2, &opts).unwrap();
    assert!(s.init(Blow, 0.0, &[1.0]).is_err());
    let s = Solver::new(BDF, 1, &opts).unwrap();
    assert!(s.init(Blow, 0.0, &[f64::NAN]).is_err());
}

#[test]
fn max_steps_and_name() {
    assert_eq!(BDF.name(), "bdf");
    let opts = Options::builder()
        .rtol(1e-9)
        .atol(1e-12)
        .max_steps(5)
        .build()
        .unwrap();
    let solver = Solver::new(BDF, 3, &opts).unwrap();
    let mut st = solver.init(Robertson, 0.0, &[1.0, 0.0, 0.0]).unwrap();
    let mut err = None;
    for _ in 0..10 {
        if let Err(e) = st.step() {
            err = Some(e);
            break;
        }
    }
    assert!(matches!(err, Some(StepError::MaxStepsExceeded)), "{err:?}");
}

#[test]
fn frequent_stop_times_do_not_collapse_the_step_size() {
    let opts = Options::builder().rtol(1e-6).atol(1e-9).build().unwrap();
    let steps_with = |stops: &[f64]| {
        let solver = Solver::new(BDF, 2, &opts).unwrap();
        let mut st = solver
            .init(Bounded { max_t: 0.0 }, 0.0, &[1.0, 0.0])
            .unwrap();
        for &stop in stops {
            st.set_stop_time(stop).unwrap();
            while st.step().unwrap() != StepOk::ReachedStop {}
        }
        let exact = exact_damped(10.0);
        assert!((st.y()[0] - exact[0]).abs() < 1e-5);
        st.stats().accepted
    };
    let single = steps_with(&[10.0]);
    let stops: Vec<f64> = (1..=20).map(|k| 0.5 * f64::from(k)).collect();
    let many = steps_with(&stops);
    // Each stop may cost a shortened step, but the step after it starts from the size the
    // controller wanted, not from the shortened one: 141 steps against 102 (deterministic
    // counts); restarting each segment from the shortened step took 164.
    assert!(
        many <= single + 2 * 20,
        "{many} steps with 20 stops vs {single} without"
    );
}
