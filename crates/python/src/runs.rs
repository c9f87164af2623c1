//! `run`, `compare`, `microgrid`: the run driver with the GIL released and
//! Ctrl-C turned into the driver's stop flag.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, PoisonError};
use std::time::Duration;

use paboc_sim::microgrid::{MgController, MgRunConfig, run_microgrid};
use paboc_sim::record::MemoryRecorder;
use paboc_sim::run::{RunConfig, RunResult};
use paboc_sim::scenario::Protocol;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{self, PabocError, SimulationError};
use crate::scenario::Scenario;

/// How often the waiting thread looks for a pending signal (Ctrl-C).
const SIGNAL_POLL: Duration = Duration::from_millis(50);

/// Runs `f` on a worker thread with the GIL released; while it runs, the
/// calling thread checks for signals every [`SIGNAL_POLL`]. On Ctrl-C it sets
/// `stop` (the driver ends at its next step with its data complete), waits
/// for the worker and raises `KeyboardInterrupt`.
fn interruptible<T: Send>(
    py: Python<'_>,
    stop: &Arc<AtomicBool>,
    f: impl FnOnce() -> T + Send,
) -> PyResult<T> {
    let done = (Mutex::new(false), Condvar::new());
    std::thread::scope(|sc| {
        let worker = sc.spawn(|| {
            let r = f();
            let (m, cv) = &done;
            *m.lock().unwrap_or_else(PoisonError::into_inner) = true;
            cv.notify_all();
            r
        });
        let mut interrupted: Option<PyErr> = None;
        loop {
            let finished = py.detach(|| {
                let (m, cv) = &done;
                let g = m.lock().unwrap_or_else(PoisonError::into_inner);
                let (g, _) = cv
                    .wait_timeout_while(g, SIGNAL_POLL, |d| !*d)
                    .unwrap_or_else(PoisonError::into_inner);
                *g
            });
            if finished {
                break;
            }
            if interrupted.is_none()
                && let Err(e) = py.check_signals()
            {
                stop.store(true, Ordering::Relaxed);
                interrupted = Some(e);
            }
        }
        let r = py
            .detach(|| worker.join())
            .map_err(|_| SimulationError::new_err("the run's worker thread panicked"))?;
        match interrupted {
            Some(e) => Err(e),
            None => Ok(r),
        }
    })
}

fn protocol_of(name: &str) -> PyResult<Protocol> {
    match name {
        "proposed" => Ok(Protocol::Proposed),
        "standard" => Ok(Protocol::Standard),
        other => Err(PabocError::new_err(format!(
            "protocol must be 'proposed' or 'standard', not {other:?}"
        ))),
    }
}

/// The recorded channels: `{name: (columns, t, data)}` with `data[row, column]`.
fn channels<'py>(py: Python<'py>, mem: &MemoryRecorder) -> PyResult<Bound<'py, PyDict>> {
    let out = PyDict::new(py);
    for ch in mem.channels() {
        let rows = ch.t.len();
        let cols = ch.columns.len();
        let data = numpy::ndarray::Array2::from_shape_fn((rows, cols), |(r, c)| ch.columns[c][r]);
        let t = numpy::PyArray1::from_slice(py, &ch.t);
        out.set_item(
            &ch.spec.name,
            (
                ch.spec.columns.clone(),
                t,
                numpy::PyArray2::from_owned_array(py, data),
            ),
        )?;
    }
    Ok(out)
}

fn response<'py>(py: Python<'py>, r: &RunResult) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("summary", crate::to_py_json(py, &r.summary)?)?;
    d.set_item("channels", channels(py, &r.memory)?)?;
    Ok(d)
}

/// Applies the keyword settings that live in the scenario file as overrides.
fn with_settings(
    py: Python<'_>,
    scenario: &Scenario,
    record_interval: Option<f64>,
    method: Option<&str>,
) -> PyResult<Scenario> {
    let mut more = Vec::new();
    if let Some(r) = record_interval {
        more.push(("simulation.record_interval".to_owned(), format!("{r:?}")));
    }
    if let Some(m) = method {
        more.push((
            "integrator.method".to_owned(),
            toml::Value::String(m.to_owned()).to_string(),
        ));
    }
    if more.is_empty() {
        Ok(scenario.clone())
    } else {
        scenario.with_more(py, &more)
    }
}

