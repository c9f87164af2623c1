//! Recording a run: CSV and MCAP recorders, atomic file writes, figures and a
//! progress line.
//!
//! # Recorders
//!
//! A run declares its *channels* up front with [`Recorder::start`]: each
//! [`ChannelSpec`] has a name (e.g. `metrics`, `trajectory`) and the names of
//! its value columns. The time column `t` is implicit: it is always the first
//! column of every file and must not appear in [`ChannelSpec::columns`]. Rows
//! are then appended with [`Recorder::record`]`(channel_index, t, values)`,
//! where `values.len() == columns.len()` and `channel_index` is the position of
//! the channel in the slice given to `start`. [`Recorder::finish`] completes
//! every file.
//!
//! | recorder | output |
//! |---|---|
//! | [`CsvRecorder`] | one file `<dir>/<name>.csv` per channel |
//! | [`McapRecorder`] | one file `<dir>/run.mcap` (or a chosen path) with one MCAP channel per [`ChannelSpec`] |
//! | [`MemoryRecorder`] | nothing on disk; keeps every row column-wise (for figures and tests) |
//! | [`CsvMcapRecorder`] | the files of [`CsvRecorder`] and [`McapRecorder`] together, each number converted to text once |
//! | [`MultiRecorder`] | fans every call out to several recorders |
//!
//! ## CSV files
//!
//! A header line `t,<column 1>,<column 2>,...` followed by one line per
//! recorded row, comma separated, `\n` line ends, no quoting (channel and
//! column names are validated to contain no `,`, `"`, control characters or
//! whitespace at their ends). Every number is written with the shortest
//! decimal representation that parses back to the same `f64` bit pattern
//! (fixed notation for zero and magnitudes in `[1e-5, 1e16)`, e.g. `0.01`,
//! `-0`, `12`, otherwise exponent notation, e.g. `1.5e-7`, `2.3e42`):
//! parsing a field with `str::parse::<f64>` gives the recorded value
//! bit-exactly, including `-0`. The conversion uses the `zmij` crate (about
//! 4–6× faster than `core::fmt`); its text equals Rust's `Display`/`LowerExp`
//! except where two shortest decimals are equally close to the binary value,
//! where it takes the even last digit (both parse back to the same `f64`).
//! Non-finite values are written as `NaN`, `inf` and `-inf`, which Rust's
//! parser, Python's `float()` and pandas' `read_csv` all read back as NaN and
//! ±infinity.
//!
//! ## MCAP file
//!
//! One MCAP channel per [`ChannelSpec`], topic `/<name>`, message encoding
//! `json`, schema encoding `jsonschema`, schema name `paboc.<name>`. Each
//! message is one row as a JSON object `{"t": <t>, "<column>": <value>, ...}`
//! with the keys in the declared order; numbers use the CSV formatting above
//! and non-finite values are written as `null` (JSON has no NaN or infinity).
//! The message's `log_time` and `publish_time` are `t` in nanoseconds
//! (`round(t·1e9)`), so `t` must be finite and non-negative. The schema of a
//! channel is a JSON Schema (draft 2020-12) object schema whose properties are
//! `t` (`"type": "number"`) and each column (`"type": ["number", "null"]`), all
//! required; with [`McapExtras::kind`] each property also has a
//! `description` (what the column holds, [`describe_column`]) and a `unit`.
//! A channel of more than [`SCHEMA_PATTERN_COLUMNS`] (1024) columns (a large
//! swarm's trajectory: ≈ 22 per follower) describes each family of indexed
//! columns once instead, under `patternProperties` (`"^x(_[0-9]+){2}$"` for
//! `x_I_K`, with the family's unit and the first column's description as an
//! example); `properties` then holds `t` and the unindexed columns, and
//! `required` still lists every column. The schema is written as text (keys
//! in sorted order, as a JSON object map gives them).
//! Foxglove plots such channels directly (`/metrics.dist_1` etc.).
//! The file is chunked with zstd-compressed chunks (level 1: on the paper's
//! run it cut the whole process from 118 to 80 ms median and the file from
//! 3.33 to 2.81 MB against zstd's default level 3; the `mcap` crate's
//! `zstd` feature; the Python `mcap` reader needs the `zstandard` package),
//! with a summary section and message indexes. A run's file also holds
//! ([`McapExtras`]) a metadata record `paboc.run` (the [`RunMeta`] fields as
//! text) and the scenario text as the attachment `scenario.toml`.
//!
//! ## Atomicity and interruption
//!
//! Every file is written to a temporary sibling unique to the process and
//! the writer (`<file>.<pid>-<counter>.tmp`) and renamed over the final name
//! only when complete, after a flush and `fsync`: a reader never sees a
//! half-written file under the final name, and two processes writing the
//! same name never share a temporary file (the last rename wins with a whole
//! file). [`OutputLock`] keeps a second process out of an output directory
//! altogether, and [`write_manifest`] lists the files of a completed set
//! with their sizes and SHA-256 hashes ([`verify`] checks them). The CSV and MCAP recorders also finish
//! themselves in `Drop` (errors are then ignored), so an early return or a `?`
//! in the simulation loop still leaves complete files with every row recorded
//! so far. A process killed by a signal runs no destructor: to keep the files
//! on Ctrl-C, the caller installs a handler that sets a flag, stops the
//! integration loop when it is set, and calls [`Recorder::finish`] (or lets
//! the recorders drop). [`atomic_write`] and [`write_json_atomic`] give the
//! same guarantee for whole files written at once (e.g. `summary.json`).
//!
//! # Figures
//!
//! [`figure::line_chart`] and [`figure::snapshot_chart`] (and
//! [`figure::snapshot_panel`]) write `<stem>.svg` and `<stem>.png`. All text
//! uses the DejaVu Sans font embedded in the binary (no system font is
//! needed, see [`figure`]); in the SVG files text is converted to glyph
//! outlines (`<path>` elements), so they look the same in every viewer.
//!
//! # Progress
//!
//! [`Progress`] draws a single self-updating line on stderr for long runs
//! (simulated time, or items such as envelope cases and sweep seeds), only
//! when stderr is a terminal unless [`set_progress_forced`] (`--progress`).
//!
//! # Example
//!
//! ```
//! use paboc_sim::record::{ChannelSpec, CsvRecorder, Recorder};
//! # fn main() -> Result<(), paboc_sim::record::RecordError> {
//! let dir = std::env::temp_dir().join(format!("paboc-record-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir).unwrap();
//! let mut rec = CsvRecorder::new(&dir);
//! rec.start(&[ChannelSpec::new("metrics", ["dist_1", "dist_2"])])?;
//! rec.record(0, 0.0, &[0.5, 1.25])?;
//! rec.record(0, 0.01, &[0.25, f64::NAN])?;
//! rec.finish()?;
//! let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
//! assert_eq!(text, "t,dist_1,dist_2\n0,0.5,1.25\n0.01,0.25,NaN\n");
//! # std::fs::remove_dir_all(&dir).unwrap();
//! # Ok(())
//! # }
//! ```

