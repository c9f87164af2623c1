//! Privacy masks (the paper's Definition 8): what a sender
//! transmits instead of its true state.

use crate::ObserverError;
use crate::error::{check_len, positive};

/// A privacy mask h(t, x): the value a sender transmits at time t in place of
/// its true state x.
///
/// `aux` is a scalar side input owned by the sender: for follower masks the
/// sender's adaptive gain ϑⱼ(t); leader masks and [`NoMask`] ignore it.
/// Implementations must not allocate (they are called once per sender per
/// right-hand-side evaluation).
pub trait Mask {
    /// Dimension l of the masked vector.
    /// See the examples on [`LeaderMask::new`] and [`FollowerMask::new`].
    fn dim(&self) -> usize;

    /// Writes h(t, x) into `out`.
    /// See the examples on [`LeaderMask::new`] and [`FollowerMask::new`].
    ///
    /// # Errors
    /// [`ObserverError::DimensionMismatch`] if `x` or `out` is not of length
    /// [`Mask::dim`].
    fn apply(&self, t: f64, x: &[f64], aux: f64, out: &mut [f64]) -> Result<(), ObserverError>;
}

impl<M: Mask + ?Sized> Mask for &M {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn apply(&self, t: f64, x: &[f64], aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        (**self).apply(t, x, aux, out)
    }
}

impl<M: Mask + ?Sized> Mask for Box<M> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn apply(&self, t: f64, x: &[f64], aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        (**self).apply(t, x, aux, out)
    }
}

fn offset(wp: Vec<f64>) -> Result<Vec<f64>, ObserverError> {
    if wp.is_empty() {
        return Err(ObserverError::DimensionMismatch {
            what: "mask offset",
            expected: 1,
            got: 0,
        });
    }
    if let Some((component, &value)) = wp
        .iter()
        .enumerate()
        .find(|(_, v)| !v.is_finite() || **v == 0.0)
    {
        return Err(ObserverError::InvalidOffset { component, value });
    }
    Ok(wp)
}

/// The leader mask hˡ(t, x_r) = (1 + φˡe^{−σˡt})(x_r + ℘ˡe^{−δˡt}),
/// component-wise in ℘ˡ.
///
/// Validation: φˡ > 0, σˡ > 0, δˡ > 0, all finite; every component of ℘ˡ
/// finite and non-zero (component-wise, not merely ℘ˡ ≠ 0 as a vector: a zero
/// component k would transmit (1 + φe^{−σt})x_k, which reveals x_k = 0 exactly
/// and makes C1 fail at x_k = 0 for that component). See `docs/masks.md` for
/// which of Definition 8's conditions hold for which x.
#[derive(Debug, Clone, PartialEq)]
pub struct LeaderMask {
    phi: f64,
    sigma: f64,
    delta: f64,
    wp: Vec<f64>,
}

impl LeaderMask {
    /// Validates and builds the mask; the dimension is `wp.len()`.
    ///
    /// # Errors
    /// [`ObserverError::InvalidParameter`] for φ, σ or δ not > 0 and finite;
    /// [`ObserverError::InvalidOffset`] for a zero or non-finite ℘ component;
    /// [`ObserverError::DimensionMismatch`] for an empty ℘.
    ///
    /// # Example
    /// ```
    /// use paboc_observer::{LeaderMask, Mask};
    ///
    /// let h = LeaderMask::new(0.5, 0.3, 0.2, vec![1.0, -1.0])?;
    /// assert_eq!((h.phi(), h.sigma(), h.delta()), (0.5, 0.3, 0.2));
    /// assert_eq!((h.offset(), h.dim()), (&[1.0, -1.0][..], 2));
    /// // hˡ(t, x) = (1 + φe^{−σt})(x + ℘e^{−δt}): at t = 0 this is 1.5·(x + ℘) ≠ x (C1) ...
    /// let mut out = [0.0; 2];
    /// h.apply(0.0, &[2.0, 3.0], 0.0, &mut out)?;
    /// assert_eq!(out, [4.5, 3.0]);
    /// // ... and |h − x| decays to 0 (C5 for this x): at t = 100 it is below 1e-8.
    /// h.apply(100.0, &[2.0, 3.0], 0.0, &mut out)?;
    /// assert!((out[0] - 2.0).abs() < 1e-8 && (out[1] - 3.0).abs() < 1e-8);
    /// // Wrong lengths and invalid parameters are errors.
    /// assert!(h.apply(0.0, &[2.0], 0.0, &mut out).is_err());
    /// assert!(LeaderMask::new(0.5, 0.3, 0.2, vec![1.0, 0.0]).is_err()); // zero ℘ component
    /// assert!(LeaderMask::new(-0.5, 0.3, 0.2, vec![1.0]).is_err());
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(
        phi: f64,
        sigma: f64,
        delta: f64,
        wp: impl Into<Vec<f64>>,
    ) -> Result<Self, ObserverError> {
        Ok(Self {
            phi: positive("phi", phi)?,
            sigma: positive("sigma", sigma)?,
            delta: positive("delta", delta)?,
            wp: offset(wp.into())?,
        })
    }

