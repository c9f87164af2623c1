//! The scaling table of issue 7: one closed-loop RHS evaluation on generated
//! scenarios ([`crate::generate`], seed 1) at N = 10³, 10⁴, 10⁵, proposed
//! protocol, t = 12 s (attacks active), a new t every call (no per-t cache
//! hits). Printed by `paboc bench --scale` and by
//! `cargo bench -p paboc-sim --bench scale`.
//!
//! Every measurement runs in its own child process (the caller re-executes
//! itself and calls [`child_row`]), so each peak RSS (VmHWM from
//! /proc/self/status) belongs to one path and one N only:
//!
//! - **in memory** ([`Path::Memory`]): [`crate::generate::generated_scenario`]
//!   and [`ClosedLoop::from_scenario`] (one design per distinct follower
//!   type); RHS timings on one thread and on rayon's threads;
//! - **TOML** ([`Path::Toml`]): `generate_scenario` → `Scenario::from_toml_str`
//!   → `ClosedLoop::from_scenario`, i.e. what `paboc run` on a generated file
//!   does; build times and peak RSS only.
//!
//! The bandwidth bound is [`ClosedLoop::rhs_traffic_bytes`] (every array the
//! kernel touches, writes counted twice) over the better of a STREAM-like
//! triad on one thread and on all threads ([`triad_bandwidth`]). Linux only
//! for the memory columns (they read /proc; elsewhere they print 0).
//!
//! References: J. D. McCalpin, "Memory bandwidth and machine balance in
//! current high performance computers", IEEE TCCA Newsletter (1995) (STREAM
//! triad).

use std::hint::black_box;
use std::time::Instant;

use crate::SimError;
use crate::closed_loop::ClosedLoop;
use crate::generate::{generate_scenario, generated_scenario};
use crate::integrate::OdeSystem;
use crate::scenario::{Protocol, Scenario};

/// Which construction path a child measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    /// `generated_scenario` + `ClosedLoop::from_scenario`, then RHS timings.
    Memory,
    /// Generated text, parsed, then `ClosedLoop::from_scenario` (no timings).
    Toml,
}

impl Path {
    /// `"mem"` or `"toml"` (the child-process argument).
    #[must_use]
    pub fn as_str(self) -> &'static str {
        match self {
            Path::Memory => "mem",
            Path::Toml => "toml",
        }
    }

    /// Parses [`Path::as_str`].
    #[must_use]
    pub fn parse(s: &str) -> Option<Path> {
        match s {
            "mem" => Some(Path::Memory),
            "toml" => Some(Path::Toml),
            _ => None,
        }
    }
}

/// The default sizes: 10³, 10⁴, 10⁵.
pub const DEFAULT_SIZES: [usize; 3] = [1_000, 10_000, 100_000];

fn proc_status_kib(key: &str) -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with(key))?
                .split_whitespace()
                .nth(1)?
                .parse()
                .ok()
        })
        .unwrap_or(0.0)
}

/// CPU time of this process so far (user + system, s), from /proc/self/stat
/// (clock ticks of 10 ms): unlike wall time it does not grow while other
/// processes hold the cores.
fn cpu_seconds() -> f64 {
    let s = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let rest = s.rsplit(')').next().unwrap_or("");
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |k: usize| f.get(k).and_then(|v| v.parse::<f64>().ok()).unwrap_or(0.0);
    // Fields after the command: state is 0, utime is 11, stime is 12.
    (tick(11) + tick(12)) / 100.0
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// STREAM-like triad a = b + s·c over 3 × 64 MiB on `threads` threads
/// (contiguous chunks per thread), in GB/s counting 3 arrays of traffic as
/// STREAM does (no write-allocate), best of 5.
///
/// # Errors
/// [`SimError::Study`] if the thread pool cannot be built.
pub fn triad_bandwidth(threads: usize) -> Result<f64, SimError> {
    use rayon::prelude::*;
    let n = 1 << 23;
    let b = vec![1.0_f64; n];
    let c = vec![2.0_f64; n];
    let mut a = vec![0.0_f64; n];
    let chunk = n.div_ceil(threads.max(1));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()
        .map_err(|e| SimError::Study {
            study: "scale",
            message: format!("thread pool: {e}"),
        })?;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        pool.install(|| {
            a.par_chunks_mut(chunk)
                .zip(b.par_chunks(chunk))
                .zip(c.par_chunks(chunk))
                .for_each(|((a, b), c)| {
                    for ((a, &b), &c) in a.iter_mut().zip(b).zip(c) {
                        *a = b + 3.0 * c;
                    }
                });
        });
        black_box(&a);
        best = best.min(t.elapsed().as_secs_f64());
    }
    Ok(3.0 * 8.0 * n as f64 / best / 1e9)
}

