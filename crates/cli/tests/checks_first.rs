//! `run` and `compare` run the assumption checks first (issue 13, run-time
//! diagnostic (a)); `check` rejects first whatever `run` would reject before
//! integrating, with the file location; no `Some(..)` in messages.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;
use common::{paboc, text};

fn tmp(name: &str) -> PathBuf {
    common::tmp("paboc-checks-first", name)
}

fn variant(dir: &Path, edits: &[(&str, &str)]) -> PathBuf {
    common::paper_variant(&dir.join("scenario.toml"), edits)
}

/// `paboc CMD SCENARIO --t-end 0.2 --no-figures --out DIR/out`, which the
/// checks must refuse with exit code 1; returns the output and its text.
fn refused(cmd: &str, dir: &Path, scenario: &Path) -> (Output, String) {
    let o = paboc()
        .args([
            cmd,
            scenario.to_str().unwrap(),
            "--t-end",
            "0.2",
            "--no-figures",
            "--out",
        ])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    (o, t)
}

fn unbalanced(dir: &Path) -> PathBuf {
    variant(
        dir,
        &[(
            "{ from = 3, to = 4, weight = 1.0 }",
            "{ from = 3, to = 4, weight = -1.0 }",
        )],
    )
}

fn unreachable(dir: &Path) -> PathBuf {
    // Follower 1 loses its only in-edge (6 -> 1) and its pin (leader 7).
    variant(
        dir,
        &[
            ("  { from = 6, to = 1, weight = -1.0 },\n", ""),
            ("  { leader = 7, follower = 1, gain = 1.0 },\n", ""),
        ],
    )
}

#[test]
fn run_refuses_an_unbalanced_graph_naming_the_witness() {
    let d = tmp("unbalanced");
    let s = unbalanced(&d);
    let (_, t) = refused("run", &d, &s);
    assert!(
        t.contains("[FAIL] Definition 1 (structural balance)"),
        "{t}"
    );
    assert!(t.contains("semicycle"), "{t}");
    assert!(t.contains("--allow-failed-checks"), "{t}");
    assert!(
        !d.join("out").join("summary.json").exists(),
        "nothing simulated"
    );
}

#[test]
fn compare_refuses_an_unreachable_follower() {
    let d = tmp("unreachable");
    let s = unreachable(&d);
    let (_, t) = refused("compare", &d, &s);
    assert!(t.contains("[FAIL] Assumption 1"), "{t}");
    assert!(
        t.contains("followers [1]") || t.contains("followers {1}"),
        "{t}"
    );
    assert!(!t.contains("Some("), "{t}");
}

#[test]
fn allow_failed_checks_runs_and_records_them() {
    let d = tmp("allow");
    let s = unbalanced(&d);
    let out = d.join("out");
    let o = paboc()
        .args(["run", s.to_str().unwrap(), "--t-end", "0.2", "--no-figures"])
        .arg("--allow-failed-checks")
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let failed = v["failed_checks"].as_array().expect("failed_checks");
    assert_eq!(failed.len(), 1, "{failed:?}");
    assert!(
        failed[0].as_str().unwrap().starts_with("Definition 1"),
        "{failed:?}"
    );
}

#[test]
fn paper_run_has_no_failed_checks_field() {
    let d = tmp("paper");
    let out = d.join("out");
    let o = paboc()
        .args(["run", "--t-end", "0.2", "--no-figures", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert!(v.get("failed_checks").is_none());
}

#[test]
fn check_rejects_q_zero_with_its_location() {
    let d = tmp("q0");
    let s = variant(
        &d,
        &[(
            "Q = [[3.0, 0.0], [0.0, 3.0]]\nU = [[1.0, 0.0], [0.0, 1.0]]\n\n[follower_type.type_b]",
            "Q = [[0.0, 0.0], [0.0, 0.0]]\nU = [[1.0, 0.0], [0.0, 1.0]]\n\n[follower_type.type_b]",
        )],
    );
    let o = paboc()
        .args(["check", s.to_str().unwrap()])
        .output()
        .unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    let line = t
        .lines()
        .find(|l| l.contains("[FAIL] Design") && l.contains("[follower 1]"))
        .unwrap_or_else(|| panic!("{t}"));
    // type_a's Q is on line 30 of paper.toml.
    assert!(
        line.contains("scenario.toml:30:5: follower_type.type_a.Q"),
        "{line}"
    );
    assert!(line.contains("P is not positive definite"), "{line}");
    // run refuses with the same message before simulating.
    let o = paboc()
        .args(["run", s.to_str().unwrap(), "--no-figures", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("follower_type.type_a.Q"), "{}", text(&o));
}

#[test]
fn paper_check_has_no_warning_and_builds_both_closed_loops() {
    // (The near-violation warning itself is tested in
    // crates/regulator/tests/scale_invariance.rs.)
    let o = paboc().arg("check").output().unwrap();
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        !t.contains("[WARN]"),
        "the paper case has no near violation: {t}"
    );
    assert!(!t.contains("Some("), "{t}");
    assert!(t.contains("Closed loop of the proposed protocol"), "{t}");
}
