//! [`McapRecorder`]: every channel as a JSON-encoded MCAP channel.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use crate::record::atomic::{TrickleSyncFile, sync_and_rename, tmp_path};
use crate::record::meta::{DataKind, RunMeta, describe_column};
use crate::record::{ChannelSpec, FormattedRow, RecordError, Recorder, check_row, validate_specs};

/// The file name used by [`McapRecorder::new`].
pub const MCAP_FILE_NAME: &str = "run.mcap";

/// The name of the MCAP metadata record holding a run's [`RunMeta`].
pub const MCAP_METADATA_NAME: &str = "paboc.run";

/// The name of the MCAP attachment holding the scenario's text.
pub const MCAP_SCENARIO_ATTACHMENT: &str = "scenario.toml";

/// What a run's MCAP file carries besides its messages: the model the
/// columns belong to (for the schemas' units and descriptions), a metadata
/// record and the scenario file as an attachment.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct McapExtras {
    /// The model of the columns (`None`: schemas without units).
    pub kind: Option<DataKind>,
    /// The metadata record `paboc.run` (`None`: none written).
    pub metadata: Option<BTreeMap<String, String>>,
    /// The scenario text, attached as `scenario.toml` (`None`: none).
    pub scenario: Option<std::sync::Arc<str>>,
}

impl McapExtras {
    /// The extras of a run: the column kind, `meta` as the metadata record
    /// and `scenario_text` as the attachment (shared, not copied).
    #[must_use]
    pub fn of_run(
        kind: DataKind,
        meta: &RunMeta,
        scenario_text: impl Into<std::sync::Arc<str>>,
    ) -> McapExtras {
        McapExtras {
            kind: Some(kind),
            metadata: Some(meta.to_string_map()),
            scenario: Some(scenario_text.into()),
        }
    }
}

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
    keys: std::sync::Arc<Vec<Vec<String>>>,
    json: String,
    row: FormattedRow,
    finished: bool,
    pub(crate) extras: McapExtras,
}

/// Above this many columns a channel's JSON schema describes each family of
/// indexed columns once, in `patternProperties` ([`McapRecorder::json_schema`]).
pub const SCHEMA_PATTERN_COLUMNS: usize = 1024;

/// Appends `text` as a JSON string (serde_json's escaping).
fn push_json_str(s: &mut String, text: &str) {
    // Serialising a `&str` cannot fail.
    s.push_str(&serde_json::to_string(text).unwrap_or_default());
}

