//! A network with pieces the library does not ship, built through the
//! public API and run under both protocols.
//!
//! - Follower 4 is a user-defined plant, [`CoupledTanks`] (its own
//!   [`Dynamics`] impl: two tanks in series, each with a pump), designed
//!   with [`paboc_regulator::design_follower`] like any LTI follower.
//! - Every follower's actuator is hit from t = 8 s by a user-defined attack,
//!   [`ModulatedGrowth`] (its own [`Attack`] impl): an exponentially
//!   unbounded signal k·e^{κ(t − 8)} whose amplitude is modulated by
//!   1 + ½ sin(3t), so it is not one of the library's attack classes.
//! - Under the proposed protocol each follower sends its observer state
//!   through a user-defined mask, [`RotatingOffset`] (its own [`Mask`] impl):
//!   ζ + a·e^{−σt}(cos ωt, sin ωt), which vanishes with a bounded derivative
//!   (Definition 8's conditions).
//!
//! The rest (graph, leaders, the other five plants, gains) is the paper's
//! case study. The proposed protocol keeps every follower within 1.0 of the
//! hull of ±leader outputs over [15, 20] s; the standard one does not
//! (its distances grow with the attack). `cargo run --release -p paboc-sim
//! --example custom_follower` prints both; the test `tests/examples.rs`
//! runs [`check`].

use std::sync::Arc;

use paboc_controller::{ResilientController, StandardController};
use paboc_observer::{Mask, ObserverError, ResilientObserver, StandardObserver};
use paboc_plant::{Attack, Dynamics, Exosystem, LtiFollower};
use paboc_sim::closed_loop::{ClosedLoop, Follower, Layer, Leader};
use paboc_sim::run::Simulation;
use paboc_sim::scenario::{Protocol, Scenario};

/// Two tanks in series (levels h₁, h₂ about an operating point, linearised):
/// ḣ₁ = −a₁h₁ + u₁, ḣ₂ = a₁h₁ − a₂h₂ + u₂; the outputs are both levels.
#[derive(Debug, Clone)]
pub struct CoupledTanks {
    /// Outflow coefficient of tank 1 (1/s).
    pub a1: f64,
    /// Outflow coefficient of tank 2 (1/s).
    pub a2: f64,
}

impl CoupledTanks {
    /// The model's (A, B, C), for the regulator design.
    #[must_use]
    pub fn matrices(&self) -> [nalgebra::DMatrix<f64>; 3] {
        use nalgebra::DMatrix;
        [
            DMatrix::from_row_slice(2, 2, &[-self.a1, 0.0, self.a1, -self.a2]),
            DMatrix::identity(2, 2),
            DMatrix::identity(2, 2),
        ]
    }
}

impl Dynamics for CoupledTanks {
    fn n_states(&self) -> usize {
        2
    }
    fn n_inputs(&self) -> usize {
        2
    }
    fn n_outputs(&self) -> usize {
        2
    }
    fn derivative(&self, _t: f64, x: &[f64], u: &[f64], dx: &mut [f64]) {
        dx[0] = -self.a1 * x[0] + u[0];
        dx[1] = self.a1 * x[0] - self.a2 * x[1] + u[1];
    }
    fn output(&self, x: &[f64], y: &mut [f64]) {
        y.copy_from_slice(&x[..2]);
    }
}

/// k·e^{κ(t − t₀)}·(1 + ½ sin 3t) for t ≥ t₀, zero before.
#[derive(Debug, Clone)]
pub struct ModulatedGrowth {
    /// Amplitude per input channel.
    pub k: Vec<f64>,
    /// Growth rate (1/s).
    pub kappa: f64,
    /// Onset t₀ (s).
    pub onset: f64,
}

impl Attack for ModulatedGrowth {
    fn dim(&self) -> usize {
        self.k.len()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        let g = if t < self.onset {
            0.0
        } else {
            (self.kappa * (t - self.onset)).exp() * (1.0 + 0.5 * (3.0 * t).sin())
        };
        for (o, k) in out.iter_mut().zip(&self.k) {
            *o = k * g;
        }
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        (t < self.onset).then_some(self.onset)
    }
}

/// ζ + a·e^{−σt}(cos ωt, sin ωt, cos ωt, …).
#[derive(Debug, Clone)]
pub struct RotatingOffset {
    /// Amplitude a.
    pub amplitude: f64,
    /// Decay rate σ > 0 (1/s).
    pub sigma: f64,
    /// Angular rate ω (rad/s).
    pub omega: f64,
    /// Dimension l.
    pub dim: usize,
}

