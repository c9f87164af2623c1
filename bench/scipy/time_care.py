#!/usr/bin/env python3
"""Times scipy.linalg.solve_continuous_are on the systems of the criterion bench
crates/regulator/benches/riccati.rs (same deterministic generator, see below).

Run with one BLAS thread, from the repository root:
    OPENBLAS_NUM_THREADS=1 python3 bench/scipy/time_care.py

Generator (identical in benches/riccati.rs): SplitMix64 seeded with
0x5EED0000 + n; each draw z gives the double ((z >> 11) * 2^-53) * 2 - 1 in
[-1, 1). A (n x n) then B (n x m), both filled row by row, m = max(1, n // 4),
Q = I_n, U = I_m.
"""
import os
import statistics
import sys
import time

import numpy as np
import scipy.linalg as sl

MASK = (1 << 64) - 1


class SplitMix64:
    def __init__(self, seed):
        self.state = seed & MASK

    def next_u64(self):
        self.state = (self.state + 0x9E3779B97F4A7C15) & MASK
        z = self.state
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & MASK
        return z ^ (z >> 31)

    def uniform(self):
        return ((self.next_u64() >> 11) * 2.0**-53) * 2.0 - 1.0


def bench_system(n):
    rng = SplitMix64(0x5EED0000 + n)
    m = max(1, n // 4)
    a = np.array([[rng.uniform() for _ in range(n)] for _ in range(n)])
    b = np.array([[rng.uniform() for _ in range(m)] for _ in range(n)])
    return a, b, np.eye(n), np.eye(m)


def main():
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("warning: set OPENBLAS_NUM_THREADS=1 for a one-thread comparison", file=sys.stderr)
    for n in [2, 10, 50, 100, 200]:
        a, b, q, u = bench_system(n)
        repeats = {2: 2000, 10: 1000, 50: 100, 100: 40, 200: 15}[n]
        sl.solve_continuous_are(a, b, q, u)  # warm-up
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            p = sl.solve_continuous_are(a, b, q, u)
            times.append(time.perf_counter() - t0)
        g = b @ np.linalg.solve(u, b.T)
        pgp = p @ g @ p
        res = a.T @ p + p @ a + q - pgp
        rel = np.linalg.norm(res) / (np.linalg.norm(q) + 2 * np.linalg.norm(a) * np.linalg.norm(p) + np.linalg.norm(pgp))
        med = statistics.median(times)
        print(f"n={n:4d} m={b.shape[1]:3d} median={med * 1e3:10.4f} ms  repeats={repeats}  rel_residual={rel:.2e}  trace(P)={np.trace(p):.12e}")


if __name__ == "__main__":
    main()
