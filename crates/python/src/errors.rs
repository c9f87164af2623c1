//! The `PabocError` hierarchy, mirroring the Rust error enums.
//!
//! ```text
//! PabocError
//! ├── ScenarioError        file, line, column, field, message
//! ├── DesignError          follower (1-based label or None)
//! │   ├── NotStabilizable  eigenvalue (complex), rank, needed, measure
//! │   ├── NotDetectable    eigenvalue, pair, rank, needed, measure
//! │   ├── RankConditionError eigenvalue, rank, needed, sigma_min
//! │   ├── ShapeError       name, expected, found
//! │   └── NotConverged     method, iterations, residual
//! ├── GraphError
//! └── SimulationError
//! ```

use paboc_regulator::RegulatorError;
use paboc_sim::SimError;
use paboc_sim::scenario::ScenarioError as RsScenarioError;
use pyo3::BoundObject;
use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::types::PyComplex;

create_exception!(
    paboc,
    PabocError,
    PyException,
    "Base class of every error raised by paboc."
);
create_exception!(
    paboc,
    ScenarioError,
    PabocError,
    "An invalid scenario or override: `.file`, `.line`, `.column` (1-based, 0 when not in the file), `.field` (e.g. 'attack[0].kappa'), `.message`."
);
create_exception!(
    paboc,
    DesignError,
    PabocError,
    "A follower's regulator design failed (`.follower`: 1-based label, or None for a direct solver call)."
);
create_exception!(
    paboc,
    NotStabilizable,
    DesignError,
    "(A, B) is not stabilizable (Assumption 4): `.eigenvalue` (complex) is the uncontrollable eigenvalue with Re >= 0; `.rank` < `.needed`."
);
create_exception!(
    paboc,
    NotDetectable,
    DesignError,
    "(A, C) or (A, Q^1/2) is not detectable: `.eigenvalue`, `.pair`, `.rank`, `.needed`."
);
create_exception!(
    paboc,
    RankConditionError,
    DesignError,
    "Assumption 5 fails at `.eigenvalue` of S (`.rank` < `.needed`)."
);
create_exception!(
    paboc,
    ShapeError,
    DesignError,
    "A matrix has the wrong shape: `.name`, `.expected` (rows, cols), `.found` (rows, cols)."
);
create_exception!(
    paboc,
    NotConverged,
    DesignError,
    "An iteration hit its bound: `.method`, `.iterations`, `.residual`."
);
create_exception!(
    paboc,
    GraphError,
    PabocError,
    "The signed digraph is malformed."
);
create_exception!(
    paboc,
    SimulationError,
    PabocError,
    "A run could not be set up or carried out."
);

/// Adds the exception classes to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("PabocError", py.get_type::<PabocError>())?;
    m.add("ScenarioError", py.get_type::<ScenarioError>())?;
    m.add("DesignError", py.get_type::<DesignError>())?;
    m.add("NotStabilizable", py.get_type::<NotStabilizable>())?;
    m.add("NotDetectable", py.get_type::<NotDetectable>())?;
    m.add("RankConditionError", py.get_type::<RankConditionError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("NotConverged", py.get_type::<NotConverged>())?;
    m.add("GraphError", py.get_type::<GraphError>())?;
    m.add("SimulationError", py.get_type::<SimulationError>())?;
    Ok(())
}

/// Attribute names and values of an exception (`None`: conversion failed, left unset).
type Attrs<'py> = Vec<(&'static str, Option<Bound<'py, PyAny>>)>;

/// Sets attributes on an exception instance (best effort: failures leave the message).
fn with_attrs<'py>(py: Python<'py>, err: PyErr, attrs: &Attrs<'py>) -> PyErr {
    let v = err.value(py);
    for (k, a) in attrs {
        if let Some(a) = a {
            let _ = v.setattr(*k, a);
        }
    }
    err
}

/// A scenario error with its location attributes.
pub fn scenario_error(py: Python<'_>, e: &RsScenarioError) -> PyErr {
    let err = ScenarioError::new_err(e.to_string());
    let attrs = vec![
        ("file", any(py, e.file.as_str())),
        ("line", any(py, e.line)),
        ("column", any(py, e.column)),
        ("field", any(py, e.field.as_str())),
        ("message", any(py, e.message.as_str())),
    ];
    with_attrs(py, err, &attrs)
}

fn any<'py>(py: Python<'py>, v: impl IntoPyObject<'py>) -> Option<Bound<'py, PyAny>> {
    v.into_pyobject(py).ok().map(|b| b.into_any().into_bound())
}

/// A regulator error as the matching `DesignError` subclass.
pub fn regulator_error(py: Python<'_>, e: &RegulatorError, follower: Option<usize>) -> PyErr {
    let msg = match follower {
        Some(f) => format!("design of follower {f}: {e}"),
        None => e.to_string(),
    };
    let eig = |re: f64, im: f64| Some(PyComplex::from_doubles(py, re, im).into_any());
    let (err, mut attrs): (PyErr, Attrs<'_>) = match e {
        RegulatorError::NotStabilizable {
            re,
            im,
            rank,
            needed,
            measure,
        } => (
            NotStabilizable::new_err(msg),
            vec![
                ("eigenvalue", eig(*re, *im)),
                ("rank", any(py, *rank)),
                ("needed", any(py, *needed)),
                ("measure", any(py, *measure)),
            ],
        ),
        RegulatorError::NotDetectable {
            pair,
            re,
            im,
            rank,
            needed,
            measure,
        } => (
            NotDetectable::new_err(msg),
            vec![
                ("eigenvalue", eig(*re, *im)),
                ("pair", any(py, *pair)),
                ("rank", any(py, *rank)),
                ("needed", any(py, *needed)),
                ("measure", any(py, *measure)),
            ],
        ),
        RegulatorError::RankCondition {
            re,
            im,
            rank,
            needed,
            sigma_min,
        } => (
            RankConditionError::new_err(msg),
            vec![
                ("eigenvalue", eig(*re, *im)),
                ("rank", any(py, *rank)),
                ("needed", any(py, *needed)),
                ("sigma_min", any(py, *sigma_min)),
            ],
        ),
        RegulatorError::Shape {
            name,
            expected_rows,
            expected_cols,
            found_rows,
            found_cols,
        } => (
            ShapeError::new_err(msg),
            vec![
                ("name", any(py, *name)),
                ("expected", any(py, (*expected_rows, *expected_cols))),
                ("found", any(py, (*found_rows, *found_cols))),
            ],
        ),
        RegulatorError::NoConvergence {
            method,
            iterations,
            residual,
        } => (
            NotConverged::new_err(msg),
            vec![
                ("method", any(py, *method)),
                ("iterations", any(py, *iterations)),
                ("residual", any(py, *residual)),
            ],
        ),
        _ => (DesignError::new_err(msg), vec![]),
    };
    attrs.push(("follower", any(py, follower)));
    with_attrs(py, err, &attrs)
}

/// A simulation-crate error as the matching Python exception.
pub fn sim_error(py: Python<'_>, e: &SimError) -> PyErr {
    match e {
        SimError::Scenario(s) => scenario_error(py, s),
        SimError::Design { follower, source } => regulator_error(py, source, Some(*follower)),
        SimError::Graph(g) => GraphError::new_err(format!("graph: {g}")),
        other => SimulationError::new_err(other.to_string()),
    }
}
