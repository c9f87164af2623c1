//! `Scenario` (paper-kind and microgrid-kind scenario files with overrides),
//! `check` and `design`.

use std::path::PathBuf;

use paboc_sim::microgrid::{MICROGRID_NAME, MICROGRID_TOML, MicrogridScenario};
use paboc_sim::scenario::overrides::{Override, parse_with};
use paboc_sim::scenario::{PAPER_NAME, PAPER_TOML, Scenario as RsScenario, ScenarioError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{self, PabocError};

/// The validated content, by scenario kind.
#[derive(Clone)]
pub enum Parsed {
    /// A paper-kind scenario (leaders, followers, signed digraph).
    Paper(Box<RsScenario>),
    /// The DC-microgrid kind (`kind = "microgrid"`).
    Microgrid(Box<MicrogridScenario>),
}

/// A scenario: the file's text, the overrides applied to it, and the
/// validated result. Immutable from Rust's side except through `set`.
#[pyclass(module = "paboc._paboc", name = "Scenario")]
#[derive(Clone)]
pub struct Scenario {
    source: String,
    file: String,
    microgrid: bool,
    overrides: Vec<Override>,
    /// The validated scenario.
    pub parsed: Parsed,
}

fn looks_like_microgrid(src: &str) -> bool {
    src.parse::<toml::Table>()
        .ok()
        .and_then(|t| {
            t.get("kind")
                .and_then(|k| k.as_str().map(|s| s == "microgrid"))
        })
        .unwrap_or(false)
}

fn build(
    src: &str,
    file: &str,
    microgrid: bool,
    ovs: &[Override],
) -> Result<Parsed, ScenarioError> {
    if microgrid {
        parse_with(src, file, ovs, MicrogridScenario::from_toml_str)
            .map(|s| Parsed::Microgrid(Box::new(s)))
    } else {
        parse_with(src, file, ovs, RsScenario::from_toml_str).map(|s| Parsed::Paper(Box::new(s)))
    }
}

impl Scenario {
    fn new(py: Python<'_>, source: String, file: String, kind: Option<&str>) -> PyResult<Self> {
        let microgrid = match kind {
            None | Some("auto") => looks_like_microgrid(&source),
            Some("paper") => false,
            Some("microgrid") => true,
            Some(other) => {
                return Err(PabocError::new_err(format!(
                    "kind must be 'auto', 'paper' or 'microgrid', not {other:?}"
                )));
            }
        };
        let parsed =
            build(&source, &file, microgrid, &[]).map_err(|e| errors::scenario_error(py, &e))?;
        Ok(Scenario {
            source,
            file,
            microgrid,
            overrides: Vec::new(),
            parsed,
        })
    }

    /// The paper-kind scenario, or a `ScenarioError` naming the kind found.
    pub fn paper_kind(&self) -> PyResult<&RsScenario> {
        match &self.parsed {
            Parsed::Paper(s) => Ok(&**s),
            Parsed::Microgrid(_) => Err(errors::ScenarioError::new_err(format!(
                "{}: a microgrid scenario; use paboc.microgrid() for it",
                self.file
            ))),
        }
    }

    /// The microgrid scenario, or a `ScenarioError`.
    pub fn microgrid_kind(&self) -> PyResult<&MicrogridScenario> {
        match &self.parsed {
            Parsed::Microgrid(s) => Ok(&**s),
            Parsed::Paper(_) => Err(errors::ScenarioError::new_err(format!(
                "{}: not a microgrid scenario (no kind = \"microgrid\")",
                self.file
            ))),
        }
    }

    /// A copy with more overrides, validated.
    pub fn with_more(&self, py: Python<'_>, more: &[(String, String)]) -> PyResult<Scenario> {
        let mut ovs = self.overrides.clone();
        for (k, v) in more {
            ovs.push(Override::new(k, v).map_err(|e| {
                errors::scenario_error(
                    py,
                    &ScenarioError {
                        file: self.file.clone(),
                        line: 0,
                        column: 0,
                        field: k.clone(),
                        message: e.to_string(),
                    },
                )
            })?);
        }
        let parsed = build(&self.source, &self.file, self.microgrid, &ovs)
            .map_err(|e| errors::scenario_error(py, &e))?;
        Ok(Scenario {
            overrides: ovs,
            parsed,
            ..self.clone()
        })
    }
}

#[pymethods]
impl Scenario {
    /// Reads and validates a scenario file (kind: 'auto', 'paper' or 'microgrid').
    #[staticmethod]
    #[pyo3(signature = (path, kind = None))]
    fn from_file(py: Python<'_>, path: PathBuf, kind: Option<&str>) -> PyResult<Self> {
        let file = path.display().to_string();
        let source = std::fs::read_to_string(&path).map_err(|e| {
            errors::scenario_error(
                py,
                &ScenarioError {
                    file: file.clone(),
                    line: 0,
                    column: 0,
                    field: String::new(),
                    message: format!("cannot read: {e}"),
                },
            )
        })?;
        Scenario::new(py, source, file, kind)
    }

    /// Parses and validates scenario text; `file` names it in error messages.
    #[staticmethod]
    #[pyo3(signature = (text, file = "<string>", kind = None))]
    fn from_toml(py: Python<'_>, text: String, file: &str, kind: Option<&str>) -> PyResult<Self> {
        Scenario::new(py, text, file.to_owned(), kind)
    }

    /// The paper's case study (scenarios/paper.toml, embedded).
    #[staticmethod]
    fn paper(py: Python<'_>) -> PyResult<Self> {
        Scenario::new(
            py,
            PAPER_TOML.to_owned(),
            PAPER_NAME.to_owned(),
            Some("paper"),
        )
    }

    /// The DC-microgrid case study (scenarios/microgrid.toml, embedded).
    #[staticmethod]
    fn microgrid(py: Python<'_>) -> PyResult<Self> {
        Scenario::new(
            py,
            MICROGRID_TOML.to_owned(),
            MICROGRID_NAME.to_owned(),
            Some("microgrid"),
        )
    }

    /// Native: a validated copy with `(key, toml_text)` overrides appended.
    fn _with_overrides(&self, py: Python<'_>, more: Vec<(String, String)>) -> PyResult<Self> {
        self.with_more(py, &more)
    }

    /// Native: appends one override in place (validated first; unchanged on error).
    fn _set(&mut self, py: Python<'_>, key: String, value: String) -> PyResult<()> {
        *self = self.with_more(py, &[(key, value)])?;
        Ok(())
    }

    /// The scenario's TOML text with the overrides applied (what was validated).
    fn to_toml(&self, py: Python<'_>) -> PyResult<String> {
        if self.overrides.is_empty() {
            return Ok(self.source.clone());
        }
        paboc_sim::scenario::overrides::apply(&self.source, &self.file, &self.overrides)
            .map(|a| a.text)
            .map_err(|e| errors::scenario_error(py, &e))
    }

    /// 'paper' or 'microgrid'.
    #[getter]
    fn kind(&self) -> &'static str {
        if self.microgrid { "microgrid" } else { "paper" }
    }

    /// The scenario's name.
    #[getter]
    fn name(&self) -> String {
        match &self.parsed {
            Parsed::Paper(s) => s.name.clone(),
            Parsed::Microgrid(s) => s.name.clone(),
        }
    }

    /// The file it came from (as given), used in error messages.
    #[getter]
    fn file(&self) -> String {
        self.file.clone()
    }

    /// The overrides applied, as 'KEY=VALUE' strings (in order).
    #[getter]
    fn overrides(&self) -> Vec<String> {
        self.overrides
            .iter()
            .map(|o| format!("{}={}", o.key, o.value))
            .collect()
    }

    /// Number of followers N (paper kind) or distributed generators (microgrid).
    #[getter]
    fn n_followers(&self) -> usize {
        match &self.parsed {
            Parsed::Paper(s) => s.n_followers(),
            Parsed::Microgrid(s) => s.spec.dgs.len(),
        }
    }

    /// Number of leaders M (0 for a microgrid scenario).
    #[getter]
    fn n_leaders(&self) -> usize {
        match &self.parsed {
            Parsed::Paper(s) => s.n_leaders(),
            Parsed::Microgrid(_) => 0,
        }
    }

    /// The validated paper-kind scenario as plain Python data (matrices as lists of rows).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let v = serde_json::to_value(self.paper_kind()?)
            .map_err(|e| PabocError::new_err(format!("serialisation: {e}")))?;
        crate::to_py_json(py, &plain_matrices(v))
    }

    fn __repr__(&self) -> String {
        let extra = if self.overrides.is_empty() {
            String::new()
        } else {
            format!(", overrides={:?}", self.overrides())
        };
        format!(
            "Scenario(name={:?}, kind={:?}, file={:?}{extra})",
            self.name(),
            self.kind(),
            self.file
        )
    }
}

