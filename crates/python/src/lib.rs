//! `paboc._paboc`: the native half of the `paboc` Python package.
//!
//! It wraps the library crates, not the CLI: scenarios and their `KEY=VALUE`
//! overrides ([`paboc_sim::scenario::overrides`]), the assumption report
//! ([`paboc_sim::check::assumption_report`]), the per-follower design (the
//! regulator equations (7) and the CARE of the paper's Theorem 1,
//! [`paboc_sim::design::design_all`]), the run driver
//! ([`paboc_sim::run::run`], [`paboc_sim::compare::compare`],
//! [`paboc_sim::microgrid::run_microgrid`]), the solvers
//! [`paboc_regulator::solve_care`] / [`paboc_regulator::solve_regulator_equations`]
//! and [`paboc_graph::SignedDigraph`]'s structural-balance test (Definition 1).
//!
//! The Python-facing API (keyword arguments, response objects, pandas and
//! matplotlib helpers) lives in `python/paboc/*.py` on top of this module;
//! `docs/python.md` is its reference.
//!
//! Runs release the GIL and run on a worker thread while the calling thread
//! polls `Python::check_signals`, so Ctrl-C stops a long run at its next
//! integrator step (its stop flag) and raises `KeyboardInterrupt`.
//!
//! References: PyO3 user guide (parallelism, signals); rust-numpy.

use pyo3::prelude::*;

mod errors;
mod linalg;
mod runs;
mod scenario;

/// Module initialisation: classes, functions and the exception hierarchy.
#[pymodule]
fn _paboc(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    errors::register(m)?;
    m.add_class::<scenario::Scenario>()?;
    m.add_class::<linalg::SignedDigraph>()?;
    m.add_function(wrap_pyfunction!(scenario::check, m)?)?;
    m.add_function(wrap_pyfunction!(scenario::design, m)?)?;
    m.add_function(wrap_pyfunction!(runs::run, m)?)?;
    m.add_function(wrap_pyfunction!(runs::compare, m)?)?;
    m.add_function(wrap_pyfunction!(runs::microgrid, m)?)?;
    m.add_function(wrap_pyfunction!(linalg::solve_care, m)?)?;
    m.add_function(wrap_pyfunction!(linalg::solve_regulator, m)?)?;
    Ok(())
}

/// JSON text of a serde value as a Python object (through the `json` module).
fn to_py_json<'py>(py: Python<'py>, v: &impl serde::Serialize) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(v)
        .map_err(|e| errors::PabocError::new_err(format!("serialisation: {e}")))?;
    py.import("json")?.call_method1("loads", (text,))
}

/// A matrix as a 2-D float64 NumPy array.
fn matrix_to_py<'py>(
    py: Python<'py>,
    m: &nalgebra::DMatrix<f64>,
) -> Bound<'py, numpy::PyArray2<f64>> {
    let a = numpy::ndarray::Array2::from_shape_fn((m.nrows(), m.ncols()), |(i, j)| m[(i, j)]);
    numpy::PyArray2::from_owned_array(py, a)
}

/// A 2-D float64 NumPy array as a matrix.
fn matrix_from_py(a: &numpy::PyReadonlyArray2<'_, f64>) -> nalgebra::DMatrix<f64> {
    let v = a.as_array();
    let (r, c) = v.dim();
    nalgebra::DMatrix::from_fn(r, c, |i, j| v[[i, j]])
}
