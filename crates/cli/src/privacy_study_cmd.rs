//! `paboc privacy-study` and `paboc eavesdrop --mask KIND`: every mask kind
//! against the naive and the model-fitting eavesdropper (docs/privacy.md).

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context as _;
use paboc_regulator::FollowerDesign;
use paboc_sim::eavesdrop::study::{
    STUDY_KINDS, StudyConfig, StudyReport, StudyRow, privacy_study, with_mask_kind,
};
use paboc_sim::record::atomic_write;
use paboc_sim::scenario::{MaskKind, Scenario};

use crate::privacy_cmd::{THREAT_MODEL, copy_figure};

fn run_study(
    s: &Scenario,
    designs: &[FollowerDesign],
    cfg: &StudyConfig,
    out: &Path,
) -> anyhow::Result<StudyReport> {
    let start = std::time::Instant::now();
    let report = privacy_study(s, designs, cfg, &mut |kind| {
        eprintln!(
            "  mask {kind:<13} done ({:.1} s wall)",
            start.elapsed().as_secs_f64()
        );
    })?;
    report.write(out)?;
    println!("{}", report.markdown());
    for r in &report.runs {
        if let Some((e1, e_end)) = r.epsilon {
            println!(
                "  {}: DP budget per leader ε(1 s) = {e1:.3e}, ε({:.0} s) = {e_end:.3e}",
                r.mask, cfg.horizon
            );
        }
    }
    println!("files written to {}", out.display());
    Ok(report)
}

/// `paboc eavesdrop --mask KIND`: that kind (and `none`, the containment
/// reference) against both eavesdroppers.
pub fn eavesdrop_mask_cmd(
    s: &Scenario,
    designs: &[FollowerDesign],
    kind: &str,
    out: &Path,
) -> anyhow::Result<()> {
    if !STUDY_KINDS.contains(&kind) {
        anyhow::bail!(
            "--mask {kind:?}: unknown mask kind (one of {})",
            STUDY_KINDS.join(", ")
        );
    }
    let cfg = StudyConfig {
        kinds: if kind == "none" {
            vec!["none".into()]
        } else {
            vec!["none".into(), kind.into()]
        },
        ..StudyConfig::default()
    };
    println!("eavesdroppers against mask {kind} on scenario {}:", s.name);
    run_study(s, designs, &cfg, out)?;
    Ok(())
}

/// `paboc privacy-study`.
pub fn privacy_study_cmd(
    s: &Scenario,
    scenario_path: Option<&Path>,
    designs: &[FollowerDesign],
    out: &Path,
    doc: Option<&Path>,
    kinds: Option<&str>,
) -> anyhow::Result<()> {
    let mut cfg = StudyConfig::default();
    if let Some(k) = kinds {
        let list: Vec<String> = k.split(',').map(|x| x.trim().to_owned()).collect();
        if let Some(bad) = list.iter().find(|x| !STUDY_KINDS.contains(&x.as_str())) {
            anyhow::bail!(
                "--kinds: unknown mask kind {bad:?} (one of {})",
                STUDY_KINDS.join(", ")
            );
        }
        cfg.kinds = list;
    }
    println!(
        "privacy study on scenario {} (every mask kind × naive / model-fitting eavesdropper):",
        s.name
    );
    let report = run_study(s, designs, &cfg, out)?;
    if let Some(doc) = doc {
        let fig = copy_figure(out, doc, "privacy_study")?;
        let text = study_doc(s, scenario_path, &report, out, doc, &fig)?;
        atomic_write(doc, text.as_bytes()).with_context(|| format!("writing {}", doc.display()))?;
        println!("document written to {}", doc.display());
    }
    Ok(())
}

