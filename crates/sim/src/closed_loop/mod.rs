//! The assembled closed loop of the paper's Section III: leaders, masked
//! transmissions, observers, controllers and attacked plants in one flat state,
//! built from the layer crates' traits.
//!
//! Right-hand side, per evaluation (allocation-free), for follower i with
//! plant ẋᵢ = fᵢ(t, xᵢ, ·), yᵢ = gᵢ(xᵢ) ([`paboc_plant::Dynamics`]), observer
//! ([`paboc_observer::DistributedObserver`]), controller
//! ([`paboc_controller::FollowerController`]), masks h ([`paboc_observer::Mask`])
//! and attacks γ ([`paboc_plant::Attack`]):
//!
//! ```text
//! leaders      ẋ_r = S x_r                                   (exosystem, eq. 1)
//! sent data    x̆_r = hˡ_r(t, x_r),  ζ̆_j = hᶠ_j(t, ζ_j; ϑ_j)  (identity when unmasked)
//! error        ξ̆ᵢ = Σ_j a_ij ζ̆_j − d̄ᵢζᵢ + Σ_r (g_ir x̆_r − |g_ir| ζᵢ)   (eqs. 18, 21)
//! observer     (ζ̇ᵢ, ϑ̇ᵢ) = observerᵢ(ζᵢ, ϑᵢ, ξ̆ᵢ, γᴼᴸᵢ(t))
//!              proposed: ζ̇ᵢ = Sζᵢ + exp(ϑᵢ)ξ̆ᵢ + γᴼᴸᵢ, ϑ̇ᵢ = qᵢ‖ξ̆ᵢ‖²
//!              standard (eq. 31): ζ̇ᵢ = Sζᵢ + ϑᵢξᵢ + γᴼᴸᵢ, ϑ̇ᵢ = qᵢ‖ξᵢ‖²
//! controller   (uᵢ, ρ̂̇ᵢ) = controllerᵢ(t, xᵢ, ζᵢ, ρ̂ᵢ)
//!              proposed: uᵢ = Kᵢxᵢ + Hᵢζᵢ − γ̂ᵢ, ρ̂̇ᵢ = αᵢ‖εᵢᵀPᵢBᵢ‖
//!              standard: uᵢ = Kᵢxᵢ + Hᵢζᵢ
//! plant        ẋᵢ = fᵢ(t, xᵢ, uᵢ + γᵃᵢ(t))                  (LTI: Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ), eq. 2)
//! ```
//!
//! The masked transmissions are computed once per evaluation into flat
//! buffers, not once per receiving neighbour.
//!
//! # Building a closed loop
//! [`ClosedLoop::builder`] takes the signed digraph and the exosystem, then
//! one [`Leader`] per leader and one [`Follower`] per follower, in label order:
//! any plant, observer, controller, mask and attack implementing the traits.
//! A scenario file is one way of filling the builder
//! ([`crate::scenario::Scenario::closed_loop`]).
//!
//! # Fast path
//! When every follower is built from the built-in types (an [`LtiFollower`]
//! plant with either the resilient or the standard observer and controller,
//! the same S as the exosystem, one leader mask and one follower mask shared
//! by value across senders, or none), [`ClosedLoopBuilder::build`] also
//! assembles a fused kernel that evaluates the same equations in one pass over
//! flat row-major matrices with every t-only quantity cached
//! ([`ClosedLoop::uses_fast_path`]); it agrees with the trait path to
//! rounding (`tests/kernel.rs`, `tests/builder.rs`: the right-hand sides to
//! 1e-12 relative at sampled states, a fixed-step run's metrics to 1e-10; an
//! adaptive run only to the integrator's error, since a last-bit difference
//! can change the step sequence). A derivative that comes
//! out non-finite on the fast path is recomputed through the traits, which
//! report a typed error. User attacks of any type stay on the fast path.
//! The fast path also gives the stiff integrators the loop's analytic
//! Jacobian ∂f/∂y ([`OdeSystem::jacobian`], derived in
//! `kernel/jacobian.rs`, checked against central differences in
//! `tests/jacobian.rs`); a loop with user-defined layers, or one built with
//! [`ClosedLoop::set_analytic_jacobian`]`(false)`, gets coloured finite
//! differences on its sparsity pattern instead.
//!
//! [`LtiFollower`]: paboc_plant::LtiFollower