mod atomic;
mod combined;
mod csv;
mod error;
pub mod figure;
pub mod lock;
pub mod manifest;
mod mcap_file;
mod memory;
mod meta;
mod progress;
mod text;

pub use crate::record::atomic::{
    AtomicFile, TrickleSyncFile, atomic_write, files_written_under, write_json_atomic,
};
pub use crate::record::combined::CsvMcapRecorder;
pub use crate::record::csv::CsvRecorder;
pub use crate::record::error::RecordError;
pub use crate::record::lock::{LOCK_FILE_NAME, LockHolder, OutputLock};
pub use crate::record::manifest::{Manifest, ManifestEntry, Verification, verify, write_manifest};
pub use crate::record::mcap_file::{
    MCAP_FILE_NAME, McapExtras, McapRecorder, SCHEMA_PATTERN_COLUMNS,
};
pub use crate::record::memory::{ChannelData, MemoryRecorder};
pub use crate::record::meta::{
    ColumnInfo, DataKind, MetaIntegrator, RunMeta, describe_column, serialize_labelled_dgs,
    serialize_labelled_followers, sha256_hex, units_block,
};
pub use crate::record::progress::{
    Progress, set_forced as set_progress_forced, stderr_enabled as progress_enabled,
};
pub(crate) use crate::record::text::FormattedRow;

