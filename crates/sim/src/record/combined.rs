//! [`CsvMcapRecorder`]: the CSV and MCAP outputs of a run, each number
//! converted to text once, optionally on a background thread.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender};
use std::thread::JoinHandle;

use crate::record::mcap_file::{JsonKeys, log_time_ns};
use crate::record::{
    ChannelSpec, CsvRecorder, FormattedRow, McapExtras, McapRecorder, RecordError, Recorder,
    check_row, validate_specs,
};

/// Rows per batch handed to the background thread.
const BATCH_ROWS: usize = 64;
/// A batch is also handed over once its data (values, or encoded JSON) reaches this many
/// bytes, so the rows in flight stay bounded in memory for wide rows too: at N = 10⁴
/// followers a metrics row is ≈ 0.5 MB of JSON, and 64-row batches held ≈ 110 MB.
const BATCH_BYTES: usize = 1 << 20;
/// Batches in flight between the caller and the background thread.
const QUEUE_BATCHES: usize = 4;

/// Writes the same files as a [`CsvRecorder`] and a [`McapRecorder`] side by
/// side (`<dir>/<name>.csv` per channel and `<dir>/run.mcap`, byte for byte
/// what the two would write), but converts every number of a row to text
/// only once: the digits of the CSV line are reused for the MCAP message's
/// JSON.
///
/// A row is checked against both outputs before anything is written: a row
/// one of them would reject (e.g. a negative `t`, which MCAP cannot store)
/// is written to neither, so the CSV files and the MCAP file always hold the
/// same rows. After a write (I/O) error has been returned, every later
/// `record` is refused with [`RecordError::State`]; `finish` still puts the
/// files in place with the rows written before the error. Atomicity and interruption behave as for the two recorders
/// (see the [module docs](crate::record)): files appear under their final
/// names on [`finish`](Recorder::finish) or drop, complete with every row
/// recorded so far.
///
/// # Background thread
///
/// With [`background(true)`](CsvMcapRecorder::background) the text
/// conversion and the writes run on a thread of their own, so the caller
/// (the integration loop) only copies each row into a batch of
/// 64 rows or 1 MiB of values, whichever comes first; at most 4 batches are
/// queued (the caller waits when the writer falls behind, memory stays
/// bounded). That thread formats the numbers, writes the CSV files and encodes
/// the MCAP messages; a second thread compresses and writes `run.mcap`
/// (batches of 64 messages or 1 MiB of JSON, at most 4 queued), so that
/// compression overlaps the formatting. What changes for the caller:
///
/// - [`start`](Recorder::start) opens the files on the calling thread, so
///   a missing directory is reported there as before;
/// - [`record`](Recorder::record) checks the row (channel, column count,
///   `t`) on the calling thread and returns those errors at once; an I/O
///   error of the writer is returned by a later `record` (at the latest
///   when the queue is full) or by [`finish`](Recorder::finish);
/// - `finish` (or dropping the recorder) hands over the last rows, waits for
///   the thread and returns its first error: when `finish` returns, the files
///   are complete and in place, as without the thread (after a write error
///   of one file the other may hold up to 4 × 64 rows more). A Ctrl-C handler that
///   sets a flag, stops the loop and calls `finish` (or lets the recorder
///   drop) therefore keeps every recorded row.
///
/// ```
/// use paboc_sim::record::{ChannelSpec, CsvMcapRecorder, Recorder};
/// # fn main() -> Result<(), paboc_sim::record::RecordError> {
/// let dir = std::env::temp_dir().join(format!("paboc-combined-doc-{}", std::process::id()));
/// std::fs::create_dir_all(&dir).unwrap();
/// for background in [false, true] {
///     let mut rec = CsvMcapRecorder::new(&dir).background(background);
///     rec.start(&[ChannelSpec::new("metrics", ["dist_1"])])?;
///     rec.record(0, 0.0, &[0.5])?;
///     rec.record(0, 0.01, &[f64::INFINITY])?;
///     rec.finish()?;
///     let text = std::fs::read_to_string(dir.join("metrics.csv")).unwrap();
///     assert_eq!(text, "t,dist_1\n0,0.5\n0.01,inf\n");
///     assert!(dir.join("run.mcap").is_file());
/// }
/// # std::fs::remove_dir_all(&dir).unwrap();
/// # Ok(())
/// # }
/// ```
#[derive(Debug)]
pub struct CsvMcapRecorder {
    background: bool,
    channels: Vec<ChannelSpec>,
    state: State,
    /// A write error was returned: later rows are refused.
    failed: bool,
}

