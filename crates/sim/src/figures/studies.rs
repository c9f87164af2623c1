//! The study figures: the eavesdropper's reconstruction error against the
//! observation window, and the attack envelope.

use std::path::{Path, PathBuf};

use crate::SimError;
use crate::eavesdrop::EavesdropReport;
use crate::envelope::{EnvelopeConfig, EnvelopeRow};
use crate::figures::plain_math;
use crate::record::figure::{
    Dot, DotChart, DotRow, INK, LEADER, LegendEntry, LineChart, MarkerShape, NEGATIVE, POSITIVE,
    Stroke, YScale, colour, dot_chart, line_chart,
};
use crate::run::RunStatus;

/// Windows shorter than this are not drawn in the eavesdropper figure:
/// ζ_j(T) starts at 0, so the relative error of the sent value is
/// unbounded as T → 0 (10¹² at the first samples, from the 10⁻¹² floor of
/// the denominator), which would flatten every other curve.
pub const EAVESDROP_MIN_WINDOW: f64 = 0.25;

/// Writes `eavesdrop_error.{svg,png}` into `dir`: the worst relative
/// reconstruction error over the leaders and the followers against the
/// observation window T, log scale, for the simple estimates (continuous,
/// every recorded T) and the least-squares fit (at the study's windows).
/// Returns the stem.
///
/// # Errors
/// A figure that cannot be written.
pub fn eavesdrop_figure(report: &EavesdropReport, dir: &Path) -> Result<PathBuf, SimError> {
    let (t, lead, fol) = &report.series;
    // Worst over the leaders of the fit's error, per window.
    let mut windows: Vec<f64> = report.leaders.iter().map(|r| r.t_window).collect();
    windows.sort_by(f64::total_cmp);
    windows.dedup();
    let worst = |f: &dyn Fn(&crate::eavesdrop::LeaderRow) -> f64| -> Vec<f64> {
        windows
            .iter()
            .map(|&w| {
                report
                    .leaders
                    .iter()
                    .filter(|r| r.t_window == w)
                    .map(f)
                    .fold(f64::NEG_INFINITY, f64::max)
            })
            .collect()
    };
    let lsq = worst(&|r| r.lsq_error);
    let t_max = t
        .last()
        .copied()
        .unwrap_or(1.0)
        .max(EAVESDROP_MIN_WINDOW * 2.0);
    let cut_peak = t
        .iter()
        .zip(fol)
        .filter(|(t, _)| **t < EAVESDROP_MIN_WINDOW)
        .map(|(_, v)| *v)
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    let chart = LineChart::new(
        "Eavesdropper on the masked links (proposed protocol): reconstruction error",
        "observation window T (s)",
        "relative error of the estimate (worst agent)",
    )
    .y_scale(YScale::Log)
    .x_window(EAVESDROP_MIN_WINDOW, t_max)
    .styled(
        "leaders' x_r(0): simple exp(−ST)·h_r(T)",
        t,
        lead,
        Stroke::new(LEADER),
    )
    .with_points(
        "leaders' x_r(0): least-squares fit",
        &windows,
        &lsq,
        Stroke::new(colour(0)).dash(crate::record::figure::Dash::Dashed),
        MarkerShape::Diamond,
    )
    .styled(
        "followers' ζ_j(T): sent value h_j(T)",
        t,
        fol,
        Stroke::new(colour(2)),
    )
    .note(format!(
        "Windows T < {EAVESDROP_MIN_WINDOW} s are not drawn: ζ_j(0) = 0, so the follower's relative error is unbounded as T → 0 \
         (up to {} there).\nThe fit is evaluated at the study's windows T = {} s.",
        crate::record::figure::style::tick_label(cut_peak),
        windows
            .iter()
            .map(|w| crate::record::figure::style::tick_label(*w))
            .collect::<Vec<_>>()
            .join(", ")
    ));
    let stem = dir.join("eavesdrop_error");
    line_chart(&stem, &chart)?;
    Ok(stem)
}

use plotters::style::RGBColor;

const INCONCLUSIVE: RGBColor = RGBColor(150, 150, 150);

