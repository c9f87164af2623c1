//! `paboc generate` and the scaling table of `paboc bench --scale`
//! (`paboc bench` itself, the comparison with the peers, is in `bench_cmd`).

use std::path::Path;
use std::process::Command;

use anyhow::{Context, Result, bail};

/// `paboc generate`: writes a random scenario (see `paboc_sim::generate`).
///
/// # Errors
/// The file cannot be written.
pub fn generate(followers: usize, seed: u64, out: Option<&Path>) -> Result<()> {
    let text = paboc_sim::generate::generate_scenario(followers, seed);
    match out {
        Some(p) => {
            paboc_sim::record::atomic_write(p, text.as_bytes())
                .with_context(|| format!("writing {}", p.display()))?;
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
