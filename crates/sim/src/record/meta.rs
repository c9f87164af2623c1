//! Self-describing outputs: the `meta` block (what produced a file: paboc
//! version, scenario path and SHA-256 of its text, integrator, seed,
//! command line) and the unit and meaning of every recorded column.
//!
//! The same [`RunMeta`] is written as `summary.json`'s `meta` object and as
//! the MCAP file's `paboc.run` metadata record; [`describe_column`] gives
//! the `units` block of `summary.json` and the `description`/`unit` of each
//! field of the MCAP schemas.
//!
//! Units: the paper's case study is stated without physical units, so its
//! states, outputs, errors and attack signals are dimensionless (`"1"`);
//! the microgrid's are SI (`V`, `A`, `V/s`). Time is in seconds everywhere.
//! A fraction (the microgrid's current-sharing error) has unit `"1"` and is
//! never a percentage: 0.05 means 5 %.

use std::collections::BTreeMap;

use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::record::ChannelSpec;

/// SHA-256 of `bytes` as 64 lower-case hex digits (FIPS 180-4, the `sha2`
/// crate).
#[must_use]
pub fn sha256_hex(bytes: &[u8]) -> String {
    hex_digest(&Sha256::digest(bytes))
}

/// A digest as lower-case hex digits, two per byte.
pub(crate) fn hex_digest(digest: &[u8]) -> String {
    use std::fmt::Write as _;
    digest
        .iter()
        .fold(String::with_capacity(2 * digest.len()), |mut s, b| {
            let _ = write!(s, "{b:02x}");
            s
        })
}

/// The integrator part of [`RunMeta`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MetaIntegrator {
    /// Method name (e.g. `ros34pw2`).
    pub method: String,
    /// Relative tolerance of the local error test.
    pub rtol: f64,
    /// Absolute tolerance of the local error test.
    pub atol: f64,
}

/// What produced a run's files.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunMeta {
    /// The `paboc` version (the workspace's package version).
    pub paboc_version: String,
    /// The scenario file as given (or the embedded default's name).
    pub scenario_path: String,
    /// SHA-256 (hex) of the scenario's text as read (before any
    /// command-line override; the overrides are in `command_line`).
    pub scenario_sha256: String,
    /// Integrator method and tolerances.
    pub integrator: MetaIntegrator,
    /// The random seed, for runs that draw random numbers (`null` otherwise).
    pub seed: Option<u64>,
    /// The process's command line (`argv`, lossily UTF-8).
    pub command_line: Vec<String>,
}

impl RunMeta {
    /// The meta block of a run of the scenario read from `scenario_path`
    /// with text `scenario_text`; the command line is this process's.
    #[must_use]
    pub fn new(
        scenario_path: &str,
        scenario_text: &str,
        method: &str,
        rtol: f64,
        atol: f64,
    ) -> RunMeta {
        RunMeta {
            paboc_version: env!("CARGO_PKG_VERSION").to_owned(),
            scenario_path: scenario_path.to_owned(),
            scenario_sha256: sha256_hex(scenario_text.as_bytes()),
            integrator: MetaIntegrator {
                method: method.to_owned(),
                rtol,
                atol,
            },
            seed: None,
            command_line: std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect(),
        }
    }

    /// With the random seed `seed`.
    #[must_use]
    pub fn with_seed(mut self, seed: u64) -> RunMeta {
        self.seed = Some(seed);
        self
    }

    /// The MCAP metadata record's map: every field as text (numbers in
    /// Rust's shortest round-trip form, the command line as a JSON array).
    #[must_use]
    pub fn to_string_map(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("paboc_version".into(), self.paboc_version.clone());
        m.insert("scenario_path".into(), self.scenario_path.clone());
        m.insert("scenario_sha256".into(), self.scenario_sha256.clone());
        m.insert("integrator.method".into(), self.integrator.method.clone());
        m.insert(
            "integrator.rtol".into(),
            format!("{:e}", self.integrator.rtol),
        );
        m.insert(
            "integrator.atol".into(),
            format!("{:e}", self.integrator.atol),
        );
        m.insert(
            "seed".into(),
            self.seed
                .map_or_else(|| "null".to_owned(), |s| s.to_string()),
        );
        m.insert(
            "command_line".into(),
            serde_json::Value::from(self.command_line.clone()).to_string(),
        );
        m
    }
}

/// Which model a channel's columns belong to (the same column name means
/// different things in the two).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DataKind {
    /// The paper's closed loop (`paboc run`, `paboc compare`).
    Paper,
    /// The DC microgrid (`paboc microgrid`).
    Microgrid,
}

/// Unit and meaning of a recorded column.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ColumnInfo {
    /// Unit (`"s"`, `"V"`, `"A"`, `"V/s"`; `"1"`: dimensionless).
    pub unit: &'static str,
    /// What the column holds.
    pub description: String,
}

