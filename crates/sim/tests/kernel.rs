//! The fused RHS kernel agrees with the checked per-layer path (the layer
//! crates' `derivative`/`control` calls) on the paper's closed loop, both
//! protocols, before and after the attack onset, on perturbed states, and
//! with repeated evaluations at the same t (the per-t cache).

use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::design::design_all;
use paboc_sim::integrate::OdeSystem;
use paboc_sim::scenario::{Protocol, Scenario};

mod common;
use common::lcg;

#[test]
fn kernel_matches_checked_path() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut model = ClosedLoop::new(&scenario, &designs, protocol).unwrap();
        let dim = model.dim();
        let mut fast = vec![0.0; dim];
        let mut slow = vec![0.0; dim];
        for (k, &t) in [0.0, 0.5, 3.0, 8.0, 12.5, 12.5, 19.9].iter().enumerate() {
            let mut y = lcg(dim, 17 + k as u64);
            // ϑ ≥ 0 and modest ρ̂, as in a run.
            let lay = model.layout().clone();
            for i in 0..lay.n_followers {
                y[lay.theta + i] = 2.0 * (y[lay.theta + i] + 1.0);
                y[lay.rho + i] = y[lay.rho + i].abs();
            }
            model.rhs(t, &y, &mut fast).unwrap();
            model.rhs_checked(t, &y, &mut slow).unwrap();
            for (c, (a, b)) in fast.iter().zip(&slow).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "{protocol:?} t = {t}, component {c}: kernel {a} vs checked {b}"
                );
            }
        }
    }
}

#[test]
fn kernel_falls_back_to_typed_error_on_non_finite_state() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    let mut model = ClosedLoop::new(&scenario, &designs, Protocol::Proposed).unwrap();
    let mut y = model.initial_state().to_vec();
    y[0] = f64::NAN;
    let mut dy = vec![0.0; y.len()];
    assert!(model.rhs(1.0, &y, &mut dy).is_err());
}

/// Followers with identical data share one type (one block of kernel
/// matrices, one set of layer objects); changing one follower's plant gives
/// it its own type, and the kernel still matches the checked path.
#[test]
fn identical_followers_share_a_type_and_a_modified_one_gets_its_own() {
    let scenario = Scenario::paper();
    let designs = design_all(&scenario).unwrap();
    // Reference: types by content, computed independently of the kernel.
    let same = |s: &Scenario, i: usize, j: usize| {
        let (a, b) = (&s.followers[i], &s.followers[j]);
        a.a == b.a && a.b == b.b && a.c == b.c && a.q == b.q && a.u == b.u
    };
    let model = ClosedLoop::new(&scenario, &designs, Protocol::Proposed).unwrap();
    let n = scenario.n_followers();
    let mut distinct = 0;
    for i in 0..n {
        if (0..i).all(|j| !same(&scenario, i, j)) {
            distinct += 1;
        }
        for j in 0..n {
            assert_eq!(
                model.follower_type(i) == model.follower_type(j),
                same(&scenario, i, j),
                "followers {} and {}",
                i + 1,
                j + 1
            );
        }
    }
    assert!(distinct < n, "the paper repeats follower types");
    assert_eq!(model.n_follower_types(), distinct);

    // Perturb follower 1's A: it must get its own type.
    let mut modified = scenario.clone();
    modified.followers[0].a[(0, 0)] -= 1e-3;
    let twin = (1..n)
        .find(|&j| same(&scenario, 0, j))
        .expect("a twin of follower 1");
    let designs2 = design_all(&modified).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut m2 = ClosedLoop::new(&modified, &designs2, protocol).unwrap();
        assert_eq!(m2.n_follower_types(), distinct + 1);
        assert_ne!(m2.follower_type(0), m2.follower_type(twin));
        let dim = m2.dim();
        let lay = m2.layout().clone();
        let mut y = lcg(dim, 99);
        for i in 0..lay.n_followers {
            y[lay.theta + i] = 2.0 * (y[lay.theta + i] + 1.0);
            y[lay.rho + i] = y[lay.rho + i].abs();
        }
        let (mut fast, mut slow) = (vec![0.0; dim], vec![0.0; dim]);
        m2.rhs(12.0, &y, &mut fast).unwrap();
        m2.rhs_checked(12.0, &y, &mut slow).unwrap();
        for (c, (a, b)) in fast.iter().zip(&slow).enumerate() {
            assert!(
                (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                "{protocol:?} component {c}: kernel {a} vs checked {b}"
            );
        }
        // Follower 1's plant row uses its own A: ẋ₁ differs from the
        // unmodified loop's at the same state.
        let mut m1 = ClosedLoop::new(&scenario, &designs, protocol).unwrap();
        let mut orig = vec![0.0; dim];
        m1.rhs(12.0, &y, &mut orig).unwrap();
        assert_ne!(fast[lay.x_range(0)], orig[lay.x_range(0)]);
        assert_eq!(fast[lay.x_range(twin)], orig[lay.x_range(twin)]);
    }
}