/// The MCAP log time of a row at `t`: `round(t·1e9)` nanoseconds, or why
/// `t` cannot be stored (non-finite, negative, beyond the `u64` range).
/// zstd level of the MCAP chunks.
const ZSTD_LEVEL: u32 = 1;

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
            keys: std::sync::Arc::default(),
            json: String::with_capacity(1024),
            row: FormattedRow::default(),
            finished: false,
            extras: McapExtras::default(),
        }
    }

    /// With the metadata record, attachment and schema units of `extras`
    /// (written at [`start`](Recorder::start)).
    #[must_use]
    pub fn extras(mut self, extras: McapExtras) -> Self {
        self.extras = extras;
        self
    }

    /// The final path of the MCAP file.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The JSON Schema (draft 2020-12) of the messages of `spec`, as compact
    /// JSON text (keys in sorted order); with a `kind`, each field's
    /// `description` says what it holds and its `unit` (a non-standard
    /// annotation keyword, ignored by validators) its unit.
    ///
    /// A channel of more than [`SCHEMA_PATTERN_COLUMNS`] columns describes
    /// each family of indexed columns (`x_I_K`, `theta_I`, ...) once, in
    /// `patternProperties`; `required` still lists every column.
    #[must_use]
    pub fn json_schema(spec: &ChannelSpec, kind: Option<DataKind>) -> String {
        let mut s = String::with_capacity(256 + 16 * spec.columns.len());
        s.push_str("{\"$schema\":\"https://json-schema.org/draft/2020-12/schema\",");
        let column_field = |s: &mut String, description: &str, unit: Option<&str>| {
            s.push_str("{\"description\":");
            push_json_str(
                s,
                &format!("{description}; null when the value is NaN or infinite"),
            );
            s.push_str(",\"type\":[\"number\",\"null\"]");
            if let Some(u) = unit {
                s.push_str(",\"unit\":");
                push_json_str(s, u);
            }
            s.push('}');
        };
        // Properties in sorted order (as a JSON object map): `t` and the
        // columns described one by one.
        let mut named: Vec<&str> = vec!["t"];
        if spec.columns.len() > SCHEMA_PATTERN_COLUMNS {
            // Families of indexed columns: (base, number of indices) → first column.
            let mut families: BTreeMap<(&str, usize), (&str, usize)> = BTreeMap::new();
            for c in &spec.columns {
                let (base, idx) = crate::record::meta::split_indices(c);
                if idx.is_empty() {
                    named.push(c);
                } else {
                    families.entry((base, idx.len())).or_insert((c, 0)).1 += 1;
                }
            }
            s.push_str("\"patternProperties\":{");
            for (k, ((base, arity), (first, count))) in families.iter().enumerate() {
                if k > 0 {
                    s.push(',');
                }
                let escaped: String = base
                    .chars()
                    .flat_map(|ch| {
                        let meta = !(ch.is_alphanumeric() || ch == '_');
                        meta.then_some('\\').into_iter().chain(std::iter::once(ch))
                    })
                    .collect();
                push_json_str(&mut s, &format!("^{escaped}(_[0-9]+){{{arity}}}$"));
                s.push(':');
                // The unit depends on the base and the number of indices
                // only (describe_column), so the first column's is the family's.
                let info = kind.and_then(|kd| describe_column(kd, first));
                let indices = ["_I", "_K", "_L"].iter().take(*arity).copied();
                let family: String = std::iter::once(*base).chain(indices).collect();
                let what = info
                    .as_ref()
                    .map_or_else(|| format!("column {first}"), |i| i.description.clone());
                column_field(
                    &mut s,
                    &format!("columns {family} ({count} columns; e.g. {first}: {what})"),
                    info.as_ref().map(|i| i.unit),
                );
            }
            s.push_str("},");
        } else {
            named.extend(spec.columns.iter().map(String::as_str));
        }
        named.sort_unstable();
        named.dedup();
        s.push_str("\"properties\":{");
        for (k, c) in named.iter().enumerate() {
            if k > 0 {
                s.push(',');
            }
            push_json_str(&mut s, c);
            s.push(':');
            if *c == "t" {
                s.push_str(
                    "{\"description\":\"simulation time\",\"type\":\"number\",\"unit\":\"s\"}",
                );
                continue;
            }
            let info = kind.and_then(|kd| describe_column(kd, c));
            let what = info
                .as_ref()
                .map_or_else(|| format!("column {c}"), |i| i.description.clone());
            column_field(&mut s, &what, info.as_ref().map(|i| i.unit));
        }
        s.push_str("},\"required\":[\"t\"");
        for c in &spec.columns {
            s.push(',');
            push_json_str(&mut s, c);
        }
        s.push_str("],\"title\":");
        push_json_str(&mut s, &format!("paboc.{}", spec.name));
        s.push_str(",\"type\":\"object\"}");
        s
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

    /// The JSON key prefixes of every channel (after [`start`](Recorder::start)),
    /// for encoding messages on another thread ([`JsonKeys::encode`], then
    /// [`write_json`](Self::write_json)).
    pub(crate) fn json_keys(&self) -> JsonKeys {
        JsonKeys(std::sync::Arc::clone(&self.keys))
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
        let mut json = std::mem::take(&mut self.json);
        json.clear();
        encode_json(&self.keys[channel], values, row, &mut json);
        let res = self.write_json(channel, log_time, json.as_bytes());
        self.json = json;
        res
    }

    /// Writes one message of `channel`, its JSON text already encoded.
    pub(crate) fn write_json(
        &mut self,
        channel: usize,
        log_time: u64,
        json: &[u8],
    ) -> Result<(), RecordError> {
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
        let res = w.write_to_known_channel(&header, json);
        res.map_err(|e| self.mcap_err(e))
    }

    fn mcap_err(&self, source: mcap::McapError) -> RecordError {
        RecordError::Mcap {
            path: self.path.clone(),
            source,
        }
    }
}

