//! `paboc bench`: our whole process against the SciPy peer on the same machine
//! in the same run (issue 7). Each side is timed as a child process, from
//! spawn to exit, N times; medians and ratios are printed with the agreement
//! of the case-study metrics (max dist over [5, 8] s and [10, 20] s, dist at
//! 20 s, within 1 % or 1e-6 absolute).

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};

/// Options of `paboc bench`.
#[derive(Debug, Clone)]
pub struct BenchArgs {
    /// Repetitions of our run.
    pub runs: usize,
    /// Repetitions of each peer method.
    pub peer_runs: usize,
    /// Also run the SciPy peer.
    pub peer: bool,
    /// Also run the peer's RK45 (over a minute).
    pub with_rk45: bool,
    /// Scratch directory for the runs' files.
    pub out: PathBuf,
    /// Python interpreter.
    pub python: String,
}

/// The metrics compared between the two implementations.
#[derive(Debug, Clone, Copy)]
struct Metrics {
    max_dist_5_8: f64,
    max_dist_10_20: f64,
    dist_end: f64,
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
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
        .context("empty metrics.csv")?
        .split(',')
        .collect();
    let dist_cols: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, h)| h.starts_with("dist_"))
        .map(|(k, _)| k)
        .collect();
    let (mut m58, mut m1020, mut last) = (0.0_f64, 0.0_f64, (f64::NEG_INFINITY, 0.0_f64));
    for line in lines {
        let v: Vec<f64> = line
            .split(',')
            .map(|s| s.trim().parse::<f64>().unwrap_or(f64::NAN))
            .collect();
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

fn time_child(cmd: &mut Command) -> Result<(f64, String)> {
    let start = Instant::now();
    let out = cmd.output().with_context(|| format!("spawning {cmd:?}"))?;
    let wall = start.elapsed().as_secs_f64();
    if !out.status.success() {
        bail!(
            "{cmd:?} failed: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        );
    }
    Ok((wall, String::from_utf8_lossy(&out.stdout).into_owned()))
}

fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= (0.01 * b.abs()).max(1e-6)
}

/// Runs the comparison and prints the table; returns whether every compared
/// metric agrees (always `true` without `--peer`).
///
/// # Errors
/// A child process fails or its output cannot be read.
pub fn bench(args: &BenchArgs) -> Result<bool> {
    let exe = std::env::current_exe().context("locating the paboc executable")?;
    let ours_dir = args.out.join("paboc");
    let mut ours = Vec::with_capacity(args.runs);
    for _ in 0..args.runs.max(1) {
        let (wall, _) = time_child(
            Command::new(&exe)
                .args(["run", "--protocol", "proposed", "--no-figures", "--out"])
                .arg(&ours_dir),
        )?;
        ours.push(wall);
    }
    let ours_med = median(&mut ours);
    let ours_m = metrics_from_csv(&ours_dir.join("metrics.csv"))?;
    println!(
        "paboc run --protocol proposed --no-figures (whole process, data files written): \
         median {:.4} s over {} runs (min {:.4} s, max {:.4} s)",
        ours_med,
        ours.len(),
        ours[0],
        ours[ours.len() - 1]
    );
    println!(
        "  metrics: max dist [5,8] {:.6e}, [10,20] {:.6e}, at 20 s {:.6e}",
        ours_m.max_dist_5_8, ours_m.max_dist_10_20, ours_m.dist_end
    );
    if !args.peer {
        return Ok(true);
    }
    let script = locate_peer()?;
    let mut methods = vec!["LSODA", "BDF"];
    if args.with_rk45 {
        methods.push("RK45");
    }
    let mut all_agree = true;
    println!(
        "{:<7} {:>12} {:>12} {:>10} {:>12}  agreement (max dist [5,8], [10,20], at 20 s)",
        "peer", "process [s]", "integr. [s]", "RHS calls", "ratio"
    );
    for method in methods {
        let peer_dir = args.out.join(format!("peer_{method}"));
        let mut walls = Vec::new();
        let mut integ = Vec::new();
        let mut last_json = serde_json::Value::Null;
        let reps = if method == "RK45" {
            1
        } else {
            args.peer_runs.max(1)
        };
        for _ in 0..reps {
            let (wall, stdout) = time_child(
                Command::new(&args.python)
                    .env("OPENBLAS_NUM_THREADS", "1")
                    .arg(&script)
                    .args([
                        "--protocol",
                        "proposed",
                        "--method",
                        method,
                        "--json",
                        "--out",
                    ])
                    .arg(&peer_dir),
            )?;
            let line = stdout.lines().last().unwrap_or_default();
            let v: serde_json::Value =
                serde_json::from_str(line).with_context(|| format!("peer JSON: {line}"))?;
            walls.push(wall);
            integ.push(v["wall_integration_s"].as_f64().unwrap_or(f64::NAN));
            last_json = v;
        }
        let pw = median(&mut walls);
        let pi = median(&mut integ);
        let peer_m = Metrics {
            max_dist_5_8: last_json["max_dist_5_8"].as_f64().unwrap_or(f64::NAN),
            max_dist_10_20: last_json["max_dist_10_20"].as_f64().unwrap_or(f64::NAN),
            dist_end: last_json["dist_end"].as_f64().unwrap_or(f64::NAN),
        };
        let checks = [
            (ours_m.max_dist_5_8, peer_m.max_dist_5_8),
            (ours_m.max_dist_10_20, peer_m.max_dist_10_20),
            (ours_m.dist_end, peer_m.dist_end),
        ];
        let ok = checks.iter().all(|&(a, b)| agree(a, b));
        all_agree &= ok;
        let cells: Vec<String> = checks
            .iter()
            .map(|&(a, b)| format!("{b:.4e} ({:+.2}%)", 100.0 * (a - b) / b.abs().max(1e-300)))
            .collect();
        println!(
            "{:<7} {:>12.3} {:>12.3} {:>10} {:>11.0}x  {} {}",
            method,
            pw,
            pi,
            last_json["rhs_calls"].as_u64().unwrap_or(0),
            pw / ours_med,
            if ok { "agree" } else { "DIFFER" },
            cells.join(", ")
        );
    }
    println!("ratio = peer whole-process median / paboc whole-process median");
    Ok(all_agree)
}

/// bench/peers/paper_scipy.py, searched from the working directory upwards.
fn locate_peer() -> Result<PathBuf> {
    let mut dir = std::env::current_dir()?;
    loop {
        let p = dir.join("bench/peers/paper_scipy.py");
        if p.is_file() {
            return Ok(p);
        }
        if !dir.pop() {
            bail!("bench/peers/paper_scipy.py not found from the working directory upwards");
        }
    }
}

/// `paboc generate`: writes a random scenario (see `paboc_sim::generate`).
///
/// # Errors
/// The file cannot be written.
pub fn generate(followers: usize, seed: u64, out: Option<&Path>) -> Result<()> {
    let text = paboc_sim::generate::generate_scenario(followers, seed);
    match out {
        Some(p) => {
            std::fs::write(p, text).with_context(|| format!("writing {}", p.display()))?;
            eprintln!("wrote {} ({followers} followers, seed {seed})", p.display());
        }
        None => {
            use std::io::Write as _;
            let mut so = std::io::stdout().lock();
            // A closed pipe (`| head`) is not an error.
            let _ = so.write_all(text.as_bytes());
        }
    }
    Ok(())
}

/// Options of `paboc sweep`.
#[derive(Debug, Clone)]
pub struct SweepArgs {
    /// Seeds `first..end` (end exclusive).
    pub seeds: std::ops::Range<u64>,
    /// Shard K of N (1-based K): seeds with (seed − first) mod N = K − 1.
    pub shard: (u64, u64),
    /// Output directory.
    pub out: PathBuf,
}

/// Parses `A..B` (B exclusive).
///
/// # Errors
/// Not of that form, or B ≤ A.
pub fn parse_seeds(s: &str) -> Result<std::ops::Range<u64>> {
    let (a, b) = s
        .split_once("..")
        .with_context(|| format!("--seeds {s:?}: expected A..B"))?;
    let (a, b): (u64, u64) = (a.trim().parse()?, b.trim().parse()?);
    if b <= a {
        bail!("--seeds {s:?}: B must be greater than A");
    }
    Ok(a..b)
}

/// Parses `K/N` with 1 ≤ K ≤ N.
///
/// # Errors
/// Not of that form or out of range.
pub fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let (k, n) = s
        .split_once('/')
        .with_context(|| format!("--shard {s:?}: expected K/N"))?;
    let (k, n): (u64, u64) = (k.trim().parse()?, n.trim().parse()?);
    if k == 0 || n == 0 || k > n {
        bail!("--shard {s:?}: need 1 <= K <= N");
    }
    Ok((k, n))
}

