//! The secondary layer on the plant as one [`OdeSystem`]: the conventional
//! and the proposed controller's right-hand side (see the module docs of
//! [`crate::microgrid`] for the equations and the state layout).

use std::ops::Range;
use std::sync::Arc;

use paboc_controller::ControllerError;
use paboc_observer::AdditiveMask;
use paboc_observer::{
    ConsensusObserver, DistributedObserver, FollowerMask, Mask, ObserverError, ResilientObserver,
};
use paboc_plant::microgrid::{Microgrid, STATES_PER_DG};
use paboc_plant::{Attack, Dynamics, EuFdi};

use super::{MaskChoice, MgController, MicrogridScenario, SecondarySettings};
use crate::SimError;
use crate::integrate::OdeSystem;

/// The closed loop plant + secondary layer as an [`OdeSystem`].
pub struct SecondaryLoop {
    plant: Microgrid,
    ctl: MgController,
    pub(super) n: usize,
    v_ref: f64,
    pub(super) r_vir: Vec<f64>,
    pub(super) nbrs: Vec<Vec<(usize, f64)>>,
    s: SecondarySettings,
    /// The mask on what DG j sends (proposed controller).
    masks: Vec<Arc<dyn Mask + Send + Sync>>,
    /// DG i's observer of the average voltage (paboc-observer): the exp(ϑ)
    /// observer for the proposed layer, the fixed-gain consensus observer for
    /// the conventional one, both with S = 0 and the local V̇ᵢ as input.
    observers: Vec<Arc<dyn DistributedObserver + Send + Sync>>,
    attack_u: Vec<EuFdi>,
    attack_ol: Vec<EuFdi>,
    /// Attacks are evaluated at min(t, cap) (segment ends just before an onset).
    cap: f64,
    dplant: Vec<f64>,
    sent: Vec<f64>,
}

impl std::fmt::Debug for SecondaryLoop {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SecondaryLoop")
            .field("controller", &self.ctl)
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

/// Why the right-hand side could not be evaluated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MgRhsError {
    /// DG i's observer (exp(ϑ)·ξ overflow, non-finite values).
    #[error("DG {dg}: observer: {source}")]
    Observer {
        /// 1-based DG.
        dg: usize,
        /// The observer's error.
        source: ObserverError,
    },
    /// DG i's compensator (exp(ρ̂)·w/(|w| + β) overflow).
    #[error("DG {dg}: compensator: {source}")]
    Compensator {
        /// 1-based DG.
        dg: usize,
        /// The controller crate's error.
        source: ControllerError,
    },
    /// A mask failed.
    #[error("mask: {0}")]
    Mask(#[from] ObserverError),
}

impl SecondaryLoop {
    /// Builds the loop for `ctl`.
    ///
    /// # Errors
    /// [`SimError::Plant`] for an invalid network or a secondary-layer
    /// vector (adjacency rows, g, q, α, mask offsets, attack gains) whose
    /// length differs from the number of DGs ([`paboc_plant::PlantError::Dimension`]);
    /// [`SimError::Observer`] for an invalid mask.
    pub fn new(scn: &MicrogridScenario, ctl: MgController) -> Result<Self, SimError> {
        let plant = Microgrid::from_spec(&scn.spec)?;
        let n = plant.n_dgs();
        let s = scn.secondary.clone();
        let check = |what: &'static str, got: usize| {
            if got == n {
                Ok(())
            } else {
                Err(SimError::Plant(paboc_plant::PlantError::Dimension {
                    what,
                    expected: n,
                    got,
                }))
            }
        };
        check("secondary adjacency rows", s.adjacency.len())?;
        for row in &s.adjacency {
            check("secondary adjacency columns", row.len())?;
        }
        check("pinning gains g", s.pinning.len())?;
        check("observer gains q", s.q.len())?;
        check("compensator gains alpha", s.alpha.len())?;
        match &s.mask {
            MaskChoice::Additive { offset, .. } | MaskChoice::Multiplicative { offset, .. } => {
                check("mask offsets", offset.len())?;
            }
            MaskChoice::None => {}
        }
        for a in &scn.attacks {
            check("attack gains k", a.signal.k().len())?;
        }
        let nbrs = s
            .adjacency
            .iter()
            .map(|row| {
                row.iter()
                    .enumerate()
                    .filter(|&(_, &a)| a != 0.0)
                    .map(|(j, &a)| (j, a))
                    .collect()
            })
            .collect();
        let masks: Vec<Arc<dyn Mask + Send + Sync>> = match &s.mask {
            MaskChoice::Additive { offset, decay } => offset
                .iter()
                .map(|&o| {
                    AdditiveMask::new(vec![o], *decay)
                        .map(|m| Arc::new(m) as Arc<dyn Mask + Send + Sync>)
                })
                .collect::<Result<_, _>>()?,
            MaskChoice::Multiplicative { phi, sigma, offset } => offset
                .iter()
                .map(|&o| {
                    FollowerMask::new(*phi, *sigma, vec![o])
                        .map(|m| Arc::new(m) as Arc<dyn Mask + Send + Sync>)
                })
                .collect::<Result<_, _>>()?,
            MaskChoice::None => (0..n)
                .map(|_| Arc::new(paboc_observer::NoMask::new(1)) as Arc<dyn Mask + Send + Sync>)
                .collect(),
        };
        let zero = nalgebra::DMatrix::zeros(1, 1);
        let observers: Vec<Arc<dyn DistributedObserver + Send + Sync>> = match ctl {
            MgController::Proposed => {
                s.q.iter()
                    .map(|&q| {
                        ResilientObserver::new(zero.clone(), q)
                            .map(|o| Arc::new(o) as Arc<dyn DistributedObserver + Send + Sync>)
                    })
                    .collect::<Result<_, _>>()?
            }
            MgController::Conventional => (0..n)
                .map(|_| {
                    ConsensusObserver::new(zero.clone(), 1.0)
                        .map(|o| Arc::new(o) as Arc<dyn DistributedObserver + Send + Sync>)
                })
                .collect::<Result<_, _>>()?,
        };
        let (mut attack_u, mut attack_ol) = (Vec::new(), Vec::new());
        if scn.attacks_enabled {
            for a in &scn.attacks {
                if a.on_input {
                    attack_u.push(a.signal.clone());
                } else {
                    attack_ol.push(a.signal.clone());
                }
            }
        }
        Ok(Self {
            v_ref: scn.spec.v_ref,
            r_vir: plant.virtual_resistances(),
            dplant: vec![0.0; plant.n_states()],
            sent: vec![0.0; n],
            plant,
            ctl,
            n,
            nbrs,
            s,
            masks,
            observers,
            attack_u,
            attack_ol,
            cap: f64::INFINITY,
        })
    }

