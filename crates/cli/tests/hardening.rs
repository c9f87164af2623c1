//! Hardening of the `paboc` binary: absurd input is rejected naming the field
//! or assumption, diverging and interrupted runs leave complete, readable
//! files, and the outputs are read back by an independent (Python) reader.

use std::path::{Path, PathBuf};
use std::process::Command;

use paboc_sim::scenario::PAPER_TOML;

mod common;
use common::{paboc, text};

fn tmp(name: &str) -> PathBuf {
    common::tmp("paboc-hardening", name)
}

/// `paboc run SCENARIO --no-figures --out OUT`; asserts exit code 0 and
/// returns stdout and stderr.
fn run_ok(scenario: &Path, out: &Path) -> String {
    let o = paboc()
        .arg("run")
        .arg(scenario)
        .arg("--no-figures")
        .arg("--out")
        .arg(out)
        .output()
        .expect("runs");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    t
}

/// The paper scenario with `from` replaced (once) by `to`, written to a temp file.
fn mutated(name: &str, edits: &[(&str, &str)]) -> (PathBuf, PathBuf) {
    let d = tmp(name);
    let f = common::paper_variant(&d.join(format!("{name}.toml")), edits);
    (d, f)
}

fn rejected_at_parse(name: &str, edit: (&str, &str), field: &str, line: usize) {
    let (_d, f) = mutated(name, &[edit]);
    for cmd in ["check", "design", "run"] {
        let o = paboc().arg(cmd).arg(&f).output().expect("runs");
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{cmd}: {t}");
        assert!(t.contains(field), "{cmd}: field {field} not named: {t}");
        assert!(
            t.contains(&format!("{}:{line}:", f.display())),
            "{cmd}: line {line} not named: {t}"
        );
    }
}

fn line_of(needle: &str) -> usize {
    PAPER_TOML
        .lines()
        .position(|l| l.contains(needle))
        .expect("line")
        + 1
}

#[test]
fn nan_end_time_is_rejected_naming_the_field() {
    rejected_at_parse(
        "nan",
        ("t_end = 20.0", "t_end = nan"),
        "simulation.t_end",
        line_of("t_end = 20.0"),
    );
}

#[test]
fn infinite_initial_state_is_rejected_naming_the_field() {
    rejected_at_parse(
        "inf",
        ("x0 = [1.0, 0.0]", "x0 = [inf, 0.0]"),
        "leader[1].x0",
        line_of("x0 = [1.0, 0.0]"),
    );
}

#[test]
fn negative_end_time_is_rejected() {
    rejected_at_parse(
        "neg",
        ("t_end = 20.0", "t_end = -5.0"),
        "simulation.t_end",
        line_of("t_end = 20.0"),
    );
}

#[test]
fn zero_record_interval_is_rejected() {
    rejected_at_parse(
        "zri",
        ("record_interval = 0.01", "record_interval = 0.0"),
        "simulation.record_interval",
        line_of("record_interval = 0.01"),
    );
}

#[test]
fn huge_negative_gain_is_rejected() {
    rejected_at_parse(
        "gain",
        ("q = 1.0 ", "q = -1e308 "),
        "q",
        line_of("q = 1.0 "),
    );
}

#[test]
fn singular_u_fails_design_and_run_naming_u() {
    let (_d, f) = mutated(
        "singular_u",
        &[(
            "Q = [[3.0, 0.0], [0.0, 3.0]]\nU = [[1.0, 0.0], [0.0, 1.0]]",
            "Q = [[3.0, 0.0], [0.0, 3.0]]\nU = [[1.0, 1.0], [1.0, 1.0]]",
        )],
    );
    for cmd in ["design", "run"] {
        let o = paboc().arg(cmd).arg(&f).output().expect("runs");
        let t = text(&o);
        assert_eq!(o.status.code(), Some(1), "{cmd}: {t}");
        if cmd == "design" {
            assert!(t.contains("design of follower 1"), "{cmd}: {t}");
        } else {
            // run checks first: the design item names the follower and U's location.
            assert!(
                t.contains("[FAIL] Design") && t.contains("[follower 1]"),
                "{cmd}: {t}"
            );
            assert!(t.contains("follower_type.type_a.U"), "{cmd}: {t}");
        }
        assert!(
            t.contains("matrix U is not positive definite"),
            "{cmd}: {t}"
        );
    }
}

