//! Oscillating classes: the sinusoid and the bounded-derivative attack.

use super::{Attack, PlantError, TimeOrigin, Window, check_same_len, check_vector, fill, max_abs};

/// Sinusoid γⱼ(t) = aⱼ·sin(ωⱼ·τ + φⱼ) on the window, τ per [`TimeOrigin`]
/// (default absolute t).
#[derive(Debug, Clone, PartialEq)]
pub struct Sinusoid {
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    phase: Vec<f64>,
    window: Window,
    origin: TimeOrigin,
}

impl Sinusoid {
    /// Amplitudes a, angular frequencies ω (rad/s) and phases φ (rad), all of
    /// length d ≥ 1 and finite.
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::Dimension`],
    /// [`PlantError::NonFiniteVector`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, Sinusoid, TimeOrigin, Window};
    /// use std::f64::consts::FRAC_PI_2;
    ///
    /// let a = Sinusoid::new(vec![2.0], vec![FRAC_PI_2], vec![0.0], Window::from_onset(1.0)?)?;
    /// assert_eq!(a.window().onset(), 1.0);
    /// // Absolute time (default): 2·sin(π/2·1) = 2 at the onset t = 1.
    /// assert!((a.component(1.0, 0) - 2.0).abs() < 1e-15);
    /// let local = a.with_time_origin(TimeOrigin::Onset);
    /// assert!(local.component(1.0, 0).abs() < 1e-15); // sin(0)
    /// assert!(local.bound_hint(0.0, 10.0).unwrap() <= 2.0);
    /// assert!(Sinusoid::new(vec![1.0], vec![1.0], vec![], Window::default()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(
        amplitude: Vec<f64>,
        omega: Vec<f64>,
        phase: Vec<f64>,
        window: Window,
    ) -> Result<Self, PlantError> {
        check_vector("sinusoid", "amplitude", &amplitude)?;
        check_same_len("omega", amplitude.len(), &omega)?;
        check_same_len("phase", amplitude.len(), &phase)?;
        check_vector("sinusoid", "omega", &omega)?;
        check_vector("sinusoid", "phase", &phase)?;
        Ok(Self {
            amplitude,
            omega,
            phase,
            window,
            origin: TimeOrigin::Absolute,
        })
    }
    /// Sets the time origin. See the example on [`Sinusoid::new`].
    #[must_use]
    pub fn with_time_origin(mut self, origin: TimeOrigin) -> Self {
        self.origin = origin;
        self
    }
    /// Active window. See the example on [`Sinusoid::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`Sinusoid::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if !self.window.contains(t) || j >= self.amplitude.len() {
            return 0.0;
        }
        let tau = self.origin.local(&self.window, t);
        self.amplitude[j] * (self.omega[j] * tau + self.phase[j]).sin()
    }
    pub(super) fn dim_(&self) -> usize {
        self.amplitude.len()
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        if self.window.clip(t0, t1).is_some() {
            max_abs(&self.amplitude)
        } else {
            0.0
        }
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(Sinusoid);

/// A smooth attack with bounded rate, γⱼ(t) = aⱼ·sin(ωⱼ·(t − onset)) on the
/// window, validated so that |γ̇ⱼ| ≤ |aⱼ|·ωⱼ ≤ `rate_bound` everywhere inside
/// the window. It starts from 0 at onset (continuous there); it jumps back to
/// 0 at `end` if one is set.
#[derive(Debug, Clone, PartialEq)]
pub struct BoundedDerivative {
    amplitude: Vec<f64>,
    omega: Vec<f64>,
    rate_bound: f64,
    window: Window,
}

impl BoundedDerivative {
    /// Amplitudes a and angular frequencies ω ≥ 0 (length d ≥ 1) with
    /// |aⱼ|·ωⱼ ≤ `rate_bound` for every j.
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::Dimension`],
    /// [`PlantError::NonFiniteVector`], [`PlantError::InvalidParameter`] for a
    /// negative ω or a non-finite or negative `rate_bound`,
    /// [`PlantError::RateBoundExceeded`] naming the first component with
    /// |aⱼ|·ωⱼ > `rate_bound`.
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, BoundedDerivative, Window};
    ///
    /// // |γ̇| ≤ |a|·ω = 0.5·2 = 1 ≤ rate_bound.
    /// let a = BoundedDerivative::new(vec![0.5], vec![2.0], 1.0, Window::from_onset(3.0)?)?;
    /// assert_eq!((a.rate_bound(), a.window().onset()), (1.0, 3.0));
    /// assert_eq!(a.component(3.0, 0), 0.0); // starts from 0
    /// // Finite-difference slope stays within the bound.
    /// let h = 1e-6;
    /// for k in 0..100 {
    ///     let t = 3.0 + 0.1 * f64::from(k);
    ///     assert!(((a.component(t + h, 0) - a.component(t, 0)) / h).abs() <= 1.0 + 1e-6);
    /// }
    /// assert!(a.bound_hint(0.0, 100.0).unwrap() <= 0.5);
    /// // |a|·ω = 2 > 1 is rejected.
    /// assert!(BoundedDerivative::new(vec![1.0], vec![2.0], 1.0, Window::default()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(
        amplitude: Vec<f64>,
        omega: Vec<f64>,
        rate_bound: f64,
        window: Window,
    ) -> Result<Self, PlantError> {
        check_vector("bounded-derivative", "amplitude", &amplitude)?;
        check_same_len("omega", amplitude.len(), &omega)?;
        check_vector("bounded-derivative", "omega", &omega)?;
        if !(rate_bound.is_finite() && rate_bound >= 0.0) {
            return Err(PlantError::InvalidParameter {
                what: "rate_bound",
                value: rate_bound,
                requirement: "finite and ≥ 0",
            });
        }
        for (j, (&a, &w)) in amplitude.iter().zip(&omega).enumerate() {
            if w < 0.0 {
                return Err(PlantError::InvalidParameter {
                    what: "omega",
                    value: w,
                    requirement: "≥ 0",
                });
            }
            if a.abs() * w > rate_bound {
                return Err(PlantError::RateBoundExceeded {
                    component: j,
                    amplitude: a,
                    omega: w,
                    rate_bound,
                });
            }
        }
        Ok(Self {
            amplitude,
            omega,
            rate_bound,
            window,
        })
    }
    /// The validated bound on |γ̇ⱼ|. See the example on [`BoundedDerivative::new`].
    pub fn rate_bound(&self) -> f64 {
        self.rate_bound
    }
    /// Active window. See the example on [`BoundedDerivative::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`BoundedDerivative::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if !self.window.contains(t) || j >= self.amplitude.len() {
            return 0.0;
        }
        self.amplitude[j] * (self.omega[j] * (t - self.window.onset)).sin()
    }
    pub(super) fn dim_(&self) -> usize {
        self.amplitude.len()
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        if self.window.clip(t0, t1).is_some() {
            max_abs(&self.amplitude)
        } else {
            0.0
        }
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(BoundedDerivative);
