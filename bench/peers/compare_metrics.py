#!/usr/bin/env python3
"""Agreement of two metrics.csv files (paboc's or a peer's), per scenario phase.

    python3 bench/peers/compare_metrics.py RUN REF [--scenario scenarios/paper.toml] [--json]

RUN and REF are metrics.csv files or directories holding one. Prints, per
phase window of the scenario, max dist and max ‖e^s_y‖ of both and their
relative difference, the curve error (max over the columns of
max_t |run − ref| / max_t |ref|), and exits 1 unless every window is within
1 % (or 1e-6 absolute) — paper_model.agreement.
"""
import argparse
import json
import pathlib
import sys
import tomllib

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from paper_model import Model, agreement, read_metrics_csv  # noqa: E402

DEFAULT_SCENARIO = pathlib.Path(__file__).resolve().parent / "../../scenarios/paper.toml"


def csv_path(p):
    p = pathlib.Path(p)
    return p / "metrics.csv" if p.is_dir() else p


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("run")
    ap.add_argument("ref")
    ap.add_argument("--scenario", default=str(DEFAULT_SCENARIO))
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    with open(args.scenario, "rb") as f:
        sc = tomllib.load(f)
    model = Model(sc, sc.get("simulation", {}).get("protocol", "proposed"))
    t, cols = read_metrics_csv(csv_path(args.run))
    esy = np.array([cols[f"esy_norm_{i}"] for i in model.fids])
    dist = np.array([cols[f"dist_{i}"] for i in model.fids])
    phases = sc.get("simulation", {}).get("phases", [[t[0], t[-1]]])
    a = agreement(model, t, esy, dist, csv_path(args.ref), phases)
    if args.json:
        print(json.dumps(a))
    else:
        for w in a.get("windows", []):
            print(f"[{w['t0']:5.2f}, {w['t1']:5.2f}] max dist {w['max_dist']:.6e} vs {w['max_dist_ref']:.6e} "
                  f"({w['max_dist_rel']:.2e}); max esy {w['max_esy_norm']:.6e} vs "
                  f"{w['max_esy_norm_ref']:.6e} ({w['max_esy_norm_rel']:.2e})")
        print(f"worst window {a.get('worst_window_rel', float('nan')):.2e}, curve error "
              f"{a.get('curve_err', float('nan')):.2e}, rows {a.get('common_rows')}: "
              f"{'within 1 %' if a.get('within') else 'NOT within 1 %'}")
    sys.exit(0 if a.get("within") else 1)


if __name__ == "__main__":
    main()
