//! Helpers shared by the integration tests of the `paboc` binary.

// Reason: each test binary uses only some of the helpers.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The `paboc` binary built for this test run.
pub fn paboc() -> Command {
    Command::new(env!("CARGO_BIN_EXE_paboc"))
}

/// A fresh, empty temp directory `<prefix>-<pid>-<name>`.
pub fn tmp(prefix: &str, name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// Asserts exit code 0 (showing stdout and stderr otherwise) and returns stdout.
pub fn stdout_ok(out: &Output) -> String {
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    text
}

/// stdout and stderr of a finished command, one after the other.
pub fn text(o: &Output) -> String {
    format!(
        "{}\n{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// Writes the paper scenario with each `from` replaced (once, each asserted
/// present) by its `to` to `file`, and returns `file`.
pub fn paper_variant(file: &Path, edits: &[(&str, &str)]) -> PathBuf {
    let mut src = paboc_sim::scenario::PAPER_TOML.to_owned();
    for (from, to) in edits {
        assert!(src.contains(from), "paper.toml has no {from:?}");
        src = src.replacen(from, to, 1);
    }
    std::fs::write(file, src).expect("write the scenario variant");
    file.to_path_buf()
}

/// The paper scenario without attacks and with a 1000 s horizon, written to
/// `dir/long.toml`: the literal compensator chatters and the adaptive
/// integrator crawls, far longer than any test (for interrupting a run).
pub fn long_scenario(dir: &Path) -> PathBuf {
    let paper = paboc_sim::scenario::PAPER_TOML;
    let start = paper.find("[[attack]]").expect("attacks");
    let end = paper.find("[simulation]").expect("simulation");
    let src = format!("{}{}", &paper[..start], &paper[end..]).replacen(
        "t_end = 20.0",
        "t_end = 1000.0",
        1,
    );
    let f = dir.join("long.toml");
    std::fs::write(&f, src).expect("write");
    f
}
