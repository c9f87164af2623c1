//! Tests of the integrators: closed-form problems, observed orders, dense output, stiffness,
//! non-smooth right-hand sides, clean stops and the coloured finite-difference Jacobian.

mod common;

use common::{Robertson, VanDerPol};
use paboc_ode::*;
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngSeed};
use std::convert::Infallible;
use std::ops::ControlFlow;

const ROS34: Method = Method::Rosenbrock(RosenbrockScheme::Ros34pw2);
const RODAS4: Method = Method::Rosenbrock(RosenbrockScheme::Rodas4);

/// y' = λ y.
struct Decay(f64);
impl OdeSystem for Decay {
    type Error = Infallible;
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = self.0 * y[0];
        Ok(())
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// y₁' = y₂, y₂' = −y₁.
struct Oscillator;
impl OdeSystem for Oscillator {
    type Error = Infallible;
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = y[1];
        dy[1] = -y[0];
        Ok(())
    }
}

/// Non-autonomous y' = λ(y − sin t) + cos t; exact y = sin t + y₀ e^{λt}.
struct Forced(f64);
impl OdeSystem for Forced {
    type Error = Infallible;
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = self.0 * (y[0] - t.sin()) + t.cos();
        Ok(())
    }
}

/// y' = A y with A = P diag(−1, −10⁶) P⁻¹, P = [[1, 1], [1, −1]].
struct StiffLinear;
const STIFF_A: [[f64; 2]; 2] = [
    [-(1.0 + 1e6) / 2.0, (-1.0 + 1e6) / 2.0],
    [(-1.0 + 1e6) / 2.0, -(1.0 + 1e6) / 2.0],
];
impl OdeSystem for StiffLinear {
    type Error = Infallible;
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = STIFF_A[0][0] * y[0] + STIFF_A[0][1] * y[1];
        dy[1] = STIFF_A[1][0] * y[0] + STIFF_A[1][1] * y[1];
        Ok(())
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}
fn stiff_linear_exact(t: f64, y0: [f64; 2]) -> [f64; 2] {
    // Coordinates along the eigenvectors (1, 1) (λ = −1) and (1, −1) (λ = −10⁶).
    let a = 0.5 * (y0[0] + y0[1]) * (-t).exp();
    let b = 0.5 * (y0[0] - y0[1]) * (-1e6 * t).exp();
    [a + b, a - b]
}

/// Sliding-mode-like y' = −sign(y) + 0.3 cos 2t (discontinuous at y = 0).
struct Sliding;
impl OdeSystem for Sliding {
    type Error = Infallible;
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        let s = if y[0] > 0.0 {
            1.0
        } else if y[0] < 0.0 {
            -1.0
        } else {
            0.0
        };
        dy[0] = -s + 0.3 * (2.0 * t).cos();
        Ok(())
    }
}

/// y' = −y, but NaN (or an error) once t > t_bad.
struct BadAfter {
    t_bad: f64,
    fail_with_error: bool,
}
impl OdeSystem for BadAfter {
    type Error = String;
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), String> {
        if t > self.t_bad {
            if self.fail_with_error {
                return Err(format!("model undefined at t = {t}"));
            }
            dy[0] = f64::NAN;
        } else {
            dy[0] = -y[0];
        }
        Ok(())
    }
}

/// Banded nonlinear system fᵢ = −yᵢ³ + Σ_{k=i−l}^{i+u} wᵢₖ sin(yₖ) with its pattern.
struct Banded {
    n: usize,
    lower: usize,
    upper: usize,
    pattern: Option<SparsityPattern>,
}
impl Banded {
    fn new(n: usize, lower: usize, upper: usize, with_pattern: bool) -> Self {
        let pattern = with_pattern.then(|| SparsityPattern::banded(n, lower, upper));
        Self {
            n,
            lower,
            upper,
            pattern,
        }
    }
}
impl OdeSystem for Banded {
    type Error = Infallible;
    fn dim(&self) -> usize {
        self.n
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        for i in 0..self.n {
            let lo = i.saturating_sub(self.lower);
            let hi = (i + self.upper).min(self.n - 1);
            let mut acc = -y[i] * y[i] * y[i];
            for k in lo..=hi {
                let w = 0.1 + ((i * 7 + k * 3) % 11) as f64 / 11.0;
                acc += w * (y[k] + 0.1 * t).sin();
            }
            dy[i] = acc - 2.0 * y[i];
        }
        Ok(())
    }
    fn sparsity(&self) -> Option<&SparsityPattern> {
        self.pattern.as_ref()
    }
}

/// The system of a generic pattern: fᵢ = Σ_{j ∈ row i} cᵢⱼ · tanh(yⱼ + i).
struct Patterned {
    pattern: SparsityPattern,
}
impl OdeSystem for Patterned {
    type Error = Infallible;
    fn dim(&self) -> usize {
        self.pattern.dim()
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy.fill(0.0);
        for j in 0..self.pattern.dim() {
            for &i in self.pattern.column(j) {
                let c = 1.0 + ((i * 13 + j * 5) % 7) as f64;
                dy[i] += c * (y[j] + i as f64 * 0.1).tanh();
            }
        }
        Ok(())
    }
}

fn opts_fixed(h: f64) -> Options {
    fixed_builder(h).build().unwrap()
}