/// Time per RHS (ns), median of 7 batches with a new t per call.
fn time_rhs(model: &mut ClosedLoop, y: &[f64], dy: &mut [f64], n: usize) -> Result<f64, SimError> {
    let reps = (2_000_000 / n.max(1)).clamp(5, 2000);
    let mut t = 12.0;
    let mut samples = Vec::new();
    for _ in 0..7 {
        let start = Instant::now();
        for _ in 0..reps {
            t += 1e-9;
            model.rhs(black_box(t), black_box(y), dy)?;
        }
        black_box(&dy);
        samples.push(start.elapsed().as_secs_f64() * 1e9 / reps as f64);
    }
    Ok(median(samples))
}

/// A state with attacks, masks and coupling active.
fn state(model: &ClosedLoop) -> Vec<f64> {
    let lay = model.layout().clone();
    let mut y = model.initial_state().to_vec();
    for (k, v) in y.iter_mut().enumerate() {
        if k >= lay.zeta && k < lay.leaders {
            *v = 0.1 * ((k % 7) as f64 - 3.0);
        }
    }
    for i in 0..lay.n_followers {
        y[lay.theta + i] = 1.0;
    }
    y
}

/// Header line of the in-memory table (matches [`child_row`] for [`Path::Memory`]).
#[must_use]
pub fn memory_header() -> String {
    format!(
        "{:>7} {:>7} {:>7} {:>11} {:>8} {:>5} {:>11} {:>8} {:>7} {:>7} {:>10} {:>7} {:>7} {:>7} {:>7}",
        "N",
        "gen[s]",
        "build",
        "rhs 1T[ns]",
        "ns/foll",
        "cpu",
        "rhs par[ns]",
        "ns/foll",
        "speedup",
        "B/foll",
        "bound[ns]",
        "ratio",
        "scn B/f",
        "CL B/f",
        "peak/f"
    )
}

/// Header line of the TOML table (matches [`child_row`] for [`Path::Toml`]).
#[must_use]
pub fn toml_header() -> String {
    format!(
        "{:>7} {:>9} {:>9} {:>9} {:>11} {:>11} {:>12}",
        "N", "text [s]", "parse[s]", "build[s]", "scn B/foll", "CL B/foll", "peak B/foll"
    )
}

/// Legend printed under the tables.
pub const LEGEND: &str = "(cpu: CPU time / wall time of the 1-thread timing, < 1 when other \
processes held the core; B/f: bytes per follower; scn and CL: VmRSS growth while building the \
scenario and the closed loop; peak: VmHWM of that child process, whole process; ratio: the \
faster of the two RHS timings over the bound)";

/// Writes the whole table to `out`: the triad bandwidths (measured here),
/// then the in-memory rows and the TOML rows for every N in `sizes`, each
/// line produced by `row(path, n, bandwidth_gbs)` — which should run
/// [`child_row`] in a fresh child process (so that each peak RSS is its
/// own) and return its line — and the legend. Shared by `paboc bench
/// --scale` and `cargo bench --bench scale`.
///
/// # Errors
/// The thread pool of the triad, `row`'s errors, writing to `out`.
pub fn write_table<E>(
    out: &mut impl std::io::Write,
    sizes: &[usize],
    mut row: impl FnMut(Path, usize, f64) -> Result<String, E>,
) -> Result<(), E>
where
    E: From<SimError> + From<std::io::Error>,
{
    let threads = rayon::current_num_threads();
    let bw1 = triad_bandwidth(1)?;
    let bwp = triad_bandwidth(threads)?;
    let bw = bw1.max(bwp);
    writeln!(
        out,
        "scaling (generated scenarios, seed 1, proposed protocol, one RHS at a new t; \
         {threads} rayon threads)\nmemory bandwidth (triad, 3 x 64 MiB, best of 5): \
         {bw1:.2} GB/s on 1 thread, {bwp:.2} GB/s on {threads}; bound uses {bw:.2} GB/s"
    )?;
    for (path, title, header) in [
        (
            Path::Memory,
            "in memory (generated_scenario + ClosedLoop::from_scenario):",
            memory_header(),
        ),
        (
            Path::Toml,
            "TOML path (generated text -> Scenario::from_toml_str -> from_scenario):",
            toml_header(),
        ),
    ] {
        writeln!(out, "\n{title}\n{header}")?;
        for &n in sizes {
            let line = row(path, n, bw)?;
            writeln!(out, "{}", line.trim_end())?;
            out.flush()?;
        }
    }
    writeln!(out, "\n{LEGEND}")?;
    Ok(())
}

