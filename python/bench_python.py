"""Timing of paboc.run on the paper case (docs/python.md, "Timing").

Medians over repeated runs, on this machine:
  - python:  the whole `paboc.run(Scenario.paper())` call from Python (perf_counter);
  - rust:    design + run inside Rust for the same calls (`TimeResponse.rust_seconds`),
             i.e. the in-memory Rust run without the Python layer;
  - cli:     the whole `paboc run --no-figures` process (release binary, writes its files);
  - lsoda:   the SciPy peer bench/peers/paper_scipy.py with LSODA (whole process), optional.

Usage: python python/bench_python.py --cli target/release/paboc [--runs 21] [--lsoda 3]
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import paboc

REPO = Path(__file__).resolve().parents[1]


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--cli", default=str(REPO / "target" / "release" / "paboc"),
                    help="the paboc binary to time as a whole process ('' to skip)")
    ap.add_argument("--runs", type=int, default=21)
    ap.add_argument("--lsoda", type=int, default=0, help="runs of the SciPy LSODA peer (0: skip)")
    a = ap.parse_args()

    sc = paboc.Scenario.paper()
    paboc.run(sc)  # warm-up (page faults, lazy imports)
    py, rs = [], []
    for _ in range(a.runs):
        t0 = time.perf_counter()
        r = paboc.run(sc)
        py.append(time.perf_counter() - t0)
        rs.append(r.rust_seconds)
    out = tempfile.mkdtemp()
    cli = []
    for _ in range(a.runs if a.cli else 0):
        t0 = time.perf_counter()
        subprocess.run([a.cli, "run", "--no-figures", "--out", out], check=True, capture_output=True)
        cli.append(time.perf_counter() - t0)
    lsoda = []
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    for _ in range(a.lsoda):
        t0 = time.perf_counter()
        subprocess.run(
            [sys.executable, str(REPO / "bench" / "peers" / "paper_scipy.py"), "--protocol", "proposed",
             "--method", "LSODA", "--out", out],
            check=True, capture_output=True, env=env,
        )
        lsoda.append(time.perf_counter() - t0)
    med = statistics.median
    m_py, m_rs = med(py), med(rs)
    print(f"runs: {a.runs}")
    print(f"python paboc.run        median {m_py * 1e3:8.2f} ms  (min {min(py) * 1e3:.2f}, max {max(py) * 1e3:.2f})")
    print(f"rust design+run inside  median {m_rs * 1e3:8.2f} ms  (min {min(rs) * 1e3:.2f}, max {max(rs) * 1e3:.2f})")
    print(f"python overhead         median of per-call ratios {med([p / r - 1 for p, r in zip(py, rs)]) * 100:6.2f} %")
    if cli:
        print(f"cli whole process       median {med(cli) * 1e3:8.2f} ms  (min {min(cli) * 1e3:.2f}, max {max(cli) * 1e3:.2f})")
    if lsoda:
        print(f"scipy LSODA process     median {med(lsoda) * 1e3:8.2f} ms  ({len(lsoda)} runs)")


if __name__ == "__main__":
    main()
