//! `paboc sweep` and `paboc sweep-merge`.
//!
//! A sweep shard streams one row per finished seed to its file while it
//! runs (a temporary sibling, flushed after every row) and renames it into
//! place at the end, completed or interrupted, followed by its manifest
//! `<shard>.summary.json` (status, size and SHA-256 of the shard file).
//! Rows are in completion order; `sweep-merge` orders them by seed.
//!
//! The columns after the nine fixed ones are the sampled parameters, named
//! by their override keys ([`crate::sweep_vary`]).
//!
//! `sweep-merge` reads every row strictly: the header (the nine fixed
//! fields, then the parameter columns, the same in every input), as many
//! fields in every row, every number parsed and finite, no parameter empty, the status a known word, the seed inside the
//! shard's range (from the file name `sweep_A_B_shardKofN.csv`), no seed
//! twice, every line ended (a truncated last line has no line end). The
//! first violation is an error naming `file:line`. The output never
//! replaces an input and is written atomically.

use std::collections::HashMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

use anyhow::{Context, Result, bail};
use paboc_sim::record::{AtomicFile, OutputLock, write_manifest};

/// Options of `paboc sweep`.
#[derive(Debug, Clone)]
pub struct SweepArgs {
    /// Seeds `first..end` (end exclusive).
    pub seeds: std::ops::Range<u64>,
    /// Shard K of N (1-based K): seeds with (seed − first) mod N = K − 1.
    pub shard: (u64, u64),
    /// Output directory.
    pub out: PathBuf,
    /// The stop flag (signals).
    pub stop: Arc<AtomicBool>,
    /// Wait for the shard's lock instead of refusing.
    pub wait_lock: bool,
    /// What to vary (empty: the default random attacks and initial states).
    pub vary: Vec<crate::sweep_vary::Vary>,
}