/// The header of sweep summary files.
pub const SWEEP_HEADER: &str =
    "seed,status,t_reached,steps,rhs_evals,wall_s,max_dist_5_8,max_dist_10_20,max_dist_end";

/// The scenario of one sweep seed: every exponential attack gets random
/// |kⱼ| ∈ [0.8, 4.5) (sign kept) and κⱼ ∈ [0.05, 0.45); every follower a
/// random x(0) ∈ [−2, 2). Deterministic per seed.
#[must_use]
pub fn sweep_scenario(
    base: &paboc_sim::scenario::Scenario,
    seed: u64,
) -> paboc_sim::scenario::Scenario {
    use paboc_sim::scenario::AttackParams;
    let mut rng = paboc_sim::generate::SplitMix64::new(seed ^ 0x5EED_5EED_5EED_5EED);
    let mut s = base.clone();
    for a in &mut s.attacks {
        if let AttackParams::Exponential { k, kappa, .. } = &mut a.signal {
            for v in k.iter_mut() {
                *v = v.signum() * rng.range(0.8, 4.5);
            }
            for v in kappa.iter_mut() {
                *v = rng.range(0.05, 0.45);
            }
        }
    }
    for f in &mut s.followers {
        for v in f.x0.iter_mut() {
            *v = rng.range(-2.0, 2.0);
        }
    }
    s
}

