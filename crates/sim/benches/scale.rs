//! Scaling of one closed-loop RHS evaluation with the number of followers
//! (issue 7): the table of [`paboc_sim::scale`] (also printed by
//! `paboc bench --scale`). N = 10³, 10⁴, 10⁵ by default; override with
//! `PABOC_SCALE_NS=1000,10000`. Every measurement runs in its own child
//! process (this binary re-executed with `PABOC_SCALE_CHILD=mode:N:bw`).
//!
//! Run with `cargo bench -p paboc-sim --bench scale`.

use std::process::Command;

use paboc_sim::scale::{
    DEFAULT_SIZES, LEGEND, Path, child_row, memory_header, toml_header, triad_bandwidth,
};

fn main() {
    if let Ok(spec) = std::env::var("PABOC_SCALE_CHILD") {
        let mut it = spec.split(':');
        let path = it.next().and_then(Path::parse).unwrap_or(Path::Memory);
        let n: usize = it.next().and_then(|v| v.parse().ok()).unwrap_or(1000);
        let bw: f64 = it.next().and_then(|v| v.parse().ok()).unwrap_or(1.0);
        match child_row(path, n, bw) {
            Ok(row) => println!("{row}"),
            Err(e) => {
                eprintln!("N = {n}: {e}");
                std::process::exit(1);
            }
        }
        return;
    }
    let ns: Vec<usize> = std::env::var("PABOC_SCALE_NS")
        .ok()
        .map(|s| s.split(',').filter_map(|v| v.trim().parse().ok()).collect())
        .unwrap_or_else(|| DEFAULT_SIZES.to_vec());
    let threads = rayon::current_num_threads();
    let bw1 = triad_bandwidth(1).expect("thread pool");
    let bwp = triad_bandwidth(threads).expect("thread pool");
    let bw = bw1.max(bwp);
    println!("threads: {threads} (rayon)");
    println!(
        "memory bandwidth (triad, 3 x 64 MiB, best of 5): {bw1:.2} GB/s on 1 thread, \
         {bwp:.2} GB/s on {threads}; bound uses {bw:.2} GB/s"
    );
    let run = |path: Path, n: usize| {
        let out = Command::new(std::env::current_exe().expect("own path"))
            .env("PABOC_SCALE_CHILD", format!("{}:{n}:{bw}", path.as_str()))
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
    println!("{}", memory_header());
    for &n in &ns {
        run(Path::Memory, n);
    }
    println!("\nTOML path (generate_scenario text -> Scenario::from_toml_str -> from_scenario):");
    println!("{}", toml_header());
    for &n in &ns {
        run(Path::Toml, n);
    }
    println!("\n{LEGEND}");
}
