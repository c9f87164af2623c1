#!/usr/bin/env python3
"""Compiled peers of paboc: the paper's closed loop with SUNDIALS CVODE or LSODA.

The same model as paper_scipy.py (paper_model.py: scenario, design, masks,
attacks, metrics), with the right-hand side compiled by numba
(paper_numba.py) and integrated by a compiled solver, as a control engineer
who wants speed from Python would do:

  --solver cvode     SUNDIALS CVODE (BDF, orders 1-5, Newton with the dense
                     direct linear solver), the SUNDIALS 7.9 libraries of the
                     scikit-sundae wheel called through their C API
                     (cvode_ctypes.py) with a numba @cfunc RHS and the output
                     loop in numba: no Python during the integration. No
                     Jacobian is supplied: CVODE forms its own dense
                     difference-quotient Jacobian, as a typical user leaves it.
  --solver cvode-py  the same CVODE through scikit-sundae's Python API, its RHS
                     a numba @njit function (scikit-sundae calls a Python
                     callable from Cython; it has no entry for a C pointer).
  --solver lsoda     LSODA (automatic Adams/BDF switching, dense
                     finite-difference Jacobian) through numbalsoda, the C++
                     LSODA called with the address of a numba @cfunc RHS.

Integration as in paper_scipy.py: [t0, onset] then [onset, t_end] (the attack
onset is a breakpoint: CVODE gets tstop at the segment end; LSODA's output
times end there), output every record_interval, rtol/atol scalar. The
blow-up bound is checked at the record times (the run is cut at the first
record time past it); neither library is given a root function.

Timing: the kernel is compiled first (compile_s), one full run warms up
(warmup_s: numba's remaining specialisations, first-touch allocations), then
--runs N timed runs; wall_integration_s is their median, each run timed with
time.perf_counter around the solver calls (solver set-up included, the
metrics excluded).

Usage:
    OPENBLAS_NUM_THREADS=1 python3 bench/peers/paper_compiled.py --solver cvode \
        --json --runs 9 --out /tmp/cvode
"""
import time

_T_SCRIPT = time.perf_counter()

import argparse  # noqa: E402
import os  # noqa: E402
import pathlib  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tomllib  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from paper_model import (  # noqa: E402
    Model, agreement, distance_summary, emit, process_age_s, record_grid, segments, windows_summary,
    write_metrics_csv,
)

DEFAULT_SCENARIO = pathlib.Path(__file__).resolve().parent / "../../scenarios/paper.toml"


def missing(module, err):
    """Exit 3 with a message naming the module that is not installed."""
    print(f"paper_compiled.py: Python module '{module}' is not available ({err}); "
          f"install it with: pip install -r bench/peers/requirements-compiled.txt "
          f"(see bench/peers/README.md)", file=sys.stderr)
    sys.exit(3)


class CvodeCPeer:
    """CVODE through its C API (cvode_ctypes.py): @cfunc RHS, every counter."""
    name = "cvode"

    def __init__(self, model, kernel, rtol, atol):
        try:
            import sksundae
            from cvode_ctypes import CvodeC
        except ImportError as e:
            missing(getattr(e, "name", None) or "sksundae", e)
        self.version = {"scikit-sundae": sksundae.__version__, "sundials": "7.9.0 (bundled)"}
        self.c = CvodeC(kernel, model.dim, rtol, atol)

    def solve(self, a, b, te, y, attack_on):
        t, Y, ok, msg, cnt = self.c.solve(a, b, te, y, attack_on)
        return t, Y, ok, msg, cnt


class CvodePyPeer:
    """CVODE through scikit-sundae's Python API (numba @njit RHS)."""
    name = "cvode-py"

    def __init__(self, model, kernel, rtol, atol):
        try:
            import sksundae
            from numba import njit
        except ImportError as e:
            missing(getattr(e, "name", None) or "sksundae", e)
        self.sun = sksundae
        self.version = {"scikit-sundae": sksundae.__version__}
        self.dim = model.dim
        self.rtol, self.atol = rtol, atol

        @njit
        def rhsfn(t, y, yp, ud):  # ud = ([attack_on, rhs call counter],)
            c = ud[0]
            kernel(t, y, yp, c[0])
            c[1] += 1.0

        self.rhsfn = rhsfn
        self.ud = np.zeros(2)
        # Compile for the array types scikit-sundae passes (y read-only, yp writable).
        y = model.y0.copy()
        y.setflags(write=False)
        # (a 1-tuple: scikit-sundae tests `if userdata`, ambiguous for an array)
        rhsfn(0.0, y, np.empty(self.dim), (self.ud,))
        rhsfn(0.0, model.y0.copy(), np.empty(self.dim), (self.ud,))

    def solve(self, a, b, te, y, attack_on):
        """Returns (times, states (len(te) x dim), ok, message, counters)."""
        self.ud[:] = (1.0 if attack_on else 0.0, 0.0)
        solver = self.sun.cvode.CVODE(self.rhsfn, userdata=(self.ud,), method="BDF",
                                      linsolver="dense", rtol=self.rtol, atol=self.atol,
                                      max_num_steps=100000)
        sol = solver.solve(te, y)
        cnt = {"nfev": int(sol.nfev), "njev": int(sol.njev), "rhs_calls": int(self.ud[1])}
        return np.asarray(sol.t), np.asarray(sol.y), bool(sol.success), str(sol.message), cnt

    def count_steps(self, a, b, y, attack_on):
        """Internal steps of [a, b] from an untimed one-step-mode run (CVODE
        then chooses its first step for the interval [a, b] instead of
        [a, a + record_interval], so the count is close to, not exactly, the
        timed runs')."""
        self.ud[:] = (1.0 if attack_on else 0.0, 0.0)
        solver = self.sun.cvode.CVODE(self.rhsfn, userdata=(self.ud,), method="BDF",
                                      linsolver="dense", rtol=self.rtol, atol=self.atol,
                                      max_num_steps=100000)
        sol = solver.solve(np.array([a, b]), y)
        return len(sol.t) - 1


