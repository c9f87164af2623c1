//! The pieces a closed loop is built from: one [`Follower`] (plant, observer,
//! controller, the mask on what it sends, its attacks, its initial state) per
//! follower and one [`Leader`] (initial state, mask) per leader.
//!
//! Every piece is a trait object of the layer crates' capability traits:
//! [`Dynamics`] (paboc-plant), [`DistributedObserver`] and [`Mask`]
//! (paboc-observer), [`FollowerController`] (paboc-controller) and [`Attack`]
//! (paboc-plant). A user's own type works wherever a built-in one does. The
//! built-in types ([`LtiFollower`], [`ResilientObserver`],
//! [`StandardObserver`], [`ResilientController`], [`StandardController`],
//! [`LeaderMask`], [`FollowerMask`], [`EuFdi`] and [`AttackSignal`]) are
//! recognised when they are passed (by value or in an `Arc`), so that the
//! closed loop can select its fused fast path when every follower is built
//! from them; the values it computes are the same either way (≤ 1e-12
//! relative, `tests/builder.rs`).

use std::any::Any;
use std::sync::Arc;

use paboc_controller::{FollowerController, ResilientController, StandardController};
use paboc_observer::{DistributedObserver, FollowerMask, LeaderMask, Mask};
use paboc_plant::{Attack, AttackSignal, Dynamics, EuFdi, LtiFollower};

/// A shared follower plant.
pub type SharedDynamics = Arc<dyn Dynamics + Send + Sync>;
/// A shared observer.
pub type SharedObserver = Arc<dyn DistributedObserver + Send + Sync>;
/// A shared controller.
pub type SharedController = Arc<dyn FollowerController + Send + Sync>;
/// A shared privacy mask.
pub type SharedMask = Arc<dyn Mask + Send + Sync>;
/// A shared attack signal.
pub type SharedAttack = Arc<dyn Attack + Send + Sync>;

/// `Some` when the value behind `a` is a `U`.
fn downcast<T: Any + Send + Sync, U: Any + Send + Sync>(a: &Arc<T>) -> Option<Arc<U>> {
    let any: Arc<dyn Any + Send + Sync> = a.clone();
    any.downcast::<U>().ok()
}

/// The observer of a follower, with the built-in kinds recognised.
#[derive(Clone)]
pub(crate) enum ObserverKind {
    Resilient(Arc<paboc_observer::ResilientObserver>),
    Standard(Arc<paboc_observer::StandardObserver>),
    Other,
}

/// The controller of a follower, with the built-in kinds recognised.
#[derive(Clone)]
pub(crate) enum ControllerKind {
    Resilient(Arc<ResilientController>),
    Standard(Arc<StandardController>),
    Other,
}

/// A mask and, when it is one, the built-in mask it is.
#[derive(Clone)]
pub(crate) struct MaskObj {
    pub(crate) obj: SharedMask,
    pub(crate) leader: Option<Arc<LeaderMask>>,
    pub(crate) follower: Option<Arc<FollowerMask>>,
}

impl MaskObj {
    fn new<K: Mask + Send + Sync + 'static>(mask: Arc<K>) -> MaskObj {
        MaskObj {
            leader: downcast::<K, LeaderMask>(&mask),
            follower: downcast::<K, FollowerMask>(&mask),
            obj: mask,
        }
    }

    fn from_dyn(mask: SharedMask) -> MaskObj {
        MaskObj {
            obj: mask,
            leader: None,
            follower: None,
        }
    }
}

/// An attack and, when it is one, the EU-FDI signal it is (the fast path
/// evaluates EU-FDI channels that share a window together).
#[derive(Clone)]
pub(crate) struct AttackObj {
    pub(crate) obj: SharedAttack,
    eu_fdi: Option<Arc<EuFdi>>,
    signal: Option<Arc<AttackSignal>>,
}

