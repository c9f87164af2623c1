//! Atomic file output: write a temporary sibling, then flush, `fsync` and
//! rename it over the final name.

use std::fs::File;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};

use sha2::{Digest as _, Sha256};

use crate::record::RecordError;

/// Counter of the temporary names handed out by this process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// The final paths committed by this process, in commit order, each with the
/// size and SHA-256 of the content committed when the writer could hash it
/// while writing (see [`files_written_under`], [`committed_digest`]).
static WRITTEN: Mutex<Vec<(PathBuf, Option<ContentDigest>)>> = Mutex::new(Vec::new());

/// Size in bytes and SHA-256 (lower-case hex) of a file's content.
pub(crate) type ContentDigest = (u64, String);

/// The temporary sibling used while `path` is written: the file name with
/// `.<pid>-<counter>.tmp` appended (`metrics.csv` →
/// `metrics.csv.4711-3.tmp`). The process id and a per-process counter make
/// the name unique, so two processes (or two writers in one process) writing
/// the same final name never share a temporary file: each writes its own
/// complete file and the last rename wins.
pub(crate) fn tmp_path(path: &Path) -> PathBuf {
    let mut name = path
        .file_name()
        .map(|n| n.to_os_string())
        .unwrap_or_default();
    #[cfg(test)]
    if FIXED_TMP_NAME.with(std::cell::Cell::get) {
        name.push(".tmp");
        return path.with_file_name(name);
    }
    let k = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    name.push(format!(".{}-{k}.tmp", std::process::id()));
    path.with_file_name(name)
}

#[cfg(test)]
thread_local! {
    /// Tests only: temporary names on this thread are `<name>.tmp`, so a test
    /// can plant a file (e.g. a link to `/dev/full`) under that name.
    pub(crate) static FIXED_TMP_NAME: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Records that `path` was committed (renamed into place) by this process,
/// with the digest of the committed content if the writer computed it.
fn note_written(path: &Path, digest: Option<ContentDigest>) {
    if let Ok(mut w) = WRITTEN.lock() {
        w.push((path.to_path_buf(), digest));
    }
}

/// Size and SHA-256 of the content of `path` at its last commit by this
/// process, when the writer hashed the bytes as it wrote them (every
/// [`AtomicFile`] and the MCAP recorder do); `None` otherwise. The manifest
/// uses it instead of reading the file back.
pub(crate) fn committed_digest(path: &Path) -> Option<ContentDigest> {
    let w = WRITTEN.lock().ok()?;
    w.iter().rev().find(|(p, _)| p == path)?.1.clone()
}

/// The files committed by this process (through [`AtomicFile`],
/// [`atomic_write`], [`write_json_atomic`] or a recorder) whose path starts
/// with `dir`, each once, in the order of their first commit. Paths are
/// compared as given (no canonicalisation): pass `dir` as the writer was
/// given it. Used to build the completion manifest.
#[must_use]
pub fn files_written_under(dir: &Path) -> Vec<PathBuf> {
    let Ok(w) = WRITTEN.lock() else {
        return Vec::new();
    };
    let mut seen = std::collections::HashSet::new();
    w.iter()
        .filter(|(p, _)| p.starts_with(dir) && seen.insert(p))
        .map(|(p, _)| p.clone())
        .collect()
}

/// `fsync`s the temporary file `tmp` (written through `file`) and renames it
/// to `path`, then `fsync`s the parent directory (best effort: some file
/// systems refuse to sync directories). On failure `tmp` is removed.
pub(crate) fn sync_and_rename(
    file: TrickleSyncFile,
    tmp: &Path,
    path: &Path,
) -> Result<(), RecordError> {
    let cleanup = |e: RecordError| {
        let _ = std::fs::remove_file(tmp);
        e
    };
    let (file, digest) = file.into_parts();
    file.sync_all()
        .map_err(|e| cleanup(RecordError::io("sync", tmp, e)))?;
    drop(file);
    std::fs::rename(tmp, path).map_err(|e| cleanup(RecordError::io("rename into", path, e)))?;
    sync_parent(path);
    note_written(path, digest);
    Ok(())
}

fn sync_parent(path: &Path) {
    if let Some(dir) = path.parent() {
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        if let Ok(d) = File::open(dir) {
            let _ = d.sync_all();
        }
    }
}

/// A file that hands its data to the disk while it is written: after every
/// [`TrickleSyncFile::CHUNK`] bytes it calls `fdatasync`, so the `fsync` that
/// precedes the final rename only has the last chunk left to flush. The
/// syncs happen on the thread that writes (the recorders' background thread
/// in [`crate::record::CsvMcapRecorder::background`] mode), overlapping the
/// computation instead of adding ≈ 2 ms per MB at the end of a run.
///
/// It also hashes what it writes (SHA-256, on the same thread) as long as
/// every write appends to a file that started empty, so that the completion
/// manifest need not read the file back; a seek away from the end (or a
/// file that was not empty) drops the digest.
#[derive(Debug)]
pub struct TrickleSyncFile {
    file: File,
    unsynced: u64,
    /// The file position (tracked, so that `stream_position` costs no system call).
    pos: u64,
    /// Bytes from the start of the file, valid while `digest` is `Some`.
    len: u64,
    /// SHA-256 of bytes `0..len`, while every write appended.
    digest: Option<Sha256>,
}

impl TrickleSyncFile {
    /// Bytes written between two `fdatasync` calls (1 MiB).
    pub const CHUNK: u64 = 1 << 20;

    /// Wraps an open file (hashed while written if it is empty and positioned
    /// at its start, as a newly created file is).
    pub fn new(mut file: File) -> Self {
        let pos = file.stream_position().unwrap_or(u64::MAX);
        let empty = pos == 0 && file.metadata().is_ok_and(|m| m.len() == 0);
        Self {
            file,
            unsynced: 0,
            pos,
            len: 0,
            digest: empty.then(Sha256::new),
        }
    }

    /// The file.
    pub fn into_inner(self) -> File {
        self.file
    }

    /// The file and, if every write appended to the initially empty file,
    /// the size and SHA-256 of its content.
    pub(crate) fn into_parts(self) -> (File, Option<ContentDigest>) {
        let digest = self
            .digest
            .map(|h| (self.len, crate::record::meta::hex_digest(&h.finalize())));
        (self.file, digest)
    }
}

impl Write for TrickleSyncFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.file.write(buf)?;
        if let Some(h) = self.digest.as_mut() {
            if self.pos == self.len {
                h.update(&buf[..n]);
                self.len += n as u64;
            } else {
                self.digest = None;
            }
        }
        if self.pos != u64::MAX {
            self.pos += n as u64;
        }
        self.unsynced += n as u64;
        if self.unsynced >= Self::CHUNK {
            // Best effort: the bytes are written, so `Ok(n)` must be returned
            // (an error here would make a caller write them again). A real
            // problem with the file surfaces in the `sync_all` of the commit.
            let _ = self.file.sync_data();
            self.unsynced = 0;
        }
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}