    /// φˡ.
    /// See the example on [`LeaderMask::new`].
    #[must_use]
    pub fn phi(&self) -> f64 {
        self.phi
    }
    /// σˡ.
    /// See the example on [`LeaderMask::new`].
    #[must_use]
    pub fn sigma(&self) -> f64 {
        self.sigma
    }
    /// δˡ.
    /// See the example on [`LeaderMask::new`].
    #[must_use]
    pub fn delta(&self) -> f64 {
        self.delta
    }
    /// ℘ˡ.
    /// See the example on [`LeaderMask::new`].
    #[must_use]
    pub fn offset(&self) -> &[f64] {
        &self.wp
    }
}

impl Mask for LeaderMask {
    fn dim(&self) -> usize {
        self.wp.len()
    }

    fn apply(&self, t: f64, x: &[f64], _aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        check_len("leader mask input", self.wp.len(), x.len())?;
        check_len("leader mask output", self.wp.len(), out.len())?;
        let gain = 1.0 + self.phi * (-self.sigma * t).exp();
        let decay = (-self.delta * t).exp();
        for ((o, &xk), &wk) in out.iter_mut().zip(x).zip(&self.wp) {
            *o = gain * (xk + wk * decay);
        }
        Ok(())
    }
}

/// The follower mask hᶠ(t, ζⱼ) = (1 + φᶠe^{−σᶠt})(ζⱼ + ℘ᶠe^{−ϑⱼ(t)}),
/// where ϑⱼ is the *sender's* adaptive gain, passed as `aux` to
/// [`Mask::apply`].
///
/// Validation: φᶠ > 0, σᶠ > 0, finite; every component of ℘ᶠ finite and
/// non-zero. Note (see `docs/masks.md`): the offset decays only as fast as
/// ϑⱼ grows; since ϑⱼ is non-decreasing but converges to a finite value in
/// the attack-free case, hᶠ − ζⱼ → (1 + 0)·℘ᶠe^{−ϑⱼ(∞)} ≠ 0 then.
#[derive(Debug, Clone, PartialEq)]
pub struct FollowerMask {
    phi: f64,
    sigma: f64,
    wp: Vec<f64>,
}

impl FollowerMask {
    /// Validates and builds the mask; the dimension is `wp.len()`.
    ///
    /// # Errors
    /// As [`LeaderMask::new`].
    ///
    /// # Example
    /// ```
    /// use paboc_observer::{FollowerMask, Mask};
    ///
    /// let h = FollowerMask::new(0.5, 0.3, vec![-1.0])?;
    /// assert_eq!((h.phi(), h.sigma(), h.offset(), h.dim()), (0.5, 0.3, &[-1.0][..], 1));
    /// // hᶠ(t, ζ) = (1 + φe^{−σt})(ζ + ℘e^{−ϑ}), ϑ the sender's gain passed as `aux`.
    /// let mut out = [0.0];
    /// h.apply(0.0, &[2.0], 0.0, &mut out)?;
    /// assert_eq!(out, [1.5 * (2.0 - 1.0)]);
    /// h.apply(0.0, &[2.0], 2f64.ln(), &mut out)?; // e^{−ϑ} = 1/2
    /// assert!((out[0] - 1.5 * 1.5).abs() < 1e-15);
    /// // The offset decays only as ϑ grows: with ϑ fixed, h − ζ → ℘e^{−ϑ} ≠ 0.
    /// h.apply(1e3, &[2.0], 2f64.ln(), &mut out)?;
    /// assert!((out[0] - 1.5).abs() < 1e-15);
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(phi: f64, sigma: f64, wp: impl Into<Vec<f64>>) -> Result<Self, ObserverError> {
        Ok(Self {
            phi: positive("phi", phi)?,
            sigma: positive("sigma", sigma)?,
            wp: offset(wp.into())?,
        })
    }