/// Where the writer lives.
#[derive(Debug)]
enum State {
    /// Not started: the two parts, still to be started.
    New(Box<Writer>),
    /// Started, writing on the calling thread.
    Inline(Box<Writer>),
    /// Started, writing on a background thread.
    Worker(Worker),
    /// Finished (or failed to start).
    Done,
}

/// The two recorders and the row buffer shared by their encodings.
#[derive(Debug)]
struct Writer {
    csv: CsvRecorder,
    mcap: McapSink,
    row: FormattedRow,
}

/// Where the MCAP messages go.
#[derive(Debug)]
enum McapSink {
    /// Encoded, compressed and written on the formatting thread.
    Inline(Box<McapRecorder>),
    /// Encoded on the formatting thread, compressed and written on a thread
    /// of their own (the background mode).
    Stage(McapStage),
}

impl Writer {
    /// Writes a row already checked; `log_time` from [`log_time_ns`].
    fn write(
        &mut self,
        channel: usize,
        t: f64,
        log_time: u64,
        values: &[f64],
    ) -> Result<(), RecordError> {
        self.row.format(t, values);
        let a = self.csv.write_formatted(channel, &self.row);
        let b = match &mut self.mcap {
            McapSink::Inline(m) => m.write_formatted(channel, log_time, values, &self.row),
            McapSink::Stage(m) => m.push(channel, log_time, values, &self.row),
        };
        a.and(b)
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        let mcap = match &mut self.mcap {
            McapSink::Inline(m) => m,
            McapSink::Stage(stage) => {
                // The MCAP thread commits run.mcap (fsync, rename) while the
                // CSV files are committed here.
                let sent = stage.close();
                let a = self.csv.finish();
                let b = stage.join();
                return a.and(sent).and(b);
            }
        };
        // The MCAP and the CSV files are committed (fsync, rename) concurrently:
        // the waits for the disk overlap instead of adding up.
        // The thread only borrows the cell, so if it cannot be started the MCAP
        // recorder is still here and is committed after the CSV files.
        let csv = &mut self.csv;
        let mcap = std::sync::Mutex::new(mcap);
        let finish_mcap = || match mcap.lock() {
            Ok(mut m) => m.finish(),
            Err(_) => Err(RecordError::State("the MCAP commit panicked")),
        };
        std::thread::scope(
            |s| match std::thread::Builder::new().spawn_scoped(s, finish_mcap) {
                Ok(h) => {
                    let a = csv.finish();
                    let b = h
                        .join()
                        .unwrap_or(Err(RecordError::State("the MCAP commit panicked")));
                    a.and(b)
                }
                Err(_) => {
                    let a = csv.finish();
                    a.and(finish_mcap())
                }
            },
        )
    }
}

/// MCAP messages handed to the MCAP thread: `(channel, log_time, end)` with
/// the JSON texts of all messages in one buffer (message k ends at `end`).
#[derive(Debug, Default)]
struct MessageBatch {
    messages: Vec<(usize, u64, usize)>,
    json: String,
}

/// Waits for a background thread (once: later calls return `Ok`) and returns
/// its result, or `panicked` as [`RecordError::State`] if it panicked.
fn join_worker(
    handle: &mut Option<JoinHandle<Result<(), RecordError>>>,
    panicked: &'static str,
) -> Result<(), RecordError> {
    handle.take().map_or(Ok(()), |h| {
        h.join().unwrap_or(Err(RecordError::State(panicked)))
    })
}

/// The formatting thread's side of the MCAP thread: the rows' JSON messages
/// are encoded here (reusing the CSV digits) and handed over in batches of
/// [`BATCH_ROWS`] or [`BATCH_BYTES`], at most [`QUEUE_BATCHES`] in flight; the MCAP thread
/// compresses and writes them (zstd is the largest single cost of a run's
/// recording, so it runs beside the number formatting instead of after it).
#[derive(Debug)]
struct McapStage {
    keys: JsonKeys,
    tx: Option<SyncSender<MessageBatch>>,
    /// Emptied batches coming back, reused to avoid allocating.
    recycled: Receiver<MessageBatch>,
    batch: MessageBatch,
    handle: Option<JoinHandle<Result<(), RecordError>>>,
}

