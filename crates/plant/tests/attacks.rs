//! Attack classes against hand-computed values (before, at and after onset,
//! at end), the paper's attack on follower 1, overflow behaviour, random-walk
//! determinism and continuity, hints and validation.

use paboc_plant::{
    Attack, AttackSignal, AttackSum, BoundedDerivative, ConstantBias, EuFdi, PlantError,
    Polynomial, Ramp, RandomWalk, SignSwitch, Sinusoid, SuperExponential, TimeOrigin, Window,
};

fn w(onset: f64, end: Option<f64>) -> Window {
    Window::new(onset, end).unwrap()
}

fn eval<A: Attack>(a: &A, t: f64) -> Vec<f64> {
    let mut out = vec![f64::NAN; a.dim()];
    a.eval(t, &mut out);
    out
}

fn assert_close(got: &[f64], want: &[f64], rel: f64) {
    assert_eq!(got.len(), want.len());
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        assert!(
            (g - w).abs() <= rel * w.abs().max(1.0),
            "entry {i}: got {g}, want {w}"
        );
    }
}

/// The paper's actuator attack on follower 1: γ = (2.3e^{0.12t}, −1.7e^{0.27t}) from 8 s.
fn paper_attack_1() -> EuFdi {
    EuFdi::new(
        vec![2.3, -1.7],
        vec![0.12, 0.27],
        Window::from_onset(8.0).unwrap(),
    )
    .unwrap()
}

/// Values below computed independently (Python, math.exp):
/// 2.3e^{0.96}, −1.7e^{2.16}, 2.3e^{1.2}, −1.7e^{2.7}.
#[test]
fn paper_attack_on_follower_1() {
    let g = paper_attack_1();
    assert_eq!(g.time_origin(), TimeOrigin::Absolute);
    assert_eq!(eval(&g, 7.99), vec![0.0, 0.0]);
    assert_close(
        &eval(&g, 8.0),
        &[6.006901888873171, -14.740934019387876],
        1e-14,
    );
    assert_close(
        &eval(&g, 10.0),
        &[7.636268922294058, -25.295543932283824],
        1e-14,
    );
    // Onset origin: exp(κ(t − 8)), continuous-in-exponent variant.
    let g = g.with_time_origin(TimeOrigin::Onset);
    assert_close(&eval(&g, 8.0), &[2.3, -1.7], 1e-15);
    assert_close(
        &eval(&g, 10.0),
        &[2.9238730457392306, -2.9172116657142593],
        1e-14,
    );
    assert_eq!(eval(&g, 7.99), vec![0.0, 0.0]);
}

#[test]
fn eu_fdi_end_time_and_breakpoints() {
    let g = EuFdi::new(vec![1.0], vec![0.5], w(2.0, Some(4.0))).unwrap();
    assert_eq!(eval(&g, 1.999), vec![0.0]);
    assert_close(&eval(&g, 2.0), &[1f64.exp()], 1e-15);
    assert_close(&eval(&g, 3.999), &[(0.5f64 * 3.999).exp()], 1e-15);
    assert_eq!(eval(&g, 4.0), vec![0.0]); // end is exclusive
    assert_eq!(eval(&g, 10.0), vec![0.0]);
    assert_eq!(g.next_breakpoint(0.0), Some(2.0));
    assert_eq!(g.next_breakpoint(2.0), Some(4.0));
    assert_eq!(g.next_breakpoint(4.0), None);
}

