//! From a validated [`Scenario`] to a [`ClosedLoop`]: the one place where the
//! scenario's data become layer objects (plants, observers, controllers,
//! masks, attacks) handed to [`ClosedLoop::builder`].
//!
//! Followers whose data agree bit for bit (A, B, C, the design K, H, Π, P and
//! the gains q, α, c) share one set of layer objects, so a generated network
//! of 10⁵ followers of three plant types holds three of each.

use std::sync::Arc;

use paboc_controller::{ResilientController, StandardController};
use paboc_observer::{FollowerMask, LeaderMask, ResilientObserver, StandardObserver};
use paboc_plant::{AttackSignal, AttackSum, Exosystem, LtiFollower};
use paboc_regulator::FollowerDesign;

use super::{AttackLayer, AttackParams, Protocol, Scenario};
use crate::SimError;
use crate::closed_loop::{ClosedLoop, ClosedLoopBuilder, Dedup, Follower, Layer, Leader};

/// Builds the `paboc_plant` signal of one validated attack entry.
///
/// # Errors
/// [`SimError::Plant`] if the plant crate rejects the parameters.
pub fn attack_signal(p: &AttackParams, horizon: f64) -> Result<AttackSignal, SimError> {
    use paboc_plant::{
        BoundedDerivative, ConstantBias, EuFdi, Polynomial, Ramp, RandomWalk, SignSwitch, Sinusoid,
        SuperExponential, TimeOrigin, Window,
    };
    let (onset, end) = p.window();
    let w = Window::new(onset, end)?;
    Ok(match p {
        AttackParams::Exponential {
            k,
            kappa,
            from_onset,
            ..
        } => {
            let origin = if *from_onset {
                TimeOrigin::Onset
            } else {
                TimeOrigin::Absolute
            };
            EuFdi::new(k.clone(), kappa.clone(), w)?
                .with_time_origin(origin)
                .into()
        }
        AttackParams::Constant { value, .. } => ConstantBias::new(value.clone(), w)?.into(),
        AttackParams::Ramp { slope, .. } => Ramp::new(slope.clone(), w)?.into(),
        AttackParams::Polynomial { coefficients, .. } => {
            Polynomial::new(coefficients.clone(), w)?.into()
        }
        AttackParams::Sinusoid {
            amplitude,
            omega,
            phase,
            ..
        } => Sinusoid::new(amplitude.clone(), omega.clone(), phase.clone(), w)?.into(),
        AttackParams::BoundedDerivative {
            amplitude,
            omega,
            bound,
            ..
        } => BoundedDerivative::new(amplitude.clone(), omega.clone(), *bound, w)?.into(),
        AttackParams::RandomWalk {
            sigma, seed, step, ..
        } => {
            // The walk is precomputed up to its end or the run's horizon and held after.
            let h = if end.is_some() {
                None
            } else {
                Some(horizon.max(onset + *step))
            };
            RandomWalk::new(sigma.clone(), *step, h, *seed, w)?.into()
        }
        AttackParams::SuperExponential { k, rate, .. } => {
            SuperExponential::new(k.clone(), rate.clone(), w)?.into()
        }
        AttackParams::SignSwitching {
            k, kappa, period, ..
        } => {
            let inner: AttackSignal = EuFdi::new(k.clone(), kappa.clone(), w)?.into();
            SignSwitch::new(inner, *period, 0.5, w)?.into()
        }
    })
}

