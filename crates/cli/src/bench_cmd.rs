//! `paboc bench`: our run against its peers on the same machine in the same
//! session (issues 7 and 17). Each side runs as a child process; the sides
//! are interleaved (round k runs paboc, then every peer, once each), so a
//! change of machine load hits all sides alike. Two times are compared, as
//! medians over the rounds:
//!
//! - **integration**: each side's own in-process timer around its solver
//!   (paboc: `wall_integration_s` of `summary.json`, the driver's step loop
//!   less the metrics and recording — warm: the median of `--peer-runs`
//!   in-memory repeats in a second process, `paboc run --timing-runs N`;
//!   cold: the first run of the timed process; the SciPy peer: `solve_ivp`,
//!   one run per process; the compiled peers: the median of `--peer-runs`
//!   runs after a warm-up run in the same process);
//! - **process**: spawn to exit, as seen from here (includes interpreter
//!   start-up, imports and the compiled peers' numba compilation).
//!
//! Peers: `bench/peers/paper_scipy.py` (SciPy LSODA and BDF; RK45 with
//! `--with-rk45`, once) and `bench/peers/paper_compiled.py` (SUNDIALS CVODE
//! through scikit-sundae with a numba RHS; LSODA through numbalsoda with a
//! numba `@cfunc` RHS). A peer whose Python modules are missing is skipped
//! with a message naming the module; the others still run. The metrics
//! compared are max dist over [5, 8] s and [10, 20] s and dist at 20 s,
//! within 1 % or 1e-6 absolute.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};

/// Options of `paboc bench`.
#[derive(Debug, Clone)]
pub struct BenchArgs {
    /// Interleaved rounds (each runs paboc and every peer once).
    pub rounds: usize,
    /// Timed in-process runs of each compiled peer per process.
    pub peer_runs: usize,
    /// Also run the peers.
    pub peer: bool,
    /// Also run the SciPy peer's RK45 (once, over a minute).
    pub with_rk45: bool,
    /// Scratch directory for the runs' files.
    pub out: PathBuf,
    /// Python interpreter.
    pub python: String,
    /// `--set KEY=VALUE` overrides passed to `paboc run`.
    pub set: Vec<String>,
}

/// The metrics compared between the implementations.
#[derive(Debug, Clone, Copy)]
struct Metrics {
    max_dist_5_8: f64,
    max_dist_10_20: f64,
    dist_end: f64,
}

/// Work counters, as far as a side reports them.
#[derive(Debug, Clone, Copy, Default)]
struct Counters {
    steps: Option<u64>,
    rhs: Option<u64>,
    jac: Option<u64>,
    lu: Option<u64>,
}

/// One measured process.
#[derive(Debug, Clone, Copy)]
struct Sample {
    process_s: f64,
    integration_s: f64,
}

/// What a side is and how far it got.
struct Side {
    label: String,
    samples: Vec<Sample>,
    counters: Counters,
    metrics: Option<Metrics>,
    /// paboc only: medians of the warm in-process integration times, one per
    /// round (`paboc run --timing-runs N`).
    warm: Vec<f64>,
    /// Why the side stopped being run (missing module or failure).
    skipped: Option<String>,
    failed: bool,
}

impl Side {
    fn new(label: impl Into<String>) -> Self {
        Self {
            label: label.into(),
            samples: Vec::new(),
            counters: Counters::default(),
            metrics: None,
            warm: Vec::new(),
            skipped: None,
            failed: false,
        }
    }
    fn medians(&self) -> Option<(f64, f64)> {
        if self.samples.is_empty() {
            return None;
        }
        let mut p: Vec<f64> = self.samples.iter().map(|s| s.process_s).collect();
        let mut i: Vec<f64> = self.samples.iter().map(|s| s.integration_s).collect();
        Some((median(&mut p), median(&mut i)))
    }
}

