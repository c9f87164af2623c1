//! Tests of the recorders, atomic writes, figures and the progress line.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

use crate::record::figure::{self, LineChart, Snapshot, YScale, convex_hull};
use crate::record::{
    AtomicFile, ChannelSpec, CsvMcapRecorder, CsvRecorder, McapRecorder, MemoryRecorder,
    MultiRecorder, Progress, RecordError, Recorder, atomic_write, fmt_f64, write_json_atomic,
};

/// A fresh empty directory, removed by `drop`.
struct TempDir(PathBuf);

impl TempDir {
    fn new(tag: &str) -> Self {
        static N: AtomicUsize = AtomicUsize::new(0);
        let dir = std::env::temp_dir().join(format!(
            "paboc-record-{tag}-{}-{}",
            std::process::id(),
            N.fetch_add(1, Ordering::Relaxed)
        ));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
    fn path(&self) -> &Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Deterministic pseudo-random `f64` bit patterns (SplitMix64), finite only.
fn random_values(n: usize, seed: u64) -> Vec<f64> {
    let mut g = paboc_numeric::SplitMix64::new(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let v = f64::from_bits(g.next_u64());
        if v.is_finite() {
            out.push(v);
        }
    }
    out
}

fn specs() -> Vec<ChannelSpec> {
    vec![
        ChannelSpec::new("metrics", ["esy_norm_1", "dist_1"]),
        ChannelSpec::new("trajectory", ["x_1_1", "x_1_2", "zeta_1_1"]),
    ]
}

/// The rows written by `fill`: channel, t, values.
fn rows() -> Vec<(usize, f64, Vec<f64>)> {
    let r = random_values(300, 7);
    let mut rows = Vec::new();
    for k in 0..50 {
        let t = k as f64 * 0.01;
        rows.push((0, t, vec![r[2 * k], r[2 * k + 1]]));
        rows.push((1, t, vec![r[100 + 3 * k], r[101 + 3 * k], r[102 + 3 * k]]));
    }
    // Special values.
    rows.push((0, 0.5, vec![f64::NAN, f64::INFINITY]));
    rows.push((
        1,
        0.5,
        vec![f64::NEG_INFINITY, -0.0, f64::MIN_POSITIVE / 4.0],
    ));
    rows.push((0, 1e-7, vec![f64::MAX, f64::MIN]));
    rows.push((1, 123456.789, vec![1e-5, 1e16 - 2.0, 1e16]));
    rows
}

fn fill(rec: &mut dyn Recorder) {
    rec.start(&specs()).unwrap();
    for (c, t, v) in rows() {
        rec.record(c, t, &v).unwrap();
    }
}

fn same_bits(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[test]
fn float_format_round_trips_bit_exactly() {
    let mut vals = random_values(20_000, 1);
    vals.extend([
        0.0,
        -0.0,
        1.0,
        0.1,
        1e-5,
        9.99999e-6,
        1e16,
        9.999999999999998e15,
        f64::MAX,
        f64::MIN_POSITIVE,
        5e-324,
        -2.5e-300,
    ]);
    for v in vals {
        let s = fmt_f64(v);
        let back: f64 = s.parse().unwrap();
        assert_eq!(back.to_bits(), v.to_bits(), "{v:e} -> {s}");
        assert!(s.len() <= 24, "{s} is not short");
    }
    assert_eq!(fmt_f64(f64::NAN), "NaN");
    assert_eq!(fmt_f64(f64::INFINITY), "inf");
    assert_eq!(fmt_f64(f64::NEG_INFINITY), "-inf");
    assert_eq!(fmt_f64(0.01), "0.01");
    assert_eq!(fmt_f64(1.5e-7), "1.5e-7");
    assert_eq!(fmt_f64(2e20), "2e20");
}

/// The previous formatter (`core::fmt`), as the reference for the `zmij` one.
fn core_fmt_f64(v: f64) -> String {
    let a = v.abs();
    if !v.is_finite() || a == 0.0 || (1e-5..1e16).contains(&a) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// 1067824573149455.25 exactly (the ulp is 1/8 here): half-way between the
/// shortest candidates `…455.2` and `…455.3`.
const TIE: f64 = f64::from_bits(4_831_897_797_498_996_858);

/// Deterministic `f64`s from every class (SplitMix64): raw bit patterns,
/// subnormals, magnitudes near 1, large and small exponents, short decimals,
/// integers, ±0, the extremes and the boundaries of fixed notation.
fn mixed_values(n: usize, seed: u64) -> Vec<f64> {
    let mut g = paboc_numeric::SplitMix64::new(seed);
    let mut next = move || g.next_u64();
    let mut out = vec![
        0.0,
        -0.0,
        1.0,
        -1.0,
        0.1,
        1e-5,
        1e-5f64.next_down(),
        1e16,
        1e16f64.next_down(),
        f64::MAX,
        f64::MIN,
        f64::MIN_POSITIVE,
        f64::MIN_POSITIVE.next_down(),
        5e-324,
        -5e-324,
        TIE, // a decimal tie: zmij and core::fmt differ
        123456.789,
    ];
    while out.len() < n {
        let z = next();
        let sign = z & 0x8000_0000_0000_0000;
        let mant = z & 0x000f_ffff_ffff_ffff;
        let v = match out.len() % 6 {
            0 => f64::from_bits(z),
            1 => f64::from_bits(sign | mant), // subnormal
            2 => f64::from_bits(sign | mant | (((z >> 52) % 120 + 960) << 52)), // |v| ~ 1
            3 => f64::from_bits(sign | mant | (((z >> 52) % 60 + 1) << 52)), // tiny normal
            4 => f64::from_bits(sign | mant | ((2046 - (z >> 52) % 60) << 52)), // huge
            _ => (z % 2_000_001) as f64 / 100.0 - 10_000.0, // short decimals
        };
        if v.is_finite() {
            out.push(v);
        }
    }
    out
}

#[test]
fn zmij_format_round_trips_and_equals_core_fmt_but_for_ties() {
    let vals = mixed_values(60_000, 11);
    let mut ties = 0;
    for &v in &vals {
        let s = fmt_f64(v);
        let back: f64 = s.parse().unwrap();
        assert_eq!(back.to_bits(), v.to_bits(), "{v:e} -> {s}");
        assert!(s.len() <= 24, "{s} is not short");
        let old = core_fmt_f64(v);
        if s != old {
            // Same notation and length, only the last digit differs by one,
            // and the exact value lies half-way between the two decimals.
            ties += 1;
            assert_eq!(s.len(), old.len(), "{s} vs {old}");
            let (a, b) = (s.as_bytes(), old.as_bytes());
            let k = a.iter().zip(b).position(|(x, y)| x != y).unwrap();
            assert!(!s.contains('e') || k < s.find('e').unwrap(), "{s} vs {old}");
            assert_eq!(a[..k], b[..k]);
            assert_eq!(a[k] + 1, b[k], "{s} vs {old}: not an even/odd tie");
            assert_eq!((a[k] - b'0') % 2, 0, "{s}: zmij keeps the even digit");
        }
    }
    assert!(ties >= 1, "the tie in the list is seen");
    assert!(ties < vals.len() / 50, "{ties} ties");
    assert_eq!(fmt_f64(TIE), "1067824573149455.2");
    assert_eq!(core_fmt_f64(TIE), "1067824573149455.3");
    for (v, s) in [
        (0.0, "0"),
        (-0.0, "-0"),
        (1.0, "1"),
        (-12.0, "-12"),
        (1e15, "1000000000000000"),
        (9.999999999999998e15, "9999999999999998"),
        (1e16, "1e16"),
        (2e20, "2e20"),
        (f64::MAX, "1.7976931348623157e308"),
        (1e-5, "0.00001"),
        (9.99999e-6, "9.99999e-6"),
        (5e-324, "5e-324"),
        (-2.5e-300, "-2.5e-300"),
        (f64::NAN, "NaN"),
        (-f64::NAN, "NaN"),
        (f64::INFINITY, "inf"),
        (f64::NEG_INFINITY, "-inf"),
    ] {
        assert_eq!(fmt_f64(v), s, "{v:e}");
        assert_eq!(core_fmt_f64(v), s, "{v:e}");
    }
}

/// Parses a CSV file written by [`CsvRecorder`].
fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(path).unwrap();
    assert!(text.ends_with('\n'), "last line complete");
    let mut lines = text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(|f| f.parse::<f64>().unwrap()).collect())
        .collect();
    (header, rows)
}

fn check_csv_dir(dir: &Path) {
    let specs = specs();
    for (c, spec) in specs.iter().enumerate() {
        let (header, got) = read_csv(&dir.join(format!("{}.csv", spec.name)));
        let mut want_header = vec!["t".to_string()];
        want_header.extend(spec.columns.iter().cloned());
        assert_eq!(header, want_header);
        let want: Vec<_> = rows().into_iter().filter(|r| r.0 == c).collect();
        assert_eq!(got.len(), want.len());
        for (g, (_, t, v)) in got.iter().zip(&want) {
            assert_eq!(g.len(), 1 + v.len());
            assert!(same_bits(g[0], *t));
            for (a, b) in g[1..].iter().zip(v) {
                assert!(same_bits(*a, *b), "{a:e} vs {b:e}");
            }
        }
    }
    let leftovers: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().ends_with(".tmp"))
        .collect();
    assert!(leftovers.is_empty(), "temporary files left: {leftovers:?}");
}

#[test]
fn csv_round_trip_bit_exact() {
    let dir = TempDir::new("csv");
    let mut rec = CsvRecorder::new(dir.path());
    fill(&mut rec);
    // Nothing under the final name before finish.
    assert!(!dir.path().join("metrics.csv").exists());
    assert!(has_tmp(dir.path(), "metrics.csv"));
    rec.finish().unwrap();
    check_csv_dir(dir.path());
    assert!(matches!(rec.finish(), Err(RecordError::State(_))));
    assert!(matches!(
        rec.record(0, 1.0, &[1.0, 2.0]),
        Err(RecordError::State(_))
    ));
}

#[test]
fn csv_dropped_without_finish_leaves_complete_files() {
    let dir = TempDir::new("csv-drop");
    {
        let mut rec = CsvRecorder::new(dir.path());
        fill(&mut rec);
    }
    check_csv_dir(dir.path());
}

#[test]
fn csv_is_readable_by_python_csv_module() {
    // An independent reader: Python's csv module and float(). Skipped (with a
    // message) when python3 is not installed.
    let dir = TempDir::new("csv-py");
    let mut rec = CsvRecorder::new(dir.path());
    fill(&mut rec);
    rec.finish().unwrap();
    let script = r#"
import csv, sys, struct
rows = list(csv.reader(open(sys.argv[1], newline="")))
vals = [[float(x) for x in r] for r in rows[1:]]
print(",".join(rows[0]))
print(len(vals))
print(" ".join(struct.pack(">d", v).hex() for r in vals for v in r))
"#;
    let path = dir.path().join("trajectory.csv");
    let out = match std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(&path)
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("python3 not available ({e}); independent CSV reader check skipped");
            return;
        }
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let mut lines = stdout.lines();
    assert_eq!(lines.next().unwrap(), "t,x_1_1,x_1_2,zeta_1_1");
    let want: Vec<_> = rows().into_iter().filter(|r| r.0 == 1).collect();
    assert_eq!(lines.next().unwrap().parse::<usize>().unwrap(), want.len());
    let bits: Vec<u64> = lines
        .next()
        .unwrap()
        .split(' ')
        .map(|h| u64::from_str_radix(h, 16).unwrap())
        .collect();
    let want_vals: Vec<f64> = want
        .iter()
        .flat_map(|(_, t, v)| std::iter::once(*t).chain(v.iter().copied()))
        .collect();
    assert_eq!(bits.len(), want_vals.len());
    for (b, w) in bits.iter().zip(&want_vals) {
        assert!(
            same_bits(f64::from_bits(*b), *w),
            "{:e} vs {w:e}",
            f64::from_bits(*b)
        );
    }
}

