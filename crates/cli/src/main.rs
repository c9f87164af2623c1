//! The `paboc` command-line tool: check, design and simulate PABOC scenarios.
//!
//! Exit codes: 0 success, 1 a check failed, 2 invalid input or I/O.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use clap::{Parser, Subcommand, ValueEnum};
use paboc_sim::check::{AssumptionReport, assumption_report};
use paboc_sim::compare::compare;
use paboc_sim::design::design_all;
use paboc_sim::figures::run_figures;
use paboc_sim::run::{RunConfig, RunResult, run};
use paboc_sim::scenario::{PAPER_NAME, Protocol, Scenario};

mod microgrid_cmd;
mod perf_cmd;
mod privacy_cmd;
mod report_cmd;

/// `println!` that never panics: when stdout is closed (e.g. `paboc check | head`)
/// the process exits with code 2 (I/O) instead of panicking; files are written
/// before anything is printed, so nothing is lost.
macro_rules! outln {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(2);
        }
    }};
}

/// Design, check and simulate privacy-preserving attack-resilient bipartite
/// output containment (PABOC) of heterogeneous multi-agent systems.
///
/// Without SCENARIO every command uses the embedded paper case study
/// (scenarios/paper.toml).
#[derive(Debug, Parser)]
#[command(name = "paboc", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Show progress on stderr even when it is not a terminal (as plain lines).
    #[arg(long, global = true)]
    progress: bool,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum ProtocolArg {
    Proposed,
    Standard,
}

