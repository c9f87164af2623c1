//! Acceptance tests of the DC-microgrid case study (issue 6).

use paboc_sim::microgrid::{
    MaskChoice, MgController, MgResult, MgRunConfig, MicrogridScenario, run_microgrid,
};
use paboc_sim::run::RunStatus;

fn run(scn: &MicrogridScenario, ctl: MgController, t_end: f64, dt: f64) -> MgResult {
    let mut cfg = MgRunConfig::new(ctl);
    cfg.t_end = Some(t_end);
    cfg.record_interval = Some(dt);
    run_microgrid(scn, &cfg).expect("valid set-up")
}

#[test]
fn embedded_scenario_parses_with_every_value() {
    let s = MicrogridScenario::case_study();
    assert_eq!(s.spec.dgs.len(), 4);
    assert_eq!(s.t_end, 20.0);
    assert_eq!(s.attacks.len(), 2);
    assert_eq!(s.attack_onset(), Some(6.0));
    assert_eq!(s.secondary.beta_floor, 0.1);
    assert!(
        matches!(&s.secondary.mask, MaskChoice::Additive { offset, decay }
        if offset == &[1.0, -1.0, 1.0, -1.0] && *decay == 0.3)
    );
}

#[test]
fn scenario_errors_name_line_column_and_field() {
    let src = paboc_sim::microgrid::MICROGRID_TOML.replace("decay = 0.3", "decay = -0.3");
    let e = MicrogridScenario::from_toml_str(&src, "x.toml").unwrap_err();
    assert_eq!(e.field, "secondary.mask.decay");
    assert!(e.line > 0 && e.column > 0, "{e}");
    let src =
        paboc_sim::microgrid::MICROGRID_TOML.replace("[simulation]", "[simulation]\nbogus = 1");
    let e = MicrogridScenario::from_toml_str(&src, "x.toml").unwrap_err();
    assert_eq!(e.field, "bogus", "{e}");
    let src = paboc_sim::microgrid::MICROGRID_TOML
        .replace("pinning = [1.0, 1.0, 1.0, 1.0]", "pinning = [1.0, 1.0]");
    let e = MicrogridScenario::from_toml_str(&src, "x.toml").unwrap_err();
    assert_eq!(e.field, "secondary.pinning", "{e}");
}

/// Without attacks both controllers restore the average voltage and share
/// current in proportion to the ratings from t = 10 s on.
#[test]
fn attack_free_restores_voltage_and_sharing() {
    let mut scn = MicrogridScenario::case_study();
    scn.attacks_enabled = false;
    for ctl in [MgController::Conventional, MgController::Proposed] {
        let res = run(&scn, ctl, 12.0, 0.01);
        assert!(
            res.summary.status.describe() == "completed",
            "{ctl:?}: {:?}",
            res.summary.status
        );
        let w = res.window(10.0, 12.0);
        eprintln!(
            "{ctl:?} attack-free [10,12]: {w:?}, wall {:.2} s",
            res.summary.wall_time_s
        );
        assert!(w.max_abs_average_error < 0.1, "{ctl:?}: {w:?}");
        assert!(w.max_sharing_error < 0.02, "{ctl:?}: {w:?}");
    }
}

/// The acceptance criteria under the attacks (onset 6 s, 20 s run).
#[test]
fn attacks_conventional_fails_proposed_holds() {
    let scn = MicrogridScenario::case_study();
    let conv = run(&scn, MgController::Conventional, 20.0, 0.01);
    let prop = run(&scn, MgController::Proposed, 20.0, 0.01);
    let wc = conv.window(8.0, 20.0);
    let wp = prop.window(8.0, 20.0);
    let sc = conv.sharing_error_at(20.0).unwrap();
    eprintln!(
        "conventional: {:?} sharing@20 {sc}, wall {:.2} s; proposed: {:?}, wall {:.2} s",
        wc, conv.summary.wall_time_s, wp, prop.summary.wall_time_s
    );
    assert!(
        conv.summary.status.describe() == "completed",
        "{:?}",
        conv.summary.status
    );
    assert!(
        prop.summary.status.describe() == "completed",
        "{:?}",
        prop.summary.status
    );
    assert!(sc > 1.0, "conventional sharing error at 20 s = {sc}");
    assert!(wc.max_abs_deviation > 2.0, "conventional {wc:?}");
    assert!(wp.max_abs_deviation <= 0.5, "proposed {wp:?}");
    assert!(wp.max_sharing_error < 0.05, "proposed {wp:?}");
}

