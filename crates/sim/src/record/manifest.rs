//! The completion manifest of an output set.
//!
//! A command writes its files, then writes the manifest **last**: a JSON
//! object with a key `"manifest"` holding the command, the set's status
//! (`completed`, `interrupted`, ...) and one entry per file of the set (path
//! relative to the directory, size in bytes, SHA-256 of the content as
//! lower-case hex). For `run`, `compare` and `microgrid` the manifest is the
//! top-level `summary.json` (the run's summary gains the `"manifest"` key);
//! `sweep` writes one per shard next to the shard file.
//!
//! A reader (or `paboc verify`) checks each listed file against its size and
//! hash: a complete set matches, a set mixed with another run's files or
//! truncated afterwards does not, and a set without a manifest was never
//! completed. The files listed are those this process committed under the
//! directory ([`files_written_under`]); files left by earlier runs are not
//! part of the set. Each entry describes the content as this process
//! committed it: the writers ([`AtomicFile`](crate::record::AtomicFile), the
//! MCAP recorder) hash the bytes while writing them, on the thread that
//! writes, so the manifest reads back only a file whose writer could not
//! hash it (one that was written out of order).

use std::io::Read as _;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::record::atomic::{committed_digest, files_written_under};
use crate::record::lock::LOCK_FILE_NAME;
use crate::record::{RecordError, write_json_atomic};

/// The manifest's name for directory outputs.
pub const SUMMARY_FILE_NAME: &str = "summary.json";

/// One file of an output set.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ManifestEntry {
    /// Path relative to the manifest's directory, `/`-separated.
    pub path: String,
    /// Size in bytes.
    pub bytes: u64,
    /// SHA-256 of the content, lower-case hex.
    pub sha256: String,
}

/// The `"manifest"` object.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Manifest {
    /// The command that wrote the set (e.g. `run`).
    pub command: String,
    /// `completed`, `interrupted` or another stop status of the command.
    pub status: String,
    /// Every file of the set except the manifest itself.
    pub files: Vec<ManifestEntry>,
}

/// Size and SHA-256 of a file.
///
/// # Errors
/// [`RecordError::Io`] naming the file.
pub fn hash_file(path: &Path) -> Result<(u64, String), RecordError> {
    let mut f = std::fs::File::open(path).map_err(|e| RecordError::io("open", path, e))?;
    let mut h = Sha256::new();
    let mut buf = vec![0u8; 1 << 16];
    let mut n_total = 0u64;
    loop {
        let n = f
            .read(&mut buf)
            .map_err(|e| RecordError::io("read", path, e))?;
        if n == 0 {
            break;
        }
        n_total += n as u64;
        h.update(&buf[..n]);
    }
    Ok((n_total, crate::record::meta::hex_digest(&h.finalize())))
}

fn relative(dir: &Path, p: &Path) -> String {
    p.strip_prefix(dir)
        .unwrap_or(p)
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect::<Vec<_>>()
        .join("/")
}

/// Writes the manifest `manifest_path` for the files this process committed
/// under `under` (a directory, or a single file; the manifest itself and
/// `.paboc.lock` excepted), as the last file of the set. Paths are listed
/// relative to the manifest's directory. When `manifest_path` was itself written by this process
/// (e.g. a run's `summary.json`), its JSON object is kept and gains the
/// `"manifest"` key; otherwise the file holds `{"manifest": ...}` only.
///
/// # Errors
/// I/O or JSON errors naming the file.
pub fn write_manifest(
    manifest_path: &Path,
    under: &Path,
    command: &str,
    status: &str,
) -> Result<Manifest, RecordError> {
    let dir = manifest_path.parent().unwrap_or(Path::new(""));
    let written = files_written_under(under);
    let mut files = Vec::new();
    for p in &written {
        if p == manifest_path || p.file_name().is_some_and(|n| n == LOCK_FILE_NAME) || !p.is_file()
        {
            continue;
        }
        // The digest of what this process committed, taken while writing;
        // read back only for a file whose writer could not hash it.
        let (bytes, sha256) = match committed_digest(p) {
            Some(d) => d,
            None => hash_file(p)?,
        };
        files.push(ManifestEntry {
            path: relative(dir, p),
            bytes,
            sha256,
        });
    }
    files.sort_by(|a, b| a.path.cmp(&b.path));
    let manifest = Manifest {
        command: command.to_owned(),
        status: status.to_owned(),
        files,
    };
    let mut value = if written.iter().any(|p| p == manifest_path) {
        std::fs::read_to_string(manifest_path)
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .filter(serde_json::Value::is_object)
            .unwrap_or_else(|| serde_json::json!({}))
    } else {
        serde_json::json!({})
    };
    let m = serde_json::to_value(&manifest).map_err(|source| RecordError::Json {
        path: manifest_path.to_path_buf(),
        source,
    })?;
    if let serde_json::Value::Object(map) = &mut value {
        map.insert("manifest".into(), m);
    }
    write_json_atomic(manifest_path, &value)?;
    Ok(manifest)
}

/// The outcome of [`verify`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Verification {
    /// The manifest read.
    pub manifest_path: PathBuf,
    /// The manifest's content.
    pub manifest: Manifest,
    /// One line per file that is missing or differs from its entry.
    pub problems: Vec<String>,
}

impl Verification {
    /// `true` when every listed file matches.
    #[must_use]
    pub fn ok(&self) -> bool {
        self.problems.is_empty()
    }
}

/// Checks an output set: `path` is a directory (its `summary.json` is the
/// manifest) or a manifest file; every listed file must exist with the
/// listed size and SHA-256.
///
/// # Errors
/// [`RecordError::Io`] when the manifest cannot be read,
/// [`RecordError::Manifest`] when it holds no valid `"manifest"` object
/// (the set was never completed, or the file is not a manifest).
pub fn verify(path: &Path) -> Result<Verification, RecordError> {
    let manifest_path = if path.is_dir() {
        path.join(SUMMARY_FILE_NAME)
    } else {
        path.to_path_buf()
    };
    let dir = manifest_path
        .parent()
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    let text = std::fs::read_to_string(&manifest_path)
        .map_err(|e| RecordError::io("read", &manifest_path, e))?;
    let bad = |reason: String| RecordError::Manifest {
        path: manifest_path.clone(),
        reason,
    };
    let value: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| bad(format!("not JSON: {e}")))?;
    let m = value.get("manifest").ok_or_else(|| {
        bad(
            "no \"manifest\" key: the output set was not completed by a paboc with manifests"
                .into(),
        )
    })?;
    let manifest: Manifest =
        serde_json::from_value(m.clone()).map_err(|e| bad(format!("invalid manifest: {e}")))?;
    let mut problems = Vec::new();
    for e in &manifest.files {
        if e.path.split('/').any(|c| c == "..") || Path::new(&e.path).is_absolute() {
            problems.push(format!("{}: path leaves the directory", e.path));
            continue;
        }
        let p = dir.join(&e.path);
        match hash_file(&p) {
            Err(err) => problems.push(format!("{}: {err}", e.path)),
            Ok((bytes, _)) if bytes != e.bytes => problems.push(format!(
                "{}: {bytes} bytes, the manifest lists {}",
                e.path, e.bytes
            )),
            Ok((_, sha)) if sha != e.sha256 => problems.push(format!(
                "{}: SHA-256 {sha} differs from the manifest's {}",
                e.path, e.sha256
            )),
            Ok(_) => {}
        }
    }
    Ok(Verification {
        manifest_path,
        manifest,
        problems,
    })
}