#[test]
fn eu_fdi_overflow_only_when_unrepresentable() {
    let big_t = w(0.0, None);
    // 1e-10·e^{710} ≈ 2.234e298 is representable though e^{710} is not.
    let g = EuFdi::new(vec![1e-10, -1e-10], vec![1.0, 1.0], big_t).unwrap();
    assert_close(
        &eval(&g, 710.0),
        &[2.2339947661616702e298, -2.2339947661616702e298],
        1e-12,
    );
    // 2·e^{710} > f64::MAX: ±inf.
    let g = EuFdi::new(vec![2.0, -2.0], vec![1.0, 1.0], big_t).unwrap();
    assert_eq!(eval(&g, 710.0), vec![f64::INFINITY, f64::NEG_INFINITY]);
    // 1e300·e^{−800} ≈ 3.668e−48 although e^{−800} underflows to 0.
    let g = EuFdi::new(vec![1e300], vec![-1.0], big_t).unwrap();
    assert_close(&eval(&g, 800.0), &[3.6678745841776004e-48], 1e-12);
    // k = 0 stays exactly 0 even where exp overflows (no 0·inf = NaN).
    let g = EuFdi::new(vec![0.0], vec![1.0], big_t).unwrap();
    assert_eq!(eval(&g, 1e6), vec![0.0]);
    // NaN time is outside every window.
    assert_eq!(eval(&g, f64::NAN), vec![0.0]);
}

#[test]
fn constant_bias() {
    let g = ConstantBias::new(vec![1.5, -2.0], w(1.0, Some(3.0))).unwrap();
    assert_eq!(eval(&g, 0.5), vec![0.0, 0.0]);
    assert_eq!(eval(&g, 1.0), vec![1.5, -2.0]);
    assert_eq!(eval(&g, 2.9), vec![1.5, -2.0]);
    assert_eq!(eval(&g, 3.0), vec![0.0, 0.0]);
}

#[test]
fn ramp() {
    let g = Ramp::new(vec![2.0, -0.5], w(1.0, Some(5.0))).unwrap();
    assert_eq!(eval(&g, 0.0), vec![0.0, 0.0]);
    assert_eq!(eval(&g, 1.0), vec![0.0, 0.0]);
    assert_close(&eval(&g, 3.5), &[5.0, -1.25], 1e-15);
    assert_eq!(eval(&g, 5.0), vec![0.0, 0.0]);
}

#[test]
fn polynomial() {
    // c = [1, −2, 0.5] (τ = t − 2) and [0, 0, 0, 1] (τ³), and the zero polynomial.
    let g = Polynomial::new(
        vec![vec![1.0, -2.0, 0.5], vec![0.0, 0.0, 0.0, 1.0], vec![]],
        w(2.0, Some(10.0)),
    )
    .unwrap();
    assert_eq!(eval(&g, 1.99), vec![0.0, 0.0, 0.0]);
    assert_close(&eval(&g, 2.0), &[1.0, 0.0, 0.0], 0.0); // jumps by c₀ at onset
    // τ = 2: 1 − 4 + 2 = −1; τ³ = 8.
    assert_close(&eval(&g, 4.0), &[-1.0, 8.0, 0.0], 1e-15);
    assert_eq!(eval(&g, 10.0), vec![0.0, 0.0, 0.0]);
}

#[test]
fn sinusoid() {
    let g = Sinusoid::new(vec![2.0], vec![3.0], vec![0.5], w(0.5, Some(2.0))).unwrap();
    assert_eq!(eval(&g, 0.49), vec![0.0]);
    // Absolute time (default): 2 sin(3·1 + 0.5) = 2 sin(3.5).
    assert_close(&eval(&g, 1.0), &[-0.7015664553792397], 1e-14);
    assert_eq!(eval(&g, 2.0), vec![0.0]);
    // Onset origin: at onset the value is 2 sin(0.5).
    let g = g.with_time_origin(TimeOrigin::Onset);
    assert_close(&eval(&g, 0.5), &[2.0 * 0.5f64.sin()], 1e-15);
}

