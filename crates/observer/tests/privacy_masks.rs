//! The masks with per-agent secrets (docs/privacy.md): each satisfies the
//! conditions of Definition 8 it claims, fails the ones it says it fails, and
//! the noise mask's samples follow the stated distribution.
//!
//! Seeded: proptest with a fixed seed, SplitMix64 keys. Tolerances are stated
//! per test (round-off bounds for identities, k standard errors for sample
//! statistics).

use paboc_observer::{
    DampedTerm, Mask, MultiExpMask, NoiseKind, NoiseMask, ObserverError, agent_seed,
    secret_follower_mask, secret_leader_mask,
};
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngSeed};

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x5EC2_E7A6),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/privacy_masks.txt",
        ))),
        ..ProptestConfig::default()
    }
}

const S: [f64; 4] = [0.0, -2.0, 1.0, 0.0];

fn noise(kind: NoiseKind, seed: u64) -> NoiseMask {
    NoiseMask::new(2, S.to_vec(), 0.05, 0.5, 0.2, kind, seed).unwrap()
}

fn d_of<M: Mask>(m: &M, t: f64, x: &[f64]) -> Vec<f64> {
    let mut h = vec![0.0; x.len()];
    m.apply(t, x, 0.0, &mut h).unwrap();
    h.iter().zip(x).map(|(h, x)| h - x).collect()
}

