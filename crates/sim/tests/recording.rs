//! What a run records besides the metrics: the attacks γᵃ, γᴼᴸ and the
//! compensator's estimate γ̂ per follower (paper) and per DG (microgrid),
//! and the self-describing summary (meta, units, named phases, labelled
//! per-agent arrays).

use paboc_sim::design::design_all;
use paboc_sim::microgrid::{MgController, MgRunConfig, MicrogridScenario, run_microgrid};
use paboc_sim::record::sha256_hex;
use paboc_sim::run::{RunConfig, run};
use paboc_sim::scenario::{PAPER_NAME, PAPER_TOML, Protocol, Scenario};

fn paper() -> Scenario {
    Scenario::from_toml_str(PAPER_TOML, PAPER_NAME).expect("embedded scenario")
}

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("paboc-recording-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// γᵃ and γᴼᴸ are the scenario's k·exp(κt) from the onset (8 s) on and 0
/// before; γ̂ is what the controller subtracts: u + γ̂ = Kx + Hζ (and γ̂ = 0
/// for the standard protocol).
#[test]
fn attacks_and_compensation_are_recorded_per_follower() {
    let s = paper();
    let designs = design_all(&s).expect("design");
    for protocol in [Protocol::Proposed, Protocol::Standard] {
        let mut cfg = RunConfig::new(protocol);
        cfg.t_end = Some(9.0);
        let r = run(&s, &designs, &cfg).expect("run");
        let tr = r.memory.channel("trajectory").expect("trajectory");
        let col = |name: &str| tr.column(name).unwrap_or_else(|| panic!("column {name}"));
        let t = tr.t.as_slice();
        // Follower 1: actuator k = [2.3, −1.7], κ = [0.12, 0.27]; observer
        // k = [−3.2, 2.1], κ = [0.23, 0.45] (scenarios/paper.toml).
        for (name, k, kappa) in [
            ("gamma_a_1_1", 2.3, 0.12),
            ("gamma_a_1_2", -1.7, 0.27),
            ("gamma_ol_1_1", -3.2, 0.23),
            ("gamma_ol_1_2", 2.1, 0.45),
        ] {
            let c = col(name);
            for (j, &tj) in t.iter().enumerate() {
                // The row at the onset itself is recorded at the end of the
                // segment before the jump, with the attack's left limit (0).
                let want = if tj > 8.0 {
                    k * f64::exp(kappa * tj)
                } else {
                    0.0
                };
                assert!(
                    (c[j] - want).abs() <= 1e-12 * want.abs(),
                    "{name} at t = {tj}: {} vs {want}",
                    c[j]
                );
            }
        }
        let n = s.followers.len();
        let mut nonzero = 0;
        for i in 1..=n {
            let d = &designs[i - 1];
            let (m, nx, l) = (d.k.nrows(), d.k.ncols(), d.h.ncols());
            for row in (0..t.len()).step_by(50) {
                let x: Vec<f64> = (1..=nx).map(|k| col(&format!("x_{i}_{k}"))[row]).collect();
                let z: Vec<f64> = (1..=l)
                    .map(|k| col(&format!("zeta_{i}_{k}"))[row])
                    .collect();
                for a in 0..m {
                    let nominal: f64 = (0..nx).map(|b| d.k[(a, b)] * x[b]).sum::<f64>()
                        + (0..l).map(|b| d.h[(a, b)] * z[b]).sum::<f64>();
                    let u = col(&format!("u_{i}_{}", a + 1))[row];
                    let g = col(&format!("gamma_hat_{i}_{}", a + 1))[row];
                    let scale = nominal.abs().max(u.abs()).max(g.abs()).max(1.0);
                    assert!(
                        (u + g - nominal).abs() <= 1e-12 * scale,
                        "{protocol:?} follower {i}: u + γ̂ = {} vs Kx + Hζ = {nominal}",
                        u + g
                    );
                    match protocol {
                        Protocol::Standard => assert_eq!(g, 0.0),
                        Protocol::Proposed => nonzero += usize::from(g != 0.0),
                    }
                }
            }
        }
        if protocol == Protocol::Proposed {
            assert!(nonzero > 0, "the compensator never acted");
        }
    }
}

/// summary.json names what produced it and the unit of every column.
#[test]
fn summary_has_meta_units_named_phases_and_labelled_arrays() {
    let s = paper();
    let designs = design_all(&s).expect("design");
    let dir = tmp("summary");
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.t_end = Some(2.0);
    cfg.out_dir = Some(dir.clone());
    run(&s, &designs, &cfg).expect("run");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let meta = &v["meta"];
    assert_eq!(meta["paboc_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(meta["scenario_path"], PAPER_NAME);
    let copy = std::fs::read_to_string(dir.join("scenario.toml")).unwrap();
    assert_eq!(copy, PAPER_TOML);
    assert_eq!(meta["scenario_sha256"], sha256_hex(PAPER_TOML.as_bytes()));
    assert_eq!(meta["integrator"]["method"], v["integrator"]["method"]);
    assert_eq!(meta["integrator"]["rtol"], s.integrator.rtol);
    assert!(meta["seed"].is_null());
    assert!(
        meta["command_line"]
            .as_array()
            .is_some_and(|a| !a.is_empty())
    );
    let phases = v["phases"].as_array().unwrap();
    assert_eq!(phases.len(), s.simulation.phases.len() + 1);
    assert_eq!(phases[0]["name"], "before the attacks, t ∈ [0, 8] s");
    assert_eq!(phases.last().unwrap()["name"], "whole run");
    let fd = &v["final_dist"];
    assert_eq!(fd["followers"], serde_json::json!([1, 2, 3, 4, 5, 6]));
    assert_eq!(fd["values"].as_array().unwrap().len(), 6);
    for name in ["metrics", "trajectory"] {
        let header = std::fs::read_to_string(dir.join(format!("{name}.csv"))).unwrap();
        let header = header.lines().next().unwrap().to_owned();
        let units = v["units"]["columns"][name].as_object().expect(name);
        let keys: Vec<&str> = units.keys().map(String::as_str).collect();
        let mut cols: Vec<&str> = header.split(',').collect();
        cols.sort_unstable();
        let mut keys = keys.clone();
        keys.sort_unstable();
        assert_eq!(keys, cols, "{name}");
        assert!(units.values().all(|u| u != "?"), "{name}: {units:?}");
        assert_eq!(units["t"], "s");
    }
    assert_eq!(v["units"]["quantities"]["wall_time_s"], "s");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The microgrid records the true γᵃ and γᴼᴸ (k·exp(κt) from 6 s on,
/// scenarios/microgrid.toml) next to γ̂, in volts per second.
#[test]
fn microgrid_records_the_true_attacks_next_to_the_estimate() {
    let scn = MicrogridScenario::case_study();
    let dir = tmp("mg");
    let mut cfg = MgRunConfig::new(MgController::Proposed);
    cfg.t_end = Some(7.0);
    cfg.out_dir = Some(dir.clone());
    let r = run_microgrid(&scn, &cfg).expect("run");
    let sec = r.memory.channel("secondary").expect("secondary");
    let ka = [3.0, 4.0, 0.5, 0.1];
    let kappa_a = [0.1, 0.2, 0.2, 0.3];
    let ko = [0.5, 0.2, 0.5, 0.1];
    let kappa_o = [0.1, 0.1, 0.2, 0.3];
    for i in 0..4 {
        let a = sec.column(&format!("gamma_a_{}", i + 1)).unwrap();
        let o = sec.column(&format!("gamma_ol_{}", i + 1)).unwrap();
        for (j, &t) in sec.t.iter().enumerate() {
            let (wa, wo) = if t >= 6.0 {
                (
                    ka[i] * f64::exp(kappa_a[i] * t),
                    ko[i] * f64::exp(kappa_o[i] * t),
                )
            } else {
                (0.0, 0.0)
            };
            assert!((a[j] - wa).abs() <= 1e-12 * wa.abs(), "γᵃ_{} at {t}", i + 1);
            assert!(
                (o[j] - wo).abs() <= 1e-12 * wo.abs(),
                "γᴼᴸ_{} at {t}",
                i + 1
            );
        }
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["units"]["columns"]["secondary"]["gamma_a_1"], "V/s");
    assert_eq!(v["units"]["columns"]["trajectory"]["v_1"], "V");
    assert_eq!(v["units"]["quantities"]["final_sharing_error"], "1");
    assert_eq!(
        v["final_bus_voltages"]["dgs"],
        serde_json::json!([1, 2, 3, 4])
    );
    assert_eq!(
        v["meta"]["scenario_sha256"],
        sha256_hex(paboc_sim::microgrid::MICROGRID_TOML.as_bytes())
    );
    // Same topic names as a paper run.
    for f in ["metrics.csv", "trajectory.csv", "secondary.csv", "run.mcap"] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
