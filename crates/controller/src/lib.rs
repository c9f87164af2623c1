//! The cyber-physical layer (CPL) of the paper's Section III: the standard
//! controller and the adaptive attack compensator.
//!
//! # Equations
//!
//! Follower i: ẋᵢ = Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ) with an actuator EU-FDI attack γᵃᵢ
//! (Definition 5: component-wise kⱼe^{κⱼt}). Its observer (crate
//! `paboc-observer`) supplies ζᵢ, an estimate of a convex combination of the
//! leaders' states and negative states. The design (crate `paboc-regulator`)
//! gives Πᵢ, Γᵢ solving the regulator equations AᵢΠᵢ + BᵢΓᵢ = ΠᵢS,
//! CᵢΠᵢ = R, the Riccati solution Pᵢ > 0 of AᵢᵀPᵢ + PᵢAᵢ − PᵢBᵢUᵢ⁻¹BᵢᵀPᵢ +
//! Qᵢ = 0, Kᵢ = −Uᵢ⁻¹BᵢᵀPᵢ and Hᵢ = Γᵢ − KᵢΠᵢ.
//!
//! **Standard controller** ([`StandardController`], the comparison protocol):
//! uᵢ = Kᵢxᵢ + Hᵢζᵢ.
//!
//! **Resilient controller** ([`ResilientController`], the paper's
//! compensator, Section III):
//!
//! ```text
//! εᵢ = xᵢ − Πᵢζᵢ
//! uᵢ = Kᵢxᵢ + Hᵢζᵢ − γ̂ᵢ
//! γ̂ᵢ = BᵢᵀPᵢεᵢ / (‖εᵢᵀPᵢBᵢ‖ + β(t)) · exp(ρ̂ᵢ),   β(t) = max(exp(−cᵢt²), β_min)
//! ρ̂̇ᵢ = αᵢ ‖εᵢᵀPᵢBᵢ‖,   ρ̂ᵢ(0) = 0
//! ```
//!
//! β_min = 0 is the paper's literal law (the default). Case-study tuning
//! (`scenarios/paper.md`): αᵢ = 1, cᵢ = 0.1.
//!
//! With ε̇ᵢ = (Aᵢ + BᵢKᵢ)εᵢ + Bᵢ(γᵃᵢ − γ̂ᵢ) + Πᵢ(Sζᵢ − ζ̇ᵢ), Theorem 1's
//! second half states that εᵢ is uniformly ultimately bounded under EU-FDI
//! actuator attacks once the observer layer is (first half). exp(ρ̂ᵢ) is
//! never formed on its own: each component is exp(ρ̂ᵢ)·r_k with
//! |r_k| ≤ 1, computed by [`exp_times`], finite whenever the true value is,
//! and [`ControllerError::Overflow`] when it is not.
//!
//! # Hot path and sampled use
//!
//! [`FollowerController::control`] and [`ResilientController::compensation`]
//! take slices and need no scratch (BᵀP and BᵀPΠ are precomputed at build
//! time, so BᵀPε = BᵀPx − BᵀPΠζ); they never allocate. For a sampled loop,
//! [`FollowerController::step`] returns the input to hold and advances ρ̂ᵢ by
//! forward Euler.
//!
//! # Example
//!
//! A sampled loop (dt = 1 ms) for follower 1 of the case study with B = I:
//! here P = −K from the paper's table (K = −BᵀP), Π and H from the table.
//!
//! ```
//! use nalgebra::DMatrix;
//! use paboc_controller::{FollowerController, ResilientController};
//!
//! let m = |v: &[f64]| DMatrix::from_row_slice(2, 2, v);
//! let k = m(&[-0.64, -0.10, -0.10, -0.49]);
//! let ctl = ResilientController::builder(
//!     k.clone(),
//!     m(&[-1.62, 5.46, 3.92, -4.86]), // H
//!     m(&[-0.67, 1.33, 1.33, -0.67]), // Π
//!     -k,                             // P
//!     DMatrix::identity(2, 2),        // B
//! )
//! .alpha(1.0)
//! .c(0.1)
//! .build()?;
//!
//! let (dt, mut rho_hat, mut u) = (1e-3, 0.0, [0.0; 2]);
//! let (x, zeta) = ([1.0, -1.0], [0.0, 0.0]);
//! for k in 0..10 {
//!     let t = f64::from(k) * dt;
//!     ctl.step(t, dt, &x, &zeta, &mut rho_hat, &mut u)?; // hold u until t + dt
//! }
//! // ε = x, BᵀPε = Px = [0.54, −0.39], so ρ̂ = 10·dt·‖Px‖.
//! assert!((rho_hat - 1e-2 * (0.54_f64.hypot(0.39))).abs() < 1e-12);
//! # Ok::<(), paboc_controller::ControllerError>(())
//! ```
//!
//! # References
//!
//! - Compensator and controller: Wang, Rajabinezhad, Zhang, Zuo,
//!   "Cyber-physical Defense for Heterogeneous Multi-agent Systems Against
//!   Exponentially Unbounded Attacks on Signed Digraphs", IEEE TNSE 2025
//!   (arXiv:2501.00990), Section III, Theorem 1.
//! - Standard controller: same paper, Section IV (comparison protocol).

mod controller;
mod error;

pub use controller::{
    FollowerController, ResilientController, ResilientControllerBuilder, StandardController,
    boundary_layer, compensate, exp_times,
};
pub use error::ControllerError;
