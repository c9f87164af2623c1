//! Exponentially growing classes: the paper's EU-FDI (Definition 5), the
//! super-exponential and the sign-switching attack.

use super::{
    Attack, AttackSignal, PlantError, TimeOrigin, Window, check_same_len, check_vector, fill,
    min_opt, scaled_exp,
};

/// The paper's exponentially unbounded false-data injection (Definition 5):
/// γⱼ(t) = kⱼ·exp(κⱼ·τ) on the window, 0 outside, with τ = t
/// ([`TimeOrigin::Absolute`], the default and the case study's form) or
/// τ = t − onset ([`TimeOrigin::Onset`]).
#[derive(Debug, Clone, PartialEq)]
pub struct EuFdi {
    k: Vec<f64>,
    kappa: Vec<f64>,
    window: Window,
    origin: TimeOrigin,
}

impl EuFdi {
    /// Gains `k` and rates `kappa` (same length d ≥ 1, finite; any sign).
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::Dimension`],
    /// [`PlantError::NonFiniteVector`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, AttackSignal, EuFdi, TimeOrigin, Window};
    ///
    /// // Follower 1's actuator attack in the case study: γ = (2.3e^{0.12t}, −1.7e^{0.27t}) from 8 s.
    /// let a = EuFdi::new(vec![2.3, -1.7], vec![0.12, 0.27], Window::from_onset(8.0)?)?;
    /// assert_eq!((a.k(), a.kappa(), a.dim()), (&[2.3, -1.7][..], &[0.12, 0.27][..], 2));
    /// assert_eq!((a.window().onset(), a.time_origin()), (8.0, TimeOrigin::Absolute));
    /// assert_eq!(a.component(7.99, 0), 0.0); // off before the onset
    /// let t = 10.0;
    /// assert!((a.component(t, 0) - 2.3 * (0.12 * t).exp()).abs() < 1e-14);
    /// let mut g = [0.0; 2];
    /// a.eval(t, &mut g);
    /// assert_eq!(g, [a.component(t, 0), a.component(t, 1)]);
    /// // The jump at onset is the only breakpoint; the bound over [8, 10] is at t = 10.
    /// assert_eq!(a.next_breakpoint(0.0), Some(8.0));
    /// assert_eq!(a.next_breakpoint(8.0), None);
    /// let b = a.bound_hint(0.0, 10.0).unwrap();
    /// assert!((b - 1.7 * 2.7f64.exp()).abs() < 1e-12);
    /// // Time since onset: γ(onset) = k, continuous growth from there.
    /// let local = a.clone().with_time_origin(TimeOrigin::Onset);
    /// assert_eq!(local.component(8.0, 0), 2.3);
    /// // Products beyond f64::MAX saturate to ±inf only when the true value does.
    /// let big = EuFdi::new(vec![1e-300], vec![1.0], Window::default())?;
    /// assert!(big.component(1000.0, 0).is_finite()); // 1e-300·e^{1000} ≈ 2e134
    /// assert_eq!(AttackSignal::from(a).dim(), 2);
    /// assert!(EuFdi::new(vec![1.0], vec![1.0, 2.0], Window::default()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(k: Vec<f64>, kappa: Vec<f64>, window: Window) -> Result<Self, PlantError> {
        check_vector("EU-FDI", "k", &k)?;
        check_same_len("kappa", k.len(), &kappa)?;
        check_vector("EU-FDI", "kappa", &kappa)?;
        Ok(Self {
            k,
            kappa,
            window,
            origin: TimeOrigin::Absolute,
        })
    }

    /// Sets the time origin of the exponent.
    /// See the example on [`EuFdi::new`].
    #[must_use]
    pub fn with_time_origin(mut self, origin: TimeOrigin) -> Self {
        self.origin = origin;
        self
    }

    /// Gains k.
    /// See the example on [`EuFdi::new`].
    pub fn k(&self) -> &[f64] {
        &self.k
    }
    /// Rates κ.
    /// See the example on [`EuFdi::new`].
    pub fn kappa(&self) -> &[f64] {
        &self.kappa
    }
    /// Active window. See the example on [`EuFdi::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// Time origin of the exponent.
    /// See the example on [`EuFdi::new`].
    pub fn time_origin(&self) -> TimeOrigin {
        self.origin
    }

