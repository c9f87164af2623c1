//! The reusable [`Solver`]: method, options, work arrays and the stepping state shared by the
//! stepping API ([`crate::Stepper`]) and the whole-interval driver ([`Solver::run`]).

use crate::bdf::Bdf;
use crate::jacobian::Jacobian;
use crate::linear::{DenseLu, LinearSolver};
use crate::options::{Method, Options, RosenbrockScheme, Tolerance};
use crate::rosenbrock::{MAX_STAGES, RosDense, RosTableau};
use crate::sparsity::{ColumnColouring, SparsityPattern};
use crate::stepper::{RestartStep, StepError, StepOk};
use crate::{IntegrateError, OdeSystem};

/// Work counters (cumulative since [`Solver::init`] / the start of [`Solver::run`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct Stats {
    /// Attempted steps (`accepted + rejected`).
    pub steps: u64,
    /// Accepted steps.
    pub accepted: u64,
    /// Rejected steps (error test failed, non-finite trial values, or singular matrix).
    pub rejected: u64,
    /// Right-hand-side evaluations, all included (stages, initial step, finite differences).
    pub rhs_evals: u64,
    /// Of `rhs_evals`, those spent on finite-difference Jacobians and `∂f/∂t`.
    pub jacobian_rhs_evals: u64,
    /// Jacobian evaluations (analytic or finite-difference).
    pub jacobian_evals: u64,
    /// LU factorisations of `I/(hγ) − J`.
    pub lu_factorizations: u64,
    /// Linear solves with a factorisation.
    pub linear_solves: u64,
    /// Iterations of an iterative linear solver ([`crate::IluGmres`]; 0 for the direct LUs).
    pub linear_iterations: u64,
    /// Iterative solves that missed their tolerance (each rejected the step it was in).
    pub linear_failures: u64,
    /// Newton iterations (BDF; each solves once with the LU).
    pub newton_iterations: u64,
    /// Newton convergence failures (BDF; each is retried with a fresh Jacobian or a smaller
    /// step).
    pub newton_failures: u64,
}

impl std::ops::AddAssign for Stats {
    /// Sums the counters (drivers add up their integration segments).
    fn add_assign(&mut self, s: Stats) {
        self.steps += s.steps;
        self.accepted += s.accepted;
        self.rejected += s.rejected;
        self.rhs_evals += s.rhs_evals;
        self.jacobian_rhs_evals += s.jacobian_rhs_evals;
        self.jacobian_evals += s.jacobian_evals;
        self.lu_factorizations += s.lu_factorizations;
        self.linear_solves += s.linear_solves;
        self.linear_iterations += s.linear_iterations;
        self.linear_failures += s.linear_failures;
        self.newton_iterations += s.newton_iterations;
        self.newton_failures += s.newton_failures;
    }
}

/// Why one step attempt failed.
pub(crate) enum StepFail<E> {
    Rhs(E),
    NonFinite,
    Singular,
}

/// Which dense output the last step supports.
#[derive(Clone, Copy, Debug)]
pub(crate) enum DenseKind {
    Hermite,
    Dopri,
    Rodas,
    Bdf,
}

/// Time-stepping state between calls of `step`.
#[derive(Clone, Debug)]
pub(crate) struct StepState {
    /// `f(t, y)` has been evaluated at the current state.
    pub initialised: bool,
    pub t: f64,
    pub t_prev: f64,
    /// Step size of the last accepted step (`0` before the first one).
    pub h_last: f64,
    /// `y_new`, `f_new`, `stages` hold the data of the step `[t_prev, t]` (dense output valid).
    pub has_step: bool,
    /// The method's dense coefficients for the last step are in `dense`.
    pub dense_ready: bool,
    /// Proposed size of the next attempt; `None`: estimate it at the next step.
    pub h_next: Option<f64>,
    /// PI controller memory: the last accepted error norm (≥ 1e-4).
    pub err_old: f64,
    pub last_rejected: bool,
    pub fail_streak: u32,
    pub stop: Option<f64>,
    /// Start of the current segment and steps taken in it (fixed-step RK4 grid).
    pub seg_t0: f64,
    pub seg_steps: u64,
    pub max_steps: u64,
}

impl StepState {
    fn new(max_steps: u64) -> Self {
        Self {
            initialised: false,
            t: 0.0,
            t_prev: 0.0,
            h_last: 0.0,
            has_step: false,
            dense_ready: false,
            h_next: None,
            err_old: 1e-4,
            last_rejected: false,
            fail_streak: 0,
            stop: None,
            seg_t0: 0.0,
            seg_steps: 0,
            max_steps,
        }
    }
}

