//! The assembled closed loop of the paper's Section III: leaders, masked
//! transmissions, observers, controllers and attacked plants in one flat state.
//!
//! Right-hand side, per evaluation (allocation-free):
//!
//! ```text
//! leaders      ẋ_r = S x_r                                   (exosystem)
//! sent data    x̆_r = hˡ(t, x_r),  ζ̆_j = hᶠ(t, ζ_j; ϑ_j)      (proposed; identity for standard)
//! error        ξ̆ᵢ = Σ_j a_ij ζ̆_j − d̄ᵢζᵢ + Σ_r (g_ir x̆_r − |g_ir| ζᵢ)   (eqs. 18, 21)
//! observer     ζ̇ᵢ = Sζᵢ + exp(ϑᵢ)ξ̆ᵢ + γᴼᴸᵢ,  ϑ̇ᵢ = qᵢ ξ̆ᵢᵀξ̆ᵢ        (proposed)
//!              ζ̇ᵢ = Sζᵢ + ϑᵢξᵢ + γᴼᴸᵢ,       ϑ̇ᵢ = qᵢ ξᵢᵀξᵢ          (standard, eq. 31)
//! controller   uᵢ = Kᵢxᵢ + Hᵢζᵢ − γ̂ᵢ,  ρ̂̇ᵢ = αᵢ‖εᵢᵀPᵢBᵢ‖           (proposed)
//!              uᵢ = Kᵢxᵢ + Hᵢζᵢ                                    (standard)
//! plant        ẋᵢ = Aᵢxᵢ + Bᵢ(uᵢ + γᵃᵢ)
//! ```
//!
//! The masked transmissions are computed once per evaluation into flat
//! buffers, not once per receiving neighbour.

use nalgebra::DMatrix;
use paboc_controller::{FollowerController, ResilientController, StandardController};
use paboc_graph::SignedDigraph;
use paboc_observer::{
    DistributedObserver, FollowerMask, LeaderMask, ResilientObserver, StandardObserver,
    containment_error, mask_all,
};
use paboc_plant::{AttackSignal, AttackSum, Exosystem, LtiFollower};
use paboc_regulator::FollowerDesign;

mod kernel;
mod pattern;

use crate::SimError;
use crate::integrate::{OdeSystem, SparsityPattern};
use crate::scenario::{AttackLayer, AttackParams, Protocol, Scenario};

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

/// The observer of one follower, by protocol.
#[derive(Debug, Clone)]
enum Observer {
    Resilient(ResilientObserver),
    Standard(StandardObserver),
}

/// The controller of one follower, by protocol.
#[derive(Debug, Clone)]
enum Controller {
    Resilient(Box<ResilientController>),
    Standard(StandardController),
}

/// The layer objects of one distinct follower type (shared by every
/// follower whose plant, design and gains agree bit for bit).
#[derive(Debug, Clone)]
struct AgentType {
    plant: LtiFollower,
    observer: Observer,
    controller: Controller,
}

/// The closed loop of one scenario under one protocol, ready to integrate.
///
/// Followers with identical data (A, B, C, K, H, Π, P, qᵢ, αᵢ, cᵢ, compared
/// bit for bit) share one set of layer objects and one block of kernel
/// matrices ([`ClosedLoop::n_follower_types`]); per follower only a type
/// index, offsets and its attack parameters are kept.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    protocol: Protocol,
    layout: Layout,
    graph: SignedDigraph,
    exo: Exosystem,
    /// Distinct follower types (the per-follower index is `kernel.foll[i].ty`).
    types: Vec<AgentType>,
    leader_mask: Option<LeaderMask>,
    follower_mask: Option<FollowerMask>,
    /// Attacks are evaluated at min(t, attack_time_cap): lets the driver
    /// integrate up to a switching time with the left limit of the signal.
    attack_time_cap: f64,
    /// Jacobian sparsity pattern, built on the first [`OdeSystem::sparsity`]
    /// call (only the stiff solvers ask; ≈ 8 entries per state).
    pattern: std::sync::OnceLock<SparsityPattern>,
    // Scratch, sized once.
    leaders_sent: Vec<f64>,
    xi: Vec<f64>,
    u: Vec<f64>,
    gamma_a: Vec<f64>,
    gamma_o: Vec<f64>,
    x0: Vec<f64>,
    /// The fused, cached right-hand side (the checked per-layer path is the
    /// fallback); it also owns the type index and the attack table.
    kernel: kernel::Kernel,
}

/// Indices of the attack entries of each follower, in scenario order.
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

