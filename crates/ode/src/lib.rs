//! Initial-value problems `y' = f(t, y)`, `y(t₀) = y₀`: fixed-step RK4, adaptive
//! Dormand–Prince 5(4) with dense output, and for stiff problems linearly implicit Rosenbrock
//! (W-)methods and a variable-order BDF/NDF method, with dense and sparse LU and coloured finite-difference Jacobians.
//!
//! The problem is described by an [`OdeSystem`] (right-hand side, optional Jacobian, sparsity
//! pattern, autonomy flag and breakpoints); the solvers know nothing else about it. Two ways
//! to drive a solver:
//!
//! - **Stepping** ([`Stepper`], from [`Solver::init`]): `step()` advances one accepted step and
//!   says why it stopped ([`StepOk::Stepped`], [`StepOk::ReachedStop`] at a stop time set with
//!   [`Stepper::set_stop_time`]); [`Stepper::interpolate`] evaluates the dense output anywhere in
//!   the last step `[t_prev, t]`; [`Stepper::restart`] continues from a new state after a
//!   discontinuity (a breakpoint of the right-hand side) without reallocating anything.
//! - **Whole interval** ([`integrate`], [`Solver::run`]): integrates `[t₀, t_end]`, calls an
//!   observer on an exact record grid `t₀ + k·Δt_rec` (dense output, never forced steps),
//!   restarts at the system's [`OdeSystem::next_breakpoint`]s, and stops cleanly on a non-finite
//!   state, a failing right-hand side, step-size underflow, the step budget, or when the
//!   observer returns [`ControlFlow::Break`](std::ops::ControlFlow::Break). It is built on the
//!   stepping API.
//!
//! # Methods
//!
//! Notation: `h` step, `tₙ₊₁ = tₙ + h`, `kᵢ` stage derivatives, `J ≈ ∂f/∂y`.
//!
//! **RK4** ([`Method::Rk4`], `explicit.rs`), fixed step, order 4:
//! ```text
//! k₁ = f(tₙ, yₙ), k₂ = f(tₙ + h/2, yₙ + h/2·k₁), k₃ = f(tₙ + h/2, yₙ + h/2·k₂), k₄ = f(tₙ + h, yₙ + h·k₃)
//! yₙ₊₁ = yₙ + h/6·(k₁ + 2k₂ + 2k₃ + k₄)
//! ```
//! Dense output: the cubic Hermite interpolant of `(yₙ, f(yₙ), yₙ₊₁, f(yₙ₊₁))`, θ = (t − tₙ)/h:
//! `u(θ) = (1−θ)yₙ + θyₙ₊₁ + θ(θ−1)[(1−2θ)(yₙ₊₁−yₙ) + (θ−1)h·fₙ + θh·fₙ₊₁]`.
//!
//! **Dormand–Prince 5(4)** ([`Method::Dopri5`], `explicit.rs`): seven stages
//! `kᵢ = f(tₙ + cᵢh, yₙ + h Σⱼ aᵢⱼkⱼ)` with `k₇ = f(tₙ₊₁, yₙ₊₁)` reused as the next `k₁`
//! (FSAL); `yₙ₊₁ = yₙ + h Σ bᵢkᵢ` (order 5), error estimate `h Σ (bᵢ − b̂ᵢ)kᵢ` (order 4);
//! Shampine's 4th-order continuous extension for dense output.
//!
//! **Rosenbrock** ([`Method::Rosenbrock`], `rosenbrock.rs`), in Hairer's transformed form with
//! `Uᵢ = Σⱼ γᵢⱼ h kⱼ`:
//! ```text
//! (I/(hγ) − J)·Uᵢ = f(tₙ + αᵢh, yₙ + Σⱼ<ᵢ aᵢⱼUⱼ) + Σⱼ<ᵢ (cᵢⱼ/h)·Uⱼ + γᵢ·h·∂f/∂t
//! yₙ₊₁ = yₙ + Σ mᵢUᵢ,   error estimate Σ eᵢUᵢ
//! ```
//! One LU of `I/(hγ) − J` serves all stages. [`RosenbrockScheme::Ros34pw2`] (4 stages, order
//! 3(2), L-stable, stiffly accurate) is a *W-method*: it keeps order 3 for any `J`, so one
//! Jacobian serves many steps (by default up to 20 accepted steps, sooner after a rejection) and
//! only the LU is redone when `h` changes; dense output is the cubic Hermite interpolant above.
//! [`RosenbrockScheme::Rodas4`] (6 stages, order 4(3), L-stable, stiffly accurate) needs the
//! exact Jacobian for its order and re-evaluates it every step; it has its own 3rd-order dense
//! output `(1−θ)yₙ + θ(yₙ₊₁ + (1−θ)(d₂ + θd₃))`.
//!
//! **BDF** ([`Method::Bdf`], `bdf.rs`): variable order `k = 1..5`, variable step, in Shampine &
//! Reichelt's quasi-constant step size NDF form. The history is the array of backward
//! differences `D₀ = yₙ, Dⱼ = ∇ʲyₙ` on the grid `tₙ − jh` (rescaled exactly by `D ← (R·U)ᵀD`
//! when `h` changes). With `γⱼ = Σₘ₌₁ʲ 1/m`, `αₖ = (1 − κₖ)γₖ` and the NDF coefficients
//! `κ = (−0.1850, −1/9, −0.0823, −0.0415, 0)`:
//! ```text
//! y⁽⁰⁾ = Σⱼ₌₀ᵏ Dⱼ,   ψ = Σⱼ₌₁ᵏ γⱼDⱼ/αₖ,   c = h/αₖ,   solve  c·f(tₙ₊₁, yₙ₊₁) − ψ − (yₙ₊₁ − y⁽⁰⁾) = 0
//! Newton:  (I − c̄J)·Δ = c·f(y⁽ᵐ⁾) − ψ − (y⁽ᵐ⁾ − y⁽⁰⁾),   y⁽ᵐ⁺¹⁾ = y⁽ᵐ⁾ + 2Δ/(1 + c/c̄)
//! error estimate (κₖγₖ + 1/(k+1))·(yₙ₊₁ − y⁽⁰⁾),  accept when its norm is ≤ 1
//! ```
//! The Jacobian and the LU of `I − c̄J` are kept across steps: the LU is redone when `c/c̄`
//! leaves `[0.7, 1.3]`, every 20 steps or after a Newton failure, the Jacobian (at the
//! predictor) only when Newton fails with a stale one or after 50 steps. Newton stops when
//! `‖Δ‖·min(1, rate)·|eₖ| ≤ 0.03` (at most 4 iterations, one evaluation of `f` each; none at the
//! accepted state). After `k + 1` steps at constant `h` the order among `k − 1, k, k + 1` with
//! the largest admissible step is taken. Dense output is the interpolating polynomial of `D`.
//! [`Stepper::dy`] is the corrector's `f(tₙ₊₁, yₙ₊₁) = (ψ + yₙ₊₁ − y⁽⁰⁾)/c` (to the Newton
//! tolerance). [`Stats::newton_iterations`] and [`Stats::newton_failures`] count its work.
//!
//! **Step control** (`control.rs`): weighted RMS norm
//! `‖e‖ = sqrt(1/n · Σ (eᵢ / (atolᵢ + rtol·max(|yₙ,ᵢ|, |yₙ₊₁,ᵢ|)))²)`, a step is accepted when
//! `‖e‖ ≤ 1`; Gustafsson's PI controller `h ← h·clamp(0.9·‖e‖ₙ^(−0.7/q)·‖e‖ₙ₋₁^(0.4/q), 0.2,
//! fac_max)` with `q = min(p, p̂) + 1`; after a rejection `h ← h·clamp(0.9‖e‖^(−1/q), 0.2, 1)`;
//! Hairer's starting-step algorithm when no `h0` is given.
//!
//! **Jacobians** (`jacobian.rs`, `sparsity.rs`): from [`OdeSystem::jacobian`] when the system
//! provides one, otherwise forward differences `Jᵢⱼ ≈ (fᵢ(y + δⱼeⱼ) − fᵢ(y))/δⱼ`,
//! `δⱼ = sqrt(ε·max(10⁻⁵, |yⱼ|))`: `n` evaluations, or one per colour of a Curtis–Powell–Reid
//! column colouring when [`OdeSystem::sparsity`] gives a pattern.
//!
//! **Linear algebra** (`linear.rs`) behind [`LinearSolver`]: [`DenseLu`] (partial pivoting,
//! `n³/3` flops per factorisation, sparse triangular solves on the factors' non-zeros; for a
//! sparse J a static-pattern path eliminates only the filled pattern's entries with
//! threshold-tested diagonal pivots and falls back to partial pivoting),
//! [`SparseLu`] (faer, COLAMD ordering, symbolic factorisation reused; the Jacobian is then
//! stored on the pattern), [`IluGmres`] (`krylov.rs`: restarted GMRES(20) right-preconditioned
//! with ILU(0) on the pattern, no fill, relative residual 10⁻¹⁰; a solve that misses its
//! budget returns NaN and the step is retried smaller) and [`AutoLu`] (dense below
//! [`AutoLu::SPARSE_FROM`] unknowns, sparse LU below [`AutoLu::GMRES_FROM`], GMRES from there;
//! [`LinearChoice`] overrides). Iterative solves are counted in [`Stats::linear_iterations`].
//!
//! All work arrays live in the [`Solver`]; a step allocates nothing (except that
//! [`DenseLu`]'s symbolic pass, run on the first factorisation, runs again and may allocate
//! when a Jacobian has a non-zero outside the pattern seen so far).
//!
//! # Example: stepping to a stop time, with dense output
//! ```
//! use paboc_ode::{Method, OdeSystem, Options, RosenbrockScheme, Solver, StepOk};
//!
//! /// Linear stiff system y₁' = −y₁, y₂' = −10⁶ (y₂ − cos t).
//! struct Stiff;
//! impl OdeSystem for Stiff {
//!     type Error = std::convert::Infallible;
//!     fn dim(&self) -> usize { 2 }
//!     fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
//!         dy[0] = -y[0];
//!         dy[1] = -1e6 * (y[1] - t.cos());
//!         Ok(())
//!     }
//! }
//!
//! let opts = Options::builder().rtol(1e-6).atol(1e-9).build()?;
//! let solver = Solver::new(Method::Rosenbrock(RosenbrockScheme::Ros34pw2), 2, &opts)?;
//! let mut stepper = solver.init(Stiff, 0.0, &[1.0, 1.0]).expect("f(0, y0) is finite");
//! stepper.set_stop_time(2.0)?;
//! let mut mid = [0.0; 2];
//! loop {
//!     let reason = stepper.step().expect("no failure on this problem");
//!     if stepper.t_prev() <= 1.0 && 1.0 <= stepper.t() {
//!         stepper.interpolate(1.0, &mut mid)?;
//!     }
//!     if reason == StepOk::ReachedStop {
//!         break;
//!     }
//! }
//! assert_eq!(stepper.t(), 2.0);
//! assert!((stepper.y()[0] - (-2.0f64).exp()).abs() < 1e-5);
//! assert!((mid[0] - (-1.0f64).exp()).abs() < 1e-5);
//! assert!(stepper.stats().accepted < 200); // explicit methods need ~10⁶ steps here
//! # Ok::<(), paboc_ode::IntegrateError>(())
//! ```
//!
//! # Example: whole interval with a record grid
//! ```
//! use std::ops::ControlFlow;
//! use paboc_ode::{integrate, Method, OdeSystem, Options, Status};
//!
//! struct Decay;
//! impl OdeSystem for Decay {
//!     type Error = std::convert::Infallible;
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
//!         dy[0] = -y[0];
//!         Ok(())
//!     }
//! }
//! let opts = Options::builder().rtol(1e-8).atol(1e-10).record_interval(0.5).build()?;
//! let mut samples = Vec::new();
//! let out = integrate(&mut Decay, Method::Dopri5, 0.0, 2.0, &[1.0], &opts, |t, y| {
//!     samples.push((t, y[0]));
//!     ControlFlow::Continue(())
//! })?;
//! assert_eq!(out.status, Status::Completed);
//! assert_eq!(samples.len(), 5); // t = 0, 0.5, 1, 1.5, 2
//! assert!(samples.iter().all(|&(t, y)| (y - (-t).exp()).abs() < 1e-7));
//! # Ok::<(), paboc_ode::IntegrateError>(())
//! ```
//!
//! # References
//! - RK4: E. Hairer, S. P. Nørsett, G. Wanner, *Solving Ordinary Differential Equations I*,
//!   2nd ed., Springer 1993, §II.1; Hermite dense output §II.6.
//! - Dormand–Prince 5(4): J. R. Dormand, P. J. Prince, "A family of embedded Runge–Kutta
//!   formulae", J. Comput. Appl. Math. 6 (1980) 19–26; PI step control: Hairer, Nørsett & Wanner
//!   I, §IV.2 (Gustafsson's PI controller); starting step: ibid. §II.4.
//! - Dense output of DP5(4): L. F. Shampine, "Some practical Runge–Kutta formulas", Math. Comp.
//!   46 (1986) 135–150 (in the form of Hairer's DOPRI5 code).
//! - Rosenbrock methods, RODAS4 and its dense output: E. Hairer, G. Wanner, *Solving Ordinary
//!   Differential Equations II*, 2nd ed., Springer 1996, §IV.7 (code `rodas.f`).
//! - ROS34PW2: J. Rang, L. Angermann, "New Rosenbrock W-methods of order 3 for partial
//!   differential algebraic equations of index 1", BIT 45 (2005) 761–787.
//! - BDF/NDF: L. F. Shampine, M. W. Reichelt, "The MATLAB ODE Suite", SIAM J. Sci. Comput. 18
//!   (1997) 1–22 (the algorithm as in SciPy's `scipy/integrate/_ivp/bdf.py`); Newton test and
//!   Jacobian/LU reuse after A. C. Hindmarsh et al., "SUNDIALS: Suite of nonlinear and
//!   differential/algebraic equation solvers", ACM TOMS 31 (2005) 363–396 (CVODE).
//! - Sparse finite-difference Jacobians: A. R. Curtis, M. J. D. Powell, J. K. Reid, "On the
//!   estimation of sparse Jacobian matrices", J. Inst. Math. Appl. 13 (1974) 117–119.
//! - Sparse LU ordering: T. A. Davis, J. R. Gilbert, S. I. Larimore, E. G. Ng, "A column
//!   approximate minimum degree ordering algorithm", ACM TOMS 30 (2004) 353–376.
//! - Stepping interface modelled on diffsol (`OdeSolverMethod::step`, `set_stop_time`,
//!   `interpolate`), <https://github.com/martinjrobins/diffsol>.

