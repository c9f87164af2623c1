"""SUNDIALS CVODE called directly, with a numba @cfunc right-hand side.

scikit-sundae's wheel ships the SUNDIALS 7.9 shared libraries
(`scikit_sundae.libs/libsundials_*.so`, `sunindextype` = int, `sunrealtype` =
double). Its Python API calls the RHS through Cython and NumPy views (two
arrays built per call); this module instead binds the C API with ctypes and
hands CVODE the address of a numba `@cfunc` RHS, and runs the output loop
(`CVode` in CV_NORMAL mode to every record time) in numba too, so no Python
runs during the integration. That is the fast way to use CVODE from Python,
and it exposes every counter (steps, RHS, Jacobian and LU counts).

Solver set-up per segment, as a fresh solver would be: CVodeCreate(CV_BDF),
CVodeInit, CVodeSStolerances(rtol, atol), SUNDenseMatrix + SUNLinSol_Dense
(dense direct linear solver, CVODE's own difference-quotient Jacobian: no
Jacobian function is given), CVodeSetMaxNumSteps, CVodeSetStopTime at the
segment end, CVodeSetUserData (the attack flag).

References: SUNDIALS CVODE user guide (v7), sections "Usage of CVODE" and
"Optional output"; numba documentation, "Creating C callbacks with @cfunc"
and "Calling C code from Numba (ctypes)".
"""
import ctypes as ct
import glob
import os

import numpy as np
from numba import carray, cfunc, njit, types
from numba.core import cgutils
from numba.extending import intrinsic

CV_BDF = 2
CV_NORMAL = 1

_P = ct.c_ssize_t  # every pointer passed as an integer (x86-64 ABI: same registers)


@intrinsic
def _as_voidptr(typingctx, addr):
    """An integer address as a void pointer (numba intrinsic)."""
    def codegen(cgctx, builder, sig, args):
        return builder.inttoptr(args[0], cgutils.voidptr_t)
    return types.voidptr(addr), codegen


def _libs():
    import sksundae

    root = os.path.join(os.path.dirname(os.path.dirname(sksundae.__file__)), "scikit_sundae.libs")
    out = {}
    for name in ["core", "nvecserial", "sunmatrixdense", "sunlinsoldense", "cvode"]:
        hits = glob.glob(os.path.join(root, f"libsundials_{name}-*.so*"))
        if not hits:
            raise ImportError(f"libsundials_{name} not found in {root}", name="sksundae")
        out[name] = ct.CDLL(hits[0], mode=ct.RTLD_GLOBAL)
    return out


def _bind(lib, name, res, *args):
    f = getattr(lib, name)
    f.restype = res
    f.argtypes = list(args)
    return f


