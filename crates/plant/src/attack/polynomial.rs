//! Polynomial-in-time classes: constant bias, ramp and general polynomial.

use super::{Attack, PlantError, Window, check_vector, fill, max_abs};

/// Constant bias γⱼ(t) = bⱼ on the window.
#[derive(Debug, Clone, PartialEq)]
pub struct ConstantBias {
    bias: Vec<f64>,
    window: Window,
}

impl ConstantBias {
    /// Bias vector b (d ≥ 1, finite).
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::NonFiniteVector`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, ConstantBias, Window};
    ///
    /// let a = ConstantBias::new(vec![0.5, -2.0], Window::new(1.0, Some(2.0))?)?;
    /// assert_eq!((a.bias(), a.window().end()), (&[0.5, -2.0][..], Some(2.0)));
    /// assert_eq!((a.component(1.5, 1), a.component(2.0, 1), a.component(1.5, 7)), (-2.0, 0.0, 0.0));
    /// assert_eq!(a.bound_hint(0.0, 5.0), Some(2.0));
    /// assert_eq!((a.next_breakpoint(0.0), a.next_breakpoint(1.0)), (Some(1.0), Some(2.0)));
    /// assert!(ConstantBias::new(vec![], Window::default()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(bias: Vec<f64>, window: Window) -> Result<Self, PlantError> {
        check_vector("constant bias", "bias", &bias)?;
        Ok(Self { bias, window })
    }
    /// The bias b. See the example on [`ConstantBias::new`].
    pub fn bias(&self) -> &[f64] {
        &self.bias
    }
    /// Active window. See the example on [`ConstantBias::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`ConstantBias::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if self.window.contains(t) {
            self.bias.get(j).copied().unwrap_or(0.0)
        } else {
            0.0
        }
    }
    pub(super) fn dim_(&self) -> usize {
        self.bias.len()
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        if self.window.clip(t0, t1).is_some() {
            max_abs(&self.bias)
        } else {
            0.0
        }
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(ConstantBias);

/// Ramp γⱼ(t) = sⱼ·(t − onset) on the window (continuous at onset).
#[derive(Debug, Clone, PartialEq)]
pub struct Ramp {
    slope: Vec<f64>,
    window: Window,
}

impl Ramp {
    /// Slopes s (d ≥ 1, finite).
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::NonFiniteVector`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, Ramp, Window};
    ///
    /// let a = Ramp::new(vec![3.0], Window::from_onset(2.0)?)?;
    /// assert_eq!((a.slope(), a.window().onset()), (&[3.0][..], 2.0));
    /// // γ(t) = s·(t − onset): continuous at the onset.
    /// assert_eq!((a.component(2.0, 0), a.component(4.0, 0)), (0.0, 6.0));
    /// assert_eq!(a.bound_hint(0.0, 4.0), Some(6.0));
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(slope: Vec<f64>, window: Window) -> Result<Self, PlantError> {
        check_vector("ramp", "slope", &slope)?;
        Ok(Self { slope, window })
    }
    /// The slopes s. See the example on [`Ramp::new`].
    pub fn slope(&self) -> &[f64] {
        &self.slope
    }
    /// Active window. See the example on [`Ramp::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`Ramp::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if self.window.contains(t) {
            self.slope
                .get(j)
                .map_or(0.0, |s| s * (t - self.window.onset))
        } else {
            0.0
        }
    }
    pub(super) fn dim_(&self) -> usize {
        self.slope.len()
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        match self.window.clip(t0, t1) {
            Some((_, hi)) => max_abs(&self.slope) * (hi - self.window.onset),
            None => 0.0,
        }
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(Ramp);

/// Polynomial γⱼ(t) = Σₖ cⱼₖ·(t − onset)ᵏ on the window (Horner's rule).
/// Components may have different degrees; an empty coefficient list is the
/// zero polynomial.
#[derive(Debug, Clone, PartialEq)]
pub struct Polynomial {
    coeffs: Vec<Vec<f64>>,
    window: Window,
}

impl Polynomial {
    /// `coeffs[j] = [c_j0, c_j1, …]` in increasing powers, one list per
    /// component (d ≥ 1 lists, finite entries).
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`] for no components,
    /// [`PlantError::NonFiniteVector`] (`index` is the power).
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, Polynomial, Window};
    ///
    /// // γ₀(τ) = 1 − 2τ + τ², γ₁ ≡ 0 (empty list), τ = t − 1.
    /// let a = Polynomial::new(vec![vec![1.0, -2.0, 1.0], vec![]], Window::from_onset(1.0)?)?;
    /// assert_eq!((a.coeffs()[0].len(), a.window().onset(), a.dim()), (3, 1.0, 2));
    /// assert_eq!(a.component(4.0, 0), 4.0); // (τ − 1)² at τ = 3
    /// assert_eq!(a.component(4.0, 1), 0.0);
    /// // Σₖ |cₖ|·τ_maxᵏ = 1 + 6 + 9 over τ ∈ [0, 3] (a tight over-estimate of sup |γ| = 4).
    /// assert_eq!(a.bound_hint(0.0, 4.0), Some(16.0));
    /// assert!(Polynomial::new(vec![vec![f64::NAN]], Window::default()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(coeffs: Vec<Vec<f64>>, window: Window) -> Result<Self, PlantError> {
        if coeffs.is_empty() {
            return Err(PlantError::EmptyAttack {
                class: "polynomial",
            });
        }
        for c in &coeffs {
            if let Some((i, &x)) = c.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(PlantError::NonFiniteVector {
                    what: "polynomial coefficient",
                    index: i,
                    value: x,
                });
            }
        }
        Ok(Self { coeffs, window })
    }
    /// Coefficients per component, increasing powers. See the example on
    /// [`Polynomial::new`].
    pub fn coeffs(&self) -> &[Vec<f64>] {
        &self.coeffs
    }
    /// Active window. See the example on [`Polynomial::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`Polynomial::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        if !self.window.contains(t) {
            return 0.0;
        }
        let Some(c) = self.coeffs.get(j) else {
            return 0.0;
        };
        let tau = t - self.window.onset;
        c.iter().rev().fold(0.0, |acc, &ck| acc * tau + ck)
    }
    pub(super) fn dim_(&self) -> usize {
        self.coeffs.len()
    }
    /// Σₖ |cⱼₖ|·τ_maxᵏ (τ ≥ 0 on the window).
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        let Some((_, hi)) = self.window.clip(t0, t1) else {
            return 0.0;
        };
        let tau = hi - self.window.onset;
        self.coeffs
            .iter()
            .map(|c| c.iter().rev().fold(0.0, |acc, &ck| acc * tau + ck.abs()))
            .fold(0.0, f64::max)
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(Polynomial);