#[test]
fn missing_output_directory_is_a_typed_error() {
    let dir = TempDir::new("missing");
    let gone = dir.path().join("does/not/exist");
    let mut csv = CsvRecorder::new(&gone);
    let err = csv.start(&specs()).unwrap_err();
    assert!(
        matches!(err, RecordError::Io { ref path, .. } if path == &gone),
        "{err}"
    );
    let mut mcap = McapRecorder::new(&gone);
    let err = mcap.start(&specs()).unwrap_err();
    assert!(matches!(err, RecordError::Io { .. }), "{err}");
    assert!(err.to_string().contains("does/not/exist"));
    assert!(matches!(
        atomic_write(gone.join("a.txt"), b"x"),
        Err(RecordError::Io { .. })
    ));
    let fig = LineChart::new("t", "x", "y");
    assert!(matches!(
        figure::line_chart(&gone.join("fig"), &fig),
        Err(RecordError::Io { .. })
    ));
}

/// Column lookup by name (indexed on first use) returns the declared
/// column, "t" the times, an unknown name nothing; looking up does not
/// change equality (the index is not data).
#[test]
fn column_lookup_by_name() {
    let names: Vec<String> = (0..5000).map(|k| format!("c_{k}")).collect();
    let mut m = MemoryRecorder::new();
    m.start(&[ChannelSpec::new("m", names.clone())]).unwrap();
    let row: Vec<f64> = (0..5000).map(f64::from).collect();
    m.record(0, 0.5, &row).unwrap();
    m.finish().unwrap();
    let fresh = m.clone();
    let ch = m.channel("m").unwrap();
    for k in [0, 1, 2500, 4999] {
        assert_eq!(ch.column(&names[k]), Some(&[k as f64][..]));
    }
    assert_eq!(ch.column("t"), Some(&[0.5][..]));
    assert_eq!(ch.column("c_5000"), None);
    assert_eq!(ch, fresh.channel("m").unwrap());
}

#[test]
fn invalid_use_is_a_typed_error() {
    let mut m = MemoryRecorder::new();
    assert!(matches!(m.record(0, 0.0, &[]), Err(RecordError::State(_))));
    for bad in [
        vec![ChannelSpec::new("", ["a"])],
        vec![ChannelSpec::new("a/b", ["a"])],
        vec![ChannelSpec::new("..", ["a"])],
        vec![ChannelSpec::new("m", ["t"])],
        vec![ChannelSpec::new("m", ["a", "a"])],
        vec![ChannelSpec::new("m", ["a,b"])],
        vec![ChannelSpec::new("m", [" a"])],
        vec![ChannelSpec::new("m", ["a"]), ChannelSpec::new("m", ["b"])],
    ] {
        let err = MemoryRecorder::new().start(&bad).unwrap_err();
        assert!(
            matches!(err, RecordError::InvalidSpec { .. }),
            "{bad:?}: {err}"
        );
    }
    let dir = TempDir::new("invalid");
    let mut csv = CsvRecorder::new(dir.path());
    csv.start(&specs()).unwrap();
    assert!(matches!(
        csv.record(2, 0.0, &[1.0]),
        Err(RecordError::UnknownChannel {
            channel: 2,
            count: 2
        })
    ));
    assert!(matches!(
        csv.record(0, 0.0, &[1.0]),
        Err(RecordError::ColumnCount {
            expected: 2,
            got: 1,
            ..
        })
    ));
    assert!(matches!(
        csv.record(0, f64::NAN, &[1.0, 2.0]),
        Err(RecordError::InvalidTime { .. })
    ));
    assert!(matches!(csv.start(&specs()), Err(RecordError::State(_))));
    let mut mcap = McapRecorder::new(dir.path());
    mcap.start(&specs()).unwrap();
    assert!(matches!(
        mcap.record(0, -1.0, &[1.0, 2.0]),
        Err(RecordError::InvalidTime { .. })
    ));
    assert!(matches!(
        mcap.record(0, 1e12, &[1.0, 2.0]),
        Err(RecordError::InvalidTime { .. })
    ));
    assert!(matches!(
        mcap.record(1, 0.0, &[1.0]),
        Err(RecordError::ColumnCount { .. })
    ));
}