mod bdf;
mod control;
mod driver;
mod explicit;
mod jacobian;
mod krylov;
mod linear;
mod options;
mod rosenbrock;
mod solver;
mod sparsity;
mod stepper;

pub use self::driver::{Outcome, Status, integrate};
pub use self::jacobian::{FdError, Jacobian, finite_difference_jacobian};
pub use self::krylov::IluGmres;
pub use self::linear::{AutoLu, DenseLu, LinearChoice, LinearSolver, SingularMatrix, SparseLu};
pub use self::options::{Method, Options, OptionsBuilder, RosenbrockScheme, Tolerance};
pub use self::solver::{Solver, Stats};
pub use self::sparsity::{ColumnColouring, SparsityPattern};
pub use self::stepper::{RestartStep, StepError, StepOk, Stepper};

/// A system `y' = f(t, y)` of fixed dimension, with optional Jacobian information.
///
/// `rhs` takes `&mut self` so that a system may keep scratch buffers; it must not allocate if
/// the run is to be allocation-free. The methods with defaults describe optional capabilities.
pub trait OdeSystem {
    /// Error a right-hand-side (or Jacobian) evaluation may report; it ends the run with
    /// [`Status::RhsFailed`] / [`StepError::RhsFailed`].
    type Error;

    /// State dimension `n`.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dy` (`y.len() == dy.len() == n`).
    ///
    /// # Errors
    /// Any condition under which `f` cannot be evaluated; the integration stops.
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error>;