#[test]
fn bounded_derivative() {
    // a·ω = 2·0.5 = 1 ≤ 1: accepted; f(τ) = 2 sin(0.5 τ) from onset 1.
    let g =
        BoundedDerivative::new(vec![2.0, -1.0], vec![0.5, 1.0], 1.0, w(1.0, Some(20.0))).unwrap();
    assert_eq!(eval(&g, 0.99), vec![0.0, 0.0]);
    assert_eq!(eval(&g, 1.0), vec![0.0, 0.0]); // continuous at onset
    let pi = std::f64::consts::PI;
    assert_close(&eval(&g, 1.0 + pi), &[2.0, -pi.sin()], 1e-15);
    assert_eq!(eval(&g, 20.0), vec![0.0, 0.0]);
    // Rate check by finite differences over the window.
    let h = 1e-4;
    for k in 0..1000 {
        let t = 1.0 + 0.019 * k as f64;
        let (a, b) = (eval(&g, t), eval(&g, t + h));
        for j in 0..2 {
            assert!(((b[j] - a[j]) / h).abs() <= 1.0 + 1e-6);
        }
    }
    let e = BoundedDerivative::new(vec![1.0, 3.0], vec![1.0, 1.0], 2.0, w(0.0, None)).unwrap_err();
    assert!(matches!(
        e,
        PlantError::RateBoundExceeded { component: 1, .. }
    ));
}

#[test]
fn super_exponential() {
    let g = SuperExponential::new(vec![0.5], vec![0.1], w(1.0, Some(5.0))).unwrap();
    assert_eq!(eval(&g, 0.9), vec![0.0]);
    // Absolute: 0.5·exp(0.1·3²) = 0.5e^{0.9}.
    assert_close(&eval(&g, 3.0), &[1.229801555578475], 1e-14);
    assert_eq!(eval(&g, 5.0), vec![0.0]);
    let g = g.with_time_origin(TimeOrigin::Onset);
    assert_close(&eval(&g, 1.0), &[0.5], 0.0);
    // Onset: τ = 2, 0.5e^{0.4}.
    assert_close(&eval(&g, 3.0), &[0.5 * 0.4f64.exp()], 1e-15);
    // Outgrows every exponential: 1e-300·e^{t²} overflows near t = 36.
    let g = SuperExponential::new(vec![1e-300], vec![1.0], w(0.0, None)).unwrap();
    assert!(eval(&g, 30.0)[0].is_finite());
    assert_eq!(eval(&g, 40.0), vec![f64::INFINITY]);
}

#[test]
fn sign_switch() {
    let inner: AttackSignal = ConstantBias::new(vec![3.0], w(0.0, None)).unwrap().into();
    let g = SignSwitch::new(inner, 2.0, 0.5, w(1.0, Some(6.0))).unwrap();
    assert_eq!(eval(&g, 0.5), vec![0.0]);
    assert_eq!(eval(&g, 1.0), vec![3.0]);
    assert_eq!(eval(&g, 1.99), vec![3.0]);
    assert_eq!(eval(&g, 2.0), vec![-3.0]);
    assert_eq!(eval(&g, 2.99), vec![-3.0]);
    assert_eq!(eval(&g, 3.0), vec![3.0]);
    assert_eq!(eval(&g, 6.0), vec![0.0]);
    assert_eq!(g.next_breakpoint(0.0), Some(1.0));
    assert_eq!(g.next_breakpoint(1.0), Some(2.0));
    assert_eq!(g.next_breakpoint(2.5), Some(3.0));
    assert_eq!(g.next_breakpoint(5.5), Some(6.0));
    assert!(matches!(
        SignSwitch::new(AttackSignal::Zero(1), 1.0, 1.0, w(0.0, None)),
        Err(PlantError::InvalidParameter { what: "duty", .. })
    ));
}