impl Scenario {
    /// The closed loop of this scenario under `protocol`: each distinct
    /// follower plant (A, B, C, Q, U equal bit for bit) is designed once
    /// ([`paboc_regulator::design_follower`]) and no per-follower design is
    /// kept.
    ///
    /// # Errors
    /// [`SimError::Design`] naming the first follower whose design failed;
    /// then as [`Scenario::closed_loop_with_designs`].
    pub fn closed_loop(&self, protocol: Protocol) -> Result<ClosedLoop, SimError> {
        let mut dedup = Dedup::default();
        let mut distinct: Vec<FollowerDesign> = Vec::new();
        let mut index: Vec<u32> = Vec::with_capacity(self.n_followers());
        for f in &self.followers {
            let (t, new) = dedup.index(&[&f.a, &f.b, &f.c, &f.q, &f.u], &[]);
            if new {
                let d = paboc_regulator::design_follower(
                    &f.a, &f.b, &f.c, &self.s, &self.r, &f.q, &f.u,
                )
                .map_err(|source| SimError::Design {
                    follower: f.id,
                    source,
                })?;
                distinct.push(d);
            }
            index.push(t);
        }
        drop(dedup);
        self.builder(|i| &distinct[index[i] as usize], protocol)?
            .build()
    }

    /// The closed loop of this scenario under `protocol` from the
    /// per-follower designs (one per follower, in label order, e.g. from
    /// [`crate::design::design_all`]).
    ///
    /// # Errors
    /// [`SimError::Study`] when the number of designs is not the number of
    /// followers; any error of the layer crates' constructors; then as
    /// [`ClosedLoopBuilder::build`].
    pub fn closed_loop_with_designs(
        &self,
        designs: &[FollowerDesign],
        protocol: Protocol,
    ) -> Result<ClosedLoop, SimError> {
        if designs.len() != self.n_followers() {
            return Err(SimError::Study {
                study: "closed loop",
                message: format!(
                    "{} designs for {} followers (one per follower, in label order)",
                    designs.len(),
                    self.n_followers()
                ),
            });
        }
        let mut model = self.builder(|i| &designs[i], protocol)?.build()?;
        model.set_analytic_jacobian(self.integrator.analytic_jacobian);
        Ok(model)
    }