#[test]
fn s_with_eigenvalues_off_the_imaginary_axis_fails_assumption_2() {
    let (_d, f) = mutated(
        "s_unstable",
        &[(
            "S = [[0.0, -2.0], [1.0, 0.0]]",
            "S = [[0.5, -2.0], [1.0, 0.0]]",
        )],
    );
    let o = paboc().arg("check").arg(&f).output().expect("runs");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("[FAIL] Assumption 2"), "{t}");
    assert!(t.contains("has non-zero real part"), "{t}");
}

/// Parses a CSV written by the tool: header, then rows of numbers with the
/// header's field count.
fn parse_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let src = std::fs::read_to_string(path).expect("csv readable");
    let mut lines = src.lines();
    let header: Vec<String> = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| {
            let r: Vec<f64> = l
                .split(',')
                .map(|v| {
                    v.parse::<f64>()
                        .unwrap_or_else(|_| panic!("bad number {v:?}"))
                })
                .collect();
            assert_eq!(r.len(), header.len(), "row {l}");
            r
        })
        .collect();
    (header, rows)
}

fn summary(dir: &Path) -> serde_json::Value {
    let s = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str(&s).expect("summary.json parses")
}

/// Every record time from 0 to t_reached, each once.
fn assert_complete(dir: &Path, rows: &[Vec<f64>], dt: f64) -> f64 {
    let s = summary(dir);
    let t_reached = s["t_reached"].as_f64().expect("t_reached");
    let last = rows.last().expect("rows")[0];
    assert!((last - t_reached).abs() < 1e-9, "{last} vs {t_reached}");
    let expected = (t_reached / dt).floor() as usize + 1;
    assert!(
        rows.len() == expected || rows.len() == expected + 1,
        "{} rows up to t = {t_reached}, expected {expected}",
        rows.len()
    );
    for w in rows.windows(2) {
        assert!(w[1][0] > w[0][0], "times not increasing");
    }
    t_reached
}

#[test]
fn blow_up_stops_cleanly_with_complete_files() {
    // The standard protocol diverges after the onset at 8 s; a bound of 50
    // stops it soon after.
    let (d, f) = mutated(
        "blowup",
        &[
            ("blow_up = 1.0e12", "blow_up = 50.0"),
            ("protocol = \"proposed\"", "protocol = \"standard\""),
        ],
    );
    let out = d.join("out");
    let t = run_ok(&f, &out);
    assert!(t.contains("blow-up bound"), "{t}");
    let s = summary(&out);
    assert_eq!(s["status"]["kind"], "blow_up", "{s}");
    let (header, rows) = parse_csv(&out.join("metrics.csv"));
    assert_eq!(header[0], "t");
    let t_reached = assert_complete(&out, &rows, 0.01);
    assert!(t_reached > 8.0 && t_reached < 20.0, "{t_reached}");
    // Every recorded value before the stop is finite.
    assert!(rows.iter().flatten().all(|v| v.is_finite()));
    assert!(out.join("run.mcap").metadata().expect("mcap").len() > 0);
    let (_, traj) = parse_csv(&out.join("trajectory.csv"));
    assert_eq!(traj.len(), rows.len());
}