/// A peer: how to run it.
#[derive(Debug, Clone, Copy)]
enum Peer {
    Scipy(&'static str),
    Compiled(&'static str),
}

impl Peer {
    fn label(self) -> String {
        match self {
            Peer::Scipy(m) => format!("SciPy {m}"),
            Peer::Compiled("cvode") => "CVODE (numba RHS)".to_owned(),
            Peer::Compiled(s) => format!("{} (numba RHS)", s.to_uppercase()),
        }
    }
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Reads `metrics.csv` (t, esy_norm_i, dist_i) and forms the compared metrics.
fn metrics_from_csv(path: &Path) -> Result<Metrics> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .with_context(|| format!("{}: empty file", path.display()))?
        .split(',')
        .collect();
    let dist_cols: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("dist_"))
        .map(|(k, _)| k)
        .collect();
    let (mut m58, mut m1020, mut last) = (0.0_f64, 0.0_f64, (f64::NEG_INFINITY, 0.0_f64));
    for (k, line) in lines.enumerate() {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse::<f64>().unwrap_or(f64::NAN))
            .collect();
        if v.len() != header.len() {
            bail!(
                "{}:{}: {} values, the header has {}",
                path.display(),
                k + 2,
                v.len(),
                header.len()
            );
        }
        let t = v[0];
        let d = dist_cols.iter().map(|&k| v[k]).fold(0.0_f64, |a, b| {
            if b.is_nan() { f64::INFINITY } else { a.max(b) }
        });
        if (5.0 - 1e-9..=8.0 + 1e-9).contains(&t) {
            m58 = m58.max(d);
        }
        if (10.0 - 1e-9..=20.0 + 1e-9).contains(&t) {
            m1020 = m1020.max(d);
        }
        if t > last.0 {
            last = (t, d);
        }
    }
    Ok(Metrics {
        max_dist_5_8: m58,
        max_dist_10_20: m1020,
        dist_end: last.1,
    })
}

/// How a child ended.
enum Child {
    Ok {
        wall: f64,
        stdout: String,
    },
    /// A Python module (or the interpreter) is missing: skip the side.
    Missing(String),
    Failed(String),
}

fn run_child(cmd: &mut Command) -> Child {
    let start = Instant::now();
    let out = match cmd.output() {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Child::Missing(format!("{:?} not found", cmd.get_program()));
        }
        Err(e) => return Child::Failed(format!("spawning {cmd:?}: {e}")),
    };
    let wall = start.elapsed().as_secs_f64();
    let stderr = String::from_utf8_lossy(&out.stderr);
    if out.status.success() {
        return Child::Ok {
            wall,
            stdout: String::from_utf8_lossy(&out.stdout).into_owned(),
        };
    }
    // paper_compiled.py exits 3 naming the module; a plain import error names it too.
    if let Some(line) = stderr
        .lines()
        .rev()
        .find(|l| l.contains("ModuleNotFoundError") || l.contains("is not available"))
    {
        return Child::Missing(line.trim().to_owned());
    }
    Child::Failed(format!(
        "{cmd:?} failed ({}): {}",
        out.status,
        stderr.trim()
    ))
}

fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= (0.01 * b.abs()).max(1e-6)
}

fn json_u64(v: &serde_json::Value) -> Option<u64> {
    v.as_u64()
}

/// One paboc run: process wall, then `summary.json` and `metrics.csv`.
fn run_paboc(exe: &Path, args: &BenchArgs, side: &mut Side) -> Result<()> {
    let dir = args.out.join("paboc");
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--protocol", "proposed", "--no-figures"]);
    for s in &args.set {
        cmd.arg("--set").arg(s);
    }
    cmd.arg("--out").arg(&dir);
    let wall = match run_child(&mut cmd) {
        Child::Ok { wall, .. } => wall,
        Child::Missing(m) | Child::Failed(m) => bail!("{m}"),
    };
    let path = dir.join("summary.json");
    let text =
        std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))?;
    let integ = v["wall_integration_s"]
        .as_f64()
        .with_context(|| format!("{}: no wall_integration_s", path.display()))?;
    let st = &v["integrator"]["stats"];
    side.counters = Counters {
        steps: json_u64(&st["steps"]),
        rhs: json_u64(&st["rhs_evals"]),
        jac: json_u64(&st["jacobian_evals"]),
        lu: json_u64(&st["lu_factorizations"]),
    };
    if let Some(m) = v["integrator"]["method"].as_str() {
        side.label = format!("paboc {m}");
    }
    side.metrics = Some(metrics_from_csv(&dir.join("metrics.csv"))?);
    side.samples.push(Sample {
        process_s: wall,
        integration_s: integ,
    });
    // The warm in-process integration time (as the compiled peers measure
    // theirs), in a second, untimed process.
    let mut cmd = Command::new(exe);
    cmd.args(["run", "--protocol", "proposed", "--no-figures"]);
    for s in &args.set {
        cmd.arg("--set").arg(s);
    }
    cmd.arg("--timing-runs")
        .arg(args.peer_runs.max(1).to_string())
        .arg("--out")
        .arg(args.out.join("paboc_warm"));
    let stdout = match run_child(&mut cmd) {
        Child::Ok { stdout, .. } => stdout,
        Child::Missing(m) | Child::Failed(m) => bail!("{m}"),
    };
    let warm = stdout
        .lines()
        .find_map(|l| l.strip_prefix("timing: warm in-process integration median "))
        .and_then(|r| r.split_whitespace().next())
        .and_then(|v| v.parse::<f64>().ok())
        .with_context(|| format!("no warm timing line in: {stdout}"))?;
    side.warm.push(warm);
    Ok(())
}