impl AttackObj {
    fn new<A: Attack + Send + Sync + 'static>(attack: Arc<A>) -> AttackObj {
        AttackObj {
            eu_fdi: downcast::<A, EuFdi>(&attack),
            signal: downcast::<A, AttackSignal>(&attack),
            obj: attack,
        }
    }

    fn from_dyn(attack: SharedAttack) -> AttackObj {
        AttackObj {
            obj: attack,
            eu_fdi: None,
            signal: None,
        }
    }

    /// The EU-FDI signal this attack is, if it is one.
    pub(crate) fn as_eu_fdi(&self) -> Option<&EuFdi> {
        match (&self.eu_fdi, self.signal.as_deref()) {
            (Some(e), _) => Some(e),
            (None, Some(AttackSignal::EuFdi(e))) => Some(e),
            _ => None,
        }
    }
}

/// Which layer an attack enters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Layer {
    /// The actuator (cyber-physical layer): ẋᵢ = fᵢ(xᵢ, uᵢ + γᵃᵢ).
    Actuator,
    /// The observer layer: ζ̇ᵢ = … + γᴼᴸᵢ.
    Observer,
}

/// One follower of a closed loop: ẋᵢ = fᵢ(t, xᵢ, uᵢ + γᵃᵢ), yᵢ = gᵢ(xᵢ) (its
/// plant), ζ̇ᵢ, ϑ̇ᵢ from its observer given ξ̆ᵢ and γᴼᴸᵢ, uᵢ and ρ̂̇ᵢ from its
/// controller given (xᵢ, ζᵢ, ρ̂ᵢ), and the mask h applied to the ζᵢ it sends
/// (with its ϑᵢ as the mask's side input).
///
/// # Example
/// A follower of the paper's case study with the proposed protocol's pieces
/// (the gains are the paper's table values):
/// ```
/// use nalgebra::DMatrix;
/// use paboc_controller::ResilientController;
/// use paboc_observer::{FollowerMask, ResilientObserver};
/// use paboc_plant::{EuFdi, LtiFollower, Window};
/// use paboc_sim::closed_loop::{Follower, Layer};
///
/// let m = |v: &[f64]| DMatrix::from_row_slice(2, 2, v);
/// let plant = LtiFollower::new(m(&[-2.0, 1.0, 0.0, -3.0]), DMatrix::identity(2, 2), m(&[0.5, 1.0, 1.0, 0.5]))?;
/// let s = m(&[0.0, -2.0, 1.0, 0.0]);
/// let k = m(&[-0.64, -0.10, -0.10, -0.49]);
/// let controller = ResilientController::builder(
///     k.clone(), m(&[-1.62, 5.46, 3.92, -4.86]), m(&[-0.67, 1.33, 1.33, -0.67]), -k, DMatrix::identity(2, 2),
/// ).alpha(1.0).c(0.1).build()?;
/// let follower = Follower::new(plant, ResilientObserver::new(s, 1.0)?, controller)
///     .initial_state([1.0, -1.0])
///     .mask(FollowerMask::new(0.5, 0.3, vec![-1.0, 1.0])?)
///     .attack(Layer::Actuator, EuFdi::new(vec![2.3, -1.7], vec![0.12, 0.27], Window::from_onset(8.0)?)?);
/// assert_eq!(follower.n_states(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Clone)]
pub struct Follower {
    pub(crate) plant: SharedDynamics,
    pub(crate) lti: Option<Arc<LtiFollower>>,
    pub(crate) observer: SharedObserver,
    pub(crate) observer_kind: ObserverKind,
    pub(crate) controller: SharedController,
    pub(crate) controller_kind: ControllerKind,
    pub(crate) mask: Option<MaskObj>,
    pub(crate) actuator: Vec<AttackObj>,
    pub(crate) observer_attacks: Vec<AttackObj>,
    pub(crate) x0: Option<Vec<f64>>,
}

impl std::fmt::Debug for Follower {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Follower")
            .field("dims", &self.plant.dims())
            .field("builtin_plant", &self.lti.is_some())
            .field("masked", &self.mask.is_some())
            .field("actuator_attacks", &self.actuator.len())
            .field("observer_attacks", &self.observer_attacks.len())
            .finish_non_exhaustive()
    }
}

impl Follower {
    /// A follower from its plant, observer and controller (moved into shared
    /// ownership). Initial state zero unless [`Follower::initial_state`] is
    /// given; no mask, no attacks.
    pub fn new<P, O, C>(plant: P, observer: O, controller: C) -> Follower
    where
        P: Dynamics + Send + Sync + 'static,
        O: DistributedObserver + Send + Sync + 'static,
        C: FollowerController + Send + Sync + 'static,
    {
        Follower::shared(Arc::new(plant), Arc::new(observer), Arc::new(controller))
    }