    /// φᶠ.
    /// See the example on [`FollowerMask::new`].
    #[must_use]
    pub fn phi(&self) -> f64 {
        self.phi
    }
    /// σᶠ.
    /// See the example on [`FollowerMask::new`].
    #[must_use]
    pub fn sigma(&self) -> f64 {
        self.sigma
    }
    /// ℘ᶠ.
    /// See the example on [`FollowerMask::new`].
    #[must_use]
    pub fn offset(&self) -> &[f64] {
        &self.wp
    }
}

impl Mask for FollowerMask {
    fn dim(&self) -> usize {
        self.wp.len()
    }

    fn apply(&self, t: f64, x: &[f64], aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        check_len("follower mask input", self.wp.len(), x.len())?;
        check_len("follower mask output", self.wp.len(), out.len())?;
        let gain = 1.0 + self.phi * (-self.sigma * t).exp();
        let decay = (-aux).exp();
        for ((o, &xk), &wk) in out.iter_mut().zip(x).zip(&self.wp) {
            *o = gain * (xk + wk * decay);
        }
        Ok(())
    }
}

/// The additive decaying mask h(t, x) = x + ℘e^{−δt} (component-wise in ℘).
///
/// Used by the DC-microgrid case with offsets that sum to zero over the
/// senders, so that the average of what is sent equals the true average at
/// every t (the dynamic-consensus observer estimates an average). Definition 8:
/// C4 (h strictly increasing in x) and C5 (|h − x| = |℘ₖ|e^{−δt} strictly
/// decreasing to 0) hold for every x; C1 (h(0, x) ≠ x) holds exactly for the
/// components with ℘ₖ ≠ 0 (a zero offset, allowed so that zero-sum offset sets
/// can include it, transmits that component unmasked).
#[derive(Debug, Clone, PartialEq)]
pub struct AdditiveMask {
    offset: Vec<f64>,
    decay: f64,
}

impl AdditiveMask {
    /// The mask with offsets ℘ (finite, any sign, dimension ℘.len() ≥ 1) and
    /// decay rate δ (> 0, finite).
    ///
    /// # Errors
    /// [`ObserverError::InvalidParameter`] for a non-finite offset or a decay
    /// rate that is not > 0 and finite; [`ObserverError::DimensionMismatch`]
    /// for an empty ℘.
    ///
    /// # Example
    /// ```
    /// use paboc_observer::{AdditiveMask, Mask};
    /// let h = AdditiveMask::new(vec![0.5], 2.0)?;
    /// assert_eq!((h.offset(), h.decay(), h.dim()), (&[0.5][..], 2.0, 1));
    /// let mut out = [0.0];
    /// h.apply(0.0, &[48.0], 0.0, &mut out)?;
    /// assert_eq!(out, [48.5]);
    /// h.apply(1.0, &[48.0], 0.0, &mut out)?; // x + ℘e^{−δt}
    /// assert!((out[0] - (48.0 + 0.5 * (-2.0f64).exp())).abs() < 1e-12);
    /// assert!(AdditiveMask::new(vec![0.5], 0.0).is_err()); // δ must be > 0
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(offset: impl Into<Vec<f64>>, decay: f64) -> Result<Self, ObserverError> {
        let offset = offset.into();
        if offset.is_empty() {
            return Err(ObserverError::DimensionMismatch {
                what: "mask offset",
                expected: 1,
                got: 0,
            });
        }
        if let Some((_, value)) = paboc_numeric::first_non_finite(&offset) {
            return Err(ObserverError::InvalidParameter {
                name: "mask offset",
                value,
                requirement: "finite",
            });
        }
        Ok(Self {
            offset,
            decay: positive("mask decay", decay)?,
        })
    }

    /// ℘.
    /// See the example on [`AdditiveMask::new`].
    #[must_use]
    pub fn offset(&self) -> &[f64] {
        &self.offset
    }

    /// δ.
    /// See the example on [`AdditiveMask::new`].
    #[must_use]
    pub fn decay(&self) -> f64 {
        self.decay
    }
}

impl Mask for AdditiveMask {
    fn dim(&self) -> usize {
        self.offset.len()
    }