use paboc_graph::SignedDigraph;
use paboc_plant::Exosystem;

mod agent;
mod builder;
mod generic;
mod kernel;
mod pattern;

pub use agent::{
    Follower, Layer, Leader, SharedAttack, SharedController, SharedDynamics, SharedMask,
    SharedObserver,
};
pub use builder::{AgentRef, ClosedLoopBuilder, NetworkError};
pub(crate) use kernel::Dedup;

use crate::SimError;
use crate::integrate::{OdeSystem, SparsityPattern};
use crate::scenario::{Protocol, Scenario};
use paboc_regulator::FollowerDesign;

/// Where each piece of the closed loop lives in the flat state vector.
///
/// Blocks, in order: plant states x₁…x_N (nᵢ each), observer states ζ₁…ζ_N
/// (l each), adaptive gains ϑ₁…ϑ_N, compensator states ρ̂₁…ρ̂_N, leader
/// states x_{N+1}…x_{N+M} (l each).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Layout {
    /// N.
    pub n_followers: usize,
    /// M.
    pub n_leaders: usize,
    /// l (exosystem order).
    pub l: usize,
    /// Offset of xᵢ, length N + 1 (the last entry is the end of the block).
    pub x: Vec<usize>,
    /// Offset of ζ₁ (ζᵢ at `zeta + i·l`).
    pub zeta: usize,
    /// Offset of ϑ₁.
    pub theta: usize,
    /// Offset of ρ̂₁.
    pub rho: usize,
    /// Offset of the first leader state.
    pub leaders: usize,
    /// Total dimension.
    pub dim: usize,
}

impl Layout {
    /// Lays out N followers with the given plant orders, M leaders of order l.
    #[must_use]
    pub fn new(plant_orders: &[usize], n_leaders: usize, l: usize) -> Layout {
        let n = plant_orders.len();
        let mut x = Vec::with_capacity(n + 1);
        let mut off = 0;
        for &ni in plant_orders {
            x.push(off);
            off += ni;
        }
        x.push(off);
        let zeta = off;
        let theta = zeta + n * l;
        let rho = theta + n;
        let leaders = rho + n;
        let dim = leaders + n_leaders * l;
        Layout {
            n_followers: n,
            n_leaders,
            l,
            x,
            zeta,
            theta,
            rho,
            leaders,
            dim,
        }
    }

    /// Range of xᵢ.
    #[must_use]
    pub fn x_range(&self, i: usize) -> std::ops::Range<usize> {
        self.x[i]..self.x[i + 1]
    }

    /// Range of ζᵢ.
    #[must_use]
    pub fn zeta_range(&self, i: usize) -> std::ops::Range<usize> {
        self.zeta + i * self.l..self.zeta + (i + 1) * self.l
    }

    /// Range of all ζ.
    #[must_use]
    pub fn zeta_block(&self) -> std::ops::Range<usize> {
        self.zeta..self.theta
    }

    /// Range of all ϑ.
    #[must_use]
    pub fn theta_block(&self) -> std::ops::Range<usize> {
        self.theta..self.rho
    }

    /// Range of x_r (leader r, 0-based).
    #[must_use]
    pub fn leader_range(&self, r: usize) -> std::ops::Range<usize> {
        self.leaders + r * self.l..self.leaders + (r + 1) * self.l
    }

    /// Range of all leader states.
    #[must_use]
    pub fn leader_block(&self) -> std::ops::Range<usize> {
        self.leaders..self.dim
    }
}

/// Per-follower run-time data of the trait path.
#[derive(Clone)]
struct Agent {
    spec: Follower,
    /// The actuator and observer-layer attacks, summed when several.
    act: Option<SharedAttack>,
    obs: Option<SharedAttack>,
    /// mᵢ.
    m: usize,
}

