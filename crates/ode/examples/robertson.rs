//! Robertson's chemical kinetics, the classic stiff test problem (Hairer & Wanner II, §IV.1):
//!
//! ```text
//! y₁' = −0.04 y₁ + 10⁴ y₂ y₃
//! y₂' =  0.04 y₁ − 10⁴ y₂ y₃ − 3·10⁷ y₂²
//! y₃' =  3·10⁷ y₂²,            y(0) = (1, 0, 0)
//! ```
//!
//! Integrated to t = 40 with ROS34PW2 and RODAS4 through the stepping API, with an analytic
//! Jacobian, and checked against the reference solution at t = 40 (relative 10⁻⁵) and the
//! conservation law y₁ + y₂ + y₃ = 1. Run with `cargo run -p paboc-ode --example robertson`;
//! `tests/examples.rs` runs the same check.
//!
//! References: H. H. Robertson, "The solution of a set of reaction rate equations", in
//! *Numerical Analysis: an Introduction*, Academic Press 1966, 178–182; E. Hairer, G. Wanner,
//! *Solving Ordinary Differential Equations II*, 2nd ed., Springer 1996, §IV.1 (reference
//! values at t = 40).

use std::convert::Infallible;

use paboc_ode::{
    Jacobian, Method, OdeSystem, Options, RosenbrockScheme, Solver, Stats, StepError, StepOk,
};

/// The Robertson system with its analytic Jacobian.
pub struct Robertson;

impl OdeSystem for Robertson {
    type Error = Infallible;
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
        dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        dy[2] = 3e7 * y[1] * y[1];
        dy[1] = -dy[0] - dy[2];
        Ok(())
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        jac: &mut Jacobian,
    ) -> Option<Result<(), Self::Error>> {
        jac.set(0, 0, -0.04);
        jac.set(0, 1, 1e4 * y[2]);
        jac.set(0, 2, 1e4 * y[1]);
        jac.set(2, 1, 6e7 * y[1]);
        jac.set(1, 0, 0.04);
        jac.set(1, 1, -1e4 * y[2] - 6e7 * y[1]);
        jac.set(1, 2, -1e4 * y[1]);
        Some(Ok(()))
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// Reference solution at t = 40 (Hairer & Wanner II, §IV.1; computed with tight tolerances).
pub const REFERENCE_T40: [f64; 3] = [0.7158270687193772, 9.185534764557954e-6, 0.2841637457458565];

/// Integrates to t = 40 with `scheme` and returns the final state and the work counters.
///
/// # Errors
/// A failed step (not expected on this problem).
pub fn solve(scheme: RosenbrockScheme) -> Result<([f64; 3], Stats), StepError<Infallible>> {
    let opts = Options::builder()
        .rtol(1e-8)
        .atol_vector(vec![1e-10, 1e-14, 1e-10])
        .build()?;
    let solver = Solver::new(Method::Rosenbrock(scheme), 3, &opts)?;
    let mut stepper = solver.init(Robertson, 0.0, &[1.0, 0.0, 0.0])?;
    stepper.set_stop_time(40.0)?;
    while stepper.step()? != StepOk::ReachedStop {}
    let y = stepper.y();
    Ok(([y[0], y[1], y[2]], *stepper.stats()))
}

/// Largest relative deviation from [`REFERENCE_T40`] and the conservation defect |Σyᵢ − 1|.
pub fn check(y: &[f64; 3]) -> (f64, f64) {
    let rel = (0..3)
        .map(|i| ((y[i] - REFERENCE_T40[i]) / REFERENCE_T40[i]).abs())
        .fold(0.0, f64::max);
    (rel, (y.iter().sum::<f64>() - 1.0).abs())
}

#[allow(dead_code)]
fn main() -> Result<(), StepError<Infallible>> {
    for scheme in [RosenbrockScheme::Ros34pw2, RosenbrockScheme::Rodas4] {
        let (y, stats) = solve(scheme)?;
        let (rel, mass) = check(&y);
        println!(
            "{scheme:?}: y(40) = [{:.10}, {:.10e}, {:.10}], max rel. error {rel:.2e}, \
             mass defect {mass:.1e}, {} steps, {} RHS, {} LU",
            y[0], y[1], y[2], stats.steps, stats.rhs_evals, stats.lu_factorizations
        );
        assert!(
            rel <= 1e-5 && mass <= 1e-12,
            "{scheme:?} misses the reference"
        );
    }
    Ok(())
}