impl McapStage {
    /// Moves the started recorder `mcap` to a thread of its own.
    fn spawn(mcap: McapRecorder) -> Result<Self, RecordError> {
        let keys = mcap.json_keys();
        let (tx, rx) = std::sync::mpsc::sync_channel::<MessageBatch>(QUEUE_BATCHES);
        let (back_tx, recycled) = std::sync::mpsc::channel::<MessageBatch>();
        let handle = std::thread::Builder::new()
            .name("paboc-mcap".into())
            .spawn(move || run_mcap_stage(mcap, &rx, &back_tx))
            .map_err(|e| RecordError::io("spawn MCAP thread", "", e))?;
        Ok(Self {
            keys,
            tx: Some(tx),
            recycled,
            batch: MessageBatch::default(),
            handle: Some(handle),
        })
    }

    /// Encodes a formatted row as the channel's JSON message and queues it.
    fn push(
        &mut self,
        channel: usize,
        log_time: u64,
        values: &[f64],
        row: &FormattedRow,
    ) -> Result<(), RecordError> {
        self.keys.encode(channel, values, row, &mut self.batch.json);
        let end = self.batch.json.len();
        self.batch.messages.push((channel, log_time, end));
        if self.batch.messages.len() >= BATCH_ROWS || self.batch.json.len() >= BATCH_BYTES {
            return self.send();
        }
        Ok(())
    }

    fn send(&mut self) -> Result<(), RecordError> {
        if self.batch.messages.is_empty() {
            return Ok(());
        }
        let Some(tx) = &self.tx else {
            return Err(RecordError::State(
                "CsvMcapRecorder::record after a write error",
            ));
        };
        let fresh = self.recycled.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, fresh);
        if tx.send(full).is_err() {
            // The thread stopped on an error: report it.
            return self.join();
        }
        Ok(())
    }

    /// Sends the last messages and closes the queue: the thread then
    /// finishes the file.
    fn close(&mut self) -> Result<(), RecordError> {
        let sent = self.send();
        self.tx = None;
        sent
    }

    /// Closes the queue and waits for the thread, returning its result (its
    /// first write error, or the result of finishing the file); later calls
    /// return `Ok`.
    fn join(&mut self) -> Result<(), RecordError> {
        self.tx = None;
        join_worker(&mut self.handle, "the MCAP thread panicked")
    }
}

impl Drop for McapStage {
    fn drop(&mut self) {
        // The file must be complete when the recorder is gone.
        let _ = self.close();
        let _ = self.join();
    }
}

/// The MCAP thread: writes every message until the queue is closed, then
/// finishes the file. On the first write error it finishes the file with
/// the messages written so far and returns the error.
fn run_mcap_stage(
    mut mcap: McapRecorder,
    rx: &Receiver<MessageBatch>,
    back: &Sender<MessageBatch>,
) -> Result<(), RecordError> {
    while let Ok(mut batch) = rx.recv() {
        let mut at = 0;
        for &(channel, log_time, end) in &batch.messages {
            if let Err(e) = mcap.write_json(channel, log_time, &batch.json.as_bytes()[at..end]) {
                let _ = mcap.finish();
                return Err(e);
            }
            at = end;
        }
        batch.messages.clear();
        batch.json.clear();
        // The sender may be gone already (finishing): nothing to reuse then.
        let _ = back.send(batch);
    }
    mcap.finish()
}

/// Rows handed to the background thread: `(channel, t, log_time, values)`
/// with the values of all rows in one flat buffer.
#[derive(Debug, Default)]
struct Batch {
    rows: Vec<(usize, f64, u64, usize)>,
    values: Vec<f64>,
}

impl Batch {
    fn clear(&mut self) {
        self.rows.clear();
        self.values.clear();
    }
}

