//! [`Progress`]: a single self-updating progress line on stderr.
//!
//! Shown by default only when stderr is a terminal; [`set_forced`] (the
//! CLI's `--progress`) shows it on any stderr, then as plain lines (one
//! every 2 s at most) instead of a line redrawn in place.

use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Set by [`set_forced`].
static FORCED: AtomicBool = AtomicBool::new(false);

/// Shows progress on stderr even when it is not a terminal (`--progress`).
pub fn set_forced(on: bool) {
    FORCED.store(on, Ordering::Relaxed);
}

/// `true` if progress is shown on stderr: it is a terminal, or
/// [`set_forced`] was called with `true`.
#[must_use]
pub fn stderr_enabled() -> bool {
    FORCED.load(Ordering::Relaxed) || std::io::stderr().is_terminal()
}

/// What a [`Progress`] counts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Unit {
    /// Simulated time in seconds: `t = 9.00 / 20 s`.
    Time,
    /// Items: `case 3 / 14`.
    Count(&'static str),
}

/// A progress line `label [#####.....]  45.0%  t = 9.00 / 20 s  1.2 s, ETA 1.5 s`
/// redrawn in place with a carriage return.
///
/// Nothing is drawn unless the output is enabled (by default: stderr is a
/// terminal), the run has lasted longer than the delay (default 1 s) and the
/// previous redraw is older than the interval (default 100 ms, i.e. at most
/// ~10 redraws per second). [`finish`](Progress::finish) (also called on
/// drop) erases the line if one was drawn, so nothing is left in logs or
/// terminal output of short runs.
pub struct Progress<W: Write = std::io::Stderr> {
    out: W,
    enabled: bool,
    label: String,
    total: f64,
    start: Instant,
    last: Option<Instant>,
    delay: Duration,
    interval: Duration,
    drawn: bool,
    finished: bool,
    line: String,
    unit: Unit,
    /// Redraw in place with `\r` (a terminal) or write whole lines.
    in_place: bool,
}

impl Progress<std::io::Stderr> {
    /// A progress line on stderr for a quantity running from 0 to `total`
    /// (e.g. the final simulation time), shown only if stderr is a terminal
    /// or progress is forced ([`set_forced`]).
    pub fn new(label: impl Into<String>, total: f64) -> Self {
        let err = std::io::stderr();
        let terminal = err.is_terminal();
        let p = Self::with_writer(err, stderr_enabled(), label, total);
        if terminal { p } else { p.lines() }
    }

    /// A progress line on stderr counting `total` items named `item`
    /// (`case 3 / 14`), shown as [`Progress::new`].
    pub fn count(label: impl Into<String>, item: &'static str, total: usize) -> Self {
        let mut p = Self::new(label, total as f64);
        p.unit = Unit::Count(item);
        p
    }
}

impl<W: Write> Progress<W> {
    /// A progress line on `out`, drawn only if `enabled`.
    pub fn with_writer(out: W, enabled: bool, label: impl Into<String>, total: f64) -> Self {
        Self {
            out,
            enabled,
            label: label.into(),
            total,
            start: Instant::now(),
            last: None,
            delay: Duration::from_secs(1),
            interval: Duration::from_millis(100),
            drawn: false,
            finished: false,
            line: String::with_capacity(128),
            unit: Unit::Time,
            in_place: true,
        }
    }

    /// Writes whole lines (for a log, not a terminal): no `\r`, at most one
    /// line every 2 s, nothing erased at the end.
    #[must_use]
    pub fn lines(mut self) -> Self {
        self.in_place = false;
        self.interval = Duration::from_secs(2);
        self
    }

    /// Writes `text` and a newline at once if the output is enabled (a
    /// header before the progress line).
    pub fn header(&mut self, text: &str) {
        if self.enabled {
            let _ = writeln!(self.out, "{text}");
            let _ = self.out.flush();
        }
    }

    /// Sets how long a run must last before the line first appears.
    #[must_use]
    pub fn delay(mut self, delay: Duration) -> Self {
        self.delay = delay;
        self
    }

    /// Sets the minimum time between two redraws.
    #[must_use]
    pub fn interval(mut self, interval: Duration) -> Self {
        self.interval = interval;
        self
    }

    /// `true` if the line is drawn at all.
    pub fn is_enabled(&self) -> bool {
        self.enabled
    }

    /// Reports progress `done` (in the units of `total`). Cheap when nothing
    /// is drawn: one clock read. Write errors are ignored (a progress line is
    /// not worth failing a run for).
    pub fn update(&mut self, done: f64) {
        if !self.enabled || self.finished {
            return;
        }
        let now = Instant::now();
        let elapsed = now.duration_since(self.start);
        if elapsed < self.delay {
            return;
        }
        if let Some(last) = self.last
            && now.duration_since(last) < self.interval
        {
            return;
        }
        self.last = Some(now);
        self.draw(done, elapsed);
    }

    fn draw(&mut self, done: f64, elapsed: Duration) {
        use std::fmt::Write as _;
        const WIDTH: usize = 30;
        let frac = if self.total > 0.0 && done.is_finite() {
            (done / self.total).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let filled = ((frac * WIDTH as f64).round() as usize).min(WIDTH);
        let secs = elapsed.as_secs_f64();
        self.line.clear();
        if self.in_place {
            self.line.push('\r');
        }
        let _ = write!(self.line, "{} [", self.label);
        for k in 0..WIDTH {
            self.line.push(if k < filled { '#' } else { '.' });
        }
        let _ = write!(self.line, "] {:5.1}%  ", 100.0 * frac);
        let _ = match self.unit {
            Unit::Time => write!(self.line, "t = {:.2} / {} s", done, self.total),
            Unit::Count(item) => write!(self.line, "{item} {done} / {}", self.total),
        };
        let _ = write!(self.line, "  {secs:.1} s");
        if frac > 0.0 && frac < 1.0 {
            let eta = secs * (1.0 - frac) / frac;
            let _ = write!(self.line, ", ETA {eta:.1} s");
        }
        if self.in_place {
            // Pad so that a shorter line fully overwrites a longer previous one.
            self.line.push_str("    ");
        } else {
            self.line.push('\n');
        }
        let _ = self.out.write_all(self.line.as_bytes());
        let _ = self.out.flush();
        self.drawn = true;
    }

    /// Erases the line if it was drawn; later updates draw nothing.
    pub fn finish(&mut self) {
        if self.finished {
            return;
        }
        self.finished = true;
        if self.drawn && self.in_place {
            let blank = " ".repeat(self.line.len());
            let _ = write!(self.out, "\r{blank}\r");
            let _ = self.out.flush();
        }
    }

    /// The writer (tests).
    pub fn get_ref(&self) -> &W {
        &self.out
    }
}

impl<W: Write> std::fmt::Debug for Progress<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Progress")
            .field("label", &self.label)
            .field("total", &self.total)
            .field("enabled", &self.enabled)
            .finish_non_exhaustive()
    }
}

impl<W: Write> Drop for Progress<W> {
    fn drop(&mut self) {
        self.finish();
    }
}