    /// γⱼ(t) (0 for j ≥ d). See the example on [`EuFdi::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if !self.window.contains(t) || j >= self.k.len() {
            return 0.0;
        }
        scaled_exp(
            self.k[j],
            self.kappa[j] * self.origin.local(&self.window, t),
        )
    }

    pub(super) fn dim_(&self) -> usize {
        self.k.len()
    }
    /// exp is monotone in τ, so the supremum is at an end of the interval.
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        let Some((lo, hi)) = self.window.clip(t0, t1) else {
            return 0.0;
        };
        let (a, b) = (
            self.origin.local(&self.window, lo),
            self.origin.local(&self.window, hi),
        );
        (0..self.k.len())
            .map(|j| scaled_exp(self.k[j].abs(), (self.kappa[j] * a).max(self.kappa[j] * b)))
            .fold(0.0, f64::max)
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(EuFdi);

/// Super-exponential growth γⱼ(t) = kⱼ·exp(cⱼ·τ²) on the window, τ per
/// [`TimeOrigin`] (default absolute t). Grows faster than any k·exp(κt):
/// outside the EU-FDI class of Definition 5, for the attack-envelope study
/// against the compensator's exp(−cᵢt²) term.
#[derive(Debug, Clone, PartialEq)]
pub struct SuperExponential {
    k: Vec<f64>,
    c: Vec<f64>,
    window: Window,
    origin: TimeOrigin,
}