/// Native `check`: the assumption report as plain data, with `ok`.
#[pyfunction]
pub fn check<'py>(py: Python<'py>, scenario: &Scenario) -> PyResult<Bound<'py, PyAny>> {
    let s = scenario.paper_kind()?;
    let report = py.detach(|| paboc_sim::check::assumption_report(s));
    let d = crate::to_py_json(py, &report)?;
    d.set_item("ok", report.holds())?;
    Ok(d)
}

/// Native `design`: one dict of NumPy arrays per follower.
#[pyfunction]
pub fn design<'py>(py: Python<'py>, scenario: &Scenario) -> PyResult<Bound<'py, PyList>> {
    let s = scenario.paper_kind()?;
    let designs = py
        .detach(|| paboc_sim::design::design_all(s))
        .map_err(|e| errors::sim_error(py, &e))?;
    let out = PyList::empty(py);
    for (f, d) in s.followers.iter().zip(&designs) {
        let dict = PyDict::new(py);
        dict.set_item("id", f.id)?;
        dict.set_item("Pi", crate::matrix_to_py(py, &d.pi))?;
        dict.set_item("Gamma", crate::matrix_to_py(py, &d.gamma))?;
        dict.set_item("P", crate::matrix_to_py(py, &d.p))?;
        dict.set_item("K", crate::matrix_to_py(py, &d.k))?;
        dict.set_item("H", crate::matrix_to_py(py, &d.h))?;
        let eig: Vec<(f64, f64)> = d.closed_loop_eigenvalues.clone();
        dict.set_item("eigenvalues", eig)?;
        dict.set_item("riccati_residual", d.riccati_residual)?;
        dict.set_item("regulator_residual", d.regulator_residual)?;
        dict.set_item("regulator_unique", d.regulator_unique)?;
        out.append(dict)?;
    }
    Ok(out)
}

