//! [`McapRecorder`]: every channel as a JSON-encoded MCAP channel.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::record::atomic::{TrickleSyncFile, sync_and_rename, tmp_path};
use crate::record::{ChannelSpec, FormattedRow, RecordError, Recorder, check_row, validate_specs};

/// The file name used by [`McapRecorder::new`].
pub const MCAP_FILE_NAME: &str = "run.mcap";

/// Writes all channels into one MCAP file (layout, topics and schemas in the
/// [module docs](crate::record)), atomically: the file is written as
/// `<file>.tmp` and renamed into place by [`finish`](Recorder::finish) or,
/// if `finish` was not called, when the recorder is dropped.
pub struct McapRecorder {
    path: PathBuf,
    tmp: PathBuf,
    writer: Option<mcap::Writer<BufWriter<TrickleSyncFile>>>,
    channels: Vec<ChannelSpec>,
    /// Per channel: MCAP channel id, next sequence number, JSON key prefixes
    /// (`{"t":`, then `,"<column>":` for each column).
    ids: Vec<u16>,
    sequence: Vec<u32>,
    keys: Vec<Vec<String>>,
    json: String,
    row: FormattedRow,
    finished: bool,
}

/// The MCAP log time of a row at `t`: `round(t·1e9)` nanoseconds, or why
/// `t` cannot be stored (non-finite, negative, beyond the `u64` range).
pub(crate) fn log_time_ns(t: f64) -> Result<u64, &'static str> {
    let ns = (t * 1e9).round();
    if !t.is_finite() {
        Err("time must be finite")
    } else if t < 0.0 {
        Err("MCAP log times are unsigned: time must be non-negative")
    } else if ns >= u64::MAX as f64 {
        Err("time beyond the u64 nanosecond range of MCAP")
    } else {
        Ok(ns as u64)
    }
}

impl std::fmt::Debug for McapRecorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapRecorder")
            .field("path", &self.path)
            .field("channels", &self.channels)
            .field("started", &self.writer.is_some())
            .field("finished", &self.finished)
            .finish_non_exhaustive()
    }
}

impl McapRecorder {
    /// A recorder writing `<dir>/run.mcap`; `dir` must exist.
    pub fn new(dir: impl AsRef<Path>) -> Self {
        Self::to_file(dir.as_ref().join(MCAP_FILE_NAME))
    }

    /// A recorder writing the file `path` (its directory must exist).
    pub fn to_file(path: impl AsRef<Path>) -> Self {
        let path = path.as_ref().to_path_buf();
        Self {
            tmp: tmp_path(&path),
            path,
            writer: None,
            channels: Vec::new(),
            ids: Vec::new(),
            sequence: Vec::new(),
            keys: Vec::new(),
            json: String::with_capacity(1024),
            row: FormattedRow::default(),
            finished: false,
        }
    }

    /// The final path of the MCAP file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The JSON Schema (draft 2020-12) of the messages of `spec`.
    pub fn json_schema(spec: &ChannelSpec) -> serde_json::Value {
        let mut props = serde_json::Map::new();
        props.insert(
            "t".into(),
            serde_json::json!({"type": "number", "description": "simulation time in seconds"}),
        );
        for c in &spec.columns {
            props.insert(
                c.clone(),
                serde_json::json!({"type": ["number", "null"],
                    "description": "null when the value is NaN or infinite"}),
            );
        }
        let mut required = vec!["t".to_string()];
        required.extend(spec.columns.iter().cloned());
        serde_json::json!({
            "$schema": "https://json-schema.org/draft/2020-12/schema",
            "title": format!("paboc.{}", spec.name),
            "type": "object",
            "properties": props,
            "required": required,
        })
    }

    /// Checks a row as [`Recorder::record`] does, without writing it;
    /// returns the message's log time in nanoseconds.
    pub(crate) fn check(&self, channel: usize, t: f64, values: &[f64]) -> Result<u64, RecordError> {
        if self.finished {
            return Err(RecordError::State("McapRecorder::record after finish"));
        }
        if self.writer.is_none() {
            return Err(RecordError::State("McapRecorder::record before start"));
        }
        check_row(&self.channels, channel, values)?;
        log_time_ns(t).map_err(|reason| RecordError::InvalidTime {
            channel: self.channels[channel].name.clone(),
            t,
            reason,
        })
    }

