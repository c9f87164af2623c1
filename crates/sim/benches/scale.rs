//! Scaling of one closed-loop RHS evaluation with the number of followers
//! (issue 7): generated scenarios (`paboc generate`, seed 1) at N = 10³,
//! 10⁴, 10⁵ (override with `PABOC_SCALE_NS=1000,10000`), proposed protocol,
//! t = 12 s (attacks active), a new t every call (no per-t cache hits).
//!
//! Every measurement runs in its own child process (this binary re-executed
//! with `PABOC_SCALE_CHILD`), so each peak RSS (VmHWM from /proc/self/status)
//! belongs to one path and one N only:
//!
//! - **in memory**: `generate::generated_scenario` (the same scenario as
//!   parsing `paboc generate`'s text, without the text) and
//!   `ClosedLoop::from_scenario` (one design per distinct follower type);
//!   RHS timings on one thread and on rayon's threads;
//! - **TOML**: `generate_scenario` → `Scenario::from_toml_str` →
//!   `ClosedLoop::from_scenario`, i.e. what `paboc run` on a generated file
//!   does; build times and peak RSS only.
//!
//! The bandwidth bound is `ClosedLoop::rhs_traffic_bytes()` (every array the
//! kernel touches, writes counted twice) over the better of a STREAM-like
//! triad on one thread and on all threads.
//!
//! Run with `cargo bench -p paboc-sim --bench scale`.

use std::hint::black_box;
use std::process::Command;
use std::time::Instant;

use paboc_sim::closed_loop::ClosedLoop;
use paboc_sim::generate::{generate_scenario, generated_scenario};
use paboc_sim::integrate::OdeSystem;
use paboc_sim::scenario::{Protocol, Scenario};

fn proc_status_kib(key: &str) -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    s.lines()
        .find(|l| l.starts_with(key))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()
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
    v[v.len() / 2]
}

/// STREAM-like triad a = b + s·c over 3 × 64 MiB, on `threads` threads
/// (contiguous thirds per thread); GB/s counting 3 arrays of traffic, as
/// STREAM does (no write-allocate), best of 5.
fn triad_bandwidth(threads: usize) -> f64 {
    use rayon::prelude::*;
    let n = 1 << 23;
    let b = vec![1.0_f64; n];
    let c = vec![2.0_f64; n];
    let mut a = vec![0.0_f64; n];
    let chunk = n.div_ceil(threads);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("thread pool");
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
    3.0 * 8.0 * n as f64 / best / 1e9
}