impl ClosedLoop {
    /// Assembles the closed loop from a validated scenario and the per-follower
    /// designs (from [`crate::design::design_all`]).
    ///
    /// # Errors
    /// Any error of the layer crates' builders (named by follower).
    pub fn new(
        scenario: &Scenario,
        designs: &[FollowerDesign],
        protocol: Protocol,
    ) -> Result<ClosedLoop, SimError> {
        if designs.len() != scenario.n_followers() {
            return Err(SimError::Study {
                study: "closed loop",
                message: format!(
                    "{} designs for {} followers (one per follower, in label order)",
                    designs.len(),
                    scenario.n_followers()
                ),
            });
        }
        Self::build(scenario, |i| &designs[i], protocol)
    }

    /// Designs and assembles in one go: the same loop as
    /// `ClosedLoop::new(scenario, &design_all(scenario)?, protocol)`, but each
    /// distinct follower plant (A, B, C, Q, U equal bit for bit) is designed
    /// once and no per-follower design is kept (for large generated scenarios:
    /// 3 Riccati solves instead of 10⁵, and ≈ 0.6 KB less per follower).
    ///
    /// # Errors
    /// [`SimError::Design`] naming the first follower whose design failed, as
    /// [`crate::design::design_all`]; then as [`ClosedLoop::new`].
    pub fn from_scenario(scenario: &Scenario, protocol: Protocol) -> Result<ClosedLoop, SimError> {
        let mut dedup = kernel::Dedup::default();
        let mut distinct: Vec<FollowerDesign> = Vec::new();
        let mut index: Vec<u32> = Vec::with_capacity(scenario.n_followers());
        for f in &scenario.followers {
            let (t, new) = dedup.index(&[&f.a, &f.b, &f.c, &f.q, &f.u], &[]);
            if new {
                let d = paboc_regulator::design_follower(
                    &f.a,
                    &f.b,
                    &f.c,
                    &scenario.s,
                    &scenario.r,
                    &f.q,
                    &f.u,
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
        Self::build(scenario, |i| &distinct[index[i] as usize], protocol)
    }

    fn build<'d>(
        scenario: &Scenario,
        design_of: impl Fn(usize) -> &'d FollowerDesign,
        protocol: Protocol,
    ) -> Result<ClosedLoop, SimError> {
        let n = scenario.n_followers();
        let m = scenario.n_leaders();
        let l = scenario.leader_dim();
        let orders: Vec<usize> = scenario.followers.iter().map(|f| f.a.nrows()).collect();
        let layout = Layout::new(&orders, m, l);
        drop(orders);
        let exo = Exosystem::new(scenario.s.clone(), scenario.r.clone())?;
        let resilient = protocol == Protocol::Proposed;

        // Distinct follower types: layer objects and kernel blocks once each.
        let mut dedup = kernel::Dedup::default();
        let mut types: Vec<AgentType> = Vec::new();
        let mut table = kernel::TypeTable::default();
        let mut type_of: Vec<u32> = Vec::with_capacity(n);
        let mut max_m = 0;
        for (i, f) in scenario.followers.iter().enumerate() {
            let d = design_of(i);
            let (t, new) = dedup.index(
                &[&f.a, &f.b, &f.c, &d.k, &d.h, &d.pi, &d.p],
                &[f.q_gain, f.alpha, f.c_gain],
            );
            type_of.push(t);
            if !new {
                continue;
            }
            let plant = LtiFollower::new(f.a.clone(), f.b.clone(), f.c.clone())?;
            max_m = max_m.max(f.b.ncols());
            let (observer, controller) = match protocol {
                Protocol::Proposed => (
                    Observer::Resilient(ResilientObserver::new(scenario.s.clone(), f.q_gain)?),
                    Controller::Resilient(Box::new(
                        ResilientController::builder(
                            d.k.clone(),
                            d.h.clone(),
                            d.pi.clone(),
                            d.p.clone(),
                            f.b.clone(),
                        )
                        .alpha(f.alpha)
                        .c(f.c_gain)
                        .beta_min(scenario.beta_min)
                        .build()?,
                    )),
                ),
                Protocol::Standard => (
                    Observer::Standard(StandardObserver::new(scenario.s.clone(), f.q_gain)?),
                    Controller::Standard(StandardController::new(d.k.clone(), d.h.clone())?),
                ),
            };
            let (q, (alpha, c, beta_min)) = match &observer {
                Observer::Resilient(o) => (o.q(), (f.alpha, f.c_gain, scenario.beta_min)),
                Observer::Standard(o) => (o.q(), (0.0, 0.0, 0.0)),
            };
            let btp = resilient.then(|| {
                let btp = f.b.transpose() * &d.p;
                let btp_pi = &btp * &d.pi;
                (btp, btp_pi)
            });
            table.insert(&kernel::TypeSpec {
                a: plant.a(),
                b: plant.b(),
                k: &d.k,
                h: &d.h,
                btp,
                q,
                alpha,
                c,
                beta_min,
            });
            types.push(AgentType {
                plant,
                observer,
                controller,
            });
        }
        drop(dedup);

        // Attacks: EU-FDI channels grouped by window, the rest as signals.
        let (ptr, idx) = attacks_by_follower(scenario);
        let mut builder = kernel::AttackTableBuilder::default();
        let mut raw_slots: Vec<(kernel::Slot, kernel::Slot)> = Vec::with_capacity(n);
        for (i, f) in scenario.followers.iter().enumerate() {
            let mut slot =
                |layer: AttackLayer, dim: usize| -> Result<kernel::Slot, SimError> {
                    let entries: Vec<&crate::scenario::AttackEntry> = idx[ptr[i]..ptr[i + 1]]
                        .iter()
                        .map(|&k| &scenario.attacks[k])
                        .filter(|a| a.layer == layer)
                        .collect();
                    match entries.as_slice() {
                        [] => Ok(kernel::Slot::None),
                        [a] => match &a.signal {
                            AttackParams::Exponential {
                                k,
                                kappa,
                                from_onset,
                                onset,
                                end,
                            } if k.len() == dim && kappa.len() == dim => {
                                // Validate as the single-channel signal would.
                                attack_signal(&a.signal, scenario.simulation.t_end)?;
                                Ok(builder.eu_fdi(k, kappa, *onset, *end, *from_onset))
                            }
                            _ => Ok(builder
                                .generic(attack_signal(&a.signal, scenario.simulation.t_end)?)),
                        },
                        many => {
                            let v = many
                                .iter()
                                .map(|a| attack_signal(&a.signal, scenario.simulation.t_end))
                                .collect::<Result<Vec<_>, _>>()?;
                            Ok(builder.generic(AttackSignal::Sum(AttackSum::new(v)?)))
                        }
                    }
                };
            let act = slot(AttackLayer::Actuator, f.b.ncols())?;
            let obs = slot(AttackLayer::Observer, l)?;
            raw_slots.push((act, obs));
        }
        drop((ptr, idx));
        let (attacks, to_off) = builder.finish(max_m.max(l))?;
        let slots: Vec<(u32, u32)> = raw_slots
            .into_iter()
            .map(|(a, o)| (to_off(a), to_off(o)))
            .collect();

        let (leader_mask, follower_mask) = match protocol {
            Protocol::Proposed => (
                match &scenario.leader_mask {
                    Some(mk) => Some(LeaderMask::new(
                        mk.phi,
                        mk.sigma,
                        mk.delta.unwrap_or(1.0),
                        mk.offset.clone(),
                    )?),
                    None => None,
                },
                match &scenario.follower_mask {
                    Some(mk) => Some(FollowerMask::new(mk.phi, mk.sigma, mk.offset.clone())?),
                    None => None,
                },
            ),
            Protocol::Standard => (None, None),
        };

        let mut x0 = vec![0.0; layout.dim];
        for (i, f) in scenario.followers.iter().enumerate() {
            x0[layout.x_range(i)].copy_from_slice(f.x0.as_slice());
        }
        for (r, ld) in scenario.leaders.iter().enumerate() {
            x0[layout.leader_range(r)].copy_from_slice(ld.x0.as_slice());
        }

        let kernel = kernel::Kernel::new(
            resilient,
            &layout,
            &scenario.s,
            &scenario.graph,
            table,
            &type_of,
            &slots,
            attacks,
            leader_mask
                .as_ref()
                .map(|mk| (mk.phi(), mk.sigma(), mk.delta(), mk.offset().to_vec())),
            follower_mask
                .as_ref()
                .map(|mk| (mk.phi(), mk.sigma(), mk.offset().to_vec())),
        )?;
        drop((type_of, slots));

        Ok(ClosedLoop {
            kernel,
            protocol,
            graph: scenario.graph.clone(),
            exo,
            types,
            leader_mask,
            follower_mask,
            attack_time_cap: f64::INFINITY,
            pattern: std::sync::OnceLock::new(),
            leaders_sent: vec![0.0; m * l],
            xi: vec![0.0; l],
            u: vec![0.0; max_m],
            gamma_a: vec![0.0; max_m],
            gamma_o: vec![0.0; l],
            x0,
            layout,
        })
    }

    /// Number of distinct follower types (followers sharing layer objects and
    /// kernel matrices because their data agree bit for bit).
    #[must_use]
    pub fn n_follower_types(&self) -> usize {
        self.types.len()
    }

    /// The type index of follower i (0-based, < [`ClosedLoop::n_follower_types`]);
    /// types are numbered in order of first appearance.
    #[must_use]
    pub fn follower_type(&self, i: usize) -> usize {
        self.kernel.foll[i].ty as usize
    }

    /// Estimated bytes one [`OdeSystem::rhs`] call at a new t reads and
    /// writes: every array of the kernel counted once when read and twice when
    /// written (write-allocate), the shared type blocks once, neighbour
    /// gathers only through the arrays themselves (a lower bound on the
    /// memory traffic, so `bytes / bandwidth` is a lower bound on the time).
    #[must_use]
    pub fn rhs_traffic_bytes(&self) -> usize {
        self.kernel.traffic_bytes(&self.graph)
    }

    /// The state layout.
    #[must_use]
    pub fn layout(&self) -> &Layout {
        &self.layout
    }

    /// The protocol.
    #[must_use]
    pub fn protocol(&self) -> Protocol {
        self.protocol
    }

    /// The initial state: xᵢ(0) and x_r(0) from the scenario, ζ, ϑ, ρ̂ zero.
    #[must_use]
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }

    /// Whether the RHS spreads its per-follower loop over rayon's threads
    /// (default `true`; only used from 4096 followers on).
    pub fn set_parallel(&mut self, on: bool) {
        self.kernel.parallel = on;
    }

    /// Attacks are evaluated at min(t, cap) (the left limit at a switching time
    /// when `cap` is the time just below it). `f64::INFINITY` disables it.
    pub fn set_attack_time_cap(&mut self, cap: f64) {
        self.attack_time_cap = cap;
        self.kernel.invalidate();
    }

    /// Switching times of the attacks (onsets and ends), sorted, deduplicated.
    #[must_use]
    pub fn attack_switch_times(scenario: &Scenario) -> Vec<f64> {
        let mut t: Vec<f64> = Vec::new();
        for a in &scenario.attacks {
            let (onset, end) = a.signal.window();
            t.push(onset);
            if let Some(e) = end {
                t.push(e);
            }
        }
        t.sort_by(f64::total_cmp);
        t.dedup();
        t
    }

    /// The data the agents transmit at (t, y): leaders' (masked) states, M×l,
    /// and followers' (masked) ζ, N×l, into the given buffers.
    ///
    /// # Errors
    /// A mask error (non-finite value).
    pub fn transmissions(
        &self,
        t: f64,
        y: &[f64],
        leaders_sent: &mut [f64],
        followers_sent: &mut [f64],
    ) -> Result<(), SimError> {
        let lay = &self.layout;
        let leaders = &y[lay.leader_block()];
        match &self.leader_mask {
            Some(mk) => mask_all(mk, t, leaders, &[], leaders_sent)?,
            None => leaders_sent.copy_from_slice(leaders),
        }
        let zetas = &y[lay.zeta_block()];
        match &self.follower_mask {
            Some(mk) => mask_all(mk, t, zetas, &y[lay.theta_block()], followers_sent)?,
            None => followers_sent.copy_from_slice(zetas),
        }
        Ok(())
    }

    /// The leader mask, if the protocol masks leader data.
    #[must_use]
    pub fn leader_mask(&self) -> Option<&LeaderMask> {
        self.leader_mask.as_ref()
    }

    /// Output matrix Cᵢ of follower i.
    #[must_use]
    pub fn output_matrix(&self, i: usize) -> &DMatrix<f64> {
        self.types[self.kernel.foll[i].ty as usize].plant.c()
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

    /// Evaluates the control input uᵢ and the compensator estimate at (t, y)
    /// into `u` (length mᵢ); for recording. Returns ρ̂̇ᵢ.
    ///
    /// # Errors
    /// A controller error.
    pub fn control_of(&self, i: usize, t: f64, y: &[f64], u: &mut [f64]) -> Result<f64, SimError> {
        let lay = &self.layout;
        let x = &y[lay.x_range(i)];
        let zeta = &y[lay.zeta_range(i)];
        let rho = y[lay.rho + i];
        Ok(
            match &self.types[self.kernel.foll[i].ty as usize].controller {
                Controller::Resilient(c) => c.control(t, x, zeta, rho, u)?,
                Controller::Standard(c) => c.control(t, x, zeta, rho, u)?,
            },
        )
    }

    /// Number of inputs mᵢ of follower i.
    #[must_use]
    pub fn n_inputs(&self, i: usize) -> usize {
        self.types[self.kernel.foll[i].ty as usize]
            .plant
            .b()
            .ncols()
    }
}

impl OdeSystem for ClosedLoop {
    type Error = SimError;

    fn dim(&self) -> usize {
        self.layout.dim
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        let t_attack = t.min(self.attack_time_cap);
        if self.kernel.rhs(&self.graph, t, t_attack, y, dy) {
            return Ok(());
        }
        self.rhs_checked(t, y, dy)
    }

    fn sparsity(&self) -> Option<&SparsityPattern> {
        Some(
            self.pattern
                .get_or_init(|| pattern::jacobian_pattern(&self.layout, &self.graph)),
        )
    }
}

impl ClosedLoop {
    /// The right-hand side through the layer crates' checked `derivative` and
    /// `control` calls (typed errors on non-finite values). [`OdeSystem::rhs`]
    /// computes the same values with a fused kernel and falls back to this
    /// when some derivative is not finite.
    ///
    /// # Errors
    /// Any layer crate's error (non-finite input, exp overflow).
    pub fn rhs_checked(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), SimError> {
        let lay = &self.layout;
        let l = lay.l;
        let t_attack = t.min(self.attack_time_cap);

        // Leaders: ẋ_r = S x_r.
        let s = self.exo.s();
        for r in 0..lay.n_leaders {
            let xr = &y[lay.leader_range(r)];
            let dxr = &mut dy[lay.leader_range(r)];
            for a in 0..l {
                let mut acc = 0.0;
                for b in 0..l {
                    acc += s[(a, b)] * xr[b];
                }
                dxr[a] = acc;
            }
        }

        // Transmissions, once per evaluation (the buffers are moved out and
        // back, which does not allocate; the follower buffer is the kernel's,
        // sized here on the first call when the kernel has none).
        {
            let mut leaders_sent = std::mem::take(&mut self.leaders_sent);
            let mut followers_sent = std::mem::take(&mut self.kernel.followers_sent);
            followers_sent.resize(lay.n_followers * l, 0.0);
            let sent = self.transmissions(t, y, &mut leaders_sent, &mut followers_sent);
            self.leaders_sent = leaders_sent;
            self.kernel.followers_sent = followers_sent;
            sent?;
        }

        for i in 0..lay.n_followers {
            let fr = self.kernel.foll[i];
            let agent = &self.types[fr.ty as usize];
            let zeta = &y[lay.zeta_range(i)];
            let theta = y[lay.theta + i];
            let rho = y[lay.rho + i];
            let x = &y[lay.x_range(i)];
            let mi = agent.plant.b().ncols();

            // Observer layer.
            containment_error(
                &self.graph,
                i,
                zeta,
                &self.kernel.followers_sent,
                &self.leaders_sent,
                &mut self.xi,
            )?;
            let gamma_o: &[f64] = if fr.obs == 0 {
                &[]
            } else {
                self.kernel
                    .attacks
                    .eval_slot(t_attack, fr.obs, &mut self.gamma_o);
                &self.gamma_o
            };
            let (head, tail) = dy.split_at_mut(lay.theta);
            let dzeta = &mut head[lay.zeta_range(i)];
            let dtheta = match &agent.observer {
                Observer::Resilient(o) => o.derivative(zeta, theta, &self.xi, gamma_o, dzeta)?,
                Observer::Standard(o) => o.derivative(zeta, theta, &self.xi, gamma_o, dzeta)?,
            };
            tail[i] = dtheta;

            // Cyber-physical layer.
            let u = &mut self.u[..mi];
            let drho = match &agent.controller {
                Controller::Resilient(c) => c.control(t, x, zeta, rho, u)?,
                Controller::Standard(c) => c.control(t, x, zeta, rho, u)?,
            };
            dy[lay.rho + i] = drho;

            // Plant (slot 0 is the zero block: unattacked).
            let gamma_a = &mut self.gamma_a[..mi];
            self.kernel.attacks.eval_slot(t_attack, fr.act, gamma_a);
            agent
                .plant
                .derivative_attacked(x, u, gamma_a, &mut dy[lay.x_range(i)]);
        }
        Ok(())
    }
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