/// Reads an MCAP file back with the `mcap` crate and checks it against
/// [`rows`].
fn check_mcap(path: &Path) {
    let bytes = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&bytes)
        .unwrap()
        .expect("summary section");
    assert_eq!(summary.channels.len(), 2);
    assert_eq!(summary.schemas.len(), 2);
    let stats = summary.stats.as_ref().expect("statistics");
    let want = rows();
    assert_eq!(stats.message_count, want.len() as u64);
    for ch in summary.channels.values() {
        let schema = ch.schema.as_ref().expect("schema");
        assert_eq!(schema.encoding, "jsonschema");
        assert_eq!(ch.message_encoding, "json");
        let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
        assert_eq!(s["$schema"], "https://json-schema.org/draft/2020-12/schema");
        assert_eq!(s["type"], "object");
        assert_eq!(s["properties"]["t"]["type"], "number");
    }
    let mut per_topic: [Vec<mcap::Message>; 2] = [Vec::new(), Vec::new()];
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let k = match m.channel.topic.as_str() {
            "/metrics" => 0,
            "/trajectory" => 1,
            other => panic!("unexpected topic {other}"),
        };
        per_topic[k].push(m);
    }
    let specs = specs();
    for (c, msgs) in per_topic.iter().enumerate() {
        let want: Vec<_> = want.iter().filter(|r| r.0 == c).collect();
        assert_eq!(msgs.len(), want.len());
        for (seq, (m, (_, t, v))) in msgs.iter().zip(&want).enumerate() {
            assert_eq!(m.sequence as usize, seq);
            assert_eq!(m.log_time, (t * 1e9).round() as u64);
            let j: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
            let obj = j.as_object().unwrap();
            let keys: Vec<&str> = obj.keys().map(String::as_str).collect();
            let mut want_keys = vec!["t"];
            want_keys.extend(specs[c].columns.iter().map(String::as_str));
            let mut sorted_want = want_keys.clone();
            sorted_want.sort_unstable();
            let mut sorted = keys.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, sorted_want);
            // serde_json's default float parser is not correctly rounded
            // for extreme exponents, so the bit-exact check parses the raw
            // number text with Rust's (correctly rounded) parser; the keys
            // are in declaration order.
            let raw = raw_fields(std::str::from_utf8(&m.data).unwrap());
            let raw_keys: Vec<&str> = raw.iter().map(|(k, _)| k.as_str()).collect();
            assert_eq!(raw_keys, want_keys);
            assert!(same_bits(raw[0].1.parse().unwrap(), *t));
            assert!((obj["t"].as_f64().unwrap() - t).abs() <= 1e-15 * t.abs());
            for ((name, x), (_, text)) in specs[c].columns.iter().zip(v.iter()).zip(&raw[1..]) {
                if x.is_finite() {
                    let got: f64 = text.parse().unwrap();
                    assert!(same_bits(got, *x), "{name}: {got:e} vs {x:e}");
                    assert!(obj[name].is_number());
                } else {
                    assert!(obj[name].is_null(), "{name} should be null");
                    assert_eq!(text, "null");
                }
            }
        }
    }
}

/// `(key, raw value text)` of a flat JSON object whose keys contain no
/// `,`, `"` or `:` (guaranteed by the channel naming rules).
fn raw_fields(json: &str) -> Vec<(String, String)> {
    let inner = json.strip_prefix('{').unwrap().strip_suffix('}').unwrap();
    inner
        .split(',')
        .map(|kv| {
            let (k, v) = kv.split_once(':').unwrap();
            (k.trim_matches('"').to_string(), v.to_string())
        })
        .collect()
}

#[test]
fn mcap_round_trip() {
    let dir = TempDir::new("mcap");
    let mut rec = McapRecorder::new(dir.path());
    fill(&mut rec);
    assert!(!dir.path().join("run.mcap").exists());
    rec.finish().unwrap();
    check_mcap(&dir.path().join("run.mcap"));
    assert!(!has_tmp(dir.path(), "run.mcap"));
}

#[test]
fn mcap_dropped_without_finish_is_complete() {
    let dir = TempDir::new("mcap-drop");
    {
        let mut rec = McapRecorder::new(dir.path());
        fill(&mut rec);
    }
    check_mcap(&dir.path().join("run.mcap"));
}

#[test]
fn multi_recorder_fans_out() {
    let dir = TempDir::new("multi");
    let mut multi = MultiRecorder::new()
        .with(Box::new(CsvRecorder::new(dir.path())))
        .with(Box::new(McapRecorder::new(dir.path())));
    assert_eq!(multi.len(), 2);
    fill(&mut multi);
    // An error in the row is reported (by every recorder; the first returned).
    assert!(matches!(
        multi.record(0, 0.0, &[1.0]),
        Err(RecordError::ColumnCount { .. })
    ));
    multi.finish().unwrap();
    check_csv_dir(dir.path());
    check_mcap(&dir.path().join("run.mcap"));
}

#[test]
fn memory_recorder_keeps_columns() {
    let mut m = MemoryRecorder::new();
    fill(&mut m);
    m.finish().unwrap();
    assert!(m.is_finished());
    let metrics = m.channel("metrics").unwrap();
    let want: Vec<_> = rows().into_iter().filter(|r| r.0 == 0).collect();
    assert_eq!(metrics.len(), want.len());
    let dist = metrics.column("dist_1").unwrap();
    for (k, (_, t, v)) in want.iter().enumerate() {
        assert!(same_bits(metrics.column("t").unwrap()[k], *t));
        assert!(same_bits(dist[k], v[1]));
        let (rt, rv) = metrics.row(k).unwrap();
        assert!(same_bits(rt, *t) && same_bits(rv[0], v[0]));
    }
    assert!(metrics.column("nope").is_none());
    assert!(m.channel("nope").is_none());
}

#[test]
fn atomic_writes() {
    let dir = TempDir::new("atomic");
    let p = dir.path().join("summary.json");
    let v = serde_json::json!({"protocol": "proposed", "max_dist": [0.5, 1e-9]});
    write_json_atomic(&p, &v).unwrap();
    let back: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    assert_eq!(back, v);
    assert!(!has_tmp(dir.path(), "summary.json"));

    // An uncommitted AtomicFile leaves the previous file untouched and no
    // temporary file behind.
    {
        use std::io::Write;
        let mut f = AtomicFile::create(&p).unwrap();
        f.write_all(b"garbage").unwrap();
    }
    let again: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&p).unwrap()).unwrap();
    assert_eq!(again, v);
    assert!(!has_tmp(dir.path(), "summary.json"));

    atomic_write(&p, b"replaced").unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), b"replaced");

    // Several trickle-sync chunks (1 MiB each) through an AtomicFile: the
    // content arrives whole and in order, and only after the commit.
    {
        use std::io::Write;
        let big = dir.path().join("big.bin");
        let mut f = AtomicFile::create(&big).unwrap();
        let chunk: Vec<u8> = (0..=255u8).cycle().take(100_003).collect();
        for _ in 0..35 {
            f.write_all(&chunk).unwrap();
        }
        assert!(!big.exists());
        f.commit().unwrap();
        let back = std::fs::read(&big).unwrap();
        assert_eq!(back.len(), 35 * chunk.len());
        assert!(back.chunks(chunk.len()).all(|c| c == chunk.as_slice()));
        assert!(back.len() as u64 > 3 * crate::record::TrickleSyncFile::CHUNK);
    }

    // A commit that cannot rename (the final name is a non-empty directory)
    // reports the error and leaves no temporary file behind.
    {
        use std::io::Write;
        let blocked = dir.path().join("blocked.csv");
        std::fs::create_dir_all(blocked.join("inside")).unwrap();
        let mut f = AtomicFile::create(&blocked).unwrap();
        f.write_all(b"t,x\n0,1\n").unwrap();
        let err = f.commit().unwrap_err();
        assert!(err.to_string().contains("blocked.csv"), "{err}");
        assert!(!has_tmp(dir.path(), "blocked.csv"));
        assert!(blocked.join("inside").is_dir());
    }
}