fn verdict_colour(v: &str) -> RGBColor {
    match v {
        "holds" => POSITIVE,
        "fails" => NEGATIVE,
        _ => INCONCLUSIVE,
    }
}

const SHAPES: [MarkerShape; 3] = [
    MarkerShape::Circle,
    MarkerShape::Diamond,
    MarkerShape::Square,
];

/// Writes `envelope.{svg,png}` into `dir`: per case, the max distance to
/// the hull after the onset transient of each integrator's run (marker
/// shape = integrator, filled = the run completed, colour = the case's
/// verdict), cases inside and outside Assumption 6 in two sections, the
/// containment threshold as a vertical line. Returns the stem.
///
/// # Errors
/// A figure that cannot be written.
pub fn envelope_figure(
    rows: &[EnvelopeRow],
    cfg: &EnvelopeConfig,
    dir: &Path,
) -> Result<PathBuf, SimError> {
    let mut out_rows = Vec::new();
    for (inside, heading) in [
        (true, "inside Assumption 6"),
        (false, "outside Assumption 6"),
    ] {
        let sel: Vec<&EnvelopeRow> = rows
            .iter()
            .filter(|r| r.inside_assumption_6 == inside)
            .collect();
        if sel.is_empty() {
            continue;
        }
        out_rows.push(DotRow {
            label: heading.to_owned(),
            dots: Vec::new(),
            heading: true,
        });
        for r in sel {
            out_rows.push(DotRow {
                label: plain_math(&r.name),
                dots: r
                    .runs
                    .iter()
                    .enumerate()
                    .map(|(k, run)| Dot {
                        value: run.max_dist_after,
                        shape: SHAPES[k % SHAPES.len()],
                        colour: verdict_colour(&r.verdict),
                        filled: run.status == RunStatus::Completed,
                    })
                    .collect(),
                heading: false,
            });
        }
    }
    let mut legend = vec![LegendEntry::heading("integrator (shape)")];
    if let Some(first) = rows.first() {
        for (k, run) in first.runs.iter().enumerate() {
            legend.push(LegendEntry::marker(
                run.integrator.clone(),
                SHAPES[k % SHAPES.len()],
                INK,
                true,
            ));
        }
    }
    legend.push(LegendEntry::marker(
        "hollow: run stopped early",
        MarkerShape::Circle,
        INK,
        false,
    ));
    legend.push(LegendEntry::heading("containment (colour)"));
    for v in ["holds", "fails", "inconclusive"] {
        if rows.iter().any(|r| r.verdict == v) {
            legend.push(LegendEntry::patch(v, verdict_colour(v), verdict_colour(v)));
        }
    }
    let spec = DotChart {
        title: "Attack envelope of the proposed protocol: max distance to the hull after the onset"
            .to_owned(),
        x_label: format!(
            "max over followers and t ∈ [{}, end] s of dist(y_i, Co{{±y_r}})",
            cfg.window_start
        ),
        rows: out_rows,
        threshold: Some((cfg.threshold, format!("threshold {}", cfg.threshold))),
        legend,
        note: format!(
            "Attack on both layers from t = {} s. \"no value\": the run stopped before t = {} s.",
            cfg.onset, cfg.window_start
        ),
        size: (1500, 820),
    };
    let stem = dir.join("envelope");
    dot_chart(&stem, &spec)?;
    Ok(stem)
}

/// Floor of the privacy-study figure's log axis (errors at round-off level
/// are drawn here).
pub const PRIVACY_FLOOR: f64 = 1e-12;