    fn apply(&self, t: f64, x: &[f64], _aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        check_len("additive mask input", self.offset.len(), x.len())?;
        check_len("additive mask output", self.offset.len(), out.len())?;
        let decay = (-self.decay * t).exp();
        for ((o, &xk), &wk) in out.iter_mut().zip(x).zip(&self.offset) {
            *o = xk + wk * decay;
        }
        Ok(())
    }
}

/// The identity mask h(t, x) = x (no privacy; used for the unmasked ξᵢ).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NoMask {
    dim: usize,
}

impl NoMask {
    /// The identity mask of dimension `dim`.
    ///
    /// # Example
    /// ```
    /// use paboc_observer::{Mask, NoMask};
    ///
    /// let h = NoMask::new(2);
    /// let mut out = [0.0; 2];
    /// h.apply(5.0, &[1.0, -2.0], 9.0, &mut out)?;
    /// assert_eq!((out, h.dim()), ([1.0, -2.0], 2));
    /// assert!(h.apply(0.0, &[1.0], 0.0, &mut out).is_err());
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    #[must_use]
    pub fn new(dim: usize) -> Self {
        Self { dim }
    }
}

impl Mask for NoMask {
    fn dim(&self) -> usize {
        self.dim
    }

    fn apply(&self, _t: f64, x: &[f64], _aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        check_len("mask input", self.dim, x.len())?;
        check_len("mask output", self.dim, out.len())?;
        out.copy_from_slice(x);
        Ok(())
    }
}

/// Applies one mask to `count = states.len() / mask.dim()` senders stacked in
/// `states` (sender k occupies `states[k*l..(k+1)*l]`), writing the
/// transmitted values to `out` in the same layout.
///
/// `aux` is either empty (every sender's aux is 0, e.g. for leader masks) or
/// holds one value per sender (the senders' ϑⱼ for follower masks).
/// Allocation-free.
///
/// # Errors
/// [`ObserverError::DimensionMismatch`] if `states.len()` is not a multiple of
/// l, `out.len() != states.len()`, or `aux` is neither empty nor of length
/// `count`; a zero-dimensional mask is rejected the same way.
///
/// # Example
/// ```
/// use paboc_observer::{mask_all, FollowerMask, Mask};
///
/// // Two senders of dimension 1 with gains ϑ₁ = 0, ϑ₂ = ln 4.
/// let h = FollowerMask::new(1.0, 1.0, vec![2.0])?;
/// let mut out = [0.0; 2];
/// mask_all(&h, 0.0, &[1.0, 3.0], &[0.0, 4f64.ln()], &mut out)?;
/// // (1 + 1)(x + 2e^{−ϑ}): 2·(1 + 2) and 2·(3 + 0.5).
/// assert!((out[0] - 6.0).abs() < 1e-15 && (out[1] - 7.0).abs() < 1e-15);
/// // Same as applying the mask sender by sender.
/// let mut one = [0.0];
/// h.apply(0.0, &[3.0], 4f64.ln(), &mut one)?;
/// assert_eq!(one[0], out[1]);
/// // `aux` must be empty or one value per sender.
/// assert!(mask_all(&h, 0.0, &[1.0, 3.0], &[0.0], &mut out).is_err());
/// # Ok::<(), paboc_observer::ObserverError>(())
/// ```
pub fn mask_all<M: Mask + ?Sized>(
    mask: &M,
    t: f64,
    states: &[f64],
    aux: &[f64],
    out: &mut [f64],
) -> Result<(), ObserverError> {
    let l = mask.dim();
    if l == 0 {
        return Err(ObserverError::DimensionMismatch {
            what: "mask dimension",
            expected: 1,
            got: 0,
        });
    }
    if !states.len().is_multiple_of(l) {
        return Err(ObserverError::DimensionMismatch {
            what: "stacked states (multiple of the mask dimension)",
            expected: (states.len() / l + 1) * l,
            got: states.len(),
        });
    }
    check_len("stacked masked output", states.len(), out.len())?;
    let count = states.len() / l;
    if !aux.is_empty() {
        check_len("aux (one value per sender)", count, aux.len())?;
    }
    for (k, (x, o)) in states
        .chunks_exact(l)
        .zip(out.chunks_exact_mut(l))
        .enumerate()
    {
        let a = if aux.is_empty() { 0.0 } else { aux[k] };
        mask.apply(t, x, a, o)?;
    }
    Ok(())
}