/// One table row, measured in the calling process (call it in a fresh child
/// process: the memory columns are the process's own). `bandwidth_gbs` is
/// the bound's bandwidth in GB/s (from the parent's [`triad_bandwidth`]).
///
/// # Errors
/// Scenario, graph or closed-loop construction errors; an RHS error.
pub fn child_row(path: Path, n: usize, bandwidth_gbs: f64) -> Result<String, SimError> {
    let rss0 = proc_status_kib("VmRSS:");
    let t0 = Instant::now();
    let (scenario, t_text, t_parse) = match path {
        Path::Memory => {
            let s = generated_scenario(n, 1, "generated.toml")?;
            (s, 0.0, t0.elapsed().as_secs_f64())
        }
        Path::Toml => {
            let text = generate_scenario(n, 1);
            let t_text = t0.elapsed().as_secs_f64();
            let t1 = Instant::now();
            let s = Scenario::from_toml_str(&text, "generated.toml")?;
            let t_parse = t1.elapsed().as_secs_f64();
            drop(text);
            (s, t_text, t_parse)
        }
    };
    let rss_scn = proc_status_kib("VmRSS:");
    let t2 = Instant::now();
    let mut model = ClosedLoop::from_scenario(&scenario, Protocol::Proposed)?;
    let t_build = t2.elapsed().as_secs_f64();
    let rss_cl = proc_status_kib("VmRSS:");
    let nf = n.max(1) as f64;
    let per = |kib: f64| kib * 1024.0 / nf;
    if path == Path::Toml {
        return Ok(format!(
            "{:>7} {:>9.3} {:>9.3} {:>9.3} {:>11.0} {:>11.0} {:>12.0}",
            n,
            t_text,
            t_parse,
            t_build,
            per(rss_scn - rss0),
            per(rss_cl - rss_scn),
            per(proc_status_kib("VmHWM:"))
        ));
    }
    let y = state(&model);
    let mut dy = vec![0.0; y.len()];
    model.set_parallel(false);
    let c0 = cpu_seconds();
    let w0 = Instant::now();
    let serial = time_rhs(&mut model, &y, &mut dy, n)?;
    // CPU share of the serial timing (1.0 on an idle machine).
    let share = (cpu_seconds() - c0) / w0.elapsed().as_secs_f64();
    model.set_parallel(true);
    let par = time_rhs(&mut model, &y, &mut dy, n)?;
    let bytes = model.rhs_traffic_bytes() as f64;
    let bound_ns = bytes / bandwidth_gbs;
    Ok(format!(
        "{:>7} {:>7.3} {:>7.3} {:>11.0} {:>8.1} {:>5.2} {:>11.0} {:>8.1} {:>6.2}x {:>7.0} {:>10.0} {:>6.2}x {:>7.0} {:>7.0} {:>7.0}",
        n,
        t_parse,
        t_build,
        serial,
        serial / nf,
        share,
        par,
        par / nf,
        serial / par,
        bytes / nf,
        bound_ns,
        par.min(serial) / bound_ns,
        per(rss_scn - rss0),
        per(rss_cl - rss_scn),
        per(proc_status_kib("VmHWM:"))
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row is 15 (in memory) or 7 (TOML) numeric fields, every one finite
    /// and the timings positive.
    #[test]
    fn rows_are_complete_and_numeric() {
        for (path, fields) in [(Path::Memory, 15), (Path::Toml, 7)] {
            let row = child_row(path, 40, 10.0).unwrap();
            let v: Vec<f64> = row
                .split_whitespace()
                .map(|f| f.trim_end_matches('x').parse::<f64>().unwrap())
                .collect();
            assert_eq!(v.len(), fields, "{row}");
            assert!(v.iter().all(|x| x.is_finite()), "{row}");
            assert_eq!(v[0], 40.0);
            if path == Path::Memory {
                assert!(v[3] > 0.0 && v[6] > 0.0, "{row}");
            }
            assert_eq!(Path::parse(path.as_str()), Some(path));
        }
        assert_eq!(Path::parse("other"), None);
    }
}