#[test]
fn hull_contains_every_point_and_is_convex() {
    let r = random_values(4000, 3);
    for case in 0..40 {
        let n = 1 + case * 3;
        let pts: Vec<[f64; 2]> = (0..n)
            .map(|k| {
                // Map bit patterns to [-5, 5] with some points on a grid
                // (duplicates and collinear triples).
                let a = (r[2 * k + 80 * case].to_bits() % 1000) as f64 / 100.0 - 5.0;
                let b = (r[2 * k + 1 + 80 * case].to_bits() % 1000) as f64 / 100.0 - 5.0;
                if k % 3 == 0 {
                    [a.round(), b.round()]
                } else {
                    [a, b]
                }
            })
            .collect();
        let h = convex_hull(&pts);
        for v in &h {
            assert!(pts.contains(v), "hull vertex not an input point");
        }
        if h.len() >= 3 {
            let m = h.len();
            let mut area2 = 0.0;
            for i in 0..m {
                let (a, b, c) = (h[i], h[(i + 1) % m], h[(i + 2) % m]);
                let cross = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
                assert!(cross > 0.0, "not strictly convex at corner {i}");
                area2 += a[0] * b[1] - b[0] * a[1];
            }
            assert!(area2 > 0.0, "not counter-clockwise");
            for p in &pts {
                for i in 0..m {
                    let (a, b) = (h[i], h[(i + 1) % m]);
                    let cross = (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]);
                    assert!(cross >= -1e-12, "point {p:?} outside edge {i}");
                }
            }
        }
    }
    // Degenerate inputs.
    assert!(convex_hull(&[]).is_empty());
    assert_eq!(convex_hull(&[[1.0, 2.0], [1.0, 2.0]]), vec![[1.0, 2.0]]);
    assert_eq!(
        convex_hull(&[[0.0, 0.0], [2.0, 2.0], [1.0, 1.0], [f64::NAN, 0.0]]),
        vec![[0.0, 0.0], [2.0, 2.0]]
    );
    assert_eq!(
        convex_hull(&[
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.5, 0.5],
            [0.5, 0.0]
        ]),
        vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]
    );
}

/// Checks the PNG signature and returns the IHDR width and height.
fn png_size(path: &Path) -> (u32, u32) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
    assert_eq!(&b[12..16], b"IHDR");
    let w = u32::from_be_bytes(b[16..20].try_into().unwrap());
    let h = u32::from_be_bytes(b[20..24].try_into().unwrap());
    assert!(b.ends_with(b"IEND\xaeB`\x82"), "PNG ends with IEND");
    (w, h)
}

fn check_svg(path: &Path, must_contain: &[&str]) -> String {
    let s = std::fs::read_to_string(path).unwrap();
    assert!(s.contains("<svg") && s.trim_end().ends_with("</svg>"));
    assert!(
        !s.contains("<text"),
        "text left as <text> (needs a system font)"
    );
    assert!(s.contains("<path aria-label="));
    for m in must_contain {
        assert!(
            s.contains(&format!("aria-label=\"{m}\"")),
            "label {m:?} missing"
        );
    }
    s
}

/// Output directory for figures: `PABOC_FIGURE_DIR` if set (to look at
/// them), a temporary directory otherwise.
fn figure_dir(tag: &str) -> (Option<TempDir>, PathBuf) {
    match std::env::var_os("PABOC_FIGURE_DIR") {
        Some(d) => {
            std::fs::create_dir_all(&d).unwrap();
            (None, PathBuf::from(d))
        }
        None => {
            let t = TempDir::new(tag);
            let p = t.path().to_path_buf();
            (Some(t), p)
        }
    }
}

#[test]
fn line_charts_are_written() {
    let (_keep, dir) = figure_dir("fig-line");
    let t: Vec<f64> = (0..=2000).map(|k| k as f64 * 0.01).collect();
    let a: Vec<f64> = t
        .iter()
        .map(|t| (-0.5 * t).exp() * (3.0 * t).cos())
        .collect();
    let b: Vec<f64> = t
        .iter()
        .map(|&t| {
            if t < 8.0 {
                0.2 * (-t).exp()
            } else {
                0.05 * (0.8 * (t - 8.0)).exp()
            }
        })
        .collect();
    let mut c = a.clone();
    c[100] = f64::NAN;
    c[200] = f64::INFINITY;
    c[300] = f64::NEG_INFINITY;
    let chart = LineChart::new("Containment errors", "t [s]", "e_y")
        .series("follower 1", &t, &a)
        .series("follower 2 (diverges)", &t, &b)
        .series("with NaN/inf", &t, &c)
        .series("empty", &[], &[])
        .marker(8.0, "attack onset");
    let files = figure::line_chart(&dir.join("line_linear"), &chart).unwrap();
    assert_eq!(png_size(&files.png), (1200, 800));
    check_svg(
        &files.svg,
        &["Containment errors", "attack onset", "follower 1", "t [s]"],
    );

    let pos: Vec<f64> = b.iter().map(|v| v.abs()).collect();
    let log = LineChart::new("Distance to the hull", "t [s]", "dist")
        .series("follower 2", &t, &pos)
        .series("zeros and negatives", &t, &a)
        .y_scale(YScale::Log)
        .marker(8.0, "attack onset");
    let files = figure::line_chart(&dir.join("line_log"), &log).unwrap();
    assert_eq!(png_size(&files.png), (1200, 800));
    check_svg(&files.svg, &["Distance to the hull"]);

    let sym = LineChart::new("symlog", "t", "y")
        .series("a", &t, &a)
        .series("b", &t, &b)
        .y_scale(YScale::Symlog { linthresh: 0.1 });
    png_size(
        &figure::line_chart(&dir.join("line_symlog"), &sym)
            .unwrap()
            .png,
    );

    let clamped = LineChart::new("clamped", "t", "y")
        .series("a", &t, &a)
        .series("b", &t, &b)
        .y_clamp(-1.0, 1.0);
    png_size(
        &figure::line_chart(&dir.join("line_clamp"), &clamped)
            .unwrap()
            .png,
    );

    // Nothing drawable at all: empty axes.
    let nan = [f64::NAN; 3];
    let empty = LineChart::new("", "", "")
        .series("", &nan, &nan)
        .marker(f64::NAN, "")
        .y_scale(YScale::Log);
    let files = figure::line_chart(&dir.join("line_empty"), &empty).unwrap();
    png_size(&files.png);
    let single = LineChart::new("one point", "x", "y").series("p", &[1.0], &[2.0]);
    png_size(
        &figure::line_chart(&dir.join("line_single"), &single)
            .unwrap()
            .png,
    );
}

fn paper_like_snapshot(title: &str, spread: f64) -> Snapshot {
    let mut s = Snapshot::new(title, "y₁", "y₂")
        .leader("7", [1.0, 0.5])
        .leader("8", [0.6, 1.2])
        .leader("9", [-0.8, 0.6]);
    let f = [
        [0.3, 0.2],
        [-0.4, 0.5],
        [0.1, -0.6],
        [-0.2, -0.1],
        [0.5, 0.8],
        [-0.7, -0.3],
    ];
    for (k, p) in f.iter().enumerate() {
        s = s.follower(format!("{}", k + 1), [p[0] * spread, p[1] * spread]);
    }
    s
}