    /// Writes a row already formatted (`row` holds `t` and `values`, and was
    /// accepted by [`check`](Self::check), which gave `log_time`): the JSON
    /// message reuses the digits of `row`, with `null` for non-finite values.
    pub(crate) fn write_formatted(
        &mut self,
        channel: usize,
        log_time: u64,
        values: &[f64],
        row: &FormattedRow,
    ) -> Result<(), RecordError> {
        debug_assert_eq!(row.len(), values.len() + 1);
        self.json.clear();
        let keys = &self.keys[channel];
        self.json.push_str(&keys[0]);
        self.json.push_str(row.field(0));
        for (k, &v) in values.iter().enumerate() {
            self.json.push_str(&keys[k + 1]);
            if v.is_finite() {
                self.json.push_str(row.field(k + 1));
            } else {
                self.json.push_str("null");
            }
        }
        self.json.push('}');
        let header = mcap::records::MessageHeader {
            channel_id: self.ids[channel],
            sequence: self.sequence[channel],
            log_time,
            publish_time: log_time,
        };
        self.sequence[channel] = self.sequence[channel].wrapping_add(1);
        let Some(w) = self.writer.as_mut() else {
            return Err(RecordError::State("McapRecorder::record before start"));
        };
        let res = w.write_to_known_channel(&header, self.json.as_bytes());
        res.map_err(|e| self.mcap_err(e))
    }

    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            source,
        }
    }
}

impl Recorder for McapRecorder {
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError> {
        if self.writer.is_some() || self.finished {
            return Err(RecordError::State("McapRecorder::start called twice"));
        }
        validate_specs(channels)?;
        let file = File::create(&self.tmp).map_err(|e| RecordError::io("create", &self.tmp, e))?;
        let opts = mcap::WriteOptions::new()
            .compression(None)
            .profile("")
            .library(concat!("paboc-sim ", env!("CARGO_PKG_VERSION")));
        let mut w = opts
            .create(BufWriter::with_capacity(
                1 << 16,
                TrickleSyncFile::new(file),
            ))
            .map_err(|e| self.mcap_err(e))?;
        let meta = BTreeMap::new();
        for ch in channels {
            let schema =
                serde_json::to_vec(&Self::json_schema(ch)).map_err(|source| RecordError::Json {
                    path: self.path.clone(),
                    source,
                })?;
            let sid = w
                .add_schema(&format!("paboc.{}", ch.name), "jsonschema", &schema)
                .map_err(|e| self.mcap_err(e))?;
            let cid = w
                .add_channel(sid, &format!("/{}", ch.name), "json", &meta)
                .map_err(|e| self.mcap_err(e))?;
            self.ids.push(cid);
            self.sequence.push(0);
            let mut keys = vec![String::from("{\"t\":")];
            for c in &ch.columns {
                // serde_json escapes the key as a JSON string.
                let quoted = serde_json::Value::String(c.clone()).to_string();
                keys.push(format!(",{quoted}:"));
            }
            self.keys.push(keys);
        }
        self.channels = channels.to_vec();
        self.writer = Some(w);
        Ok(())
    }

    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        let log_time = self.check(channel, t, values)?;
        let mut row = std::mem::take(&mut self.row);
        row.format(t, values);
        let res = self.write_formatted(channel, log_time, values, &row);
        self.row = row;
        res
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        if self.finished {
            return Err(RecordError::State("McapRecorder::finish called twice"));
        }
        let Some(mut w) = self.writer.take() else {
            return Err(RecordError::State("McapRecorder::finish before start"));
        };
        self.finished = true;
        let written = w
            .finish()
            .map_err(|e| self.mcap_err(e))
            .and_then(|_summary| {
                w.into_inner()
                    .into_inner()
                    .map(drop)
                    .map_err(|e| RecordError::io("write", &self.tmp, e.into_error()))
            });
        if let Err(e) = written {
            let _ = std::fs::remove_file(&self.tmp);
            return Err(e);
        }
        sync_and_rename(&self.tmp, &self.path)
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        if self.writer.is_some() && !self.finished {
            let _ = self.finish();
        }
    }
}