/// Time per RHS (ns), median of 7 batches with a new t per call.
fn time_rhs(model: &mut ClosedLoop, y: &[f64], dy: &mut [f64], n: usize) -> f64 {
    let reps = (2_000_000 / n).clamp(5, 2000);
    let mut t = 12.0;
    let mut samples = Vec::new();
    for _ in 0..7 {
        let start = Instant::now();
        for _ in 0..reps {
            t += 1e-9;
            model
                .rhs(black_box(t), black_box(y), dy)
                .expect("finite rhs");
        }
        black_box(&dy);
        samples.push(start.elapsed().as_secs_f64() * 1e9 / reps as f64);
    }
    median(samples)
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

fn child(mode: &str, n: usize, bw: f64) {
    let rss0 = proc_status_kib("VmRSS:").unwrap_or(0.0);
    let t0 = Instant::now();
    let (scenario, t_text, t_parse) = if mode == "mem" {
        let s = generated_scenario(n, 1, "generated.toml").expect("generate");
        (s, 0.0, t0.elapsed().as_secs_f64())
    } else {
        let text = generate_scenario(n, 1);
        let t_text = t0.elapsed().as_secs_f64();
        let t1 = Instant::now();
        let s = Scenario::from_toml_str(&text, "generated.toml").expect("parse");
        let t_parse = t1.elapsed().as_secs_f64();
        drop(text);
        (s, t_text, t_parse)
    };
    let rss_scn = proc_status_kib("VmRSS:").unwrap_or(0.0);
    let t2 = Instant::now();
    let mut model = ClosedLoop::from_scenario(&scenario, Protocol::Proposed).expect("closed loop");
    let t_build = t2.elapsed().as_secs_f64();
    let rss_cl = proc_status_kib("VmRSS:").unwrap_or(0.0);
    let nf = n as f64;
    let per = |kib: f64| kib * 1024.0 / nf;
    if mode != "mem" {
        let hwm = proc_status_kib("VmHWM:").unwrap_or(0.0);
        println!(
            "{:>7} {:>9.3} {:>9.3} {:>9.3} {:>11.0} {:>11.0} {:>12.0}",
            n,
            t_text,
            t_parse,
            t_build,
            per(rss_scn - rss0),
            per(rss_cl - rss_scn),
            per(hwm)
        );
        return;
    }
    let y = state(&model);
    let mut dy = vec![0.0; y.len()];
    model.set_parallel(false);
    let c0 = cpu_seconds();
    let w0 = Instant::now();
    let serial = time_rhs(&mut model, &y, &mut dy, n);
    // CPU share of the serial timing (1.0 on an idle machine).
    let share = (cpu_seconds() - c0) / w0.elapsed().as_secs_f64();
    model.set_parallel(true);
    let par = time_rhs(&mut model, &y, &mut dy, n);
    let bytes = model.rhs_traffic_bytes() as f64;
    let bound_ns = bytes / bw;
    let hwm = proc_status_kib("VmHWM:").unwrap_or(0.0);
    println!(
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
        per(hwm)
    );
}

fn main() {
    let ns: Vec<usize> = std::env::var("PABOC_SCALE_NS")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1_000, 10_000, 100_000]);
    if let Ok(spec) = std::env::var("PABOC_SCALE_CHILD") {
        let mut it = spec.split(':');
        let mode = it.next().unwrap_or("mem").to_owned();
        let n: usize = it.next().and_then(|v| v.parse().ok()).unwrap_or(1000);
        let bw: f64 = it.next().and_then(|v| v.parse().ok()).unwrap_or(1.0);
        child(&mode, n, bw);
        return;
    }
    // `cargo bench` passes `--bench`; nothing else to parse.
    let threads = rayon::current_num_threads();
    let bw1 = triad_bandwidth(1);
    let bwp = triad_bandwidth(threads);
    let bw = bw1.max(bwp);
    println!("threads: {threads} (rayon)");
    println!(
        "memory bandwidth (triad, 3 x 64 MiB, best of 5): {bw1:.2} GB/s on 1 thread, \
         {bwp:.2} GB/s on {threads}; bound uses {bw:.2} GB/s"
    );
    let run = |mode: &str, n: usize| {
        let out = Command::new(std::env::current_exe().expect("own path"))
            .env("PABOC_SCALE_CHILD", format!("{mode}:{n}:{bw}"))
            .output()
            .expect("child process");
        print!("{}", String::from_utf8_lossy(&out.stdout));
        if !out.status.success() {
            eprint!("{}", String::from_utf8_lossy(&out.stderr));
        }
    };
    println!(
        "\nIn memory (generated_scenario + ClosedLoop::from_scenario), RHS at a new t, proposed:"
    );
    println!(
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
    );
    for &n in &ns {
        run("mem", n);
    }
    println!("\nTOML path (generate_scenario text -> Scenario::from_toml_str -> from_scenario):");
    println!(
        "{:>7} {:>9} {:>9} {:>9} {:>11} {:>11} {:>12}",
        "N", "text [s]", "parse[s]", "build[s]", "scn B/foll", "CL B/foll", "peak B/foll"
    );
    for &n in &ns {
        run("toml", n);
    }
    println!(
        "\n(cpu: CPU time / wall time of the 1-thread timing, < 1 when other processes held \
         the core; B/f: bytes per follower; scn and CL: VmRSS growth while building the scenario and \
         the closed loop; peak: VmHWM of that child process, whole process)"
    );
}
