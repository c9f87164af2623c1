//! Scaling of one closed-loop RHS evaluation with the number of followers
//! (issue 7): the table of [`paboc_sim::scale`] (also printed by
//! `paboc bench --scale`). N = 10³, 10⁴, 10⁵ by default; override with
//! `PABOC_SCALE_NS=1000,10000`. Every measurement runs in its own child
//! process (this binary re-executed with `PABOC_SCALE_CHILD=mode:N:bw`).
//!
//! Run with `cargo bench -p paboc-sim --bench scale`.

use std::process::Command;

use paboc_sim::scale::{DEFAULT_SIZES, Path, child_row};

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
    let exe = std::env::current_exe().expect("own path");
    let written = paboc_sim::scale::write_table::<Box<dyn std::error::Error>>(
        &mut std::io::stdout(),
        &ns,
        |path, n, bw| {
            let out = Command::new(&exe)
                .env("PABOC_SCALE_CHILD", format!("{}:{n}:{bw}", path.as_str()))
                .output()?;
            if !out.status.success() {
                return Err(String::from_utf8_lossy(&out.stderr).into_owned().into());
            }
            Ok(String::from_utf8_lossy(&out.stdout).into_owned())
        },
    );
    if let Err(e) = written {
        eprintln!("scale bench: {e}");
        std::process::exit(1);
    }
}