    /// A follower from shared pieces: followers that share a plant, observer
    /// or controller object store it once (a generated network of 10⁵
    /// followers of three types holds three of each).
    pub fn shared<P, O, C>(plant: Arc<P>, observer: Arc<O>, controller: Arc<C>) -> Follower
    where
        P: Dynamics + Send + Sync + 'static,
        O: DistributedObserver + Send + Sync + 'static,
        C: FollowerController + Send + Sync + 'static,
    {
        let observer_kind = if let Some(o) = downcast(&observer) {
            ObserverKind::Resilient(o)
        } else if let Some(o) = downcast(&observer) {
            ObserverKind::Standard(o)
        } else {
            ObserverKind::Other
        };
        let controller_kind = if let Some(c) = downcast(&controller) {
            ControllerKind::Resilient(c)
        } else if let Some(c) = downcast(&controller) {
            ControllerKind::Standard(c)
        } else {
            ControllerKind::Other
        };
        Follower {
            lti: downcast(&plant),
            plant,
            observer,
            observer_kind,
            controller,
            controller_kind,
            mask: None,
            actuator: Vec::new(),
            observer_attacks: Vec::new(),
            x0: None,
        }
    }

    /// A follower from trait objects whose concrete types are not known
    /// here (e.g. chosen at run time). Such a follower always takes the
    /// closed loop's generic path.
    #[must_use]
    pub fn from_dyn(
        plant: SharedDynamics,
        observer: SharedObserver,
        controller: SharedController,
    ) -> Follower {
        Follower {
            plant,
            lti: None,
            observer,
            observer_kind: ObserverKind::Other,
            controller,
            controller_kind: ControllerKind::Other,
            mask: None,
            actuator: Vec::new(),
            observer_attacks: Vec::new(),
            x0: None,
        }
    }

    /// The initial plant state xᵢ(0) (ζᵢ, ϑᵢ, ρ̂ᵢ start at zero).
    #[must_use]
    pub fn initial_state(mut self, x0: impl Into<Vec<f64>>) -> Follower {
        self.x0 = Some(x0.into());
        self
    }

    /// The mask h on the ζᵢ this follower sends (its ϑᵢ is the side input).
    #[must_use]
    pub fn mask<K: Mask + Send + Sync + 'static>(self, mask: K) -> Follower {
        self.shared_mask(Arc::new(mask))
    }

    /// A mask shared with other senders.
    #[must_use]
    pub fn shared_mask<K: Mask + Send + Sync + 'static>(mut self, mask: Arc<K>) -> Follower {
        self.mask = Some(MaskObj::new(mask));
        self
    }

    /// A mask given as a trait object.
    #[must_use]
    pub fn dyn_mask(mut self, mask: SharedMask) -> Follower {
        self.mask = Some(MaskObj::from_dyn(mask));
        self
    }

    /// Adds an attack on `layer` (several attacks on one layer add up, in the
    /// order given). Its dimension must be the follower's input dimension
    /// (actuator) or l (observer layer).
    #[must_use]
    pub fn attack<A: Attack + Send + Sync + 'static>(self, layer: Layer, attack: A) -> Follower {
        self.shared_attack(layer, Arc::new(attack))
    }

    /// An attack shared with other followers (or kept by the caller).
    #[must_use]
    pub fn shared_attack<A: Attack + Send + Sync + 'static>(
        mut self,
        layer: Layer,
        attack: Arc<A>,
    ) -> Follower {
        self.push_attack(layer, AttackObj::new(attack));
        self
    }

    /// An attack given as a trait object.
    #[must_use]
    pub fn dyn_attack(mut self, layer: Layer, attack: SharedAttack) -> Follower {
        self.push_attack(layer, AttackObj::from_dyn(attack));
        self
    }

    fn push_attack(&mut self, layer: Layer, a: AttackObj) {
        match layer {
            Layer::Actuator => self.actuator.push(a),
            Layer::Observer => self.observer_attacks.push(a),
        }
    }

    /// nᵢ, the plant's state dimension.
    #[must_use]
    pub fn n_states(&self) -> usize {
        self.plant.n_states()
    }

    /// mᵢ, the plant's input dimension.
    #[must_use]
    pub fn n_inputs(&self) -> usize {
        self.plant.n_inputs()
    }

    /// The plant.
    #[must_use]
    pub fn plant(&self) -> &SharedDynamics {
        &self.plant
    }

    /// The observer.
    #[must_use]
    pub fn observer(&self) -> &SharedObserver {
        &self.observer
    }

    /// The controller.
    #[must_use]
    pub fn controller(&self) -> &SharedController {
        &self.controller
    }

    /// The mask on what this follower sends, if any.
    #[must_use]
    pub fn sent_mask(&self) -> Option<&SharedMask> {
        self.mask.as_ref().map(|m| &m.obj)
    }

    /// The attacks on `layer`, in the order given.
    pub fn attacks(&self, layer: Layer) -> impl Iterator<Item = &SharedAttack> {
        match layer {
            Layer::Actuator => self.actuator.iter(),
            Layer::Observer => self.observer_attacks.iter(),
        }
        .map(|a| &a.obj)
    }
}

