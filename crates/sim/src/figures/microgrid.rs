//! The DC-microgrid figures: bus voltages and inductor currents of the
//! four DGs (colour = DG), conventional (dashed) and proposed (solid)
//! secondary control, with the voltage reference V_ref drawn as a
//! reference line.
//!
//! V_ref is read from the recorded data: the `metrics` channel holds
//! `dev_i = V_i − V_ref` next to `v_i` in the `trajectory` channel, so
//! `V_ref = v_1 − dev_1` at any recorded time.

use std::path::{Path, PathBuf};

use crate::SimError;
use crate::figures::{agent_style_legend, attack_compensation_figure};
use crate::microgrid::{MG_METRICS, MG_SECONDARY, MG_TRAJECTORY, MgResult};
use crate::record::figure::{
    Dash, INK, LineChart, LinePanels, PROPOSED, STANDARD, Stroke, line_chart, line_panels,
};

/// The line style of a controller name: dashed conventional, solid otherwise.
fn dash_of(controller: &str) -> Dash {
    if controller == "conventional" {
        STANDARD
    } else {
        PROPOSED
    }
}

/// V_ref recovered from the recorded channels (see the module docs).
fn v_ref(res: &MgResult) -> Option<f64> {
    let mg = res.memory.channel(MG_TRAJECTORY)?;
    let ms = res.memory.channel(MG_METRICS)?;
    let v = mg.column("v_1")?;
    let d = ms.column("dev_1")?;
    v.iter().zip(d).map(|(a, b)| a - b).find(|x| x.is_finite())
}

fn n_dgs(res: &MgResult) -> usize {
    res.memory.channel(MG_TRAJECTORY).map_or(0, |ch| {
        ch.spec
            .columns
            .iter()
            .filter(|c| c.starts_with("v_"))
            .count()
    })
}

/// One panel: bus voltages (`voltage`) or inductor currents of one run.
fn panel<'a>(
    title: String,
    controller: &str,
    res: &'a MgResult,
    voltage: bool,
    onset: Option<f64>,
) -> LineChart<'a> {
    let (prefix, y_label) = if voltage {
        ("v_", "bus voltage V_i (V)")
    } else {
        ("i_", "inductor current I_i (A)")
    };
    let mut chart = LineChart::new(title, "t (s)", y_label);
    let dash = dash_of(controller);
    if let Some(ch) = res.memory.channel(MG_TRAJECTORY) {
        for i in 1..=n_dgs(res) {
            if let Some(y) = ch.column(&format!("{prefix}{i}")) {
                chart = chart.styled(
                    format!("DG {i}"),
                    ch.t.as_slice(),
                    y,
                    Stroke::palette(i - 1).dash(dash),
                );
            }
        }
    }
    if voltage {
        // Diverging voltages (the attacked conventional layer) run along the
        // border instead of flattening the others.
        chart.y_clamp = Some((20.0, 60.0));
        if let Some(v) = v_ref(res) {
            chart = chart.reference(
                v,
                format!("V_ref = {} V", crate::record::figure::style::tick_label(v)),
                Stroke::new(INK).width(1).dash(Dash::Dotted),
            );
        }
    }
    if let Some(o) = onset {
        chart = chart.marker(o, "attack onset");
    }
    chart
}

/// Writes the microgrid figures of one or more runs into `dir`; `runs` are
/// `(controller name, result)`.
///
/// - One run: `microgrid_voltages.{svg,png}` and `microgrid_currents.{svg,png}`,
///   titled with the controller.
/// - Several runs: `microgrid.{svg,png}`, the paper's panels: per run (a row)
///   its bus voltages and its inductor currents, captioned (a), (b), (c), …
///
/// Returns the stems written.
///
/// # Errors
/// [`SimError::Record`] from the figure backend.
pub fn write_figures(
    dir: &Path,
    runs: &[(&str, &MgResult)],
    onset: Option<f64>,
) -> Result<Vec<PathBuf>, SimError> {
    let mut out = Vec::new();
    // The attacks against the compensator's estimate: from the proposed run
    // when there is one (the conventional layer has no compensator).
    if let Some((name, res)) = runs
        .iter()
        .find(|(n, _)| *n == "proposed")
        .or_else(|| runs.first())
        && let Some(ch) = res.memory.channel(MG_SECONDARY)
    {
        let title = if *name == "proposed" {
            "DC microgrid: the attacks on each DG and the compensator's estimate γ̂ (proposed secondary control)".to_owned()
        } else {
            format!(
                "DC microgrid: the attacks on each DG ({name} secondary control: no compensator, γ̂ = 0)"
            )
        };
        out.extend(attack_compensation_figure(
            dir,
            "microgrid_attack_compensation",
            &title,
            ch,
            n_dgs(res),
            "DG",
            onset,
        )?);
    }
    if let [(name, res)] = runs {
        for (stem, voltage, what) in [
            ("microgrid_voltages", true, "Bus voltages"),
            ("microgrid_currents", false, "Inductor currents"),
        ] {
            let chart = panel(
                format!("{what}, {name} secondary control"),
                name,
                res,
                voltage,
                onset,
            );
            let path = dir.join(stem);
            line_chart(&path, &chart)?;
            out.push(path);
        }
        return Ok(out);
    }
    if runs.is_empty() {
        return Ok(out);
    }
    let mut panels = Vec::new();
    let mut letter = b'a';
    for (name, res) in runs {
        for (voltage, what) in [(true, "bus voltages"), (false, "inductor currents")] {
            panels.push(panel(
                format!("({}) {name} control: {what}", letter as char),
                name,
                res,
                voltage,
                onset,
            ));
            letter = letter.saturating_add(1);
        }
    }
    let n = runs.iter().map(|(_, r)| n_dgs(r)).max().unwrap_or(0);
    let dgs: Vec<String> = (1..=n).map(|i| format!("DG {i}")).collect();
    let mut styles: Vec<(&str, Dash)> = Vec::new();
    for (name, _) in runs {
        if !styles.iter().any(|(s, _)| s == name) {
            styles.push((name, dash_of(name)));
        }
    }
    let mut legend = agent_style_legend(&dgs, &styles);
    if let Some(v) = runs.iter().find_map(|(_, r)| v_ref(r)) {
        legend.push(crate::record::figure::LegendEntry::line(
            format!("V_ref = {} V", crate::record::figure::style::tick_label(v)),
            Stroke::new(INK).width(1).dash(Dash::Dotted),
        ));
    }
    let spec = LinePanels {
        title: format!(
            "DC microgrid under attack: {} secondary control",
            runs.iter()
                .map(|(n, _)| *n)
                .collect::<Vec<_>>()
                .join(" against ")
        ),
        panels,
        columns: 2,
        legend,
        note: "Bus voltages are clamped to [20, 60] V (a trace beyond runs along the border)."
            .to_owned(),
        size: (1500, 1000),
    };
    let path = dir.join("microgrid");
    line_panels(&path, &spec)?;
    out.push(path);
    Ok(out)
}
