"""The paper's case study, shared by the peers of paboc (bench/peers/).

Scenario parsing (the same TOML file as paboc), the design per follower type
(regulator equations and CARE), the closed loop's layout and NumPy right-hand
side (both protocols, masks, attacks), the metrics (‖e^s_y‖ and the exact hull
distance) and the output helpers (record grid, metrics.csv, window maxima,
design check). `paper_scipy.py` integrates `Model.rhs` with SciPy;
`paper_compiled.py` integrates the numba kernel of `paper_numba.py`, built
from the same `Model`, with SUNDIALS CVODE or LSODA. See README.md.
"""
import json
import os
import sys
import time

import numpy as np
import scipy.linalg as sl
from scipy.spatial import ConvexHull

# The paper's design table (paper.md), per follower type, to two decimals.
PAPER_TABLE = {
    "type_a": {
        "Pi": [[-0.67, 1.33], [1.33, -0.67]],
        "Gamma": [[-1.33, 4.67], [3.33, -4.67]],
        "K": [[-0.64, -0.10], [-0.10, -0.49]],
        "H": [[-1.62, 5.46], [3.92, -4.86]],
    },
    "type_b": {
        "Pi": [[1.33, -0.67], [-0.67, 1.33]],
        "Gamma": [[-0.44, 7.56], [0.89, -7.11]],
        "K": [[-0.37, -0.59], [-0.93, -0.19]],
        "H": [[-0.35, 8.09], [2.00, -7.47]],
    },
    "type_c": {
        "Pi": [[1.50, -1.00], [-0.50, 2.00], [0.50, -1.00]],
        "Gamma": [[0.50, -4.00], [1.00, 5.00]],
        "K": [[-0.95, 0.0, -0.38], [0.0, -0.65, 0.0]],
        "H": [[2.12, -5.34], [0.68, 6.29]],
    },
}


