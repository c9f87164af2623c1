//! The precision horizon: `paboc check` predicts it from the attack
//! parameters, `run` warns before integrating when its end lies beyond it,
//! and the run then stops there with `precision_lost` (exit 1).

mod common;
use common::paboc;

/// The number after `t ≈ ` in `text`.
fn t_after(text: &str) -> f64 {
    let at = text.find("t ≈ ").expect("a predicted time") + "t ≈ ".len();
    let num: String = text[at..]
        .chars()
        .take_while(|c| c.is_ascii_digit() || *c == '.')
        .collect();
    num.parse().expect("a number")
}

#[test]
fn check_predicts_the_horizon_and_the_run_stops_there() {
    let o = paboc().arg("check").output().expect("runs");
    let text = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(0), "{text}");
    let line = text
        .lines()
        .find(|l| l.contains("precision horizon"))
        .expect("a horizon line");
    let predicted = t_after(line);
    // Within the default 20 s nothing is said beyond the line itself.
    assert!(
        predicted > 20.0 && !text.contains("[WARN] f64 precision"),
        "{text}"
    );

    let dir = std::env::temp_dir().join(format!("paboc-precision-{}", std::process::id()));
    // `--min-speed 0`: the stall stop compares simulated with wall time; past
    // ≈ 60 s the literal compensator slides (mean step ≈ 8e-6 s), and a debug
    // build on a loaded machine fell below the default floor (span/600) at
    // t = 61.2 s, before the horizon this test is about.
    let o = paboc()
        .args([
            "run",
            "--t-end",
            "70",
            "--no-figures",
            "--min-speed",
            "0",
            "--out",
        ])
        .arg(&dir)
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let warning = err
        .lines()
        .find(|l| l.starts_with("warning:") && l.contains("precision_lost"))
        .expect("a warning before the run");
    assert!((t_after(warning) - predicted).abs() < 0.05, "{warning}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"]["kind"], "precision_lost", "{summary}");
    let t = summary["t_reached"].as_f64().unwrap();
    // The probe decides on the recorded state (every 0.01 s): the stop is
    // at the first record at or after the predicted time.
    assert!(
        t >= predicted - 0.05 && t <= predicted + 0.1,
        "{t} vs {predicted}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
