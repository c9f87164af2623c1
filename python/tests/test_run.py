"""run, compare, microgrid: shapes, agreement with the CLI, pandas, GIL, Ctrl-C."""

import json
import os
import signal
import threading
import time

import numpy as np
import pytest

import paboc


@pytest.fixture(scope="module")
def paper_run():
    return paboc.run(paboc.Scenario.paper())


def test_response_shapes(paper_run):
    r = paper_run
    T = len(r.time)
    assert r.time.dtype == np.float64 and r.time.ndim == 1 and T > 100
    assert r.time[0] == 0.0 and abs(r.time[-1] - 20.0) < 1e-12
    assert np.all(np.diff(r.time) > 0)
    # Six followers with z = 2 outputs each; states 2+2+2+2+3+3.
    assert r.outputs.shape == (12, T) and r.output_labels[:3] == ["y_1_1", "y_1_2", "y_2_1"]
    assert r.states.shape == (14, T) and r.state_labels[-1] == "x_6_3"
    assert r.leader_outputs.shape == (6, T)
    assert r.inputs.shape == (12, T)
    t, y = r
    assert t is not None and y.shape == (12, T)
    d3 = r.signal("dist", follower=3)
    assert d3.shape == (T,) and np.all(d3 >= 0)
    assert r.signal("y", leader=1).shape == (2, T)
    assert r.signal("x", follower=5).shape == (3, T)
    assert r.signal("dist").shape == (6, T)
    with pytest.raises(KeyError):
        r.signal("nonsense")
    s = r.summary
    # The scenario's four windows, then the whole run, whose maxima are the windows' maxima.
    assert s["protocol"] == "proposed" and len(s["phases"]) == 5
    whole = s["phases"][-1]
    assert whole["name"] == "whole run" and whole["rows"] == T
    assert whole["max_dist"] == max(p["max_dist"] for p in s["phases"][:-1])
    assert whole["max_dist"] == r.signal("dist").max()
    assert s["final_dist"]["followers"] == [1, 2, 3, 4, 5, 6]
    assert np.allclose(s["final_dist"]["values"], [r.signal("dist", follower=i)[-1] for i in range(1, 7)])


def test_summary_equals_cli(paper_run, run_cli, tmp_path):
    """The paper case's window metrics from Python equal the CLI's (same numbers to 1e-12)."""
    run_cli("run", "--no-figures", "--out", str(tmp_path))
    cli = json.loads((tmp_path / "summary.json").read_text())
    py = paper_run.summary
    assert len(cli["phases"]) == len(py["phases"])
    for a, b in zip(cli["phases"], py["phases"]):
        assert (a["t0"], a["t1"], a["rows"]) == (b["t0"], b["t1"], b["rows"])
        for k in ("max_dist", "max_esy_norm"):
            assert abs(a[k] - b[k]) <= 1e-12 * max(1.0, abs(a[k])), (k, a[k], b[k])
    assert cli["final_dist"]["followers"] == py["final_dist"]["followers"]
    assert np.allclose(cli["final_dist"]["values"], py["final_dist"]["values"], rtol=1e-12, atol=1e-15)
    assert cli["integrator"]["stats"] == py["integrator"]["stats"]
    assert cli["t_reached"] == py["t_reached"]


def test_overrides_equal_cli(run_cli, tmp_path):
    sets = ["gains.q=2", "attack[0].kappa=0.1"]
    run_cli("run", "--no-figures", "--t-end", "10", "--out", str(tmp_path), *[a for s in sets for a in ("--set", s)])
    cli = json.loads((tmp_path / "summary.json").read_text())
    assert cli["overrides"] == sets
    sc = paboc.Scenario.paper().with_(gains__q=2, attack__0__kappa=0.1)
    py = paboc.run(sc, t_end=10.0).summary
    base = paboc.run(paboc.Scenario.paper(), t_end=10.0).summary
    for a, b, c in zip(cli["phases"], py["phases"], base["phases"]):
        if a["max_dist"] is None:
            continue
        assert abs(a["max_dist"] - b["max_dist"]) <= 1e-12 * max(1.0, abs(a["max_dist"]))
    assert py["phases"] != base["phases"]