/// Reusable integrator: method, options and all work arrays for one dimension.
///
/// Drive it with [`Solver::init`] (stepping API, [`crate::Stepper`]) or [`Solver::run`] (whole
/// interval with an observer).
#[derive(Debug)]
pub struct Solver<L: LinearSolver = DenseLu> {
    pub(crate) method: Method,
    pub(crate) opts: Options,
    pub(crate) n: usize,
    pub(crate) lin: L,
    pub(crate) ros: Option<RosTableau>,
    /// BDF history and work arrays (`Method::Bdf` only).
    pub(crate) bdf: Option<Bdf>,
    pub(crate) atol: Vec<f64>,
    /// Current state and `f(t, y)`.
    pub(crate) y: Vec<f64>,
    pub(crate) f: Vec<f64>,
    /// Trial state and derivative during an attempt; after an accepted step, the *previous*
    /// state and derivative (the buffers are swapped).
    pub(crate) y_new: Vec<f64>,
    pub(crate) f_new: Vec<f64>,
    pub(crate) tmp: Vec<f64>,
    pub(crate) err: Vec<f64>,
    pub(crate) out: Vec<f64>,
    pub(crate) stages: Vec<f64>,
    pub(crate) dense: Vec<f64>,
    pub(crate) jac: Jacobian,
    pub(crate) ft: Vec<f64>,
    pub(crate) ypert: Vec<f64>,
    pub(crate) fpert: Vec<f64>,
    // Per-segment Rosenbrock state.
    pub(crate) pattern: Option<(SparsityPattern, ColumnColouring)>,
    pub(crate) analytic: Option<bool>,
    pub(crate) autonomous: bool,
    pub(crate) need_jac: bool,
    pub(crate) jac_fresh: bool,
    pub(crate) jac_age: u32,
    pub(crate) lu_shift: f64,
    pub(crate) stats: Stats,
    pub(crate) st: StepState,
}

impl Solver<DenseLu> {
    /// A solver for systems of dimension `dim` using dense LU.
    ///
    /// # Errors
    /// Invalid method parameters, or a vector `atol` whose length is not `dim`.
    pub fn new(method: Method, dim: usize, options: &Options) -> Result<Self, IntegrateError> {
        Self::with_linear_solver(method, dim, options, DenseLu::new())
    }
}

impl<L: LinearSolver> Solver<L> {
    /// A solver with a caller-supplied linear solver (e.g. a sparse LU).
    ///
    /// # Errors
    /// Invalid method parameters, or a vector `atol` whose length is not `dim`.
    pub fn with_linear_solver(
        method: Method,
        dim: usize,
        options: &Options,
        linear: L,
    ) -> Result<Self, IntegrateError> {
        let opts = options.clone().rebuild()?;
        if let Method::Rk4 { step } = method
            && !(step.is_finite() && step > 0.0)
        {
            return Err(IntegrateError::InvalidOption {
                name: "rk4.step",
                value: format!("{step}"),
                reason: "must be finite and > 0",
            });
        }
        let atol = match opts.atol() {
            Tolerance::Scalar(a) => vec![*a; dim],
            Tolerance::Vector(v) => {
                if v.len() != dim {
                    return Err(IntegrateError::DimensionMismatch {
                        what: "atol",
                        expected: dim,
                        found: v.len(),
                    });
                }
                v.clone()
            }
        };
        let ros = match method {
            Method::Rosenbrock(RosenbrockScheme::Ros34pw2) => Some(RosTableau::ros34pw2()),
            Method::Rosenbrock(RosenbrockScheme::Rodas4) => Some(RosTableau::rodas4()),
            _ => None,
        };
        let n_stages = match method {
            Method::Rk4 { .. } => 4,
            Method::Dopri5 => 6,
            Method::Rosenbrock(_) => MAX_STAGES,
            Method::Bdf => 0,
        };
        let bdf = matches!(method, Method::Bdf).then(|| Bdf::new(dim));
        // Methods with a Jacobian and an iteration matrix.
        let is_ros = ros.is_some() || bdf.is_some();
        let sparse_jac = linear.prefers_sparse();
        let v = |len: usize| vec![0.0; len];
        let max_steps = opts.max_steps();
        Ok(Self {
            method,
            opts,
            n: dim,
            lin: linear,
            ros,
            bdf,
            atol,
            y: v(dim),
            y_new: v(dim),
            f: v(dim),
            f_new: v(dim),
            tmp: v(dim),
            err: v(dim),
            out: v(dim),
            stages: v(n_stages * dim),
            dense: v(2 * dim),
            jac: Jacobian::zeros(if is_ros && !sparse_jac { dim } else { 0 }),
            ft: v(if is_ros { dim } else { 0 }),
            ypert: v(if is_ros { dim } else { 0 }),
            fpert: v(if is_ros { dim } else { 0 }),
            pattern: None,
            analytic: None,
            autonomous: false,
            need_jac: true,
            jac_fresh: false,
            jac_age: 0,
            lu_shift: f64::NAN,
            stats: Stats::default(),
            st: StepState::new(max_steps),
        })
    }