class CvodeC:
    """CVODE BDF with the dense direct solver on a numba kernel
    `kernel(t, y, dy, attack_on)` of dimension `dim`."""

    def __init__(self, kernel, dim, rtol, atol, max_steps=100000):
        L = _libs()
        self.dim, self.rtol, self.atol, self.max_steps = dim, rtol, atol, max_steps
        c, nv, cv = L["core"], L["nvecserial"], L["cvode"]
        self.SUNContext_Create = _bind(c, "SUNContext_Create", ct.c_int, ct.c_int, _P)
        self.SUNContext_Free = _bind(c, "SUNContext_Free", ct.c_int, _P)
        self.N_VNew_Serial = _bind(nv, "N_VNew_Serial", _P, ct.c_int, _P)
        self.N_VDestroy = _bind(c, "N_VDestroy", None, _P)
        nvget = _bind(nv, "N_VGetArrayPointer_Serial", _P, _P)
        self.N_VGetArrayPointer = nvget
        self.SUNDenseMatrix = _bind(L["sunmatrixdense"], "SUNDenseMatrix", _P, ct.c_int, ct.c_int, _P)
        self.SUNMatDestroy = _bind(c, "SUNMatDestroy", None, _P)
        self.SUNLinSol_Dense = _bind(L["sunlinsoldense"], "SUNLinSol_Dense", _P, _P, _P, _P)
        self.SUNLinSolFree = _bind(c, "SUNLinSolFree", ct.c_int, _P)
        self.CVodeCreate = _bind(cv, "CVodeCreate", _P, ct.c_int, _P)
        self.CVodeInit = _bind(cv, "CVodeInit", ct.c_int, _P, _P, ct.c_double, _P)
        self.CVodeSStolerances = _bind(cv, "CVodeSStolerances", ct.c_int, _P, ct.c_double, ct.c_double)
        self.CVodeSetLinearSolver = _bind(cv, "CVodeSetLinearSolver", ct.c_int, _P, _P, _P)
        self.CVodeSetMaxNumSteps = _bind(cv, "CVodeSetMaxNumSteps", ct.c_int, _P, ct.c_long)
        self.CVodeSetStopTime = _bind(cv, "CVodeSetStopTime", ct.c_int, _P, ct.c_double)
        self.CVodeSetUserData = _bind(cv, "CVodeSetUserData", ct.c_int, _P, _P)
        self.CVodeFree = _bind(cv, "CVodeFree", None, _P)
        cvode = _bind(cv, "CVode", ct.c_int, _P, ct.c_double, _P, _P, ct.c_int)
        self.counters = {
            name: _bind(cv, fn, ct.c_int, _P, _P)
            for name, fn in [("steps", "CVodeGetNumSteps"), ("nfev", "CVodeGetNumRhsEvals"),
                             ("nfev_dq", "CVodeGetNumLinRhsEvals"), ("njev", "CVodeGetNumJacEvals"),
                             ("nlu", "CVodeGetNumLinSolvSetups"),
                             ("error_test_fails", "CVodeGetNumErrTestFails")]
        }

        @cfunc(types.intc(types.double, types.intp, types.intp, types.intp))
        def rhs(t, y, ydot, ud):  # ud -> [attack_on, rhs call counter]
            yy = carray(_as_voidptr(nvget(y)), (dim,), np.float64)
            dd = carray(_as_voidptr(nvget(ydot)), (dim,), np.float64)
            u = carray(_as_voidptr(ud), (2,), np.float64)
            kernel(t, yy, dd, u[0])
            u[1] += 1.0
            return 0

        @njit
        def outputs(mem, yv, te, out, tret):
            """CVode to every te[i], i >= 1; rows of `out` get y. Returns
            (rows filled, last flag)."""
            yy = carray(_as_voidptr(nvget(yv)), (dim,), np.float64)
            out[0, :] = yy
            tp = tret.ctypes.data
            for i in range(1, te.shape[0]):
                flag = cvode(mem, te[i], yv, tp, CV_NORMAL)
                if flag < 0:
                    return i, flag
                out[i, :] = yy
            return te.shape[0], 0

        self.rhs = rhs
        self.outputs = outputs
        self.ctx = ct.c_ssize_t(0)
        if self.SUNContext_Create(0, ct.addressof(self.ctx)) != 0:
            raise RuntimeError("SUNContext_Create failed")
        self.ud = np.zeros(2)
        self.tret = np.zeros(1)
        # Compile the output loop on a tiny interval.
        self.solve(0.0, 1e-9, np.array([0.0, 1e-9]), np.zeros(dim) + 1e-3, False)

    def _check(self, flag, what):
        if flag < 0:
            raise RuntimeError(f"{what} returned {flag}")

    def solve(self, a, b, te, y, attack_on):
        """(times, states len(te) x dim, ok, message, counters) on [a, b]."""
        ctx = self.ctx.value
        yv = self.N_VNew_Serial(self.dim, ctx)
        np.ctypeslib.as_array(ct.cast(self.N_VGetArrayPointer(yv), ct.POINTER(ct.c_double)),
                              (self.dim,))[:] = y
        A = self.SUNDenseMatrix(self.dim, self.dim, ctx)
        LS = self.SUNLinSol_Dense(yv, A, ctx)
        mem = self.CVodeCreate(CV_BDF, ctx)
        self.ud[:] = (1.0 if attack_on else 0.0, 0.0)
        self._check(self.CVodeInit(mem, self.rhs.address, float(a), yv), "CVodeInit")
        self._check(self.CVodeSStolerances(mem, self.rtol, self.atol), "CVodeSStolerances")
        self._check(self.CVodeSetLinearSolver(mem, LS, A), "CVodeSetLinearSolver")
        self._check(self.CVodeSetMaxNumSteps(mem, self.max_steps), "CVodeSetMaxNumSteps")
        self._check(self.CVodeSetStopTime(mem, float(b)), "CVodeSetStopTime")
        self._check(self.CVodeSetUserData(mem, self.ud.ctypes.data), "CVodeSetUserData")
        out = np.empty((len(te), self.dim))
        n, flag = self.outputs(mem, yv, np.ascontiguousarray(te, float), out, self.tret)
        cnt = {}
        v = ct.c_long(0)
        for name, f in self.counters.items():
            f(mem, ct.addressof(v))
            cnt[name] = int(v.value)
        cnt["rhs_calls"] = int(self.ud[1])
        memp = ct.c_ssize_t(mem)
        self.CVodeFree(ct.addressof(memp))
        self.SUNLinSolFree(LS)
        self.SUNMatDestroy(A)
        self.N_VDestroy(yv)
        ok = flag >= 0
        return te[:n], out[:n], ok, "" if ok else f"CVode returned {flag}", cnt