/// Documented negative result: the paper's multiplicative mask makes the
/// anchor-free consensus observer blow up (estimate > 1 kV within a few ms).
#[test]
fn multiplicative_mask_blows_up_the_observer() {
    let mut scn = MicrogridScenario::case_study();
    scn.attacks_enabled = false;
    scn.secondary.mask = MaskChoice::Multiplicative {
        phi: 0.5,
        sigma: 0.3,
        offset: vec![1.0, -1.0, 1.0, -1.0],
    };
    let res = run(&scn, MgController::Proposed, 0.01, 1e-6);
    let ch = res.memory.channel("trajectory").unwrap();
    let first = (0..ch.len())
        .find(|&k| (1..=4).any(|i| ch.column(&format!("vbar_{i}")).unwrap()[k].abs() > 1000.0));
    let t = first.map(|k| ch.t[k]);
    eprintln!(
        "last row {:?}, t_reached {}",
        ch.row(ch.len() - 1),
        res.summary.t_reached
    );
    eprintln!(
        "multiplicative mask: estimate passes 1 kV at t = {t:?}, status {:?}",
        res.summary.status
    );
    let t = t.expect("the estimate passes 1 kV");
    assert!(
        res.summary.status != RunStatus::Completed,
        "{:?}",
        res.summary.status
    );
    assert!(t < 0.01, "passes 1 kV only at t = {t}");
}

/// Largest |ΔV_i| between two runs' recorded bus voltages over [t0, t1]:
/// (value, time, 1-based DG).
fn max_bus_difference(a: &MgResult, b: &MgResult, t0: f64, t1: f64) -> (f64, f64, usize) {
    let (ca, cb) = (
        a.memory.channel("trajectory").unwrap(),
        b.memory.channel("trajectory").unwrap(),
    );
    assert_eq!(ca.len(), cb.len());
    let mut worst = (0.0_f64, 0.0, 0);
    for i in 1..=4 {
        let (x, y) = (
            ca.column(&format!("v_{i}")).unwrap(),
            cb.column(&format!("v_{i}")).unwrap(),
        );
        for k in 0..x.len() {
            assert!((ca.t[k] - cb.t[k]).abs() < 1e-9);
            if ca.t[k] >= t0 && ca.t[k] <= t1 && (x[k] - y[k]).abs() > worst.0 {
                worst = ((x[k] - y[k]).abs(), ca.t[k], i);
            }
        }
    }
    worst
}

