//! [`ClosedLoopBuilder`]: validates the pieces of a network against each other
//! and assembles the [`ClosedLoop`], with its fast path when every follower is
//! built-in.

use std::sync::Arc;

use paboc_graph::SignedDigraph;
use paboc_plant::Exosystem;

use super::agent::{AttackList, ControllerKind, ObserverKind};
use super::{Agent, ClosedLoop, Follower, Layout, Leader, Scratch, SharedAttack, kernel};
use crate::SimError;

/// An agent of the network, by its paper label (followers 1..N, leaders
/// N+1..N+M).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentRef {
    /// Follower i (1-based label).
    Follower(usize),
    /// Leader with label N + r (1-based label).
    Leader(usize),
}

impl std::fmt::Display for AgentRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AgentRef::Follower(i) => write!(f, "follower {i}"),
            AgentRef::Leader(r) => write!(f, "leader {r}"),
        }
    }
}

/// Why a network could not be assembled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum NetworkError {
    /// The graph has a different number of followers or leaders than given.
    #[error("the graph has {expected} {what} but {got} were given")]
    Count {
        /// "followers" or "leaders".
        what: &'static str,
        /// Number in the graph.
        expected: usize,
        /// Number given to the builder.
        got: usize,
    },
    /// A piece of an agent has a dimension that does not fit the others.
    #[error("{agent}: {what} has dimension {got}, expected {expected}")]
    Dimension {
        /// The agent.
        agent: AgentRef,
        /// Which piece and which dimension.
        what: &'static str,
        /// Expected dimension.
        expected: usize,
        /// Dimension found.
        got: usize,
    },
    /// A non-finite initial state.
    #[error("{agent}: initial state has non-finite entry {value} at index {index} (0-based)")]
    NonFiniteInitialState {
        /// The agent.
        agent: AgentRef,
        /// Index.
        index: usize,
        /// The value.
        value: f64,
    },
}

/// Builds a [`ClosedLoop`] from a graph, an exosystem, and one [`Leader`] and
/// one [`Follower`] per agent of the graph, in label order.
///
/// # Example
/// Two followers of a user-defined plant type (a double integrator with a
/// hand-tuned controller) tracking one leader, no masks, no attacks:
/// ```
/// use nalgebra::DMatrix;
/// use paboc_graph::SignedDigraph;
/// use paboc_observer::StandardObserver;
/// use paboc_controller::StandardController;
/// use paboc_plant::{Exosystem, LtiFollower};
/// use paboc_sim::closed_loop::{ClosedLoop, Follower, Leader};
///
/// let graph = SignedDigraph::builder(2, 1).edge(0, 1, -1.0).pin(0, 0, 1.0).build()?;
/// let s = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
/// let exo = Exosystem::new(s.clone(), DMatrix::identity(2, 2))?;
/// // ẋ = −x + u, y = x: the regulator equations give Π = I, Γ = S − A = S + I, so with
/// // K = 0 the controller u = Hζ has H = Γ = S + I.
/// let plant = LtiFollower::new(-DMatrix::identity(2, 2), DMatrix::identity(2, 2), DMatrix::identity(2, 2))?;
/// let ctl = StandardController::new(DMatrix::zeros(2, 2), DMatrix::from_row_slice(2, 2, &[1.0, 1.0, -1.0, 1.0]))?;
/// let follower = Follower::new(plant, StandardObserver::new(s, 1.0)?, ctl);
/// let cl = ClosedLoop::builder(graph, exo)
///     .leader(Leader::new([1.0, 0.0]))
///     .follower(follower.clone().initial_state([0.5, 0.5]))
///     .follower(follower)
///     .build()?;
/// assert_eq!(cl.layout().dim, 2 * 2 + 2 * 2 + 2 + 2 + 2);
/// assert!(cl.uses_fast_path());
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct ClosedLoopBuilder {
    graph: SignedDigraph,
    exo: Exosystem,
    leaders: Vec<Leader>,
    followers: Vec<Follower>,
    parallel: bool,
}

