//! Helpers shared by the integration tests of the `paboc` binary.

// Reason: each test binary uses only some of the helpers.
#![allow(dead_code)]

use std::path::PathBuf;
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