    /// Analytic Jacobian `∂f/∂y` at `(t, y)`, written into `jac` (zeroed before the call).
    ///
    /// Return `None` (the default) when no analytic Jacobian is available: the solver then uses
    /// finite differences until the next [`Stepper::restart`] and does not call this again.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut Jacobian,
    ) -> Option<Result<(), Self::Error>> {
        let _ = (t, y, jac);
        None
    }

    /// Structural non-zeros of `∂f/∂y`, used to colour finite-difference Jacobians and to store
    /// the Jacobian sparse. `None` (the default) means dense. Read at [`Solver::init`] and at
    /// every [`Stepper::restart`].
    fn sparsity(&self) -> Option<&SparsityPattern> {
        None
    }

    /// Whether `f` does not depend on `t` explicitly. When `false` (the default) the Rosenbrock
    /// methods estimate `∂f/∂t` by one extra evaluation per Jacobian.
    fn is_autonomous(&self) -> bool {
        false
    }

    /// The first time strictly after `t` at which `f` is discontinuous (a switching time), or
    /// `None` (the default). The whole-interval drivers ([`integrate`], [`Solver::run`]) stop
    /// exactly there and restart with a fresh step-size estimate; a [`Stepper`] user does the
    /// same with [`Stepper::set_stop_time`] and [`Stepper::restart`].
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }

    /// Called by the solver when a segment starts at `(t, y)`: at [`Solver::init`] and at every
    /// [`Stepper::restart`], before `f(t, y)` is evaluated. The default does nothing.
    fn begin_segment(&mut self, t: f64, y: &[f64]) {
        let _ = (t, y);
    }
}

