#!/usr/bin/env python3
"""Checks paper_numba's compiled kernel against paper_model.Model.rhs.

Random states (seeded), times in [0, 20], both protocols, attacks on and off;
exits 1 when the largest relative difference (max |Δ| / max(1, max |f|))
exceeds 1e-13 — rounding of a different summation order is ~1e-16.

    python3 bench/peers/check_kernel.py [SCENARIO]
"""
import pathlib
import sys
import tomllib

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from paper_model import Model  # noqa: E402
from paper_numba import build_kernel  # noqa: E402

path = sys.argv[1] if len(sys.argv) > 1 else pathlib.Path(__file__).resolve().parent / "../../scenarios/paper.toml"
with open(path, "rb") as f:
    sc = tomllib.load(f)
rng = np.random.default_rng(17)
ok = True
for proto in ["proposed", "standard"]:
    m = Model(sc, proto)
    k = build_kernel(m)
    dy = np.empty(m.dim)
    worst = 0.0
    for trial in range(400):
        y = rng.normal(size=m.dim) * 0.5
        t = rng.uniform(0.0, 20.0)
        m.attack_on = bool(trial % 2) and t >= m.onset
        ref = m.rhs(t, y)
        k(t, y, dy, 1.0 if m.attack_on else 0.0)
        worst = max(worst, float(np.max(np.abs(dy - ref)) / max(1.0, np.max(np.abs(ref)))))
    good = worst <= 1e-13
    ok &= good
    print(f"{proto}: max relative difference {worst:.2e} over 400 states ({'OK' if good else 'FAIL'})")
sys.exit(0 if ok else 1)
