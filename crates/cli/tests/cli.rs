//! The `paboc` binary: exit codes and outputs of its commands.

use std::path::PathBuf;

mod common;
use common::{paboc, stdout_ok};

fn tmp(name: &str) -> PathBuf {
    common::tmp("paboc-cli-test", name)
}

#[test]
fn check_on_the_paper_graph_reports_balance_reachability_and_w() {
    let out = paboc().arg("check").output().expect("runs");
    let text = stdout_ok(&out);
    assert!(text.contains("bipartition {1, 2, 5} / {3, 4, 6}"), "{text}");
    assert!(
        text.contains("every follower has a directed path from a leader"),
        "{text}"
    );
    assert!(text.contains("W ="), "{text}");
    assert!(text.contains("leader 8: Φ̄ singular"), "{text}");
}

#[test]
fn check_fails_with_exit_1_on_an_unbalanced_graph() {
    let d = tmp("unbalanced");
    let src = paboc_sim::scenario::PAPER_TOML.replace(
        "{ from = 3, to = 4, weight = 1.0 }",
        "{ from = 3, to = 4, weight = -1.0 }",
    );
    let f = d.join("unbalanced.toml");
    std::fs::write(&f, src).expect("write");
    let out = paboc().arg("check").arg(&f).output().expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(
        text.contains(
            "not balanced: semicycle (edge directions ignored) with negative sign product"
        ),
        "{text}"
    );
}

#[test]
fn invalid_scenario_exits_2_naming_file_line_and_field() {
    let d = tmp("invalid");
    let src = paboc_sim::scenario::PAPER_TOML.replace("alpha = 1.0 ", "alpha = -1.0 ");
    let f = d.join("bad.toml");
    std::fs::write(&f, &src).expect("write");
    let out = paboc().arg("check").arg(&f).output().expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let line = src
        .lines()
        .position(|l| l.starts_with("alpha = -1.0"))
        .expect("line")
        + 1;
    assert!(
        err.contains(&format!("bad.toml:{line}:")) && err.contains("gains.alpha"),
        "{err}"
    );
    let out = paboc()
        .arg("check")
        .arg(d.join("missing.toml"))
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn design_json_has_every_follower() {
    let out = paboc().args(["design", "--json"]).output().expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("one JSON object");
    let f = v["followers"].as_array().expect("followers array");
    assert_eq!(f.len(), 6);
    assert_eq!(f[0]["id"], 1);
    for key in [
        "Pi",
        "Gamma",
        "P",
        "K",
        "H",
        "closed_loop_eigenvalues",
        "riccati_residual",
        "regulator_residual",
    ] {
        assert!(f[4].get(key).is_some(), "missing {key}: {}", f[4]);
    }
    assert_eq!(f[4]["Pi"].as_array().expect("rows").len(), 3);
}

#[test]
fn run_writes_complete_files() {
    let d = tmp("run");
    let out = paboc()
        .args([
            "run",
            "--protocol",
            "standard",
            "--t-end",
            "2",
            "--no-figures",
            "--out",
        ])
        .arg(&d)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let metrics = std::fs::read_to_string(d.join("metrics.csv")).expect("metrics.csv");
    let header = metrics.lines().next().expect("header");
    assert!(
        header.starts_with("t,esy_norm_1,") && header.contains("dist_6"),
        "{header}"
    );
    assert_eq!(metrics.lines().count(), 1 + 201, "rows at 0, 0.01, …, 2");
    assert!(d.join("trajectory.csv").exists() && d.join("run.mcap").exists());
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).expect("summary"))
            .expect("json");
    assert_eq!(summary["protocol"], "standard");
    assert_eq!(summary["status"]["kind"], "completed");
}

/// `paboc bench --scale` prints the scaling table (rows measured in child
/// processes); a malformed internal child specification is invalid input.
#[test]
fn bench_prints_the_scaling_table() {
    let d = tmp("bench-scale");
    let out = paboc()
        .args([
            "bench",
            "--runs",
            "1",
            "--scale",
            "--scale-sizes",
            "30,60",
            "--out",
        ])
        .arg(&d)
        .output()
        .expect("runs");
    let text = stdout_ok(&out);
    assert!(text.contains("median"), "{text}");
    assert!(text.contains("memory bandwidth (triad"), "{text}");
    for n in ["30", "60"] {
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| l.split_whitespace().next() == Some(n))
            .collect();
        // One in-memory row (15 fields) and one TOML row (7 fields).
        assert_eq!(rows.len(), 2, "{text}");
        assert_eq!(rows[0].split_whitespace().count(), 15, "{}", rows[0]);
        assert_eq!(rows[1].split_whitespace().count(), 7, "{}", rows[1]);
    }
    let bad = paboc()
        .args(["bench", "--scale-child", "mem:zero:1"])
        .output()
        .expect("runs");
    assert_eq!(bad.status.code(), Some(2));
}

