//! The error type of the recording module.

use std::path::PathBuf;

/// Everything that can go wrong while recording a run or writing its files.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RecordError {
    /// An I/O operation on `path` failed (e.g. the output directory does not
    /// exist or is not writable).
    #[error("{op} {}: {source}", path.display())]
    Io {
        /// What was being done (`"create"`, `"write"`, `"rename"`, ...).
        op: &'static str,
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// A channel declaration breaks the naming rules of
    /// [`ChannelSpec`](crate::record::ChannelSpec).
    #[error("invalid channel {channel:?}: {reason}")]
    InvalidSpec {
        /// The channel's name.
        channel: String,
        /// Which rule is broken, with the offending name.
        reason: String,
    },
    /// A row names a channel index that was not declared.
    #[error("channel index {channel} out of range: {count} channels were declared")]
    UnknownChannel {
        /// The index given.
        channel: usize,
        /// How many channels were declared.
        count: usize,
    },
    /// A row has the wrong number of values.
    #[error("channel {channel:?} has {expected} value columns but {got} values were given")]
    ColumnCount {
        /// The channel's name.
        channel: String,
        /// Declared number of value columns.
        expected: usize,
        /// Number of values in the row.
        got: usize,
    },
    /// A row's time is unusable (non-finite; for MCAP also negative or beyond
    /// the `u64` nanosecond range).
    #[error("invalid time t = {t} on channel {channel:?}: {reason}")]
    InvalidTime {
        /// The channel's name.
        channel: String,
        /// The time given.
        t: f64,
        /// Why it is rejected.
        reason: &'static str,
    },
    /// A call out of the `start`, `record`..., `finish` order.
    #[error("recorder used out of order: {0}")]
    State(&'static str),
    /// The MCAP writer failed.
    #[error("MCAP output {}: {source}", path.display())]
    Mcap {
        /// The MCAP file being written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: mcap::McapError,
    },
    /// JSON serialisation failed.
    #[error("JSON for {}: {source}", path.display())]
    Json {
        /// The file being written.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// The output directory is locked by another process.
    #[error(
        "output directory locked by {holder}: {} exists (another paboc is writing there; wait for it, \
         pass --wait-lock, or choose another --out)",
        path.display()
    )]
    Locked {
        /// The lock file.
        path: PathBuf,
        /// Who holds it.
        holder: crate::record::lock::LockHolder,
    },
    /// A manifest (`summary.json`) is missing its `"manifest"` object or is
    /// malformed.
    #[error("manifest {}: {reason}", path.display())]
    Manifest {
        /// The manifest file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A figure could not be drawn or encoded.
    #[error("figure {}: {message}", path.display())]
    Figure {
        /// The output file.
        path: PathBuf,
        /// What failed.
        message: String,
    },
}

impl RecordError {
    pub(crate) fn io(op: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            op,
            path: path.into(),
            source,
        }
    }
}