    /// The plant.
    #[must_use]
    pub fn plant(&self) -> &Microgrid {
        &self.plant
    }

    /// Offset of block `k` (0 plant, 1 v, 2 V̄, 3 ϑ, 4 ρ̂) in the state.
    #[must_use]
    pub fn block(&self, k: usize) -> Range<usize> {
        let p = STATES_PER_DG * self.n;
        if k == 0 {
            0..p
        } else {
            p + (k - 1) * self.n..p + k * self.n
        }
    }

    /// Initial state: primary droop steady state with v = 0, V̄ = V(0), ϑ = ρ̂ = 0.
    ///
    /// # Errors
    /// [`SimError::Plant`] if the droop steady state does not exist.
    pub fn initial_state(&self) -> Result<Vec<f64>, SimError> {
        let x0 = self.plant.primary_steady_state_state(&vec![0.0; self.n])?;
        let mut y = vec![0.0; self.dim()];
        y[..x0.len()].copy_from_slice(&x0);
        let vb = self.block(2).start;
        for i in 0..self.n {
            y[vb + i] = x0[STATES_PER_DG * i + 1];
        }
        Ok(y)
    }

    fn attack(list: &[EuFdi], t: f64, i: usize) -> f64 {
        list.iter().map(|a| a.component(t, i)).sum()
    }

    /// The true attacks on DG i at t: (γᵃᵢ(t) on the secondary input,
    /// γᴼᴸᵢ(t) on the average observer), summed over the scenario's attacks;
    /// (0, 0) without attacks. Evaluated at t itself (not capped at a
    /// segment's left limit): at a switching time this is the value after
    /// the switch.
    #[must_use]
    pub fn attack_values(&self, i: usize, t: f64) -> (f64, f64) {
        (
            Self::attack(&self.attack_u, t, i),
            Self::attack(&self.attack_ol, t, i),
        )
    }