def process_age_s(t_script):
    """Seconds since this process started (Linux /proc), else since `t_script`
    (a `time.perf_counter()` reading taken when the script started)."""
    try:
        with open("/proc/self/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
        start_ticks = int(fields[19])  # field 22 overall: starttime
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return uptime - start_ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.perf_counter() - t_script


# ----------------------------------------------------------------------------
# Design
# ----------------------------------------------------------------------------
def regulator(A, B, C, S, R):
    """Solve A Pi + B Gamma = Pi S, C Pi = R by the Kronecker (vec) system."""
    n, m = B.shape
    q = S.shape[0]
    p = C.shape[0]
    In, Iq = np.eye(n), np.eye(q)
    # vec(A Pi) = (I kron A) vec Pi, vec(Pi S) = (S^T kron I) vec Pi (column-major vec)
    top = np.hstack([np.kron(Iq, A) - np.kron(S.T, In), np.kron(Iq, B)])
    bot = np.hstack([np.kron(Iq, C), np.zeros((p * q, m * q))])
    M = np.vstack([top, bot])
    rhs = np.concatenate([np.zeros(n * q), R.reshape(-1, order="F")])
    sol, *_ = np.linalg.lstsq(M, rhs, rcond=None)
    Pi = sol[: n * q].reshape((n, q), order="F")
    Gamma = sol[n * q :].reshape((m, q), order="F")
    res = max(np.abs(A @ Pi + B @ Gamma - Pi @ S).max(), np.abs(C @ Pi - R).max())
    return Pi, Gamma, res


def design(ftype, S, R):
    A, B, C = (np.array(ftype[k], float) for k in "ABC")
    Q, U = np.array(ftype["Q"], float), np.array(ftype["U"], float)
    Pi, Gamma, res = regulator(A, B, C, S, R)
    P = sl.solve_continuous_are(A, B, Q, U)
    K = -np.linalg.solve(U, B.T @ P)
    H = Gamma - K @ Pi
    care_res = np.abs(A.T @ P + P @ A + Q - P @ B @ np.linalg.solve(U, B.T @ P)).max()
    return dict(A=A, B=B, C=C, Q=Q, U=U, Pi=Pi, Gamma=Gamma, P=P, K=K, H=H,
                reg_res=res, care_res=care_res)


# ----------------------------------------------------------------------------
# Scenario -> model
# ----------------------------------------------------------------------------
class Model:
    def __init__(self, sc, protocol):
        self.protocol = protocol
        self.S = np.array(sc["exosystem"]["S"], float)
        self.R = np.array(sc["exosystem"]["R"], float)
        q = self.S.shape[0]
        self.q = q
        leaders = sc["leader"]
        followers = sc["follower"]
        self.N, self.M = len(followers), len(leaders)
        fid = {f["id"]: i for i, f in enumerate(followers)}
        lid = {l["id"]: r for r, l in enumerate(leaders)}
        self.fids = [f["id"] for f in followers]
        self.designs = {name: design(t, self.S, self.R) for name, t in sc["follower_type"].items()}
        self.fd = [self.designs[f["type"]] for f in followers]
        self.types = [f["type"] for f in followers]

        # state layout
        self.nx = [d["A"].shape[0] for d in self.fd]
        self.xoff = np.concatenate([[0], np.cumsum(self.nx)]).astype(int)
        nxt = int(self.xoff[-1])
        N, M = self.N, self.M
        self.iz = nxt
        self.ith = self.iz + N * q
        self.irho = self.ith + N
        self.il = self.irho + N
        self.dim = self.il + M * q

        # graph
        self.Adj = np.zeros((N, N))
        for e in sc["graph"]["edges"]:
            self.Adj[fid[e["to"]], fid[e["from"]]] += e["weight"]
        self.G = np.zeros((N, M))
        for e in sc["graph"]["pinning"]:
            self.G[fid[e["follower"]], lid[e["leader"]]] += e["gain"]
        self.deg = np.abs(self.Adj).sum(1) + np.abs(self.G).sum(1)

        g = sc["gains"]
        self.qg, self.alpha, self.c = g["q"], g["alpha"], g["c"]
        self.beta_min = g.get("beta_min", 0.0)
        ml, mf = sc["masks"]["leader"], sc["masks"]["follower"]
        self.phl, self.sgl, self.dl = ml["phi"], ml["sigma"], ml["delta"]
        self.offl = np.array(ml["offset"], float)
        self.phf, self.sgf = mf["phi"], mf["sigma"]
        self.offf = np.array(mf["offset"], float)

        # attacks (exponential only: the paper's scenario)
        m_max = max(d["B"].shape[1] for d in self.fd)
        self.ka = np.zeros((N, m_max))
        self.kap_a = np.zeros((N, m_max))
        self.kol = np.zeros((N, q))
        self.kap_ol = np.zeros((N, q))
        self.onsets = set()
        for a in sc.get("attack", []):
            if a["kind"] != "exponential" or "end" in a:
                sys.exit(f"peer supports only exponential attacks without end, got {a}")
            i = fid[a["follower"]]
            k, kap = np.array(a["k"], float), np.array(a["kappa"], float)
            if a["layer"] == "actuator":
                self.ka[i, : len(k)], self.kap_a[i, : len(k)] = k, kap
            else:
                self.kol[i], self.kap_ol[i] = k, kap
            self.onsets.add(float(a["onset"]))
        if len(self.onsets) > 1:
            sys.exit("peer supports a single attack onset")
        self.onset = min(self.onsets) if self.onsets else np.inf
        self.attack_on = False

        # per-follower precomputed matrices
        self.PB = [d["P"] @ d["B"] for d in self.fd]  # eps^T P B = (B^T P eps)^T
        self.y0 = np.zeros(self.dim)
        for i, f in enumerate(followers):
            self.y0[self.xoff[i] : self.xoff[i + 1]] = f["x0"]
        for r, l in enumerate(leaders):
            self.y0[self.il + r * q : self.il + (r + 1) * q] = l["x0"]
        self.nrhs = 0

    def rhs(self, t, y):
        self.nrhs += 1
        N, M, q, S = self.N, self.M, self.q, self.S
        Z = y[self.iz : self.ith].reshape(N, q)
        th = y[self.ith : self.irho]
        rho = y[self.irho : self.il]
        XL = y[self.il :].reshape(M, q)
        if self.protocol == "proposed":
            Zt = (1.0 + self.phf * np.exp(-self.sgf * t)) * (Z + np.outer(np.exp(-th), self.offf))
            XLt = (1.0 + self.phl * np.exp(-self.sgl * t)) * (XL + self.offl * np.exp(-self.dl * t))
        else:
            Zt, XLt = Z, XL
        Xi = self.Adj @ Zt + self.G @ XLt - self.deg[:, None] * Z
        if self.attack_on:
            ga = self.ka * np.exp(self.kap_a * t)
            gol = self.kol * np.exp(self.kap_ol * t)
        else:
            ga = np.zeros_like(self.ka)
            gol = 0.0
        coup = np.exp(th) if self.protocol == "proposed" else th
        dy = np.empty_like(y)
        dy[self.iz : self.ith] = (Z @ S.T + coup[:, None] * Xi + gol).ravel()
        dy[self.ith : self.irho] = self.qg * (Xi * Xi).sum(1)
        drho = np.zeros(N)
        if self.protocol == "proposed":
            den_floor = max(np.exp(-self.c * t * t), self.beta_min)
        for i, d in enumerate(self.fd):
            x = y[self.xoff[i] : self.xoff[i + 1]]
            z = Z[i]
            m = d["B"].shape[1]
            u = d["K"] @ x + d["H"] @ z
            if self.protocol == "proposed":
                w = (x - d["Pi"] @ z) @ self.PB[i]
                nw = np.linalg.norm(w)
                u = u - w / (nw + den_floor) * np.exp(rho[i])
                drho[i] = self.alpha * nw
            dy[self.xoff[i] : self.xoff[i + 1]] = d["A"] @ x + d["B"] @ (u + ga[i, :m])
        dy[self.irho : self.il] = drho
        dy[self.il :] = (XL @ S.T).ravel()
        return dy

    # ------------------------------------------------------------------ metrics
    def metrics(self, ts, Y):
        """esy_norm (N x T) and dist (N x T) from states Y (dim x T)."""
        N, M, q = self.N, self.M, self.q
        T = len(ts)
        yf = np.empty((N, q, T))
        for i, d in enumerate(self.fd):
            yf[i] = d["C"] @ Y[self.xoff[i] : self.xoff[i + 1]]
        XL = Y[self.il :].reshape(M, q, T)
        yl = np.einsum("ab,rbt->rat", self.R, XL)
        esy = (np.einsum("ij,jat->iat", self.Adj, yf) + np.einsum("ir,rat->iat", self.G, yl)
               - self.deg[:, None, None] * yf)
        esy_norm = np.linalg.norm(esy, axis=1)
        dist = np.empty((N, T))
        for k in range(T):
            pts = np.vstack([yl[:, :, k], -yl[:, :, k]])
            dist[:, k] = hull_distances(yf[:, :, k], pts)
        return esy_norm, dist


def seg_dist(p, a, b):
    ab = b - a
    den = ab @ ab
    s = 0.0 if den == 0.0 else min(1.0, max(0.0, (p - a) @ ab / den))
    return float(np.linalg.norm(p - (a + s * ab)))


def hull_distances(ps, pts):
    """Exact Euclidean distances of the rows of ps to conv(pts), 2-D (0 inside)."""
    if pts.shape[1] != 2:
        raise NotImplementedError("peer's hull distance is 2-D only")
    if not np.all(np.isfinite(pts)):
        return np.full(len(ps), np.nan)
    try:
        h = ConvexHull(pts)
        v = pts[h.vertices]  # counter-clockwise in 2-D
        edges = [(v[j], v[(j + 1) % len(v)]) for j in range(len(v))]
        eq = h.equations  # n . x + b <= 0 inside (unit outward normals)
    except Exception:  # degenerate (collinear) point set: a segment
        c = pts.mean(0)
        dirn = pts - c
        k = np.argmax(np.linalg.norm(dirn, axis=1))
        u = dirn[k] / max(np.linalg.norm(dirn[k]), 1e-300)
        s = dirn @ u
        edges = [(c + s.min() * u, c + s.max() * u)]
        eq = None
    out = np.empty(len(ps))
    for i, p in enumerate(ps):
        if not np.all(np.isfinite(p)):
            out[i] = np.nan
        elif eq is not None and np.all(eq[:, :2] @ p + eq[:, 2] <= 0.0):
            out[i] = 0.0
        else:
            out[i] = min(seg_dist(p, a, b) for a, b in edges)
    return out


# ----------------------------------------------------------------------------
# Shared driver helpers
# ----------------------------------------------------------------------------
def record_grid(simc, t_end):
    """(t0, t_end, record times, blow-up bound) from the [simulation] table."""
    t0 = float(simc.get("t_start", 0.0))
    dt = float(simc.get("record_interval", 0.01))
    blow_up = float(simc.get("blow_up", 1e12))
    n_rec = int(round((t_end - t0) / dt))
    t_rec = np.round(t0 + dt * np.arange(n_rec + 1), 12)
    t_rec[-1] = t_end
    return t0, t_rec, blow_up


def segments(model, t0, t_end, t_rec):
    """The integration segments [a, b] (the attack onset is a breakpoint), each
    with its record times and whether the attack is on in it."""
    cuts = [t0] + [s for s in sorted(model.onsets) if t0 < s < t_end] + [t_end]
    out = []
    for a, b in zip(cuts[:-1], cuts[1:]):
        te = t_rec[(t_rec >= a - 1e-12) & (t_rec <= b + 1e-12)]
        out.append((a, b, np.clip(te, a, b), a >= model.onset))
    return out


def write_metrics_csv(out, model, t, esy, dist):
    """DIR/metrics.csv with the columns t, esy_norm_<id>..., dist_<id>... (as paboc)."""
    import pathlib

    out = pathlib.Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ids = model.fids
    cols = ["t"] + [f"esy_norm_{i}" for i in ids] + [f"dist_{i}" for i in ids]
    data = np.column_stack([t, esy.T, dist.T])
    np.savetxt(out / "metrics.csv", data, delimiter=",", header=",".join(cols),
               comments="", fmt="%.17g")


def window_max(t, dist, lo, hi):
    """max over followers and record times in [lo, hi] of dist (None if empty)."""
    msk = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    return float(np.max(dist[:, msk])) if msk.any() else None


def distance_summary(t, dist):
    """The case-study distance metrics both peers report (keys as in paboc's summary)."""
    return {
        "max_dist_5_8": window_max(t, dist, 5.0, 8.0),
        "max_dist_10_20": window_max(t, dist, 10.0, 20.0),
        "dist_end": float(np.max(dist[:, -1])),
        "dist_end_per_follower": [float(v) for v in dist[:, -1]],
    }


def emit(summary, as_json):
    """Prints a peer's summary: one JSON line, or one `key: value` line per entry."""
    if as_json:
        print(json.dumps(summary))
    else:
        for k, v in summary.items():
            print(f"{k}: {v}")


def check_design(model):
    """Prints the design with residuals, checks it against the paper's table;
    returns whether every entry is within 0.0055 (the table has 2 decimals)."""
    ok = True
    np.set_printoptions(precision=4, suppress=True)
    for name, d in model.designs.items():
        print(f"== {name}: regulator residual {d['reg_res']:.1e}, CARE residual {d['care_res']:.1e}")
        for key in ["Pi", "Gamma", "P", "K", "H"]:
            print(f"{key} =\n{d[key]}")
        ref = PAPER_TABLE.get(name)
        if ref:
            for key, val in ref.items():
                err = np.abs(d[key] - np.array(val)).max()
                good = err <= 0.0055  # the table is rounded to 2 decimals (half unit + slack)
                ok &= bool(good)
                print(f"   {key} vs paper table: max |diff| {err:.4f} (<= 0.0055: {'OK' if good else 'MISMATCH'})")
    print("design matches the paper's table" if ok else "DESIGN MISMATCH")
    return ok


def windows_summary(t, esy, dist, phases):
    """Per window [lo, hi]: max dist and max ‖e^s_y‖ over followers and record times."""
    out = []
    for lo, hi in phases:
        msk = (t >= lo - 1e-9) & (t <= hi + 1e-9)
        out.append({"t0": lo, "t1": hi,
                    "max_dist": float(np.max(dist[:, msk])) if msk.any() else None,
                    "max_esy_norm": float(np.max(esy[:, msk])) if msk.any() else None})
    return out


def read_metrics_csv(path):
    """(t, {column: values}) of a metrics.csv (paboc's or a peer's)."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, 0], {h: data[:, k] for k, h in enumerate(header) if k > 0}


def agreement(model, t, esy, dist, ref_path, phases, rel=0.01, abs_floor=1e-6):
    """Compares this run's metrics with a reference metrics.csv on the common
    record times: per window, the relative difference of max dist and of
    max ‖e^s_y‖ (|run − ref| / |ref|, a difference within `abs_floor` counts
    as 0); and the curve error, max over the columns of max_t |run − ref| /
    max_t |ref|. `within` is whether every window's difference is within
    max(rel·|ref|, abs_floor)."""
    t_ref, cols = read_metrics_csv(ref_path)
    key = np.round(t, 9)
    common, i_run, i_ref = np.intersect1d(key, np.round(t_ref, 9), return_indices=True)
    if len(common) == 0:
        return {"reference": str(ref_path), "error": "no common record times"}
    tt = t[i_run]
    mine = {}
    for k, fid in enumerate(model.fids):
        mine[f"esy_norm_{fid}"] = esy[k, i_run]
        mine[f"dist_{fid}"] = dist[k, i_run]
    curve = 0.0
    for c, v in mine.items():
        r = cols[c][i_ref]
        curve = max(curve, float(np.max(np.abs(v - r)) / max(np.max(np.abs(r)), 1e-300)))

    wins, worst, within = [], 0.0, True
    for lo, hi in phases:
        msk = (tt >= lo - 1e-9) & (tt <= hi + 1e-9)
        if not msk.any():
            continue
        row = {"t0": lo, "t1": hi}
        for name, pre in (("max_dist", "dist_"), ("max_esy_norm", "esy_norm_")):
            a = max(float(np.max(v[msk])) for c, v in mine.items() if c.startswith(pre))
            b = max(float(np.max(cols[c][i_ref][msk])) for c in mine if c.startswith(pre))
            row[name] = a
            row[name + "_ref"] = b
            row[name + "_rel"] = abs(a - b) / max(abs(b), 1e-300)
            worst = max(worst, row[name + "_rel"])
            within &= abs(a - b) <= max(rel * abs(b), abs_floor)
        wins.append(row)
    return {"reference": str(ref_path), "common_rows": int(len(common)), "windows": wins,
            "worst_window_rel": worst, "curve_err": curve, "within": bool(within)}