/// Splits `gamma_hat_3_2` into (`gamma_hat`, [3, 2]).
pub(crate) fn split_indices(column: &str) -> (&str, Vec<usize>) {
    let mut base = column;
    let mut idx = Vec::new();
    while let Some(k) = base.rfind('_') {
        match base[k + 1..].parse::<usize>() {
            Ok(v) if !base[k + 1..].is_empty() => {
                idx.push(v);
                base = &base[..k];
            }
            _ => break,
        }
    }
    idx.reverse();
    (base, idx)
}

/// Unit and meaning of column `column` of a `kind` run; `None` for a
/// column this module does not know.
#[must_use]
pub fn describe_column(kind: DataKind, column: &str) -> Option<ColumnInfo> {
    if column == "t" {
        return Some(ColumnInfo {
            unit: "s",
            description: "simulation time".into(),
        });
    }
    let (base, idx) = split_indices(column);
    let (unit, description) = match (kind, base, idx.as_slice()) {
        (DataKind::Paper, "esy_norm", [i]) => (
            "1",
            format!("‖e^s_y,{i}‖: norm of follower {i}'s neighbourhood bipartite output containment error (eq. 17)"),
        ),
        (DataKind::Paper, "dist", [i]) => (
            "1",
            format!("distance of follower {i}'s output y_{i} to the convex hull Co{{±y_r}} of the leaders' outputs and their negatives"),
        ),
        (DataKind::Paper, "x", [a, k]) => (
            "1",
            format!("component {k} of agent {a}'s state (followers first, then leaders)"),
        ),
        (DataKind::Paper, "zeta", [i, k]) => (
            "1",
            format!("ζ_{i},{k}: follower {i}'s distributed observer estimate, component {k}"),
        ),
        (DataKind::Paper | DataKind::Microgrid, "theta", [i]) => (
            "1",
            format!("ϑ_{i}: agent {i}'s observer adaptive gain (the coupling is scaled by exp(ϑ_{i}))"),
        ),
        (DataKind::Paper, "rho", [i]) | (DataKind::Microgrid, "rho_hat", [i]) => (
            "1",
            format!("ρ̂_{i}: agent {i}'s compensator adaptive state (γ̂ scales with exp(ρ̂_{i}))"),
        ),
        (DataKind::Paper, "y", [a, k]) => (
            "1",
            format!("component {k} of agent {a}'s output (followers first, then leaders)"),
        ),
        (DataKind::Paper, "esy", [i, k]) => (
            "1",
            format!("component {k} of follower {i}'s output containment error e^s_y (eq. 17)"),
        ),
        (DataKind::Paper, "u", [i, k]) => (
            "1",
            format!("component {k} of follower {i}'s control input u_{i} (the actuator adds γᵃ)"),
        ),
        (DataKind::Paper, "sent_x", [r, k]) => (
            "1",
            format!("component {k} of the state leader {r} transmits (after its privacy mask)"),
        ),
        (DataKind::Paper, "sent_zeta", [i, k]) => (
            "1",
            format!("component {k} of the ζ follower {i} transmits (after its privacy mask)"),
        ),
        (DataKind::Paper, "gamma_a", [i, k]) => (
            "1",
            format!("γᵃ_{i},{k}: attack on follower {i}'s actuator, component {k} (added to u_{i})"),
        ),
        (DataKind::Paper, "gamma_ol", [i, k]) => (
            "1",
            format!("γᴼᴸ_{i},{k}: attack on follower {i}'s observer layer, component {k} (added to ζ̇_{i})"),
        ),
        (DataKind::Paper, "gamma_hat", [i, k]) => (
            "1",
            format!("γ̂_{i},{k}: follower {i}'s compensator estimate of γᵃ, component {k} (subtracted from u_{i}; 0 for the standard protocol)"),
        ),
        (DataKind::Microgrid, "v", [i]) => ("V", format!("bus voltage V_{i} of DG {i}")),
        (DataKind::Microgrid, "i", [i]) => ("A", format!("inductor current I_{i} of DG {i}")),
        (DataKind::Microgrid, "vbar", [i]) => (
            "V",
            format!("DG {i}'s estimate V̄_{i} of the average bus voltage"),
        ),
        (DataKind::Microgrid, "avg_error", []) => (
            "V",
            "average bus-voltage error mean_i V_i − V_ref".to_owned(),
        ),
        (DataKind::Microgrid, "dev", [i]) => ("V", format!("deviation V_{i} − V_ref of DG {i}")),
        (DataKind::Microgrid, "sharing_error", []) => (
            "1",
            "current-sharing error (max_i R_vir,i I_i − min_i R_vir,i I_i) / mean_i R_vir,i I_i, a fraction (0.05 = 5 %)".to_owned(),
        ),
        (DataKind::Microgrid, "w", [i]) => (
            "V",
            format!("DG {i}'s compensator local error w_{i} = (V_{i} − V_ref) − s_{i} (0 for the conventional layer)"),
        ),
        (DataKind::Microgrid, "gamma_hat", [i]) => (
            "V/s",
            format!("γ̂_{i}: DG {i}'s compensator estimate of γᵃ_{i} (subtracted from v̇_{i}; 0 for the conventional layer)"),
        ),
        (DataKind::Microgrid, "gamma_a", [i]) => (
            "V/s",
            format!("γᵃ_{i}: attack on DG {i}'s secondary input (added to v̇_{i})"),
        ),
        (DataKind::Microgrid, "gamma_ol", [i]) => (
            "V/s",
            format!("γᴼᴸ_{i}: attack on DG {i}'s average observer (added to V̄̇_{i})"),
        ),
        _ => return None,
    };
    Some(ColumnInfo { unit, description })
}