#[test]
fn snapshots_are_written() {
    let (_keep, dir) = figure_dir("fig-snap");
    let s = paper_like_snapshot("t = 7 s", 1.0);
    assert_eq!(s.hull().len(), 6);
    let files = figure::snapshot_chart(&dir.join("snapshot"), &s).unwrap();
    assert_eq!(png_size(&files.png), (900, 900));
    check_svg(&files.svg, &["t = 7 s", "7", "−7", "1", "6", "y₁"]);

    let mut off = paper_like_snapshot("limited view", 4.0);
    off.limit = Some(2.0);
    off.followers
        .push(crate::record::figure::LabelledPoint::new(
            "nan",
            [f64::NAN, 1.0],
        ));
    let files = figure::snapshot_chart(&dir.join("snapshot_limit"), &off).unwrap();
    check_svg(&files.svg, &["5 (off scale)"]);

    let panels = [
        paper_like_snapshot("t = 0 s", 3.0),
        paper_like_snapshot("t = 7 s", 1.0),
        paper_like_snapshot("t = 13 s", 60.0),
    ];
    let files = figure::snapshot_panel(&dir.join("snapshot_panel"), "Snapshots", &panels).unwrap();
    assert_eq!(png_size(&files.png), (1800, 700));
    check_svg(&files.svg, &["Snapshots", "t = 13 s"]);

    // Degenerate: no points, one leader at the origin.
    let empty = Snapshot::new("", "", "");
    png_size(
        &figure::snapshot_chart(&dir.join("snapshot_empty"), &empty)
            .unwrap()
            .png,
    );
    let origin = Snapshot::new("origin", "a", "b").leader("7", [0.0, 0.0]);
    png_size(
        &figure::snapshot_chart(&dir.join("snapshot_origin"), &origin)
            .unwrap()
            .png,
    );
    png_size(
        &figure::snapshot_panel(&dir.join("panel_empty"), "", &[])
            .unwrap()
            .png,
    );
}

#[test]
fn svg_text_is_laid_out_like_a_renderer() {
    let font = ab_glyph::FontRef::try_from_slice(figure::FONT_TTF).unwrap();
    let svg = "<svg>\n<text x=\"100\" y=\"50\" dy=\"0.76em\" text-anchor=\"middle\" \
               font-family=\"sans-serif\" font-size=\"20\" opacity=\"1\" fill=\"#000000\">\n\
               A&amp;B\n</text>\n</svg>\n";
    let out = crate::record::figure::text_to_paths_for_tests(svg, &font);
    assert!(!out.contains("<text"));
    assert!(out.contains("aria-label=\"A&amp;B\""));
    // Horizontal extent of the path: centred on x = 100.
    let d = out
        .split(" d=\"")
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    let nums: Vec<f64> = d
        .split(|c: char| c.is_ascii_alphabetic() || c == ' ')
        .filter(|s| !s.is_empty())
        .map(|s| s.parse().unwrap())
        .collect();
    let xs: Vec<f64> = nums.iter().step_by(2).copied().collect();
    let ys: Vec<f64> = nums.iter().skip(1).step_by(2).copied().collect();
    let (xmin, xmax) = xs
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let (ymin, ymax) = ys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &y| {
            (a.min(y), b.max(y))
        });
    assert!(
        (0.5 * (xmin + xmax) - 100.0).abs() < 2.0,
        "centred: {xmin}..{xmax}"
    );
    assert!(
        xmax - xmin > 20.0 && xmax - xmin < 60.0,
        "width {}",
        xmax - xmin
    );
    // Capitals sit on the baseline y + 0.76·20 and are ~0.73 em tall.
    assert!((ymax - (50.0 + 15.2)).abs() < 0.5, "baseline {ymax}");
    assert!(
        (ymax - ymin - 0.73 * 20.0).abs() < 1.5,
        "cap height {}",
        ymax - ymin
    );
}

#[test]
fn progress_line() {
    use std::time::Duration;
    let mut p = Progress::with_writer(Vec::new(), true, "proposed", 20.0)
        .delay(Duration::ZERO)
        .interval(Duration::from_secs(3600));
    p.update(10.0);
    p.update(15.0); // rate-limited: not drawn
    let s = String::from_utf8(p.get_ref().clone()).unwrap();
    assert!(s.starts_with("\rproposed ["), "{s:?}");
    assert!(
        s.contains(" 50.0%") && s.contains("t = 10.00 / 20 s"),
        "{s:?}"
    );
    assert!(!s.contains("75.0%"));
    assert_eq!(s.matches('\r').count(), 1);
    p.finish();
    let s = String::from_utf8(p.get_ref().clone()).unwrap();
    assert!(
        s.ends_with('\r') && s.matches('\r').count() == 3,
        "erased: {s:?}"
    );

    let mut quiet = Progress::with_writer(Vec::new(), false, "x", 1.0).delay(Duration::ZERO);
    quiet.update(0.5);
    quiet.finish();
    assert!(quiet.get_ref().is_empty());

    // Short runs draw nothing.
    let mut short = Progress::with_writer(Vec::new(), true, "x", 1.0);
    short.update(0.5);
    short.finish();
    assert!(short.get_ref().is_empty());

    // For a log: whole lines, throttled, nothing erased.
    let mut log = Progress::with_writer(Vec::new(), true, "sweep", 4.0)
        .lines()
        .delay(Duration::ZERO);
    log.header("sweep: 4 seeds");
    log.update(1.0);
    log.update(2.0); // within 2 s of the previous line: not drawn
    log.finish();
    let s = String::from_utf8(log.get_ref().clone()).unwrap();
    assert!(!s.contains('\r'), "{s:?}");
    assert_eq!(s.lines().count(), 2, "{s:?}");
    assert!(s.starts_with("sweep: 4 seeds\nsweep ["), "{s:?}");
    assert!(s.contains(" 25.0%"), "{s:?}");
}

#[test]
fn combined_recorder_writes_the_same_files_as_the_pair() {
    for background in [false, true] {
        combined_same_files_as_pair(background);
    }
}

