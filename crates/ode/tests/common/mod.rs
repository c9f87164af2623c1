//! Reference problems shared by the integration tests of `paboc-ode`.

use paboc_ode::{Jacobian, OdeSystem};
use std::convert::Infallible;

/// Robertson's chemical kinetics (Hairer & Wanner II, §IV.1, problem ROBER).
pub struct Robertson;
impl OdeSystem for Robertson {
    type Error = Infallible;
    fn dim(&self) -> usize {
        3
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = -0.04 * y[0] + 1e4 * y[1] * y[2];
        dy[2] = 3e7 * y[1] * y[1];
        dy[1] = -dy[0] - dy[2];
        Ok(())
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// Van der Pol, y₁' = y₂, y₂' = μ(1 − y₁²)y₂ − y₁, optional analytic Jacobian.
pub struct VanDerPol {
    pub mu: f64,
    pub analytic: bool,
}
impl OdeSystem for VanDerPol {
    type Error = Infallible;
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Infallible> {
        dy[0] = y[1];
        dy[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
        Ok(())
    }
    fn jacobian(
        &mut self,
        _t: f64,
        y: &[f64],
        jac: &mut Jacobian,
    ) -> Option<Result<(), Infallible>> {
        if !self.analytic {
            return None;
        }
        jac.set(0, 1, 1.0);
        jac.set(1, 0, -2.0 * self.mu * y[0] * y[1] - 1.0);
        jac.set(1, 1, self.mu * (1.0 - y[0] * y[0]));
        Some(Ok(()))
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}