/// The caller's side of the background thread.
#[derive(Debug)]
struct Worker {
    tx: Option<SyncSender<Batch>>,
    /// Emptied batches coming back, reused to avoid allocating.
    recycled: Receiver<Batch>,
    batch: Batch,
    failed: Arc<AtomicBool>,
    handle: Option<JoinHandle<Result<(), RecordError>>>,
}

impl Worker {
    fn spawn(writer: Box<Writer>) -> Result<Self, RecordError> {
        let Writer { csv, mcap, row } = *writer;
        let mcap = match mcap {
            McapSink::Inline(m) => McapSink::Stage(McapStage::spawn(*m)?),
            stage @ McapSink::Stage(_) => stage,
        };
        let mut writer = Box::new(Writer { csv, mcap, row });
        let (tx, rx) = std::sync::mpsc::sync_channel::<Batch>(QUEUE_BATCHES);
        let (back_tx, recycled) = std::sync::mpsc::channel::<Batch>();
        let failed = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&failed);
        let spawned = std::thread::Builder::new()
            .name("paboc-record".into())
            .spawn(move || run_worker(&mut writer, &rx, &back_tx, &flag));
        let handle = spawned.map_err(|e| RecordError::io("spawn recording thread", "", e))?;
        Ok(Self {
            tx: Some(tx),
            recycled,
            batch: Batch::default(),
            failed,
            handle: Some(handle),
        })
    }

    /// Queues one checked row; sends the batch when it is full.
    fn push(
        &mut self,
        channel: usize,
        t: f64,
        log_time: u64,
        values: &[f64],
    ) -> Result<(), RecordError> {
        if self.tx.is_none() {
            return Err(RecordError::State(
                "CsvMcapRecorder::record after a write error",
            ));
        }
        if self.failed.load(Ordering::Acquire) {
            return self.join();
        }
        self.batch.rows.push((channel, t, log_time, values.len()));
        self.batch.values.extend_from_slice(values);
        if self.batch.rows.len() >= BATCH_ROWS
            || self.batch.values.len() * std::mem::size_of::<f64>() >= BATCH_BYTES
        {
            return self.send();
        }
        Ok(())
    }

    fn send(&mut self) -> Result<(), RecordError> {
        if self.batch.rows.is_empty() {
            return Ok(());
        }
        let fresh = self.recycled.try_recv().unwrap_or_default();
        let full = std::mem::replace(&mut self.batch, fresh);
        let Some(tx) = &self.tx else {
            return Err(RecordError::State(
                "CsvMcapRecorder::record after a write error",
            ));
        };
        if tx.send(full).is_err() {
            // The thread stopped on an error: report it.
            return self.join();
        }
        Ok(())
    }

    /// Sends the last rows, closes the queue and waits for the thread; its
    /// result (the first write error, or the result of finishing the files).
    /// After a write error was already returned by `record` the files are in
    /// place (with the rows written before the error) and this returns `Ok`.
    fn finish(&mut self) -> Result<(), RecordError> {
        if self.tx.is_none() {
            return self.join();
        }
        let sent = self.send();
        let joined = self.join();
        joined.and(sent)
    }

    /// Closes the queue and waits for the thread, returning its result;
    /// later calls return `Ok`.
    fn join(&mut self) -> Result<(), RecordError> {
        self.tx = None;
        join_worker(&mut self.handle, "the recording thread panicked")
    }
}

/// The background thread: writes every batch until the queue is closed,
/// then finishes the files. On the first write error it raises `failed`,
/// finishes the files with the rows written so far and returns the error.
fn run_worker(
    writer: &mut Writer,
    rx: &Receiver<Batch>,
    back: &Sender<Batch>,
    failed: &AtomicBool,
) -> Result<(), RecordError> {
    while let Ok(mut batch) = rx.recv() {
        let mut at = 0;
        for &(channel, t, log_time, n) in &batch.rows {
            let values = &batch.values[at..at + n];
            at += n;
            if let Err(e) = writer.write(channel, t, log_time, values) {
                failed.store(true, Ordering::Release);
                // Complete the files with the rows written so far.
                let _ = writer.finish();
                return Err(e);
            }
        }
        batch.clear();
        // The caller may be gone already (finishing): nothing to reuse then.
        let _ = back.send(batch);
    }
    writer.finish()
}