/// One peer process; marks the side skipped or failed instead of erring.
fn run_peer(peer: Peer, scripts: &Path, args: &BenchArgs, side: &mut Side) {
    let (script, mut extra): (&str, Vec<String>) = match peer {
        Peer::Scipy(m) => ("paper_scipy.py", vec!["--method".into(), m.into()]),
        Peer::Compiled(s) => (
            "paper_compiled.py",
            vec![
                "--solver".into(),
                s.into(),
                "--runs".into(),
                args.peer_runs.max(1).to_string(),
            ],
        ),
    };
    let dir = args
        .out
        .join(format!("peer_{}", side.label.replace([' ', '(', ')'], "_")));
    extra.extend(["--protocol", "proposed", "--json", "--out"].map(String::from));
    let mut cmd = Command::new(&args.python);
    cmd.env("OPENBLAS_NUM_THREADS", "1")
        .arg(scripts.join(script))
        .args(&extra)
        .arg(&dir);
    let (wall, stdout) = match run_child(&mut cmd) {
        Child::Ok { wall, stdout } => (wall, stdout),
        Child::Missing(m) => {
            side.skipped = Some(format!("skipped: {m}"));
            return;
        }
        Child::Failed(m) => {
            side.skipped = Some(format!("FAILED: {m}"));
            side.failed = true;
            return;
        }
    };
    let line = stdout.lines().last().unwrap_or_default();
    let v: serde_json::Value = match serde_json::from_str(line) {
        Ok(v) => v,
        Err(e) => {
            side.skipped = Some(format!("FAILED: peer JSON ({e}): {line}"));
            side.failed = true;
            return;
        }
    };
    side.counters = Counters {
        steps: json_u64(&v["steps"]),
        rhs: json_u64(&v["rhs_calls"]),
        jac: json_u64(&v["njev"]),
        lu: json_u64(&v["nlu"]),
    };
    side.metrics = Some(Metrics {
        max_dist_5_8: v["max_dist_5_8"].as_f64().unwrap_or(f64::NAN),
        max_dist_10_20: v["max_dist_10_20"].as_f64().unwrap_or(f64::NAN),
        dist_end: v["dist_end"].as_f64().unwrap_or(f64::NAN),
    });
    side.samples.push(Sample {
        process_s: wall,
        integration_s: v["wall_integration_s"].as_f64().unwrap_or(f64::NAN),
    });
}

fn opt(v: Option<u64>) -> String {
    v.map_or_else(|| "-".to_owned(), |x| x.to_string())
}

