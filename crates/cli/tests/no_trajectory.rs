//! `paboc run --no-trajectory` records the metrics only: metrics.csv,
//! summary.json and run.mcap are written and complete, trajectory.csv is not,
//! and the run's metrics are those of a run with the trajectory.

mod common;
use common::paboc;

fn last_line(path: &std::path::Path) -> String {
    std::fs::read_to_string(path)
        .expect("readable")
        .lines()
        .last()
        .expect("a row")
        .to_owned()
}

#[test]
fn run_without_trajectory_keeps_the_metrics() {
    let base = std::env::temp_dir().join(format!("paboc-notraj-{}", std::process::id()));
    let (with, without) = (base.join("with"), base.join("without"));
    for (dir, extra) in [(&with, None), (&without, Some("--no-trajectory"))] {
        let mut cmd = paboc();
        cmd.args(["run", "--t-end", "2", "--no-figures", "--out"])
            .arg(dir);
        if let Some(a) = extra {
            cmd.arg(a);
        }
        let o = cmd.output().expect("runs");
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
    assert!(with.join("trajectory.csv").is_file());
    assert!(!without.join("trajectory.csv").exists());
    for f in ["metrics.csv", "summary.json", "run.mcap"] {
        assert!(without.join(f).is_file(), "{f} missing");
    }
    assert_eq!(
        last_line(&with.join("metrics.csv")),
        last_line(&without.join("metrics.csv")),
        "the metrics do not depend on recording the trajectory"
    );
    assert!(
        std::fs::metadata(without.join("run.mcap")).unwrap().len()
            < std::fs::metadata(with.join("run.mcap")).unwrap().len()
    );
    let _ = std::fs::remove_dir_all(&base);
}
