//! Plain description of a microgrid, as a scenario file gives it.

use serde::{Deserialize, Serialize};

use super::control::PrimaryDesign;

/// The current limit of a DG when its spec gives none: ±2·I_rated.
pub const DEFAULT_CURRENT_LIMIT_FACTOR: f64 = 2.0;

/// A microgrid description: one DG per bus (bus i is DG i's output
/// capacitor), resistive lines, and the primary-control design rule.
/// Deserialises with unknown fields rejected; [`Self::case_study`] holds the
/// values of the case study (`scenarios/microgrid.toml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MicrogridSpec {
    /// Rated and reference bus voltage V_ref (V), common to all DGs.
    pub v_ref: f64,
    /// The DGs, bus i = DG i (1-based labels in the order given).
    pub dgs: Vec<DgSpec>,
    /// The lines, with 1-based bus labels.
    #[serde(default)]
    pub lines: Vec<LineSpec>,
    /// Loop-shaping rule for every DG's primary control (defaults if absent).
    #[serde(default)]
    pub primary: PrimaryDesign,
}

/// One DG: its buck converter, droop, rating and local load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DgSpec {
    /// Input voltage V_in (V).
    pub v_in: f64,
    /// Inductance L (H).
    pub inductance: f64,
    /// Inductor series resistance R_s (Ω).
    pub series_resistance: f64,
    /// Output capacitance C (F).
    pub capacitance: f64,
    /// Switching frequency (Hz), informational for the averaged model.
    pub switching_frequency: f64,
    /// Rated current I_rated (A).
    pub rated_current: f64,
    /// Virtual (droop) resistance R_vir (Ω).
    pub r_vir: f64,
    /// Local load resistance to ground (Ω); absent: no load.
    #[serde(default)]
    pub load_resistance: Option<f64>,
    /// Duty limits [d_min, d_max] (default [0, 1]).
    #[serde(default = "default_duty_limits")]
    pub duty_limits: [f64; 2],
    /// Current-reference limits [i_min, i_max] (A); default
    /// ±[`DEFAULT_CURRENT_LIMIT_FACTOR`]·I_rated.
    #[serde(default)]
    pub current_limits: Option<[f64; 2]>,
}

fn default_duty_limits() -> [f64; 2] {
    [0.0, 1.0]
}

/// A resistive line between two buses (1-based labels).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineSpec {
    /// One end (1-based bus label).
    pub from: usize,
    /// The other end (1-based bus label).
    pub to: usize,
    /// Resistance (Ω).
    pub resistance: f64,
}

impl MicrogridSpec {
    /// The case study: four buck converters from V_in = 80 V (L = 2.64 mH
    /// with 0.05 Ω, C = 2.2 mF, 60 kHz), I_rated = (6, 3, 3, 6) A, R_vir =
    /// (2, 4, 4, 2) Ω, a 10 Ω load per bus, ring 1–2–3–4–1 of 0.1 Ω lines,
    /// V_ref = 48 V, default primary design.
    /// See the examples on [`Microgrid::from_spec`](super::Microgrid::from_spec) and the [module docs](super).
    pub fn case_study() -> Self {
        let dg = |rated_current: f64, r_vir: f64| DgSpec {
            v_in: 80.0,
            inductance: 2.64e-3,
            series_resistance: 0.05,
            capacitance: 2.2e-3,
            switching_frequency: 60e3,
            rated_current,
            r_vir,
            load_resistance: Some(10.0),
            duty_limits: default_duty_limits(),
            current_limits: None,
        };
        let line = |from, to| LineSpec {
            from,
            to,
            resistance: 0.1,
        };
        Self {
            v_ref: 48.0,
            dgs: vec![dg(6.0, 2.0), dg(3.0, 4.0), dg(3.0, 4.0), dg(6.0, 2.0)],
            lines: vec![line(1, 2), line(2, 3), line(3, 4), line(4, 1)],
            primary: PrimaryDesign::default(),
        }
    }
}