/// Counterexample to the issue's claim (taken from the spec's "bus voltages
/// change by about 1 mV") that the literal compensator, β = exp(−0.1 t²) with
/// no floor, gives bus voltages within 10 mV of the default β = max(exp(−0.1
/// t²), 0.1).
///
/// What holds instead (docs/microgrid.md, "Literal compensator"): the
/// literal law completes the 20 s run; while exp(ρ̂_i) exceeds the
/// compensation each DG needs it slides, holding every bus voltage within
/// 5 mV of its pre-attack value, and agrees with the default within the
/// boundary layer's steady error (≤ 25 mV) up to 13.5 s; once the attacks
/// outgrow exp(ρ̂) (DG 2, ≈ 13.9 s) it alternates between sliding and
/// bursts of adaptation, and the two runs differ by up to ≈ 0.1 V over
/// 14–20 s. A 10× smaller floor (0.01) does not close the gap (≈ 57 mV):
/// the difference is a property of the law, not of the floor's size. The
/// literal run is converged (measured: rtol = atol = 10⁻⁷, 2.8·10⁷ steps,
/// agrees with this 10⁻⁶ run within 0.6 mV over the whole run).
///
/// Slow for a test (the literal law chatters: 2.4·10⁶ steps, ≈ 30 s in
/// release on an idle machine).
#[test]
fn literal_compensator_differs_from_default_once_sliding_is_lost() {
    let scn = MicrogridScenario::case_study();
    let mut lit = scn.clone();
    lit.secondary.literal = true;
    let mut small_floor = scn.clone();
    small_floor.secondary.beta_floor = 0.01;
    let d = run(&scn, MgController::Proposed, 20.0, 0.01);
    let l = run(&lit, MgController::Proposed, 20.0, 0.01);
    let f = run(&small_floor, MgController::Proposed, 20.0, 0.01);
    eprintln!(
        "literal: status {:?}, wall {:.2} s, {} steps (default {:.2} s, {} steps)",
        l.summary.status,
        l.summary.wall_time_s,
        l.summary.integrator.stats.accepted,
        d.summary.wall_time_s,
        d.summary.integrator.stats.accepted
    );
    for r in [&d, &l, &f] {
        assert!(
            r.summary.status == RunStatus::Completed,
            "{:?}",
            r.summary.status
        );
    }
    for (t0, t1) in [(0.0, 6.0), (6.0, 13.5), (13.5, 14.0), (14.0, 20.0)] {
        eprintln!(
            "[{t0}, {t1}]: literal vs default (max |ΔV|, t, DG) = {:?}; vs floor 0.01: {:?}",
            max_bus_difference(&l, &d, t0, t1),
            max_bus_difference(&l, &f, t0, t1)
        );
    }
    // Before the attack the laws agree (both errors are ≈ 0).
    assert!(max_bus_difference(&l, &d, 0.0, 6.0).0 < 1e-3);
    // Sliding phase: the literal law holds the pre-attack voltages.
    let cl = l.memory.channel("trajectory").unwrap();
    let k6 = cl.t.iter().position(|&t| t >= 6.0 - 1e-9).unwrap();
    let mut hold = 0.0_f64;
    for i in 1..=4 {
        let v = cl.column(&format!("v_{i}")).unwrap();
        for k in k6..cl.len() {
            if cl.t[k] <= 13.5 {
                hold = hold.max((v[k] - v[k6]).abs());
            }
        }
    }
    eprintln!("literal: max |V_i(t) − V_i(6)| over [6, 13.5] = {hold:.2e} V");
    assert!(hold < 5e-3, "{hold}");
    // Mechanism, from the `secondary` channel: the literal w_i are ≈ 0 while
    // it slides; DG 2 (attack 4e^{0.2t}) then loses sliding, w_2 leaves zero
    // and ρ̂_2 adapts.
    let sl = l.memory.channel("secondary").unwrap();
    let max_w = |i: usize, t0: f64, t1: f64| {
        let w = sl.column(&format!("w_{i}")).unwrap();
        (0..sl.len())
            .filter(|&k| sl.t[k] >= t0 && sl.t[k] <= t1)
            .map(|k| w[k].abs())
            .fold(0.0_f64, f64::max)
    };
    for i in 1..=4 {
        assert!(max_w(i, 8.0, 13.5) < 5e-3, "w_{i}: {}", max_w(i, 8.0, 13.5));
    }
    assert!(max_w(2, 14.0, 20.0) > 0.1, "w_2: {}", max_w(2, 14.0, 20.0));
    // The true statement: within the boundary layer's steady error until 13.5 s.
    let sliding = max_bus_difference(&l, &d, 0.0, 13.5).0;
    assert!(sliding < 0.025, "{sliding}");
    // The claim as printed fails after sliding is lost, for either floor ...
    let late = max_bus_difference(&l, &d, 14.0, 20.0).0;
    let late_small = max_bus_difference(&l, &f, 14.0, 20.0).0;
    assert!(
        late > 0.010,
        "literal and default agree within 10 mV: {late}"
    );
    assert!(
        late_small > 0.010,
        "floor 0.01 agrees within 10 mV: {late_small}"
    );
    // ... while both still regulate: every bus within 48 ± 0.5 V on 8–20 s.
    assert!(l.summary.window.max_abs_deviation < 0.5);
    assert!(late < 0.2, "{late}");
}

/// The attacked proposed run is converged in the integrator tolerance: a
/// 1000× tighter run changes no recorded bus voltage by more than 1 mV.
#[test]
fn proposed_attack_run_is_tolerance_converged() {
    let scn = MicrogridScenario::case_study();
    let mut tight = scn.clone();
    tight.integrator.rtol = 1e-9;
    tight.integrator.atol = 1e-9;
    let a = run(&scn, MgController::Proposed, 20.0, 0.01);
    let b = run(&tight, MgController::Proposed, 20.0, 0.01);
    let (ca, cb) = (
        a.memory.channel("trajectory").unwrap(),
        b.memory.channel("trajectory").unwrap(),
    );
    let mut worst = 0.0_f64;
    for i in 1..=4 {
        let (x, y) = (
            ca.column(&format!("v_{i}")).unwrap(),
            cb.column(&format!("v_{i}")).unwrap(),
        );
        worst = x
            .iter()
            .zip(y)
            .fold(worst, |w, (p, q)| w.max((p - q).abs()));
    }
    eprintln!(
        "rtol 1e-6 vs 1e-9: max |ΔV| = {worst:.3e} V ({} vs {} steps, {:.2} vs {:.2} s)",
        a.summary.integrator.stats.accepted,
        b.summary.integrator.stats.accepted,
        a.summary.wall_time_s,
        b.summary.wall_time_s
    );
    assert!(worst < 1e-3, "max |ΔV| = {worst}");
}

/// Bad programmatic input is a typed error, not a panic.
#[test]
fn wrong_length_gains_are_rejected() {
    let mut scn = MicrogridScenario::case_study();
    scn.secondary.q = vec![1.0; 3];
    let e = run_microgrid(&scn, &MgRunConfig::new(MgController::Proposed)).unwrap_err();
    assert!(e.to_string().contains("observer gains q"), "{e}");
}