    /// The builder filled with this scenario's network under `protocol`: a
    /// starting point for variations (replace a follower, add an attack)
    /// before [`ClosedLoopBuilder::build`].
    ///
    /// # Errors
    /// Any error of the layer crates' constructors (named by follower).
    pub fn builder<'d>(
        &self,
        design_of: impl Fn(usize) -> &'d FollowerDesign,
        protocol: Protocol,
    ) -> Result<ClosedLoopBuilder, SimError> {
        let exo = Exosystem::new(self.s.clone(), self.r.clone())?;
        let proposed = protocol == Protocol::Proposed;
        let leader_mask = match (&self.leader_mask, proposed) {
            (Some(mk), true) => Some(Arc::new(LeaderMask::new(
                mk.phi,
                mk.sigma,
                mk.delta.unwrap_or(1.0),
                mk.offset.clone(),
            )?)),
            _ => None,
        };
        let follower_mask = match (&self.follower_mask, proposed) {
            (Some(mk), true) => Some(Arc::new(FollowerMask::new(
                mk.phi,
                mk.sigma,
                mk.offset.clone(),
            )?)),
            _ => None,
        };
        // Per-agent masks of the kinds other than `paper` (docs/privacy.md).
        let agent_masks = if proposed { self.agent_masks()? } else { None };
        let leaders = self.leaders.iter().enumerate().map(|(r, ld)| {
            let leader = Leader::new(ld.x0.as_slice());
            match (&leader_mask, &agent_masks) {
                (Some(mk), _) => leader.shared_mask(mk.clone()),
                (None, Some((lm, _))) => leader.dyn_mask(lm[r].clone()),
                (None, None) => leader,
            }
        });
        let mut builder = ClosedLoop::builder(self.graph.clone(), exo).leaders(leaders);

        // Layer objects once per distinct follower type, shared.
        let mut dedup = Dedup::default();
        let mut types: Vec<Follower> = Vec::new();
        let (ptr, idx) = attacks_by_follower(self);
        for (i, f) in self.followers.iter().enumerate() {
            let d = design_of(i);
            let (t, new) = dedup.index(
                &[&f.a, &f.b, &f.c, &d.k, &d.h, &d.pi, &d.p],
                &[f.q_gain, f.alpha, f.c_gain],
            );
            if new {
                let plant = Arc::new(LtiFollower::new(f.a.clone(), f.b.clone(), f.c.clone())?);
                types.push(if proposed {
                    Follower::shared(
                        plant,
                        Arc::new(ResilientObserver::new(self.s.clone(), f.q_gain)?),
                        Arc::new(
                            ResilientController::builder(
                                d.k.clone(),
                                d.h.clone(),
                                d.pi.clone(),
                                d.p.clone(),
                                f.b.clone(),
                            )
                            .alpha(f.alpha)
                            .c(f.c_gain)
                            .beta_min(self.beta_min)
                            .build()?,
                        ),
                    )
                } else {
                    Follower::shared(
                        plant,
                        Arc::new(StandardObserver::new(self.s.clone(), f.q_gain)?),
                        Arc::new(StandardController::new(d.k.clone(), d.h.clone())?),
                    )
                });
            }
            let mut follower = types[t as usize].clone().initial_state(f.x0.as_slice());
            if let Some(mk) = &follower_mask {
                follower = follower.shared_mask(mk.clone());
            } else if let Some((_, fm)) = &agent_masks {
                follower = follower.dyn_mask(fm[i].clone());
            }
            for (layer, to) in [
                (AttackLayer::Actuator, Layer::Actuator),
                (AttackLayer::Observer, Layer::Observer),
            ] {
                let entries: Vec<&AttackParams> = idx[ptr[i]..ptr[i + 1]]
                    .iter()
                    .map(|&k| &self.attacks[k])
                    .filter(|a| a.layer == layer)
                    .map(|a| &a.signal)
                    .collect();
                let horizon = self.simulation.t_end;
                match entries.as_slice() {
                    [] => {}
                    [a] => follower = follower.attack(to, attack_signal(a, horizon)?),
                    many => {
                        let parts = many
                            .iter()
                            .map(|a| attack_signal(a, horizon))
                            .collect::<Result<Vec<_>, _>>()?;
                        follower = follower.attack(to, AttackSignal::Sum(AttackSum::new(parts)?));
                    }
                }
            }
            builder = builder.follower(follower);
        }
        Ok(builder)
    }
}

/// Indices of the attack entries of each follower, in scenario order (CSR:
/// entries of follower i at `idx[ptr[i]..ptr[i + 1]]`).
fn attacks_by_follower(scenario: &Scenario) -> (Vec<usize>, Vec<usize>) {
    let n = scenario.n_followers();
    let mut ptr = vec![0usize; n + 1];
    for a in &scenario.attacks {
        if a.follower < n {
            ptr[a.follower + 1] += 1;
        }
    }
    for i in 0..n {
        ptr[i + 1] += ptr[i];
    }
    let mut fill = ptr.clone();
    let mut idx = vec![0usize; ptr[n]];
    for (k, a) in scenario.attacks.iter().enumerate() {
        if a.follower < n {
            idx[fill[a.follower]] = k;
            fill[a.follower] += 1;
        }
    }
    (ptr, idx)
}

impl AttackParams {
    /// The attack's window (onset, end).
    #[must_use]
    pub fn window(&self) -> (f64, Option<f64>) {
        match self {
            AttackParams::Exponential { onset, end, .. }
            | AttackParams::Constant { onset, end, .. }
            | AttackParams::Ramp { onset, end, .. }
            | AttackParams::Polynomial { onset, end, .. }
            | AttackParams::Sinusoid { onset, end, .. }
            | AttackParams::BoundedDerivative { onset, end, .. }
            | AttackParams::RandomWalk { onset, end, .. }
            | AttackParams::SuperExponential { onset, end, .. }
            | AttackParams::SignSwitching { onset, end, .. } => (*onset, *end),
        }
    }
}
