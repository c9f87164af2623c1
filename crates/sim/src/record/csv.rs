//! [`CsvRecorder`]: one CSV file per channel.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::record::atomic::AtomicFile;
use crate::record::{ChannelSpec, FormattedRow, RecordError, Recorder, check_row, validate_specs};

/// Writes channel `name` to `<dir>/<name>.csv` (format in the
/// [module docs](crate::record)), atomically: rows go to `<name>.csv.tmp`
/// and the file is renamed into place by [`finish`](Recorder::finish) or,
/// if `finish` was not called, when the recorder is dropped.
///
/// The output directory must exist; it is not created.
#[derive(Debug)]
pub struct CsvRecorder {
    dir: PathBuf,
    channels: Vec<ChannelSpec>,
    files: Vec<AtomicFile>,
    row: FormattedRow,
    state: State,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    New,
    Started,
    Finished,
}

impl CsvRecorder {
    /// A recorder writing into the existing directory `dir`.
    pub fn new(dir: impl AsRef<Path>) -> Self {
        Self {
            dir: dir.as_ref().to_path_buf(),
            channels: Vec::new(),
            files: Vec::new(),
            row: FormattedRow::default(),
            state: State::New,
        }
    }

    /// The final path of the file of channel `name`: `<dir>/<name>.csv`.
    pub fn path_of(&self, name: &str) -> PathBuf {
        self.dir.join(format!("{name}.csv"))
    }

    fn write_line(&mut self, channel: usize, line: &str) -> Result<(), RecordError> {
        let file = &mut self.files[channel];
        file.writer()
            .write_all(line.as_bytes())
            .map_err(|e| RecordError::io("write", file.path(), e))
    }

    /// Checks a row as [`Recorder::record`] does, without writing it.
    pub(crate) fn check(&self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        match self.state {
            State::New => return Err(RecordError::State("CsvRecorder::record before start")),
            State::Finished => return Err(RecordError::State("CsvRecorder::record after finish")),
            State::Started => {}
        }
        check_row(&self.channels, channel, values)?;
        if !t.is_finite() {
            return Err(RecordError::InvalidTime {
                channel: self.channels[channel].name.clone(),
                t,
                reason: "time must be finite",
            });
        }
        Ok(())
    }

    /// Writes a row already formatted (and accepted by [`check`](Self::check)).
    pub(crate) fn write_formatted(
        &mut self,
        channel: usize,
        row: &FormattedRow,
    ) -> Result<(), RecordError> {
        self.write_line(channel, row.csv_line())
    }
}

impl Recorder for CsvRecorder {
    fn start(&mut self, channels: &[ChannelSpec]) -> Result<(), RecordError> {
        if self.state != State::New {
            return Err(RecordError::State("CsvRecorder::start called twice"));
        }
        validate_specs(channels)?;
        if !self.dir.is_dir() {
            return Err(RecordError::io(
                "open output directory",
                &self.dir,
                std::io::Error::new(std::io::ErrorKind::NotFound, "not an existing directory"),
            ));
        }
        let mut files = Vec::with_capacity(channels.len());
        for ch in channels {
            files.push(AtomicFile::create(self.path_of(&ch.name))?);
        }
        self.files = files;
        self.channels = channels.to_vec();
        self.state = State::Started;
        for k in 0..self.channels.len() {
            let mut header = String::from("t");
            for c in &self.channels[k].columns {
                header.push(',');
                header.push_str(c);
            }
            header.push('\n');
            self.write_line(k, &header)?;
        }
        Ok(())
    }

    fn record(&mut self, channel: usize, t: f64, values: &[f64]) -> Result<(), RecordError> {
        self.check(channel, t, values)?;
        let mut row = std::mem::take(&mut self.row);
        row.format(t, values);
        let res = self.write_formatted(channel, &row);
        self.row = row;
        res
    }

    fn finish(&mut self) -> Result<(), RecordError> {
        match self.state {
            State::New => return Err(RecordError::State("CsvRecorder::finish before start")),
            State::Finished => return Err(RecordError::State("CsvRecorder::finish called twice")),
            State::Started => {}
        }
        self.state = State::Finished;
        // One file per channel, committed (fsync, rename) concurrently.
        // Each thread only borrows its file's cell: if a thread cannot be
        // started, the file is still in the cell and is committed here.
        let cells: Vec<std::sync::Mutex<Option<AtomicFile>>> = self
            .files
            .drain(..)
            .map(|f| std::sync::Mutex::new(Some(f)))
            .collect();
        let commit = |cell: &std::sync::Mutex<Option<AtomicFile>>| match cell.lock() {
            Ok(mut g) => g.take().map_or(Ok(()), AtomicFile::commit),
            Err(_) => Err(RecordError::State("a CSV commit panicked")),
        };
        std::thread::scope(|s| {
            let mut pending = Vec::with_capacity(cells.len());
            let mut first = Ok(());
            for cell in &cells {
                match std::thread::Builder::new().spawn_scoped(s, move || commit(cell)) {
                    Ok(h) => pending.push(h),
                    Err(_) => {
                        let res = commit(cell);
                        if first.is_ok() {
                            first = res;
                        }
                    }
                }
            }
            for h in pending {
                let res = h
                    .join()
                    .unwrap_or(Err(RecordError::State("a CSV commit panicked")));
                if first.is_ok() {
                    first = res;
                }
            }
            first
        })
    }
}

impl Drop for CsvRecorder {
    fn drop(&mut self) {
        if self.state == State::Started {
            let _ = self.finish();
        }
    }
}