/// Runs the proposed protocol for every seed of the shard in parallel
/// (rayon) and writes one summary row per run, ordered by seed, to
/// `<out>/sweep_<A>_<B>_shard<K>of<N>.csv`; returns that path.
///
/// # Errors
/// Design or set-up failures, I/O.
pub fn sweep(base: &paboc_sim::scenario::Scenario, args: &SweepArgs) -> Result<PathBuf> {
    use rayon::prelude::*;
    let designs = paboc_sim::design::design_all(base)?;
    let (k, n) = args.shard;
    let seeds: Vec<u64> = args
        .seeds
        .clone()
        .filter(|s| (s - args.seeds.start) % n == k - 1)
        .collect();
    let progress = std::sync::Mutex::new(paboc_sim::record::Progress::count(
        "sweep",
        "run",
        seeds.len(),
    ));
    let finished = std::sync::atomic::AtomicUsize::new(0);
    let rows: Vec<Result<String>> = seeds
        .par_iter()
        .map(|&seed| {
            let row = sweep_row(base, &designs, seed);
            let k = finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
            if let Ok(mut p) = progress.lock() {
                p.update(k as f64);
            }
            row
        })
        .collect();
    if let Ok(mut p) = progress.lock() {
        p.finish();
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let path = args.out.join(format!(
        "sweep_{}_{}_shard{k}of{n}.csv",
        args.seeds.start, args.seeds.end
    ));
    let mut text = String::from(SWEEP_HEADER);
    text.push('\n');
    for r in rows {
        text.push_str(&r?);
        text.push('\n');
    }
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    Ok(path)
}

/// One sweep row: the proposed protocol on the scenario of `seed`.
fn sweep_row(
    base: &paboc_sim::scenario::Scenario,
    designs: &[paboc_regulator::FollowerDesign],
    seed: u64,
) -> Result<String> {
    use paboc_sim::run::{RunConfig, run};
    let s = sweep_scenario(base, seed);
    let mut cfg = RunConfig::new(paboc_sim::scenario::Protocol::Proposed);
    cfg.trajectory = false;
    let r = run(&s, designs, &cfg)?;
    let f = |v: Option<f64>| v.map_or_else(String::new, |x| format!("{x:e}"));
    let end = r
        .summary
        .final_dist
        .iter()
        .copied()
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
    let st = &r.summary.integrator.stats;
    Ok(format!(
        "{seed},{},{},{},{},{:.6},{},{},{}",
        match &r.summary.status {
            paboc_sim::run::RunStatus::Completed => "completed",
            _ => "stopped",
        },
        r.summary.t_reached,
        st.steps,
        st.rhs_evals,
        r.summary.wall_time_s,
        f(r.max_dist(5.0, 8.0)),
        f(r.max_dist(10.0, 20.0)),
        f(end)
    ))
}

/// Merges sweep shard files into one, rows ordered by seed, duplicates (the
/// same seed twice) rejected.
///
/// # Errors
/// A file is unreadable, has another header, or repeats a seed.
pub fn sweep_merge(inputs: &[PathBuf], out: &Path) -> Result<usize> {
    let mut rows: Vec<(u64, String)> = Vec::new();
    for p in inputs {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("reading {}", p.display()))?;
        let mut lines = text.lines();
        if lines.next() != Some(SWEEP_HEADER) {
            bail!("{}: not a sweep summary (header differs)", p.display());
        }
        for line in lines.filter(|l| !l.trim().is_empty()) {
            let seed: u64 = line
                .split(',')
                .next()
                .unwrap_or_default()
                .parse()
                .with_context(|| format!("{}: bad row {line:?}", p.display()))?;
            rows.push((seed, line.to_owned()));
        }
    }
    rows.sort_by_key(|r| r.0);
    if let Some(w) = rows.windows(2).find(|w| w[0].0 == w[1].0) {
        bail!("seed {} appears twice in the inputs", w[0].0);
    }
    let mut text = String::from(SWEEP_HEADER);
    text.push('\n');
    for (_, r) in &rows {
        text.push_str(r);
        text.push('\n');
    }
    std::fs::write(out, text).with_context(|| format!("writing {}", out.display()))?;
    Ok(rows.len())
}