/// Writes `privacy_study.{svg,png}` into `dir`: per mask kind (colour), the
/// worst leader error of the model-fitting eavesdropper at the study's
/// windows (markers) and of the naive estimate e^{−ST}h(T) at every recorded
/// T (dashed), log scale, floored at [`PRIVACY_FLOOR`]. Returns the stem.
///
/// # Errors
/// A figure that cannot be written.
pub fn privacy_study_figure(
    report: &crate::eavesdrop::study::StudyReport,
    dir: &Path,
) -> Result<PathBuf, SimError> {
    let floor = |v: f64| {
        if v.is_finite() {
            v.max(PRIVACY_FLOOR)
        } else {
            1e3
        }
    };
    #[allow(
        clippy::type_complexity,
        reason = "one row per mask: name and four series, local"
    )]
    let data: Vec<(String, Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>)> = report
        .runs
        .iter()
        .map(|r| {
            let (t, e) = &r.leader_naive;
            // Thin the naive series to ≤ 400 points (the figure's resolution).
            let stride = t.len().div_ceil(400).max(1);
            let nt: Vec<f64> = t.iter().step_by(stride).copied().collect();
            let ne: Vec<f64> = e.iter().step_by(stride).map(|v| floor(*v)).collect();
            let ft: Vec<f64> = r.leader_fit.iter().map(|w| w.0).collect();
            let fe: Vec<f64> = r.leader_fit.iter().map(|w| floor(w.1)).collect();
            (r.mask.clone(), nt, ne, ft, fe)
        })
        .collect();
    let mut chart = LineChart::new(
        "Leaders' x_r(0) under each mask: naive and model-fitting eavesdropper",
        "observation window T (s)",
        "relative error of x̂_r(0) (worst leader)",
    )
    .y_scale(YScale::Log)
    .x_window(EAVESDROP_MIN_WINDOW, report.config.horizon);
    let shapes = [
        MarkerShape::Circle,
        MarkerShape::Square,
        MarkerShape::Triangle,
        MarkerShape::Diamond,
    ];
    for (k, (mask, nt, ne, ft, fe)) in data.iter().enumerate() {
        chart = chart
            .styled(
                format!("{mask}: naive"),
                nt,
                ne,
                Stroke::new(colour(k)).dash(crate::record::figure::Dash::Dashed),
            )
            .with_points(
                format!("{mask}: model fit"),
                ft,
                fe,
                Stroke::new(colour(k)),
                shapes[k % shapes.len()],
            );
    }
    chart = chart.note(format!(
        "Errors below {PRIVACY_FLOOR:e} (round-off) are drawn at {PRIVACY_FLOOR:e}; a failed fit at 10³. \
         Key and seeds as in docs/privacy.md."
    ));
    let stem = dir.join("privacy_study");
    line_chart(&stem, &chart)?;
    Ok(stem)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::design::design_all;
    use crate::envelope::envelope;
    use crate::scenario::Scenario;

    /// The envelope figure from a real (shortened) study: two cases, one
    /// inside and one outside Assumption 6, both integrators.
    #[test]
    fn envelope_figure_is_written_from_a_study() {
        let s = Scenario::paper();
        let designs = design_all(&s).expect("designs");
        let mut cfg = EnvelopeConfig::standard(s.followers.len(), s.s.nrows());
        cfg.cases = vec![cfg.cases[1].clone(), cfg.cases[10].clone()];
        for c in &mut cfg.cases {
            c.t_end = Some(13.0);
        }
        cfg.integrators = vec![None, Some(2e-3)];
        let rows = envelope(&s, &designs, &cfg, &mut |_, _| {}).expect("envelope");
        let dir = std::env::temp_dir().join(format!("paboc-env-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let stem = envelope_figure(&rows, &cfg, &dir).expect("figure");
        let svg = std::fs::read_to_string(stem.with_extension("svg")).expect("svg");
        let png = std::fs::read(stem.with_extension("png")).expect("png");
        assert_eq!(&png[..4], b"\x89PNG");
        assert!(png.len() > 20_000 && svg.len() > 20_000);
        for want in [
            "inside Assumption 6",
            "outside Assumption 6",
            "k·exp(0.05t), all followers",
            "threshold 1",
            "rk4 h=0.002",
            "integrator (shape)",
            "containment (colour)",
        ] {
            assert!(
                svg.contains(&format!("aria-label=\"{want}\"")),
                "{want} missing"
            );
        }
        assert!(!svg.contains("e^{"), "markup left in the figure");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn markup_becomes_readable_text() {
        assert_eq!(plain_math("k·e^{0.2t}, all"), "k·exp(0.2t), all");
        assert_eq!(plain_math("±k·e^{0.05t²}"), "±k·exp(0.05t²)");
        assert_eq!(plain_math("no markup"), "no markup");
        assert_eq!(plain_math("x_re^{2}"), "x_re^{2}");
    }
}