fn mask_description(s: &Scenario, kind: &str, key: u64) -> anyhow::Result<String> {
    let v = with_mask_kind(s, kind, key)?;
    Ok(match (&v.masking.kind, kind) {
        (_, "none") => "no mask: x_r and ζ_j are sent as they are".to_owned(),
        (MaskKind::Paper, _) => {
            let (lm, fm) = (v.leader_mask.as_ref(), v.follower_mask.as_ref());
            format!(
                "the paper's masks with the scenario's published parameters (leader φ = {}, σ = {}, δ = {}, ℘ = {:?}; follower φ = {}, σ = {}, ℘ = {:?}); the eavesdropper knows them",
                lm.map_or(0.0, |m| m.phi),
                lm.map_or(0.0, |m| m.sigma),
                lm.and_then(|m| m.delta).unwrap_or(0.0),
                lm.map(|m| m.offset.clone()).unwrap_or_default(),
                fm.map_or(0.0, |m| m.phi),
                fm.map_or(0.0, |m| m.sigma),
                fm.map(|m| m.offset.clone()).unwrap_or_default(),
            )
        }
        (MaskKind::PaperSecret, _) => "the paper's masks, parameters secret per agent: leader φ ∈ [0.2, 1], σ, δ ∈ [0.1, 0.6], follower φ ∈ [0.4φ_max, φ_max] (φ_max = 0.5 inside the observer's gain margin), σ ∈ [0.1, 0.6], ℘_k = ±[0.5, 2]; the eavesdropper fits (x(0), φ, σ, δ, ℘)".to_owned(),
        (MaskKind::MultiExp { terms, rate_min, rate_max }, _) => format!(
            "additive d_k(t) = Σ_{{m=1}}^{{{terms}}} a e^{{−λt}}cos(ωt + ψ) per component, secret a = ±[0.5, 1.5], λ ∈ [{rate_min}, {rate_max}], ω ∈ [0, 2.5] rad/s, ψ ∈ [0, 2π); the eavesdropper knows K = {terms} and fits (x(0), all a, λ, ω, ψ)"
        ),
        (MaskKind::Noise { distribution, grid, scale, decay, sensitivity, dp_delta }, _) => format!(
            "{distribution:?} noise on a {grid} s grid, scale b_n = {scale}·e^{{−{decay}t_n}}, sent as x + e^{{S(t−t_n)}}w_n; budget for adjacency radius α = {sensitivity}{}; the eavesdropper knows the scale schedule and fits x(0) by weighted least squares (weights 1/b)",
            if kind == "dp-gaussian" { format!(", δ = {dp_delta:e}") } else { String::new() }
        ),
    })
}

fn conditions(kind: &str) -> &'static str {
    match kind {
        "none" => "h = x: C1 fails (nothing is hidden); C4 holds; C5 trivially (d = 0)",
        "paper" | "paper-secret" => {
            "as in docs/masks.md: C4 for all x; C1 except on x_k = −(1+φ)℘_k/φ; C5's monotonicity only under a sign condition; C5's limit for leaders, for followers only if ϑ_j → ∞; bounded derivative holds (smooth, decaying)"
        }
        "multi-exp" => {
            "C4 for all x (slope 1); C1 for all x (|d_k(0)| ≥ 0.1Σ|a| by construction); C5's limit (|d_k| ≤ Σ|a|e^{−λ_min t}); C5's monotonicity fails (oscillates); bounded, vanishing derivative |ḋ_k| ≤ Σ|a|(λ+ω)e^{−λ_min t}"
        }
        _ => {
            "C4 for all x (slope 1); C1 with probability 1; C5's limit almost surely (scale → 0 geometrically); C5's monotonicity fails; bounded derivative fails (jumps at the grid points; between them ḋ = Sd)"
        }
    }
}

fn verdict(row: &StudyRow, horizon: f64, leader: bool) -> String {
    let d = if leader {
        row.leader_disclosure
    } else {
        row.follower_disclosure
    };
    match (d[0], d[1]) {
        (None, _) => format!("not disclosed to 10 % within {horizon:.0} s"),
        (Some(t10), None) => {
            format!("within 10 % from T = {t10:.2} s, not to 1 % within {horizon:.0} s")
        }
        (Some(t10), Some(t1)) => format!("within 10 % from T = {t10:.2} s, 1 % from {t1:.2} s"),
    }
}

