//! The paper's figures, drawn from recorded runs in the one style of
//! [`crate::record::figure`]: colour = follower (or DG), line style =
//! protocol (solid proposed, dashed standard/conventional), legends outside
//! the data, decade ticks on logarithmic axes.
//!
//! | function | files (`<stem>.svg` and `.png`) | written by |
//! |---|---|---|
//! | [`topology_figure`] | `topology` | `paboc run`, `paboc compare` |
//! | [`run_figures`] | `topology`, `containment_error_<k>`, `distance`, `snapshots`, `mask_leader`, `mask_follower` (proposed), `attack_compensation` | `paboc run`, `paboc compare` (per protocol) |
//! | [`attack_compensation_figure`] | `attack_compensation` (paper runs), `microgrid_attack_compensation` | the two above and `paboc microgrid` |
//! | [`comparison_figures`] | `topology`, `compare_distance`, `compare_containment_error`, `compare_containment_error_<k>` | `paboc compare` |
//! | [`microgrid::write_figures`] | `microgrid_voltages`, `microgrid_currents` (one controller), `microgrid` (both: panels (a)–(d)) | `paboc microgrid` |
//! | [`eavesdrop_figure`] | `eavesdrop_error` | `paboc eavesdrop` |
//! | [`envelope_figure`] | `envelope` | `paboc envelope` |
//!
//! The figures read only what a run records: `RunResult.memory` channels
//! `metrics` (`esy_norm_i`, `dist_i`) and `trajectory` (`y_*`, `esy_*`,
//! `x_*`, `sent_*`, `zeta_*`, `gamma_*`), and the microgrid's `microgrid`,
//! `measures` and `secondary` channels.

mod attack;
pub mod microgrid;
mod paper;
mod studies;

pub use attack::attack_compensation_figure;
pub use paper::{comparison_figures, run_figures, topology_figure};
pub use studies::{
    EAVESDROP_MIN_WINDOW, PRIVACY_FLOOR, eavesdrop_figure, envelope_figure, privacy_study_figure,
};

use crate::record::figure::{Dash, INK_STROKE, LegendEntry, PROPOSED, STANDARD, Stroke};
use crate::scenario::Protocol;

/// The line style of a protocol: solid proposed, dashed standard.
#[must_use]
pub fn protocol_dash(p: Protocol) -> Dash {
    match p {
        Protocol::Proposed => PROPOSED,
        Protocol::Standard => STANDARD,
    }
}

/// Digits of `n` as Unicode subscripts (`12` → `₁₂`).
#[must_use]
pub fn subscript(n: usize) -> String {
    const SUB: [char; 10] = ['₀', '₁', '₂', '₃', '₄', '₅', '₆', '₇', '₈', '₉'];
    n.to_string()
        .chars()
        .map(|c| SUB[c.to_digit(10).unwrap_or(0) as usize])
        .collect()
}

/// `e^{…}` markup as readable text: `k·e^{0.2t}` → `k·exp(0.2t)`.
#[must_use]
pub fn plain_math(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(k) = rest.find("e^{") {
        let (head, tail) = rest.split_at(k);
        let Some(close) = tail.find('}') else {
            break;
        };
        // Only a standalone `e` (not the end of a word) is the exponential.
        let standalone = head.chars().last().is_none_or(|c| !c.is_alphanumeric());
        if standalone {
            out.push_str(head);
            out.push_str("exp(");
            out.push_str(&tail[3..close]);
            out.push(')');
        } else {
            out.push_str(head);
            out.push_str(&tail[..=close]);
        }
        rest = &tail[close + 1..];
    }
    out.push_str(rest);
    out
}

/// Legend entries: one line sample per agent (colour) and one per line
/// style, under two headings.
pub(crate) fn agent_style_legend(agents: &[String], styles: &[(&str, Dash)]) -> Vec<LegendEntry> {
    let mut v = vec![LegendEntry::heading("colour")];
    for (k, a) in agents.iter().enumerate() {
        v.push(LegendEntry::line(a.clone(), Stroke::palette(k)));
    }
    if !styles.is_empty() {
        v.push(LegendEntry::heading("line"));
        for (name, dash) in styles {
            v.push(LegendEntry::line(*name, INK_STROKE.dash(*dash)));
        }
    }
    v
}