    /// β(t) of the compensator.
    #[must_use]
    pub fn beta(&self, t: f64) -> f64 {
        self.s.beta(t)
    }

    /// The sharing term s_i = Σ_j a_ij (R_vir,j I_j − R_vir,i I_i).
    fn sharing(&self, y: &[f64], i: usize) -> f64 {
        sharing_term(&self.nbrs[i], |k| self.r_vir[k] * y[STATES_PER_DG * k], i)
    }
}

/// s_i = Σ_j a_ij (r_j − r_i) over DG i's neighbours `nbrs` (pairs (j, a_ij)),
/// with r_k = R_vir,k I_k given by `ri`.
pub(super) fn sharing_term(nbrs: &[(usize, f64)], ri: impl Fn(usize) -> f64, i: usize) -> f64 {
    let r = ri(i);
    nbrs.iter().map(|&(j, a)| a * (ri(j) - r)).sum()
}

impl SecondarySettings {
    /// β(t) = max(exp(−c t²), floor), or exp(−c t²) for the literal law
    /// ([`paboc_controller::boundary_layer`]).
    #[must_use]
    pub fn beta(&self, t: f64) -> f64 {
        let floor = if self.literal { 0.0 } else { self.beta_floor };
        paboc_controller::boundary_layer(self.beta_c, floor, t)
    }
}

impl OdeSystem for SecondaryLoop {
    type Error = MgRhsError;

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        self.attack_u
            .iter()
            .chain(&self.attack_ol)
            .filter_map(|a| a.next_breakpoint(t))
            .filter(|&b| b > t)
            .min_by(f64::total_cmp)
    }

    /// Attacks are evaluated at their left limit at the segment's end.
    fn begin_segment(&mut self, t: f64, _y: &[f64]) {
        self.cap = self
            .next_breakpoint(t)
            .map_or(f64::INFINITY, f64::next_down);
    }

    fn dim(&self) -> usize {
        (STATES_PER_DG + 4) * self.n
    }

    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) -> Result<(), MgRhsError> {
        let n = self.n;
        let p = STATES_PER_DG * n;
        let (bv, bb, bt, br) = (p, p + n, p + 2 * n, p + 3 * n);
        self.plant
            .derivative(t, &y[..p], &y[bv..bv + n], &mut self.dplant);
        dy[..p].copy_from_slice(&self.dplant);
        let ta = t.min(self.cap);
        let vbar = &y[bb..bb + n];
        if self.ctl == MgController::Proposed {
            for j in 0..n {
                self.masks[j].apply(t, &vbar[j..=j], y[bt + j], &mut self.sent[j..=j])?;
            }
        }
        let beta = self.beta(t);
        for i in 0..n {
            let v_dot = self.dplant[STATES_PER_DG * i + 1];
            let s_i = self.sharing(y, i);
            let g_a = Self::attack(&self.attack_u, ta, i);
            let g_ol = Self::attack(&self.attack_ol, ta, i);
            let mut u = self.s.pinning[i] * (self.v_ref - vbar[i]) + s_i + g_a;
            // ξᵢ = Σⱼ aᵢⱼ (what j sends − V̄ᵢ): masked for the proposed layer.
            let sent: &[f64] = match self.ctl {
                MgController::Proposed => &self.sent,
                MgController::Conventional => vbar,
            };
            let xi: f64 = self.nbrs[i]
                .iter()
                .map(|&(j, a)| a * (sent[j] - vbar[i]))
                .sum();
            let mut dvbar = [0.0];
            dy[bt + i] = self.observers[i]
                .derivative(&vbar[i..=i], y[bt + i], &[xi], &[v_dot + g_ol], &mut dvbar)
                .map_err(|source| MgRhsError::Observer { dg: i + 1, source })?;
            dy[bb + i] = dvbar[0];
            match self.ctl {
                MgController::Conventional => dy[br + i] = 0.0,
                MgController::Proposed => {
                    // The CPL compensator on the local error wᵢ.
                    let mut g = [(y[STATES_PER_DG * i + 1] - self.v_ref) - s_i];
                    let w_norm = paboc_controller::compensate(&mut g, beta, y[br + i])
                        .map_err(|source| MgRhsError::Compensator { dg: i + 1, source })?;
                    u -= g[0];
                    dy[br + i] = self.s.alpha[i] * w_norm;
                }
            }
            dy[bv + i] = u;
        }
        Ok(())
    }
}