/// Rows wide enough that a batch is handed over by its size (1 MiB of values
/// or of JSON) long before 64 rows: the background recorder still writes the
/// pair's bytes, every row in order.
#[test]
fn combined_recorder_with_wide_rows_writes_the_same_files_as_the_pair() {
    let cols: Vec<String> = (0..40_000).map(|i| format!("x_{i}")).collect();
    let spec = || vec![ChannelSpec::new("trajectory", cols.iter().cloned())];
    let rows: Vec<Vec<f64>> = (0..9)
        .map(|k| random_values(cols.len(), 10 + k as u64))
        .collect();
    let a = TempDir::new("wide-comb");
    let b = TempDir::new("wide-pair");
    let mut comb = CsvMcapRecorder::new(a.path()).background(true);
    comb.start(&spec()).unwrap();
    let mut pair = MultiRecorder::new()
        .with(Box::new(CsvRecorder::new(b.path())))
        .with(Box::new(McapRecorder::new(b.path())));
    pair.start(&spec()).unwrap();
    for (k, v) in rows.iter().enumerate() {
        let t = k as f64 * 0.5;
        comb.record(0, t, v).unwrap();
        pair.record(0, t, v).unwrap();
    }
    comb.finish().unwrap();
    pair.finish().unwrap();
    for f in ["trajectory.csv", "run.mcap"] {
        let x = std::fs::read(a.path().join(f)).unwrap();
        let y = std::fs::read(b.path().join(f)).unwrap();
        assert!(x == y, "{f} differs");
    }
    let csv = std::fs::read_to_string(a.path().join("trajectory.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + rows.len());
}

fn combined_same_files_as_pair(background: bool) {
    let a = TempDir::new("comb");
    let b = TempDir::new("pair");
    let mut comb = CsvMcapRecorder::new(a.path()).background(background);
    assert_eq!(comb.is_background(), background);
    fill(&mut comb);
    assert!(!a.path().join("run.mcap").exists());
    assert!(!a.path().join("metrics.csv").exists());
    assert!(has_tmp(a.path(), "metrics.csv"));
    comb.finish().unwrap();
    let mut pair = MultiRecorder::new()
        .with(Box::new(CsvRecorder::new(b.path())))
        .with(Box::new(McapRecorder::new(b.path())));
    fill(&mut pair);
    pair.finish().unwrap();
    for f in ["metrics.csv", "trajectory.csv", "run.mcap"] {
        let x = std::fs::read(a.path().join(f)).unwrap();
        let y = std::fs::read(b.path().join(f)).unwrap();
        assert!(x == y, "{f} differs");
    }
    check_csv_dir(a.path());
    check_mcap(&a.path().join("run.mcap"));
    assert!(matches!(comb.finish(), Err(RecordError::State(_))));
    assert!(matches!(
        comb.record(0, 1.0, &[1.0, 2.0]),
        Err(RecordError::State(_))
    ));
}

#[test]
fn combined_recorder_dropped_without_finish_is_complete() {
    for background in [false, true] {
        let dir = TempDir::new("comb-drop");
        {
            let mut rec = CsvMcapRecorder::new(dir.path()).background(background);
            fill(&mut rec);
        }
        // The drop has joined the thread: the files are complete now.
        check_csv_dir(dir.path());
        check_mcap(&dir.path().join("run.mcap"));
    }
}

#[test]
fn combined_recorder_rejects_a_row_for_both_outputs() {
    for background in [false, true] {
        combined_rejects(background);
    }
}

fn combined_rejects(background: bool) {
    let dir = TempDir::new("comb-reject");
    let missing = CsvMcapRecorder::new(dir.path().join("missing"))
        .background(background)
        .start(&specs())
        .unwrap_err();
    assert!(matches!(missing, RecordError::Io { .. }), "{missing}");
    let mut rec = CsvMcapRecorder::new(dir.path()).background(background);
    assert!(matches!(rec.finish(), Err(RecordError::State(_))));
    assert!(matches!(
        rec.record(0, 0.0, &[1.0, 2.0]),
        Err(RecordError::State(_))
    ));
    rec.start(&specs()).unwrap();
    assert!(matches!(rec.start(&specs()), Err(RecordError::State(_))));
    // Accepted by the CSV part, rejected by the MCAP part: written to neither.
    for t in [-1.0, 1e12] {
        assert!(matches!(
            rec.record(0, t, &[1.0, 2.0]),
            Err(RecordError::InvalidTime { .. })
        ));
    }
    assert!(matches!(
        rec.record(0, f64::NAN, &[1.0, 2.0]),
        Err(RecordError::InvalidTime { .. })
    ));
    assert!(matches!(
        rec.record(1, 0.0, &[1.0]),
        Err(RecordError::ColumnCount { .. })
    ));
    assert!(matches!(
        rec.record(2, 0.0, &[1.0]),
        Err(RecordError::UnknownChannel { .. })
    ));
    rec.record(0, 0.25, &[1.0, -0.0]).unwrap();
    rec.finish().unwrap();
    assert!(matches!(rec.finish(), Err(RecordError::State(_))));
    assert!(matches!(
        rec.record(0, 0.5, &[1.0, 2.0]),
        Err(RecordError::State(_))
    ));
    let text = std::fs::read_to_string(dir.path().join("metrics.csv")).unwrap();
    assert_eq!(text, "t,esy_norm_1,dist_1\n0.25,1,-0\n");
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let msgs: Vec<_> = mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .collect();
    assert_eq!(msgs.len(), 1);
    assert_eq!(
        std::str::from_utf8(&msgs[0].data).unwrap(),
        r#"{"t":0.25,"esy_norm_1":1,"dist_1":-0}"#
    );
    assert_eq!(msgs[0].log_time, 250_000_000);
}

/// Rows `(channel, t, values)`.
type Rows = Vec<(usize, f64, Vec<f64>)>;

/// The rows of [`mixed_values_round_trip_bit_exactly`]: a 2-column
/// `metrics` channel with NaN sprinkled in and a 150-column `trajectory`.
fn mixed_rows(n_rows: usize) -> (Vec<ChannelSpec>, Rows) {
    let cols: Vec<String> = (1..=150).map(|k| format!("x_{k}")).collect();
    let specs = vec![
        ChannelSpec::new("metrics", ["a", "b"]),
        ChannelSpec::new("trajectory", cols),
    ];
    let vals = mixed_values(152 * n_rows, 5);
    let mut rows = Vec::new();
    for r in 0..n_rows {
        let t = r as f64 * 0.01;
        let v = &vals[152 * r..152 * (r + 1)];
        let b = if r % 7 == 3 { f64::NAN } else { v[1] };
        rows.push((0, t, vec![v[0], b]));
        rows.push((1, t, v[2..].to_vec()));
    }
    (specs, rows)
}

#[test]
fn mixed_values_round_trip_bit_exactly() {
    // Every class of f64 through the combined recorder, read back with
    // Rust's parser (CSV and the raw JSON number text), serde_json, and —
    // when python3 is installed — Python's csv module, json module and the
    // `mcap` package (float() and json.loads are correctly rounded).
    for background in [false, true] {
        mixed_round_trip(background);
    }
}

fn mixed_round_trip(background: bool) {
    let dir = TempDir::new("mixed");
    let (specs, rows) = mixed_rows(200);
    // What makes a run directory self-describing (the independent reader at
    // the end checks it): a metadata record and the scenario attachment in
    // the MCAP file, the same meta block and scenario text beside it.
    let scenario_text = "# recorder-only test: no scenario\n";
    let meta =
        crate::record::meta::RunMeta::new("recorder-test", scenario_text, "none", 1e-6, 1e-9);
    let extras = crate::record::mcap_file::McapExtras {
        kind: None,
        metadata: Some(meta.to_string_map()),
        scenario: Some(scenario_text.into()),
    };
    std::fs::write(dir.path().join("scenario.toml"), scenario_text).unwrap();
    let mut rec = CsvMcapRecorder::new(dir.path())
        .background(background)
        .mcap_extras(extras);
    rec.start(&specs).unwrap();
    for (c, t, v) in &rows {
        rec.record(*c, *t, v).unwrap();
    }
    rec.finish().unwrap();
    let last_t = rows.last().unwrap().1;
    write_json_atomic(
        dir.path().join("summary.json"),
        &serde_json::json!({"t_reached": last_t, "status": {"kind": "completed"}, "meta": meta,
            // Without a model kind only the time column has a unit.
            "units": {"columns": {"metrics": {"t": "s"}, "trajectory": {"t": "s"}}}}),
    )
    .unwrap();

    // Rust readers.
    let mut want: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for (c, t, v) in &rows {
        want[*c].push(*t);
        want[*c].extend(v);
    }
    for (c, spec) in specs.iter().enumerate() {
        let (header, got) = read_csv(&dir.path().join(format!("{}.csv", spec.name)));
        assert_eq!(header.len(), spec.columns.len() + 1);
        let got: Vec<f64> = got.into_iter().flatten().collect();
        assert_eq!(got.len(), want[c].len());
        for (g, w) in got.iter().zip(&want[c]) {
            assert!(same_bits(*g, *w), "csv {g:e} vs {w:e}");
        }
    }
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let mut json_vals: [Vec<f64>; 2] = [Vec::new(), Vec::new()];
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        let c = usize::from(m.channel.topic == "/trajectory");
        let text = std::str::from_utf8(&m.data).unwrap();
        let obj: serde_json::Value = serde_json::from_str(text).unwrap();
        assert_eq!(obj.as_object().unwrap().len(), specs[c].columns.len() + 1);
        for (_, raw) in raw_fields(text) {
            json_vals[c].push(if raw == "null" {
                f64::NAN
            } else {
                raw.parse().unwrap()
            });
        }
    }
    for c in 0..2 {
        assert_eq!(json_vals[c].len(), want[c].len());
        for (g, w) in json_vals[c].iter().zip(&want[c]) {
            assert!(same_bits(*g, *w), "json {g:e} vs {w:e}");
        }
    }

    // Python readers.
    let script = r#"
import csv, json, os, struct, sys
d = sys.argv[1]
hexs = lambda vs: " ".join("nan" if v is None or v != v else struct.pack(">d", v).hex() for v in vs)
for name in ("metrics", "trajectory"):
    rows = list(csv.reader(open(os.path.join(d, name + ".csv"), newline="")))
    print(hexs(float(x) for r in rows[1:] for x in r))
try:
    from mcap.reader import make_reader
except ImportError:
    print("no-mcap"); sys.exit(0)
per = {"/metrics": [], "/trajectory": []}
with open(os.path.join(d, "run.mcap"), "rb") as f:
    for _, ch, msg in make_reader(f).iter_messages():
        per[ch.topic].extend(json.loads(msg.data).values())
print(hexs(per["/metrics"]))
print(hexs(per["/trajectory"]))
"#;
    let out = match std::process::Command::new("python3")
        .arg("-c")
        .arg(script)
        .arg(dir.path())
        .output()
    {
        Ok(o) => o,
        Err(e) => {
            eprintln!("python3 not available ({e}); Python reader check skipped");
            return;
        }
    };
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = stdout.lines().collect();
    // `signed_zero`: Python's json reads the JSON number `-0` as the
    // integer 0, so the sign of zero is only checked for the CSV readers.
    let check_line = |line: &str, want: &[f64], what: &str, signed_zero: bool| {
        let got: Vec<&str> = line.split(' ').collect();
        assert_eq!(got.len(), want.len(), "{what}");
        for (g, w) in got.iter().zip(want) {
            if *g == "nan" {
                assert!(w.is_nan(), "{what}: NaN vs {w:e}");
            } else {
                let g = f64::from_bits(u64::from_str_radix(g, 16).unwrap());
                let same = same_bits(g, *w) || (!signed_zero && g == 0.0 && *w == 0.0);
                assert!(same, "{what}: {g:e} vs {w:e}");
            }
        }
    };
    check_line(lines[0], &want[0], "python csv metrics", true);
    check_line(lines[1], &want[1], "python csv trajectory", true);
    if lines[2] == "no-mcap" {
        eprintln!("python package mcap not installed; Python MCAP check skipped");
        return;
    }
    check_line(lines[2], &want[0], "python mcap metrics", false);
    check_line(lines[3], &want[1], "python mcap trajectory", false);

    // The project's independent reader (tests/python/read_outputs.py).
    let reader = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/python/read_outputs.py");
    let r = std::process::Command::new("python3")
        .arg(&reader)
        .arg(dir.path())
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&r.stdout);
    assert_eq!(r.status.code(), Some(0), "{text}");
    assert!(text.contains("read_outputs: OK"), "{text}");
}

