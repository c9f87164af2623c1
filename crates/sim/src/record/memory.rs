//! [`MemoryRecorder`]: keeps every row in memory, column-wise.

use std::collections::HashMap;
use std::sync::OnceLock;

use crate::record::{ChannelSpec, RecordError, Recorder, check_row, validate_specs};

/// The rows of one channel, stored column-wise.
#[derive(Debug, Clone)]
pub struct ChannelData {
    /// The channel's declaration.
    pub spec: ChannelSpec,
    /// The time of every row.
    pub t: Vec<f64>,
    /// `columns[k][row]` is value column `k` (as declared in `spec.columns`)
    /// of row `row`.
    pub columns: Vec<Vec<f64>>,
    /// Column name → index, built on the first [`ChannelData::column`] call
    /// (a linear search per lookup made the per-follower lookups of a
    /// 10⁵-follower run quadratic: 2·10¹⁰ string comparisons).
    index: OnceLock<HashMap<String, usize>>,
}

impl PartialEq for ChannelData {
    fn eq(&self, other: &Self) -> bool {
        self.spec == other.spec && self.t == other.t && self.columns == other.columns
    }
}

impl ChannelData {
    /// The values of the column named `name` (`"t"` gives the times); O(1)
    /// after the first call.
    pub fn column(&self, name: &str) -> Option<&[f64]> {
        if name == "t" {
            return Some(&self.t);
        }
        let index = self.index.get_or_init(|| {
            let mut m = HashMap::with_capacity(self.spec.columns.len());
            for (k, c) in self.spec.columns.iter().enumerate() {
                // The first of equal names wins, as the linear search did
                // (specs are validated to have unique names anyway).
                m.entry(c.clone()).or_insert(k);
            }
            m
        });
        Some(&self.columns[*index.get(name)?])
    }

    /// Number of rows recorded.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// `true` when no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Row `row` as `(t, values)`, or `None` past the end.
    pub fn row(&self, row: usize) -> Option<(f64, Vec<f64>)> {
        let t = *self.t.get(row)?;
        Some((t, self.columns.iter().map(|c| c[row]).collect()))
    }
}

/// Keeps every recorded row (for figures, summaries and tests).
///
/// Unlike the file recorders it accepts any `t`, including non-finite ones,
/// and stores values unchanged.
#[derive(Debug, Clone, Default)]
pub struct MemoryRecorder {
    channels: Vec<ChannelData>,
    started: bool,
    finished: bool,
}

impl MemoryRecorder {
    /// An empty recorder.
    pub fn new() -> Self {
        Self::default()
    }

    /// All channels, in declaration order.
    pub fn channels(&self) -> &[ChannelData] {
        &self.channels
    }

    /// The channel named `name`.
    pub fn channel(&self, name: &str) -> Option<&ChannelData> {
        self.channels.iter().find(|c| c.spec.name == name)
    }

    /// `true` once [`finish`](Recorder::finish) was called.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Consumes the recorder, returning its channels.
    pub fn into_channels(self) -> Vec<ChannelData> {
        self.channels
    }
}

impl Recorder for MemoryRecorder {
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError> {
        if self.started {
            return Err(RecordError::State("MemoryRecorder::start called twice"));
        }
        validate_specs(channels)?;
        self.channels = channels
            .iter()
            .map(|spec| ChannelData {
                spec: spec.clone(),
                t: Vec::new(),
                columns: vec![Vec::new(); spec.columns.len()],
                index: OnceLock::new(),
            })
            .collect();
        self.started = true;
        Ok(())
    }

    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        if !self.started {
            return Err(RecordError::State("MemoryRecorder::record before start"));
        }
        if self.finished {
            return Err(RecordError::State("MemoryRecorder::record after finish"));
        }
        let count = self.channels.len();
        let Some(ch) = self.channels.get_mut(channel) else {
            return Err(RecordError::UnknownChannel { channel, count });
        };
        check_row(std::slice::from_ref(&ch.spec), 0, values)?;
        ch.t.push(t);
        for (col, &v) in ch.columns.iter_mut().zip(values) {
            col.push(v);
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        if !self.started {
            return Err(RecordError::State("MemoryRecorder::finish before start"));
        }
        if self.finished {
            return Err(RecordError::State("MemoryRecorder::finish called twice"));
        }
        self.finished = true;
        Ok(())
    }
}