/// The `units` block of `summary.json`: per channel (CSV file stem / MCAP
/// topic) the unit of each column, `t` first, and the units of the
/// summary's own quantities `quantities` (`(name, unit)` pairs). Columns this
/// module does not describe get `"?"` (none of the recorded ones).
#[must_use]
pub fn units_block(
    kind: DataKind,
    channels: &[ChannelSpec],
    quantities: &[(&str, &str)],
) -> serde_json::Value {
    let mut cols = serde_json::Map::new();
    for ch in channels {
        let mut m = serde_json::Map::new();
        for c in std::iter::once("t").chain(ch.columns.iter().map(String::as_str)) {
            let unit = describe_column(kind, c).map_or("?", |i| i.unit);
            m.insert(c.to_owned(), unit.into());
        }
        cols.insert(ch.name.clone(), m.into());
    }
    let mut q = serde_json::Map::new();
    for (name, unit) in quantities {
        q.insert((*name).to_owned(), (*unit).into());
    }
    serde_json::json!({
        "dimensionless": "1",
        "columns": cols,
        "quantities": q,
    })
}

/// Serializes per-agent values as `{"<agents>": [1, 2, …], "values": [...]}`
/// (1-based labels; non-finite values as `null`).
fn labelled<S: serde::Serializer>(agents: &str, v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    use serde::ser::SerializeMap;
    let labels: Vec<usize> = (1..=v.len()).collect();
    let values: Vec<Option<f64>> = v.iter().map(|x| x.is_finite().then_some(*x)).collect();
    let mut m = s.serialize_map(Some(2))?;
    m.serialize_entry(agents, &labels)?;
    m.serialize_entry("values", &values)?;
    m.end()
}

/// `serialize_with` for per-follower arrays: `{"followers": [1, …], "values": [...]}`.
///
/// # Errors
/// The serializer's.
pub fn serialize_labelled_followers<S: serde::Serializer>(
    v: &[f64],
    s: S,
) -> Result<S::Ok, S::Error> {
    labelled("followers", v, s)
}

/// `serialize_with` for per-DG arrays: `{"dgs": [1, …], "values": [...]}`.
///
/// # Errors
/// The serializer's.
pub fn serialize_labelled_dgs<S: serde::Serializer>(v: &[f64], s: S) -> Result<S::Ok, S::Error> {
    labelled("dgs", v, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_of_known_strings() {
        // FIPS 180-4 test vectors.
        assert_eq!(
            sha256_hex(b"abc"),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            sha256_hex(b""),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
    }

    #[test]
    fn labelled_arrays_name_their_agents() {
        #[derive(Serialize)]
        struct S {
            #[serde(serialize_with = "serialize_labelled_followers")]
            d: Vec<f64>,
        }
        let v = serde_json::to_value(S {
            d: vec![0.5, f64::NAN],
        })
        .unwrap();
        assert_eq!(
            v,
            serde_json::json!({"d": {"followers": [1, 2], "values": [0.5, null]}})
        );
    }

    #[test]
    fn indices_are_split_from_the_end() {
        assert_eq!(split_indices("gamma_hat_3_2"), ("gamma_hat", vec![3, 2]));
        assert_eq!(split_indices("sharing_error"), ("sharing_error", vec![]));
        assert_eq!(split_indices("esy_norm_12"), ("esy_norm", vec![12]));
    }

    #[test]
    fn units_differ_between_the_models() {
        let p = describe_column(DataKind::Paper, "gamma_a_1_2").unwrap();
        let m = describe_column(DataKind::Microgrid, "gamma_a_1").unwrap();
        assert_eq!((p.unit, m.unit), ("1", "V/s"));
        assert_eq!(
            describe_column(DataKind::Microgrid, "v_3").unwrap().unit,
            "V"
        );
        assert!(describe_column(DataKind::Paper, "v_3").is_none());
        assert!(describe_column(DataKind::Paper, "gamma_a_1").is_none());
    }
}