/// The kernel matches the checked path on a generated loop with several
/// attack classes per follower (a sum on one layer, a sinusoid alone, an
/// EU-FDI measured from its onset, an unattacked layer), so the grouped
/// EU-FDI table and the generic signals are both exercised.
#[test]
fn kernel_matches_checked_path_with_mixed_attacks() {
    use paboc_plant::Attack;
    use paboc_sim::generate::generated_scenario;
    use paboc_sim::scenario::attack_signal;
    use paboc_sim::scenario::{AttackEntry, AttackLayer, AttackParams};
    let mut scenario = generated_scenario(12, 4, "gen.toml").unwrap();
    // Follower 1: a second actuator attack (a sum); follower 2: observer
    // attack replaced by a sinusoid; follower 3: actuator EU-FDI from onset
    // with an end; follower 4: no observer attack.
    scenario.attacks.push(AttackEntry {
        follower: 0,
        layer: AttackLayer::Actuator,
        kind: "constant".into(),
        signal: AttackParams::Constant {
            value: vec![0.3, -0.2],
            onset: 9.0,
            end: None,
        },
    });
    for a in &mut scenario.attacks {
        if a.follower == 1 && a.layer == AttackLayer::Observer {
            a.kind = "sinusoid".into();
            a.signal = AttackParams::Sinusoid {
                amplitude: vec![1.0, 0.5],
                omega: vec![2.0, 3.0],
                phase: vec![0.0, 0.1],
                onset: 8.0,
                end: None,
            };
        }
        if a.follower == 2 && a.layer == AttackLayer::Actuator {
            a.signal = AttackParams::Exponential {
                k: vec![1.0, -2.0],
                kappa: vec![0.2, 0.1],
                from_onset: true,
                onset: 10.0,
                end: Some(15.0),
            };
        }
    }
    scenario
        .attacks
        .retain(|a| !(a.follower == 3 && a.layer == AttackLayer::Observer));
    let designs = design_all(&scenario).unwrap();
    let mut clean = scenario.clone();
    clean.attacks.clear();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut model = ClosedLoop::new(&scenario, &designs, protocol).unwrap();
        assert_eq!(model.n_follower_types(), 3);
        let dim = model.dim();
        let lay = model.layout().clone();
        for (k, &t) in [5.0, 9.5, 12.0, 12.0, 16.0].iter().enumerate() {
            let mut y = lcg(dim, 5 + k as u64);
            for i in 0..lay.n_followers {
                y[lay.theta + i] = 2.0 * (y[lay.theta + i] + 1.0);
                y[lay.rho + i] = y[lay.rho + i].abs();
            }
            let (mut fast, mut slow) = (vec![0.0; dim], vec![0.0; dim]);
            model.rhs(t, &y, &mut fast).unwrap();
            model.rhs_checked(t, &y, &mut slow).unwrap();
            for (c, (a, b)) in fast.iter().zip(&slow).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-12 * (1.0 + b.abs()),
                    "{protocol:?} t = {t}, component {c}: kernel {a} vs checked {b}"
                );
            }
            // Independent of the attack table: removing every attack changes
            // ζ̇ᵢ by exactly γᴼᴸᵢ(t) and ẋᵢ by Bᵢγᵃᵢ(t), with γ built here
            // from the scenario entries through the plant crate.
            let mut clean_model = ClosedLoop::new(&clean, &designs, protocol).unwrap();
            let mut base = vec![0.0; dim];
            clean_model.rhs(t, &y, &mut base).unwrap();
            for i in 0..lay.n_followers {
                let mut ga = vec![0.0; 2];
                let mut go = vec![0.0; 2];
                for a in scenario.attacks.iter().filter(|a| a.follower == i) {
                    let sig = attack_signal(&a.signal, scenario.simulation.t_end).unwrap();
                    let mut v = vec![0.0; 2];
                    sig.eval(t, &mut v);
                    let acc = match a.layer {
                        AttackLayer::Actuator => &mut ga,
                        AttackLayer::Observer => &mut go,
                    };
                    for (o, x) in acc.iter_mut().zip(&v) {
                        *o += x;
                    }
                }
                let b = &scenario.followers[i].b;
                let bga = b * nalgebra::DVector::from_column_slice(&ga);
                for (k, c) in lay.x_range(i).enumerate() {
                    let d = fast[c] - base[c];
                    assert!(
                        (d - bga[k]).abs() <= 1e-9 * (1.0 + bga[k].abs()),
                        "x{i} {k}: {d} vs {}",
                        bga[k]
                    );
                }
                for (k, c) in lay.zeta_range(i).enumerate() {
                    let d = fast[c] - base[c];
                    assert!(
                        (d - go[k]).abs() <= 1e-9 * (1.0 + go[k].abs()),
                        "zeta{i} {k}: {d} vs {}",
                        go[k]
                    );
                }
            }
        }
    }
}