#[test]
fn exp_theta_overflow_stops_with_a_clear_message() {
    // A super-exponential observer attack drives ϑ up until exp(ϑ)·ξ overflows.
    let (d, f) = mutated(
        "overflow",
        &[(
            "layer = \"observer\"\nkind = \"exponential\"\nonset = 8.0\nk = [-3.2, 2.1]\nkappa = [0.23, 0.45]",
            "layer = \"observer\"\nkind = \"super_exponential\"\nonset = 1.0\nk = [-3.2, 2.1]\nrate = [2.0, 2.0]",
        )],
    );
    let out = d.join("out");
    // The precision horizon is reached first (|γ| ≈ 7e12 at t ≈ 3.8 s, where
    // ε·|γ| passes 10⁻³ of the hull): the run stops there, named, exit 1,
    // before exp(ϑ) overflows.
    let o = paboc()
        .arg("run")
        .arg(&f)
        .arg("--no-figures")
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(1), "{t}");
    assert!(t.contains("precision lost"), "{t}");
    let s = summary(&out);
    let kind = s["status"]["kind"].as_str().expect("kind").to_owned();
    assert_eq!(kind, "precision_lost", "{s}");
    let (_, rows) = parse_csv(&out.join("metrics.csv"));
    let t_reached = assert_complete(&out, &rows, 0.01);
    assert!(t_reached < 20.0, "{t_reached}");
}

#[cfg(unix)]
#[test]
fn ctrl_c_finishes_the_files() {
    let d = tmp("ctrlc");
    let f = common::long_scenario(&d);
    let out = d.join("out");
    let child = paboc()
        .arg("run")
        .arg(&f)
        .arg("--no-figures")
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("spawns");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let status = Command::new("kill")
        .arg("-INT")
        .arg(child.id().to_string())
        .status()
        .expect("kill");
    assert!(status.success());
    let o = child.wait_with_output().expect("waits");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(130), "{t}");
    assert!(t.contains("interrupted"), "{t}");
    let s = summary(&out);
    assert_eq!(s["status"]["kind"], "interrupted", "{s}");
    let (_, rows) = parse_csv(&out.join("metrics.csv"));
    let t_reached = assert_complete(&out, &rows, 0.01);
    assert!(t_reached < 1000.0);
    let (_, traj) = parse_csv(&out.join("trajectory.csv"));
    assert_eq!(traj.len(), rows.len());
    // No temporary file is left behind.
    for e in std::fs::read_dir(&out).expect("dir") {
        let name = e.expect("entry").file_name().to_string_lossy().into_owned();
        assert!(!name.contains(".tmp"), "leftover {name}");
    }
}

#[test]
fn outputs_are_read_back_by_the_python_mcap_package_and_csv_module() {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/python/read_outputs.py");
    let Ok(probe) = Command::new("python3").arg("--version").output() else {
        eprintln!("SKIPPED: python3 not found (CI installs it; see .ci/run)");
        return;
    };
    assert!(probe.status.success());
    let d = tmp("python");
    let out = d.join("out");
    let o = paboc()
        .args(["run", "--no-figures", "--t-end", "3", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let r = Command::new("python3")
        .arg(&script)
        .arg(&out)
        .output()
        .expect("python3 runs");
    let t = text(&r);
    if r.status.code() == Some(3) {
        eprintln!("SKIPPED: {t} (pip install -r tests/python/requirements.txt; CI does)");
        return;
    }
    assert_eq!(r.status.code(), Some(0), "{t}");
    assert!(t.contains("read_outputs: OK"), "{t}");
    assert!(t.contains("/metrics: 301 messages"), "{t}");
}

#[test]
fn eavesdrop_command_writes_table_csv_and_doc() {
    let d = tmp("eavesdrop");
    let out = d.join("out");
    let doc = d.join("privacy.md");
    let o = paboc()
        .arg("eavesdrop")
        .arg("--out")
        .arg(&out)
        .arg("--doc")
        .arg(&doc)
        .output()
        .expect("runs");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(t.contains("least squares"), "{t}");
    let csv = std::fs::read_to_string(out.join("eavesdrop.csv")).expect("csv");
    // 3 leaders and 6 followers, 6 windows each, plus the header.
    assert_eq!(csv.lines().count(), 1 + 9 * 6, "{csv}");
    let md = std::fs::read_to_string(&doc).expect("doc");
    assert!(md.starts_with("# Privacy"), "{md}");
    assert!(md.contains("paboc eavesdrop"), "{md}");
}
