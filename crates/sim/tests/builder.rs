//! The paper's case study built by hand through the public builder API
//! gives the same run as `paboc run` (the scenario path), on the fast path
//! and on the generic (trait) path.

use std::sync::Arc;

use paboc_controller::{ResilientController, StandardController};
use paboc_observer::{FollowerMask, LeaderMask, ResilientObserver, StandardObserver};
use paboc_plant::{Exosystem, LtiFollower};
use paboc_sim::closed_loop::{ClosedLoop, Follower, Layer, Leader};
use paboc_sim::design::design_all;
use paboc_sim::integrate::Method;
use paboc_sim::run::{RunConfig, RunResult, Simulation, run, simulation};
use paboc_sim::scenario::{AttackLayer, Protocol, Scenario, attack_signal};

/// The paper's network, assembled piece by piece from the scenario's data.
fn by_hand(s: &Scenario, protocol: Protocol) -> ClosedLoop {
    let designs = design_all(s).expect("paper design");
    let exo = Exosystem::new(s.s.clone(), s.r.clone()).unwrap();
    let proposed = protocol == Protocol::Proposed;
    let mut b = ClosedLoop::builder(s.graph.clone(), exo);
    for l in &s.leaders {
        let mut leader = Leader::new(l.x0.as_slice());
        if let (true, Some(m)) = (proposed, &s.leader_mask) {
            leader = leader.mask(
                LeaderMask::new(m.phi, m.sigma, m.delta.unwrap_or(1.0), m.offset.clone()).unwrap(),
            );
        }
        b = b.leader(leader);
    }
    for (i, f) in s.followers.iter().enumerate() {
        let d = &designs[i];
        let plant = LtiFollower::new(f.a.clone(), f.b.clone(), f.c.clone()).unwrap();
        let mut follower = if proposed {
            let ctl = ResilientController::builder(
                d.k.clone(),
                d.h.clone(),
                d.pi.clone(),
                d.p.clone(),
                f.b.clone(),
            )
            .alpha(f.alpha)
            .c(f.c_gain)
            .beta_min(s.beta_min)
            .build()
            .unwrap();
            Follower::new(
                plant,
                ResilientObserver::new(s.s.clone(), f.q_gain).unwrap(),
                ctl,
            )
        } else {
            Follower::new(
                plant,
                StandardObserver::new(s.s.clone(), f.q_gain).unwrap(),
                StandardController::new(d.k.clone(), d.h.clone()).unwrap(),
            )
        };
        follower = follower.initial_state(f.x0.as_slice());
        if let (true, Some(m)) = (proposed, &s.follower_mask) {
            follower = follower.mask(FollowerMask::new(m.phi, m.sigma, m.offset.clone()).unwrap());
        }
        for a in s.attacks.iter().filter(|a| a.follower == i) {
            let layer = match a.layer {
                AttackLayer::Actuator => Layer::Actuator,
                AttackLayer::Observer => Layer::Observer,
            };
            let sig = attack_signal(&a.signal, s.simulation.t_end).unwrap();
            follower = follower.shared_attack(layer, Arc::new(sig));
        }
        b = b.follower(follower);
    }
    b.build().expect("the paper network builds")
}

/// The largest difference between two runs' metrics, relative to
/// max(1, |value|), and where it is, after checking both have the same rows.
fn max_difference(a: &RunResult, b: &RunResult, what: &str) -> (f64, String) {
    let (ma, mb) = (
        a.memory.channel("metrics").unwrap(),
        b.memory.channel("metrics").unwrap(),
    );
    assert_eq!(ma.t, mb.t, "{what}: record times");
    let mut worst = (0.0, String::new());
    for (c, (ca, cb)) in ma.columns.iter().zip(&mb.columns).enumerate() {
        for (k, (x, y)) in ca.iter().zip(cb).enumerate() {
            let d = (x - y).abs() / x.abs().max(y.abs()).max(1.0);
            if d > worst.0 {
                worst = (
                    d,
                    format!("{} at t = {}: {x} vs {y}", ma.spec.columns[c], ma.t[k]),
                );
            }
        }
    }
    worst
}

fn assert_same(a: &RunResult, b: &RunResult, tol: f64, what: &str) {
    let (d, at) = max_difference(a, b, what);
    assert!(d <= tol, "{what}: metrics differ by {d:e} > {tol:e} ({at})");
}

#[test]
fn hand_built_paper_network_matches_the_scenario_run() {
    let s = Scenario::paper();
    let designs = design_all(&s).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut cfg = RunConfig::new(protocol);
        cfg.trajectory = false;
        let reference = run(&s, &designs, &cfg).unwrap();

        let model = by_hand(&s, protocol);
        assert!(
            model.uses_fast_path(),
            "built-in pieces select the fused kernel"
        );
        let fast = simulation(&s, model, &cfg).run().unwrap();
        assert_same(&reference, &fast, 1e-12, "hand-built, fast path");
        assert_eq!(
            reference.summary.integrator.stats, fast.summary.integrator.stats,
            "same work"
        );
    }
}