impl Mask for RotatingOffset {
    fn dim(&self) -> usize {
        self.dim
    }
    fn apply(&self, t: f64, x: &[f64], _aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        if x.len() != self.dim || out.len() != self.dim {
            return Err(ObserverError::DimensionMismatch {
                what: "rotating offset mask",
                expected: self.dim,
                got: x.len().min(out.len()),
            });
        }
        let e = self.amplitude * (-self.sigma * t).exp();
        let (s, c) = (self.omega * t).sin_cos();
        for (k, (o, v)) in out.iter_mut().zip(x).enumerate() {
            *o = v + e * if k % 2 == 0 { c } else { s };
        }
        Ok(())
    }
}

/// The network under `protocol`.
///
/// # Errors
/// Any design or construction error, named by the layer crate that raised it.
pub fn network(protocol: Protocol) -> Result<ClosedLoop, Box<dyn std::error::Error>> {
    let paper = Scenario::paper();
    let exo = Exosystem::new(paper.s.clone(), paper.r.clone())?;
    let mut builder = ClosedLoop::builder(paper.graph.clone(), exo)
        .leaders(paper.leaders.iter().map(|l| Leader::new(l.x0.as_slice())));
    let tanks = CoupledTanks { a1: 0.8, a2: 0.5 };
    for (i, f) in paper.followers.iter().enumerate() {
        // Follower 4 (index 3) is the user's plant; the others are the paper's.
        let [a, b, c] = if i == 3 {
            tanks.matrices()
        } else {
            [f.a.clone(), f.b.clone(), f.c.clone()]
        };
        let d = paboc_regulator::design_follower(&a, &b, &c, &paper.s, &paper.r, &f.q, &f.u)?;
        let mut follower = match (protocol, i == 3) {
            (Protocol::Proposed, custom) => {
                let observer = ResilientObserver::new(paper.s.clone(), f.q_gain)?;
                let controller = ResilientController::builder(
                    d.k.clone(),
                    d.h.clone(),
                    d.pi.clone(),
                    d.p.clone(),
                    b.clone(),
                )
                .alpha(f.alpha)
                .c(f.c_gain)
                // A boundary layer of at least 0.01: with the literal
                // compensator (β_min = 0) the modulated attack drives the law
                // into a stiff sliding mode that the stall probe stops.
                .beta_min(paper.beta_min.max(0.01))
                .build()?;
                let f = if custom {
                    Follower::new(tanks.clone(), observer, controller)
                } else {
                    Follower::new(LtiFollower::new(a, b.clone(), c)?, observer, controller)
                };
                f.mask(RotatingOffset {
                    amplitude: 0.5,
                    sigma: 0.4,
                    omega: 2.0,
                    dim: paper.s.nrows(),
                })
            }
            (Protocol::Standard, custom) => {
                let observer = StandardObserver::new(paper.s.clone(), f.q_gain)?;
                let controller = StandardController::new(d.k.clone(), d.h.clone())?;
                if custom {
                    Follower::new(tanks.clone(), observer, controller)
                } else {
                    Follower::new(LtiFollower::new(a, b.clone(), c)?, observer, controller)
                }
            }
        };
        follower = follower.initial_state(f.x0.as_slice());
        let m = b.ncols();
        let k: Vec<f64> = (0..m)
            .map(|j| if (i + j) % 2 == 0 { 1.5 } else { -1.0 })
            .collect();
        follower = follower.shared_attack(
            Layer::Actuator,
            Arc::new(ModulatedGrowth {
                k,
                kappa: 0.2,
                onset: 8.0,
            }),
        );
        builder = builder.follower(follower);
    }
    Ok(builder.build()?)
}

/// Runs both protocols for 20 s and returns max distance to the hull over
/// [15, 20] s: (proposed, standard).
///
/// # Errors
/// As [`network`], or a run error.
pub fn check() -> Result<(f64, f64), Box<dyn std::error::Error>> {
    let mut out = [0.0; 2];
    for (k, protocol) in [Protocol::Proposed, Protocol::Standard]
        .into_iter()
        .enumerate()
    {
        let model = network(protocol)?;
        assert!(
            !model.uses_fast_path(),
            "a user plant takes the generic path"
        );
        let result = Simulation::new(model, 20.0)
            .protocol(protocol)
            .record_interval(0.05)
            .trajectory(false)
            .run()?;
        let status = &result.summary.status;
        out[k] = result.max_dist(15.0, 20.0).unwrap_or(f64::INFINITY);
        println!(
            "{:>8}: {} ({} steps), max dist to the hull over [15, 20] s = {:.3e}",
            protocol.as_str(),
            status.describe(),
            result.summary.integrator.stats.steps,
            out[k]
        );
    }
    Ok((out[0], out[1]))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let (proposed, standard) = check()?;
    // Containment under the proposed protocol, none under the standard one.
    assert!(proposed < 1.0, "proposed: {proposed}");
    assert!(standard > 10.0 * proposed.max(0.05), "standard: {standard}");
    println!("proposed contains the user's network; standard does not");
    Ok(())
}