impl ClosedLoopBuilder {
    pub(super) fn new(graph: SignedDigraph, exo: Exosystem) -> ClosedLoopBuilder {
        ClosedLoopBuilder {
            followers: Vec::with_capacity(graph.n_followers()),
            leaders: Vec::with_capacity(graph.n_leaders()),
            graph,
            exo,
            parallel: true,
        }
    }

    /// Adds the next leader (labels N+1, N+2, … in call order).
    #[must_use]
    pub fn leader(mut self, leader: Leader) -> ClosedLoopBuilder {
        self.leaders.push(leader);
        self
    }

    /// Adds leaders in order.
    #[must_use]
    pub fn leaders(mut self, leaders: impl IntoIterator<Item = Leader>) -> ClosedLoopBuilder {
        self.leaders.extend(leaders);
        self
    }

    /// Adds the next follower (labels 1, 2, … in call order).
    #[must_use]
    pub fn follower(mut self, follower: Follower) -> ClosedLoopBuilder {
        self.followers.push(follower);
        self
    }

    /// Adds followers in order.
    #[must_use]
    pub fn followers(mut self, followers: impl IntoIterator<Item = Follower>) -> ClosedLoopBuilder {
        self.followers.extend(followers);
        self
    }

    /// Whether the fast path may use rayon's threads for large networks
    /// (default `true`).
    #[must_use]
    pub fn parallel(mut self, on: bool) -> ClosedLoopBuilder {
        self.parallel = on;
        self
    }

    /// Validates every piece against the graph, the exosystem and each other,
    /// and assembles the closed loop.
    ///
    /// # Errors
    /// [`NetworkError`] (as [`SimError::Network`]) naming the agent and the
    /// piece: counts that differ from the graph's, a plant, observer,
    /// controller, mask or attack whose dimension does not fit, a non-finite
    /// initial state; [`SimError::Study`] when the network is too large for
    /// the fast path's 32-bit offsets.
    pub fn build(self) -> Result<ClosedLoop, SimError> {
        let (n, m) = (self.graph.n_followers(), self.graph.n_leaders());
        if self.followers.len() != n {
            return Err(NetworkError::Count {
                what: "followers",
                expected: n,
                got: self.followers.len(),
            }
            .into());
        }
        if self.leaders.len() != m {
            return Err(NetworkError::Count {
                what: "leaders",
                expected: m,
                got: self.leaders.len(),
            }
            .into());
        }
        let l = self.exo.s().nrows();
        let z = self.exo.r().nrows();
        for (r, leader) in self.leaders.iter().enumerate() {
            let agent = AgentRef::Leader(n + r + 1);
            dim(agent, "initial state", l, leader.x0.len())?;
            finite(agent, &leader.x0)?;
            if let Some(mk) = &leader.mask {
                dim(agent, "mask", l, mk.obj.dim())?;
            }
        }
        let mut max_m = 0;
        for (i, f) in self.followers.iter().enumerate() {
            validate_follower(AgentRef::Follower(i + 1), f, l, z)?;
            max_m = max_m.max(f.plant.n_inputs());
        }

        let orders: Vec<usize> = self.followers.iter().map(|f| f.plant.n_states()).collect();
        let layout = Layout::new(&orders, m, l);
        drop(orders);
        let mut x0 = vec![0.0; layout.dim];
        for (i, f) in self.followers.iter().enumerate() {
            if let Some(v) = &f.x0 {
                x0[layout.x_range(i)].copy_from_slice(v);
            }
        }
        for (r, ld) in self.leaders.iter().enumerate() {
            x0[layout.leader_range(r)].copy_from_slice(&ld.x0);
        }

        let kernel = kernel::Kernel::from_agents(
            &layout,
            &self.exo,
            &self.graph,
            &self.followers,
            &self.leaders,
        )?;
        let (type_of, n_types) = match &kernel {
            Some(k) => (k.type_indices(), k.n_types()),
            None => pointer_types(&self.followers),
        };
        let agents: Vec<Agent> = self
            .followers
            .into_iter()
            .map(|spec| {
                let m = spec.plant.n_inputs();
                let act = combine(&spec.actuator, m);
                let obs = combine(&spec.observer_attacks, l);
                Agent { spec, act, obs, m }
            })
            .collect();
        let mut cl = ClosedLoop {
            scratch: Scratch {
                leaders_sent: vec![0.0; m * l],
                followers_sent: vec![0.0; n * l],
                xi: vec![0.0; l],
                u: vec![0.0; max_m],
                v: vec![0.0; max_m],
                gamma_a: vec![0.0; max_m],
                gamma_o: vec![0.0; l],
            },
            layout,
            graph: self.graph,
            exo: self.exo,
            agents,
            leaders: self.leaders,
            type_of,
            n_types,
            attack_time_cap: f64::INFINITY,
            pattern: std::sync::OnceLock::new(),
            x0,
            kernel,
            fast: true,
            analytic_jacobian: true,
        };
        cl.set_parallel(self.parallel);
        Ok(cl)
    }
}