/// The generic (trait) path against the scenario run.
///
/// The two paths compute the same right-hand side up to rounding (next test),
/// so on a fixed step sequence (RK4, h = 1e-3 s) they give the same run to
/// rounding (held to 1e-10; measured 6.9e-12 proposed, 1.2e-15 standard:
/// the proposed loop's states carry the large exponential attack and its
/// compensation). With an adaptive integrator they need not take
/// the same steps: a last-bit difference in an error estimate changes the
/// step-size sequence (measured: proposed 4418 vs 4440 steps), and the
/// recorded metrics then differ at the level of the integrator's own global
/// error (measured 6.2e-6 proposed, esy_norm_5 at t = 10.33 s in the
/// adaptive gains' transient after the attacks start at 8 s; 8.6e-9
/// standard; rtol 1e-6): that comparison is held to 100 × rtol.
#[test]
fn hand_built_generic_path_matches_the_scenario_run() {
    let s = Scenario::paper();
    let designs = design_all(&s).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut cfg = RunConfig::new(protocol);
        cfg.trajectory = false;
        cfg.method = Some(Method::Rk4 { step: 1e-3 });
        let reference = run(&s, &designs, &cfg).unwrap();
        let mut generic = by_hand(&s, protocol);
        generic.set_fast_path(false);
        assert!(!generic.uses_fast_path());
        let slow = simulation(&s, generic, &cfg).run().unwrap();
        assert_same(&reference, &slow, 1e-10, "hand-built, generic path, RK4");

        // Adaptive: ROS34PW2 held to 100·rtol; BDF (the scenario's default,
        // less accurate at equal rtol: its own error is ≈ 1.6e-5 of a
        // column's range here) to 1000·rtol — and the generic path has no
        // analytic Jacobian, so BDF's Newton iterations differ more.
        let rtol = s.integrator.rtol;
        for (method, tol, what) in [
            (
                Method::Rosenbrock(paboc_sim::integrate::RosenbrockScheme::Ros34pw2),
                100.0 * rtol,
                "hand-built, generic path, ROS34PW2",
            ),
            (Method::Bdf, 1000.0 * rtol, "hand-built, generic path, BDF"),
        ] {
            let mut cfg = RunConfig::new(protocol);
            cfg.trajectory = false;
            cfg.method = Some(method);
            let reference = run(&s, &designs, &cfg).unwrap();
            let mut generic = by_hand(&s, protocol);
            generic.set_fast_path(false);
            let slow = simulation(&s, generic, &cfg).run().unwrap();
            assert_same(&reference, &slow, tol, what);
        }
    }
}

#[test]
fn simulation_rejects_bad_settings_with_the_setting_named() {
    let s = Scenario::paper();
    let model = ClosedLoop::from_scenario(&s, Protocol::Proposed).unwrap();
    let e = Simulation::new(model.clone(), -1.0).run().unwrap_err();
    assert!(e.to_string().contains("t_end"), "{e}");
    let e = Simulation::new(model, 1.0)
        .record_interval(0.0)
        .run()
        .unwrap_err();
    assert!(e.to_string().contains("record_interval"), "{e}");
}

/// The fused kernel and the trait path compute the same right-hand side, to
/// rounding: sampled at the recorded states of a run (both protocols, before
/// and after the attack onsets), |f_fast − f_generic| ≤ 1e-11 · max(1, |f|)
/// per component. The two paths sum the same terms in different orders;
/// measured: ≤ 3e-14 up to t = 19 s and 1.8e-12 at t = 19.6 s, where a
/// component of order 0.5 is the difference of much larger terms (the
/// exponentially growing attack and its compensation): a few ulps of those.
#[test]
fn fast_and_generic_right_hand_sides_agree_to_rounding() {
    use paboc_ode::OdeSystem;
    let s = Scenario::paper();
    let designs = design_all(&s).unwrap();
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut cfg = RunConfig::new(protocol);
        cfg.trajectory = true;
        let reference = run(&s, &designs, &cfg).unwrap();
        let traj = reference.memory.channel("trajectory").unwrap();
        let mut fast = by_hand(&s, protocol);
        let mut generic = by_hand(&s, protocol);
        generic.set_fast_path(false);
        let n = fast.dim();
        let (mut f1, mut f2) = (vec![0.0; n], vec![0.0; n]);
        let mut worst: f64 = 0.0;
        for (k, &t) in traj.t.iter().enumerate().step_by(7) {
            let y: Vec<f64> = (0..n).map(|c| traj.columns[c][k]).collect();
            fast.begin_segment(t, &y);
            generic.begin_segment(t, &y);
            fast.rhs(t, &y, &mut f1).unwrap();
            generic.rhs(t, &y, &mut f2).unwrap();
            for (a, b) in f1.iter().zip(&f2) {
                let d = (a - b).abs() / a.abs().max(b.abs()).max(1.0);
                worst = worst.max(d);
            }
        }
        assert!(worst <= 1e-11, "{protocol:?}: {worst:e}");
    }
}
