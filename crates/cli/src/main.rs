//! The `paboc` command-line tool: check, design and simulate PABOC scenarios.
//!
//! Exit codes: 0 success, 1 a check failed (or `verify` found a mismatch),
//! 2 invalid input or I/O (also: the output directory is locked by another
//! process), 130 interrupted by SIGINT, 143 interrupted by SIGTERM.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};
use paboc_regulator::FollowerDesign;
use paboc_sim::check::assumption_report;
use paboc_sim::compare::compare;
use paboc_sim::design::design_all;
use paboc_sim::figures::run_figures;
use paboc_sim::record::OutputLock;
use paboc_sim::run::{RunConfig, RunResult, run};
use paboc_sim::scenario::overrides::{Override, from_file_with, parse_with};
use paboc_sim::scenario::{PAPER_NAME, PAPER_TOML, Protocol, Scenario};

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

mod bench_cmd;
mod microgrid_cmd;
mod output;
mod perf_cmd;
mod print;
mod privacy_cmd;
mod privacy_study_cmd;
mod report_cmd;
mod sweep_cmd;
mod sweep_vary;

use output::Signals;
use print::{print_matrix, print_report, print_summary};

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
    /// Wait for another paboc's lock on the output directory to be released
    /// instead of refusing (exit 2).
    #[arg(long, global = true)]
    wait_lock: bool,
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
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Per-follower regulator design: Π, Γ, P, K, H, closed-loop eigenvalues, residuals.
    Design {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
        /// Print one JSON object.
        #[arg(long)]
        json: bool,
    },
    /// Simulate one protocol.
    Run {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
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
        /// Record the metrics only: no trajectory channel (no trajectory.csv,
        /// no trajectory topic in run.mcap) and of the figures only the
        /// topology. For large swarms: at N = 10⁴ each recorded row of the
        /// trajectory is ≈ 3.3 MB in trajectory.csv and again in run.mcap.
        #[arg(long)]
        no_trajectory: bool,
        /// Stop with status `stalled` when the run advances slower than this
        /// many simulated seconds per wall second (default: span/600; 0: never).
        #[arg(long)]
        min_speed: Option<f64>,
        /// Run even when an assumption check fails (the failures are
        /// recorded in summary.json as `failed_checks`).
        #[arg(long)]
        allow_failed_checks: bool,
        /// Internal (`paboc bench`): after the run, repeat it N times in
        /// memory and print the median of their integration times.
        #[arg(long, hide = true, default_value_t = 0)]
        timing_runs: usize,
    },
    /// Eavesdropper study: reconstruct leaders' x_r(0) and followers' ζ_j from
    /// the masked transmissions over windows [0, T] (docs/privacy.md).
    Eavesdrop {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
        /// Output directory (eavesdrop.csv, eavesdrop.json, figure; with
        /// --mask: privacy_study.csv/.json of that one kind).
        #[arg(long, default_value = "out/eavesdrop")]
        out: PathBuf,
        /// Also write the Markdown report here (e.g. docs/eavesdrop-paper.md);
        /// not with --mask.
        #[arg(long)]
        doc: Option<PathBuf>,
        /// Mask kind to attack with both eavesdroppers instead of the paper-mask
        /// study: none, paper, paper-secret, multi-exp, dp-laplace, dp-gaussian.
        #[arg(long)]
        mask: Option<String>,
    },
    /// Privacy study: every mask kind against the naive and the model-fitting
    /// eavesdropper, one table (docs/privacy.md).
    PrivacyStudy {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Output directory (privacy_study.csv/.json, figure).
        #[arg(long, default_value = "out/privacy")]
        out: PathBuf,
        /// Also write the Markdown report here (e.g. docs/privacy.md).
        #[arg(long)]
        doc: Option<PathBuf>,
        /// Comma-separated mask kinds (default: all).
        #[arg(long)]
        kinds: Option<String>,
    },
    /// Attack envelope: the proposed protocol against attack classes inside
    /// and outside Assumption 6 (docs/attack-envelope.md).
    Envelope {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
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
        /// Override a microgrid scenario value before validation, e.g.
        /// `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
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
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
        /// End time in seconds (default: the scenario's).
        #[arg(long)]
        t_end: Option<f64>,
        /// Output directory.
        #[arg(long, default_value = "out/compare")]
        out: PathBuf,
        /// Data files and summaries only, no figures.
        #[arg(long)]
        no_figures: bool,
        /// Stop with status `stalled` when the run advances slower than this
        /// many simulated seconds per wall second (default: span/600; 0: never).
        #[arg(long)]
        min_speed: Option<f64>,
        /// Run even when an assumption check fails (the failures are
        /// recorded in each summary.json as `failed_checks`).
        #[arg(long)]
        allow_failed_checks: bool,
    },
    /// Time `run --protocol proposed --no-figures` against its peers on this
    /// machine: SciPy (LSODA, BDF), SUNDIALS CVODE and LSODA with numba
    /// right-hand sides (bench/peers/, README there); interleaved rounds, then
    /// per side the medians of the integration time and of the whole process,
    /// the ratios to paboc, the work counters and the agreement of the metrics.
    /// Exit 1 when a peer that ran disagrees or fails; a peer whose Python
    /// modules are missing is skipped with a message naming the module.
    Bench {
        /// Also run the peers (bench/peers/paper_scipy.py: LSODA, BDF;
        /// bench/peers/paper_compiled.py: cvode, lsoda).
        #[arg(long)]
        peer: bool,
        /// Also run the SciPy peer's RK45, once after the rounds (over a minute).
        #[arg(long)]
        with_rk45: bool,
        /// Interleaved rounds: each runs paboc once and every peer once.
        #[arg(long, visible_alias = "runs", default_value_t = 9)]
        rounds: usize,
        /// Timed in-process runs of each compiled peer per process (after
        /// one warm-up run; the peer reports their median), and of paboc's
        /// warm integration timing (a second, untimed paboc process per round).
        #[arg(long, default_value_t = 5)]
        peer_runs: usize,
        /// Scratch directory.
        #[arg(long, default_value = "out/bench")]
        out: PathBuf,
        /// Python interpreter for the peers.
        #[arg(long, default_value = "python3")]
        python: String,
        /// Override a scenario value of paboc's run, e.g.
        /// `--set integrator.method=bdf` (repeatable; passed to `paboc run`).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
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
    /// parameters and initial conditions, or over any scenario keys with
    /// `--vary` (one summary row per seed, with the sampled values).
    Sweep {
        /// Scenario file (default: the embedded paper scenario).
        scenario: Option<PathBuf>,
        /// Override a scenario value before validation, e.g. `--set gains.q=2`
        /// or `--set attack[0].kappa=0.1` (repeatable; docs/scenario-format.md).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<Override>,
        /// Seeds A..B (B exclusive).
        #[arg(long)]
        seeds: String,
        /// Shard K/N of the seeds (for job arrays).
        #[arg(long, default_value = "1/1")]
        shard: String,
        /// Vary a scenario key per seed: `KEY=uniform(a,b)`, `loguniform(a,b)`,
        /// `normal(mu,sigma)`, `[v1, v2, ...]` or `a:b:n` (repeatable; lists
        /// and ranges form a grid over the seeds). Without it: random attack
        /// k, κ and follower x(0). Sampled values are CSV columns.
        #[arg(long = "vary", value_name = "KEY=SPEC")]
        vary: Vec<String>,
        /// Output directory.
        #[arg(long, default_value = "out/sweep")]
        out: PathBuf,
    },
    /// Check an output set against its manifest (DIR/summary.json or a
    /// manifest file): exit 0 when every file matches, 1 otherwise.
    Verify {
        /// Output directory or manifest file.
        path: PathBuf,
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

fn load(path: Option<&Path>, set: &[Override]) -> Result<Scenario, Failure> {
    match path {
        Some(p) => from_file_with(p, set, Scenario::from_toml_str),
        None => parse_with(PAPER_TOML, PAPER_NAME, set, Scenario::from_toml_str),
    }
    .map_err(invalid)
}

/// Records the overrides in `dir/summary.json` (`"overrides": ["KEY=VALUE", ..]`),
/// rewriting it atomically.
fn record_overrides(dir: &Path, set: &[Override]) -> Result<(), Failure> {
    let path = dir.join("summary.json");
    let Ok(text) = std::fs::read_to_string(&path) else {
        return Ok(());
    };
    let mut v: serde_json::Value = serde_json::from_str(&text).map_err(invalid)?;
    if let serde_json::Value::Object(map) = &mut v {
        let list: Vec<String> = set
            .iter()
            .map(|o| format!("{}={}", o.key, o.value))
            .collect();
        map.insert("overrides".into(), list.into());
    }
    // Atomically (temporary sibling, fsync, rename): a full disk or a crash
    // leaves the previous summary.json whole, never a truncated one.
    paboc_sim::record::write_json_atomic(&path, &v).map_err(invalid)
}

/// The designs of every follower; a design that fails is a failed check (exit code 1).
fn designs_of(s: &Scenario) -> Result<Vec<FollowerDesign>, Failure> {
    design_all(s).map_err(|e| Failure {
        code: 1,
        error: e.into(),
    })
}

/// What `run`, `compare` and the studies set up before they start, in this
/// order: the scenario (with its overrides), the assumption checks (`run` and
/// `compare`), the designs, the signal handlers and the output lock (held
/// while this value lives).
struct Prepared {
    s: Scenario,
    designs: Vec<FollowerDesign>,
    failed_checks: Vec<String>,
    sig: Signals,
    _lock: OutputLock,
}

/// Sets up a command writing to `out`; `checks` is
/// `Some((allow_failed_checks, t_end override))` for the commands that run
/// the assumption checks first.
fn prepare(
    scenario: Option<&Path>,
    set: &[Override],
    checks: Option<(bool, Option<f64>)>,
    out: &Path,
    wait_lock: bool,
) -> Result<Prepared, Failure> {
    let s = load(scenario, set)?;
    let failed_checks = match checks {
        Some((allow, t_end)) => checks_first(&s, t_end, allow)?,
        None => Vec::new(),
    };
    let designs = designs_of(&s)?;
    let sig = Signals::install();
    let lock = output::lock(out, wait_lock, &sig).map_err(invalid)?;
    Ok(Prepared {
        s,
        designs,
        failed_checks,
        sig,
        _lock: lock,
    })
}

impl Prepared {
    /// The configuration `run` and `compare` share: progress line, stop flag,
    /// run-time warnings and the overridden failed checks.
    fn run_config(
        &self,
        protocol: Protocol,
        t_end: Option<f64>,
        min_speed: Option<f64>,
    ) -> RunConfig {
        let mut cfg = RunConfig::new(protocol);
        cfg.failed_checks = self.failed_checks.clone();
        cfg.t_end = t_end;
        cfg.progress = true;
        cfg.stop = Some(self.sig.stop.clone());
        cfg.min_speed = min_speed;
        cfg.warn = true;
        cfg
    }
}

fn dispatch(cli: Cli) -> Result<u8, Failure> {
    let wait_lock = cli.wait_lock;
    match cli.command {
        Command::Check {
            scenario,
            set,
            json,
        } => {
            let s = load(scenario.as_deref(), &set)?;
            let report = assumption_report(&s);
            if json {
                let text = serde_json::to_string_pretty(&report).map_err(invalid)?;
                outln!("{text}");
            } else {
                print_report(&s, &report);
            }
            Ok(if report.holds() { 0 } else { 1 })
        }
        Command::Design {
            scenario,
            set,
            json,
        } => {
            let s = load(scenario.as_deref(), &set)?;
            let designs = designs_of(&s)?;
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
                    for w in &d.warnings {
                        outln!("  warning: {}", w.message);
                    }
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
            set,
            protocol,
            t_end,
            out,
            no_figures,
            no_trajectory,
            min_speed,
            allow_failed_checks,
            timing_runs,
        } => {
            let p = prepare(
                scenario.as_deref(),
                &set,
                Some((allow_failed_checks, t_end)),
                &out,
                wait_lock,
            )?;
            let (s, sig) = (&p.s, &p.sig);
            let protocol = protocol.map_or(s.simulation.protocol, Protocol::from);
            let mut cfg = p.run_config(protocol, t_end, min_speed);
            cfg.out_dir = Some(out.clone());
            cfg.trajectory = !no_trajectory;
            // Only the figures read the rows back: without them the files hold every row
            // and memory keeps the last (2N values per row add up for large swarms).
            cfg.rows_in_memory = !no_figures;
            let r = run(s, &p.designs, &cfg).map_err(invalid)?;
            record_overrides(&out, &set)?;
            if !no_figures && !sig.stopped() {
                run_figures(s, &r, &out).map_err(invalid)?;
            }
            output::finish_set(&out, "run", sig).map_err(invalid)?;
            print_summary(&r);
            outln!("files written to {}", out.display());
            if timing_runs > 0 {
                let mut warm = cfg.clone();
                warm.out_dir = None;
                warm.progress = false;
                let mut v = Vec::with_capacity(timing_runs);
                for _ in 0..timing_runs {
                    v.push(
                        run(s, &p.designs, &warm)
                            .map_err(invalid)?
                            .summary
                            .wall_integration_s,
                    );
                }
                v.sort_by(f64::total_cmp);
                let n = v.len();
                let med = if n % 2 == 1 {
                    v[n / 2]
                } else {
                    0.5 * (v[n / 2 - 1] + v[n / 2])
                };
                outln!(
                    "timing: warm in-process integration median {:.6} s over {} runs (min {:.6} s, max {:.6} s)",
                    med,
                    v.len(),
                    v[0],
                    v[v.len() - 1]
                );
            }
            Ok(sig.code_or(diagnostic_code(&[&r])))
        }
        Command::Eavesdrop {
            scenario,
            set,
            out,
            doc,
            mask,
        } => {
            if mask.is_some() && doc.is_some() {
                return Err(invalid(anyhow::anyhow!(
                    "--doc writes the paper-mask study's report; with --mask use `paboc privacy-study --kinds KIND --doc FILE`"
                )));
            }
            let p = prepare(scenario.as_deref(), &set, None, &out, wait_lock)?;
            let r = match mask {
                Some(kind) => privacy_study_cmd::eavesdrop_mask_cmd(&p.s, &p.designs, &kind, &out),
                None => privacy_cmd::eavesdrop_cmd(
                    &p.s,
                    scenario.as_deref(),
                    &p.designs,
                    &out,
                    doc.as_deref(),
                    &p.sig.stop,
                ),
            };
            finish_study(r, &out, "eavesdrop", &p.sig)
        }
        Command::PrivacyStudy {
            scenario,
            out,
            doc,
            kinds,
        } => {
            let p = prepare(scenario.as_deref(), &[], None, &out, wait_lock)?;
            let r = privacy_study_cmd::privacy_study_cmd(
                &p.s,
                scenario.as_deref(),
                &p.designs,
                &out,
                doc.as_deref(),
                kinds.as_deref(),
            );
            finish_study(r, &out, "privacy-study", &p.sig)
        }
        Command::Envelope {
            scenario,
            set,
            out,
            doc,
        } => {
            let p = prepare(scenario.as_deref(), &set, None, &out, wait_lock)?;
            let r = privacy_cmd::envelope_cmd(
                &p.s,
                scenario.as_deref(),
                &p.designs,
                &out,
                doc.as_deref(),
                &p.sig.stop,
            );
            finish_study(r, &out, "envelope", &p.sig)
        }
        Command::Microgrid {
            scenario,
            set,
            controller,
            out,
            literal,
            no_figures,
        } => {
            let sig = Signals::install();
            let _lock = output::lock(&out, wait_lock, &sig).map_err(invalid)?;
            let code = microgrid_cmd::microgrid_cmd(&microgrid_cmd::MicrogridArgs {
                scenario,
                set,
                controller,
                out: out.clone(),
                literal,
                no_figures,
                stop: sig.stop.clone(),
            })
            .map_err(|(code, error)| Failure { code, error })?;
            output::finish_set(&out, "microgrid", &sig).map_err(invalid)?;
            Ok(sig.code_or(code))
        }
        Command::Compare {
            scenario,
            set,
            t_end,
            out,
            no_figures,
            min_speed,
            allow_failed_checks,
        } => {
            let p = prepare(
                scenario.as_deref(),
                &set,
                Some((allow_failed_checks, t_end)),
                &out,
                wait_lock,
            )?;
            let cfg = p.run_config(Protocol::Proposed, t_end, min_speed);
            let c = compare(&p.s, &p.designs, &cfg, Some(&out), !no_figures).map_err(invalid)?;
            for sub in ["standard", "proposed"] {
                record_overrides(&out.join(sub), &set)?;
            }
            output::finish_set(&out, "compare", &p.sig).map_err(invalid)?;
            print_summary(&c.standard);
            print_summary(&c.proposed);
            outln!("files written to {}", out.display());
            Ok(p.sig.code_or(diagnostic_code(&[&c.standard, &c.proposed])))
        }
        Command::Bench {
            peer,
            with_rk45,
            rounds,
            peer_runs,
            out,
            python,
            set,
            scale,
            scale_sizes,
            scale_child,
        } => {
            if let Some(spec) = scale_child {
                return perf_cmd::scale_child(&spec).map_err(invalid).map(|()| 0);
            }
            let args = bench_cmd::BenchArgs {
                rounds,
                peer_runs,
                peer: peer || with_rk45,
                with_rk45,
                out,
                python,
                set,
            };
            let agree = bench_cmd::bench(&args).map_err(invalid)?;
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
            set,
            seeds,
            shard,
            vary,
            out,
        } => {
            let s = load(scenario.as_deref(), &set)?;
            let vary = vary
                .iter()
                .map(|v| sweep_vary::Vary::parse(v))
                .collect::<anyhow::Result<Vec<_>>>()
                .map_err(invalid)?;
            let sig = Signals::install();
            let args = sweep_cmd::SweepArgs {
                seeds: sweep_cmd::parse_seeds(&seeds).map_err(invalid)?,
                shard: sweep_cmd::parse_shard(&shard).map_err(invalid)?,
                out,
                stop: sig.stop.clone(),
                wait_lock,
                vary,
            };
            let o = sweep_cmd::sweep(&s, &args).map_err(invalid)?;
            outln!(
                "{} of {} rows written to {} ({})",
                o.rows,
                o.seeds,
                o.path.display(),
                sig.status()
            );
            Ok(sig.code_or(0))
        }
        Command::SweepMerge { inputs, out } => {
            let rows = sweep_cmd::sweep_merge(&inputs, &out).map_err(invalid)?;
            outln!("{rows} rows merged into {}", out.display());
            Ok(0)
        }
        Command::Verify { path } => output::verify_cmd(&path).map_err(invalid),
    }
}

/// The end of a study command (eavesdrop, envelope): on success or after a
/// stop request the manifest is written (status `completed` or
/// `interrupted`) and the exit code is 0 or the signal's; other errors exit 2.
fn finish_study(
    r: anyhow::Result<()>,
    out: &Path,
    command: &str,
    sig: &Signals,
) -> Result<u8, Failure> {
    match r {
        Ok(()) => {}
        Err(e) if sig.stopped() => eprintln!("{command}: {e:#}"),
        Err(e) => return Err(invalid(e)),
    }
    output::finish_set(out, command, sig).map_err(invalid)?;
    Ok(sig.code_or(0))
}

/// Exit code 1 when a run stopped on a run-time diagnostic (stalled,
/// precision lost): its numbers after that time are not to be trusted.
fn diagnostic_code(runs: &[&RunResult]) -> u8 {
    let mut code = 0;
    for r in runs {
        let st = &r.summary.status;
        if st.is_diagnostic_failure() {
            eprintln!(
                "error: {} run at t = {:.4} s: {}",
                r.summary.protocol_name(),
                r.summary.t_reached,
                st.describe()
            );
            code = 1;
        }
    }
    code
}

/// The assumption checks `run` and `compare` do first: refuses (exit 1,
/// each failed check with its witness on stderr) unless `allow`, which
/// returns the failures for summary.json. Warnings go to stderr, among them
/// the predicted precision horizon when it falls before the run's end
/// (`t_end`, the `--t-end` override or the scenario's).
fn checks_first(s: &Scenario, t_end: Option<f64>, allow: bool) -> Result<Vec<String>, Failure> {
    let mut report = assumption_report(s);
    if let Some(t) = t_end.filter(|&t| t > s.simulation.t_end)
        && let Some(w) = paboc_sim::check::precision_warning(report.precision_horizon.as_ref(), t)
    {
        report.warnings.retain(|x| x.assumption != w.assumption);
        report.warnings.push(w);
    }
    let failed: Vec<String> = report
        .items
        .iter()
        .filter(|c| !c.holds)
        .map(|c| {
            let who = c
                .agent
                .map_or_else(String::new, |a| format!(" [follower {a}]"));
            format!("{}{who}: {}", c.name, c.detail)
        })
        .collect();
    for w in &report.warnings {
        eprintln!("warning: {}", w.message);
    }
    if failed.is_empty() || allow {
        for f in &failed {
            eprintln!("warning: check failed (--allow-failed-checks): {f}");
        }
        return Ok(failed);
    }
    for f in &failed {
        eprintln!("[FAIL] {f}");
    }
    Err(Failure {
        code: 1,
        error: anyhow::anyhow!(
            "{} assumption check(s) failed (listed above; `paboc check` prints the report); \
             not simulating. Pass --allow-failed-checks to run anyway",
            failed.len()
        ),
    })
}
