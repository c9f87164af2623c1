//! What the large-swarm paths keep: a run whose rows are not kept in memory
//! (`RunConfig::rows_in_memory = false`) reports the same phase maxima and final
//! distances, writes the same files and keeps the last row; the streamed phase maxima
//! equal the maxima over the stored rows; the planar hull metric of a generated swarm
//! (z = 2) matches Wolfe's algorithm on the recorded outputs.

use paboc_sim::design::design_all;
use paboc_sim::generate::generated_scenario;
use paboc_sim::hull::HullProjector;
use paboc_sim::run::{RunConfig, run};
use paboc_sim::scenario::{PAPER_NAME, PAPER_TOML, Protocol, Scenario};

fn tmp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("paboc-large-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn rows_not_kept_in_memory_give_the_same_summary_and_files() {
    let s = Scenario::from_toml_str(PAPER_TOML, PAPER_NAME).expect("embedded scenario");
    let designs = design_all(&s).expect("design");
    let mut results = Vec::new();
    for keep in [true, false] {
        let dir = tmp(if keep { "keep" } else { "thin" });
        let mut cfg = RunConfig::new(Protocol::Proposed);
        // Across the attack onset (8 s).
        cfg.t_end = Some(9.0);
        cfg.out_dir = Some(dir.clone());
        cfg.rows_in_memory = keep;
        let r = run(&s, &designs, &cfg).expect("run");
        let metrics = std::fs::read(dir.join("metrics.csv")).expect("metrics.csv");
        let traj = std::fs::read(dir.join("trajectory.csv")).expect("trajectory.csv");
        let _ = std::fs::remove_dir_all(&dir);
        results.push((r, metrics, traj));
    }
    let (full, thin) = (&results[0], &results[1]);
    assert_eq!(full.0.summary.phases, thin.0.summary.phases);
    assert_eq!(full.0.summary.final_dist, thin.0.summary.final_dist);
    assert_eq!(full.1, thin.1, "metrics.csv differs");
    assert_eq!(full.2, thin.2, "trajectory.csv differs");
    // Phases with rows and (the paper's [10, 20] s past t_end = 9) without.
    let with_rows = full.0.summary.phases.iter().filter(|p| p.rows > 0).count();
    assert!(with_rows >= 3 && with_rows < full.0.summary.phases.len());
    // The streamed maxima are those of the stored rows.
    for p in &full.0.summary.phases {
        assert_eq!(p.max_dist, full.0.max_dist(p.t0, p.t1), "{}", p.name);
    }
    // The thin run keeps exactly the last row of each channel.
    for name in ["metrics", "trajectory"] {
        let a = full.0.memory.channel(name).expect("channel");
        let b = thin.0.memory.channel(name).expect("channel");
        assert_eq!(b.len(), 1, "{name}");
        assert!(a.len() > 100);
        assert_eq!(b.row(0), a.row(a.len() - 1), "{name}");
    }
}

#[test]
fn planar_hull_metric_matches_wolfe_on_a_generated_swarm() {
    let s = generated_scenario(60, 4, "g60.toml").expect("generated scenario");
    let designs = design_all(&s).expect("design");
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.t_end = Some(1.0);
    let r = run(&s, &designs, &cfg).expect("run");
    assert!(r.summary.status.is_completed());
    let tr = r.memory.channel("trajectory").expect("trajectory");
    let m = r.memory.channel("metrics").expect("metrics");
    let n = s.followers.len();
    let leaders = s.leaders.len();
    let mut wolfe = HullProjector::new(2, 2 * leaders).unwrap();
    let mut outside = 0;
    for row in 0..tr.len() {
        let mut yl = Vec::new();
        for k in 0..leaders {
            for a in 1..=2 {
                yl.push(tr.column(&format!("y_{}_{a}", n + k + 1)).unwrap()[row]);
            }
        }
        for i in 1..=n {
            let y: Vec<f64> = (1..=2)
                .map(|a| tr.column(&format!("y_{i}_{a}")).unwrap()[row])
                .collect();
            let w = wolfe.symmetric_hull_distance(&yl, &y).unwrap();
            let d = m.column(&format!("dist_{i}")).unwrap()[row];
            assert!(
                (d - w.distance).abs() <= 1e-11 * w.scale,
                "row {row}, follower {i}: {d} vs Wolfe {}",
                w.distance
            );
            if d > 0.0 {
                outside += 1;
            }
        }
    }
    assert!(
        outside > 0,
        "no follower outside the hull: the test would not test"
    );
}
