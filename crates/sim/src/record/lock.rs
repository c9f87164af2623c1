//! An exclusive lock on an output directory: the file `.paboc.lock`,
//! created with `create_new` (atomic on every local file system: exactly one
//! of several concurrent creators succeeds) and holding the owner's process
//! id and command line.
//!
//! A second process that finds the lock refuses ([`RecordError::Locked`],
//! naming the holder), or waits for it to disappear
//! ([`OutputLock::acquire`] with `wait`). A lock whose process no longer
//! exists (checked through `/proc/<pid>` on Linux) is stale: it is taken
//! over, and the take-over is reported so the caller can warn. On systems
//! without `/proc` a lock is never considered stale. The lock is removed
//! when the [`OutputLock`] is dropped.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::record::RecordError;

/// The lock file's name inside the output directory.
pub const LOCK_FILE_NAME: &str = ".paboc.lock";

/// The holder recorded in a lock file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LockHolder {
    /// Process id (`None` when the file could not be parsed).
    pub pid: Option<u32>,
    /// The holder's command line as it wrote it.
    pub command: String,
}

impl std::fmt::Display for LockHolder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.pid {
            Some(p) => write!(f, "pid {p} ({})", self.command),
            None => write!(f, "an unreadable lock file ({})", self.command),
        }
    }
}

/// A held lock on an output directory; removed on drop.
#[derive(Debug)]
pub struct OutputLock {
    path: PathBuf,
    /// The stale holder whose lock was taken over, if any.
    taken_over: Option<LockHolder>,
}

fn read_holder(path: &Path) -> LockHolder {
    let text = std::fs::read_to_string(path).unwrap_or_default();
    let mut pid = None;
    let mut command = String::new();
    for line in text.lines() {
        if let Some(v) = line.strip_prefix("pid=") {
            pid = v.trim().parse().ok();
        } else if let Some(v) = line.strip_prefix("command=") {
            command = v.to_owned();
        }
    }
    LockHolder { pid, command }
}

/// Whether process `pid` exists (`/proc/<pid>`); `true` where `/proc` is
/// not available, so that a lock is never wrongly taken over.
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    if !proc.join("self").exists() {
        return true;
    }
    proc.join(pid.to_string()).exists()
}

impl OutputLock {
    /// Creates `dir` if needed and takes its lock, recording this process's
    /// id and `command`.
    ///
    /// Without `wait`, a lock held by a live process is an error. With
    /// `wait`, the call polls every 100 ms until the lock is free, or
    /// returns the error once the flag is set (e.g. by Ctrl-C).
    ///
    /// # Errors
    /// [`RecordError::Locked`] naming the holder; [`RecordError::Io`] when
    /// the directory or the lock file cannot be created.
    pub fn acquire(
        dir: &Path,
        command: &str,
        wait: Option<&AtomicBool>,
    ) -> Result<OutputLock, RecordError> {
        Self::acquire_file(&dir.join(LOCK_FILE_NAME), command, wait)
    }

    /// [`acquire`](OutputLock::acquire) with a lock file of another name
    /// (e.g. one lock per sweep shard, so that the shards of a job array
    /// can share a directory); its directory is created if needed.
    ///
    /// # Errors
    /// As [`acquire`](OutputLock::acquire).
    pub fn acquire_file(
        path: &Path,
        command: &str,
        wait: Option<&AtomicBool>,
    ) -> Result<OutputLock, RecordError> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| RecordError::io("create", dir, e))?;
        }
        let path = path.to_path_buf();
        let mut taken_over = None;
        loop {
            match std::fs::File::options()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    let body = format!(
                        "pid={}\ncommand={}\n",
                        std::process::id(),
                        command.replace('\n', " ")
                    );
                    f.write_all(body.as_bytes())
                        .and_then(|()| f.sync_all())
                        .map_err(|e| RecordError::io("write", &path, e))?;
                    return Ok(OutputLock { path, taken_over });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let holder = read_holder(&path);
                    if let Some(pid) = holder.pid
                        && pid != std::process::id()
                        && !alive(pid)
                    {
                        // Stale: remove it and race for the lock again (if
                        // another process takes it first, we see it as live).
                        let _ = std::fs::remove_file(&path);
                        taken_over = Some(holder);
                        continue;
                    }
                    match wait {
                        Some(stop) if !stop.load(Ordering::Relaxed) => {
                            std::thread::sleep(Duration::from_millis(100));
                        }
                        _ => return Err(RecordError::Locked { path, holder }),
                    }
                }
                Err(e) => return Err(RecordError::io("create", &path, e)),
            }
        }
    }

    /// The lock file.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The holder of a stale lock that was taken over (its process had
    /// exited), for a warning.
    #[must_use]
    pub fn taken_over(&self) -> Option<&LockHolder> {
        self.taken_over.as_ref()
    }
}

impl Drop for OutputLock {
    fn drop(&mut self) {
        // Only our own lock is removed.
        if read_holder(&self.path).pid == Some(std::process::id()) {
            let _ = std::fs::remove_file(&self.path);
        }
    }
}