impl CsvMcapRecorder {
    /// CSV files and `run.mcap` in the existing directory `dir`, written on
    /// the calling thread.
    pub fn new(dir: impl AsRef<Path>) -> Self {
        let dir = dir.as_ref();
        Self::from_parts(CsvRecorder::new(dir), McapRecorder::new(dir))
    }

    /// Combines two recorders that have not been started (e.g. to write the
    /// MCAP file elsewhere, [`McapRecorder::to_file`]).
    pub fn from_parts(csv: CsvRecorder, mcap: McapRecorder) -> Self {
        Self {
            background: false,
            failed: false,
            channels: Vec::new(),
            state: State::New(Box::new(Writer {
                csv,
                mcap: McapSink::Inline(Box::new(mcap)),
                row: FormattedRow::default(),
            })),
        }
    }

    /// Converts and writes on a background thread (see
    /// [the type docs](CsvMcapRecorder#background-thread)); takes effect at
    /// [`start`](Recorder::start).
    #[must_use]
    pub fn background(mut self, on: bool) -> Self {
        self.background = on;
        self
    }

    /// With the MCAP file's metadata record, scenario attachment and schema
    /// units (see [`McapExtras`]); takes effect at [`start`](Recorder::start),
    /// ignored after it.
    #[must_use]
    pub fn mcap_extras(mut self, extras: McapExtras) -> Self {
        if let State::New(w) = &mut self.state
            && let McapSink::Inline(m) = &mut w.mcap
        {
            m.extras = extras;
        }
        self
    }

    /// `true` if rows are written on a background thread once started.
    pub fn is_background(&self) -> bool {
        self.background
    }

    /// Checks a row against both outputs; returns its MCAP log time.
    fn check(&self, channel: usize, t: f64, values: &[f64]) -> Result<u64, RecordError> {
        check_row(&self.channels, channel, values)?;
        log_time_ns(t).map_err(|reason| RecordError::InvalidTime {
            channel: self.channels[channel].name.clone(),
            t,
            reason,
        })
    }
}

impl Recorder for CsvMcapRecorder {
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError> {
        let State::New(_) = self.state else {
            return Err(RecordError::State("CsvMcapRecorder::start called twice"));
        };
        validate_specs(channels)?;
        let State::New(mut w) = std::mem::replace(&mut self.state, State::Done) else {
            unreachable!("checked above")
        };
        // Both parts are started (and finish themselves when dropped) even
        // if one fails; the first error is returned.
        let a = w.csv.start(channels);
        let b = match &mut w.mcap {
            McapSink::Inline(m) => m.start(channels),
            McapSink::Stage(_) => Err(RecordError::State("CsvMcapRecorder::start called twice")),
        };
        a.and(b)?;
        self.channels = channels.to_vec();
        self.state = if self.background {
            State::Worker(Worker::spawn(w)?)
        } else {
            State::Inline(w)
        };
        Ok(())
    }

    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        match self.state {
            State::New(_) => {
                return Err(RecordError::State("CsvMcapRecorder::record before start"));
            }
            State::Done => {
                return Err(RecordError::State("CsvMcapRecorder::record after finish"));
            }
            State::Inline(_) | State::Worker(_) => {}
        }
        if self.failed {
            return Err(RecordError::State(
                "CsvMcapRecorder::record after a write error",
            ));
        }
        let log_time = self.check(channel, t, values)?;
        let res = match &mut self.state {
            State::Inline(w) => w.write(channel, t, log_time, values),
            State::Worker(w) => w.push(channel, t, log_time, values),
            State::New(_) | State::Done => unreachable!("checked above"),
        };
        self.failed = res.is_err();
        res
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        match std::mem::replace(&mut self.state, State::Done) {
            State::New(w) => {
                self.state = State::New(w);
                Err(RecordError::State("CsvMcapRecorder::finish before start"))
            }
            State::Done => Err(RecordError::State("CsvMcapRecorder::finish called twice")),
            State::Inline(mut w) => w.finish(),
            State::Worker(mut w) => w.finish(),
        }
    }
}

impl Drop for CsvMcapRecorder {
    fn drop(&mut self) {
        // Inline parts finish themselves when dropped; the thread must be
        // joined so that the files are complete when the drop returns.
        if let State::Worker(w) = &mut self.state {
            let _ = w.finish();
        }
    }
}