proptest! {
    #![proptest_config(config(64))]

    /// Secret paper masks: parameters in the stated ranges, a pure function
    /// of (key, agent); C4 (slope 1 + φe^{−σt} ≥ 1) and C5's limit (the
    /// leader mask's d(t) → 0: |d(40 s)| ≤ (φ|x| + 2|℘|)e^{−0.1·40}).
    #[test]
    fn secret_paper_masks_in_range_and_deterministic(key in any::<u64>(), agent in 1u64..1000, x in prop::array::uniform2(-3.0f64..3.0)) {
        let m = secret_leader_mask(key, agent, 2).unwrap();
        prop_assert!((0.2..1.0).contains(&m.phi()));
        prop_assert!((0.1..0.6).contains(&m.sigma()) && (0.1..0.6).contains(&m.delta()));
        prop_assert!(m.offset().iter().all(|w| (0.5..=2.0).contains(&w.abs())));
        prop_assert_eq!(&m, &secret_leader_mask(key, agent, 2).unwrap());
        prop_assert_ne!(&m, &secret_leader_mask(key, agent + 1, 2).unwrap());
        let f = secret_follower_mask(key, agent, 2, 0.5).unwrap();
        prop_assert!((0.2..0.5).contains(&f.phi()));
        // C4: h(t, x + e) − h(t, x) = (1 + φe^{−σt})e ≥ e.
        let t = 1.3;
        let h1 = d_of(&m, t, &x);
        let h2 = d_of(&m, t, &[x[0] + 1.0, x[1] + 1.0]);
        for k in 0..2 {
            prop_assert!((h2[k] + 1.0) - h1[k] >= 1.0 - 1e-12);
        }
        let d = d_of(&m, 40.0, &x);
        for k in 0..2 {
            let bound = (m.phi() * x[k].abs() + 2.0 * m.offset()[k].abs()) * (-4.0f64).exp();
            prop_assert!(d[k].abs() <= bound + 1e-15);
        }
    }

    /// Multi-exp mask: C4 (h(t, x) − x independent of x, to 1e-12), C1
    /// (|d_k(0)| ≥ 0.1·Σ|a| by construction), C5's limit (|d_k(t)| ≤
    /// Σ|a|e^{−λ_min t}) and the bounded derivative (central difference,
    /// step 1e-5, within the stated bound + 1e-6).
    #[test]
    fn multi_exp_meets_c1_c4_vanishing_and_bounded_derivative(key in any::<u64>(), agent in 1u64..1000, t in 0.0f64..40.0, x in prop::array::uniform2(-3.0f64..3.0)) {
        let m = MultiExpMask::secret(key, agent, 2, 3, 0.2, 0.8).unwrap();
        let d0 = d_of(&m, t, &[0.0, 0.0]);
        let dx = d_of(&m, t, &x);
        for k in 0..2 {
            prop_assert!((d0[k] - dx[k]).abs() <= 1e-12 * (1.0 + x[k].abs()));
            let c = &m.terms()[3 * k..3 * k + 3];
            let total: f64 = c.iter().map(|a| a.amplitude.abs()).sum();
            let lmin = c.iter().map(|a| a.rate).fold(f64::INFINITY, f64::min);
            prop_assert!(m.offset(0.0, k).abs() >= 0.1 * total * (1.0 - 1e-12));
            prop_assert!(m.offset(t, k).abs() <= total * (-lmin * t).exp() * (1.0 + 1e-12));
            let h = 1e-5;
            let slope = (m.offset(t + h, k) - m.offset((t - h).max(0.0), k)) / (t + h - (t - h).max(0.0));
            prop_assert!(slope.abs() <= m.derivative_bound((t - h).max(0.0), k) + 1e-6);
        }
    }

    /// Noise mask: C4 (slope 1, to 1e-12); within a grid interval d(t) =
    /// e^{S(t−t_n)}w_n solves ḋ = Sd (central difference, step 1e-6, relative
    /// 1e-5); a pure function of (seed, t).
    #[test]
    fn noise_mask_slope_one_and_exact_flow_between_samples(seed in any::<u64>(), n in 0u64..400, frac in 0.05f64..0.95) {
        for kind in [NoiseKind::Laplace, NoiseKind::Gaussian] {
            let m = noise(kind, seed);
            let t = (n as f64 + frac) * m.grid();
            let a = d_of(&m, t, &[0.0, 0.0]);
            let b = d_of(&m, t, &[1.5, -2.0]);
            for k in 0..2 {
                prop_assert!((a[k] - b[k]).abs() <= 1e-12 * (1.0 + a[k].abs()));
            }
            prop_assert_eq!(m.offset(t), noise(kind, seed).offset(t));
            let h = 1e-6;
            let (p, q) = (m.offset(t + h), m.offset(t - h));
            let sd = [S[0] * a[0] + S[1] * a[1], S[2] * a[0] + S[3] * a[1]];
            let scale = a[0].abs() + a[1].abs() + 1e-300;
            for k in 0..2 {
                let fd = (p[k] - q[k]) / (2.0 * h);
                prop_assert!((fd - sd[k]).abs() <= 1e-5 * scale * 3.0, "fd {} vs Sd {}", fd, sd[k]);
            }
        }
    }
}

/// C5's "decreasing" is claimed to fail for the multi-exp mask: a witness
/// where |d| rises (key 1, agent 7; the first rise found on a 0.01 s grid).
#[test]
fn multi_exp_is_not_monotone() {
    let m = MultiExpMask::secret(1, 7, 2, 3, 0.2, 0.8).unwrap();
    let rise = (0..2000).any(|i| {
        let (t0, t1) = (i as f64 * 0.01, (i + 1) as f64 * 0.01);
        m.offset(t1, 0).abs() > m.offset(t0, 0).abs() + 1e-9
    });
    assert!(
        rise,
        "|d| decreased monotonically: the claim in the docs would be wrong"
    );
}

/// C1 is enforced: a term set with d_k(0) = 0 (cos ψ = 0) is rejected, and a
/// rate ≤ 0 too.
#[test]
fn multi_exp_rejects_c1_violation_and_bad_rates() {
    let t = |a, rate, phase| DampedTerm {
        amplitude: a,
        rate,
        omega: 1.0,
        phase,
    };
    let e = MultiExpMask::new(1, vec![t(1.0, 0.3, std::f64::consts::FRAC_PI_2)]);
    assert!(matches!(e, Err(ObserverError::InvalidParameter { .. })));
    let e = MultiExpMask::new(1, vec![t(1.0, 0.0, 0.0)]);
    assert!(matches!(
        e,
        Err(ObserverError::InvalidParameter { name: "rate", .. })
    ));
    let e = MultiExpMask::new(2, vec![t(1.0, 0.3, 0.0)]);
    assert!(matches!(e, Err(ObserverError::DimensionMismatch { .. })));
}