/// Scratch of the trait path, sized once.
#[derive(Debug, Clone, Default)]
struct Scratch {
    leaders_sent: Vec<f64>,
    followers_sent: Vec<f64>,
    xi: Vec<f64>,
    u: Vec<f64>,
    v: Vec<f64>,
    gamma_a: Vec<f64>,
    gamma_o: Vec<f64>,
}

/// The closed loop of one network under its protocol, ready to integrate
/// ([`OdeSystem`]).
///
/// Build it with [`ClosedLoop::builder`] (any layer objects) or from a
/// scenario ([`Scenario::closed_loop`]).
#[derive(Clone)]
pub struct ClosedLoop {
    layout: Layout,
    graph: SignedDigraph,
    exo: Exosystem,
    agents: Vec<Agent>,
    leaders: Vec<Leader>,
    /// Distinct follower types: the index of follower i's type.
    type_of: Vec<u32>,
    n_types: usize,
    /// Attacks are evaluated at min(t, attack_time_cap): lets a driver
    /// integrate up to a switching time with the left limit of the signal.
    attack_time_cap: f64,
    /// Jacobian sparsity pattern, built on the first [`OdeSystem::sparsity`]
    /// call (only the stiff solvers ask; ≈ 8 entries per state).
    pattern: std::sync::OnceLock<SparsityPattern>,
    scratch: Scratch,
    x0: Vec<f64>,
    /// The fused kernel (fast path), when every follower is built-in.
    kernel: Option<kernel::Kernel>,
    /// Whether [`OdeSystem::rhs`] uses the kernel when there is one.
    fast: bool,
    /// Whether [`OdeSystem::jacobian`] offers the kernel's analytic Jacobian.
    analytic_jacobian: bool,
}

impl std::fmt::Debug for ClosedLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClosedLoop")
            .field("layout", &self.layout)
            .field("n_follower_types", &self.n_types)
            .field("fast_path", &self.uses_fast_path())
            .finish_non_exhaustive()
    }
}

impl ClosedLoop {
    /// A builder for a closed loop on `graph` whose leaders follow `exosystem`
    /// (ẋ_r = S x_r, y_r = R x_r).
    #[must_use]
    pub fn builder(graph: SignedDigraph, exosystem: Exosystem) -> ClosedLoopBuilder {
        ClosedLoopBuilder::new(graph, exosystem)
    }

    /// The closed loop of a validated scenario under `protocol`, from the
    /// per-follower designs (from [`crate::design::design_all`]); see
    /// [`Scenario::closed_loop_with_designs`].
    ///
    /// # Errors
    /// As [`Scenario::closed_loop_with_designs`].
    pub fn new(
        scenario: &Scenario,
        designs: &[FollowerDesign],
        protocol: Protocol,
    ) -> Result<ClosedLoop, SimError> {
        scenario.closed_loop_with_designs(designs, protocol)
    }

    /// Designs and assembles in one go, one design per distinct plant; see
    /// [`Scenario::closed_loop`].
    ///
    /// # Errors
    /// As [`Scenario::closed_loop`].
    pub fn from_scenario(scenario: &Scenario, protocol: Protocol) -> Result<ClosedLoop, SimError> {
        scenario.closed_loop(protocol)
    }

    /// Number of distinct follower types (followers sharing layer objects, or
    /// on the fast path kernel matrices, because their data agree bit for bit).
    #[must_use]
    pub fn n_follower_types(&self) -> usize {
        self.n_types
    }

    /// The type index of follower i (0-based, < [`ClosedLoop::n_follower_types`]);
    /// types are numbered in order of first appearance.
    #[must_use]
    pub fn follower_type(&self, i: usize) -> usize {
        self.type_of[i] as usize
    }

    /// Whether [`OdeSystem::rhs`] takes the fused fast path (every follower
    /// built-in, and not switched off with [`ClosedLoop::set_fast_path`]).
    #[must_use]
    pub fn uses_fast_path(&self) -> bool {
        self.fast && self.kernel.is_some()
    }

    /// Switches the fast path off (`false`: every evaluation goes through the
    /// layer traits) or back on where available.
    pub fn set_fast_path(&mut self, on: bool) {
        self.fast = on;
    }