impl SuperExponential {
    /// Gains k and quadratic rates c (same length d ≥ 1, finite).
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::Dimension`],
    /// [`PlantError::NonFiniteVector`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, SuperExponential, TimeOrigin, Window};
    ///
    /// let a = SuperExponential::new(vec![1.0], vec![0.5], Window::from_onset(2.0)?)?;
    /// assert_eq!(a.window().onset(), 2.0);
    /// assert!((a.component(3.0, 0) - 4.5f64.exp()).abs() < 1e-12); // exp(0.5·3²)
    /// let local = a.with_time_origin(TimeOrigin::Onset);
    /// assert!((local.component(3.0, 0) - 0.5f64.exp()).abs() < 1e-15); // exp(0.5·1²)
    /// // Far out it overflows to +inf (the true value exceeds f64::MAX), never NaN.
    /// assert_eq!(local.component(100.0, 0), f64::INFINITY);
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(k: Vec<f64>, c: Vec<f64>, window: Window) -> Result<Self, PlantError> {
        check_vector("super-exponential", "k", &k)?;
        check_same_len("c", k.len(), &c)?;
        check_vector("super-exponential", "c", &c)?;
        Ok(Self {
            k,
            c,
            window,
            origin: TimeOrigin::Absolute,
        })
    }
    /// Sets the time origin. See the example on [`SuperExponential::new`].
    #[must_use]
    pub fn with_time_origin(mut self, origin: TimeOrigin) -> Self {
        self.origin = origin;
        self
    }
    /// Active window. See the example on [`SuperExponential::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`SuperExponential::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if !self.window.contains(t) || j >= self.k.len() {
            return 0.0;
        }
        let tau = self.origin.local(&self.window, t);
        scaled_exp(self.k[j], self.c[j] * tau * tau)
    }
    pub(super) fn dim_(&self) -> usize {
        self.k.len()
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        let Some((lo, hi)) = self.window.clip(t0, t1) else {
            return 0.0;
        };
        let (a, b) = (
            self.origin.local(&self.window, lo),
            self.origin.local(&self.window, hi),
        );
        let sq_max = (a * a).max(b * b);
        let sq_min = if a <= 0.0 && b >= 0.0 {
            0.0
        } else {
            (a * a).min(b * b)
        };
        (0..self.k.len())
            .map(|j| {
                let c = self.c[j];
                scaled_exp(
                    self.k[j].abs(),
                    if c >= 0.0 { c * sq_max } else { c * sq_min },
                )
            })
            .fold(0.0, f64::max)
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(SuperExponential);

/// A sign-switching attack: γ(t) = s(t)·γ_inner(t) on the window, 0 outside,
/// where the square wave s(t) is +1 for the first `duty` fraction of each
/// period (counted from onset) and −1 for the rest.
#[derive(Debug, Clone, PartialEq)]
pub struct SignSwitch {
    inner: Box<AttackSignal>,
    period: f64,
    duty: f64,
    window: Window,
}

impl SignSwitch {
    /// Square-wave multiplier of `inner` with `period` > 0 and `duty` in
    /// (0, 1) (0.5 for a symmetric wave).
    ///
    /// # Errors
    /// [`PlantError::InvalidParameter`] for a bad period or duty.
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, AttackSignal, ConstantBias, SignSwitch, Window};
    ///
    /// let inner: AttackSignal = ConstantBias::new(vec![2.0], Window::default())?.into();
    /// // Period 1 s, +1 for the first 25 %, then −1.
    /// let a = SignSwitch::new(inner.clone(), 1.0, 0.25, Window::default())?;
    /// assert_eq!((a.inner(), a.window().onset()), (&inner, 0.0));
    /// assert_eq!((a.sign(0.1), a.sign(0.5)), (1.0, -1.0));
    /// assert_eq!((a.component(1.1, 0), a.component(1.5, 0)), (2.0, -2.0));
    /// // The switching times are breakpoints.
    /// assert_eq!(a.next_breakpoint(0.1), Some(0.25));
    /// assert_eq!(a.next_breakpoint(0.25), Some(1.0));
    /// assert_eq!(a.bound_hint(0.0, 10.0), Some(2.0));
    /// assert!(SignSwitch::new(inner, 1.0, 1.0, Window::default()).is_err()); // duty in (0, 1)
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(
        inner: AttackSignal,
        period: f64,
        duty: f64,
        window: Window,
    ) -> Result<Self, PlantError> {
        if !(period.is_finite() && period > 0.0) {
            return Err(PlantError::InvalidParameter {
                what: "period",
                value: period,
                requirement: "finite and > 0",
            });
        }
        if !(duty > 0.0 && duty < 1.0) {
            return Err(PlantError::InvalidParameter {
                what: "duty",
                value: duty,
                requirement: "in (0, 1)",
            });
        }
        Ok(Self {
            inner: Box::new(inner),
            period,
            duty,
            window,
        })
    }
    /// The attack being switched.
    /// See the example on [`SignSwitch::new`].
    pub fn inner(&self) -> &AttackSignal {
        &self.inner
    }
    /// Active window. See the example on [`SignSwitch::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// The square wave s(t) ∈ {+1, −1} (for t in the window).
    /// See the example on [`SignSwitch::new`].
    #[inline]
    pub fn sign(&self, t: f64) -> f64 {
        let phase = ((t - self.window.onset) / self.period).rem_euclid(1.0);
        if phase < self.duty { 1.0 } else { -1.0 }
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`SignSwitch::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if !self.window.contains(t) {
            return 0.0;
        }
        self.sign(t) * self.inner.component(t, j)
    }
    pub(super) fn dim_(&self) -> usize {
        self.inner.dim()
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        match self.window.clip(t0, t1) {
            Some((lo, hi)) => self.inner.bound_hint(lo, hi).unwrap_or(f64::INFINITY),
            None => 0.0,
        }
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        let own = if self.window.contains(t) {
            let (o, p) = (self.window.onset, self.period);
            let k = ((t - o) / p).floor();
            let cands = [
                o + k * p + self.duty * p,
                o + (k + 1.0) * p,
                o + (k + 2.0) * p,
            ];
            let next = cands.into_iter().find(|&c| c > t);
            match (next, self.window.end) {
                (Some(n), Some(e)) => Some(n.min(e)),
                (n, e) => n.or(e),
            }
        } else {
            self.window.next_breakpoint(t)
        };
        min_opt(own, self.inner.next_breakpoint(t))
    }
}
impl_attack!(SignSwitch);
