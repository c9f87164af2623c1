//! The crate's single error type.

use crate::scaling::{sci, sci_c, sci_v};

/// Everything that can go wrong while designing a follower.
///
/// Every variant names the matrix or the assumption that failed and carries a
/// witness (the offending eigenvalue or eigenvector, the rank or the measure
/// found, the residual reached), so that a user can see *why* a design is
/// impossible. Numbers are printed in compact scientific form.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum RegulatorError {
    /// A matrix has the wrong shape.
    #[error("matrix {name} is {found_rows}x{found_cols}, expected {expected_rows}x{expected_cols}")]
    Shape {
        /// The matrix (paper notation, e.g. `"B"`).
        name: &'static str,
        /// Expected number of rows.
        expected_rows: usize,
        /// Expected number of columns.
        expected_cols: usize,
        /// Rows found.
        found_rows: usize,
        /// Columns found.
        found_cols: usize,
    },
    /// A matrix that must have at least one row and column is empty.
    #[error("matrix {name} is empty ({rows}x{cols}); every dimension must be at least 1")]
    Empty {
        /// The matrix.
        name: &'static str,
        /// Rows found.
        rows: usize,
        /// Columns found.
        cols: usize,
    },
    /// A matrix has a NaN or infinite entry.
    #[error("matrix {name} has a non-finite entry {value} at ({row}, {col}) (0-based)")]
    NonFinite {
        /// The matrix.
        name: &'static str,
        /// Row of the first non-finite entry.
        row: usize,
        /// Column of the first non-finite entry.
        col: usize,
        /// The entry (NaN or ±inf).
        value: f64,
    },
    /// A matrix that must be symmetric is not.
    #[error(
        "matrix {name} is not symmetric: ||{name} - {name}^T||_F / ||{name}||_F = {} > {}",
        sci(*.asymmetry), sci(*.tolerance)
    )]
    NotSymmetric {
        /// The matrix.
        name: &'static str,
        /// Relative asymmetry found.
        asymmetry: f64,
        /// Tolerance used.
        tolerance: f64,
    },
    /// A weight matrix that must be positive definite is not.
    #[error(
        "matrix {name} is not positive definite: eigenvalue {} (the smallest) with eigenvector {}",
        sci(*.min_eigenvalue), sci_v(.eigenvector)
    )]
    NotPositiveDefinite {
        /// The matrix.
        name: &'static str,
        /// Its smallest eigenvalue (≤ 0).
        min_eigenvalue: f64,
        /// A unit eigenvector of that eigenvalue.
        eigenvector: Vec<f64>,
    },
    /// A weight matrix that must be positive semidefinite has a negative eigenvalue.
    #[error(
        "matrix {name} is not positive semidefinite: eigenvalue {} with eigenvector {}",
        sci(*.min_eigenvalue), sci_v(.eigenvector)
    )]
    NotPositiveSemidefinite {
        /// The matrix.
        name: &'static str,
        /// Its smallest eigenvalue.
        min_eigenvalue: f64,
        /// A unit eigenvector of that eigenvalue.
        eigenvector: Vec<f64>,
    },
    /// A weight matrix is too ill-conditioned for the Riccati solver.
    #[error(
        "matrix {name} is ill-conditioned: condition number {} (eigenvalues {} .. {}) exceeds {}",
        sci(*.condition), sci(*.min_eigenvalue), sci(*.max_eigenvalue), sci(*.max_condition)
    )]
    IllConditioned {
        /// The matrix.
        name: &'static str,
        /// λ_max / λ_min.
        condition: f64,
        /// Smallest eigenvalue.
        min_eigenvalue: f64,
        /// Largest eigenvalue.
        max_eigenvalue: f64,
        /// The bound ([`MAX_WEIGHT_CONDITION`](crate::MAX_WEIGHT_CONDITION)).
        max_condition: f64,
    },
    /// Assumption 4 (first half) fails: (A, B) is not stabilizable.
    #[error(
        "(A, B) is not stabilizable (Assumption 4): eigenvalue {} of A has Re >= 0 and is not controllable (rank [A - lambda I, B] = {rank} < n = {needed}, controllability measure {})",
        sci_c(.re, .im), sci(*.measure)
    )]
    NotStabilizable {
        /// Real part of the uncontrollable eigenvalue.
        re: f64,
        /// Imaginary part of the uncontrollable eigenvalue.
        im: f64,
        /// Rank of [A − λI, B] (at most n − 1 once the mode is uncontrollable).
        rank: usize,
        /// Rank needed (n).
        needed: usize,
        /// The scale-invariant controllability measure of the mode that
        /// decided (see [`check_stabilizable`](crate::check_stabilizable)).
        measure: f64,
    },
    /// Detectability fails: (A, C) (Assumption 4) is not detectable.
    #[error(
        "{pair} is not detectable: eigenvalue {} of A has Re >= 0 and is not observable (rank [A - lambda I; C] = {rank} < n = {needed}, observability measure {})",
        sci_c(.re, .im), sci(*.measure)
    )]
    NotDetectable {
        /// Which pair, e.g. `"(A, C)"`.
        pair: &'static str,
        /// Real part of the unobservable eigenvalue.
        re: f64,
        /// Imaginary part of the unobservable eigenvalue.
        im: f64,
        /// Rank of [A − λI; C].
        rank: usize,
        /// Rank needed (n).
        needed: usize,
        /// The scale-invariant observability measure of the mode.
        measure: f64,
    },
    /// Assumption 5 fails at an eigenvalue of S.
    #[error(
        "rank condition (Assumption 5) fails at eigenvalue {} of S: rank [[A - lambda I, B], [C, 0]] = {rank}, needed n + z = {needed} (relative smallest singular value {})",
        sci_c(.re, .im), sci(*.sigma_min)
    )]
    RankCondition {
        /// Real part of the eigenvalue of S.
        re: f64,
        /// Imaginary part of the eigenvalue of S.
        im: f64,
        /// Numerical rank found.
        rank: usize,
        /// Rank needed (n + z).
        needed: usize,
        /// σ_{n+z} / σ_max of the equilibrated matrix.
        sigma_min: f64,
    },
    /// The Hamiltonian matrix of the CARE has an eigenvalue on the imaginary
    /// axis: no stabilizing solution exists.
    #[error(
        "no stabilizing Riccati solution: the Hamiltonian [[A, -BU^-1B^T], [-Q, -A^T]] has the eigenvalue {} on the imaginary axis (|Re| / (|mu| + 1000 eps ||H_bal||_F) = {} <= {})",
        sci_c(.re, .im), sci(*.relative_real_part), sci(*.tolerance)
    )]
    HamiltonianAxisEigenvalue {
        /// Real part of the eigenvalue.
        re: f64,
        /// Imaginary part of the eigenvalue.
        im: f64,
        /// |Re μ| / (|μ| + 1000 ε ‖H_bal‖_F) (balanced H).
        relative_real_part: f64,
        /// The tolerance it was compared with.
        tolerance: f64,
    },
    /// A computed closed loop is not Hurwitz.
    #[error(
        "{what} is not Hurwitz: eigenvalue {} (spectral abscissa {})",
        sci_c(.re, .im), sci(*.re)
    )]
    NotStabilizing {
        /// Which matrix (`"A - BU^-1B^T P"`, `"A + BK"`).
        what: &'static str,
        /// Real part of the eigenvalue with the largest real part.
        re: f64,
        /// Its imaginary part.
        im: f64,
    },
    /// A matrix that must be inverted is numerically singular.
    #[error("{what} is numerically singular (reciprocal condition estimate {})", sci(*.rcond))]
    Singular {
        /// What was being inverted or solved.
        what: &'static str,
        /// Reciprocal condition estimate (smallest over largest pivot or
        /// singular value; 0 when exactly singular).
        rcond: f64,
    },
    /// An iteration did not reach its tolerance within its iteration bound.
    #[error("{method} did not converge in {iterations} iterations (residual {})", sci(*.residual))]
    NoConvergence {
        /// The iteration (`"matrix sign function"`, `"Newton-Kleinman"`).
        method: &'static str,
        /// Iterations performed.
        iterations: usize,
        /// Residual (or step size) reached.
        residual: f64,
    },
}
