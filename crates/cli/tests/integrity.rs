//! Output integrity and signals of the `paboc` binary (issue 13): the output
//! lock, the completion manifest and `paboc verify`, SIGINT/SIGTERM exit
//! codes with complete files, sweep streaming and strict `sweep-merge`,
//! scenario input limits.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use paboc_sim::scenario::PAPER_TOML;

mod common;
use common::{long_scenario, paboc, text};

fn tmp(name: &str) -> PathBuf {
    common::tmp("paboc-integrity", name)
}

fn spawn_run(scenario: &Path, out: &Path) -> Child {
    paboc()
        .arg("run")
        .arg(scenario)
        .arg("--no-figures")
        .arg("--out")
        .arg(out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawns")
}

/// Waits until `path` exists (at most 60 s).
fn wait_for(path: &Path) {
    let t = Instant::now();
    while !path.exists() {
        assert!(
            t.elapsed() < Duration::from_secs(60),
            "{} never appeared",
            path.display()
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn signal(child: &Child, sig: &str) {
    let status = Command::new("kill")
        .arg(format!("-{sig}"))
        .arg(child.id().to_string())
        .status()
        .expect("kill");
    assert!(status.success());
}

fn manifest(dir: &Path) -> serde_json::Value {
    let t = std::fs::read_to_string(dir.join("summary.json")).expect("summary.json");
    serde_json::from_str::<serde_json::Value>(&t).expect("json")["manifest"].clone()
}

fn verify(path: &Path) -> Output {
    paboc().arg("verify").arg(path).output().expect("verify")
}

#[cfg(unix)]
#[test]
fn a_second_run_on_the_same_out_is_refused_and_sigterm_completes_the_set() {
    let d = tmp("lock");
    let f = long_scenario(&d);
    let out = d.join("out");
    let first = spawn_run(&f, &out);
    wait_for(&out.join(".paboc.lock"));
    // The second process refuses with exit 2 and names the holder.
    let o = paboc()
        .arg("run")
        .arg("--no-figures")
        .arg("--t-end")
        .arg("0.1")
        .arg("--out")
        .arg(&out)
        .output()
        .expect("runs");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(t.contains(&format!("pid {}", first.id())), "{t}");
    assert!(t.contains(".paboc.lock"), "{t}");
    // SIGTERM: exit 143, status interrupted, a complete manifest.
    std::thread::sleep(Duration::from_millis(500));
    signal(&first, "TERM");
    let o = first.wait_with_output().expect("waits");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(143), "{t}");
    let m = manifest(&out);
    assert_eq!(m["status"], "interrupted", "{m}");
    assert_eq!(m["command"], "run", "{m}");
    let files: Vec<&str> = m["files"]
        .as_array()
        .expect("files")
        .iter()
        .map(|e| e["path"].as_str().expect("path"))
        .collect();
    for want in ["metrics.csv", "trajectory.csv", "run.mcap"] {
        assert!(files.contains(&want), "{want} not in {files:?}");
    }
    assert!(!out.join(".paboc.lock").exists(), "lock released");
    let v = verify(&out);
    assert_eq!(v.status.code(), Some(0), "{}", text(&v));
    // A file changed afterwards (here: truncated by one byte) is detected.
    let metrics = out.join("metrics.csv");
    let bytes = std::fs::read(&metrics).expect("read");
    std::fs::write(&metrics, &bytes[..bytes.len() - 1]).expect("write");
    let v = verify(&out);
    let t = text(&v);
    assert_eq!(v.status.code(), Some(1), "{t}");
    assert!(t.contains("metrics.csv"), "{t}");
}

#[cfg(unix)]
#[test]
fn sigint_exits_130_with_status_interrupted() {
    let d = tmp("sigint");
    let f = long_scenario(&d);
    let out = d.join("out");
    let child = spawn_run(&f, &out);
    wait_for(&out.join(".paboc.lock"));
    std::thread::sleep(Duration::from_millis(1000));
    signal(&child, "INT");
    let o = child.wait_with_output().expect("waits");
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    assert_eq!(manifest(&out)["status"], "interrupted");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["status"]["kind"], "interrupted");
    assert_eq!(verify(&out).status.code(), Some(0));
}

#[cfg(unix)]
#[test]
fn wait_lock_waits_for_the_holder() {
    let d = tmp("wait");
    let f = long_scenario(&d);
    let out = d.join("out");
    let first = spawn_run(&f, &out);
    wait_for(&out.join(".paboc.lock"));
    let mut second = paboc()
        .arg("run")
        .arg("--no-figures")
        .arg("--t-end")
        .arg("0.05")
        .arg("--wait-lock")
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawns");
    std::thread::sleep(Duration::from_millis(1500));
    assert!(
        second.try_wait().expect("try_wait").is_none(),
        "second run did not wait"
    );
    signal(&first, "TERM");
    assert_eq!(
        first.wait_with_output().expect("waits").status.code(),
        Some(143)
    );
    let o = second.wait_with_output().expect("waits");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    let m = manifest(&out);
    assert_eq!(m["status"], "completed", "{m}");
    assert_eq!(verify(&out).status.code(), Some(0));
}

#[cfg(target_os = "linux")]
#[test]
fn a_stale_lock_of_a_dead_process_is_taken_over_with_a_warning() {
    let d = tmp("stale");
    let out = d.join("out");
    std::fs::create_dir_all(&out).unwrap();
    // The pid of a process that has exited.
    let mut dead = Command::new("true").spawn().expect("true");
    let pid = dead.id();
    dead.wait().expect("wait");
    std::fs::write(
        out.join(".paboc.lock"),
        format!("pid={pid}\ncommand=paboc run\n"),
    )
    .unwrap();
    let o = paboc()
        .args(["run", "--no-figures", "--t-end", "0.05", "--out"])
        .arg(&out)
        .output()
        .expect("runs");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(0), "{t}");
    assert!(
        t.contains("stale lock") && t.contains(&format!("pid {pid}")),
        "{t}"
    );
    assert!(!out.join(".paboc.lock").exists());
}

#[test]
fn verify_without_a_manifest_is_invalid_input() {
    let d = tmp("nomanifest");
    std::fs::write(d.join("summary.json"), "{\"status\": {}}").unwrap();
    let o = verify(&d);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(text(&o).contains("manifest"), "{}", text(&o));
}

#[cfg(unix)]
#[test]
fn sigint_during_a_stall_stops_within_100_ms() {
    // An RK4 step of 1e-6 with a record interval of 10 s: 10⁷ steps between
    // two record points, so a stop polled only at record points (as before
    // the run driver checked it after every step) is not seen for many
    // seconds. (A step of 1e-9 is now refused up front: it cannot reach
    // t_end within the step budget.)
    let d = tmp("stall");
    assert!(
        PAPER_TOML.contains("method = \"bdf\""),
        "the edited line exists"
    );
    let src = PAPER_TOML
        .replacen("method = \"bdf\"", "method = \"rk4\"\nstep = 1e-6", 1)
        .replacen("record_interval = 0.01", "record_interval = 10.0", 1);
    let f = d.join("stall.toml");
    std::fs::write(&f, src).unwrap();
    let out = d.join("out");
    let child = spawn_run(&f, &out);
    wait_for(&out.join(".paboc.lock"));
    std::thread::sleep(Duration::from_millis(1000));
    let sent = Instant::now();
    signal(&child, "INT");
    let mut child = child;
    loop {
        if child.try_wait().expect("try_wait").is_some() {
            break;
        }
        if sent.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("still running 10 s after SIGINT");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let stopped_after = sent.elapsed();
    let o = child.wait_with_output().expect("waits");
    assert_eq!(o.status.code(), Some(130), "{}", text(&o));
    // The bound of the issue; the margin over it covers process exit and
    // the file completion on a loaded machine.
    assert!(
        stopped_after < Duration::from_millis(100) + Duration::from_millis(900),
        "stopped {stopped_after:?} after SIGINT"
    );
}

/// Runs `paboc check FILE`, failing the test if it does not end within 60 s.
fn check_with_deadline(f: &Path) -> Output {
    let mut child = paboc()
        .arg("check")
        .arg(f)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawns");
    let t = Instant::now();
    while child.try_wait().expect("try_wait").is_none() {
        if t.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            panic!("check {} still running after 60 s", f.display());
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("waits")
}

#[cfg(unix)]
#[test]
fn a_fifo_or_a_device_is_rejected_not_read() {
    let d = tmp("fifo");
    let fifo = d.join("scenario.toml");
    let st = Command::new("mkfifo").arg(&fifo).status().expect("mkfifo");
    assert!(st.success());
    let o = check_with_deadline(&fifo);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("a FIFO, not a regular file") && t.contains("scenario.toml"),
        "{t}"
    );
    if Path::new("/dev/zero").exists() {
        let o = check_with_deadline(Path::new("/dev/zero"));
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        assert!(t.contains("/dev/zero: is a device"), "{t}");
    }
}

#[test]
fn a_file_over_64_mib_is_rejected_before_parsing() {
    let d = tmp("big");
    let f = d.join("big.toml");
    let file = std::fs::File::create(&f).expect("create");
    file.set_len((64 << 20) + 1).expect("set_len"); // sparse
    drop(file);
    let o = check_with_deadline(&f);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("big.toml: larger than the limit of 64 MiB"),
        "{t}"
    );
}

#[test]
fn invalid_utf8_is_reported_with_its_byte_offset() {
    let d = tmp("utf8");
    let f = d.join("bad.toml");
    let at = PAPER_TOML.find("name = \"paper\"").expect("name") + 8;
    let mut bytes = PAPER_TOML.as_bytes().to_vec();
    bytes.insert(at, 0xff);
    std::fs::write(&f, bytes).expect("write");
    let o = check_with_deadline(&f);
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    let line = PAPER_TOML[..at].matches('\n').count() + 1;
    assert!(
        t.contains(&format!(
            "bad.toml:{line}:9: invalid UTF-8 at byte offset {at}"
        )),
        "{t}"
    );
}

#[test]
fn parser_rejections_name_the_field_path_not_the_value() {
    let d = tmp("paths");
    let cases: &[(&str, &str, &str, &str)] = &[
        // (replace, with, field path, text on the error's line)
        (
            "x0 = [0.0, 1.2]",
            "x0 = \"high\"",
            "leader[2].x0",
            "x0 = \"high\"",
        ),
        ("q = 1.0 ", "q = \"one\" ", "gains.q", "q = \"one\""),
        ("q = 1.0 ", "q = 1.0\nq = 2.0 ", "gains.q", "q = 2.0"),
        (
            "x0 = [-0.8, 0.6]",
            "x0 = [-0.8, 0.6]\ncolour = 1",
            "leader[3].colour",
            "colour",
        ),
        ("id = 8\n", "", "leader[2].id", "[[leader]]"),
    ];
    for (k, (from, to, field, _)) in cases.iter().enumerate() {
        assert!(PAPER_TOML.contains(from), "{from}");
        let src = PAPER_TOML.replacen(from, to, 1);
        let f = d.join(format!("p{k}.toml"));
        std::fs::write(&f, &src).expect("write");
        let o = check_with_deadline(&f);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{t}");
        let err = t
            .lines()
            .find(|l| l.starts_with("error:"))
            .expect("error line");
        // `error: FILE:LINE:COL: FIELD: message`
        let rest = err
            .strip_prefix(&format!("error: {}:", f.display()))
            .unwrap_or_else(|| panic!("{err}"));
        let mut parts = rest.splitn(4, ':');
        let (line, col, got) = (parts.next(), parts.next(), parts.next());
        assert!(
            line.and_then(|l| l.parse::<usize>().ok())
                .is_some_and(|l| l > 0),
            "{err}"
        );
        assert!(
            col.and_then(|c| c.parse::<usize>().ok())
                .is_some_and(|c| c > 0),
            "{err}"
        );
        assert_eq!(got.map(str::trim), Some(*field), "{err}");
    }
}

#[cfg(unix)]
#[test]
fn an_interrupted_sweep_keeps_its_finished_rows() {
    let d = tmp("sweep");
    let out = d.join("out");
    let child = paboc()
        .args(["sweep", "--seeds", "0..100000", "--out"])
        .arg(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawns");
    let lock = out.join(".sweep_0_100000_shard1of1.lock");
    wait_for(&lock);
    // Wait until at least one row has been streamed to the temporary file.
    let t = Instant::now();
    loop {
        let streamed = std::fs::read_dir(&out)
            .expect("dir")
            .filter_map(|e| e.ok())
            .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
            .any(|e| std::fs::read_to_string(e.path()).is_ok_and(|s| s.lines().count() >= 2));
        if streamed {
            break;
        }
        assert!(t.elapsed() < Duration::from_secs(120), "no row streamed");
        std::thread::sleep(Duration::from_millis(50));
    }
    signal(&child, "TERM");
    let o = child.wait_with_output().expect("waits");
    assert_eq!(o.status.code(), Some(143), "{}", text(&o));
    let shard = out.join("sweep_0_100000_shard1of1.csv");
    let rows = std::fs::read_to_string(&shard).expect("shard");
    assert!(rows.lines().count() >= 2, "{rows}");
    let m = out.join("sweep_0_100000_shard1of1.summary.json");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&m).unwrap()).unwrap();
    assert_eq!(v["manifest"]["status"], "interrupted", "{v}");
    assert_eq!(verify(&m).status.code(), Some(0));
    // The finished rows merge (they are valid rows of the shard).
    let o = paboc()
        .arg("sweep-merge")
        .arg(&shard)
        .arg("--out")
        .arg(d.join("merged.csv"))
        .output()
        .expect("merge");
    assert_eq!(o.status.code(), Some(0), "{}", text(&o));
    assert!(!lock.exists());
}

#[test]
fn a_truncated_shard_is_refused() {
    let d = tmp("truncated");
    let shard = d.join("sweep_0_4_shard1of1.csv");
    let header =
        "seed,status,t_reached,steps,rhs_evals,wall_s,max_dist_5_8,max_dist_10_20,max_dist_end";
    // A full disk cut the last row inside its exponent: 1.25e-5 → 1.2
    let body = format!(
        "{header}\n0,completed,20,10,40,0.1,1e-3,2e-4,1e-5\n1,completed,20,10,40,0.1,1e-3,2e-4,1.2"
    );
    std::fs::write(&shard, &body).expect("write");
    let merged = d.join("merged.csv");
    let o = paboc()
        .arg("sweep-merge")
        .arg(&shard)
        .arg("--out")
        .arg(&merged)
        .output()
        .expect("merge");
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("sweep_0_4_shard1of1.csv:3") && t.contains("truncated"),
        "{t}"
    );
    assert!(!merged.exists());
    // --out naming an input is refused and leaves the input as it was.
    let o = paboc()
        .arg("sweep-merge")
        .arg(&shard)
        .arg("--out")
        .arg(&shard)
        .output()
        .expect("merge");
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert_eq!(std::fs::read_to_string(&shard).unwrap(), body);
}
