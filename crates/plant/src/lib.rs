//! Plants of the paper: heterogeneous LTI followers, leader exosystems and the
//! false-data-injection attack signals they are subjected to (buck converters
//! and the DC microgrid are in the module [`microgrid`]).
//!
//! # Governing equations
//! - Leader r (command generator, the paper's eq. 1), [`Exosystem`]:
//!   ẋ_r = S x_r, y_r = R x_r. Its exact solution x_r(t) = exp(S t) x_r(0) is
//!   [`Exosystem::state_at`].
//! - Follower i (eq. 2), [`LtiFollower`]: ẋᵢ = Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ),
//!   yᵢ = Cᵢxᵢ, with the actuator (cyber-physical-layer) attack γᵃᵢ.
//! - Exponentially unbounded false-data injection (Definition 5), [`EuFdi`]:
//!   γⱼ(t) = kⱼ·exp(κⱼ t) for t ≥ t_onset and 0 before (component-wise; the
//!   case study switches every attack on at t = 8 s, using the absolute time
//!   in the exponent, so the signal jumps at onset).
//! - Other attack classes users test against: [`ConstantBias`], [`Ramp`],
//!   [`Polynomial`], [`Sinusoid`], [`BoundedDerivative`], [`RandomWalk`],
//!   [`SuperExponential`] (exp(c t²), outside Definition 5), [`SignSwitch`] and
//!   [`AttackSum`]; all in the enum [`AttackSignal`].
//!
//! Both plants implement the [`Dynamics`] trait (dimensions, right-hand side
//! into a caller's buffer, output, optional Jacobian) and every attack the
//! [`Attack`] trait (dimension, evaluation into a buffer, bound and breakpoint
//! hints). Right-hand sides and attack evaluations never allocate: they write
//! only into the caller's slices, with loops over matrices stored at
//! construction; `tests/no_alloc.rs` checks this with a counting global
//! allocator.
//!
//! References: Wang, Rajabinezhad, Zhang and Zuo, *Cyber-physical Defense for
//! Heterogeneous Multi-agent Systems Against Exponentially Unbounded Attacks on
//! Signed Digraphs* (eqs. 1–2, Definition 5); matrix exponential: Al-Mohy and
//! Higham, SIAM J. Matrix Anal. Appl. 31 (2009), as implemented by nalgebra;
//! random walk generator: Steele, Lea and Flood, *Fast splittable
//! pseudorandom number generators* (SplitMix64), OOPSLA 2014, and the
//! Box–Muller transform.
//!
//! # Example
//! Follower 1 of the case study under its actuator attack of the paper
//! (γᵃ₁ = [2.3e^{0.12t}, −1.7e^{0.27t}] from t = 8 s), explicit Euler steps
//! with u = 0:
//! ```
//! use nalgebra::DMatrix;
//! use paboc_plant::{Attack, Dynamics, EuFdi, LtiFollower, Window};
//!
//! let f1 = LtiFollower::new(
//!     DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]),
//!     DMatrix::identity(2, 2),
//!     DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]),
//! )?;
//! let attack = EuFdi::new(vec![2.3, -1.7], vec![0.12, 0.27], Window::from_onset(8.0)?)?;
//!
//! let (mut x, mut dx, mut gamma, mut y) = ([1.0f64, -1.0], [0.0; 2], [0.0; 2], [0.0; 2]);
//! let u = [0.0; 2];
//! let h = 1e-3;
//! for k in 0..8_100 {
//!     let t = k as f64 * h;
//!     if k == 8_000 {
//!         // t = 8 s: the stable follower has decayed before the onset.
//!         assert!(x.iter().all(|xi| xi.abs() < 1e-3));
//!     }
//!     attack.eval(t, &mut gamma);
//!     f1.derivative_attacked(&x, &u, &gamma, &mut dx);
//!     x.iter_mut().zip(&dx).for_each(|(xi, di)| *xi += h * di);
//! }
//! // 0.1 s after the onset the attack has pushed x₂ towards −1.7e^{2.16}/3.
//! assert!(x[1] < -1.0);
//! f1.output(&x, &mut y);
//! assert!(y.iter().all(|v| v.is_finite()));
//! # Ok::<(), paboc_plant::PlantError>(())
//! ```

mod attack;
mod dynamics;
pub mod microgrid;

pub use attack::{
    Attack, AttackSignal, AttackSum, BoundedDerivative, ConstantBias, EuFdi,
    MAX_RANDOM_WALK_VALUES, Polynomial, Ramp, RandomWalk, SignSwitch, Sinusoid, SuperExponential,
    TimeOrigin, Window,
};
pub use dynamics::{Dims, Dynamics, Exosystem, LtiFollower, MAX_EXP_NORM};
pub use microgrid::{BuckConverter, DcNetwork, Microgrid, MicrogridSpec, PrimaryControl};