/// Native `run`: design every follower and simulate one protocol.
#[pyfunction]
#[pyo3(signature = (scenario, protocol = None, t_end = None, record_interval = None, method = None, rtol = None, atol = None, out_dir = None))]
pub fn run<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    protocol: Option<&str>,
    t_end: Option<f64>,
    record_interval: Option<f64>,
    method: Option<&str>,
    rtol: Option<f64>,
    atol: Option<f64>,
    out_dir: Option<PathBuf>,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = with_settings(py, scenario, record_interval, method)?;
    let s = sc.paper_kind()?;
    let mut cfg = RunConfig::new(match protocol {
        Some(p) => protocol_of(p)?,
        None => s.simulation.protocol,
    });
    cfg.t_end = t_end;
    cfg.rtol = rtol;
    cfg.atol = atol;
    cfg.out_dir = out_dir;
    let stop = Arc::new(AtomicBool::new(false));
    cfg.stop = Some(Arc::clone(&stop));
    let (result, seconds) = interruptible(py, &stop, || {
        let started = std::time::Instant::now();
        let r = paboc_sim::design::design_all(s)
            .and_then(|designs| paboc_sim::run::run(s, &designs, &cfg));
        (r, started.elapsed().as_secs_f64())
    })?;
    let result = result.map_err(|e| errors::sim_error(py, &e))?;
    let d = response(py, &result)?;
    // Wall time of design + run inside Rust (docs/python.md, "Timing").
    d.set_item("rust_seconds", seconds)?;
    Ok(d)
}

/// Native `compare`: both protocols on the same designs.
#[pyfunction]
#[pyo3(signature = (scenario, t_end = None, record_interval = None, method = None, rtol = None, atol = None, out_dir = None, figures = false))]
pub fn compare<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    t_end: Option<f64>,
    record_interval: Option<f64>,
    method: Option<&str>,
    rtol: Option<f64>,
    atol: Option<f64>,
    out_dir: Option<PathBuf>,
    figures: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let sc = with_settings(py, scenario, record_interval, method)?;
    let s = sc.paper_kind()?;
    let mut cfg = RunConfig::new(Protocol::Proposed);
    cfg.t_end = t_end;
    cfg.rtol = rtol;
    cfg.atol = atol;
    let stop = Arc::new(AtomicBool::new(false));
    cfg.stop = Some(Arc::clone(&stop));
    let c = interruptible(py, &stop, || {
        let designs = paboc_sim::design::design_all(s)?;
        paboc_sim::compare::compare(s, &designs, &cfg, out_dir.as_deref(), figures)
    })?
    .map_err(|e| errors::sim_error(py, &e))?;
    let d = PyDict::new(py);
    d.set_item("standard", response(py, &c.standard)?)?;
    d.set_item("proposed", response(py, &c.proposed)?)?;
    Ok(d)
}

/// Native `microgrid`: the DC-microgrid case study, one or both controllers.
#[pyfunction]
#[pyo3(signature = (scenario, controller = "both", t_end = None, record_interval = None, literal = false))]
pub fn microgrid<'py>(
    py: Python<'py>,
    scenario: &Scenario,
    controller: &str,
    t_end: Option<f64>,
    record_interval: Option<f64>,
    literal: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut scn = scenario.microgrid_kind()?.clone();
    if literal {
        scn.secondary.literal = true;
    }
    let ctls = match controller {
        "both" => vec![MgController::Conventional, MgController::Proposed],
        "conventional" => vec![MgController::Conventional],
        "proposed" => vec![MgController::Proposed],
        other => {
            return Err(PabocError::new_err(format!(
                "controller must be 'both', 'conventional' or 'proposed', not {other:?}"
            )));
        }
    };
    let out = PyDict::new(py);
    for ctl in ctls {
        let mut cfg = MgRunConfig::new(ctl);
        cfg.t_end = t_end;
        cfg.record_interval = record_interval;
        let stop = Arc::new(AtomicBool::new(false));
        let r = interruptible(py, &stop, || run_microgrid(&scn, &cfg))?
            .map_err(|e| errors::sim_error(py, &e))?;
        let d = PyDict::new(py);
        d.set_item("summary", crate::to_py_json(py, &r.summary)?)?;
        d.set_item("channels", channels(py, &r.memory)?)?;
        out.set_item(ctl.as_str(), d)?;
    }
    Ok(out)
}