/// What a sweep wrote.
#[derive(Debug, Clone)]
pub struct SweepOutcome {
    /// The shard file.
    pub path: PathBuf,
    /// Rows written (finished seeds).
    pub rows: usize,
    /// Seeds of the shard.
    pub seeds: usize,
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

/// The shard's file stem `sweep_<A>_<B>_shard<K>of<N>`.
fn shard_stem(seeds: &std::ops::Range<u64>, (k, n): (u64, u64)) -> String {
    format!("sweep_{}_{}_shard{k}of{n}", seeds.start, seeds.end)
}

/// The seeds range and shard of a file named `sweep_A_B_shardKofN.csv`.
fn parse_shard_name(path: &Path) -> Option<(std::ops::Range<u64>, u64, u64)> {
    let name = path.file_name()?.to_str()?;
    let rest = name.strip_prefix("sweep_")?.strip_suffix(".csv")?;
    let (a, rest) = rest.split_once('_')?;
    let (b, rest) = rest.split_once("_shard")?;
    let (k, n) = rest.split_once("of")?;
    let (a, b, k, n): (u64, u64, u64, u64) = (
        a.parse().ok()?,
        b.parse().ok()?,
        k.parse().ok()?,
        n.parse().ok()?,
    );
    (a < b && k >= 1 && k <= n).then_some((a..b, k, n))
}

/// One summary row of a finished run, or `None` when the run was
/// interrupted (it did not finish: no row).
fn sweep_row(
    base: &paboc_sim::scenario::Scenario,
    designs: &[paboc_regulator::FollowerDesign],
    args: &SweepArgs,
    seed: u64,
) -> Result<Option<String>> {
    use paboc_sim::run::{RunConfig, RunStatus, run};
    let stop = &args.stop;
    let sample = crate::sweep_vary::sample(base, &args.vary, seed, seed - args.seeds.start)?;
    let s = &sample.scenario;
    // Varied keys may change the plants or gains: design per seed then.
    let own;
    let designs = if args.vary.is_empty() {
        designs
    } else {
        own = paboc_sim::design::design_all(s).with_context(|| format!("seed {seed}"))?;
        &own
    };
    let mut cfg = RunConfig::new(paboc_sim::scenario::Protocol::Proposed);
    cfg.trajectory = false;
    cfg.stop = Some(Arc::clone(stop));
    let r = run(s, designs, &cfg)?;
    if r.summary.status == RunStatus::Interrupted {
        return Ok(None);
    }
    let f = |v: Option<f64>| v.map_or_else(String::new, |x| format!("{x:e}"));
    let end = r
        .summary
        .final_dist
        .iter()
        .copied()
        .fold(None, |a: Option<f64>, b| Some(a.map_or(b, |a| a.max(b))));
    let st = &r.summary.integrator.stats;
    let params: String = sample.values.iter().map(|(_, v)| format!(",{v}")).collect();
    Ok(Some(format!(
        "{seed},{},{},{},{},{:.6},{},{},{}{params}",
        match &r.summary.status {
            RunStatus::Completed => "completed",
            _ => "stopped",
        },
        r.summary.t_reached,
        st.steps,
        st.rhs_evals,
        r.summary.wall_time_s,
        f(r.max_dist(5.0, 8.0)),
        f(r.max_dist(10.0, 20.0)),
        f(end)
    )))
}

/// Runs the proposed protocol for every seed of the shard in parallel
/// (rayon), streaming one summary row per finished run to
/// `<out>/sweep_<A>_<B>_shard<K>of<N>.csv` (rows in completion order), then
/// writes the shard's manifest. On a stop request the seeds not yet
/// finished are skipped and the file is completed with the rows so far
/// (manifest status `interrupted`).
///
/// # Errors
/// The shard is locked by another process, design or set-up failures, I/O.
pub fn sweep(base: &paboc_sim::scenario::Scenario, args: &SweepArgs) -> Result<SweepOutcome> {
    use rayon::prelude::*;
    let designs = paboc_sim::design::design_all(base)?;
    let (k, n) = args.shard;
    let seeds: Vec<u64> = args
        .seeds
        .clone()
        .filter(|s| (s - args.seeds.start) % n == k - 1)
        .collect();
    let stem = shard_stem(&args.seeds, args.shard);
    let command: Vec<String> = std::env::args().collect();
    // One lock per shard: the shards of a job array share the directory.
    let _lock = OutputLock::acquire_file(
        &args.out.join(format!(".{stem}.lock")),
        &command.join(" "),
        args.wait_lock.then_some(args.stop.as_ref()),
    )?;
    // The parameter columns, and every sampled value the first grid points
    // (at most 64) give checked before any run: a bad key or value is an
    // error now, not after hours.
    let mut columns = String::new();
    let grid = crate::sweep_vary::grid_size(&args.vary).clamp(1, 64);
    for (index, seed) in args
        .seeds
        .clone()
        .enumerate()
        .take(usize::try_from(grid).unwrap_or(64))
    {
        let s = crate::sweep_vary::sample(base, &args.vary, seed, index as u64)?;
        if index == 0 {
            columns = s.values.iter().map(|(k, _)| format!(",{k}")).collect();
        }
    }
    let path = args.out.join(format!("{stem}.csv"));
    let mut file = AtomicFile::create(&path)?;
    writeln!(file, "{SWEEP_HEADER}{columns}")
        .with_context(|| format!("writing {}", path.display()))?;
    let file = Mutex::new(file);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let failed = AtomicBool::new(false);
    let rows = std::sync::atomic::AtomicUsize::new(0);
    // "seed k / n" on stderr (a terminal, or any stderr with --progress).
    let progress = Mutex::new(paboc_sim::record::Progress::count(
        format!("sweep shard {k}/{n}"),
        "seed",
        seeds.len(),
    ));
    seeds.par_iter().for_each(|&seed| {
        if args.stop.load(Ordering::Relaxed) || failed.load(Ordering::Relaxed) {
            return;
        }
        let r = sweep_row(base, &designs, args, seed).and_then(|row| {
            let Some(row) = row else { return Ok(()) };
            let mut f = file
                .lock()
                .map_err(|_| anyhow::anyhow!("a sweep thread panicked"))?;
            writeln!(f, "{row}")
                .and_then(|()| f.flush())
                .with_context(|| format!("writing {}", path.display()))?;
            let done = rows.fetch_add(1, Ordering::Relaxed) + 1;
            if let Ok(mut p) = progress.lock() {
                p.update(done as f64);
            }
            Ok(())
        });
        if let Err(e) = r {
            failed.store(true, Ordering::Relaxed);
            if let Ok(mut g) = failure.lock() {
                g.get_or_insert(e.context(format!("seed {seed}")));
            }
        }
    });
    if let Ok(mut p) = progress.into_inner() {
        p.finish();
    }
    if let Some(e) = failure.into_inner().ok().flatten() {
        return Err(e); // the temporary file is removed with `file`
    }
    let file = file
        .into_inner()
        .map_err(|_| anyhow::anyhow!("a sweep thread panicked"))?;
    file.commit()?;
    let status = if args.stop.load(Ordering::Relaxed) {
        "interrupted"
    } else {
        "completed"
    };
    write_manifest(
        &args.out.join(format!("{stem}.summary.json")),
        &path,
        "sweep",
        status,
    )?;
    Ok(SweepOutcome {
        path,
        rows: rows.into_inner(),
        seeds: seeds.len(),
    })
}

/// Checks one data row of a sweep file; `Err(reason)` names the field.
fn check_row(
    header: &str,
    line: &str,
    range: Option<&(std::ops::Range<u64>, u64, u64)>,
) -> Result<u64, String> {
    let fields: Vec<&str> = line.split(',').collect();
    let names: Vec<&str> = header.split(',').collect();
    if fields.len() != names.len() {
        return Err(format!(
            "{} fields, the header has {}",
            fields.len(),
            names.len()
        ));
    }
    let seed: u64 = fields[0]
        .parse()
        .map_err(|_| format!("seed {:?} is not an unsigned integer", fields[0]))?;
    if let Some((r, k, n)) = range
        && (!r.contains(&seed) || (seed - r.start) % n != k - 1)
    {
        return Err(format!(
            "seed {seed} is not in shard {k}/{n} of seeds {}..{} (from the file name)",
            r.start, r.end
        ));
    }
    if !matches!(fields[1], "completed" | "stopped") {
        return Err(format!(
            "status {:?} is neither completed nor stopped",
            fields[1]
        ));
    }
    for c in [3, 4] {
        fields[c]
            .parse::<u64>()
            .map_err(|_| format!("{} {:?} is not an unsigned integer", names[c], fields[c]))?;
    }
    for c in [2, 5, 6, 7, 8] {
        // The distances are empty when no row fell in their window.
        if c >= 6 && fields[c].is_empty() {
            continue;
        }
        let v: f64 = fields[c]
            .parse()
            .map_err(|_| format!("{} {:?} is not a number", names[c], fields[c]))?;
        if !v.is_finite() || v < 0.0 {
            return Err(format!(
                "{} = {} is not finite and non-negative",
                names[c], fields[c]
            ));
        }
    }
    let fixed = SWEEP_HEADER.split(',').count();
    if let Some(c) = (fixed..fields.len()).find(|&c| fields[c].trim().is_empty()) {
        return Err(format!("parameter {} is empty", names[c]));
    }
    Ok(seed)
}

/// The identity of an existing file (device and inode on Unix, the
/// canonical path elsewhere), or of the file `p` would create.
fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| {
        p.canonicalize().ok().or_else(|| {
            let parent = p.parent().filter(|d| !d.as_os_str().is_empty())?;
            Some(parent.canonicalize().ok()?.join(p.file_name()?))
        })
    };
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt as _;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b))
            && x.dev() == y.dev()
            && x.ino() == y.ino()
        {
            return true;
        }
    }
    matches!((canon(a), canon(b)), (Some(x), Some(y)) if x == y)
}