#[test]
fn sums_and_zero() {
    let a: AttackSignal = Ramp::new(vec![1.0, 1.0], w(0.0, None)).unwrap().into();
    let b: AttackSignal = ConstantBias::new(vec![-1.0, 2.0], w(2.0, Some(3.0)))
        .unwrap()
        .into();
    let s = AttackSum::new(vec![a, b, AttackSignal::Zero(2)]).unwrap();
    assert_close(&eval(&s, 1.0), &[1.0, 1.0], 0.0);
    assert_close(&eval(&s, 2.5), &[1.5, 4.5], 1e-15);
    assert_eq!(s.next_breakpoint(0.5), Some(2.0));
    assert_eq!(s.next_breakpoint(2.0), Some(3.0));
    assert_eq!(s.next_breakpoint(3.0), None);
    let e = AttackSum::new(vec![AttackSignal::Zero(2), AttackSignal::Zero(3)]).unwrap_err();
    assert!(matches!(
        e,
        PlantError::Dimension {
            expected: 2,
            got: 3,
            ..
        }
    ));
    assert!(matches!(
        AttackSum::new(vec![]),
        Err(PlantError::EmptyAttack { .. })
    ));
    // Box<dyn Attack> works too.
    let boxed: Vec<Box<dyn Attack>> = vec![Box::new(s), Box::new(AttackSignal::Zero(2))];
    assert_close(&eval(&boxed[0], 2.5), &[1.5, 4.5], 1e-15);
    assert_eq!(eval(&boxed[1], 2.5), vec![0.0, 0.0]);
}

fn walk(seed: u64) -> RandomWalk {
    RandomWalk::new(vec![1.0, 0.2], 0.01, Some(20.0), seed, w(5.0, None)).unwrap()
}

#[test]
fn random_walk_determinism() {
    let (a, b, c) = (walk(7), walk(7), walk(8));
    assert_eq!(a, b);
    let mut differ = 0;
    for k in 0..2000 {
        let t = 5.0 + 0.0077 * k as f64;
        assert_eq!(eval(&a, t), eval(&b, t), "same seed, t = {t}");
        if eval(&a, t) != eval(&c, t) {
            differ += 1;
        }
    }
    assert!(
        differ > 1990,
        "different seeds agree at {} points",
        2000 - differ
    );
    // Pure function of t: order of evaluation does not matter.
    let x1 = eval(&a, 12.345);
    let _ = eval(&a, 6.0);
    assert_eq!(eval(&a, 12.345), x1);
}

#[test]
fn random_walk_values_and_continuity() {
    let g = walk(3);
    // Grid [5, 20], step 0.01: 1501 nodes.
    assert_eq!(g.n_nodes(), 1501);
    assert_eq!(eval(&g, 4.999), vec![0.0, 0.0]);
    assert_eq!(eval(&g, 5.0), vec![0.0, 0.0]);
    // Held beyond the grid (the window has no end).
    assert_eq!(eval(&g, 25.0), eval(&g, 20.0));
    // Continuity: on a linear interpolant |W(t+δ) − W(t)| ≤ max node jump·δ/h.
    let h = g.step();
    // The increments W(tₖ₊₁) − W(tₖ) over 1500 grid steps from t = 5.
    let increments: Vec<[f64; 2]> = (0..1500)
        .map(|k| {
            let (a, b) = (
                eval(&g, 5.0 + k as f64 * h),
                eval(&g, 5.0 + (k + 1) as f64 * h),
            );
            [b[0] - a[0], b[1] - a[1]]
        })
        .collect();
    let mut max_jump = [0.0f64; 2];
    for d in &increments {
        for j in 0..2 {
            max_jump[j] = max_jump[j].max(d[j].abs());
        }
    }
    let delta = 1e-7;
    for k in 0..3000 {
        let t = 5.0 + 0.005 * k as f64 + 0.0013;
        let (a, b) = (eval(&g, t), eval(&g, t + delta));
        for j in 0..2 {
            assert!((b[j] - a[j]).abs() <= max_jump[j] * delta / h * (1.0 + 1e-6) + 1e-15);
        }
    }
    // Increment statistics: σ√h per step (1500 samples: ±~4% standard error).
    let mut s2 = [0.0; 2];
    for d in &increments {
        for j in 0..2 {
            s2[j] += d[j].powi(2);
        }
    }
    let std = [(s2[0] / 1500.0).sqrt(), (s2[1] / 1500.0).sqrt()];
    assert!((std[0] / (1.0 * h.sqrt()) - 1.0).abs() < 0.15, "{std:?}");
    assert!((std[1] / (0.2 * h.sqrt()) - 1.0).abs() < 0.15, "{std:?}");
}