/// nalgebra's serde form of a matrix, `[column-major data, rows, cols]`
/// (`cols` is `null` for a vector), rewritten as a list of rows (a vector as
/// a flat list); everything else is unchanged. Only arrays whose data length
/// is exactly rows · cols are taken for matrices.
fn plain_matrices(v: serde_json::Value) -> serde_json::Value {
    use serde_json::Value;
    match v {
        Value::Array(a) => {
            if let [Value::Array(data), Value::Number(r), c] = a.as_slice()
                && let Some(r) = r.as_u64().and_then(|r| usize::try_from(r).ok())
                && data.iter().all(Value::is_number)
            {
                match c {
                    Value::Null if data.len() == r => return Value::Array(data.clone()),
                    Value::Number(c) => {
                        if let Some(c) = c.as_u64().and_then(|c| usize::try_from(c).ok())
                            && data.len() == r * c
                        {
                            let rows = (0..r)
                                .map(|i| {
                                    Value::Array((0..c).map(|j| data[j * r + i].clone()).collect())
                                })
                                .collect();
                            return Value::Array(rows);
                        }
                    }
                    _ => {}
                }
            }
            Value::Array(a.into_iter().map(plain_matrices).collect())
        }
        Value::Object(o) => {
            Value::Object(o.into_iter().map(|(k, v)| (k, plain_matrices(v))).collect())
        }
        other => other,
    }
}