    /// The method.
    pub fn method(&self) -> Method {
        self.method
    }

    /// The options the solver was built with.
    pub fn options(&self) -> &Options {
        &self.opts
    }

    /// State dimension.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Checks the set-up, resets the counters and the stop time, and starts the first segment
    /// at `(t0, y0)` with a fresh step-size estimate.
    pub(crate) fn init_core<S>(
        &mut self,
        system: &mut S,
        t0: f64,
        y0: &[f64],
    ) -> Result<(), StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        if system.dim() != n {
            return Err(StepError::Setup(IntegrateError::DimensionMismatch {
                what: "system",
                expected: n,
                found: system.dim(),
            }));
        }
        if !t0.is_finite() {
            return Err(StepError::Setup(IntegrateError::InvalidInterval {
                t0,
                t_end: t0,
            }));
        }
        self.check_state(y0).map_err(StepError::Setup)?;
        self.stats = Stats::default();
        self.st = StepState::new(self.opts.max_steps());
        self.begin_segment(system, t0, Some(y0), RestartStep::Estimate)
    }

    /// `y` has length `n` and finite entries.
    pub(crate) fn check_state(&self, y: &[f64]) -> Result<(), IntegrateError> {
        if y.len() != self.n {
            return Err(IntegrateError::DimensionMismatch {
                what: "y0",
                expected: self.n,
                found: y.len(),
            });
        }
        if let Some((index, &value)) = y.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IntegrateError::NonFiniteInitialState { index, value });
        }
        Ok(())
    }

    /// Starts a segment at `(t, y)` (`y = None`: the current state): re-reads the system's pattern and autonomy, forgets the
    /// Jacobian and its LU, applies the step policy and evaluates `f(t, y)`. This is exactly
    /// the state of a freshly built solver at the start of [`Solver::run`].
    pub(crate) fn begin_segment<S>(
        &mut self,
        system: &mut S,
        t: f64,
        y: Option<&[f64]>,
        policy: RestartStep,
    ) -> Result<(), StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        let n = self.n;
        self.st.initialised = false;
        if let Some(b) = &mut self.bdf {
            b.reset();
        }
        if self.ros.is_some() || self.bdf.is_some() {
            match system.sparsity() {
                Some(p) => {
                    if p.dim() != n {
                        return Err(StepError::Setup(IntegrateError::DimensionMismatch {
                            what: "sparsity pattern",
                            expected: n,
                            found: p.dim(),
                        }));
                    }
                    if !matches!(&self.pattern, Some((q, _)) if q == p) {
                        let colouring = p.column_colouring();
                        self.pattern = Some((p.clone(), colouring));
                    }
                }
                None => self.pattern = None,
            }
            // Jacobian storage: sparse on the pattern when the linear solver asks for it (nnz
            // values instead of n²), dense otherwise.
            match &self.pattern {
                Some((p, _)) if self.lin.prefers_sparse() => {
                    if !self.jac.is_sparse() || !self.jac.has_pattern(p) {
                        self.jac = Jacobian::sparse(p);
                    }
                }
                _ => {
                    if self.jac.is_sparse() || self.jac.dim() != n {
                        self.jac = Jacobian::zeros(n);
                    }
                }
            }
        }
        self.analytic = None;
        self.autonomous = system.is_autonomous();
        self.need_jac = true;
        self.jac_fresh = false;
        self.jac_age = 0;
        self.lu_shift = f64::NAN;

        let st = &mut self.st;
        st.t = t;
        st.t_prev = t;
        st.has_step = false;
        st.dense_ready = false;
        st.seg_t0 = t;
        st.seg_steps = 0;
        st.fail_streak = 0;
        match policy {
            RestartStep::Keep => {}
            RestartStep::Estimate => {
                st.h_next = self.opts.h0();
                st.err_old = 1e-4;
                st.last_rejected = false;
            }
            RestartStep::Given(h) => {
                if !(h.is_finite() && h > 0.0) {
                    return Err(StepError::Setup(IntegrateError::InvalidOption {
                        name: "restart step",
                        value: format!("{h}"),
                        reason: "must be finite and > 0",
                    }));
                }
                st.h_next = Some(h);
                st.err_old = 1e-4;
                st.last_rejected = false;
            }
        }
        if let Some(stop) = st.stop
            && stop < t
        {
            st.stop = None;
        }
        if let Some(y) = y {
            self.y.copy_from_slice(y);
        }
        system.begin_segment(t, &self.y);
        eval(system, &mut self.stats, t, &self.y, &mut self.f).map_err(StepError::RhsFailed)?;
        if !all_finite(&self.f) {
            return Err(StepError::NonFinite);
        }
        self.st.initialised = true;
        Ok(())
    }

    /// Advances one accepted step (or reports the stop time reached / a failure).
    pub(crate) fn step_core<S>(&mut self, system: &mut S) -> Result<StepOk, StepError<S::Error>>
    where
        S: OdeSystem + ?Sized,
    {
        if !self.st.initialised {
            return Err(StepError::Uninitialised);
        }
        if let Some(stop) = self.st.stop
            && self.st.t >= stop
        {
            self.st.stop = None;
            return Ok(StepOk::ReachedStop);
        }
        match self.method {
            Method::Rk4 { step } => self.step_rk4(system, step),
            Method::Bdf => self.step_bdf(system),
            _ => self.step_adaptive(system),
        }
    }

    /// Records an accepted step `[t, t_new]` of size `h` whose result is in `y_new`/`f_new`.
    pub(crate) fn accept(&mut self, t: f64, h: f64, t_new: f64) {
        std::mem::swap(&mut self.y, &mut self.y_new);
        std::mem::swap(&mut self.f, &mut self.f_new);
        let st = &mut self.st;
        st.t_prev = t;
        st.t = t_new;
        st.h_last = h;
        st.has_step = true;
        st.dense_ready = false;
        st.fail_streak = 0;
    }

    pub(crate) fn dense_kind(&self) -> DenseKind {
        match &self.ros {
            None if matches!(self.method, Method::Bdf) => DenseKind::Bdf,
            None if matches!(self.method, Method::Dopri5) => DenseKind::Dopri,
            None => DenseKind::Hermite,
            Some(tab) => match tab.dense {
                RosDense::Hermite => DenseKind::Hermite,
                RosDense::Rodas { .. } => DenseKind::Rodas,
            },
        }
    }

    /// Dense output at `tq` into `out`; see [`crate::Stepper::interpolate`].
    pub(crate) fn interpolate_core(
        &mut self,
        tq: f64,
        out: &mut [f64],
    ) -> Result<(), IntegrateError> {
        let n = self.n;
        if out.len() != n {
            return Err(IntegrateError::DimensionMismatch {
                what: "interpolation output",
                expected: n,
                found: out.len(),
            });
        }
        let (t, t_prev, h) = (self.st.t, self.st.t_prev, self.st.h_last);
        let snap = 1e-9 * h;
        let out_of_range = IntegrateError::InterpolationOutOfRange {
            t: tq,
            t_prev: if self.st.has_step { t_prev } else { t },
            t_cur: t,
        };
        if !self.st.has_step {
            if (tq - t).abs() <= snap {
                out.copy_from_slice(&self.y);
                return Ok(());
            }
            return Err(out_of_range);
        }
        if tq.is_nan() || tq > t + snap || tq < t_prev - snap {
            return Err(out_of_range);
        }
        if t - tq <= snap {
            out.copy_from_slice(&self.y);
            return Ok(());
        }
        let kind = self.dense_kind();
        if let (DenseKind::Bdf, Some(b)) = (kind, &self.bdf) {
            b.interpolate(t, tq.clamp(t_prev, t), out);
            return Ok(());
        }
        if !self.st.dense_ready {
            self.prepare_dense(kind, h);
            self.st.dense_ready = true;
        }
        let theta = ((tq - t_prev) / h).clamp(0.0, 1.0);
        self.dense_eval(kind, theta, h, out);
        Ok(())
    }

    /// Dense-output coefficients of the last step that depend on the stages.
    fn prepare_dense(&mut self, kind: DenseKind, h: f64) {
        match kind {
            DenseKind::Hermite | DenseKind::Bdf => {}
            DenseKind::Dopri => self.prepare_dense_dopri(h),
            DenseKind::Rodas => self.prepare_dense_rodas(),
        }
    }

    /// The dense-output value at `θ ∈ [0, 1]` of the last step.
    fn dense_eval(&self, kind: DenseKind, theta: f64, h: f64, out: &mut [f64]) {
        let n = self.n;
        let th1 = 1.0 - theta;
        // After an accepted step the previous state sits in `y_new`/`f_new`.
        let (y0, y1) = (&self.y_new, &self.y);
        match kind {
            // Served from the BDF history in `interpolate_core`.
            DenseKind::Bdf => out.copy_from_slice(y1),
            DenseKind::Hermite => {
                let (f0, f1) = (&self.f_new, &self.f);
                for i in 0..n {
                    let dy = y1[i] - y0[i];
                    out[i] = th1 * y0[i]
                        + theta * y1[i]
                        + theta
                            * (theta - 1.0)
                            * ((1.0 - 2.0 * theta) * dy
                                + (theta - 1.0) * h * f0[i]
                                + theta * h * f1[i]);
                }
            }
            DenseKind::Dopri => {
                let (k1, k7) = (&self.f_new, &self.f);
                for i in 0..n {
                    let r2 = y1[i] - y0[i];
                    let r3 = h * k1[i] - r2;
                    let r4 = r2 - h * k7[i] - r3;
                    let r5 = self.dense[i];
                    out[i] = y0[i] + theta * (r2 + th1 * (r3 + theta * (r4 + th1 * r5)));
                }
            }
            DenseKind::Rodas => {
                let (c2, c3) = self.dense.split_at(n);
                for i in 0..n {
                    out[i] = th1 * y0[i] + theta * (y1[i] + th1 * (c2[i] + theta * c3[i]));
                }
            }
        }
    }
}