/// Runs the comparison and prints the table; returns whether every peer
/// that ran agrees and none failed (always `true` without `--peer`).
///
/// # Errors
/// paboc's own run fails or its output cannot be read, or the peer scripts
/// cannot be found.
pub fn bench(args: &BenchArgs) -> Result<bool> {
    let exe = std::env::current_exe().context("locating the paboc executable")?;
    let rounds = args.rounds.max(1);
    let mut ours = Side::new("paboc");
    let peers: Vec<Peer> = if args.peer {
        vec![
            Peer::Scipy("LSODA"),
            Peer::Scipy("BDF"),
            Peer::Compiled("cvode"),
            Peer::Compiled("lsoda"),
        ]
    } else {
        Vec::new()
    };
    let scripts = if args.peer {
        Some(locate_peers()?)
    } else {
        None
    };
    let mut sides: Vec<(Peer, Side)> = peers.iter().map(|&p| (p, Side::new(p.label()))).collect();
    for r in 0..rounds {
        run_paboc(&exe, args, &mut ours)?;
        if let Some(dir) = &scripts {
            for (p, side) in &mut sides {
                if side.skipped.is_none() {
                    run_peer(*p, dir, args, side);
                }
            }
        }
        eprintln!("bench: round {}/{rounds} done", r + 1);
    }
    let mut rk45 = None;
    if let (true, Some(dir)) = (args.with_rk45, &scripts) {
        let mut side = Side::new(Peer::Scipy("RK45").label());
        run_peer(Peer::Scipy("RK45"), dir, args, &mut side);
        rk45 = Some((Peer::Scipy("RK45"), side));
    }
    sides.extend(rk45);

    let (op, oi_cold) = ours.medians().context("no paboc run")?;
    let oi = median(&mut ours.warm.clone());
    let om = ours.metrics.context("no paboc metrics")?;
    println!(
        "bench: paboc run --protocol proposed --no-figures{} vs the peers, {rounds} interleaved round(s), medians",
        args.set
            .iter()
            .map(|s| format!(" --set {s}"))
            .collect::<String>()
    );
    println!(
        "{:<22} {:>11} {:>12} {:>6} {:>6} {:>5} {:>5} {:>9} {:>9}  agreement: max dist [5,8], [10,20], at 20 s",
        "side", "process [s]", "integr. [ms]", "steps", "RHS", "Jac", "LU", "process×", "integr.×"
    );
    let row = |label: &str, p: f64, i: f64, c: &Counters| {
        format!(
            "{label:<22} {p:>11.3} {:>12.2} {:>6} {:>6} {:>5} {:>5} {:>9.2} {:>9.2}",
            1e3 * i,
            opt(c.steps),
            opt(c.rhs),
            opt(c.jac),
            opt(c.lu),
            p / op,
            i / oi
        )
    };
    println!(
        "{}  {:.4e}, {:.4e}, {:.4e}",
        row(&ours.label, op, oi, &ours.counters),
        om.max_dist_5_8,
        om.max_dist_10_20,
        om.dist_end
    );
    let mut all_ok = true;
    for (_, side) in &sides {
        let Some((pp, pi)) = side.medians() else {
            println!(
                "{:<22} {}",
                side.label,
                side.skipped.as_deref().unwrap_or("no run")
            );
            all_ok &= !side.failed;
            continue;
        };
        let pm = side.metrics.context("peer without metrics")?;
        let checks = [
            (om.max_dist_5_8, pm.max_dist_5_8),
            (om.max_dist_10_20, pm.max_dist_10_20),
            (om.dist_end, pm.dist_end),
        ];
        let ok = checks.iter().all(|&(a, b)| agree(b, a));
        all_ok &= ok && !side.failed;
        let cells: Vec<String> = checks
            .iter()
            .map(|&(a, b)| format!("{b:.4e} ({:+.3}%)", 100.0 * (b - a) / a.abs().max(1e-300)))
            .collect();
        println!(
            "{}  {} {}",
            row(&side.label, pp, pi, &side.counters),
            if ok { "agree" } else { "DIFFER" },
            cells.join(", ")
        );
        if let Some(why) = &side.skipped {
            println!("{:<22} (after {} round(s)) {why}", "", side.samples.len());
        }
    }
    println!(
        "paboc's integration: {:.2} ms warm (median over rounds of the median of {} in-process runs, \
         `paboc run --timing-runs`), {:.2} ms cold (the first run of a process, summary.json \
         wall_integration_s; cold / warm = {:.2}).",
        1e3 * oi,
        args.peer_runs.max(1),
        1e3 * oi_cold,
        oi_cold / oi
    );
    println!(
        "process× / integr.× = side's median / paboc's median (above 1: paboc is faster); integr.× \
         against paboc warm. Integration: SciPy one run per process; compiled peers the median of {} \
         in-process runs after a warm-up (numba compilation is in their process time only). Counters \
         as each side reports them (-: not reported); agreement: peer vs paboc, within 1 % or 1e-6.",
        args.peer_runs.max(1)
    );
    Ok(all_ok)
}

/// bench/peers/, searched from the working directory upwards.
fn locate_peers() -> Result<PathBuf> {
    let mut dir = std::env::current_dir()?;
    loop {
        let p = dir.join("bench/peers");
        if p.join("paper_scipy.py").is_file() {
            return Ok(p);
        }
        if !dir.pop() {
            bail!("bench/peers/paper_scipy.py not found from the working directory upwards");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_even_and_empty() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn metrics_csv_windows_and_bad_rows() {
        let d = std::env::temp_dir().join(format!("paboc-bench-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let p = d.join("metrics.csv");
        std::fs::write(
            &p,
            "t,esy_norm_1,dist_1,dist_2\n4,0,9,9\n5,0,0.5,0.25\n9,0,7,7\n10,0,0.125,2\n20,0,0.75,0.5\n",
        )
        .unwrap();
        let m = metrics_from_csv(&p).unwrap();
        assert_eq!(m.max_dist_5_8, 0.5);
        assert_eq!(m.max_dist_10_20, 2.0);
        assert_eq!(m.dist_end, 0.75);
        std::fs::write(&p, "t,dist_1\n1,2\n3\n").unwrap();
        let e = metrics_from_csv(&p).unwrap_err().to_string();
        assert!(e.contains("metrics.csv:3"), "{e}");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn agreement_is_relative_with_an_absolute_floor() {
        assert!(agree(1.0095, 1.0));
        assert!(!agree(1.0105, 1.0));
        assert!(agree(5e-7, 0.0));
        assert!(!agree(2e-6, 0.0));
    }
}