def test_to_pandas_round_trip(paper_run, run_cli, tmp_path):
    import pandas as pd

    run_cli("run", "--no-figures", "--out", str(tmp_path))
    for channel, csv in (("metrics", "metrics.csv"), ("trajectory", "trajectory.csv")):
        df = paper_run.to_pandas(channel)
        cli = pd.read_csv(tmp_path / csv)
        assert list(df.columns) == list(cli.columns), channel
        assert df.shape == cli.shape
        np.testing.assert_allclose(df.to_numpy(), cli.to_numpy(), rtol=1e-12, atol=1e-300)
        # Our own CSV round trip.
        path = tmp_path / f"py_{csv}"
        df.to_csv(path, index=False, float_format="%.17g")
        back = pd.read_csv(path)
        assert list(back.columns) == list(df.columns)
        np.testing.assert_array_equal(back.to_numpy(), df.to_numpy())
    wide = paper_run.to_pandas()
    assert wide.columns[0] == "t" and "dist_1" in wide.columns and "y_1_1" in wide.columns
    assert len(wide) == len(paper_run.time)


def test_run_options():
    sc = paboc.Scenario.paper()
    r = paboc.run(sc, protocol="standard", t_end=2.0, record_interval=0.1, method="dopri5", rtol=1e-7)
    assert r.summary["protocol"] == "standard"
    assert r.summary["integrator"]["method"].lower().startswith("dopri")
    assert r.summary["integrator"]["rtol"] == 1e-7
    assert len(r.time) == 21
    with pytest.raises(paboc.PabocError):
        paboc.run(sc, protocol="other")
    with pytest.raises(paboc.ScenarioError):
        paboc.run(sc, method="euler")
    with pytest.raises(paboc.SimulationError):
        paboc.run(sc, t_end=-1.0)


def test_out_dir_writes_cli_files(tmp_path):
    paboc.run(t_end=1.0, out_dir=tmp_path)
    for f in ("metrics.csv", "trajectory.csv", "summary.json"):
        assert (tmp_path / f).exists(), f


def test_compare_both_protocols():
    c = paboc.compare(t_end=12.0)
    assert set(c) == {"standard", "proposed"}
    assert c["standard"].summary["protocol"] == "standard"
    # Under the attacks from t = 8 s the standard protocol leaves the hull, the proposed one less so.
    under = [i for i, ph in enumerate(c["standard"].summary["phases"]) if ph["t0"] == 8.0]
    assert under, c["standard"].summary["phases"]
    s = c["standard"].summary["phases"][under[0]]["max_dist"]
    p = c["proposed"].summary["phases"][under[0]]["max_dist"]
    assert s is not None and p is not None and s > p


def test_microgrid_runs():
    out = paboc.microgrid(controller="proposed", t_end=0.5)
    assert set(out) == {"proposed"}
    r = out["proposed"]
    T = len(r.time)
    assert r.signal("v", follower=1).shape == (T,)
    assert "window" in r.summary
    with pytest.raises(paboc.PabocError):
        paboc.microgrid(controller="neither")


def test_gil_released_during_run():
    """Another Python thread makes progress while a run is in Rust."""
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(1)
            time.sleep(0.001)

    th = threading.Thread(target=count)
    th.start()
    try:
        before = len(ticks)
        paboc.run(paboc.Scenario.paper().with_(
            {"integrator.method": "rk4", "integrator.step": 1e-4}), t_end=5.0)
        during = len(ticks) - before
    finally:
        stop.set()
        th.join()
    assert during > 5


def test_ctrl_c_interrupts_a_long_run():
    """SIGINT during a run raises KeyboardInterrupt (the run stops at its next step)."""
    if not hasattr(signal, "SIGINT") or os.name != "posix":
        pytest.skip("POSIX signals only")
    long = paboc.Scenario.paper().with_({"integrator.method": "rk4", "integrator.step": 1e-6})
    timer = threading.Timer(0.3, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt):
            paboc.run(long, t_end=20.0)
    finally:
        timer.cancel()


def test_docstrings_read_well():
    assert "Parameters" in paboc.run.__doc__ and "Example" in paboc.run.__doc__
    for f in (paboc.check, paboc.design, paboc.compare, paboc.microgrid, paboc.solve_care, paboc.solve_regulator):
        assert f.__doc__ and len(f.__doc__) > 80, f.__name__


def test_plot_kinds(paper_run):
    import matplotlib

    matplotlib.use("Agg")
    ax = paper_run.plot("dist")
    assert len(ax.lines) == 6 and ax.get_yscale() == "log"
    ax = paper_run.plot("outputs")
    assert len(ax.lines) == 12 + 2 * 6
    with pytest.raises(ValueError):
        paper_run.plot("nonsense")
