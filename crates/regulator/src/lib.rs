//! Output-regulator equations (Lemma 3), the continuous-time algebraic Riccati
//! equation and the gains K = −U⁻¹BᵀP, H = Γ − KΠ of the paper's Sections III–IV.
//!
//! Follower i has the plant ẋᵢ = Aᵢxᵢ + Bᵢuᵢ, yᵢ = Cᵢxᵢ (n states, m inputs,
//! z outputs) and the leaders the command generator ẋ_r = Sx_r, y_r = Rx_r
//! (l states). Indices below drop the follower index i.
//!
//! # Governing equations
//!
//! * **Assumption 4** — (A, B) is stabilizable and (A, C) is detectable:
//!   rank [A − λI, B] = n and rank [A − λI; C] = n for every eigenvalue λ of A
//!   with Re λ ≥ 0 (PBH tests, [`check_stabilizable`], [`check_detectable`]).
//! * **Assumption 5** — rank [[A − λI, B], [C, 0]] = n + z for every eigenvalue
//!   λ of S ([`check_rank_condition`]).
//! * **Lemma 3** — under Assumption 5 the regulator equations
//!
//!   AΠ + BΓ = ΠS,  CΠ = R
//!
//!   have a solution (Π, Γ); it is unique when, in addition, m = z (as in the
//!   paper's case study). For m > z [`solve_regulator_equations`] returns the
//!   minimum-norm solution and sets [`RegulatorSolution::unique`] to `false`.
//! * **Riccati equation** (Section IV), with Q ≻ 0 and U ≻ 0:
//!
//!   AᵀP + PA + Q − PBU⁻¹BᵀP = 0,
//!
//!   whose stabilizing solution P ≻ 0 ([`solve_care`]) gives the gains
//!
//!   K = −U⁻¹BᵀP,  H = Γ − KΠ,
//!
//!   used in the control law uᵢ = Kᵢxᵢ + Hᵢζᵢ; A + BK is Hurwitz
//!   ([`design_follower`]).
//!
//! # Tolerances
//!
//! * rank decisions: σᵢ > [`RANK_RTOL`] · σ_max (complex SVD);
//! * "Re λ ≥ 0": Re λ ≥ −[`STABILITY_RTOL`] · max(1, ‖A‖_F);
//! * symmetry of Q, U: ‖X − Xᵀ‖_F ≤ [`SYMMETRY_RTOL`] · ‖X‖_F;
//! * CARE: refined to a relative residual
//!   ‖Res‖_F / (‖Q‖_F + 2‖A‖_F‖P‖_F + ‖PBU⁻¹BᵀP‖_F) ≤ [`NEWTON_TARGET`] where
//!   attainable, ≤ 1e-12 on well-conditioned problems (tested), rejected above
//!   [`ACCEPT_RESIDUAL`]; the value is always reported.
//!
//! # References
//!
//! * The paper: Wang, Rajabinezhad, Zhang, Zuo, "Cyber-physical Defense for
//!   Heterogeneous Multi-agent Systems Against Exponentially Unbounded Attacks
//!   on Signed Digraphs", IEEE TNSE 2025 (arXiv:2501.00990): Assumptions 4–5,
//!   Lemma 3, the gain design of Sections III–IV and the case-study table.
//! * Regulator equations: B. A. Francis, "The linear multivariable regulator
//!   problem", SIAM J. Control Optim. 15 (1977); solved here by the Kronecker
//!   (vectorised) formulation with an SVD.
//! * PBH tests / staircase: P. Van Dooren, "The generalized eigenstructure
//!   problem in linear system theory", IEEE TAC 26 (1981); SLICOT AB01OD.
//! * Matrix sign function: R. Byers, "Solving the algebraic Riccati equation
//!   with the matrix sign function", Linear Algebra Appl. 85 (1987); SLICOT
//!   SB02RD / SB02PD.
//! * Newton refinement: D. L. Kleinman, "On an iterative technique for Riccati
//!   equation computations", IEEE TAC 13 (1968); P. Benner and R. Byers, "An
//!   exact line search method for solving generalized continuous-time algebraic
//!   Riccati equations", IEEE TAC 43 (1998).
//! * Lyapunov solver: R. H. Bartels and G. W. Stewart, "Solution of the matrix
//!   equation AX + XB = C", Comm. ACM 15 (1972).
//!
//! # Example: follower 1 of the paper's case study
//!
//! ```
//! use nalgebra::DMatrix;
//! use paboc_regulator::DesignProblem;
//!
//! # fn main() -> Result<(), paboc_regulator::RegulatorError> {
//! let design = DesignProblem::builder()
//!     .a(DMatrix::from_row_slice(2, 2, &[-2.0, 1.0, 0.0, -3.0]))
//!     .b(DMatrix::identity(2, 2))
//!     .c(DMatrix::from_row_slice(2, 2, &[0.5, 1.0, 1.0, 0.5]))
//!     .s(DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]))
//!     .r(DMatrix::identity(2, 2))
//!     .q(DMatrix::identity(2, 2) * 3.0)
//!     .u(DMatrix::identity(2, 2))
//!     .build()?
//!     .design()?;
//! // The paper's table: K = [[-0.64, -0.10], [-0.10, -0.49]], H = [[-1.62, 5.46], [3.92, -4.86]].
//! assert!((design.k[(0, 0)] + 0.64).abs() < 0.006);
//! assert!((design.h[(1, 0)] - 3.92).abs() < 0.006);
//! assert!(design.riccati_residual <= 1e-12 && design.regulator_residual <= 1e-10);
//! assert!(design.closed_loop_eigenvalues.iter().all(|&(re, _)| re < 0.0));
//! # Ok(())
//! # }
//! ```

mod care;
mod checks;
mod design;
mod error;
mod regulator_eq;
mod scaling;

pub use care::{
    ACCEPT_RESIDUAL, AXIS_RTOL, AXIS_SUSPECT_RTOL, CareSolution, FAER_LU_THRESHOLD,
    MAX_NEWTON_ITERATIONS, MAX_SIGN_ITERATIONS, MAX_WEIGHT_CONDITION, NEWTON_TARGET,
    SIGN_SLOW_ITERATIONS, SIGN_TOL, care_residual, solve_care,
};
pub use checks::{
    CLUSTER_RTOL, MODE_RTOL, NEAR_ZERO_RTOL, NearTransmissionZero, RANK_RTOL, STABILITY_RTOL,
    SYMMETRY_RTOL, check_detectable, check_rank_condition, check_stabilizable,
    rank_condition_margin,
};
pub use design::{
    DesignProblem, DesignProblemBuilder, DesignWarning, FollowerDesign, design_follower,
};
pub use error::RegulatorError;
pub use regulator_eq::{RegulatorSolution, solve_regulator_equations};