/// Every step accepted (huge tolerances) and h never grows past h: a fixed-step run.
fn fixed_builder(h: f64) -> OptionsBuilder {
    Options::builder().rtol(1e10).atol(1e10).h0(h).h_max(h)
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

/// Least-squares slope of log(err) against log(h).
fn slope(hs: &[f64], errs: &[f64]) -> f64 {
    let xs: Vec<f64> = hs.iter().map(|h| h.ln()).collect();
    let ys: Vec<f64> = errs.iter().map(|e| e.ln()).collect();
    let n = xs.len() as f64;
    let mx = xs.iter().sum::<f64>() / n;
    let my = ys.iter().sum::<f64>() / n;
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
    sxy / sxx
}

fn method_fixed(method: Method, h: f64) -> Method {
    match method {
        Method::Rk4 { .. } => Method::Rk4 { step: h },
        m => m,
    }
}

/// Observed global order on the oscillator over [0, 5] and on y' = −y (and the forced
/// non-autonomous problem for Rosenbrock, which exercises the ∂f/∂t terms).
fn observed_order(method: Method, ns: &[usize]) -> (f64, f64, f64) {
    let t_end = 5.0;
    let mut hs = Vec::new();
    let (mut e_osc, mut e_dec, mut e_forced) = (Vec::new(), Vec::new(), Vec::new());
    for &n in ns {
        let h = t_end / n as f64;
        hs.push(h);
        let m = method_fixed(method, h);
        let o = run_end(&mut Oscillator, m, t_end, &[1.0, 0.0], &opts_fixed(h));
        assert!(o.status.is_completed());
        assert_eq!(o.stats.accepted as usize, n, "{m:?} not a fixed-step run");
        e_osc.push(((o.y[0] - t_end.cos()).powi(2) + (o.y[1] + t_end.sin()).powi(2)).sqrt());
        let o = run_end(&mut Decay(-1.0), m, t_end, &[1.0], &opts_fixed(h));
        e_dec.push((o.y[0] - (-t_end).exp()).abs());
        let o = run_end(&mut Forced(-2.0), m, t_end, &[1.0], &opts_fixed(h));
        e_forced.push((o.y[0] - t_end.sin() - (-2.0 * t_end).exp()).abs());
    }
    (
        slope(&hs, &e_osc),
        slope(&hs, &e_dec),
        slope(&hs, &e_forced),
    )
}

#[test]
fn rk4_observed_order_is_4() {
    let (a, b, c) = observed_order(Method::Rk4 { step: 1.0 }, &[20, 40, 80, 160]);
    assert!(
        (a - 4.0).abs() < 0.2 && (b - 4.0).abs() < 0.2 && (c - 4.0).abs() < 0.2,
        "{a} {b} {c}"
    );
}

#[test]
fn dopri5_observed_order_is_5() {
    let (a, b, c) = observed_order(Method::Dopri5, &[16, 32, 64, 128]);
    assert!(
        (a - 5.0).abs() < 0.35 && (b - 5.0).abs() < 0.35 && (c - 5.0).abs() < 0.35,
        "{a} {b} {c}"
    );
}

#[test]
fn ros34pw2_observed_order_is_3() {
    let (a, b, c) = observed_order(ROS34, &[20, 40, 80, 160]);
    assert!(
        (a - 3.0).abs() < 0.25 && (b - 3.0).abs() < 0.25 && (c - 3.0).abs() < 0.25,
        "{a} {b} {c}"
    );
}

#[test]
fn rodas4_observed_order_is_4() {
    let (a, b, c) = observed_order(RODAS4, &[20, 40, 80, 160]);
    assert!(
        (a - 4.0).abs() < 0.3 && (b - 4.0).abs() < 0.3 && (c - 4.0).abs() < 0.3,
        "{a} {b} {c}"
    );
}

/// ROS34PW2 is a W-method: order 3 even with a Jacobian frozen at t = 0 for the whole run.
#[test]
fn ros34pw2_keeps_order_3_with_a_frozen_jacobian() {
    let t_end = 5.0;
    let mut hs = Vec::new();
    let mut errs = Vec::new();
    let mut errs_rodas = Vec::new();
    for n in [20, 40, 80, 160] {
        let h = t_end / n as f64;
        let o = fixed_builder(h).jacobian_max_age(u32::MAX).build().unwrap();
        hs.push(h);
        // Nonlinear: Van der Pol μ = 1 (the Jacobian changes along the solution).
        let reference = run_end(
            &mut VanDerPol {
                mu: 1.0,
                analytic: true,
            },
            Method::Dopri5,
            t_end,
            &[2.0, 0.0],
            &Options::builder().rtol(1e-13).atol(1e-13).build().unwrap(),
        );
        let out = run_end(
            &mut VanDerPol {
                mu: 1.0,
                analytic: false,
            },
            ROS34,
            t_end,
            &[2.0, 0.0],
            &o,
        );
        assert_eq!(out.stats.jacobian_evals, 1);
        errs.push(
            (out.y[0] - reference.y[0])
                .abs()
                .max((out.y[1] - reference.y[1]).abs()),
        );
        let out = run_end(
            &mut VanDerPol {
                mu: 1.0,
                analytic: false,
            },
            RODAS4,
            t_end,
            &[2.0, 0.0],
            &o,
        );
        errs_rodas.push(
            (out.y[0] - reference.y[0])
                .abs()
                .max((out.y[1] - reference.y[1]).abs()),
        );
    }
    let p = slope(&hs, &errs);
    assert!((p - 3.0).abs() < 0.35, "ROS34PW2 with frozen J: order {p}");
    // RODAS4 is not a W-method: with a frozen Jacobian it loses its order 4.
    let p_rodas = slope(&hs, &errs_rodas);
    assert!(
        p_rodas < 3.5,
        "RODAS4 with frozen J unexpectedly kept order: {p_rodas}"
    );
}

#[test]
fn adaptive_methods_match_closed_forms() {
    let opts = Options::builder().rtol(1e-8).atol(1e-10).build().unwrap();
    for m in [Method::Dopri5, ROS34, RODAS4, Method::Rk4 { step: 1e-3 }] {
        let o = run_end(&mut Decay(-0.7), m, 3.0, &[2.0], &opts);
        assert!(o.status.is_completed());
        assert!(
            (o.y[0] - 2.0 * (-2.1f64).exp()).abs() < 1e-6,
            "{m:?}: {}",
            o.y[0]
        );
        let o = run_end(&mut Oscillator, m, 10.0, &[0.0, 1.0], &opts);
        assert!((o.y[0] - 10f64.sin()).abs() < 2e-6, "{m:?}: {}", o.y[0]);
        assert!((o.y[1] - 10f64.cos()).abs() < 2e-6, "{m:?}: {}", o.y[1]);
        assert_eq!(o.t, 10.0);
    }
}

/// The observer sees exactly t₀ + k·Δt, and the dense output is as accurate as the steps.
#[test]
fn record_grid_is_exact_and_dense_output_is_accurate() {
    let (t0, t_end, dt) = (0.3, 7.3, 0.002);
    for (m, tol) in [
        (Method::Dopri5, 2e-7),
        (ROS34, 2e-6),
        (RODAS4, 2e-6),
        (Method::Rk4 { step: 0.05 }, 1e-5),
        (Method::Rk4 { step: 0.013 }, 1e-6),
    ] {
        let opts = Options::builder()
            .rtol(1e-7)
            .atol(1e-9)
            .record_interval(dt)
            .build()
            .unwrap();
        let mut times = Vec::new();
        let mut worst: f64 = 0.0;
        let out = integrate(&mut Oscillator, m, t0, t_end, &[1.0, 0.0], &opts, |t, y| {
            times.push(t);
            let s = t - t0;
            worst = worst
                .max((y[0] - s.cos()).abs())
                .max((y[1] + s.sin()).abs());
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(out.status.is_completed());
        assert_eq!(times.len(), 3501, "{m:?}");
        for (k, &t) in times.iter().enumerate() {
            assert_eq!(t, (t0 + k as f64 * dt).min(t_end), "{m:?} grid point {k}");
        }
        assert_eq!(*times.last().unwrap(), t_end);
        assert!(worst < tol, "{m:?}: dense output error {worst:e}");
        if !matches!(m, Method::Rk4 { .. }) {
            // Fewer steps than record points: the grid is interpolated, not stepped onto.
            assert!(
                out.stats.accepted < 3500,
                "{m:?}: {} steps",
                out.stats.accepted
            );
        }
    }
}

/// Interpolation error at mid-step points scales like the dense output's order.
#[test]
fn dense_output_order() {
    let t_end = 4.0;
    for (m, min_order) in [
        (Method::Dopri5, 4.3),
        (ROS34, 2.8),
        (RODAS4, 2.8),
        (Method::Rk4 { step: 1.0 }, 3.7),
    ] {
        let mut hs = Vec::new();
        let mut errs = Vec::new();
        for n in [16, 32, 64, 128] {
            let h = t_end / n as f64;
            let o = fixed_builder(h)
                .record_interval(h * 0.37 * 4.0 / 3.0)
                .build()
                .unwrap();
            let mut worst: f64 = 0.0;
            integrate(
                &mut Oscillator,
                method_fixed(m, h),
                0.0,
                t_end,
                &[1.0, 0.0],
                &o,
                |t, y| {
                    worst = worst.max((y[0] - t.cos()).abs());
                    ControlFlow::Continue(())
                },
            )
            .unwrap();
            hs.push(h);
            errs.push(worst);
        }
        let p = slope(&hs, &errs);
        assert!(p > min_order, "{m:?}: dense-output order {p}");
    }
}

#[test]
fn stiff_linear_system_rosenbrock_needs_far_fewer_steps() {
    let y0 = [2.0, 0.0];
    let t_end = 0.2;
    let opts = Options::builder().rtol(1e-6).atol(1e-9).build().unwrap();
    let exact = stiff_linear_exact(t_end, y0);
    let mut steps = Vec::new();
    for m in [Method::Dopri5, ROS34, RODAS4] {
        let o = run_end(&mut StiffLinear, m, t_end, &y0, &opts);
        assert!(o.status.is_completed(), "{m:?}: {:?}", o.status);
        assert!(
            (o.y[0] - exact[0]).abs() < 1e-5 && (o.y[1] - exact[1]).abs() < 1e-5,
            "{m:?}"
        );
        steps.push(o.stats.steps);
    }
    // DP5 is limited by stability (|λ|h ≲ 3.3): ~6·10⁴ steps on [0, 0.2]; the Rosenbrock
    // methods only resolve the initial e^{−10⁶t} transient to the tolerance.
    assert!(steps[0] > 40_000, "DP5 steps {}", steps[0]);
    assert!(
        steps[1] * 100 < steps[0] && steps[2] * 100 < steps[0],
        "steps {steps:?}"
    );
}

#[test]
fn van_der_pol_mu_1000_rosenbrock_vs_dopri5() {
    let y0 = [2.0, 0.0];
    let t_end = 10.0;
    let opts = Options::builder().rtol(1e-6).atol(1e-8).build().unwrap();
    let dp = run_end(
        &mut VanDerPol {
            mu: 1000.0,
            analytic: false,
        },
        Method::Dopri5,
        t_end,
        &y0,
        &opts,
    );
    let ros = run_end(
        &mut VanDerPol {
            mu: 1000.0,
            analytic: false,
        },
        ROS34,
        t_end,
        &y0,
        &opts,
    );
    let rodas = run_end(
        &mut VanDerPol {
            mu: 1000.0,
            analytic: true,
        },
        RODAS4,
        t_end,
        &y0,
        &opts,
    );
    for o in [&dp, &ros, &rodas] {
        assert!(o.status.is_completed());
    }
    assert!(
        (dp.y[0] - rodas.y[0]).abs() < 1e-4,
        "{} vs {}",
        dp.y[0],
        rodas.y[0]
    );
    assert!(
        (ros.y[0] - rodas.y[0]).abs() < 1e-4,
        "{} vs {}",
        ros.y[0],
        rodas.y[0]
    );
    assert!(
        ros.stats.steps * 20 < dp.stats.steps,
        "{:?} vs {:?}",
        ros.stats,
        dp.stats
    );
    assert!(
        rodas.stats.steps * 20 < dp.stats.steps,
        "{:?} vs {:?}",
        rodas.stats,
        dp.stats
    );
    // Analytic Jacobian: no evaluations spent on differences (the system is autonomous).
    assert_eq!(rodas.stats.jacobian_rhs_evals, 0);
    // RODAS4 default: a fresh Jacobian for every accepted step.
    assert_eq!(rodas.stats.jacobian_evals, rodas.stats.accepted);
    // The W-method reuses its Jacobians.
    assert!(
        ros.stats.jacobian_evals * 3 < ros.stats.accepted,
        "{:?}",
        ros.stats
    );
    assert_eq!(ros.stats.jacobian_rhs_evals, 2 * ros.stats.jacobian_evals);
}

#[test]
fn robertson_reference_values() {
    // Reference at t = 40 (Hairer & Wanner II, §IV.1; computed with tight tolerances).
    let reference = [0.7158270687193772, 9.185534764557954e-6, 0.2841637457458565];
    let opts = Options::builder()
        .rtol(1e-8)
        .atol_vector(vec![1e-10, 1e-14, 1e-10])
        .build()
        .unwrap();
    for m in [ROS34, RODAS4] {
        let o = run_end(&mut Robertson, m, 40.0, &[1.0, 0.0, 0.0], &opts);
        assert!(o.status.is_completed());
        for i in 0..3 {
            assert!(
                (o.y[i] - reference[i]).abs() <= 1e-5 * reference[i],
                "{m:?} y{i} = {} vs {}",
                o.y[i],
                reference[i]
            );
        }
        assert!(o.stats.steps < 5000, "{m:?} {:?}", o.stats);
    }
}

/// A discontinuous, sliding-mode right-hand side: every method ends cleanly within the budget.
#[test]
fn sliding_mode_rhs_does_not_hang() {
    let opts = Options::builder()
        .rtol(1e-4)
        .atol(1e-6)
        .max_steps(200_000)
        .build()
        .unwrap();
    for m in [Method::Dopri5, ROS34, RODAS4, Method::Rk4 { step: 1e-3 }] {
        let o = run_end(&mut Sliding, m, 5.0, &[1.0], &opts);
        assert!(
            matches!(
                o.status,
                Status::Completed | Status::MaxStepsExceeded | Status::StepSizeUnderflow { .. }
            ),
            "{m:?}: {:?}",
            o.status
        );
        assert!(o.stats.steps <= 200_000);
        assert!(o.y[0].is_finite());
        if o.status.is_completed() {
            // y reaches 0 at t ≈ 1 and slides: it stays at the switching surface.
            assert!(o.y[0].abs() < 1e-2, "{m:?}: y(5) = {}", o.y[0]);
        }
    }
}

#[test]
fn observer_break_stops_at_the_record_point() {
    for m in [Method::Dopri5, ROS34, RODAS4, Method::Rk4 { step: 0.01 }] {
        let opts = Options::builder().record_interval(0.1).build().unwrap();
        let mut calls = 0;
        let o = integrate(&mut Decay(-1.0), m, 0.0, 10.0, &[1.0], &opts, |t, _| {
            calls += 1;
            if t >= 0.5 {
                ControlFlow::Break(())
            } else {
                ControlFlow::Continue(())
            }
        })
        .unwrap();
        assert_eq!(o.status, Status::Interrupted);
        assert_eq!(calls, 6);
        assert!((o.t - 0.5).abs() < 1e-15, "{m:?} {}", o.t);
        assert!((o.y[0] - (-0.5f64).exp()).abs() < 1e-6);
        // Break at t0 as well.
        let o = integrate(&mut Decay(-1.0), m, 0.0, 10.0, &[1.0], &opts, |_, _| {
            ControlFlow::Break(())
        })
        .unwrap();
        assert_eq!(o.status, Status::Interrupted);
        assert_eq!(o.t, 0.0);
        assert_eq!(o.stats.steps, 0);
    }
}

#[test]
fn nan_in_rhs_stops_cleanly_at_last_finite_time() {
    for m in [Method::Dopri5, ROS34, RODAS4, Method::Rk4 { step: 0.1 }] {
        let opts = Options::builder().record_interval(0.05).build().unwrap();
        let mut last_seen = f64::NEG_INFINITY;
        let mut all_finite = true;
        let mut sys = BadAfter {
            t_bad: 1.0,
            fail_with_error: false,
        };
        let o = integrate(&mut sys, m, 0.0, 3.0, &[1.0], &opts, |t, y| {
            last_seen = t;
            all_finite &= y[0].is_finite();
            ControlFlow::Continue(())
        })
        .unwrap();
        assert!(
            matches!(
                o.status,
                Status::NonFinite | Status::StepSizeUnderflow { .. }
            ),
            "{m:?}: {:?}",
            o.status
        );
        assert!(o.t <= 1.0 && o.t > 0.8, "{m:?}: stopped at {}", o.t);
        assert!(o.y[0].is_finite() && (o.y[0] - (-o.t).exp()).abs() < 1e-5);
        assert!(
            all_finite && last_seen <= o.t && last_seen >= o.t - 0.05 - 1e-12,
            "{m:?} {last_seen}"
        );
        assert!(o.stats.steps < 2000, "{m:?} {:?}", o.stats);
    }
}

#[test]
fn rhs_error_is_reported_with_last_time() {
    for m in [Method::Dopri5, ROS34, Method::Rk4 { step: 0.1 }] {
        let mut sys = BadAfter {
            t_bad: 1.0,
            fail_with_error: true,
        };
        let o = run_end(&mut sys, m, 3.0, &[1.0], &Options::default());
        match &o.status {
            Status::RhsFailed(msg) => assert!(msg.contains("undefined")),
            s => panic!("{m:?}: {s:?}"),
        }
        assert!(o.t <= 1.0 && o.t > 0.0);
    }
}

#[test]
fn max_steps_stops_cleanly() {
    for m in [Method::Dopri5, ROS34, RODAS4, Method::Rk4 { step: 0.01 }] {
        let opts = Options::builder().max_steps(10).build().unwrap();
        let o = run_end(&mut Oscillator, m, 100.0, &[1.0, 0.0], &opts);
        assert_eq!(o.status, Status::MaxStepsExceeded, "{m:?}");
        assert_eq!(o.stats.steps, 10);
        assert!(o.t < 100.0 && o.t > 0.0);
        assert!((o.y[0] - o.t.cos()).abs() < 1e-4);
    }
}

#[test]
fn invalid_setup_is_an_error() {
    assert!(matches!(
        Options::builder().rtol(0.0).build(),
        Err(IntegrateError::InvalidOption { name: "rtol", .. })
    ));
    assert!(Options::builder().atol(-1.0).build().is_err());
    assert!(
        Options::builder()
            .record_interval(f64::NAN)
            .build()
            .is_err()
    );
    assert!(Options::builder().h_max(0.0).build().is_err());
    assert!(Options::builder().max_steps(0).build().is_err());
    assert!(Options::builder().jacobian_max_age(0).build().is_err());
    let o = Options::builder()
        .atol_vector(vec![1e-8; 3])
        .build()
        .unwrap();
    assert!(matches!(
        Solver::new(Method::Dopri5, 2, &o),
        Err(IntegrateError::DimensionMismatch {
            what: "atol",
            expected: 2,
            found: 3
        })
    ));
    assert!(Solver::new(Method::Rk4 { step: 0.0 }, 2, &Options::default()).is_err());
    let ok = Options::default();
    let noop = |_: f64, _: &[f64]| ControlFlow::Continue(());
    assert!(matches!(
        integrate(
            &mut Oscillator,
            Method::Dopri5,
            1.0,
            0.0,
            &[1.0, 0.0],
            &ok,
            noop
        ),
        Err(IntegrateError::InvalidInterval { .. })
    ));
    assert!(matches!(
        integrate(&mut Oscillator, Method::Dopri5, 0.0, 1.0, &[1.0], &ok, noop),
        Err(IntegrateError::DimensionMismatch { what: "y0", .. })
    ));
    assert!(matches!(
        integrate(
            &mut Oscillator,
            Method::Dopri5,
            0.0,
            1.0,
            &[1.0, f64::NAN],
            &ok,
            noop
        ),
        Err(IntegrateError::NonFiniteInitialState { index: 1, .. })
    ));
    // Empty interval: observed once at t0, completed, no steps.
    let mut n = 0;
    let o = integrate(
        &mut Oscillator,
        ROS34,
        2.0,
        2.0,
        &[1.0, 0.0],
        &ok,
        |_, _| {
            n += 1;
            ControlFlow::Continue(())
        },
    )
    .unwrap();
    assert!(o.status.is_completed() && n == 1 && o.stats.steps == 0);
}

#[test]
fn solver_is_reusable_and_deterministic() {
    let opts = Options::builder()
        .rtol(1e-6)
        .record_interval(0.5)
        .build()
        .unwrap();
    let mut solver = Solver::new(ROS34, 2, &opts).unwrap();
    let mut sys = VanDerPol {
        mu: 100.0,
        analytic: false,
    };
    let a = solver
        .run(&mut sys, 0.0, 5.0, &[2.0, 0.0], |_, _| {
            ControlFlow::Continue(())
        })
        .unwrap();
    let b = solver
        .run(&mut sys, 0.0, 5.0, &[2.0, 0.0], |_, _| {
            ControlFlow::Continue(())
        })
        .unwrap();
    assert_eq!(a, b);
}

#[test]
fn dense_lu_solves_with_small_residual() {
    let n = 9;
    let mut jac = Jacobian::zeros(n);
    for i in 0..n {
        for j in 0..n {
            jac.set(i, j, ((i * 31 + j * 17) % 13) as f64 - 6.0);
        }
    }
    let shift = 0.7;
    let mut lu = DenseLu::new();
    lu.factor(&jac, shift).unwrap();
    let b: Vec<f64> = (0..n).map(|i| (i as f64).sin()).collect();
    let mut x = b.clone();
    lu.solve_in_place(&mut x);
    for i in 0..n {
        let mut r = shift * x[i];
        for j in 0..n {
            r -= jac.get(i, j) * x[j];
        }
        assert!((r - b[i]).abs() < 1e-11, "residual {}", r - b[i]);
    }
    // shift·I − J singular: J = shift·I.
    let mut singular = Jacobian::zeros(2);
    singular.set(0, 0, 1.0);
    singular.set(1, 1, 1.0);
    assert!(lu.factor(&singular, 1.0).is_err());
}

#[test]
fn banded_colouring_is_optimal_and_matches_dense_fd() {
    for (lower, upper) in [(0, 0), (1, 1), (2, 1), (0, 3), (4, 2), (5, 5)] {
        let n = 40;
        let pattern = SparsityPattern::banded(n, lower, upper);
        let colouring = pattern.column_colouring();
        assert_eq!(
            colouring.n_colours(),
            lower + upper + 1,
            "band ({lower}, {upper})"
        );
        assert!(colouring.is_valid_for(&pattern));
        let mut sys = Banded::new(n, lower, upper, true);
        let y: Vec<f64> = (0..n).map(|i| 0.3 * (i as f64).cos()).collect();
        let (coloured, evals_c) =
            finite_difference_jacobian(&mut sys, 0.4, &y, Some(&pattern)).unwrap();
        let (dense, evals_d) = finite_difference_jacobian(&mut sys, 0.4, &y, None).unwrap();
        assert_eq!(evals_c as usize, lower + upper + 1);
        assert_eq!(evals_d as usize, n);
        let diff = (coloured.to_dense() - dense.to_dense()).amax();
        assert!(
            diff <= 1e-12,
            "band ({lower}, {upper}): max difference {diff}"
        );
    }
}

/// A coloured run gives the same trajectory as a dense-FD run at a fraction of the Jacobian cost.
#[test]
fn coloured_jacobian_in_a_run() {
    let n = 30;
    let opts = Options::builder().rtol(1e-7).atol(1e-9).build().unwrap();
    let y0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin()).collect();
    let a = run_end(&mut Banded::new(n, 1, 2, true), RODAS4, 3.0, &y0, &opts);
    let b = run_end(&mut Banded::new(n, 1, 2, false), RODAS4, 3.0, &y0, &opts);
    assert!(a.status.is_completed() && b.status.is_completed());
    let d =
        a.y.iter()
            .zip(&b.y)
            .map(|(x, y)| (x - y).abs())
            .fold(0.0, f64::max);
    assert!(d < 1e-6, "{d}");
    // 4 colours + 1 time derivative per Jacobian, against 30 + 1.
    assert_eq!(a.stats.jacobian_rhs_evals, 5 * a.stats.jacobian_evals);
    assert_eq!(b.stats.jacobian_rhs_evals, 31 * b.stats.jacobian_evals);
}

fn pattern_strategy() -> impl Strategy<Value = SparsityPattern> {
    (2usize..25).prop_flat_map(|n| {
        proptest::collection::vec((0..n, 0..n), 0..(3 * n)).prop_map(move |mut entries| {
            // Keep the diagonal so every column has an entry.
            entries.extend((0..n).map(|i| (i, i)));
            SparsityPattern::from_entries(n, entries).unwrap()
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(0x5eed_1e7e),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/integrate.txt",
        ))),
        ..ProptestConfig::default()
    })]

    /// The greedy colouring is a valid CPR partition, needs at least as many colours as the
    /// densest row, and the coloured finite-difference Jacobian equals the dense one.
    #[test]
    fn colouring_valid_and_fd_exact(pattern in pattern_strategy()) {
        let colouring = pattern.column_colouring();
        prop_assert!(colouring.is_valid_for(&pattern));
        let n = pattern.dim();
        let mut row_count = vec![0usize; n];
        for j in 0..n {
            for &i in pattern.column(j) {
                row_count[i] += 1;
            }
        }
        let max_row = row_count.iter().copied().max().unwrap_or(0);
        prop_assert!(colouring.n_colours() >= max_row);
        let mut sys = Patterned { pattern: pattern.clone() };
        let y: Vec<f64> = (0..n).map(|i| 0.2 * i as f64 - 1.0).collect();
        let (c, _) = finite_difference_jacobian(&mut sys, 0.0, &y, Some(&pattern)).unwrap();
        let (d, _) = finite_difference_jacobian(&mut sys, 0.0, &y, None).unwrap();
        let diff = (c.to_dense() - d.to_dense()).amax();
        prop_assert!(diff <= 1e-12, "difference {}", diff);
    }
}