/// One leader (command generator ẋ_r = S x_r, y_r = R x_r; S and R are the
/// closed loop's exosystem): its initial state and the mask on what it sends.
#[derive(Clone)]
pub struct Leader {
    pub(crate) x0: Vec<f64>,
    pub(crate) mask: Option<MaskObj>,
}

impl std::fmt::Debug for Leader {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Leader")
            .field("x0", &self.x0)
            .field("masked", &self.mask.is_some())
            .finish()
    }
}

impl Leader {
    /// A leader starting at x_r(0), unmasked.
    #[must_use]
    pub fn new(x0: impl Into<Vec<f64>>) -> Leader {
        Leader {
            x0: x0.into(),
            mask: None,
        }
    }

    /// The mask on the x_r this leader sends (side input 0).
    #[must_use]
    pub fn mask<K: Mask + Send + Sync + 'static>(self, mask: K) -> Leader {
        self.shared_mask(Arc::new(mask))
    }

    /// A mask shared with other leaders.
    #[must_use]
    pub fn shared_mask<K: Mask + Send + Sync + 'static>(mut self, mask: Arc<K>) -> Leader {
        self.mask = Some(MaskObj::new(mask));
        self
    }

    /// A mask given as a trait object.
    #[must_use]
    pub fn dyn_mask(mut self, mask: SharedMask) -> Leader {
        self.mask = Some(MaskObj::from_dyn(mask));
        self
    }

    /// x_r(0).
    #[must_use]
    pub fn initial_state(&self) -> &[f64] {
        &self.x0
    }
}

/// The sum of several attacks on one layer, in order (γ = Σₖ γₖ).
pub(crate) struct AttackList {
    parts: Vec<SharedAttack>,
    dim: usize,
    scratch_len: usize,
}

impl AttackList {
    pub(crate) fn new(parts: Vec<SharedAttack>, dim: usize) -> AttackList {
        AttackList {
            parts,
            dim,
            scratch_len: dim,
        }
    }
}

/// Longest attack vector summed without a heap buffer.
const SUM_STACK: usize = 64;

impl Attack for AttackList {
    fn dim(&self) -> usize {
        self.dim
    }

    fn eval(&self, t: f64, out: &mut [f64]) {
        let d = self.dim.min(out.len());
        let out = &mut out[..d];
        out.fill(0.0);
        let mut stack = [0.0; SUM_STACK];
        let mut heap;
        let tmp: &mut [f64] = if self.scratch_len <= SUM_STACK {
            &mut stack[..d]
        } else {
            heap = vec![0.0; d];
            &mut heap
        };
        for p in &self.parts {
            tmp.fill(0.0);
            p.eval(t, tmp);
            for (o, v) in out.iter_mut().zip(tmp.iter()) {
                *o += v;
            }
        }
    }

    fn bound_hint(&self, t0: f64, t1: f64) -> Option<f64> {
        self.parts
            .iter()
            .map(|p| p.bound_hint(t0, t1))
            .try_fold(0.0, |acc, b| b.map(|b| acc + b))
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.parts
            .iter()
            .filter_map(|p| p.next_breakpoint(t))
            .min_by(f64::total_cmp)
    }
}