    /// Whether [`OdeSystem::jacobian`] returns the analytic ∂f/∂y of the fast
    /// path (default `true`; `false`: the stiff solvers difference the RHS on
    /// the sparsity pattern, as they do for a loop with user-defined layers).
    pub fn set_analytic_jacobian(&mut self, on: bool) {
        self.analytic_jacobian = on;
    }

    /// Whether [`OdeSystem::jacobian`] has an analytic Jacobian to offer
    /// (fast path on and not switched off with
    /// [`ClosedLoop::set_analytic_jacobian`]).
    #[must_use]
    pub fn has_analytic_jacobian(&self) -> bool {
        self.analytic_jacobian && self.uses_fast_path()
    }

    /// Estimated bytes one fast-path [`OdeSystem::rhs`] call at a new t reads
    /// and writes (a lower bound on the memory traffic, so
    /// `bytes / bandwidth` is a lower bound on the time); `0` without a fast
    /// path.
    #[must_use]
    pub fn rhs_traffic_bytes(&self) -> usize {
        self.kernel
            .as_ref()
            .map_or(0, |k| k.traffic_bytes(&self.graph))
    }

    /// The state layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The initial state: xᵢ(0) and x_r(0), ζ, ϑ, ρ̂ zero.
    #[must_use]
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }

    /// Whether the fast path spreads its per-follower loop over rayon's
    /// threads (default `true`; only used from 4096 followers on).
    pub fn set_parallel(&mut self, on: bool) {
        if let Some(k) = &mut self.kernel {
            k.parallel = on;
        }
    }

    /// Attacks are evaluated at min(t, cap) (the left limit at a switching time
    /// when `cap` is the time just below it). `f64::INFINITY` disables it.
    pub fn set_attack_time_cap(&mut self, cap: f64) {
        self.attack_time_cap = cap;
        if let Some(k) = &mut self.kernel {
            k.invalidate();
        }
    }

    /// The first time strictly after `t` at which an attack may jump
    /// (onsets, ends, sign switches: [`Attack::next_breakpoint`] of every
    /// attack), `None` if there is none.
    #[must_use]
    pub fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.agents
            .iter()
            .flat_map(|a| [a.act.as_ref(), a.obs.as_ref()])
            .flatten()
            .filter_map(|a| a.next_breakpoint(t))
            .filter(|&b| b > t)
            .min_by(f64::total_cmp)
    }

    /// The data the agents transmit at (t, y): leaders' (masked) states, M×l,
    /// and followers' (masked) ζ, N×l, into the given buffers.
    ///
    /// # Errors
    /// A mask error (dimension, non-finite value).
    pub fn transmissions(
        &self,
        t: f64,
        y: &[f64],
        leaders_sent: &mut [f64],
        followers_sent: &mut [f64],
    ) -> Result<(), SimError> {
        generic::transmissions(self, t, y, leaders_sent, followers_sent)
    }

    /// The graph.
    #[must_use]
    pub fn graph(&self) -> &SignedDigraph {
        &self.graph
    }

    /// The exosystem.
    #[must_use]
    pub fn exosystem(&self) -> &Exosystem {
        &self.exo
    }

    /// Follower i (0-based) as built.
    #[must_use]
    pub fn follower(&self, i: usize) -> &Follower {
        &self.agents[i].spec
    }

    /// Leader r (0-based) as built.
    #[must_use]
    pub fn leader(&self, r: usize) -> &Leader {
        &self.leaders[r]
    }

    /// Number of inputs mᵢ of follower i.
    #[must_use]
    pub fn n_inputs(&self, i: usize) -> usize {
        self.agents[i].m
    }

    /// The output dimension (rows of R; every plant's output has it).
    #[must_use]
    pub fn output_dim(&self) -> usize {
        self.exo.r().nrows()
    }

    /// yᵢ = gᵢ(xᵢ) of follower i at the state `y` into `out` (length
    /// [`ClosedLoop::output_dim`]).
    pub fn output(&self, i: usize, y: &[f64], out: &mut [f64]) {
        self.agents[i]
            .spec
            .plant
            .output(&y[self.layout.x_range(i)], out);
    }

    /// Evaluates the control input uᵢ at (t, y) into `u` (length mᵢ); for
    /// recording. Returns ρ̂̇ᵢ.
    ///
    /// # Errors
    /// A controller error.
    pub fn control_of(&self, i: usize, t: f64, y: &[f64], u: &mut [f64]) -> Result<f64, SimError> {
        let lay = &self.layout;
        Ok(self.agents[i].spec.controller.control(
            t,
            &y[lay.x_range(i)],
            &y[lay.zeta_range(i)],
            y[lay.rho + i],
            u,
        )?)
    }

    /// The compensator's estimate γ̂ᵢ of follower i at (t, y) into `out`
    /// (length mᵢ): the term its controller subtracts from the nominal input
    /// (zeros for a controller without compensator); for recording.
    ///
    /// # Errors
    /// A controller error.
    pub fn compensation_of(
        &self,
        i: usize,
        t: f64,
        y: &[f64],
        out: &mut [f64],
    ) -> Result<(), SimError> {
        let lay = &self.layout;
        Ok(self.agents[i].spec.controller.compensation_estimate(
            t,
            &y[lay.x_range(i)],
            &y[lay.zeta_range(i)],
            y[lay.rho + i],
            out,
        )?)
    }

    /// The attacks on follower i at t: γᵃᵢ(t) into `actuator` (length mᵢ)
    /// and γᴼᴸᵢ(t) into `observer` (length l); zeros where unattacked. The
    /// time is capped as in the right-hand side.
    pub fn attack_values(&self, i: usize, t: f64, actuator: &mut [f64], observer: &mut [f64]) {
        let ta = t.min(self.attack_time_cap);
        let a = &self.agents[i];
        for (att, out) in [(&a.act, actuator), (&a.obs, observer)] {
            match att {
                Some(att) => att.eval(ta, out),
                None => out.fill(0.0),
            }
        }
    }

    /// The right-hand side through the layer traits (typed errors on
    /// non-finite values); [`OdeSystem::rhs`] computes the same values on the
    /// fast path when there is one and falls back to this when some
    /// derivative is not finite.
    ///
    /// # Errors
    /// Any layer crate's error (non-finite input, exp overflow), naming the
    /// follower.
    pub fn rhs_checked(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        generic::rhs(self, t, y, dy)
    }
}

