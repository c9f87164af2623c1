//! The "attack and compensation" figure kind: per agent (a panel), the true
//! attack on the actuator γᵃ (solid), the compensator's estimate γ̂ of it
//! (dashed) and the attack on the observer layer γᴼᴸ (dotted); colour =
//! vector component, on a symmetric-log axis (EU-FDI attacks grow like
//! k·exp(κt)).
//!
//! Drawn from the recorded columns: `gamma_a_<i>_<k>`, `gamma_hat_<i>_<k>`,
//! `gamma_ol_<i>_<k>` of a paper run's `trajectory` channel, and
//! `gamma_a_<i>`, `gamma_hat_<i>`, `gamma_ol_<i>` of the microgrid's
//! `secondary` channel.

use std::path::{Path, PathBuf};

use crate::SimError;
use crate::figures::subscript;
use crate::record::ChannelData;
use crate::record::figure::{
    Dash, INK_STROKE, LegendEntry, LineChart, LinePanels, Stroke, YScale, line_panels,
};

/// The three recorded signals and their line styles.
const SIGNALS: [(&str, &str, Dash); 3] = [
    ("gamma_a", "γᵃ: attack on the actuator", Dash::Solid),
    ("gamma_hat", "γ̂: compensator's estimate", Dash::Dashed),
    (
        "gamma_ol",
        "γᴼᴸ: attack on the observer layer",
        Dash::Dotted,
    ),
];

/// The column of signal `prefix` for agent `i` (1-based), component `k`
/// (1-based; `None`: a scalar signal `<prefix>_<i>`).
fn column_name(prefix: &str, i: usize, k: Option<usize>) -> String {
    match k {
        Some(k) => format!("{prefix}_{i}_{k}"),
        None => format!("{prefix}_{i}"),
    }
}

/// The components recorded for agent `i` under any of the three signals:
/// `[None]` for scalar columns, `[Some(1), …]` for vector ones, empty when
/// nothing is recorded.
fn components(ch: &ChannelData, i: usize) -> Vec<Option<usize>> {
    if SIGNALS
        .iter()
        .any(|(p, _, _)| ch.column(&column_name(p, i, None)).is_some())
    {
        return vec![None];
    }
    let mut out = Vec::new();
    let mut k = 1;
    while SIGNALS
        .iter()
        .any(|(p, _, _)| ch.column(&column_name(p, i, Some(k))).is_some())
    {
        out.push(Some(k));
        k += 1;
    }
    out
}

/// `true` if any value of agent `i`'s signals is non-zero (a finite
/// non-zero value or a non-finite one).
fn active(ch: &ChannelData, i: usize, comps: &[Option<usize>]) -> bool {
    SIGNALS.iter().any(|(p, _, _)| {
        comps.iter().any(|&k| {
            ch.column(&column_name(p, i, k))
                .is_some_and(|c| c.iter().any(|&v| v != 0.0))
        })
    })
}

/// Writes `<dir>/<stem>.{svg,png}`: one panel per agent `1..=agents` of
/// `ch` whose attacks or estimate are not identically zero (all agents
/// when none is), captioned `"<agent_word> i"`. Returns the stem, or `None`
/// when `ch` records none of the signals.
///
/// # Errors
/// [`SimError::Record`] from the figure backend.
pub fn attack_compensation_figure(
    dir: &Path,
    stem: &str,
    title: &str,
    ch: &ChannelData,
    agents: usize,
    agent_word: &str,
    onset: Option<f64>,
) -> Result<Option<PathBuf>, SimError> {
    let comps: Vec<Vec<Option<usize>>> = (1..=agents).map(|i| components(ch, i)).collect();
    let recorded: Vec<usize> = (1..=agents).filter(|&i| !comps[i - 1].is_empty()).collect();
    if recorded.is_empty() {
        return Ok(None);
    }
    let mut shown: Vec<usize> = recorded
        .iter()
        .copied()
        .filter(|&i| active(ch, i, &comps[i - 1]))
        .collect();
    if shown.is_empty() {
        shown = recorded;
    }
    let t = ch.t.as_slice();
    let mut panels = Vec::new();
    let mut max_comp = 0;
    for &i in &shown {
        let mut chart = LineChart::new(
            format!("{agent_word} {i}"),
            "t (s)",
            format!("γᵃ{0}, γ̂{0}, γᴼᴸ{0}", subscript(i)),
        )
        .y_scale(YScale::Symlog { linthresh: 0.1 });
        for &k in &comps[i - 1] {
            let colour = k.map_or(0, |k| k - 1);
            max_comp = max_comp.max(colour + 1);
            for (prefix, _, dash) in SIGNALS {
                if let Some(col) = ch.column(&column_name(prefix, i, k)) {
                    chart = chart.styled("", t, col, Stroke::palette(colour).dash(dash));
                }
            }
        }
        if let Some(o) = onset {
            chart = chart.marker(o, "attack onset");
        }
        panels.push(chart);
    }
    let mut legend = vec![LegendEntry::heading("line")];
    for (_, label, dash) in SIGNALS {
        legend.push(LegendEntry::line(label, INK_STROKE.dash(dash)));
    }
    if max_comp > 1 {
        legend.push(LegendEntry::heading("colour"));
        for k in 0..max_comp {
            legend.push(LegendEntry::line(
                format!("component {}", k + 1),
                Stroke::palette(k),
            ));
        }
    }
    let columns = panels.len().min(3);
    let rows = panels.len().div_ceil(columns.max(1)) as u32;
    let spec = LinePanels {
        title: title.to_owned(),
        panels,
        columns,
        legend,
        note: String::new(),
        size: (1500, 160 + 360 * rows.max(1)),
    };
    let path = dir.join(stem);
    line_panels(&path, &spec)?;
    Ok(Some(path))
}