fn study_doc(
    s: &Scenario,
    path: Option<&Path>,
    r: &StudyReport,
    out: &Path,
    doc: &Path,
    figure: &str,
) -> anyhow::Result<String> {
    let cfg = &r.config;
    let h = cfg.horizon;
    let mut d = String::new();
    let arg = path.map_or_else(String::new, |p| format!(" {}", p.display()));
    let _ = writeln!(
        d,
        "# Privacy of the masks: what holds against an eavesdropper who knows the protocol\n"
    );
    let _ = writeln!(
        d,
        "Generated by `paboc privacy-study{arg} --out {} --doc {}` (do not edit by hand; \
         every number below is measured by that command, seeded and reproducible). The earlier study of the \
         paper's masks alone (per-window table, naive estimate of ζ_j(T)) is `paboc eavesdrop --doc docs/eavesdrop-paper.md`.\n",
        out.display(),
        doc.display()
    );
    d.push_str(THREAT_MODEL);
    d.push('\n');
    let _ = writeln!(d, "## Set-up\n");
    let onset = s
        .attacks
        .iter()
        .map(|a| a.signal.window().0)
        .fold(f64::INFINITY, f64::min);
    let _ = writeln!(
        d,
        "Scenario `{}`, proposed protocol, {h:.0} s, the scenario's integrator; one run per mask kind. \
         Master key {:#x} (published here only so the study is reproducible), restart seed {:#x}, {} random \
         restarts besides the first start, at most {} evenly strided samples per fit, ≤ {} Levenberg–Marquardt \
         iterations per start.\n",
        s.name, cfg.key, cfg.seed, cfg.restarts, cfg.max_samples, cfg.max_iter
    );
    let _ = writeln!(d, "Masks (the same kind for every leader and follower):\n");
    for kind in &cfg.kinds {
        let _ = writeln!(d, "- **{kind}**: {}.", mask_description(s, kind, cfg.key)?);
    }
    let _ = writeln!(
        d,
        "\nEavesdroppers:\n\n\
         - **naive**: x̂_r(0) = e^{{−ST}}h_r(T) from one pinning link (every recorded T); ζ̂_j(0) = h_j(0), the first value j sends.\n\
         - **model fit**: joint nonlinear least squares (Levenberg–Marquardt, central-difference Jacobian) over the secret \
         initial value and every unknown mask parameter, seeded multi-start, at the windows T = {:?} s (leaders) and \
         T = {:?} s (followers). Leaders: from one pinning link, model h_r(t) = mask(t, e^{{St}}x_r(0)). Followers: a global \
         eavesdropper on j's in-links and one out-link re-runs j's observer (ζ̇ = Sζ + exp(ϑ)ξ̆, ϑ̇ = q‖ξ̆‖², RK4 on the \
         record grid) from the recorded in-link data and fits ζ_j(0) and the mask parameters to what j sends; it does \
         not see the observer-layer attack, so it uses only data before the first onset ({onset} s). Identifiability: \
         the Jacobian's numerical rank (singular values > 10⁻⁸·s_max) against the number of unknowns, and the condition \
         number of the Fisher information JᵀJ, worst over the leaders at T = {h:.0} s.\n\
         - Errors: ‖x̂_r(0) − x_r(0)‖/‖x_r(0)‖ and ‖ζ̂_j(0) − ζ_j(0)‖/max(‖ζ_j(0)‖, max_r‖x_r(0)‖), worst over the \
         agents; \"> {h:.0} s\" means not disclosed at that level within the horizon. Containment cost: max over followers \
         and recorded t ∈ [{}, {}] s of dist(yᵢ, Co{{±y_r}}), in brackets the same run without masks.\n",
        cfg.leader_windows,
        cfg.follower_windows,
        cfg.containment_window.0,
        cfg.containment_window.1
    );
    let _ = writeln!(d, "## The table\n");
    d.push_str(&r.markdown());
    d.push('\n');
    for run in &r.runs {
        if let Some((e1, e_end)) = run.epsilon {
            let _ = writeln!(
                d,
                "- **{}**: DP budget per leader ε(1 s) = {e1:.3e}, ε({h:.0} s) = {e_end:.3e} (run {}).",
                run.mask, run.status
            );
        }
    }
    let _ = writeln!(
        d,
        "\n![leaders' reconstruction error per mask and eavesdropper]({figure})\n\n\
         Worst leader error against the window T, log scale: per mask kind (colour) the naive estimate at every \
         recorded T (dashed) and the model fit at the study's windows (markers). Files: `{0}/privacy_study.csv`, \
         `{0}/privacy_study.json`, figure `{0}/privacy_study.{{svg,png}}`.\n",
        out.display()
    );
    let _ = writeln!(d, "## Definition 8, per mask\n");
    for kind in &cfg.kinds {
        let _ = writeln!(d, "- **{kind}**: {}.", conditions(kind));
    }
    let _ = writeln!(
        d,
        "\nChecked numerically by `crates/observer/tests/privacy_masks.rs` (seeded property tests; tolerances stated \
         there) and `crates/observer/tests/masks.rs` for the paper's forms.\n"
    );
    let _ = writeln!(
        d,
        "## Which mask protects what, for how long, at what cost\n"
    );
    let nomask = r
        .runs
        .iter()
        .find(|m| m.mask == "none")
        .and_then(|m| m.containment);
    let mut protects_leaders = Vec::new();
    let mut protects_followers = Vec::new();
    for kind in &cfg.kinds {
        let rows: Vec<&StudyRow> = r.rows.iter().filter(|x| &x.mask == kind).collect();
        let run = r.runs.iter().find(|m| &m.mask == kind);
        let cost = run.and_then(|m| m.containment);
        let _ = writeln!(d, "- **{kind}**:");
        for row in &rows {
            let _ = writeln!(
                d,
                "  - {}: x_r(0) {}; ζ_j(0) {}.",
                row.eavesdropper,
                verdict(row, h, true),
                verdict(row, h, false)
            );
        }
        let _ = writeln!(
            d,
            "  - containment: max dist over [{}, {}] s = {} (no mask: {}).",
            cfg.containment_window.0,
            cfg.containment_window.1,
            cost.map_or("-".to_owned(), |c| format!("{c:.3e}")),
            nomask.map_or("-".to_owned(), |c| format!("{c:.3e}"))
        );
        if kind != "none" {
            if rows.iter().all(|x| x.leader_disclosure[0].is_none()) {
                protects_leaders.push(kind.clone());
            }
            if rows.iter().all(|x| x.follower_disclosure[0].is_none()) {
                protects_followers.push(kind.clone());
            }
        }
    }
    let list = |v: &[String]| {
        if v.is_empty() {
            "none of them".to_owned()
        } else {
            v.join(", ")
        }
    };
    let _ = writeln!(
        d,
        "\n**Plainly.** Against both eavesdroppers, x_r(0) stays undisclosed at the 10 % level for the whole {h:.0} s \
         horizon under: {}. ζ_j(0) stays undisclosed at 10 % under: {}. Every other mask discloses the secret at \
         the time given above. Notes: ζ_j(0) = 0 by the paper's convention, so if that convention is public ζ_j(0) \
         is no secret at all; the measurements above do not use it. The DP budgets grow without bound with the \
         horizon: the leader's state e^{{St}}x_r(0) never forgets x_r(0) (S is neutral) while the noise scale \
         decays, so each new sample costs more than the previous one (the obstruction of Nozari, Tallapragada & \
         Cortés 2017 to exact convergence under DP). Not modelled: measurement noise and quantisation of the \
         transmissions, which would only hurt the eavesdropper.\n",
        list(&protects_leaders),
        list(&protects_followers)
    );
    Ok(d)
}
