"""The paper's closed loop as one numba-compiled right-hand side.

`build_kernel(model)` packs a `paper_model.Model` (design, graph, gains,
masks, attacks, state layout) into flat arrays and returns a numba `@njit`
function

    kernel(t, y, dy, attack_on)      # y, dy: float64 arrays of length model.dim

that writes f(t, y) into dy with the same formulas, term for term, as
`Model.rhs` (see paper_scipy.py's docstring and README.md): the masked (or
raw) received data, the coupling exp(theta_i) or theta_i, the compensator of
the proposed protocol, the plants and the leaders. `attack_on` (0.0 or 1.0)
switches the attacks on in the segment after the onset. The arrays are
captured by the closure, so numba compiles them in as constants (one
compilation per model); followers of different state and input sizes are
zero-padded to the largest.

Only the summation order differs from the NumPy version (explicit loops), so
the two agree to rounding.
"""
import numpy as np
from numba import njit


def _pad3(mats, r, c):
    out = np.zeros((len(mats), r, c))
    for k, m in enumerate(mats):
        m = np.atleast_2d(np.asarray(m, float))
        out[k, : m.shape[0], : m.shape[1]] = m
    return out


def build_kernel(model):
    """The numba kernel of `model` (see the module docstring)."""
    N, M, q = model.N, model.M, model.q
    fd = model.fd
    nx = np.array(model.nx, np.int64)
    mu = np.array([d["B"].shape[1] for d in fd], np.int64)
    nmax, mmax = int(nx.max()), int(mu.max())
    A = _pad3([d["A"] for d in fd], nmax, nmax)
    B = _pad3([d["B"] for d in fd], nmax, mmax)
    K = _pad3([d["K"] for d in fd], mmax, nmax)
    H = _pad3([d["H"] for d in fd], mmax, q)
    Pi = _pad3([d["Pi"] for d in fd], nmax, q)
    PB = _pad3(model.PB, nmax, mmax)
    xoff = np.asarray(model.xoff, np.int64)
    S = np.ascontiguousarray(model.S)
    Adj, G, deg = np.ascontiguousarray(model.Adj), np.ascontiguousarray(model.G), model.deg.copy()
    ka, kap_a = model.ka.copy(), model.kap_a.copy()
    kol, kap_ol = model.kol.copy(), model.kap_ol.copy()
    offl, offf = model.offl.copy(), model.offf.copy()
    proposed = model.protocol == "proposed"
    qg, alpha, c, beta_min = float(model.qg), float(model.alpha), float(model.c), float(model.beta_min)
    phl, sgl, dl = float(model.phl), float(model.sgl), float(model.dl)
    phf, sgf = float(model.phf), float(model.sgf)
    iz, ith, irho, il = model.iz, model.ith, model.irho, model.il

    @njit(cache=False, fastmath=False, boundscheck=False)
    def kernel(t, y, dy, attack_on):
        Zt = np.empty((N, q))
        XLt = np.empty((M, q))
        if proposed:
            fz = 1.0 + phf * np.exp(-sgf * t)
            fl = 1.0 + phl * np.exp(-sgl * t)
            el = np.exp(-dl * t)
            for j in range(N):
                eth = np.exp(-y[ith + j])
                for a in range(q):
                    Zt[j, a] = fz * (y[iz + j * q + a] + eth * offf[a])
            for r in range(M):
                for a in range(q):
                    XLt[r, a] = fl * (y[il + r * q + a] + offl[a] * el)
        else:
            for j in range(N):
                for a in range(q):
                    Zt[j, a] = y[iz + j * q + a]
            for r in range(M):
                for a in range(q):
                    XLt[r, a] = y[il + r * q + a]
        if proposed:
            den_floor = max(np.exp(-c * t * t), beta_min)
        else:
            den_floor = 0.0
        xi = np.empty(q)
        u = np.empty(mmax)
        w = np.empty(mmax)
        for i in range(N):
            zi = iz + i * q
            ss = 0.0
            for a in range(q):
                acc = 0.0
                for j in range(N):
                    acc += Adj[i, j] * Zt[j, a]
                for r in range(M):
                    acc += G[i, r] * XLt[r, a]
                acc -= deg[i] * y[zi + a]
                xi[a] = acc
                ss += acc * acc
            th = y[ith + i]
            coup = np.exp(th) if proposed else th
            for a in range(q):
                sz = 0.0
                for b in range(q):
                    sz += S[a, b] * y[zi + b]
                gol = kol[i, a] * np.exp(kap_ol[i, a] * t) if attack_on != 0.0 else 0.0
                dy[zi + a] = sz + coup * xi[a] + gol
            dy[ith + i] = qg * ss
            # follower i's plant and controller
            x0, n, m = xoff[i], nx[i], mu[i]
            for k in range(m):
                acc = 0.0
                for col in range(n):
                    acc += K[i, k, col] * y[x0 + col]
                for b in range(q):
                    acc += H[i, k, b] * y[zi + b]
                u[k] = acc
            drho = 0.0
            if proposed:
                nw2 = 0.0
                for k in range(m):
                    acc = 0.0
                    for row in range(n):
                        e = y[x0 + row]
                        for b in range(q):
                            e -= Pi[i, row, b] * y[zi + b]
                        acc += e * PB[i, row, k]
                    w[k] = acc
                    nw2 += acc * acc
                nw = np.sqrt(nw2)
                gain = np.exp(y[irho + i]) / (nw + den_floor)
                for k in range(m):
                    u[k] -= w[k] * gain
                drho = alpha * nw
            dy[irho + i] = drho
            for k in range(m):
                if attack_on != 0.0:
                    u[k] += ka[i, k] * np.exp(kap_a[i, k] * t)
            for row in range(n):
                acc = 0.0
                for col in range(n):
                    acc += A[i, row, col] * y[x0 + col]
                for k in range(m):
                    acc += B[i, row, k] * u[k]
                dy[x0 + row] = acc
        for r in range(M):
            for a in range(q):
                acc = 0.0
                for b in range(q):
                    acc += S[a, b] * y[il + r * q + b]
                dy[il + r * q + a] = acc

    return kernel
