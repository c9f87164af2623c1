//! Assembles the fused kernel from the builder's followers and leaders when
//! every follower is built from the fast path's types.

use std::sync::Arc;

use paboc_graph::SignedDigraph;
use paboc_observer::{FollowerMask, LeaderMask};
use paboc_plant::{Exosystem, TimeOrigin};

use super::tables::{AttackTableBuilder, Slot, TypeSpec};
use super::{Dedup, Kernel, TypeTable};
use crate::SimError;
use crate::closed_loop::agent::{AttackList, AttackObj, ControllerKind, MaskObj, ObserverKind};
use crate::closed_loop::builder::uniform_protocol;
use crate::closed_loop::{Follower, Layout, Leader};

/// `Some(None)`: no sender masked; `Some(Some(m))`: every sender masked by
/// masks equal to `m`; `None`: anything else (the kernel does not apply).
fn uniform_mask<'a, M: PartialEq>(
    masks: impl Iterator<Item = Option<&'a MaskObj>>,
    builtin: impl Fn(&MaskObj) -> Option<&Arc<M>>,
) -> Option<Option<Arc<M>>> {
    let mut first: Option<Option<Arc<M>>> = None;
    for mk in masks {
        let this = match mk {
            None => None,
            Some(mk) => Some(builtin(mk)?.clone()),
        };
        match &first {
            None => first = Some(this),
            Some(f) => {
                let same = match (f, &this) {
                    (None, None) => true,
                    (Some(a), Some(b)) => Arc::ptr_eq(a, b) || **a == **b,
                    _ => false,
                };
                if !same {
                    return None;
                }
            }
        }
    }
    Some(first.unwrap_or(None))
}

/// The kernel slot of one follower's attacks on a layer of dimension `dim`.
fn slot(builder: &mut AttackTableBuilder, list: &[AttackObj], dim: usize) -> Slot {
    match list {
        [] => Slot::None,
        [a] => match a.as_eu_fdi() {
            Some(e) if e.k().len() == dim => {
                let w = e.window();
                builder.eu_fdi(
                    e.k(),
                    e.kappa(),
                    w.onset(),
                    w.end(),
                    e.time_origin() == TimeOrigin::Onset,
                )
            }
            _ => builder.generic(a.obj.clone()),
        },
        many => builder.generic(Arc::new(AttackList::new(
            many.iter().map(|a| a.obj.clone()).collect(),
            dim,
        ))),
    }
}

impl Kernel {
    /// The fused kernel of a validated network, or `None` when some follower
    /// is not built from the fast path's types (see the module docs of
    /// [`crate::closed_loop`]).
    ///
    /// # Errors
    /// [`SimError::Study`] when the state or the attack table is too large
    /// for 32-bit offsets; a plant error for an invalid grouped window.
    pub(crate) fn from_agents(
        layout: &Layout,
        exo: &Exosystem,
        graph: &SignedDigraph,
        followers: &[Follower],
        leaders: &[Leader],
    ) -> Result<Option<Kernel>, SimError> {
        let Some(resilient) = uniform_protocol(followers) else {
            return Ok(None);
        };
        let Some(leader_mask) =
            uniform_mask::<LeaderMask>(leaders.iter().map(|l| l.mask.as_ref()), |m| {
                m.leader.as_ref()
            })
        else {
            return Ok(None);
        };
        let Some(follower_mask) =
            uniform_mask::<FollowerMask>(followers.iter().map(|f| f.mask.as_ref()), |m| {
                m.follower.as_ref()
            })
        else {
            return Ok(None);
        };
        let l = layout.l;
        let mut dedup = Dedup::default();
        let mut table = TypeTable::default();
        let mut type_of: Vec<u32> = Vec::with_capacity(followers.len());
        let mut max_m = 0;
        for f in followers {
            let Some(plant) = f.lti.as_ref() else {
                return Ok(None);
            };
            let spec = match (&f.observer_kind, &f.controller_kind) {
                (ObserverKind::Resilient(o), ControllerKind::Resilient(c)) => {
                    if o.s() != exo.s() {
                        return Ok(None);
                    }
                    let key = dedup.index(
                        &[
                            plant.a(),
                            plant.b(),
                            plant.c(),
                            c.k(),
                            c.h(),
                            c.pi(),
                            c.p(),
                            c.b(),
                        ],
                        &[o.q(), c.alpha(), c.c(), c.beta_min()],
                    );
                    let btp = c.b().transpose() * c.p();
                    let btp_pi = &btp * c.pi();
                    (
                        key,
                        TypeSpec {
                            a: plant.a(),
                            b: plant.b(),
                            k: c.k(),
                            h: c.h(),
                            btp: Some((btp, btp_pi)),
                            q: o.q(),
                            alpha: c.alpha(),
                            c: c.c(),
                            beta_min: c.beta_min(),
                        },
                    )
                }
                (ObserverKind::Standard(o), ControllerKind::Standard(c)) => {
                    if o.s() != exo.s() {
                        return Ok(None);
                    }
                    let key =
                        dedup.index(&[plant.a(), plant.b(), plant.c(), c.k(), c.h()], &[o.q()]);
                    (
                        key,
                        TypeSpec {
                            a: plant.a(),
                            b: plant.b(),
                            k: c.k(),
                            h: c.h(),
                            btp: None,
                            q: o.q(),
                            alpha: 0.0,
                            c: 0.0,
                            beta_min: 0.0,
                        },
                    )
                }
                _ => return Ok(None),
            };
            let ((t, new), spec) = spec;
            type_of.push(t);
            if new {
                max_m = max_m.max(plant.b().ncols());
                table.insert(&spec);
            }
        }
        drop(dedup);
        debug_assert_eq!(resilient, table_is_resilient(followers));

        let mut builder = AttackTableBuilder::default();
        let raw: Vec<(Slot, Slot)> = followers
            .iter()
            .map(|f| {
                let m = f.plant.n_inputs();
                (
                    slot(&mut builder, &f.actuator, m),
                    slot(&mut builder, &f.observer_attacks, l),
                )
            })
            .collect();
        let (attacks, to_off) = builder.finish(max_m.max(l))?;
        let slots: Vec<(u32, u32)> = raw
            .into_iter()
            .map(|(a, o)| (to_off(a), to_off(o)))
            .collect();
        let kernel = Kernel::new(
            resilient,
            layout,
            exo.s(),
            graph,
            table,
            &type_of,
            &slots,
            attacks,
            leader_mask.map(|mk| (mk.phi(), mk.sigma(), mk.delta(), mk.offset().to_vec())),
            follower_mask.map(|mk| (mk.phi(), mk.sigma(), mk.offset().to_vec())),
        )?;
        Ok(Some(kernel))
    }

    /// The type index of every follower.
    pub(crate) fn type_indices(&self) -> Vec<u32> {
        self.foll.iter().map(|f| f.ty).collect()
    }

    /// Number of distinct follower types.
    pub(crate) fn n_types(&self) -> usize {
        self.types.types.len()
    }
}

/// Whether the followers use the resilient protocol (debug check).
fn table_is_resilient(followers: &[Follower]) -> bool {
    matches!(
        followers.first().map(|f| &f.controller_kind),
        Some(ControllerKind::Resilient(_))
    )
}
