//! `paboc microgrid`: the DC-microgrid case study (docs/microgrid.md).
//!
//! Exit codes: 0 every run reached its end time, 1 a run stopped early
//! (diverged), 2 invalid input or I/O.

use std::path::{Path, PathBuf};

use anyhow::Context as _;
use clap::ValueEnum;
use paboc_sim::microgrid::{
    MICROGRID_NAME, MICROGRID_TOML, MgController, MgResult, MgRunConfig, MicrogridScenario,
    run_microgrid, write_figures,
};

/// Which secondary controller(s) `paboc microgrid` runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum ControllerArg {
    /// Dynamic-consensus observer and plain secondary control.
    Conventional,
    /// The resilient observer with masks and the CPL compensator.
    Proposed,
    /// Both, with comparison figures.
    Both,
}

/// Arguments of `paboc microgrid`.
#[derive(Debug, Clone)]
pub struct MicrogridArgs {
    /// Scenario file (default: the embedded case study).
    pub scenario: Option<PathBuf>,
    /// `--set KEY=VALUE` overrides.
    pub set: Vec<paboc_sim::scenario::overrides::Override>,
    /// Controller(s).
    pub controller: ControllerArg,
    /// Output directory.
    pub out: PathBuf,
    /// Literal compensator β = exp(−c t²) without the floor.
    pub literal: bool,
    /// No figures.
    pub no_figures: bool,
    /// The stop flag (signals): the running controller's run ends
    /// `interrupted`, the next one is not started.
    pub stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
}

/// Runs the command; `Err((code, error))` on failure.
pub fn microgrid_cmd(args: &MicrogridArgs) -> Result<u8, (u8, anyhow::Error)> {
    use paboc_sim::scenario::overrides::{from_file_with, parse_with};
    let mut scn = match &args.scenario {
        Some(p) => from_file_with(p, &args.set, MicrogridScenario::from_toml_str),
        None => parse_with(
            MICROGRID_TOML,
            MICROGRID_NAME,
            &args.set,
            MicrogridScenario::from_toml_str,
        ),
    }
    .map_err(|e| (2, e.into()))?;
    if args.literal {
        scn.secondary.literal = true;
    }
    let ctls: Vec<MgController> = match args.controller {
        ControllerArg::Conventional => vec![MgController::Conventional],
        ControllerArg::Proposed => vec![MgController::Proposed],
        ControllerArg::Both => vec![MgController::Conventional, MgController::Proposed],
    };
    let both = ctls.len() > 1;
    let mut results: Vec<(MgController, MgResult)> = Vec::new();
    for ctl in ctls {
        if args.stop.load(std::sync::atomic::Ordering::Relaxed) {
            break;
        }
        let dir = if both {
            args.out.join(ctl.as_str())
        } else {
            args.out.clone()
        };
        let mut cfg = MgRunConfig::new(ctl);
        cfg.out_dir = Some(dir.clone());
        cfg.stop = Some(args.stop.clone());
        cfg.progress = true;
        let r = run_microgrid(&scn, &cfg)
            .with_context(|| format!("{} run", ctl.as_str()))
            .map_err(|e| (2, e))?;
        if !args.no_figures {
            write_figures(&dir, &[(ctl.as_str(), &r)], scn.attack_onset())
                .map_err(|e| (2, e.into()))?;
        }
        crate::record_overrides(&dir, &args.set).map_err(|f| (f.code, f.error))?;
        print_summary(&r, &dir);
        results.push((ctl, r));
    }
    if both && !args.no_figures && results.len() == 2 {
        let runs: Vec<(&str, &MgResult)> = results.iter().map(|(c, r)| (c.as_str(), r)).collect();
        write_figures(&args.out, &runs, scn.attack_onset()).map_err(|e| (2, e.into()))?;
        outln!("comparison figures written to {}", args.out.display());
    }
    let all_completed = results
        .iter()
        .all(|(_, r)| r.summary.status.describe() == "completed");
    Ok(if all_completed { 0 } else { 1 })
}

fn print_summary(r: &MgResult, dir: &Path) {
    let s = &r.summary;
    let w = &s.window;
    outln!(
        "{} ({}{}): {} at t = {:.3} s, wall {:.2} s, {} steps",
        s.controller.as_str(),
        if s.attacked { "attacked" } else { "no attack" },
        if s.literal {
            ", literal compensator"
        } else {
            ""
        },
        s.status.describe(),
        s.t_reached,
        s.wall_time_s,
        s.integrator.stats.accepted
    );
    outln!(
        "  over [{}, {}] s: max |mean V − V_ref| = {:.4} V, max |V_i − V_ref| = {:.4} V, max sharing error = {:.4} (fraction)",
        w.t0,
        w.t1,
        w.max_abs_average_error,
        w.max_abs_deviation,
        w.max_sharing_error
    );
    outln!(
        "  sharing error at t = {:.3} s: {:.4} (fraction of the mean R_vir·I); files in {}",
        s.t_reached,
        s.final_sharing_error,
        dir.display()
    );
}