#[inline]
pub(crate) fn all_finite(v: &[f64]) -> bool {
    // An OR over the exponent test instead of a short-circuiting `all`: the loop has no
    // early exit, so it vectorises (the hot path checks every RHS and corrector vector).
    const EXP: u64 = 0x7ff0_0000_0000_0000;
    !v.iter()
        .fold(false, |bad, x| bad | (x.to_bits() & EXP == EXP))
}

/// Counts and performs one right-hand-side evaluation.
#[inline]
pub(crate) fn eval<S: OdeSystem + ?Sized>(
    system: &mut S,
    stats: &mut Stats,
    t: f64,
    y: &[f64],
    dy: &mut [f64],
) -> Result<(), S::Error> {
    stats.rhs_evals += 1;
    system.rhs(t, y, dy)
}

/// Runs one linear solve (`solve`, with the last factorisation of `lin`) and counts it,
/// with an iterative solver's iterations and missed tolerances, in `stats`.
#[inline]
pub(crate) fn solve_counted<L: LinearSolver + ?Sized>(
    lin: &L,
    stats: &mut Stats,
    solve: impl FnOnce(&L),
) {
    let (it0, fail0) = (lin.iterations(), lin.failed_solves());
    solve(lin);
    stats.linear_solves += 1;
    stats.linear_iterations += lin.iterations() - it0;
    stats.linear_failures += lin.failed_solves() - fail0;
}

/// `out = base + scale · Σⱼ coef[j] · stages[j·n .. (j+1)·n]`.
#[inline]
pub(crate) fn combine(
    out: &mut [f64],
    base: &[f64],
    scale: f64,
    coef: &[f64],
    stages: &[f64],
    n: usize,
) {
    out.copy_from_slice(base);
    accumulate(out, scale, coef, stages, n);
}

/// `out += scale·Σⱼ coef[j]·stage_j` (stage j = `stages[j·n..(j+1)·n]`),
/// skipping zero coefficients.
pub(crate) fn accumulate(out: &mut [f64], scale: f64, coef: &[f64], stages: &[f64], n: usize) {
    for (j, &c) in coef.iter().enumerate() {
        if c != 0.0 {
            let c = scale * c;
            for (o, k) in out.iter_mut().zip(&stages[j * n..(j + 1) * n]) {
                *o += c * k;
            }
        }
    }
}
