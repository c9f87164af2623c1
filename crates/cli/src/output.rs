//! What every long command shares: the signal handler (SIGINT, SIGTERM),
//! the output-directory lock, the completion manifest, and `paboc verify`.
//!
//! Signals: the first SIGINT or SIGTERM sets the stop flag that the run
//! drivers poll; the command then completes its files with status
//! `interrupted`, writes its manifest and exits with 130 (SIGINT) or 143
//! (SIGTERM), the shells' codes for death by those signals. A second signal
//! of the same kind ends the process at once with that code (for a run that
//! does not reach its next stop check).

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use paboc_sim::record::{OutputLock, verify, write_manifest};

/// Exit code after SIGINT (128 + 2).
pub const EXIT_SIGINT: u8 = 130;
/// Exit code after SIGTERM (128 + 15).
pub const EXIT_SIGTERM: u8 = 143;

/// The flags set by the signal handler.
#[derive(Debug, Clone)]
pub struct Signals {
    /// Set by SIGINT or SIGTERM: the run drivers' stop flag.
    pub stop: Arc<AtomicBool>,
    int: Arc<AtomicBool>,
    term: Arc<AtomicBool>,
}

impl Signals {
    /// Installs the handlers for SIGINT and SIGTERM. A handler that cannot
    /// be installed is reported on stderr; the flags then stay unset.
    pub fn install() -> Signals {
        use signal_hook::consts::{SIGINT, SIGTERM};
        use signal_hook::flag;
        let s = Signals {
            stop: Arc::new(AtomicBool::new(false)),
            int: Arc::new(AtomicBool::new(false)),
            term: Arc::new(AtomicBool::new(false)),
        };
        for (sig, mine, code) in [
            (SIGINT, &s.int, EXIT_SIGINT),
            (SIGTERM, &s.term, EXIT_SIGTERM),
        ] {
            // The conditional shutdown goes first: it sees the flag unset on
            // the first signal and set on the second.
            let r = flag::register_conditional_shutdown(sig, i32::from(code), Arc::clone(mine))
                .and_then(|_| flag::register(sig, Arc::clone(mine)))
                .and_then(|_| flag::register(sig, Arc::clone(&s.stop)));
            if let Err(e) = r {
                eprintln!("warning: cannot install the handler of signal {sig}: {e}");
            }
        }
        s
    }

    /// Whether a stop was requested.
    pub fn stopped(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// 143 after SIGTERM, 130 after SIGINT, `None` otherwise.
    pub fn exit_code(&self) -> Option<u8> {
        if self.term.load(Ordering::Relaxed) {
            Some(EXIT_SIGTERM)
        } else if self.int.load(Ordering::Relaxed) || self.stopped() {
            Some(EXIT_SIGINT)
        } else {
            None
        }
    }

    /// `interrupted` after a stop request, else `completed`.
    pub fn status(&self) -> &'static str {
        if self.stopped() {
            "interrupted"
        } else {
            "completed"
        }
    }

    /// `code`, or the signal's exit code after a stop request.
    pub fn code_or(&self, code: u8) -> u8 {
        self.exit_code().unwrap_or(code)
    }
}

/// Takes the lock of the output directory `dir` (creating it), waiting
/// for it when `wait` (until a stop request). Warns when a stale lock is
/// taken over.
///
/// # Errors
/// The directory is locked by a live process (naming it), or I/O.
pub fn lock(dir: &Path, wait: bool, signals: &Signals) -> anyhow::Result<OutputLock> {
    let command: Vec<String> = std::env::args().collect();
    let lock = OutputLock::acquire(
        dir,
        &command.join(" "),
        wait.then_some(signals.stop.as_ref()),
    )?;
    if let Some(h) = lock.taken_over() {
        eprintln!(
            "warning: took over the stale lock {} of {h} (that process no longer runs)",
            lock.path().display()
        );
    }
    Ok(lock)
}

/// Writes the manifest `<dir>/summary.json` of the files this process wrote
/// under `dir`, last, with the status of `signals`.
///
/// # Errors
/// I/O.
pub fn finish_set(dir: &Path, command: &str, signals: &Signals) -> anyhow::Result<()> {
    let path = dir.join(paboc_sim::record::manifest::SUMMARY_FILE_NAME);
    write_manifest(&path, dir, command, signals.status())
        .with_context(|| format!("writing the manifest {}", path.display()))?;
    Ok(())
}

/// `paboc verify PATH`: 0 when every file of the manifest matches, 1 when one
/// is missing or differs (each named on stderr), 2 when there is no valid
/// manifest.
///
/// # Errors
/// The manifest cannot be read or is not one.
pub fn verify_cmd(path: &Path) -> anyhow::Result<u8> {
    let v = verify(path)?;
    for p in &v.problems {
        eprintln!("MISMATCH {p}");
    }
    let m = &v.manifest;
    if v.ok() {
        println!(
            "{}: {} files match (command {}, status {})",
            v.manifest_path.display(),
            m.files.len(),
            m.command,
            m.status
        );
        Ok(0)
    } else {
        println!(
            "{}: {} of {} files do not match the manifest (command {}, status {})",
            v.manifest_path.display(),
            v.problems.len(),
            m.files.len(),
            m.command,
            m.status
        );
        Ok(1)
    }
}