#[test]
fn combined_recorder_reports_write_errors() {
    // `metrics.csv.tmp` is a symbolic link to /dev/full: every flush of the
    // CSV buffer fails with ENOSPC. The error must reach the caller (from a
    // later `record` or from `finish` in the background mode) and name the
    // file; the MCAP file is still completed.
    if !Path::new("/dev/full").exists() {
        eprintln!("/dev/full not available; write error check skipped");
        return;
    }
    for background in [false, true] {
        let dir = TempDir::new("comb-full");
        std::os::unix::fs::symlink("/dev/full", dir.path().join("trajectory.csv.tmp")).unwrap();
        let mut rec = CsvMcapRecorder::new(dir.path()).background(background);
        let (specs, rows) = mixed_rows(400);
        crate::record::atomic::FIXED_TMP_NAME.with(|f| f.set(true));
        rec.start(&specs).unwrap();
        crate::record::atomic::FIXED_TMP_NAME.with(|f| f.set(false));
        let mut err = None;
        let mut after_error = 0;
        for (c, t, v) in &rows {
            match rec.record(*c, *t, v) {
                Ok(()) if err.is_none() => {}
                Ok(()) => panic!("row accepted after the write error"),
                Err(e) if err.is_none() => err = Some(e),
                Err(e) => {
                    assert!(matches!(e, RecordError::State(_)), "{e}");
                    after_error += 1;
                }
            }
        }
        // After an error from `record`, `finish` may report the failing
        // final flush again (inline) or nothing (the thread is done).
        let fin = rec.finish();
        let err = match err {
            Some(e) => {
                assert!(after_error > 0);
                e
            }
            None => fin.unwrap_err(),
        };
        assert!(
            matches!(&err, RecordError::Io { path, .. }
                if path.to_string_lossy().contains("trajectory.csv")),
            "background {background}: {err}"
        );
        let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
        assert!(mcap::Summary::read(&bytes).unwrap().is_some());
    }
}

/// Whether `dir` holds a temporary sibling of `name` (`<name>.<pid>-<k>.tmp`).
fn has_tmp(dir: &Path, name: &str) -> bool {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .any(|e| {
            let f = e.file_name().to_string_lossy().into_owned();
            f.starts_with(&format!("{name}.")) && f.ends_with(".tmp")
        })
}

#[test]
fn temporary_names_are_unique_per_process_and_writer() {
    let a = super::atomic::tmp_path(Path::new("/x/metrics.csv"));
    let b = super::atomic::tmp_path(Path::new("/x/metrics.csv"));
    assert_ne!(a, b);
    let name = a.file_name().unwrap().to_string_lossy().into_owned();
    let pid = std::process::id().to_string();
    assert!(
        name.starts_with(&format!("metrics.csv.{pid}-")) && name.ends_with(".tmp"),
        "{name}"
    );
}

#[test]
fn two_writers_of_one_name_each_commit_a_whole_file() {
    // Two atomic files for the same final name, written interleaved: each
    // has its own temporary file, so the final file is one writer's whole
    // content (the last commit), never a mixture.
    use std::io::Write;
    let dir = TempDir::new("two-writers");
    let p = dir.path().join("metrics.csv");
    let mut f1 = AtomicFile::create(&p).unwrap();
    let mut f2 = AtomicFile::create(&p).unwrap();
    for k in 0..1000 {
        writeln!(f1, "one,{k}").unwrap();
        writeln!(f2, "two,{k},{k}").unwrap();
    }
    f1.commit().unwrap();
    f2.commit().unwrap();
    let text = std::fs::read_to_string(&p).unwrap();
    assert_eq!(text.lines().count(), 1000);
    assert!(text.lines().all(|l| l.starts_with("two,")), "mixed content");
    assert!(!has_tmp(dir.path(), "metrics.csv"));
    let written = super::files_written_under(dir.path());
    assert_eq!(written, vec![p]);
}