/// Forwards every method of [`OdeSystem`] through a pointer type (`&mut T`, `Box<T>`).
macro_rules! forward_ode_system {
    ($($ptr:ty),+ $(,)?) => {$(
        impl<T: OdeSystem + ?Sized> OdeSystem for $ptr {
            type Error = T::Error;
            fn dim(&self) -> usize {
                (**self).dim()
            }
            fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
                (**self).rhs(t, y, dy)
            }
            fn jacobian(
                &mut self,
                t: f64,
                y: &[f64],
                jac: &mut Jacobian,
            ) -> Option<Result<(), Self::Error>> {
                (**self).jacobian(t, y, jac)
            }
            fn sparsity(&self) -> Option<&SparsityPattern> {
                (**self).sparsity()
            }
            fn is_autonomous(&self) -> bool {
                (**self).is_autonomous()
            }
            fn next_breakpoint(&self, t: f64) -> Option<f64> {
                (**self).next_breakpoint(t)
            }
            fn begin_segment(&mut self, t: f64, y: &[f64]) {
                (**self).begin_segment(t, y)
            }
        }
    )+};
}

forward_ode_system!(&mut T, Box<T>);

/// Errors in the set-up of an integration (reported before any step is taken) or in a call of
/// the stepping API.
#[non_exhaustive]
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// An option or method parameter is out of its domain.
    #[error("invalid integrator option `{name}` = {value}: {reason}")]
    InvalidOption {
        /// Option name.
        name: &'static str,
        /// Offending value (formatted).
        value: String,
        /// The assumption that failed.
        reason: &'static str,
    },
    /// A vector or pattern has the wrong length.
    #[error("dimension mismatch: {what} has length {found}, the system has dimension {expected}")]
    DimensionMismatch {
        /// What was measured.
        what: &'static str,
        /// System dimension.
        expected: usize,
        /// Found length.
        found: usize,
    },
    /// The time interval is not finite or runs backwards.
    #[error("invalid time interval [{t0}, {t_end}]: need finite t0 <= t_end")]
    InvalidInterval {
        /// Start time.
        t0: f64,
        /// End time.
        t_end: f64,
    },
    /// The initial state has a non-finite component.
    #[error("initial state component {index} is not finite ({value})")]
    NonFiniteInitialState {
        /// 0-based component index.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A sparsity pattern is malformed.
    #[error("invalid sparsity pattern: {reason}")]
    InvalidSparsity {
        /// What is wrong.
        reason: String,
    },
    /// A stop time before the current time (or not finite).
    #[error("stop time {stop} is not finite or lies before the current time {t}")]
    InvalidStopTime {
        /// Requested stop time.
        stop: f64,
        /// Current time of the stepper.
        t: f64,
    },
    /// Dense output requested outside the last step.
    #[error("cannot interpolate at t = {t}: the last step covers [{t_prev}, {t_cur}]")]
    InterpolationOutOfRange {
        /// Requested time.
        t: f64,
        /// Start of the last step.
        t_prev: f64,
        /// End of the last step (the current time).
        t_cur: f64,
    },
}