#[test]
fn sparsity_rejects_out_of_range_entries() {
    assert!(matches!(
        SparsityPattern::from_entries(3, [(0, 0), (3, 1)]),
        Err(IntegrateError::InvalidSparsity { .. })
    ));
    let p = SparsityPattern::from_entries(3, [(2, 0), (0, 0), (2, 0)]).unwrap();
    assert_eq!(p.column(0), &[0, 2]);
    assert_eq!(p.nnz(), 2);
    assert_eq!(SparsityPattern::dense(4).column_colouring().n_colours(), 4);
}

/// y' = y², y(0) = 1 blows up at t = 1: the adaptive methods stop cleanly just before it.
struct BlowUp;
impl OdeSystem for BlowUp {
    type Error = Infallible;
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = y[0] * y[0];
        Ok(())
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

#[test]
fn finite_time_blow_up_stops_cleanly() {
    for m in [Method::Dopri5, ROS34, RODAS4] {
        let o = run_end(&mut BlowUp, m, 2.0, &[1.0], &Options::default());
        assert!(
            matches!(
                o.status,
                Status::StepSizeUnderflow { .. } | Status::NonFinite
            ),
            "{m:?}: {:?}",
            o.status
        );
        // Near the pole the numerical solution lags or leads by the global error (~1e-7 in t).
        assert!(
            (o.t - 1.0).abs() < 1e-3,
            "{m:?}: t = {} {:?}",
            o.t,
            o.status
        );
        assert!(o.y[0].is_finite() && o.y[0] > 1e3);
        assert!(o.stats.steps < 100_000, "{m:?}: {:?}", o.stats);
    }
}

/// Deterministic values in [−1, 1) (64-bit LCG, Knuth's MMIX constants).
fn lcg_values(n: usize, seed: u64) -> Vec<f64> {
    let mut s = seed;
    (0..n)
        .map(|_| {
            s = s
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (s >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        })
        .collect()
}

/// The sparse LU solves `(shift·I − J)x = b` on random sparse patterns (with and without
/// structural diagonal entries) with a relative residual ≤ 1e-12·n, like the dense LU.
#[test]
fn sparse_lu_matches_dense_lu() {
    for (k, n) in [1usize, 2, 7, 40, 150].into_iter().enumerate() {
        let vals = lcg_values(4 * n + 8, 7 + k as u64);
        let mut entries: Vec<(usize, usize)> = (0..3 * n)
            .map(|q| {
                (
                    ((vals[q % vals.len()] + 1.0) * 0.5 * n as f64) as usize % n,
                    (q * 7 + 3) % n,
                )
            })
            .collect();
        // Some diagonal entries structurally present, others only added by the shift.
        entries.extend((0..n).step_by(2).map(|i| (i, i)));
        let pattern = SparsityPattern::from_entries(n, entries).unwrap();
        let mut sparse = Jacobian::sparse(&pattern);
        let mut dense = Jacobian::zeros(n);
        let mut q = 0;
        for c in 0..n {
            for &r in pattern.column(c) {
                let v = vals[q % vals.len()] * 3.0;
                q += 1;
                sparse.set(r, c, v);
                dense.set(r, c, v);
            }
        }
        assert!(!sparse.outside_pattern());
        assert_eq!(sparse.to_dense(), dense.to_dense());
        let shift = 5.0 + n as f64 * 0.1;
        let mut slu = SparseLu::new();
        let mut dlu = DenseLu::new();
        slu.factor(&sparse, shift).unwrap();
        dlu.factor(&dense, shift).unwrap();
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.5).collect();
        let (mut xs, mut xd) = (b.clone(), b.clone());
        slu.solve_in_place(&mut xs);
        dlu.solve_in_place(&mut xd);
        let bn = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let m = dense.to_dense();
        for i in 0..n {
            let mut r = shift * xs[i];
            for j in 0..n {
                r -= m[(i, j)] * xs[j];
            }
            assert!(
                (r - b[i]).abs() <= 1e-12 * n as f64 * bn.max(1.0),
                "n = {n}: residual {} at row {i}",
                r - b[i]
            );
            assert!((xs[i] - xd[i]).abs() <= 1e-10 * (1.0 + xd[i].abs()));
        }
        // Refactoring with new values reuses the structure.
        sparse.fill_zero();
        slu.factor(&sparse, 2.0).unwrap();
        let mut x = b.clone();
        slu.solve_in_place(&mut x);
        for i in 0..n {
            assert!((x[i] - b[i] / 2.0).abs() <= 1e-14 * (1.0 + b[i].abs()));
        }
    }
}

#[test]
fn sparse_lu_reports_singular_and_out_of_pattern_writes() {
    let pattern = SparsityPattern::from_entries(2, [(0, 0), (1, 1)]).unwrap();
    let mut jac = Jacobian::sparse(&pattern);
    jac.set(0, 0, 1.0);
    jac.set(1, 1, 1.0);
    let mut lu = SparseLu::new();
    assert!(lu.factor(&jac, 1.0).is_err(), "shift·I − J = 0 is singular");
    jac.set(0, 1, 0.0);
    assert!(
        !jac.outside_pattern(),
        "a zero outside the pattern is harmless"
    );
    jac.set(0, 1, 2.0);
    assert!(jac.outside_pattern());
    assert_eq!(jac.get(0, 1), 0.0);
    jac.fill_zero();
    assert!(!jac.outside_pattern());
    let mut nan = Jacobian::sparse(&pattern);
    nan.set(1, 1, f64::NAN);
    assert!(lu.factor(&nan, 1.0).is_err());
}

/// A stiff banded system of 600 unknowns: the Rosenbrock run with the sparse LU (sparse
/// Jacobian storage, coloured differences) follows the dense-LU run to 1e-9, and AutoLu
/// picks the sparse LU at this size.
#[test]
fn rosenbrock_with_sparse_lu_matches_dense() {
    let n = 600;
    assert!(matches!(AutoLu::for_dim(n), AutoLu::Sparse(_)));
    assert!(matches!(AutoLu::for_dim(46), AutoLu::Dense(_)));
    let opts = Options::builder().rtol(1e-8).atol(1e-10).build().unwrap();
    let y0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
    for m in [ROS34, RODAS4] {
        let mut sparse = Solver::with_linear_solver(m, n, &opts, SparseLu::new()).unwrap();
        let mut dense = Solver::new(m, n, &opts).unwrap();
        let a = sparse
            .run(&mut Banded::new(n, 2, 1, true), 0.0, 1.0, &y0, |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        let b = dense
            .run(&mut Banded::new(n, 2, 1, true), 0.0, 1.0, &y0, |_, _| {
                ControlFlow::Continue(())
            })
            .unwrap();
        assert!(a.status.is_completed() && b.status.is_completed());
        assert_eq!(a.stats.accepted, b.stats.accepted);
        let d =
            a.y.iter()
                .zip(&b.y)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
        assert!(d < 1e-9, "{m:?}: {d}");
    }
}

/// Max-norm residual of `(shift·I − J)x = b` relative to `‖shift·I − J‖∞·‖x‖∞ + ‖b‖∞`
/// (scale-free: the same verdict on a rescaled system).
fn relative_residual(jac: &Jacobian, shift: f64, x: &[f64], b: &[f64]) -> f64 {
    let n = x.len();
    let (mut worst, mut anorm) = (0.0_f64, 0.0_f64);
    for i in 0..n {
        let mut r = shift * x[i] - b[i];
        let mut row = 0.0;
        for j in 0..n {
            let a = if i == j { shift } else { 0.0 } - jac.get(i, j);
            row += a.abs();
            r -= jac.get(i, j) * x[j];
        }
        anorm = anorm.max(row);
        worst = worst.max(r.abs());
    }
    let xn = x.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let bn = b.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    worst / (anorm * xn + bn)
}

/// A sparse J with a strong shift takes DenseLu's static-pattern path (diagonal pivots on
/// the filled pattern) and solves to rounding; a zero diagonal makes the threshold test
/// reject the pattern's pivot, and the pivoting elimination still solves it; a Jacobian
/// with a non-zero outside the pattern widens the pattern instead of being truncated.
#[test]
fn dense_lu_static_pattern_path_matches_partial_pivoting() {
    let n = 30;
    let mut jac = Jacobian::zeros(n);
    for i in 0..n {
        jac.set(i, i, -1.0 - i as f64 * 0.1);
        jac.set(i, (i * 7 + 3) % n, 0.4);
        jac.set((i * 11 + 5) % n, i, -0.3);
    }
    let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin() + 0.5).collect();
    let mut lu = DenseLu::new();
    lu.factor(&jac, 2.0).unwrap();
    let mut x = b.clone();
    lu.solve_in_place(&mut x);
    assert_eq!(lu.fixed_pattern_stats(), (1, 0));
    assert!(relative_residual(&jac, 2.0, &x, &b) < 1e-15 * n as f64);

    // A new entry outside the first pattern: widened, still exact.
    jac.set(0, n - 1, 5.0);
    jac.set(n - 1, 0, -5.0);
    lu.factor(&jac, 2.0).unwrap();
    let mut x = b.clone();
    lu.solve_in_place(&mut x);
    assert_eq!(lu.fixed_pattern_stats(), (2, 0));
    assert!(relative_residual(&jac, 2.0, &x, &b) < 1e-15 * n as f64);

    // shift·I − J with a zero diagonal entry: the diagonal pivot is rejected, partial
    // pivoting takes over and the solution is as accurate.
    let shift = 1.0;
    jac.set(4, 4, shift);
    jac.set(9, 4, 2.0);
    lu.factor(&jac, shift).unwrap();
    let mut x = b.clone();
    lu.solve_in_place(&mut x);
    assert_eq!(lu.fixed_pattern_stats(), (3, 1));
    assert!(relative_residual(&jac, shift, &x, &b) < 1e-15 * n as f64);
}

/// Pivots rejected again and again (here every time) switch the static path off: after 16
/// rejections the factorisations go straight to partial pivoting.
#[test]
fn dense_lu_static_pattern_path_turns_off_after_repeated_rejections() {
    let n = 20;
    let mut jac = Jacobian::zeros(n);
    for i in 0..n {
        jac.set(i, i, -1.0);
    }
    jac.set(3, 3, 1.0); // shift·I − J has a zero at (3, 3) for shift = 1
    jac.set(7, 3, 1.0);
    jac.set(3, 7, 1.0);
    let b: Vec<f64> = (0..n).map(|i| i as f64 - 4.0).collect();
    let mut lu = DenseLu::new();
    for _ in 0..30 {
        lu.factor(&jac, 1.0).unwrap();
        let mut x = b.clone();
        lu.solve_in_place(&mut x);
        assert!(relative_residual(&jac, 1.0, &x, &b) < 1e-15 * n as f64);
    }
    assert_eq!(lu.fixed_pattern_stats(), (16, 16));
}

/// A Jacobian whose elimination fills more than half the matrix never uses the static path
/// (there is nothing to gain), and the result is the partial-pivoting one.
#[test]
fn dense_lu_static_pattern_path_is_off_for_dense_fill() {
    let n = 12;
    let mut jac = Jacobian::zeros(n);
    for i in 0..n {
        for j in 0..n {
            jac.set(i, j, ((i * 31 + j * 17) % 13) as f64 - 6.0);
        }
    }
    let b: Vec<f64> = (0..n).map(|i| (i as f64).cos()).collect();
    let mut lu = DenseLu::new();
    lu.factor(&jac, 50.0).unwrap();
    let mut x = b.clone();
    lu.solve_in_place(&mut x);
    assert_eq!(lu.fixed_pattern_stats(), (0, 0));
    assert!(relative_residual(&jac, 50.0, &x, &b) < 1e-15 * n as f64);
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 96,
        rng_seed: RngSeed::Fixed(0x1u64 << 40 | 0x5a7c),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]
    /// Random sparse J (2 ≤ n ≤ 40, up to 3n entries with magnitudes over 6 decades, a
    /// shift over 5 decades, so the static-pattern path runs, is rejected or is off):
    /// DenseLu's solution has a relative residual at rounding level whichever path it
    /// took, and rescaling J and the shift together by 10^s gives the same verdict.
    #[test]
    fn dense_lu_solves_random_sparse_systems(
        (n, entries) in (2usize..40).prop_flat_map(|n| (
            Just(n),
            proptest::collection::vec((0..n, 0..n, -3.0f64..3.0, -1.0f64..1.0), 0..3 * n),
        )),
        log_shift in -2.0f64..3.0,
        scale in -8i32..8,
    ) {
        let s = 10f64.powi(scale);
        let mut jac = Jacobian::zeros(n);
        for &(i, j, e, v) in &entries {
            jac.set(i, j, s * v * 10f64.powf(e));
        }
        let shift = s * 10f64.powf(log_shift);
        let b: Vec<f64> = (0..n).map(|i| (i as f64 * 0.61).sin() + 0.2).collect();
        let mut lu = DenseLu::new();
        if lu.factor(&jac, shift).is_ok() {
            let mut x = b.clone();
            lu.solve_in_place(&mut x);
            if x.iter().all(|v| v.is_finite()) {
                let r = relative_residual(&jac, shift, &x, &b);
                // Backward error of LU with threshold 0.1 / partial pivoting, with room for
                // the growth factor of these small systems.
                prop_assert!(r < 1e-12 * n as f64, "relative residual {r:e}, stats {:?}", lu.fixed_pattern_stats());
            }
        }
    }
}