#[test]
fn mcap_extras_metadata_attachment_units_and_zstd_chunks() {
    use crate::record::{DataKind, McapExtras, RunMeta};
    let dir = TempDir::new("mcap-extras");
    let text = "version = 1\nname = \"x\"\n";
    let meta = RunMeta::new("x.toml", text, "ros34pw2", 1e-6, 1e-9).with_seed(7);
    let mut rec =
        McapRecorder::new(dir.path()).extras(McapExtras::of_run(DataKind::Paper, &meta, text));
    let spec = [ChannelSpec::new("metrics", ["dist_1", "esy_norm_1"])];
    rec.start(&spec).unwrap();
    for k in 0..2000 {
        let t = f64::from(k) * 0.01;
        rec.record(0, t, &[t.sin(), t.cos()]).unwrap();
    }
    rec.finish().unwrap();
    let bytes = std::fs::read(dir.path().join("run.mcap")).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().expect("summary");
    assert!(!summary.chunk_indexes.is_empty());
    for c in &summary.chunk_indexes {
        assert_eq!(c.compression, "zstd");
        assert!(c.compressed_size < c.uncompressed_size, "{c:?}");
    }
    let [m] = summary.metadata_indexes.as_slice() else {
        panic!("one metadata record: {:?}", summary.metadata_indexes)
    };
    let md = mcap::read::metadata(&bytes, m).unwrap();
    assert_eq!(md.name, "paboc.run");
    assert_eq!(md.metadata, meta.to_string_map());
    assert_eq!(md.metadata["seed"], "7");
    assert_eq!(
        md.metadata["scenario_sha256"],
        crate::record::sha256_hex(text.as_bytes())
    );
    let [a] = summary.attachment_indexes.as_slice() else {
        panic!("one attachment")
    };
    let att = mcap::read::attachment(&bytes, a).unwrap();
    assert_eq!(att.name, "scenario.toml");
    assert_eq!(att.data.as_ref(), text.as_bytes());
    let schema = summary.schemas.values().next().unwrap();
    let s: serde_json::Value = serde_json::from_slice(&schema.data).unwrap();
    assert_eq!(s["properties"]["t"]["unit"], "s");
    assert_eq!(s["properties"]["dist_1"]["unit"], "1");
    let d = s["properties"]["dist_1"]["description"].as_str().unwrap();
    assert!(d.contains("convex hull") && d.contains("null when"), "{d}");
    // The messages still read back.
    assert_eq!(mcap::MessageStream::new(&bytes).unwrap().count(), 2000);
}

#[test]
fn committed_digests_are_those_of_the_files_and_a_seek_drops_them() {
    use std::io::{Seek, SeekFrom, Write};
    let dir = TempDir::new("digest");
    let sha = |p: &Path| crate::record::manifest::hash_file(p).unwrap();

    // Appended in pieces (several trickle-sync chunks): the digest taken while
    // writing is that of the committed file.
    let appended = dir.path().join("appended.csv");
    let mut f = AtomicFile::create(&appended).unwrap();
    for k in 0..200_000 {
        writeln!(f, "{k},{}", k * 7).unwrap();
    }
    f.commit().unwrap();
    let got = super::atomic::committed_digest(&appended).expect("hashed while written");
    assert_eq!(got, sha(&appended));

    // Written out of order (a seek back, an overwrite): no digest is kept, so
    // the manifest reads the file back.
    let patched = dir.path().join("patched.bin");
    let mut f = AtomicFile::create(&patched).unwrap();
    f.write_all(b"0123456789").unwrap();
    let w = f.writer();
    w.seek(SeekFrom::Start(2)).unwrap();
    w.write_all(b"ab").unwrap();
    f.commit().unwrap();
    assert_eq!(std::fs::read(&patched).unwrap(), b"01ab456789");
    assert_eq!(super::atomic::committed_digest(&patched), None);

    // The MCAP file is written front to back and hashed as written; the
    // manifest of the set matches a reading of every file.
    let mut rec = CsvMcapRecorder::new(dir.path()).background(true);
    rec.start(&[ChannelSpec::new("metrics", ["dist_1", "dist_2"])])
        .unwrap();
    for k in 0..5000 {
        let t = f64::from(k) * 0.01;
        rec.record(0, t, &[t.sin(), t.cos() * 1e-7]).unwrap();
    }
    rec.finish().unwrap();
    for name in ["run.mcap", "metrics.csv"] {
        let p = dir.path().join(name);
        assert_eq!(
            super::atomic::committed_digest(&p).as_ref(),
            Some(&sha(&p)),
            "{name}"
        );
    }
    let manifest = dir.path().join("summary.json");
    crate::record::write_manifest(&manifest, dir.path(), "test", "completed").unwrap();
    let v = crate::record::verify(&manifest).unwrap();
    assert!(v.ok(), "{:?}", v.problems);
    assert_eq!(v.manifest.files.len(), 4);
}

/// The schema as a `serde_json::Value` tree, built as before the text
/// writer (the reference of the per-column form).
fn schema_tree(spec: &ChannelSpec, kind: Option<crate::record::DataKind>) -> serde_json::Value {
    let mut props = serde_json::Map::new();
    props.insert(
        "t".into(),
        serde_json::json!({"type": "number", "description": "simulation time", "unit": "s"}),
    );
    for c in &spec.columns {
        let info = kind.and_then(|k| crate::record::meta::describe_column(k, c));
        let mut field = serde_json::json!({"type": ["number", "null"]});
        let what = info
            .as_ref()
            .map_or_else(|| format!("column {c}"), |i| i.description.clone());
        field["description"] = format!("{what}; null when the value is NaN or infinite").into();
        if let Some(i) = info {
            field["unit"] = i.unit.into();
        }
        props.insert(c.clone(), field);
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

/// Paper-run columns of `n` followers: states, observers, gains, distances.
fn paper_columns(n: usize) -> Vec<String> {
    let mut cols = Vec::new();
    for i in 1..=n {
        for k in 1..=2 {
            cols.push(format!("x_{i}_{k}"));
            cols.push(format!("zeta_{i}_{k}"));
        }
        cols.push(format!("theta_{i}"));
        cols.push(format!("dist_{i}"));
    }
    cols.push("max_dist".to_owned());
    cols.push("odd \"name\"\\".to_owned());
    cols
}

#[test]
fn json_schema_text_is_the_tree_serialised_for_small_channels() {
    use crate::record::DataKind;
    for kind in [None, Some(DataKind::Paper), Some(DataKind::Microgrid)] {
        for n in [0, 1, 7] {
            let spec = ChannelSpec::new("trajectory", paper_columns(n));
            let text = McapRecorder::json_schema(&spec, kind);
            let want = serde_json::to_string(&schema_tree(&spec, kind)).unwrap();
            assert_eq!(text, want, "kind {kind:?}, n = {n}");
        }
    }
}

#[test]
fn json_schema_of_large_channels_uses_pattern_properties() {
    use crate::record::DataKind;
    use crate::record::mcap_file::SCHEMA_PATTERN_COLUMNS;
    let n = SCHEMA_PATTERN_COLUMNS / 6 + 1;
    let spec = ChannelSpec::new("trajectory", paper_columns(n));
    assert!(spec.columns.len() > SCHEMA_PATTERN_COLUMNS);
    let text = McapRecorder::json_schema(&spec, Some(DataKind::Paper));
    assert!(text.len() < 40 * spec.columns.len(), "{} bytes", text.len());
    let s: serde_json::Value = serde_json::from_str(&text).unwrap();
    let tree = schema_tree(&spec, Some(DataKind::Paper));
    assert_eq!(s["required"], tree["required"]);
    assert_eq!(s["title"], tree["title"]);
    let props = s["properties"].as_object().unwrap();
    let patterns = s["patternProperties"].as_object().unwrap();
    assert_eq!(patterns.len(), 4, "{patterns:?}");
    // Every column is described exactly once, with the per-column unit.
    for c in std::iter::once("t").chain(spec.columns.iter().map(String::as_str)) {
        let matching: Vec<&serde_json::Value> = patterns
            .iter()
            .filter(|(p, _)| {
                let (base, arity) = p
                    .trim_start_matches('^')
                    .split_once("(_[0-9]+){")
                    .map(|(b, r)| (b, r.trim_end_matches("}$").parse::<usize>().unwrap()))
                    .unwrap();
                let (cb, idx) = crate::record::meta::split_indices(c);
                cb == base && idx.len() == arity
            })
            .map(|(_, v)| v)
            .collect();
        let field = match (props.get(c), matching.as_slice()) {
            (Some(f), []) => f,
            (None, [f]) => f,
            other => panic!("column {c}: {other:?}"),
        };
        assert_eq!(field["unit"], tree["properties"][c]["unit"], "{c}");
        assert_eq!(field["type"], tree["properties"][c]["type"], "{c}");
    }
    let x = &patterns["^x(_[0-9]+){2}$"]["description"];
    assert!(x.as_str().unwrap().starts_with("columns x_I_K ("), "{x}");
}