/// One checked row of a shard file: seed, line number, text.
pub type ShardRow = (u64, usize, String);

/// The header and the rows `(seed, line number, text)` of the shard file
/// `p` with content `bytes`, each checked (see the module docs).
///
/// # Errors
/// The first violation, naming `file:line`.
pub fn read_shard(p: &Path, bytes: &[u8]) -> Result<(String, Vec<ShardRow>)> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        let line = bytes[..at].iter().filter(|&&b| b == b'\n').count() + 1;
        anyhow::anyhow!(
            "{}:{line}: invalid UTF-8 at byte offset {at}: not a sweep file",
            p.display()
        )
    })?;
    let range = parse_shard_name(p);
    let n_lines = text.lines().count();
    if !text.is_empty() && !text.ends_with('\n') {
        bail!(
            "{}:{n_lines}: the last line has no line end: the file is truncated",
            p.display()
        );
    }
    let mut lines = text.lines();
    let header = lines.next().unwrap_or_default();
    let params = header.strip_prefix(SWEEP_HEADER);
    if !params.is_some_and(|rest| rest.is_empty() || (rest.starts_with(',') && rest.len() > 1)) {
        bail!(
            "{}:1: not a sweep summary (the header does not start with {SWEEP_HEADER:?})",
            p.display()
        );
    }
    let mut rows = Vec::new();
    for (k, line) in lines.enumerate() {
        let seed = check_row(header, line, range.as_ref())
            .map_err(|why| anyhow::anyhow!("{}:{}: {why}", p.display(), k + 2))?;
        rows.push((seed, k + 2, line.to_owned()));
    }
    Ok((header.to_owned(), rows))
}