/// Declaration of one recorded channel: its name and its value columns.
///
/// The time column `t` is implicit and always first; `columns` lists the
/// value columns only. Names must be non-empty, contain no `,`, `"`, `/`,
/// `\`, control characters or leading/trailing whitespace, channel names must
/// not be `.`/`..`, and column names must be distinct and differ from `t`
/// (checked by [`ChannelSpec::validate`], which every recorder calls in
/// [`Recorder::start`]).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ChannelSpec {
    /// Channel name: the CSV file stem and the MCAP topic without its `/`.
    pub name: String,
    /// Value column names, in order (without the implicit leading `t`).
    pub columns: Vec<String>,
}

impl ChannelSpec {
    /// A channel named `name` with the value columns `columns`.
    pub fn new<I, S>(name: impl Into<String>, columns: I) -> Self
    where
        I: IntoIterator<Item = S>,
        S: Into<String>,
    {
        Self {
            name: name.into(),
            columns: columns.into_iter().map(Into::into).collect(),
        }
    }

    /// Checks the naming rules stated on [`ChannelSpec`].
    ///
    /// # Errors
    /// [`RecordError::InvalidSpec`] naming the channel and the offending name.
    pub fn validate(&self) -> Result<(), RecordError> {
        let bad = |reason: String| RecordError::InvalidSpec {
            channel: self.name.clone(),
            reason,
        };
        if let Some(why) = name_problem(&self.name) {
            return Err(bad(format!("channel name {:?} {why}", self.name)));
        }
        if self.name == "." || self.name == ".." {
            return Err(bad(format!(
                "channel name {:?} is not a file name",
                self.name
            )));
        }
        // Linear-time duplicate check (a quadratic scan stalled runs with
        // ~10⁶ columns before their first step).
        let mut seen = std::collections::HashSet::with_capacity(self.columns.len());
        for (k, c) in self.columns.iter().enumerate() {
            if let Some(why) = name_problem(c) {
                return Err(bad(format!("column {} name {c:?} {why}", k + 1)));
            }
            if c == "t" {
                return Err(bad(format!(
                    "column {} is named \"t\", which is the implicit time column",
                    k + 1
                )));
            }
            if !seen.insert(c.as_str()) {
                return Err(bad(format!("column name {c:?} appears twice")));
            }
        }
        Ok(())
    }
}

fn name_problem(s: &str) -> Option<&'static str> {
    if s.is_empty() {
        Some("is empty")
    } else if s.trim() != s {
        Some("has leading or trailing whitespace")
    } else if s
        .chars()
        .any(|c| c.is_control() || matches!(c, ',' | '"' | '/' | '\\'))
    {
        Some("contains one of , \" / \\ or a control character")
    } else {
        None
    }
}

/// Validates a channel list: every spec valid and channel names distinct.
pub(crate) fn validate_specs(channels: &[ChannelSpec]) -> Result<(), RecordError> {
    let mut seen = std::collections::HashSet::with_capacity(channels.len());
    for ch in channels {
        ch.validate()?;
        if !seen.insert(ch.name.as_str()) {
            return Err(RecordError::InvalidSpec {
                channel: ch.name.clone(),
                reason: "two channels have this name".into(),
            });
        }
    }
    Ok(())
}

