"""check, design, solve_care, solve_regulator, SignedDigraph."""

import numpy as np
import pytest
import scipy.linalg

import paboc


def test_check_paper_holds():
    rep = paboc.check(paboc.Scenario.paper())
    assert rep.ok and rep.failures == []
    assert isinstance(rep, dict) and rep["n_followers"] == 6
    groups = rep["bipartition"]
    # Follower labels (1-based), as in `paboc check --json`: {1, 2, 5} / {3, 4, 6}.
    assert isinstance(groups, list) and sorted(groups[0] + groups[1]) == list(range(1, 7))
    assert sorted(map(sorted, groups)) == [[1, 2, 5], [3, 4, 6]]
    assert rep["imbalance_witness"] is None


def test_check_unbalanced_has_witness():
    # Flipping the sign of edge 1 -> 2 makes the cycle 1-2-5-6 negative.
    rep = paboc.check(paboc.Scenario.paper().with_({"graph.edges[0].weight": -1.0}))
    assert not rep.ok
    names = [f["name"] for f in rep.failures]
    assert any("balance" in n.lower() for n in names), names
    w = rep["imbalance_witness"]
    assert isinstance(w, list) and len(w) >= 3
    assert np.prod([np.sign(e[2]) for e in w]) < 0


def test_design_shapes_and_dtypes():
    sc = paboc.Scenario.paper()
    d = paboc.design(sc)
    assert [x.id for x in d] == [1, 2, 3, 4, 5, 6]
    for x in d:
        n = x.P.shape[0]
        m = x.K.shape[0]
        assert x.P.shape == (n, n) and x.K.shape == (m, n)
        assert x.Pi.shape == (n, 2) and x.Gamma.shape == (m, 2) and x.H.shape == (m, 2)
        for a in (x.Pi, x.Gamma, x.P, x.K, x.H):
            assert isinstance(a, np.ndarray) and a.dtype == np.float64
        assert x.eigenvalues.dtype == np.complex128 and x.eigenvalues.shape == (n,)
        assert np.all(x.eigenvalues.real < 0)
        assert x.riccati_residual < 1e-8 and x.regulator_residual < 1e-8
        assert np.allclose(x.P, x.P.T)


def test_design_not_stabilizable_is_typed():
    sc = paboc.Scenario.paper().with_(
        {
            "follower_type.type_a.A": [[1.0, 0.0], [0.0, -3.0]],
            "follower_type.type_a.B": [[0.0, 0.0], [0.0, 1.0]],
        }
    )
    with pytest.raises(paboc.NotStabilizable) as ei:
        paboc.design(sc)
    e = ei.value
    assert isinstance(e, paboc.DesignError) and isinstance(e, paboc.PabocError)
    assert e.follower == 1
    assert abs(e.eigenvalue - 1.0) < 1e-9 and isinstance(e.eigenvalue, complex)
    assert e.rank < e.needed


def _random_system(rng, n, m):
    A = rng.standard_normal((n, n))
    B = rng.standard_normal((n, m))
    G = rng.standard_normal((n, n))
    Q = G @ G.T + n * np.eye(n)
    H = rng.standard_normal((m, m))
    U = H @ H.T + m * np.eye(m)
    return A, B, Q, U


@pytest.mark.parametrize("seed", range(12))
def test_solve_care_matches_scipy(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 9))
    m = int(rng.integers(1, n + 1))
    A, B, Q, U = _random_system(rng, n, m)
    P, info = paboc.solve_care(A, B, Q, U, full_output=True)
    X = scipy.linalg.solve_continuous_are(A, B, Q, U)
    assert P.dtype == np.float64 and P.shape == (n, n)
    # Scale-aware: relative to the solution's size (both solvers reach ~1e-12).
    assert np.linalg.norm(P - X) <= 1e-8 * max(1.0, np.linalg.norm(X))
    assert info["residual"] < 1e-8
    K = np.linalg.solve(U, B.T @ P)
    assert np.all(np.linalg.eigvals(A - B @ K).real < 0)


def test_solve_care_errors():
    with pytest.raises(paboc.NotStabilizable) as ei:
        paboc.solve_care([[1.0]], [[0.0]], [[1.0]], [[1.0]])
    assert ei.value.eigenvalue == complex(1.0, 0.0) and ei.value.follower is None
    with pytest.raises(paboc.ShapeError) as ei:
        paboc.solve_care(np.eye(2), np.ones((3, 1)), np.eye(2), [[1.0]])
    assert ei.value.name == "B" and ei.value.found == (3, 1)
    with pytest.raises(paboc.DesignError):
        paboc.solve_care(np.eye(2), np.ones((2, 1)), -np.eye(2), [[1.0]])


def test_solve_regulator_residual():
    # Follower 5 of the paper (type_c) and the exosystem, as in scenarios/paper.toml.
    S = np.array([[0.0, -2.0], [1.0, 0.0]])
    R = np.eye(2)
    A = np.diag([-1.0, -2.0, -3.0])
    B = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 0.0]])
    C = np.array([[1.0, 0.0, -1.0], [0.0, 1.0, 1.0]])
    Pi, Gamma, info = paboc.solve_regulator(A, B, C, S, R, full_output=True)
    assert np.allclose(A @ Pi + B @ Gamma, Pi @ S, atol=1e-12)
    assert np.allclose(C @ Pi, R, atol=1e-12)
    assert info["residual"] < 1e-12
    # Agrees with design()'s Π, Γ for the same follower.
    d = paboc.design()[4]
    assert np.allclose(Pi, d.Pi, atol=1e-12) and np.allclose(Gamma, d.Gamma, atol=1e-12)


def test_solve_regulator_rank_condition():
    # C = 0 cannot track R ≠ 0: Assumption 5 fails at an eigenvalue of S.
    S = np.array([[0.0, -2.0], [1.0, 0.0]])
    with pytest.raises(paboc.RankConditionError) as ei:
        paboc.solve_regulator(-np.eye(2), np.zeros((2, 2)), np.eye(2), S, np.eye(2))
    assert abs(abs(ei.value.eigenvalue.imag) - 2**0.5) < 1e-9


def test_signed_digraph_balance_and_witness():
    g = paboc.SignedDigraph(3, 1, edges=[(0, 1, 1.0), (1, 2, -1.0)], pins=[(0, 0, 1.0)])
    b = g.structural_balance()
    assert b["balanced"] and b["signs"][1] == b["signs"][0] and b["signs"][2] == -b["signs"][1]
    assert sorted(b["groups"][0] + b["groups"][1]) == [0, 1, 2]
    g2 = paboc.SignedDigraph(3, 1, edges=[(0, 1, 1.0), (1, 2, 1.0), (2, 0, -1.0)], pins=[(0, 0, 1.0)])
    w = g2.structural_balance()
    assert not w["balanced"] and sorted(w["cycle"]) == [0, 1, 2]
    assert np.prod([np.sign(e[2]) for e in w["edges"]]) < 0
    A = g2.adjacency()
    assert A.shape == (3, 3) and A[1, 0] == 1.0 and A[0, 2] == -1.0
    gp = paboc.SignedDigraph.from_scenario(paboc.Scenario.paper())
    assert gp.n_followers == 6 and len(gp.edges) == 7 and len(gp.pins) == 5
    assert gp.structural_balance()["balanced"]
    with pytest.raises(paboc.GraphError):
        paboc.SignedDigraph(2, 1, edges=[(0, 5, 1.0)])