/// Merges sweep shard files into one, rows ordered by seed, after checking
/// every row (see the module docs).
///
/// # Errors
/// `--out` is one of the inputs; an input is unreadable or corrupt (naming
/// `file:line` and what is wrong); a seed appears twice (naming both
/// places); the output cannot be written.
pub fn sweep_merge(inputs: &[PathBuf], out: &Path) -> Result<usize> {
    if let Some(p) = inputs.iter().find(|p| same_file(p, out)) {
        bail!(
            "--out {} is the input {}: refusing to overwrite an input",
            out.display(),
            p.display()
        );
    }
    let mut rows: Vec<(u64, String)> = Vec::new();
    let mut seen: HashMap<u64, String> = HashMap::new();
    let mut header: Option<(String, &Path)> = None;
    for p in inputs {
        let bytes = std::fs::read(p).with_context(|| format!("reading {}", p.display()))?;
        let (h, shard_rows) = read_shard(p, &bytes)?;
        match &header {
            Some((first, from)) if *first != h => bail!(
                "{}:1: the header differs from {}'s (the shards sampled different parameters)",
                p.display(),
                from.display()
            ),
            Some(_) => {}
            None => header = Some((h, p.as_path())),
        }
        for (seed, line_no, line) in shard_rows {
            let at = format!("{}:{line_no}", p.display());
            if let Some(first) = seen.insert(seed, at.clone()) {
                bail!("{at}: seed {seed} appears twice (first at {first})");
            }
            rows.push((seed, line));
        }
    }
    rows.sort_by_key(|r| r.0);
    let mut text = header.map_or_else(|| SWEEP_HEADER.to_owned(), |(h, _)| h);
    text.push('\n');
    for (_, r) in &rows {
        text.push_str(r);
        text.push('\n');
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    paboc_sim::record::atomic_write(out, text.as_bytes())
        .with_context(|| format!("writing {}", out.display()))?;
    Ok(rows.len())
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
    fn parameter_columns_merge_and_must_agree_across_shards() {
        let dir = std::env::temp_dir().join(format!("paboc-sweep-par-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (a, b, c) = (dir.join("a.csv"), dir.join("b.csv"), dir.join("c.csv"));
        let h = format!("{SWEEP_HEADER},gains.q");
        std::fs::write(&a, format!("{h}\n1,completed,20,1,1,0.1,,,,2.0\n")).unwrap();
        std::fs::write(&b, format!("{h}\n0,completed,20,1,1,0.1,,,,1.0\n")).unwrap();
        let out = dir.join("m.csv");
        assert_eq!(sweep_merge(&[a.clone(), b], &out).unwrap(), 2);
        let text = std::fs::read_to_string(&out).unwrap();
        assert_eq!(
            text,
            format!("{h}\n0,completed,20,1,1,0.1,,,,1.0\n1,completed,20,1,1,0.1,,,,2.0\n")
        );
        // Another parameter set: refused, naming both files.
        std::fs::write(
            &c,
            format!("{SWEEP_HEADER},gains.alpha\n2,completed,20,1,1,0.1,,,,1.0\n"),
        )
        .unwrap();
        let e = sweep_merge(&[a.clone(), c.clone()], &out)
            .unwrap_err()
            .to_string();
        assert!(e.contains("c.csv:1") && e.contains("a.csv"), "{e}");
        // An empty parameter, or a header that only starts like ours.
        std::fs::write(&c, format!("{h}\n2,completed,20,1,1,0.1,,,,\n")).unwrap();
        let e = sweep_merge(std::slice::from_ref(&c), &out)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("c.csv:2") && e.contains("gains.q is empty"),
            "{e}"
        );
        std::fs::write(&c, format!("{SWEEP_HEADER}x\n")).unwrap();
        let e = sweep_merge(&[c], &out).unwrap_err().to_string();
        assert!(e.contains("not a sweep summary"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn sweep_scenarios_are_deterministic_and_in_range() {
        let base = paboc_sim::scenario::Scenario::paper();
        let s1 = crate::sweep_vary::default_sample(&base, 5).scenario;
        let s2 = crate::sweep_vary::default_sample(&base, 5).scenario;
        let s3 = crate::sweep_vary::default_sample(&base, 6).scenario;
        assert_eq!(format!("{:?}", s1.attacks), format!("{:?}", s2.attacks));
        assert_ne!(format!("{:?}", s1.attacks), format!("{:?}", s3.attacks));
        for f in &s1.followers {
            assert!(f.x0.iter().all(|v| (-2.0..2.0).contains(v)));
        }
    }

    #[test]
    fn corrupt_rows_are_refused_naming_the_file_and_line() {
        let dir = std::env::temp_dir().join(format!("paboc-merge-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = "1,completed,20,10,40,0.1,1e-3,2e-4,1e-5";
        let cases: &[(&str, &str)] = &[
            ("1,completed,20,10,40,0.1,1e-3,2e-4\n", "8 fields"),
            ("1,completed,20,10,40,0.1,1e-3,2e-4,1e-5,7\n", "10 fields"),
            ("1,completed,20,10,40,0.1,abc,2e-4,1e-5\n", "max_dist_5_8"),
            ("1,completed,20,10,40,0.1,NaN,2e-4,1e-5\n", "not finite"),
            ("1,completed,20,10,40,0.1,inf,2e-4,1e-5\n", "not finite"),
            (
                "1,completed,2\u{0}0,10,40,0.1,1e-3,2e-4,1e-5\n",
                "t_reached",
            ),
            ("1,done,20,10,40,0.1,1e-3,2e-4,1e-5\n", "status"),
            ("x,completed,20,10,40,0.1,1e-3,2e-4,1e-5\n", "seed"),
            ("1,completed,20,1.5,40,0.1,1e-3,2e-4,1e-5\n", "steps"),
            ("1,completed,20,10,40,0.1,1e-3,2e-4,1.2e-\n", "max_dist_end"),
            ("1,completed,20,10,40,0.1,1e-3,2e-4,1.2", "truncated"),
            ("\n", "1 fields"),
        ];
        for (k, (row, why)) in cases.iter().enumerate() {
            let p = dir.join(format!("bad{k}.csv"));
            std::fs::write(&p, format!("{SWEEP_HEADER}\n2,{}\n{row}", &good[2..])).unwrap();
            let e = sweep_merge(std::slice::from_ref(&p), &dir.join("m.csv"))
                .unwrap_err()
                .to_string();
            assert!(e.contains(&format!("bad{k}.csv:3")), "{row:?}: {e}");
            assert!(e.contains(why), "{row:?}: {e}");
        }
        // Seeds outside the shard named by the file.
        let p = dir.join("sweep_0_10_shard2of3.csv");
        std::fs::write(
            &p,
            format!("{SWEEP_HEADER}\n1,{}\n3,{}\n", &good[2..], &good[2..]),
        )
        .unwrap();
        let e = sweep_merge(std::slice::from_ref(&p), &dir.join("m.csv"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("sweep_0_10_shard2of3.csv:3") && e.contains("seed 3"),
            "{e}"
        );
        // Another header, invalid UTF-8.
        let p = dir.join("hdr.csv");
        std::fs::write(&p, "seed,status\n1,completed\n").unwrap();
        let e = sweep_merge(std::slice::from_ref(&p), &dir.join("m.csv")).unwrap_err();
        assert!(e.to_string().contains("hdr.csv:1"), "{e}");
        let p = dir.join("utf.csv");
        let mut b = format!("{SWEEP_HEADER}\n1,").into_bytes();
        b.extend_from_slice(&[0xff, 0xfe, b'\n']);
        std::fs::write(&p, b).unwrap();
        let e = sweep_merge(std::slice::from_ref(&p), &dir.join("m.csv")).unwrap_err();
        assert!(
            e.to_string().contains(&format!(
                "utf.csv:2: invalid UTF-8 at byte offset {}",
                SWEEP_HEADER.len() + 3
            )),
            "{e}"
        );
        assert!(
            !dir.join("m.csv").exists(),
            "nothing merged from corrupt input"
        );
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn the_output_never_replaces_an_input() {
        let dir = std::env::temp_dir().join(format!("paboc-merge-self-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let a = dir.join("a.csv");
        let body = format!("{SWEEP_HEADER}\n1,completed,20,1,1,0.1,,,\n");
        std::fs::write(&a, &body).unwrap();
        let e = sweep_merge(std::slice::from_ref(&a), &a).unwrap_err();
        assert!(e.to_string().contains("refusing to overwrite"), "{e}");
        // Also through another spelling of the same path.
        let other = dir.join(".").join("a.csv");
        assert!(sweep_merge(std::slice::from_ref(&a), &other).is_err());
        assert_eq!(std::fs::read_to_string(&a).unwrap(), body);
        let _ = std::fs::remove_dir_all(&dir);
    }

    /// Random corruptions of a valid shard (seeded): every accepted input has
    /// only rows that pass the row check again, with finite numbers, and the
    /// parser never panics. `PABOC_FUZZ_ITERS` sets the count (default
    /// 20 000; docs/hardening.md records a run of 10⁶).
    #[test]
    fn random_corruptions_never_panic_and_accepted_rows_are_valid() {
        let iters: u64 = std::env::var("PABOC_FUZZ_ITERS")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(20_000);
        let mut rng = paboc_sim::generate::SplitMix64::new(0x5eed_0013);
        let path = Path::new("sweep_0_40_shard1of2.csv");
        let mut good = format!("{SWEEP_HEADER}\n");
        for seed in (0..40).step_by(2) {
            good.push_str(&format!(
                "{seed},completed,20,{},{},0.{seed:03},1.5e-{},2.25e-5,{}\n",
                100 + seed,
                400 + seed,
                seed % 9 + 1,
                if seed % 3 == 0 {
                    String::new()
                } else {
                    format!("{seed}e-7")
                }
            ));
        }
        assert_eq!(read_shard(path, good.as_bytes()).unwrap().1.len(), 20);
        let alphabet = b"0123456789,.-+eE\n\0\xffNaninf completed stopped";
        let (mut accepted, mut rejected) = (0u64, 0u64);
        let start = std::time::Instant::now();
        for _ in 0..iters {
            let mut b = good.clone().into_bytes();
            for _ in 0..1 + (rng.next_u64() % 3) {
                let at = (rng.next_u64() as usize) % b.len();
                match rng.next_u64() % 4 {
                    0 => b.truncate(at),
                    1 => b[at] = alphabet[(rng.next_u64() as usize) % alphabet.len()],
                    2 => b.insert(at, alphabet[(rng.next_u64() as usize) % alphabet.len()]),
                    _ => {
                        b.remove(at);
                    }
                }
                if b.is_empty() {
                    break;
                }
            }
            match read_shard(path, &b) {
                Ok((_, rows)) => {
                    accepted += 1;
                    for (_, _, line) in rows {
                        let range = parse_shard_name(path);
                        assert!(
                            check_row(SWEEP_HEADER, &line, range.as_ref()).is_ok(),
                            "{line:?}"
                        );
                        for f in line.split(',').skip(2) {
                            if let Ok(v) = f.parse::<f64>() {
                                assert!(v.is_finite(), "{line:?}");
                            }
                        }
                    }
                }
                Err(e) => {
                    rejected += 1;
                    assert!(
                        e.to_string().starts_with("sweep_0_40_shard1of2.csv:"),
                        "{e}"
                    );
                }
            }
        }
        eprintln!(
            "sweep-merge input driver: {iters} inputs ({accepted} accepted, {rejected} rejected) in {:.1} s",
            start.elapsed().as_secs_f64()
        );
    }

    #[test]
    fn shard_names_parse() {
        assert_eq!(
            parse_shard_name(Path::new("x/sweep_0_200_shard2of4.csv")),
            Some((0..200, 2, 4))
        );
        assert_eq!(parse_shard_name(Path::new("a.csv")), None);
        assert_eq!(parse_shard_name(Path::new("sweep_5_1_shard1of1.csv")), None);
    }
}