fn dim(agent: AgentRef, what: &'static str, expected: usize, got: usize) -> Result<(), SimError> {
    if expected == got {
        Ok(())
    } else {
        Err(NetworkError::Dimension {
            agent,
            what,
            expected,
            got,
        }
        .into())
    }
}

fn finite(agent: AgentRef, v: &[f64]) -> Result<(), SimError> {
    match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        Some((index, &value)) => Err(NetworkError::NonFiniteInitialState {
            agent,
            index,
            value,
        }
        .into()),
        None => Ok(()),
    }
}

fn validate_follower(agent: AgentRef, f: &Follower, l: usize, z: usize) -> Result<(), SimError> {
    let d = f.plant.dims();
    dim(agent, "plant output (rows of R)", z, d.outputs)?;
    dim(agent, "observer (order of S)", l, f.observer.dim())?;
    dim(
        agent,
        "controller state (plant states)",
        d.states,
        f.controller.state_dim(),
    )?;
    dim(
        agent,
        "controller input (plant inputs)",
        d.inputs,
        f.controller.input_dim(),
    )?;
    dim(
        agent,
        "controller observer (order of S)",
        l,
        f.controller.observer_dim(),
    )?;
    if let Some(x0) = &f.x0 {
        dim(agent, "initial state", d.states, x0.len())?;
        finite(agent, x0)?;
    }
    if let Some(mk) = &f.mask {
        dim(agent, "mask", l, mk.obj.dim())?;
    }
    for a in &f.actuator {
        dim(
            agent,
            "actuator attack (plant inputs)",
            d.inputs,
            a.obj.dim(),
        )?;
    }
    for a in &f.observer_attacks {
        dim(agent, "observer-layer attack (order of S)", l, a.obj.dim())?;
    }
    Ok(())
}

/// One attack object per layer: the single attack, or their sum.
fn combine(list: &[super::agent::AttackObj], dim: usize) -> Option<SharedAttack> {
    match list {
        [] => None,
        [a] => Some(a.obj.clone()),
        many => Some(Arc::new(AttackList::new(
            many.iter().map(|a| a.obj.clone()).collect(),
            dim,
        ))),
    }
}

/// Types by object identity (plant, observer, controller), in order of first
/// appearance.
fn pointer_types(followers: &[Follower]) -> (Vec<u32>, usize) {
    let mut map = std::collections::HashMap::new();
    let ty = followers
        .iter()
        .map(|f| {
            let key = (
                Arc::as_ptr(&f.plant).cast::<()>() as usize,
                Arc::as_ptr(&f.observer).cast::<()>() as usize,
                Arc::as_ptr(&f.controller).cast::<()>() as usize,
            );
            let next = map.len() as u32;
            *map.entry(key).or_insert(next)
        })
        .collect();
    (ty, map.len())
}

/// Whether every follower is built from the fast path's types, and which
/// protocol they share (`Some(true)`: resilient, `Some(false)`: standard).
pub(super) fn uniform_protocol(followers: &[Follower]) -> Option<bool> {
    let mut resilient = None;
    for f in followers {
        f.lti.as_ref()?;
        let r = match (&f.observer_kind, &f.controller_kind) {
            (ObserverKind::Resilient(_), ControllerKind::Resilient(_)) => true,
            (ObserverKind::Standard(_), ControllerKind::Standard(_)) => false,
            _ => return None,
        };
        if *resilient.get_or_insert(r) != r {
            return None;
        }
    }
    resilient
}
