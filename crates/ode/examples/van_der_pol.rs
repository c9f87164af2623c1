//! The Van der Pol oscillator with μ = 1000, a stiff relaxation oscillation:
//!
//! ```text
//! y₁' = y₂,   y₂' = μ(1 − y₁²)y₂ − y₁,   y(0) = (2, 0)
//! ```
//!
//! Integrated over three periods with ROS34PW2 through the stepping API; the zero crossings of
//! y₁ are located with the dense output ([`Stepper::interpolate`] and bisection) and the period
//! is compared with its asymptotic expansion
//! `T(μ) = (3 − 2 ln 2)μ + 3α μ^(−1/3) − (2/3) ln(μ)/μ + O(1/μ)`, α = 2.338107… (the modulus of
//! the first zero of the Airy function Ai), i.e. T(1000) ≈ 1614.40; the relative tolerance of
//! the check is 10⁻³ (the truncated expansion's own error is ~10⁻⁵ relative). Run with
//! `cargo run -p paboc-ode --example van_der_pol`; `tests/examples.rs` runs the same check.
//!
//! References: J. Grasman, *Asymptotic Methods for Relaxation Oscillations and Applications*,
//! Springer 1987, §2 (period expansion, after Dorodnitsyn 1947); E. Hairer, G. Wanner, *Solving
//! Ordinary Differential Equations II*, §IV.1 (the problem as a stiff test).

use std::convert::Infallible;

use paboc_ode::{Method, OdeSystem, Options, RosenbrockScheme, Solver, StepError, StepOk, Stepper};

/// Van der Pol's equation.
pub struct VanDerPol {
    /// Stiffness parameter μ.
    pub mu: f64,
}

impl OdeSystem for VanDerPol {
    type Error = Infallible;
    fn dim(&self) -> usize {
        2
    }
    fn rhs(&mut self, _t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), Self::Error> {
        dy[0] = y[1];
        dy[1] = self.mu * (1.0 - y[0] * y[0]) * y[1] - y[0];
        Ok(())
    }
    fn is_autonomous(&self) -> bool {
        true
    }
}

/// The asymptotic period `(3 − 2 ln 2)μ + 3α μ^(−1/3) − (2/3) ln(μ)/μ`.
pub fn asymptotic_period(mu: f64) -> f64 {
    const ALPHA: f64 = 2.338_107_410_459_767;
    (3.0 - 2.0 * std::f64::consts::LN_2) * mu + 3.0 * ALPHA * mu.powf(-1.0 / 3.0)
        - 2.0 / 3.0 * mu.ln() / mu
}

/// Bisection on the dense output of the last step for the root of y₁ in `[a, b]`.
fn crossing<S: OdeSystem>(st: &mut Stepper<S>, mut a: f64, mut b: f64) -> f64 {
    let mut y = [0.0; 2];
    let mut ya = {
        let _ = st.interpolate(a, &mut y);
        y[0]
    };
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if m <= a || m >= b {
            break;
        }
        let _ = st.interpolate(m, &mut y);
        if (y[0] > 0.0) == (ya > 0.0) {
            a = m;
            ya = y[0];
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// Downward zero crossings of y₁ (y₁ from + to −) on `[0, t_end]`, and the number of steps.
///
/// # Errors
/// A failed step (not expected on this problem).
pub fn downward_crossings(mu: f64, t_end: f64) -> Result<(Vec<f64>, u64), StepError<Infallible>> {
    let opts = Options::builder().rtol(1e-8).atol(1e-10).build()?;
    let solver = Solver::new(Method::Rosenbrock(RosenbrockScheme::Ros34pw2), 2, &opts)?;
    let mut st = solver.init(VanDerPol { mu }, 0.0, &[2.0, 0.0])?;
    st.set_stop_time(t_end)?;
    let mut crossings = Vec::new();
    let mut y_prev = st.y()[0];
    loop {
        let reason = st.step()?;
        let y_now = st.y()[0];
        if y_prev > 0.0 && y_now <= 0.0 {
            let (a, b) = (st.t_prev(), st.t());
            crossings.push(crossing(&mut st, a, b));
        }
        y_prev = y_now;
        if reason == StepOk::ReachedStop {
            break;
        }
    }
    Ok((crossings, st.stats().steps))
}

#[allow(dead_code)]
fn main() -> Result<(), StepError<Infallible>> {
    let mu = 1000.0;
    let expected = asymptotic_period(mu);
    let (c, steps) = downward_crossings(mu, 3.2 * expected)?;
    let periods: Vec<f64> = c.windows(2).map(|w| w[1] - w[0]).collect();
    println!(
        "μ = {mu}: crossings {c:?}, periods {periods:?}, asymptotic {expected:.4}, {steps} steps"
    );
    assert!(periods.len() >= 2, "fewer than three crossings");
    for p in &periods {
        assert!(
            ((p - expected) / expected).abs() < 1e-3,
            "period {p} vs {expected}"
        );
    }
    Ok(())
}