impl From<ProtocolArg> for Protocol {
    fn from(p: ProtocolArg) -> Protocol {
        match p {
            ProtocolArg::Proposed => Protocol::Proposed,
            ProtocolArg::Standard => Protocol::Standard,
        }
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Report the paper's assumptions on a scenario: structural balance,
    /// reachability, the corrected Lemmas 2 and 4, Assumptions 2, 4, 5.
    Check {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Per-follower regulator design: Π, Γ, P, K, H, closed-loop eigenvalues, residuals.
    Design {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Simulate one protocol.
    Run {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Protocol (default: the scenario's).
        #[arg(long, value_enum)]
        protocol: Option<ProtocolArg>,
        /// End time in seconds (default: the scenario's).
        #[arg(long)]
        t_end: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "out/run")]
        out: PathBuf,
        /// Data files and summary only, no figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Eavesdropper study: reconstruct leaders' x_r(0) and followers' ζ_j from
    /// the masked transmissions over windows [0, T] (docs/privacy.md).
    Eavesdrop {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Output directory (eavesdrop.csv, eavesdrop.json, figure).
        #[arg(long, default_value = "out/eavesdrop")]
        out: PathBuf,
        /// Also write the Markdown report here (e.g. docs/privacy.md).
        #[arg(long)]
        doc: Option<PathBuf>,
    },
    /// Attack envelope: the proposed protocol against attack classes inside
    /// and outside Assumption 6 (docs/attack-envelope.md).
    Envelope {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Output directory (envelope.csv).
        #[arg(long, default_value = "out/envelope")]
        out: PathBuf,
        /// Also write the Markdown report here (e.g. docs/attack-envelope.md).
        #[arg(long)]
        doc: Option<PathBuf>,
    },
    /// The DC-microgrid case study: secondary control of four buck converters
    /// under EU-FDI attacks, conventional vs proposed (docs/microgrid.md).
    Microgrid {
        /// Microgrid scenario file (default: the embedded scenarios/microgrid.toml).
        scenario: Option<PathBuf>,
        /// Controller(s) to run (default: both, with comparison figures).
        #[arg(long, value_enum, default_value = "both")]
        controller: microgrid_cmd::ControllerArg,
        /// Output directory (one subdirectory per controller when both).
        #[arg(long, default_value = "out/microgrid")]
        out: PathBuf,
        /// Literal compensator: β(t) = exp(−c t²) without the boundary-layer floor.
        #[arg(long)]
        literal: bool,
        /// Data files and summaries only, no figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Simulate both protocols and draw the comparison figures (the paper's case study).
    Compare {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// End time in seconds (default: the scenario's).
        #[arg(long)]
        t_end: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "out/compare")]
        out: PathBuf,
        /// Data files and summaries only, no figures.
        #[arg(long)]
        no_figures: bool,
    },
    /// Time our whole process (`run --protocol proposed --no-figures`) against
    /// the SciPy peer on this machine; print medians, ratios and agreement.
    Bench {
        /// Also run the SciPy peer (bench/peers/paper_scipy.py: LSODA, BDF).
        #[arg(long)]
        peer: bool,
        /// Also run the peer's RK45 (over a minute).
        #[arg(long)]
        with_rk45: bool,
        /// Repetitions of our run.
        #[arg(long, default_value_t = 11)]
        runs: usize,
        /// Repetitions of each peer method (RK45: once).
        #[arg(long, default_value_t = 3)]
        peer_runs: usize,
        /// Scratch directory.
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
        /// Python interpreter for the peer.
        #[arg(long, default_value = "python3")]
        python: String,
        /// Also print the scaling table: one RHS on generated scenarios
        /// (ns/follower on 1 thread and on rayon, bandwidth bound, peak RSS).
        #[arg(long)]
        scale: bool,
        /// Follower counts of the scaling table.
        #[arg(long, value_delimiter = ',', default_values_t = paboc_sim::scale::DEFAULT_SIZES)]
        scale_sizes: Vec<usize>,
        /// Internal: measure one row of the scaling table in this process
        /// (`mem:N:GBps` or `toml:N:GBps`).
        #[arg(long, hide = true)]
        scale_child: Option<String>,
    },
    /// Write a random large scenario: structurally balanced sparse signed
    /// digraph (mean in-degree 3), 5 leaders, the paper's follower types in
    /// turn, EU-FDI attacks on every follower.
    Generate {
        /// Number of followers N.
        #[arg(long)]
        followers: usize,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output file (default: stdout).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Monte-Carlo sweep of the proposed protocol over random attack
    /// parameters and initial conditions (one summary row per seed).
    Sweep {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Seeds A..B (B exclusive).
        #[arg(long)]
        seeds: String,
        /// Shard K/N of the seeds (for job arrays).
        #[arg(long, default_value = "1/1")]
        shard: String,
        /// Output directory.
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
    },
    /// One self-contained HTML page for a run, compare or microgrid output
    /// directory: summary table, provenance, figures (inline SVG), check
    /// report and scenario.
    Report {
        /// The output directory of `paboc run`, `compare` or `microgrid`.
        dir: PathBuf,
        /// The HTML file (default: DIR/report.html).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Merge sweep shard files into one CSV ordered by seed.
    SweepMerge {
        /// Shard files.
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Merged file.
        #[arg(long, default_value = "out/sweep/sweep.csv")]
        out: PathBuf,
    },
}

/// An error with its exit code.
struct Failure {
    code: u8,
    error: anyhow::Error,
}

fn invalid(e: impl Into<anyhow::Error>) -> Failure {
    Failure {
        code: 2,
        error: e.into(),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    paboc_sim::record::set_progress_forced(cli.progress);
    match dispatch(cli) {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            eprintln!("error: {}", f.error);
            ExitCode::from(f.code)
        }
    }
}

fn load(path: Option<&Path>) -> Result<Scenario, Failure> {
    match path {
        Some(p) => Scenario::from_file(p).map_err(invalid),
        None => {
            Scenario::from_toml_str(paboc_sim::scenario::PAPER_TOML, PAPER_NAME).map_err(invalid)
        }
    }
}

fn dispatch(cli: Cli) -> Result<u8, Failure> {
    match cli.command {
        Command::Check { scenario, json } => {
            let s = load(scenario.as_deref())?;
            let report = assumption_report(&s);
            if json {
                let text = serde_json::to_string_pretty(&report).map_err(invalid)?;
                outln!("{text}");
            } else {
                print_report(&s, &report);
            }
            Ok(if report.holds() { 0 } else { 1 })
        }
        Command::Design { scenario, json } => {
            let s = load(scenario.as_deref())?;
            let designs = design_all(&s).map_err(|e| Failure {
                code: 1,
                error: e.into(),
            })?;
            if json {
                let followers: Vec<serde_json::Value> = s
                    .followers
                    .iter()
                    .zip(&designs)
                    .map(|(f, d)| {
                        let mut v = serde_json::to_value(d).unwrap_or(serde_json::Value::Null);
                        if let serde_json::Value::Object(map) = &mut v {
                            map.insert("id".into(), f.id.into());
                        }
                        v
                    })
                    .collect();
                let text =
                    serde_json::to_string_pretty(&serde_json::json!({ "followers": followers }))
                        .map_err(invalid)?;
                outln!("{text}");
            } else {
                for (f, d) in s.followers.iter().zip(&designs) {
                    outln!("follower {}", f.id);
                    print_matrix("  Π", &d.pi);
                    print_matrix("  Γ", &d.gamma);
                    print_matrix("  P", &d.p);
                    print_matrix("  K", &d.k);
                    print_matrix("  H", &d.h);
                    let eig: Vec<String> = d
                        .closed_loop_eigenvalues
                        .iter()
                        .map(|(re, im)| {
                            if *im == 0.0 {
                                format!("{re:.4}")
                            } else {
                                format!("{re:.4}{im:+.4}j")
                            }
                        })
                        .collect();
                    outln!("  eig(A + BK) = {}", eig.join(", "));
                    outln!(
                        "  residuals: Riccati {:.2e}, regulator {:.2e}{}",
                        d.riccati_residual,
                        d.regulator_residual,
                        if d.regulator_unique {
                            ""
                        } else {
                            " (minimum-norm solution: not unique, m > z)"
                        }
                    );
                }
            }
            Ok(0)
        }
        Command::Run {
            scenario,
            protocol,
            t_end,
            out,
            no_figures,
        } => {
            let s = load(scenario.as_deref())?;
            let designs = design_all(&s).map_err(|e| Failure {
                code: 1,
                error: e.into(),
            })?;
            let mut cfg = RunConfig::new(protocol.map_or(s.simulation.protocol, Protocol::from));
            cfg.t_end = t_end;
            cfg.out_dir = Some(out.clone());
            cfg.progress = true;
            cfg.stop = Some(stop_flag());
            let r = run(&s, &designs, &cfg).map_err(invalid)?;
            if !no_figures {
                run_figures(&s, &r, &out).map_err(invalid)?;
            }
            print_summary(&r);
            outln!("files written to {}", out.display());
            Ok(0)
        }
        Command::Eavesdrop { scenario, out, doc } => {
            let s = load(scenario.as_deref())?;
            let designs = design_all(&s).map_err(|e| Failure {
                code: 1,
                error: e.into(),
            })?;
            privacy_cmd::eavesdrop_cmd(&s, scenario.as_deref(), &designs, &out, doc.as_deref())
                .map_err(invalid)?;
            Ok(0)
        }
        Command::Envelope { scenario, out, doc } => {
            let s = load(scenario.as_deref())?;
            let designs = design_all(&s).map_err(|e| Failure {
                code: 1,
                error: e.into(),
            })?;
            privacy_cmd::envelope_cmd(&s, scenario.as_deref(), &designs, &out, doc.as_deref())
                .map_err(invalid)?;
            Ok(0)
        }
        Command::Microgrid {
            scenario,
            controller,
            out,
            literal,
            no_figures,
        } => microgrid_cmd::microgrid_cmd(&microgrid_cmd::MicrogridArgs {
            scenario,
            controller,
            out,
            literal,
            no_figures,
        })
        .map_err(|(code, error)| Failure { code, error }),
        Command::Compare {
            scenario,
            t_end,
            out,
            no_figures,
        } => {
            let s = load(scenario.as_deref())?;
            let designs = design_all(&s).map_err(|e| Failure {
                code: 1,
                error: e.into(),
            })?;
            let mut cfg = RunConfig::new(Protocol::Proposed);
            cfg.t_end = t_end;
            cfg.progress = true;
            cfg.stop = Some(stop_flag());
            let c = compare(&s, &designs, &cfg, Some(&out), !no_figures).map_err(invalid)?;
            print_summary(&c.standard);
            print_summary(&c.proposed);
            outln!("files written to {}", out.display());
            Ok(0)
        }
        Command::Bench {
            peer,
            with_rk45,
            runs,
            peer_runs,
            out,
            python,
            scale,
            scale_sizes,
            scale_child,
        } => {
            if let Some(spec) = scale_child {
                return perf_cmd::scale_child(&spec).map_err(invalid).map(|()| 0);
            }
            let args = perf_cmd::BenchArgs {
                runs,
                peer_runs,
                peer: peer || with_rk45,
                with_rk45,
                out,
                python,
            };
            let agree = perf_cmd::bench(&args).map_err(invalid)?;
            if scale {
                perf_cmd::scale_table(&scale_sizes).map_err(invalid)?;
            }
            Ok(if agree { 0 } else { 1 })
        }
        Command::Generate {
            followers,
            seed,
            out,
        } => {
            perf_cmd::generate(followers, seed, out.as_deref()).map_err(invalid)?;
            Ok(0)
        }
        Command::Report { dir, out } => {
            let path = report_cmd::report_cmd(&dir, out.as_deref()).map_err(invalid)?;
            outln!("report written to {}", path.display());
            Ok(0)
        }
        Command::Sweep {
            scenario,
            seeds,
            shard,
            out,
        } => {
            let s = load(scenario.as_deref())?;
            let args = perf_cmd::SweepArgs {
                seeds: perf_cmd::parse_seeds(&seeds).map_err(invalid)?,
                shard: perf_cmd::parse_shard(&shard).map_err(invalid)?,
                out,
            };
            let path = perf_cmd::sweep(&s, &args).map_err(invalid)?;
            outln!("summary written to {}", path.display());
            Ok(0)
        }
        Command::SweepMerge { inputs, out } => {
            let rows = perf_cmd::sweep_merge(&inputs, &out).map_err(invalid)?;
            outln!("{rows} rows merged into {}", out.display());
            Ok(0)
        }
    }
}

/// A flag set by Ctrl-C, so that a long run stops cleanly with its files complete.
fn stop_flag() -> Arc<AtomicBool> {
    let flag = Arc::new(AtomicBool::new(false));
    let f = Arc::clone(&flag);
    // A second handler cannot be installed; the first one's flag then stays in use.
    let _ = ctrlc::set_handler(move || f.store(true, Ordering::Relaxed));
    flag
}

fn print_summary(r: &RunResult) {
    let s = &r.summary;
    outln!(
        "{} protocol: {} at t = {:.3} s ({} steps, {} rejected, {} RHS evaluations, {:.3} s wall)",
        s.protocol.as_str(),
        s.status.describe(),
        s.t_reached,
        s.integrator.stats.steps,
        s.integrator.stats.rejected,
        s.integrator.stats.rhs_evals,
        s.wall_time_s
    );
    for p in &s.phases {
        let fmt = |v: Option<f64>| v.map_or_else(|| "-".to_owned(), |x| format!("{x:.4e}"));
        outln!(
            "  [{:>5.2}, {:>5.2}] s: max dist to hull {}, max ‖e^s_y‖ {}",
            p.t0,
            p.t1,
            fmt(p.max_dist),
            fmt(p.max_esy_norm)
        );
    }
}

fn print_matrix(name: &str, m: &nalgebra::DMatrix<f64>) {
    let rows: Vec<String> = (0..m.nrows())
        .map(|i| {
            format!(
                "[{}]",
                (0..m.ncols())
                    .map(|j| format!("{:8.4}", m[(i, j)]))
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        })
        .collect();
    outln!("{name} = [{}]", rows.join(", "));
}

fn print_report(s: &Scenario, r: &AssumptionReport) {
    outln!(
        "scenario {} ({}): N = {} followers, M = {} leaders",
        s.name,
        s.file,
        r.n_followers,
        r.n_leaders
    );
    for item in &r.items {
        let who = item
            .agent
            .map_or_else(String::new, |a| format!(" [follower {a}]"));
        outln!(
            "  [{}] {}{}: {}",
            if item.holds { " ok " } else { "FAIL" },
            item.name,
            who,
            item.detail
        );
    }
    if r.m_matrix.is_some() {
        outln!("  Lemma 2, per leader (Φ̄_r = L̄/M + Ḡ_r):");
    }
    for l in r.m_matrix.iter().flat_map(|m| &m.leaders) {
        let unreachable: Vec<usize> = l.unreachable_from_leader.iter().map(|i| i + 1).collect();
        outln!(
            "    leader {}: Φ̄ {} {}",
            l.label,
            if l.abs_nonsingular() {
                "nonsingular"
            } else {
                "singular"
            },
            if unreachable.is_empty() {
                String::new()
            } else {
                format!(
                    "(followers {unreachable:?} not reachable from leader {} alone)",
                    l.label
                )
            }
        );
    }
    if let (Some(w), Some(coef)) = (&r.containment_weights, &r.hull_coefficients) {
        let n = r.n_followers;
        let labels: Vec<String> = (0..r.n_leaders)
            .map(|k| format!("{:>9}", format!("y_{}", n + k + 1)))
            .collect();
        outln!("  Lemma 4, corrected: y*_i = Σ_r W_ir y_r, W =");
        outln!("             {}", labels.join(" "));
        for (i, row) in w.iter().enumerate() {
            let cells: Vec<String> = row.iter().map(|v| format!("{v:9.4}")).collect();
            let sum: f64 = row.iter().map(|v| v.abs()).sum();
            outln!(
                "    follower {}: {}   Σ|W| = {sum:.4}",
                i + 1,
                cells.join(" ")
            );
        }
        outln!("  hull coefficients (a_r of y_r, b_r of −y_r; each row ≥ 0, sums to 1):");
        for (i, (a, b)) in coef.iter().enumerate() {
            let fa: Vec<String> = a.iter().map(|v| format!("{v:.4}")).collect();
            let fb: Vec<String> = b.iter().map(|v| format!("{v:.4}")).collect();
            outln!(
                "    follower {}: a = [{}], b = [{}]",
                i + 1,
                fa.join(", "),
                fb.join(", ")
            );
        }
    }
    outln!(
        "{}",
        if r.holds() {
            "all checks hold"
        } else {
            "some checks FAILED"
        }
    );
}
