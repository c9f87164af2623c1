//! The crate's error type.

/// Errors of mask construction, containment-error evaluation and observer
/// evaluation.
///
/// Follower indices in messages are the paper's 1-based labels; the fields
/// hold the 0-based values of the API.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ObserverError {
    /// A scalar parameter violates its requirement (e.g. φ > 0, q > 0, dt > 0).
    #[error("parameter {name} = {value} violates the requirement {requirement}")]
    InvalidParameter {
        /// The parameter's name as in the paper (e.g. "phi", "sigma", "q").
        name: &'static str,
        /// The value given.
        value: f64,
        /// The requirement it violates, e.g. "> 0 and finite".
        requirement: &'static str,
    },
    /// A component of a mask offset ℘ is zero or non-finite (every component
    /// must be finite and non-zero, see `docs/masks.md`).
    #[error("mask offset component {component} = {value} must be finite and non-zero")]
    InvalidOffset {
        /// The component index (0-based).
        component: usize,
        /// The value given.
        value: f64,
    },
    /// The exosystem matrix S is not square (or is empty).
    #[error("S must be square and non-empty, got {rows}x{cols}")]
    NotSquare {
        /// Rows of S.
        rows: usize,
        /// Columns of S.
        cols: usize,
    },
    /// A matrix entry is NaN or infinite.
    #[error("matrix {name} has a non-finite entry {value} at ({row}, {col})")]
    NonFiniteMatrix {
        /// The matrix name.
        name: &'static str,
        /// Row (0-based).
        row: usize,
        /// Column (0-based).
        col: usize,
        /// The entry.
        value: f64,
    },
    /// A slice has the wrong length.
    #[error("{what}: expected length {expected}, got {got}")]
    DimensionMismatch {
        /// Which argument.
        what: &'static str,
        /// Length required.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A follower index ≥ N.
    #[error("follower index {index} (0-based) out of range, N = {n_followers}")]
    FollowerOutOfRange {
        /// The index given (0-based).
        index: usize,
        /// N.
        n_followers: usize,
    },
    /// An input or a computed quantity is NaN or infinite.
    #[error("{what}[{index}] = {value} is not finite")]
    NonFinite {
        /// Which quantity (e.g. "zeta", "xi", "attack", "dtheta").
        what: &'static str,
        /// Component (0-based).
        index: usize,
        /// The value.
        value: f64,
    },
    /// exp(ϑ)·ξ̆ₖ is not representable as an f64 (|exp(ϑ)·ξ̆ₖ| > f64::MAX).
    #[error(
        "adaptive coupling exp(theta)*xi[{component}] overflows: theta = {theta}, xi[{component}] = {xi}"
    )]
    Overflow {
        /// The adaptive gain state ϑ.
        theta: f64,
        /// Component of ξ̆ (0-based).
        component: usize,
        /// The value of ξ̆ in that component.
        xi: f64,
    },
}

/// `Ok` when a length `got` is the `expected` one, else
/// [`ObserverError::DimensionMismatch`] naming `what`.
pub(crate) fn check_len(
    what: &'static str,
    expected: usize,
    got: usize,
) -> Result<(), ObserverError> {
    if expected == got {
        Ok(())
    } else {
        Err(ObserverError::DimensionMismatch {
            what,
            expected,
            got,
        })
    }
}

/// `value` when it is finite and > 0, else [`ObserverError::InvalidParameter`]
/// naming the parameter.
pub(crate) fn positive(name: &'static str, value: f64) -> Result<f64, ObserverError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ObserverError::InvalidParameter {
            name,
            value,
            requirement: "> 0 and finite",
        })
    }
}