class LsodaPeer:
    name = "lsoda"

    def __init__(self, model, kernel, rtol, atol):
        try:
            import numbalsoda
            from numba import carray, cfunc
        except ImportError as e:
            missing(getattr(e, "name", None) or "numbalsoda", e)
        from importlib.metadata import version

        self.lsoda = numbalsoda.lsoda
        self.version = {"numbalsoda": version("numbalsoda")}
        dim = model.dim
        self.rtol, self.atol = rtol, atol

        @cfunc(numbalsoda.lsoda_sig)
        def rhs(t, u, du, p):  # p = [attack_on, rhs call counter]
            y = carray(u, (dim,))
            dy = carray(du, (dim,))
            pp = carray(p, (2,))
            kernel(t, y, dy, pp[0])
            pp[1] += 1.0

        self.address = rhs.address
        self.data = np.zeros(2)
        # Compile numbalsoda's own @njit driver for these argument types.
        self.lsoda(self.address, model.y0.copy(), np.array([0.0, 1e-9]), data=self.data,
                   rtol=rtol, atol=atol, mxstep=10)

    def solve(self, a, b, te, y, attack_on):
        self.data[:] = (1.0 if attack_on else 0.0, 0.0)
        usol, ok = self.lsoda(self.address, np.ascontiguousarray(y), te, data=self.data,
                              rtol=self.rtol, atol=self.atol, mxstep=500000)
        cnt = {"nfev": int(self.data[1]), "rhs_calls": int(self.data[1])}
        if not ok:
            # numbalsoda does not say at which output LSODA stopped (the rows
            # after it are uninitialised): keep only the segment's initial row.
            return te[:1], usol[:1], False, "LSODA returned istate <= 0", cnt
        return te, usol, True, "", cnt

    def count_steps(self, a, b, y, attack_on):
        return None  # numbalsoda 0.3.4 keeps LSODA's nst/nje private