/// Prints the scaling table of [`paboc_sim::scale`]: the triad bandwidth in
/// this process, then one row per N and path, each measured in a child
/// process (`paboc bench --scale-child ...`) so its peak RSS is its own.
///
/// # Errors
/// A child process fails.
pub fn scale_table(sizes: &[usize]) -> Result<()> {
    let exe = std::env::current_exe().context("locating the paboc executable")?;
    println!();
    paboc_sim::scale::write_table(&mut std::io::stdout(), sizes, |path, n, bw| {
        let out = Command::new(&exe)
            .args(["bench", "--scale-child"])
            .arg(format!("{}:{n}:{bw}", path.as_str()))
            .output()
            .context("starting a scale child process")?;
        if !out.status.success() {
            bail!(
                "scale child (N = {n}, {}) failed: {}",
                path.as_str(),
                String::from_utf8_lossy(&out.stderr).trim()
            );
        }
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    })
}

/// One row of the scaling table, measured in this process (`mem:N:GBps` or
/// `toml:N:GBps`).
///
/// # Errors
/// A malformed specification or a failed measurement.
pub fn scale_child(spec: &str) -> Result<()> {
    let mut it = spec.split(':');
    let path = it
        .next()
        .and_then(paboc_sim::scale::Path::parse)
        .context("scale child: path must be mem or toml")?;
    let n: usize = it
        .next()
        .and_then(|v| v.parse().ok())
        .filter(|&n| n >= 1)
        .context("scale child: N must be a positive integer")?;
    let bw: f64 = it
        .next()
        .and_then(|v| v.parse().ok())
        .filter(|b: &f64| b.is_finite() && *b > 0.0)
        .context("scale child: bandwidth must be positive")?;
    println!("{}", paboc_sim::scale::child_row(path, n, bw)?);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_and_shards_parse_and_reject_bad_input() {
        assert_eq!(parse_seeds("3..7").unwrap(), 3..7);
        assert!(parse_seeds("7..3").is_err());
        assert!(parse_seeds("7").is_err());
        assert_eq!(parse_shard("2/4").unwrap(), (2, 4));
        assert!(parse_shard("0/4").is_err());
        assert!(parse_shard("5/4").is_err());
    }

    #[test]
    fn shards_partition_the_seeds_and_merge_in_order() {
        let dir = std::env::temp_dir().join(format!("paboc-sweep-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = dir.join("a.csv");
        let b = dir.join("b.csv");
        std::fs::write(
            &a,
            format!("{SWEEP_HEADER}\n3,completed,20,1,1,0.1,,,\n1,completed,20,1,1,0.1,,,\n"),
        )
        .unwrap();
        std::fs::write(&b, format!("{SWEEP_HEADER}\n2,completed,20,1,1,0.1,,,\n")).unwrap();
        let out = dir.join("m.csv");
        assert_eq!(sweep_merge(&[a.clone(), b.clone()], &out).unwrap(), 3);
        let seeds: Vec<String> = std::fs::read_to_string(&out)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().to_owned())
            .collect();
        assert_eq!(seeds, ["1", "2", "3"]);
        assert!(
            sweep_merge(&[a.clone(), a], &out).is_err(),
            "duplicate seeds"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn sweep_scenarios_are_deterministic_and_in_range() {
        let base = paboc_sim::scenario::Scenario::paper();
        let s1 = sweep_scenario(&base, 5);
        let s2 = sweep_scenario(&base, 5);
        let s3 = sweep_scenario(&base, 6);
        assert_eq!(format!("{:?}", s1.attacks), format!("{:?}", s2.attacks));
        assert_ne!(format!("{:?}", s1.attacks), format!("{:?}", s3.attacks));
        for f in &s1.followers {
            assert!(f.x0.iter().all(|v| (-2.0..2.0).contains(v)));
        }
    }
}