impl OdeSystem for ClosedLoop {
    type Error = SimError;

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        ClosedLoop::next_breakpoint(self, t)
    }

    /// Attacks are evaluated at their left limit at the segment's end (the
    /// next breakpoint), so no evaluation inside the segment sees the jump.
    fn begin_segment(&mut self, t: f64, _y: &[f64]) {
        let cap = ClosedLoop::next_breakpoint(self, t).map_or(f64::INFINITY, f64::next_down);
        self.set_attack_time_cap(cap);
    }

    fn dim(&self) -> usize {
        self.layout.dim
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        if self.fast
            && let Some(k) = &mut self.kernel
        {
            let t_attack = t.min(self.attack_time_cap);
            if k.rhs(&self.graph, t, t_attack, y, dy) {
                return Ok(());
            }
        }
        self.rhs_checked(t, y, dy)
    }

    /// The fast path's analytic ∂f/∂y (`closed_loop/kernel/jacobian.rs`);
    /// `None` (finite differences) without a fast path, when switched off,
    /// or when some entry is not finite at `(t, y)`.
    fn jacobian(
        &mut self,
        t: f64,
        y: &[f64],
        jac: &mut crate::integrate::Jacobian,
    ) -> Option<Result<(), SimError>> {
        if !self.has_analytic_jacobian() {
            return None;
        }
        let t_attack = t.min(self.attack_time_cap);
        let k = self.kernel.as_mut()?;
        if k.jacobian(&self.graph, t, t_attack, y, jac) {
            Some(Ok(()))
        } else {
            jac.fill_zero();
            None
        }
    }

    fn sparsity(&self) -> Option<&SparsityPattern> {
        Some(
            self.pattern
                .get_or_init(|| pattern::jacobian_pattern(&self.layout, &self.graph)),
        )
    }
}
