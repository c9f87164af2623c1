//! Run-time diagnostics of the run driver (the reliability issue's "runs
//! that crawl or lie"): each test reproduces a run that used to end as
//! "completed" or spin, and checks the named status it now ends with.

use std::sync::{Arc, Mutex};

use paboc_sim::design::design_all;
use paboc_sim::driver::StallProbe;
use paboc_sim::integrate::Method;
use paboc_sim::run::{RunConfig, RunStatus, run, simulation};
use paboc_sim::scenario::{Protocol, Scenario};

/// The paper's case to t = 100 s: the attack e^{0.45(t−8)} grows past 1/ε
/// of the hull and the compensator's cancellation loses its digits (the run
/// used to diverge from ~80 s and report "completed"). It now stops with
/// `precision_lost` before that, with every recorded row finite.
#[test]
fn long_paper_run_reports_precision_lost() {
    let s = Scenario::paper();
    let designs = design_all(&s).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.t_end = Some(100.0);
    cfg.trajectory = false;
    // No wall-clock stall floor: in a debug build on a loaded machine the steps that
    // shrink near the horizon fell under the default span/600 and the run stopped as
    // `stalled` first (seen once at 41 s wall); this test is about the precision probe.
    cfg.min_speed = Some(0.0);
    let r = run(&s, &designs, &cfg).unwrap();
    let RunStatus::PrecisionLost {
        relative_error,
        threshold,
        ..
    } = r.summary.status
    else {
        panic!("expected precision_lost, got {:?}", r.summary.status);
    };
    assert!(relative_error > threshold);
    let t = r.summary.t_reached;
    assert!(t > 40.0 && t < 85.0, "precision lost at t = {t}");
    // Up to the horizon containment held: the numbers recorded are trustworthy.
    assert!(r.max_dist(15.0, t).unwrap() < 1.0);
    let m = r.memory.channel("metrics").unwrap();
    assert!(m.columns.iter().flatten().all(|v| v.is_finite()));
}

/// The default 20 s run stays well inside the horizon.
#[test]
fn paper_run_is_not_flagged() {
    let s = Scenario::paper();
    let designs = design_all(&s).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    let r = run(&s, &designs, &cfg).unwrap();
    assert_eq!(r.summary.status, RunStatus::Completed);
}

/// The paper case with its attacks removed and the literal boundary layer
/// kept thin (β_min = 0) crawls in a sliding mode (it used to run ~18 min to
/// the step budget). With a 0.5 s window the stall probe stops it as
/// `stalled`, names gains.beta_min, and warns first.
#[test]
fn sliding_mode_run_stalls_with_a_hint() {
    let mut s = Scenario::paper();
    s.attacks.clear();
    let designs = design_all(&s).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.trajectory = false;
    let model = paboc_sim::closed_loop::ClosedLoop::new(&s, &designs, Protocol::Proposed).unwrap();
    let warnings = Arc::new(Mutex::new(Vec::<String>::new()));
    let sink = Arc::clone(&warnings);
    assert_eq!(s.beta_min, 0.0, "the paper's literal compensator");
    // Any run slower than the whole 20 s span per 2 wall seconds is a stall here.
    let hint_beta = s.beta_min;
    let probe = StallProbe::new(Some(10.0))
        .window(std::time::Duration::from_millis(500))
        .hint(move |_t| format!("raise gains.beta_min (now {hint_beta:e})"))
        .on_warning(move |m| sink.lock().unwrap().push(m.to_owned()));
    let r = simulation(&s, model, &cfg).stall(probe).run().unwrap();
    match &r.summary.status {
        RunStatus::Stalled {
            hint, rate, floor, ..
        } => {
            assert!(hint.contains("gains.beta_min"), "{hint}");
            assert!(rate < floor);
            assert!(r.summary.t_reached < 20.0);
        }
        other => panic!("expected stalled, got {other:?}"),
    }
}

/// x(0) = 1e300 used to write `inf` into metrics.csv; now the run ends
/// before recording a state beyond the blow-up bound.
#[test]
fn huge_initial_state_is_never_recorded() {
    let mut s = Scenario::paper();
    s.followers[0].x0[0] = 1e300;
    let designs = design_all(&s).unwrap();
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.t_end = Some(1.0);
    let r = run(&s, &designs, &cfg).unwrap();
    assert!(
        matches!(r.summary.status, RunStatus::BlowUp { state: 0, .. }),
        "{:?}",
        r.summary.status
    );
    for ch in ["metrics", "trajectory"] {
        let c = r.memory.channel(ch).unwrap();
        assert!(c.columns.iter().flatten().all(|v| v.is_finite()), "{ch}");
    }
}

/// A fixed RK4 step of 1e-300 used to spin through the 5·10⁷-step budget;
/// it is refused before the run, naming the setting.
#[test]
fn absurd_fixed_step_is_refused() {
    let s = Scenario::paper();
    let model = paboc_sim::closed_loop::ClosedLoop::from_scenario(&s, Protocol::Proposed).unwrap();
    let cfg = {
        let mut c = RunConfig::new(Protocol::Proposed);
        c.method = Some(Method::Rk4 { step: 1e-300 });
        c
    };
    let e = simulation(&s, model, &cfg).run().unwrap_err();
    assert!(e.to_string().contains("integrator.step"), "{e}");
}

/// A record interval of 1e-12 used to fill the disk; the size estimate
/// refuses it before anything is written.
#[test]
fn output_that_cannot_fit_is_refused_before_writing() {
    let s = Scenario::paper();
    let model = paboc_sim::closed_loop::ClosedLoop::from_scenario(&s, Protocol::Proposed).unwrap();
    let dir = std::env::temp_dir().join(format!("paboc-diag-size-{}", std::process::id()));
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.out_dir = Some(dir.clone());
    let e = simulation(&s, model, &cfg)
        .record_interval(1e-12)
        .run()
        .unwrap_err();
    assert!(e.to_string().contains("record interval"), "{e}");
    let written: Vec<_> = std::fs::read_dir(&dir)
        .map(|d| d.filter_map(Result::ok).collect())
        .unwrap_or_default();
    assert!(written.is_empty(), "{written:?}");
    let _ = std::fs::remove_dir_all(&dir);
}
