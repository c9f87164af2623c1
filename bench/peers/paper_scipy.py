#!/usr/bin/env python3
"""NumPy/SciPy peer of paboc: the paper's closed loop, both protocols.

This is the script a researcher would write to simulate the case study of
"Cyber-physical Defense for Heterogeneous Multi-agent Systems Against
Exponentially Unbounded Attacks on Signed Digraphs" (Wang, Rajabinezhad, Zhang,
Zuo) with scipy.integrate.solve_ivp. paboc uses it only to measure against
(speed and agreement of the metrics). It reads the same scenario TOML as the
Rust tool (default: ../../scenarios/paper.toml relative to this file). The
model (scenario, design, right-hand side, metrics) is paper_model.py, shared
with the compiled peers (paper_compiled.py).

Closed loop (conventions shared with paboc-sim; edge j -> i: i receives from j)
  xi_i   = sum_j a_ij z~_j - (sum_j |a_ij|) z_i + sum_r g_ir x~_r - (sum_r |g_ir|) z_i
           received data z~_j, x~_r: raw for `standard`; masked for `proposed`:
             x~_r = (1 + phi_l e^{-sigma_l t}) (x_r + off_l e^{-delta_l t})
             z~_j = (1 + phi_f e^{-sigma_f t}) (z_j + off_f e^{-theta_j})
  standard: z_i' = S z_i + theta_i xi_i + g_OL_i,  theta_i' = q |xi_i|^2,
            u_i = K_i x_i + H_i z_i
  proposed: z_i' = S z_i + exp(theta_i) xi_i + g_OL_i,  theta_i' = q |xi_i|^2,
            u_i = K_i x_i + H_i z_i - gh_i,  eps_i = x_i - Pi_i z_i,  w_i = B_i^T P_i eps_i,
            gh_i = w_i / (|w_i| + max(exp(-c t^2), beta_min)) * exp(rho_i),
            rho_i' = alpha |w_i|
  plant x_i' = A_i x_i + B_i (u_i + g_a_i); leaders x_r' = S x_r;
  attacks k exp(kappa t) (absolute t) for t >= onset, zero before.
State order: [x_1..x_N, z_1..z_N, theta_1..theta_N, rho_1..rho_N, leader states].

Integration: solve_ivp over [t0, onset] then [onset, t_end] (attack switching
times are breakpoints, as in paboc), t_eval every record_interval, terminal
event when max|state| exceeds the blow-up bound.

Usage:
    OPENBLAS_NUM_THREADS=1 python3 bench/peers/paper_scipy.py --protocol proposed \
        --method LSODA --json --out /tmp/peer
    python3 bench/peers/paper_scipy.py --design
"""
import time

_T_SCRIPT = time.perf_counter()

import argparse  # noqa: E402
import os  # noqa: E402
import pathlib  # noqa: E402
import sys  # noqa: E402
import tomllib  # noqa: E402

import numpy as np  # noqa: E402
import scipy  # noqa: E402
from scipy.integrate import solve_ivp  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from paper_model import (  # noqa: E402
    Model, check_design, distance_summary, emit, process_age_s, record_grid, segments,
    write_metrics_csv,
)

DEFAULT_SCENARIO = pathlib.Path(__file__).resolve().parent / "../../scenarios/paper.toml"


# ----------------------------------------------------------------------------
def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO))
    ap.add_argument("--protocol", choices=["proposed", "standard"], default=None,
                    help="default: the scenario's [simulation] protocol")
    ap.add_argument("--method", choices=["RK45", "LSODA", "Radau", "BDF", "DOP853", "RK23"],
                    default="LSODA")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--t-end", type=float, default=None, help="default: scenario t_end (20)")
    ap.add_argument("--out", default=None, help="directory for metrics.csv")
    ap.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    ap.add_argument("--design", action="store_true",
                    help="print the design and check it against the paper's table, then exit")
    args = ap.parse_args()

    with open(args.scenario, "rb") as f:
        sc = tomllib.load(f)
    simc = sc.get("simulation", {})
    protocol = args.protocol or simc.get("protocol", "proposed")
    model = Model(sc, protocol)

    if args.design:
        sys.exit(0 if check_design(model) else 1)

    t_end = float(args.t_end if args.t_end is not None else simc.get("t_end", 20.0))
    t0, t_rec, blow_up = record_grid(simc, t_end)

    def blow(t, y):
        return blow_up - np.max(np.abs(y))

    blow.terminal = True
    blow.direction = -1

    y = model.y0.copy()
    ts, Ys = [], []
    nfev = njev = nlu = 0
    status = "success"
    t_int = 0.0
    for a, b, te, attack_on in segments(model, t0, t_end, t_rec):
        model.attack_on = attack_on
        w0 = time.perf_counter()
        sol = solve_ivp(model.rhs, (a, b), y, method=args.method, t_eval=te,
                        rtol=args.rtol, atol=args.atol, events=blow)
        t_int += time.perf_counter() - w0
        nfev += sol.nfev
        njev += sol.njev
        nlu += sol.nlu
        keep = sol.t > (ts[-1][-1] if ts else -np.inf)  # boundary recorded once
        ts.append(sol.t[keep])
        Ys.append(sol.y[:, keep])
        if sol.status == 1:
            status = f"blow-up: max|state| exceeded {blow_up:g} at t = {sol.t_events[0][0]:.6g}"
            break
        if sol.status != 0:
            status = f"solver failed at t = {sol.t[-1] if len(sol.t) else a:.6g}: {sol.message}"
            break
        y = sol.y[:, -1]
    t = np.concatenate(ts)
    Y = np.hstack(Ys)
    w0 = time.perf_counter()
    esy, dist = model.metrics(t, Y)
    t_met = time.perf_counter() - w0

    if args.out:
        write_metrics_csv(args.out, model, t, esy, dist)

    summary = {
        "peer": "paper_scipy.py",
        "scenario": str(args.scenario),
        "protocol": protocol,
        "method": args.method,
        "rtol": args.rtol,
        "atol": args.atol,
        "t_end": t_end,
        "t_reached": float(t[-1]),
        "status": status,
        "nfev": int(nfev),
        "njev": int(njev),
        "nlu": int(nlu),
        "rhs_calls": int(model.nrhs),
        "wall_integration_s": t_int,
        "wall_metrics_s": t_met,
        **distance_summary(t, dist),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": sys.version.split()[0],
        "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
    }
    summary["wall_process_s"] = process_age_s(_T_SCRIPT)
    emit(summary, args.json)


if __name__ == "__main__":
    main()