/// Checks `channel` and `values` against the declared channels.
pub(crate) fn check_row(
    channels: &[ChannelSpec],
    channel: usize,
    values: &[f64],
) -> Result<(), RecordError> {
    let Some(spec) = channels.get(channel) else {
        return Err(RecordError::UnknownChannel {
            channel,
            count: channels.len(),
        });
    };
    if values.len() != spec.columns.len() {
        return Err(RecordError::ColumnCount {
            channel: spec.name.clone(),
            expected: spec.columns.len(),
            got: values.len(),
        });
    }
    Ok(())
}

/// A sink for recorded rows.
///
/// Call order: [`start`](Recorder::start) once, then any number of
/// [`record`](Recorder::record), then [`finish`](Recorder::finish) once.
/// Implementations return [`RecordError::State`] for calls out of this
/// order.
pub trait Recorder {
    /// Declares the channels and opens the outputs.
    ///
    /// # Errors
    /// Invalid specs ([`RecordError::InvalidSpec`]), I/O failures
    /// ([`RecordError::Io`], naming the path), a second call.
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError>;

    /// Appends one row `(t, values...)` to channel number `channel` (its
    /// index in the slice given to [`start`](Recorder::start)).
    ///
    /// # Errors
    /// Unknown channel, wrong number of values, non-finite `t`, I/O failure,
    /// call before `start` or after `finish`.
    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError>;

    /// Completes the outputs (flush, `fsync`, rename into place).
    ///
    /// # Errors
    /// I/O failures; a call before `start` or a second call.
    fn finish(&mut self) -> Result<(), RecordError>;
}

impl<R: Recorder + ?Sized> Recorder for Box<R> {
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError> {
        (**self).start(channels)
    }
    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        (**self).record(channel, t, values)
    }
    fn finish(&mut self) -> Result<(), RecordError> {
        (**self).finish()
    }
}

/// Fans every call out to several recorders, in order.
///
/// Every recorder receives every call even if an earlier one failed; the
/// first error is returned.
#[derive(Default)]
pub struct MultiRecorder {
    recorders: Vec<Box<dyn Recorder>>,
}

impl MultiRecorder {
    /// An empty fan-out.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a recorder (builder style).
    #[must_use]
    pub fn with(mut self, recorder: Box<dyn Recorder>) -> Self {
        self.recorders.push(recorder);
        self
    }

    /// Adds a recorder.
    pub fn push(&mut self, recorder: Box<dyn Recorder>) {
        self.recorders.push(recorder);
    }

    /// Number of recorders.
    pub fn len(&self) -> usize {
        self.recorders.len()
    }

    /// `true` when no recorder was added.
    pub fn is_empty(&self) -> bool {
        self.recorders.is_empty()
    }

    fn each(
        &mut self,
        mut f: impl FnMut(&mut dyn Recorder) -> Result<(), RecordError>,
    ) -> Result<(), RecordError> {
        let mut first = Ok(());
        for r in &mut self.recorders {
            let res = f(r.as_mut());
            if first.is_ok() {
                first = res;
            }
        }
        first
    }
}

impl std::fmt::Debug for MultiRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MultiRecorder")
            .field("recorders", &self.recorders.len())
            .finish()
    }
}

impl Recorder for MultiRecorder {
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError> {
        self.each(|r| r.start(channels))
    }
    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        self.each(|r| r.record(channel, t, values))
    }
    fn finish(&mut self) -> Result<(), RecordError> {
        self.each(|r| r.finish())
    }
}

/// Formats `v` like [`text::push_f64`] into an owned string (tests, labels).
#[cfg(test)]
pub(crate) fn fmt_f64(v: f64) -> String {
    let mut s = String::new();
    text::push_f64(&mut s, v);
    s
}

#[cfg(test)]
mod tests;

/// Bytes available to an unprivileged writer on the file system holding
/// `dir` (`None` when it cannot be queried).
#[must_use]
pub fn free_space(dir: &std::path::Path) -> Option<u64> {
    let st = rustix::fs::statvfs(dir).ok()?;
    Some(st.f_bavail.saturating_mul(st.f_frsize))
}
