//! The `[masks]` table: the leader and follower masks' parameters and the
//! mask kind.

use toml::Spanned;

use super::{Ctx, MaskSpec, Masking};
use crate::scenario::ScenarioError;
use crate::scenario::raw;

impl Ctx<'_> {
    /// The leader mask, the follower mask and the masking kind; `l` is the
    /// exosystem dimension.
    pub(super) fn masks(
        &self,
        raw_masks: Option<&Spanned<raw::RawMasks>>,
        l: usize,
    ) -> Result<(Option<MaskSpec>, Option<MaskSpec>, Masking), ScenarioError> {
        let masks = raw_masks.map(Spanned::get_ref);
        let leader_mask = match masks.and_then(|m| m.leader.as_ref()) {
            Some(mk) => Some(self.mask(mk, "masks.leader", l, true)?),
            None => None,
        };
        let follower_mask = match masks.and_then(|m| m.follower.as_ref()) {
            Some(mk) => Some(self.mask(mk, "masks.follower", l, false)?),
            None => None,
        };
        let masking = match raw_masks {
            Some(m) => self.masking(m, l)?,
            None => Masking::default(),
        };
        Ok((leader_mask, follower_mask, masking))
    }

    fn mask(
        &self,
        mk: &Spanned<raw::RawMask>,
        field: &str,
        l: usize,
        leader: bool,
    ) -> Result<MaskSpec, ScenarioError> {
        let r = mk.get_ref();
        let phi = self.positive(&r.phi, &format!("{field}.phi"))?;
        let sigma = self.positive(&r.sigma, &format!("{field}.sigma"))?;
        let delta = match (&r.delta, leader) {
            (Some(d), true) => Some(self.positive(d, &format!("{field}.delta"))?),
            (None, true) => {
                return Err(self.err(
                    mk.span(),
                    format!("{field}.delta"),
                    "the leader mask needs δ (`delta`)",
                ));
            }
            (Some(d), false) => {
                return Err(self.err(
                    d.span(),
                    format!("{field}.delta"),
                    "the follower mask has no δ: its offset decays as exp(−ϑⱼ(t))",
                ));
            }
            (None, false) => None,
        };
        let offset = self.vector(&r.offset, &format!("{field}.offset"), l)?;
        if let Some(k) = offset.iter().position(|x| *x == 0.0) {
            return Err(self.err(
                r.offset.span(),
                format!("{field}.offset"),
                format!("entry {} is 0: every entry of ℘ must be non-zero", k + 1),
            ));
        }
        Ok(MaskSpec {
            phi,
            sigma,
            delta,
            offset,
        })
    }
}
