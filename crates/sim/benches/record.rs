//! Benchmark of recording a run to disk: 2001 rows of a 12-column `metrics`
//! channel and a 150-column `trajectory` channel (the size of the paper's
//! 20 s run at a 0.01 s record interval), written as CSV files and `run.mcap`
//! into a temporary directory, `start` to `finish` (flush, `fsync`, rename)
//! included.
//!
//! Variants: `pair` — a [`CsvRecorder`] and a [`McapRecorder`] fed the same
//! rows (each converts every number to text); `combined` — one
//! [`CsvMcapRecorder`] (each number converted once); `combined_background` —
//! the same on its background thread (the time until `finish` returns, i.e.
//! everything written); `format_only` — the
//! number-to-text work alone into a `String` with `core::fmt` and with `zmij`
//! (the formatter the recorders use), for reference.
//!
//! Run with `cargo bench -p paboc-sim --bench record`.

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{Criterion, criterion_group, criterion_main};
use paboc_sim::record::{
    ChannelSpec, CsvMcapRecorder, CsvRecorder, McapRecorder, MultiRecorder, Recorder,
};

const ROWS: usize = 2001;
const METRICS: usize = 12;
const TRAJECTORY: usize = 150;

fn specs() -> Vec<ChannelSpec> {
    vec![
        ChannelSpec::new("metrics", (1..=METRICS).map(|k| format!("m_{k}"))),
        ChannelSpec::new("trajectory", (1..=TRAJECTORY).map(|k| format!("x_{k}"))),
    ]
}

/// Smooth, full-precision values like a simulated trajectory: decaying and
/// growing oscillations over several orders of magnitude.
fn rows() -> Vec<(f64, Vec<f64>, Vec<f64>)> {
    (0..ROWS)
        .map(|r| {
            let t = r as f64 * 0.01;
            let f = |k: usize| {
                let k = k as f64;
                (0.37 * k + (1.0 + 0.1 * k) * t).sin() * (0.2 * t - 0.05 * k).exp()
            };
            let m = (0..METRICS).map(|k| f(k).abs()).collect();
            let x = (0..TRAJECTORY).map(|k| f(k + 100)).collect();
            (t, m, x)
        })
        .collect()
}

struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Self {
        let d = std::env::temp_dir().join(format!("paboc-bench-record-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("temp dir");
        Self(d)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn record_all(rec: &mut dyn Recorder, rows: &[(f64, Vec<f64>, Vec<f64>)]) {
    rec.start(&specs()).expect("start");
    for (t, m, x) in rows {
        rec.record(0, *t, m).expect("metrics row");
        rec.record(1, *t, x).expect("trajectory row");
    }
    rec.finish().expect("finish");
}

fn bench_record(c: &mut Criterion) {
    let rows = rows();
    let dir = TempDir::new();
    let mut group = c.benchmark_group("record_2001_rows");
    group.sample_size(10);
    group.bench_function("pair", |b| {
        b.iter(|| {
            let mut rec = MultiRecorder::new()
                .with(Box::new(CsvRecorder::new(&dir.0)))
                .with(Box::new(McapRecorder::new(&dir.0)));
            record_all(&mut rec, black_box(&rows));
        })
    });
    group.bench_function("combined", |b| {
        b.iter(|| {
            let mut rec = CsvMcapRecorder::new(&dir.0);
            record_all(&mut rec, black_box(&rows));
        })
    });
    group.bench_function("combined_background", |b| {
        b.iter(|| {
            let mut rec = CsvMcapRecorder::new(&dir.0).background(true);
            record_all(&mut rec, black_box(&rows));
        })
    });
    group.bench_function("format_only_core_fmt", |b| {
        let mut s = String::with_capacity(1 << 23);
        b.iter(|| {
            use std::fmt::Write;
            s.clear();
            for (t, m, x) in black_box(&rows) {
                for v in std::iter::once(t).chain(m).chain(x) {
                    let _ = write!(s, "{v},");
                }
            }
            s.len()
        })
    });
    group.bench_function("format_only_zmij", |b| {
        let mut s = String::with_capacity(1 << 23);
        let mut buf = zmij::Buffer::new();
        b.iter(|| {
            s.clear();
            for (t, m, x) in black_box(&rows) {
                for v in std::iter::once(t).chain(m).chain(x) {
                    s.push_str(buf.format(*v));
                    s.push(',');
                }
            }
            s.len()
        })
    });
    group.finish();
}

criterion_group!(benches, bench_record);
criterion_main!(benches);