/// Bounded derivative fails for the noise mask: d jumps at the grid points
/// (witness: the first grid point, seed 3), and C1 holds (d(0) ≠ 0).
#[test]
fn noise_mask_jumps_at_grid_points() {
    let m = noise(NoiseKind::Laplace, 3);
    let before = m.offset(m.grid() * (1.0 - 1e-9));
    let at = m.offset(m.grid());
    let jump = (before[0] - at[0]).abs() + (before[1] - at[1]).abs();
    assert!(jump > 1e-3, "jump {jump}");
    assert!(m.offset(0.0).iter().all(|v| *v != 0.0));
}

/// The noise statistics match the stated distribution: 40 000 unit draws
/// (2 components × 20 000 grid points) of each kind; tolerances are 5
/// standard errors of the estimator (Laplace(0, 1): var 2, E z⁴ = 24,
/// P(|z| > 1) = e^{−1}; N(0, 1): var 1, E z⁴ = 3, P(|z| > 1) = 0.3173).
/// The scale of sample n is b₀e^{−λnΔ} (checked against w_n/z_n to 1e-12).
#[test]
fn noise_statistics_match_the_stated_distribution() {
    for (kind, var, m4, tail) in [
        (NoiseKind::Laplace, 2.0, 24.0, (-1.0f64).exp()),
        (NoiseKind::Gaussian, 1.0, 3.0, 0.317_310_507_862_914_1),
    ] {
        let m = noise(kind, agent_seed(42, 9));
        let mut z = Vec::new();
        for n in 0..20_000u64 {
            for k in 0..2 {
                z.push(m.unit_draw(n, k));
            }
        }
        let nn = z.len() as f64;
        let mean = z.iter().sum::<f64>() / nn;
        let v = z.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (nn - 1.0);
        let frac = z.iter().filter(|x| x.abs() > 1.0).count() as f64 / nn;
        let se_mean = (var / nn).sqrt();
        let se_var = ((m4 - var * var) / nn).sqrt();
        let se_tail = (tail * (1.0 - tail) / nn).sqrt();
        assert!(mean.abs() < 5.0 * se_mean, "{kind:?}: mean {mean}");
        assert!(
            (v - var).abs() < 5.0 * se_var,
            "{kind:?}: variance {v} vs {var}"
        );
        assert!(
            (frac - tail).abs() < 5.0 * se_tail,
            "{kind:?}: P(|z|>1) {frac} vs {tail}"
        );
        let mut w = [0.0; 2];
        for n in [0u64, 10, 399] {
            m.sample(n, &mut w);
            let b = 0.5 * (-0.2 * n as f64 * 0.05).exp();
            assert!((w[0] - b * m.unit_draw(n, 0)).abs() <= 1e-12 * b.max(w[0].abs()));
        }
    }
}

/// Vanishing in the stated sense: over t ∈ [60, 80] s the noise mask's |d|
/// stays below b₀e^{−λ·60}·12 (Laplace tail P(|z| > 12) = e^{−12} ≈ 6e-6 per
/// draw, 800 draws; seeded, so the check is deterministic).
#[test]
fn noise_mask_vanishes() {
    let m = noise(NoiseKind::Laplace, 11);
    let bound = 0.5 * (-0.2 * 60.0f64).exp() * 12.0 * 1.2;
    for i in 0..400 {
        let t = 60.0 + i as f64 * 0.05;
        assert!(m.offset(t).iter().all(|v| v.abs() <= bound), "t = {t}");
    }
}