/// Errors of plant and attack construction and analysis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlantError {
    /// A matrix has the wrong (or an empty) shape.
    #[error("matrix {matrix} has shape {rows} × {cols}, expected {expected}")]
    Shape {
        /// The matrix, by the paper's name (A, B, C, S, R).
        matrix: &'static str,
        /// Rows given.
        rows: usize,
        /// Columns given.
        cols: usize,
        /// The expected shape, in words.
        expected: String,
    },
    /// A matrix has a NaN or infinite entry.
    #[error("matrix {matrix} has non-finite entry {value} at ({row}, {col}) (0-based)")]
    NonFiniteMatrix {
        /// The matrix.
        matrix: &'static str,
        /// Row (0-based).
        row: usize,
        /// Column (0-based).
        col: usize,
        /// The rejected value.
        value: f64,
    },
    /// A vector (initial state or attack parameter) has a NaN or infinite entry.
    #[error("{what} has non-finite entry {value} at index {index} (0-based)")]
    NonFiniteVector {
        /// The vector.
        what: &'static str,
        /// Index (0-based).
        index: usize,
        /// The rejected value.
        value: f64,
    },
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        /// The vector or part.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A non-finite time.
    #[error("time t = {t} is not finite")]
    InvalidTime {
        /// The rejected time.
        t: f64,
    },
    /// ‖S‖₁·|t| too large for an accurate matrix exponential.
    #[error("‖S t‖₁ = {norm} exceeds {max}: exp(S t) would lose all accuracy")]
    ExpArgumentTooLarge {
        /// ‖S‖₁·|t|.
        norm: f64,
        /// The limit, [`MAX_EXP_NORM`].
        max: f64,
    },
    /// A result overflowed.
    #[error("{what} is not finite at t = {t} (overflow)")]
    NonFiniteResult {
        /// The quantity.
        what: &'static str,
        /// The time.
        t: f64,
    },
    /// An attack window that is not `[finite onset, end > onset)`.
    #[error(
        "attack window [{onset}, {end:?}) is invalid: onset must be finite and end, if given, finite and > onset"
    )]
    InvalidWindow {
        /// Onset given.
        onset: f64,
        /// End given.
        end: Option<f64>,
    },
    /// An attack with no components (or a sum with no parts).
    #[error("{class} attack has no components")]
    EmptyAttack {
        /// The attack class.
        class: &'static str,
    },
    /// A scalar parameter out of its domain.
    #[error("{what} = {value} is invalid: must be {requirement}")]
    InvalidParameter {
        /// The parameter.
        what: &'static str,
        /// The rejected value.
        value: f64,
        /// The requirement, in words.
        requirement: &'static str,
    },
    /// A bounded-derivative attack whose amplitude·frequency exceeds its rate bound.
    #[error(
        "bounded-derivative component {component}: |a|·ω = |{amplitude}|·{omega} exceeds the rate bound {rate_bound}"
    )]
    RateBoundExceeded {
        /// Component (0-based).
        component: usize,
        /// Its amplitude.
        amplitude: f64,
        /// Its angular frequency.
        omega: f64,
        /// The bound.
        rate_bound: f64,
    },
    /// A random walk with neither a window end nor a horizon.
    #[error("random walk needs a window end or a horizon to bound its grid")]
    MissingHorizon,
    /// A random walk grid too large to precompute.
    #[error(
        "random walk grid of {nodes} nodes × {components} components exceeds {max_values} values; use a larger step or a shorter horizon"
    )]
    TooManyNodes {
        /// Nodes requested.
        nodes: f64,
        /// Components.
        components: usize,
        /// The limit, [`MAX_RANDOM_WALK_VALUES`].
        max_values: usize,
    },
    /// Duty limits that are not 0 ≤ d_min < d_max ≤ 1.
    #[error("duty limits [{d_min}, {d_max}] are invalid: need 0 ≤ d_min < d_max ≤ 1")]
    InvalidDutyLimits {
        /// Lower limit given.
        d_min: f64,
        /// Upper limit given.
        d_max: f64,
    },
    /// Current-reference limits that are not finite with i_min < i_max.
    #[error("current limits [{i_min}, {i_max}] A are invalid: need finite i_min < i_max")]
    InvalidCurrentLimits {
        /// Lower limit given.
        i_min: f64,
        /// Upper limit given.
        i_max: f64,
    },
    /// An error of one microgrid element (DG, bus or line), by 1-based label.
    #[error("{element} {label}: {source}")]
    Element {
        /// "DG", "bus" or "line".
        element: &'static str,
        /// Its 1-based label.
        label: usize,
        /// The element's own error.
        source: Box<PlantError>,
    },
    /// A line whose end is not a bus, or that connects a bus to itself.
    #[error(
        "line {line} connects bus {from} to bus {to}: need two distinct buses in 1..={n_buses}"
    )]
    LineEndpoint {
        /// The line (1-based).
        line: usize,
        /// One end (1-based label).
        from: usize,
        /// Other end (1-based label).
        to: usize,
        /// Number of buses.
        n_buses: usize,
    },
    /// A DC network that falls apart into islands.
    #[error(
        "the DC network has {islands} islands: bus {unreachable_bus} is not connected to bus 1"
    )]
    DisconnectedNetwork {
        /// Number of connected components.
        islands: usize,
        /// The first bus (1-based) not connected to bus 1.
        unreachable_bus: usize,
    },
    /// A microgrid without DGs (or buses).
    #[error("a microgrid needs at least one DG")]
    NoGenerators,
    /// The primary steady-state solve missed its residual tolerance.
    #[error("primary steady state: relative residual {residual:e} exceeds {tolerance:e}")]
    SteadyStateResidual {
        /// Relative residual ‖A v − b‖∞/max(‖b‖∞, 1).
        residual: f64,
        /// The tolerance.
        tolerance: f64,
    },
    /// The droop steady state would need a saturated loop.
    #[error(
        "primary steady state: DG {dg}'s {quantity} {value} lies outside its limits [{lower}, {upper}]"
    )]
    SteadyStateSaturated {
        /// The DG (1-based).
        dg: usize,
        /// "inductor current" or "duty".
        quantity: &'static str,
        /// Its steady-state value.
        value: f64,
        /// Lower limit.
        lower: f64,
        /// Upper limit.
        upper: f64,
    },
}