def integrate(peer, model, segs, blow_up):
    """One full run: (t, Y (dim x T), status, counters summed, integration s)."""
    y = model.y0.copy()
    ts, Ys = [], []
    tot = {}
    status = "success"
    t_int = 0.0
    for a, b, te, attack_on in segs:
        w0 = time.perf_counter()
        t, Y, ok, msg, cnt = peer.solve(a, b, te, y, attack_on)
        t_int += time.perf_counter() - w0
        for k, v in cnt.items():
            tot[k] = tot.get(k, 0) + v
        if not ok:
            fin = np.all(np.isfinite(Y), axis=1)
            n_ok = int(np.argmin(fin)) if not fin.all() else len(t)
            t, Y = t[:n_ok], Y[:n_ok]
            status = f"solver failed in [{a:g}, {b:g}]: {msg}"
        big = np.max(np.abs(Y), axis=1) > blow_up if len(t) else np.zeros(0, bool)
        if big.any():
            k = int(np.argmax(big))
            status = f"blow-up: max|state| exceeded {blow_up:g} at record time t = {t[k]:.6g}"
            t, Y = t[:k], Y[:k]
        keep = t > (ts[-1][-1] if ts else -np.inf)  # boundary recorded once
        ts.append(t[keep])
        Ys.append(Y[keep].T)
        if status != "success":
            break
        y = Y[-1].copy()
    return np.concatenate(ts), np.hstack(Ys), status, tot, t_int


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario", nargs="?", default=str(DEFAULT_SCENARIO))
    ap.add_argument("--solver", choices=["cvode", "cvode-py", "lsoda"], required=True,
                    help="cvode: CVODE's C API with a @cfunc RHS; cvode-py: scikit-sundae's "
                    "Python API with an @njit RHS; lsoda: numbalsoda with a @cfunc RHS")
    ap.add_argument("--protocol", choices=["proposed", "standard"], default=None,
                    help="default: the scenario's [simulation] protocol")
    ap.add_argument("--rtol", type=float, default=1e-6)
    ap.add_argument("--atol", type=float, default=1e-9)
    ap.add_argument("--t-end", type=float, default=None, help="default: scenario t_end (20)")
    ap.add_argument("--runs", type=int, default=5,
                    help="timed runs after the warm-up run (median reported); default 5")
    ap.add_argument("--out", default=None, help="directory for metrics.csv")
    ap.add_argument("--reference", default=None,
                    help="a metrics.csv (or its directory) to compare with: agreement per window")
    ap.add_argument("--json", action="store_true", help="print a JSON summary on stdout")
    args = ap.parse_args()
    if args.runs < 1:
        ap.error("--runs must be at least 1")

    with open(args.scenario, "rb") as f:
        sc = tomllib.load(f)
    simc = sc.get("simulation", {})
    protocol = args.protocol or simc.get("protocol", "proposed")
    model = Model(sc, protocol)
    t_end = float(args.t_end if args.t_end is not None else simc.get("t_end", 20.0))
    t0, t_rec, blow_up = record_grid(simc, t_end)
    segs = segments(model, t0, t_end, t_rec)

    w0 = time.perf_counter()
    try:
        from paper_numba import build_kernel
    except ImportError as e:
        missing(getattr(e, "name", None) or "numba", e)
    kernel = build_kernel(model)
    peer_cls = {"cvode": CvodeCPeer, "cvode-py": CvodePyPeer, "lsoda": LsodaPeer}[args.solver]
    peer = peer_cls(model, kernel, args.rtol, args.atol)
    compile_s = time.perf_counter() - w0

    w0 = time.perf_counter()
    integrate(peer, model, segs, blow_up)
    warmup_s = time.perf_counter() - w0
    times = []
    for _ in range(args.runs):
        t, Y, status, cnt, t_int = integrate(peer, model, segs, blow_up)
        times.append(t_int)
    steps = cnt.get("steps")
    if args.solver == "cvode-py" and status == "success":
        steps = 0
        for a, b, te, on in segs:
            y_a = Y[:, int(np.searchsorted(t, a - 1e-12))].copy()  # the recorded state at a
            steps += peer.count_steps(a, b, y_a, on)

    w0 = time.perf_counter()
    esy, dist = model.metrics(t, Y)
    t_met = time.perf_counter() - w0
    if args.out:
        write_metrics_csv(args.out, model, t, esy, dist)

    import numba

    phases = simc.get("phases", [[t0, t_end]])
    summary = {
        "peer": "paper_compiled.py",
        "solver": args.solver,
        "method": {"cvode": "CVODE BDF, dense direct solver, DQ Jacobian",
                   "cvode-py": "CVODE BDF, dense direct solver, DQ Jacobian",
                   "lsoda": "LSODA (Adams/BDF), dense FD Jacobian"}[args.solver],
        "rhs": {"cvode": "numba @cfunc (C function pointer), output loop in numba",
                "cvode-py": "numba @njit (via scikit-sundae's Python callback)",
                "lsoda": "numba @cfunc (C function pointer)"}[args.solver],
        "scenario": str(args.scenario),
        "protocol": protocol,
        "rtol": args.rtol,
        "atol": args.atol,
        "t_end": t_end,
        "t_reached": float(t[-1]),
        "status": status,
        "runs": args.runs,
        "compile_s": compile_s,
        "warmup_s": warmup_s,
        "wall_integration_s": statistics.median(times),
        "wall_integration_min_s": min(times),
        "wall_integration_max_s": max(times),
        "steps": steps,
        "steps_note": {"cvode": "CVodeGetNumSteps",
                       "cvode-py": "from an untimed one-step-mode run per segment (approximate)",
                       "lsoda": "not reported by numbalsoda"}[args.solver],
        "nfev": cnt.get("nfev"),
        "njev": cnt.get("njev"),
        "nlu": cnt.get("nlu"),
        "rhs_calls": cnt.get("rhs_calls"),
        "counters": cnt,
        "wall_metrics_s": t_met,
        **distance_summary(t, dist),
        "windows": windows_summary(t, esy, dist, phases),
        **peer.version,
        "numba": numba.__version__,
        "numpy": np.__version__,
        "python": sys.version.split()[0],
        "openblas_num_threads": os.environ.get("OPENBLAS_NUM_THREADS"),
    }
    if args.reference:
        ref = pathlib.Path(args.reference)
        summary["agreement"] = agreement(model, t, esy, dist, ref / "metrics.csv" if ref.is_dir() else ref,
                                         phases)
    summary["wall_process_s"] = process_age_s(_T_SCRIPT)
    emit(summary, args.json)


if __name__ == "__main__":
    main()