/// `paboc bench --peer` with a stand-in interpreter: the SciPy peer "runs"
/// and reports metrics that differ from paboc's (exit 1, DIFFER, its
/// counters and both ratios printed), the compiled peers report a missing
/// module and are skipped with that module named, and paboc's row carries its
/// in-process integration time.
#[test]
#[cfg(unix)]
fn bench_peer_rows_skip_missing_modules_and_flag_disagreement() {
    use std::os::unix::fs::PermissionsExt as _;
    let d = tmp("bench-peer");
    std::fs::create_dir_all(&d).unwrap();
    let fake = d.join("fake-python");
    std::fs::write(
        &fake,
        "#!/bin/sh\ncase \"$1\" in\n*paper_compiled.py) echo \"paper_compiled.py: Python module 'sksundae' is not available (x)\" >&2; exit 3;;\nesac\necho '{\"wall_integration_s\": 0.5, \"rhs_calls\": 1234, \"njev\": 7, \"nlu\": 9, \"max_dist_5_8\": 1.0, \"max_dist_10_20\": 1.0, \"dist_end\": 1.0}'\n",
    )
    .unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let out = paboc()
        .args(["bench", "--rounds", "2", "--peer", "--python"])
        .arg(&fake)
        .arg("--out")
        .arg(d.join("o"))
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    let lsoda = text
        .lines()
        .find(|l| l.starts_with("SciPy LSODA"))
        .unwrap_or_else(|| panic!("{text}"));
    assert!(
        lsoda.contains("DIFFER") && lsoda.contains("1234"),
        "{lsoda}"
    );
    // 500 ms of integration against paboc's: a finite ratio is printed.
    let fields: Vec<&str> = lsoda.split_whitespace().collect();
    assert!(fields.contains(&"500.00"), "{lsoda}");
    for peer in ["CVODE (numba RHS)", "LSODA (numba RHS)"] {
        let row = text
            .lines()
            .find(|l| l.starts_with(peer))
            .unwrap_or_else(|| panic!("{text}"));
        assert!(
            row.contains("skipped") && row.contains("'sksundae'"),
            "{row}"
        );
    }
    let ours = text
        .lines()
        .find(|l| l.starts_with("paboc "))
        .unwrap_or_else(|| panic!("{text}"));
    let integ: f64 = ours.split_whitespace().nth(3).unwrap().parse().unwrap();
    assert!(integ > 0.0, "{ours}");
    let s = summary(&d.join("o/paboc"));
    let (wall, integ_s) = (
        s["wall_time_s"].as_f64().unwrap(),
        s["wall_integration_s"].as_f64().unwrap(),
    );
    assert!(integ_s > 0.0 && integ_s < wall, "{integ_s} vs {wall}");
}

fn summary(dir: &std::path::Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&text).expect("json")
}

#[test]
fn run_with_set_overrides_changes_the_result_and_records_them() {
    let base = tmp("set-base");
    let over = tmp("set-over");
    let out = paboc()
        .args(["run", "--no-figures", "--t-end", "1", "--out"])
        .arg(&base)
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(0));
    let out = paboc()
        .args(["run", "--no-figures", "--t-end", "1"])
        .args([
            "--set",
            "gains.q=2",
            "--set",
            "attack[0].kappa=0.1",
            "--out",
        ])
        .arg(&over)
        .output()
        .expect("runs");
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (a, b) = (summary(&base), summary(&over));
    assert_eq!(
        b["overrides"],
        serde_json::json!(["gains.q=2", "attack[0].kappa=0.1"])
    );
    assert_eq!(a["overrides"], serde_json::json!([]));
    // A doubled coupling gain changes the observers, hence every distance.
    assert_ne!(a["final_dist"], b["final_dist"]);
}

#[test]
fn bad_set_key_or_type_exits_2_naming_the_key() {
    let cases = [
        ("gains.q=big", "gains.q", ":99:"),
        ("gains.nope=1", "gains.nope", "--set gains.nope=1"),
        ("attack[99].kappa=1", "attack[99].kappa", "out of range"),
        (
            "leader[0].x0=[[1]]",
            "leader[0].x0",
            "expected an array of numbers",
        ),
    ];
    for (spec, key, more) in cases {
        let out = paboc()
            .args(["run", "--no-figures", "--set", spec, "--out"])
            .arg(tmp("set-bad"))
            .output()
            .expect("runs");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{spec}: {err}");
        assert!(err.contains(key) && err.contains(more), "{spec}: {err}");
    }
    // Malformed KEY=VALUE is a usage error (clap's exit code 2).
    let out = paboc()
        .args(["check", "--set", "gains.q"])
        .output()
        .expect("runs");
    assert_eq!(out.status.code(), Some(2));
    // The microgrid kind takes overrides too.
    let out = paboc()
        .args([
            "microgrid",
            "--no-figures",
            "--set",
            "secondary.nope=1",
            "--out",
        ])
        .arg(tmp("set-mg"))
        .output()
        .expect("runs");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("secondary.nope") || err.contains("secondary"),
        "{err}"
    );
}

#[test]
fn check_with_a_sign_flip_override_fails_with_exit_1() {
    let out = paboc()
        .args(["check", "--set", "graph.edges[0].weight=-1"])
        .output()
        .expect("runs");
    let text = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{text}");
    assert!(text.contains("not balanced"), "{text}");
}