/// Appends the JSON message of a formatted row to `out`: key prefixes
/// `keys` (`{"t":`, then `,"<column>":` per column), the digits of `row`,
/// `null` for non-finite values, a closing brace.
fn encode_json(keys: &[String], values: &[f64], row: &FormattedRow, out: &mut String) {
    debug_assert_eq!(row.len(), values.len() + 1);
    out.push_str(&keys[0]);
    out.push_str(row.field(0));
    for (k, &v) in values.iter().enumerate() {
        out.push_str(&keys[k + 1]);
        if v.is_finite() {
            out.push_str(row.field(k + 1));
        } else {
            out.push_str("null");
        }
    }
    out.push('}');
}

/// The JSON key prefixes of a started [`McapRecorder`]'s channels.
#[derive(Debug, Clone)]
/// Shared with the recorder (not copied: one key per column).
pub(crate) struct JsonKeys(std::sync::Arc<Vec<Vec<String>>>);

impl JsonKeys {
    /// Appends the JSON message of a formatted row of `channel` to `out`
    /// (what [`McapRecorder::write_formatted`] writes).
    pub(crate) fn encode(
        &self,
        channel: usize,
        values: &[f64],
        row: &FormattedRow,
        out: &mut String,
    ) {
        encode_json(&self.0[channel], values, row, out);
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
            .compression(Some(mcap::Compression::Zstd))
            .compression_level(ZSTD_LEVEL)
            // Each chunk is assembled in memory and appended, instead of a
            // placeholder header patched by seeking back: the file is
            // written front to back, so it is hashed as it is written.
            .disable_seeking(true)
            .profile("")
            .library(concat!("paboc-sim ", env!("CARGO_PKG_VERSION")));
        let mut w = opts
            .create(BufWriter::with_capacity(
                1 << 16,
                TrickleSyncFile::new(file),
            ))
            .map_err(|e| self.mcap_err(e))?;
        let meta = BTreeMap::new();
        if let Some(m) = &self.extras.metadata {
            w.write_metadata(&mcap::records::Metadata {
                name: MCAP_METADATA_NAME.to_owned(),
                metadata: m.clone(),
            })
            .map_err(|e| self.mcap_err(e))?;
        }
        if let Some(text) = &self.extras.scenario {
            w.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: MCAP_SCENARIO_ATTACHMENT.to_owned(),
                media_type: "application/toml".to_owned(),
                data: std::borrow::Cow::Borrowed(text.as_bytes()),
            })
            .map_err(|e| self.mcap_err(e))?;
        }
        let mut all_keys = Vec::with_capacity(channels.len());
        for ch in channels {
            let schema = Self::json_schema(ch, self.extras.kind);
            let sid = w
                .add_schema(
                    &format!("paboc.{}", ch.name),
                    "jsonschema",
                    schema.as_bytes(),
                )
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
            all_keys.push(keys);
        }
        self.keys = std::sync::Arc::new(all_keys);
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
                    .map_err(|e| RecordError::io("write", &self.tmp, e.into_error()))
            });
        match written {
            Ok(file) => sync_and_rename(file, &self.tmp, &self.path),
            Err(e) => {
                let _ = std::fs::remove_file(&self.tmp);
                Err(e)
            }
        }
    }
}

impl Drop for McapRecorder {
    fn drop(&mut self) {
        if self.writer.is_some() && !self.finished {
            let _ = self.finish();
        }
    }
}
