#!/usr/bin/env python3
"""Whole-process time of `paboc run` for several binaries, interleaved.

Usage:
    python3 bench/whole_process.py [--rounds N] [--out-base DIR] BIN [BIN ...] [-- RUN ARGS]

Each round runs every binary once, in the order given, as
`BIN run --protocol proposed --no-figures --out OUT_BASE/o_<k> [RUN ARGS]`
(the output directory is removed before each run), and measures the wall time
from spawn to exit and the child's CPU time (user + sys, from `wait4`).
Interleaving spreads the machine's load over all binaries alike. Prints per
binary the median wall time (min, max), the median CPU time, the ratio of the
median wall time to the first binary's, and the 1-minute load average seen
during the rounds. Exit 1 when a run fails.

Typical use: a baseline build copied aside against the current one, to a tmpfs
and to disk:

    python3 bench/whole_process.py --rounds 21 --out-base /dev/shm old/paboc target/release/paboc
    python3 bench/whole_process.py --rounds 21 --out-base /var/tmp old/paboc target/release/paboc
"""

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import time


def main() -> int:
    argv = sys.argv[1:]
    extra = []
    if "--" in argv:
        k = argv.index("--")
        argv, extra = argv[:k], argv[k + 1 :]
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rounds", type=int, default=21)
    p.add_argument("--out-base", default="/dev/shm")
    p.add_argument("bins", nargs="+")
    a = p.parse_args(argv)
    wall = {b: [] for b in a.bins}
    cpu = {b: [] for b in a.bins}
    loads = []
    for _ in range(a.rounds):
        for k, b in enumerate(a.bins):
            out = os.path.join(a.out_base, f"o_{k}")
            shutil.rmtree(out, ignore_errors=True)
            cmd = [b, "run", "--protocol", "proposed", "--no-figures", "--out", out, *extra]
            t0 = time.perf_counter()
            child = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            _, status, usage = os.wait4(child.pid, 0)
            wall[b].append(time.perf_counter() - t0)
            cpu[b].append(usage.ru_utime + usage.ru_stime)
            if status != 0:
                print(f"{b}: exit status {status}", file=sys.stderr)
                return 1
        loads.append(os.getloadavg()[0])
    base = statistics.median(wall[a.bins[0]])
    for b in a.bins:
        w = wall[b]
        med = statistics.median(w)
        print(
            f"{b}: wall median {1e3 * med:.1f} ms (min {1e3 * min(w):.1f}, max {1e3 * max(w):.1f}), "
            f"CPU median {1e3 * statistics.median(cpu[b]):.1f} ms, ratio to the first {med / base:.3f}"
        )
    print(f"{a.rounds} rounds; load average (1 min) during the rounds {min(loads):.2f}-{max(loads):.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