impl Seek for TrickleSyncFile {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        if pos == SeekFrom::Current(0) && self.pos != u64::MAX {
            return Ok(self.pos);
        }
        let r = self.file.seek(pos);
        // After a failed seek the position is unknown: ask the file next time.
        self.pos = *r.as_ref().unwrap_or(&u64::MAX);
        if self.pos != self.len {
            // Writes from here would not append: hash by reading back instead.
            self.digest = None;
        }
        r
    }
}

/// A buffered file that appears under its final name only when
/// [`commit`](AtomicFile::commit)ted.
///
/// Writes go to a temporary sibling unique to this process and writer
/// (`<path>.<pid>-<counter>.tmp`). `commit` flushes, `fsync`s and renames it to
/// `path`. Dropping an uncommitted `AtomicFile` removes the temporary file
/// and leaves any previous file at `path` untouched.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    tmp: PathBuf,
    out: Option<BufWriter<TrickleSyncFile>>,
}

impl AtomicFile {
    /// Creates (truncates) the temporary sibling `<path>.<pid>-<counter>.tmp`
    /// for writing.
    ///
    /// # Errors
    /// [`RecordError::Io`] naming the temporary path, e.g. when the directory
    /// does not exist.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, RecordError> {
        let path = path.as_ref().to_path_buf();
        let tmp = tmp_path(&path);
        let file = File::create(&tmp).map_err(|e| RecordError::io("create", &tmp, e))?;
        Ok(Self {
            path,
            tmp,
            out: Some(BufWriter::with_capacity(
                1 << 16,
                TrickleSyncFile::new(file),
            )),
        })
    }

    /// The final path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The buffered writer of the temporary file.
    ///
    /// # Panics
    /// Never: the writer is only taken by `commit`, which consumes `self`.
    pub fn writer(&mut self) -> &mut BufWriter<TrickleSyncFile> {
        self.out.as_mut().expect("writer present until commit")
    }

    /// Flushes, `fsync`s and renames the temporary file to the final path.
    ///
    /// # Errors
    /// [`RecordError::Io`] naming the file.
    pub fn commit(mut self) -> Result<(), RecordError> {
        let out = self.out.take().expect("writer present until commit");
        let tmp = self.tmp.clone();
        // On any failure the temporary file is removed (the previous file at
        // `path`, if any, stays untouched).
        let cleanup = |e: RecordError| {
            let _ = std::fs::remove_file(&tmp);
            e
        };
        let file = out
            .into_inner()
            .map_err(|e| cleanup(RecordError::io("write", &self.tmp, e.into_error())))?;
        sync_and_rename(file, &tmp, &self.path)
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer().write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.writer().flush()
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if self.out.take().is_some() {
            let _ = std::fs::remove_file(&self.tmp);
        }
    }
}

/// Writes `bytes` to `path` atomically (temporary sibling, `fsync`, rename).
///
/// # Errors
/// [`RecordError::Io`] naming the file.
pub fn atomic_write(path: impl AsRef<Path>, bytes: &[u8]) -> Result<(), RecordError> {
    let mut f = AtomicFile::create(path)?;
    let tmp = f.tmp.clone();
    f.writer()
        .write_all(bytes)
        .map_err(|e| RecordError::io("write", tmp, e))?;
    f.commit()
}

/// Writes `value` as pretty-printed JSON (with a final newline) to `path`
/// atomically. Non-finite numbers cannot occur: `serde_json::Value` holds
/// only finite numbers (it maps NaN and infinity to `null` on construction).
///
/// # Errors
/// [`RecordError::Json`] or [`RecordError::Io`] naming the file.
pub fn write_json_atomic(
    path: impl AsRef<Path>,
    value: &serde_json::Value,
) -> Result<(), RecordError> {
    let path = path.as_ref();
    let mut bytes = serde_json::to_vec_pretty(value).map_err(|source| RecordError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    bytes.push(b'\n');
    atomic_write(path, &bytes)
}