#[test]
fn random_walk_validation() {
    assert!(matches!(
        RandomWalk::new(vec![1.0], 0.1, None, 0, w(0.0, None)),
        Err(PlantError::MissingHorizon)
    ));
    assert!(matches!(
        RandomWalk::new(vec![1.0], 0.0, Some(1.0), 0, w(0.0, None)),
        Err(PlantError::InvalidParameter { what: "step", .. })
    ));
    assert!(matches!(
        RandomWalk::new(vec![-1.0], 0.1, Some(1.0), 0, w(0.0, None)),
        Err(PlantError::InvalidParameter { what: "sigma", .. })
    ));
    assert!(matches!(
        RandomWalk::new(vec![1.0], 1e-9, Some(100.0), 0, w(0.0, None)),
        Err(PlantError::TooManyNodes { .. })
    ));
    // End of the window bounds the grid when no horizon is given.
    let g = RandomWalk::new(vec![1.0], 0.5, None, 0, w(1.0, Some(3.0))).unwrap();
    assert_eq!(g.n_nodes(), 5);
    assert_eq!(eval(&g, 3.0), vec![0.0]);
}

#[test]
fn validation_errors() {
    assert!(matches!(
        Window::new(2.0, Some(2.0)),
        Err(PlantError::InvalidWindow { .. })
    ));
    assert!(matches!(
        Window::new(f64::NAN, None),
        Err(PlantError::InvalidWindow { .. })
    ));
    assert!(matches!(
        Window::new(0.0, Some(f64::INFINITY)),
        Err(PlantError::InvalidWindow { .. })
    ));
    let win = w(0.0, None);
    assert!(matches!(
        EuFdi::new(vec![1.0, 2.0], vec![0.1], win),
        Err(PlantError::Dimension {
            what: "kappa",
            expected: 2,
            got: 1
        })
    ));
    assert!(matches!(
        EuFdi::new(vec![], vec![], win),
        Err(PlantError::EmptyAttack { .. })
    ));
    assert!(matches!(
        EuFdi::new(vec![1.0], vec![f64::NAN], win),
        Err(PlantError::NonFiniteVector {
            what: "kappa",
            index: 0,
            ..
        })
    ));
    assert!(matches!(
        Sinusoid::new(vec![1.0], vec![1.0, 2.0], vec![0.0], win),
        Err(PlantError::Dimension { what: "omega", .. })
    ));
    assert!(matches!(
        Polynomial::new(vec![vec![1.0, f64::INFINITY]], win),
        Err(PlantError::NonFiniteVector { index: 1, .. })
    ));
    assert!(matches!(
        ConstantBias::new(vec![f64::NAN], win),
        Err(PlantError::NonFiniteVector { what: "bias", .. })
    ));
    let e = BoundedDerivative::new(vec![1.0], vec![1.0], f64::NAN, win).unwrap_err();
    assert!(e.to_string().contains("rate_bound"), "{e}");
}

#[test]
fn bound_hints_hand_computed() {
    let g = paper_attack_1();
    assert_eq!(g.bound_hint(0.0, 7.9), Some(0.0));
    // sup over [0, 10] is at t = 10: 1.7e^{2.7}.
    let b = g.bound_hint(0.0, 10.0).unwrap();
    assert!((b - 25.295543932283824).abs() < 1e-12);
    let r = Ramp::new(vec![2.0, -3.0], w(1.0, Some(4.0))).unwrap();
    assert_eq!(r.bound_hint(0.0, 100.0), Some(9.0));
    let p = Polynomial::new(vec![vec![1.0, -2.0]], w(0.0, None)).unwrap();
    assert_eq!(p.bound_hint(0.0, 3.0), Some(7.0)); // 1 + 2·3
    let s = SuperExponential::new(vec![1.0], vec![-1.0], w(-2.0, None)).unwrap();
    assert_eq!(s.bound_hint(-1.0, 1.0), Some(1.0)); // interval contains τ = 0
}
