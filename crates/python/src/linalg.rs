//! `solve_care`, `solve_regulator` and `SignedDigraph`.

use numpy::{PyArray2, PyReadonlyArray2};
use paboc_graph::{SignedDigraph as RsDigraph, StructuralBalance};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{self, GraphError};
use crate::{matrix_from_py, matrix_to_py};

/// Native `solve_care`: P and the solver's diagnostics.
///
/// Solves AᵀP + PA + Q − PBU⁻¹BᵀP = 0 for the stabilizing P
/// (`paboc_regulator::solve_care`: matrix sign function + Newton–Kleinman).
#[pyfunction]
#[allow(non_snake_case, reason = "the paper's matrix names")]
pub fn solve_care<'py>(
    py: Python<'py>,
    A: PyReadonlyArray2<'py, f64>,
    B: PyReadonlyArray2<'py, f64>,
    Q: PyReadonlyArray2<'py, f64>,
    U: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let (a, b, q, u) = (
        matrix_from_py(&A),
        matrix_from_py(&B),
        matrix_from_py(&Q),
        matrix_from_py(&U),
    );
    let sol = py
        .detach(|| paboc_regulator::solve_care(&a, &b, &q, &u))
        .map_err(|e| errors::regulator_error(py, &e, None))?;
    let d = PyDict::new(py);
    d.set_item("P", matrix_to_py(py, &sol.p))?;
    d.set_item("residual", sol.residual)?;
    d.set_item("sign_iterations", sol.sign_iterations)?;
    d.set_item("newton_iterations", sol.newton_iterations)?;
    Ok(d)
}

/// Native `solve_regulator`: Π, Γ of AΠ + BΓ = ΠS, CΠ = R (eq. (7)).
#[pyfunction]
#[allow(non_snake_case, reason = "the paper's matrix names")]
pub fn solve_regulator<'py>(
    py: Python<'py>,
    A: PyReadonlyArray2<'py, f64>,
    B: PyReadonlyArray2<'py, f64>,
    C: PyReadonlyArray2<'py, f64>,
    S: PyReadonlyArray2<'py, f64>,
    R: PyReadonlyArray2<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = [&A, &B, &C, &S, &R].map(matrix_from_py);
    let sol = py
        .detach(|| paboc_regulator::solve_regulator_equations(&m[0], &m[1], &m[2], &m[3], &m[4]))
        .map_err(|e| errors::regulator_error(py, &e, None))?;
    let d = PyDict::new(py);
    d.set_item("Pi", matrix_to_py(py, &sol.pi))?;
    d.set_item("Gamma", matrix_to_py(py, &sol.gamma))?;
    d.set_item("residual", sol.residual)?;
    d.set_item("unique", sol.unique)?;
    Ok(d)
}

/// A signed digraph of N followers and M leaders (0-based indices).
///
/// `edges` are `(from, to, weight)` follower edges j → i with a_ij = weight
/// (negative: antagonistic); `pins` are `(leader, follower, gain)` pinning
/// edges with g_ir = gain ≠ 0.
///
/// Example::
///
///     >>> g = paboc.SignedDigraph(3, 1, edges=[(0, 1, 1.0), (1, 2, -1.0)], pins=[(0, 0, 1.0)])
///     >>> g.structural_balance()["groups"]
///     ([0, 1], [2])
#[pyclass(module = "paboc._paboc", name = "SignedDigraph", frozen)]
pub struct SignedDigraph {
    graph: RsDigraph,
}

#[pymethods]
impl SignedDigraph {
    #[new]
    #[pyo3(signature = (n_followers, n_leaders, edges = Vec::new(), pins = Vec::new()))]
    fn new(
        n_followers: usize,
        n_leaders: usize,
        edges: Vec<(usize, usize, f64)>,
        pins: Vec<(usize, usize, f64)>,
    ) -> PyResult<Self> {
        let mut b = RsDigraph::builder(n_followers, n_leaders);
        for (from, to, w) in edges {
            b = b.edge(from, to, w);
        }
        for (r, i, g) in pins {
            b = b.pin(r, i, g);
        }
        let graph = b.build().map_err(|e| GraphError::new_err(e.to_string()))?;
        Ok(SignedDigraph { graph })
    }

    /// The graph of a paper-kind scenario.
    #[staticmethod]
    fn from_scenario(scenario: &Bound<'_, PyAny>) -> PyResult<Self> {
        // The Python-level wrapper keeps the native object in `_native`.
        let native = scenario
            .getattr("_native")
            .unwrap_or_else(|_| scenario.clone());
        let sc = native.extract::<PyRef<'_, crate::scenario::Scenario>>()?;
        Ok(SignedDigraph {
            graph: sc.paper_kind()?.graph.clone(),
        })
    }

    /// Number of followers N.
    #[getter]
    fn n_followers(&self) -> usize {
        self.graph.n_followers()
    }

    /// Number of leaders M.
    #[getter]
    fn n_leaders(&self) -> usize {
        self.graph.n_leaders()
    }

    /// Follower edges as `(from, to, weight)` (0-based).
    #[getter]
    fn edges(&self) -> Vec<(usize, usize, f64)> {
        self.graph
            .follower_edges()
            .iter()
            .map(|e| (e.from, e.to, e.weight))
            .collect()
    }

    /// Pinning edges as `(leader, follower, gain)` (0-based).
    #[getter]
    fn pins(&self) -> Vec<(usize, usize, f64)> {
        self.graph
            .pinning_edges()
            .iter()
            .map(|p| (p.leader, p.follower, p.gain))
            .collect()
    }

    /// The signed adjacency matrix [a_ij] (N × N, row i = receiver).
    fn adjacency<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        matrix_to_py(py, &self.graph.adjacency())
    }

    /// Definition 1 on the follower subgraph.
    ///
    /// Returns ``{"balanced": True, "signs": [σ_i], "groups": [V1, V2]}`` or
    /// ``{"balanced": False, "cycle": [v0, v1, ...], "edges": [(from, to, w), ...]}``
    /// (a cycle whose sign product is negative: the witness).
    fn structural_balance<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        match self.graph.structural_balance() {
            StructuralBalance::Balanced(b) => {
                d.set_item("balanced", true)?;
                d.set_item("signs", b.signs().to_vec())?;
                d.set_item("groups", (b.positive_indices(), b.negative_indices()))?;
            }
            StructuralBalance::Unbalanced(w) => {
                d.set_item("balanced", false)?;
                d.set_item("cycle", w.vertices.clone())?;
                let edges: Vec<(usize, usize, f64)> =
                    w.edges.iter().map(|e| (e.from, e.to, e.weight)).collect();
                d.set_item("edges", edges)?;
            }
        }
        Ok(d)
    }

    fn __repr__(&self) -> String {
        format!(
            "SignedDigraph(n_followers={}, n_leaders={}, {} edges, {} pins)",
            self.graph.n_followers(),
            self.graph.n_leaders(),
            self.graph.follower_edges().len(),
            self.graph.pinning_edges().len()
        )
    }
}
