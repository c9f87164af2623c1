//! False-data-injection attack signals γ(t), evaluated component-wise into a
//! caller's buffer.
//!
//! Every class is active on a [`Window`] `[onset, end)` and is exactly zero
//! outside it. Classes whose formula is written in absolute time (the paper's
//! EU-FDI, the super-exponential and the sinusoid) take a [`TimeOrigin`]; the
//! others are defined in the local time τ = t − onset.
//!
//! # Overflow
//! Growth terms k·exp(a) are evaluated so that the result is ±inf only when
//! |k·exp(a)| exceeds `f64::MAX` (to rounding): when exp(a) alone overflows or
//! underflows the product is formed as sign(k)·exp(ln|k| + a). A zero
//! coefficient gives exactly 0. Polynomials (Horner's rule) and sums of
//! attacks are exact to rounding while every term is representable; when a
//! term overflows the result is that term's infinity, and a sum of two
//! overflowing terms of opposite sign (whose true value f64 cannot determine)
//! gives NaN. `eval` never panics for any `t` (a NaN `t` is outside every
//! window and gives 0).

use crate::PlantError;
use paboc_numeric::SplitMix64;

/// An attack signal γ: ℝ → ℝᵈ evaluated into a buffer.
///
/// `eval` is a pure function of `t` (no internal state, no allocation), so
/// integrators may call it at any stage time in any order. The trait is
/// object safe: `Box<dyn Attack>` works.
pub trait Attack {
    /// Dimension d of γ(t).
    /// See the examples on [`EuFdi::new`] and [`AttackSum::new`].
    fn dim(&self) -> usize;

    /// Writes γ(t) into `out` (length d, debug-asserted; in release builds
    /// only the first min(d, out.len()) entries are written).
    /// See the examples on [`EuFdi::new`] and [`AttackSum::new`].
    fn eval(&self, t: f64, out: &mut [f64]);

    /// An upper bound B ≥ sup_{t ∈ [t0, t1]} maxⱼ |γⱼ(t)|, for step-size
    /// control of stiff integrators and compensator analysis; `None` (the
    /// default) if unknown. The bounds of this crate are exact suprema or
    /// tight over-estimates (see each class), possibly `+inf`.
    /// See the examples on [`EuFdi::new`] and [`AttackSum::new`].
    fn bound_hint(&self, t0: f64, t1: f64) -> Option<f64> {
        let _ = (t0, t1);
        None
    }

    /// The first time strictly after `t` at which γ may jump (onsets, ends,
    /// sign switches), so an integrator can stop there; `None` if there is
    /// none (the default).
    /// See the examples on [`EuFdi::new`] and [`AttackSum::new`].
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        let _ = t;
        None
    }
}

impl<A: Attack + ?Sized> Attack for &A {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        (**self).eval(t, out)
    }
    fn bound_hint(&self, t0: f64, t1: f64) -> Option<f64> {
        (**self).bound_hint(t0, t1)
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        (**self).next_breakpoint(t)
    }
}

impl<A: Attack + ?Sized> Attack for Box<A> {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        (**self).eval(t, out)
    }
    fn bound_hint(&self, t0: f64, t1: f64) -> Option<f64> {
        (**self).bound_hint(t0, t1)
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        (**self).next_breakpoint(t)
    }
}

/// The active interval `[onset, end)` of an attack; `end = None` means the
/// attack never stops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Window {
    onset: f64,
    end: Option<f64>,
}

impl Default for Window {
    /// Active from t = 0 on.
    fn default() -> Self {
        Self {
            onset: 0.0,
            end: None,
        }
    }
}

impl Window {
    /// `[onset, end)`.
    ///
    /// # Errors
    /// [`PlantError::InvalidWindow`] unless `onset` is finite and `end`, if
    /// given, is finite and > `onset`.
    ///
    /// # Example
    /// ```
    /// use paboc_plant::Window;
    ///
    /// let w = Window::new(8.0, Some(10.0))?;
    /// assert_eq!((w.onset(), w.end()), (8.0, Some(10.0)));
    /// assert!(!w.contains(7.9) && w.contains(8.0) && !w.contains(10.0)); // [8, 10)
    /// let open = Window::from_onset(8.0)?;
    /// assert!(open.contains(1e9) && open.end().is_none());
    /// assert!(!open.contains(f64::NAN));
    /// assert_eq!(Window::default().onset(), 0.0);
    /// assert!(Window::new(8.0, Some(8.0)).is_err()); // empty
    /// assert!(Window::from_onset(f64::INFINITY).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(onset: f64, end: Option<f64>) -> Result<Self, PlantError> {
        let ok = onset.is_finite() && end.is_none_or(|e| e.is_finite() && e > onset);
        if !ok {
            return Err(PlantError::InvalidWindow { onset, end });
        }
        Ok(Self { onset, end })
    }

    /// `[onset, ∞)`.
    /// See the example on [`Window::new`].
    ///
    /// # Errors
    /// [`PlantError::InvalidWindow`] for a non-finite `onset`.
    pub fn from_onset(onset: f64) -> Result<Self, PlantError> {
        Self::new(onset, None)
    }

    /// The onset time.
    /// See the example on [`Window::new`].
    pub fn onset(&self) -> f64 {
        self.onset
    }

    /// The end time, if any (exclusive).
    /// See the example on [`Window::new`].
    pub fn end(&self) -> Option<f64> {
        self.end
    }

    /// Whether `onset ≤ t < end`.
    /// See the example on [`Window::new`].
    #[inline]
    pub fn contains(&self, t: f64) -> bool {
        t >= self.onset && self.end.is_none_or(|e| t < e)
    }

    /// The intersection of `[t0, t1]` (either order) with the closure of the
    /// window, or `None` if empty.
    fn clip(&self, t0: f64, t1: f64) -> Option<(f64, f64)> {
        let (a, b) = if t0 <= t1 { (t0, t1) } else { (t1, t0) };
        let lo = a.max(self.onset);
        let hi = self.end.map_or(b, |e| b.min(e));
        (lo <= hi).then_some((lo, hi))
    }

    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        if t < self.onset {
            Some(self.onset)
        } else {
            self.end.filter(|&e| t < e)
        }
    }
}

/// Which time a closed-form attack's formula uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum TimeOrigin {
    /// Absolute time t: the paper's literal form; the signal jumps at onset
    /// to its value k·exp(κ·onset). The default.
    #[default]
    Absolute,
    /// Time since onset, t − onset.
    Onset,
}

impl TimeOrigin {
    #[inline]
    fn local(self, window: &Window, t: f64) -> f64 {
        match self {
            Self::Absolute => t,
            Self::Onset => t - window.onset,
        }
    }
}

/// k·exp(arg), ±inf only if the true value is not representable (see the
/// module docs); 0 for k = 0.
#[inline]
pub(crate) fn scaled_exp(k: f64, arg: f64) -> f64 {
    if k == 0.0 {
        return 0.0;
    }
    let e = arg.exp();
    if e.is_finite() && e >= f64::MIN_POSITIVE {
        k * e
    } else {
        k.signum() * (k.abs().ln() + arg).exp()
    }
}

fn check_vector(class: &'static str, what: &'static str, v: &[f64]) -> Result<(), PlantError> {
    if v.is_empty() {
        return Err(PlantError::EmptyAttack { class });
    }
    if let Some((i, &x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        return Err(PlantError::NonFiniteVector {
            what,
            index: i,
            value: x,
        });
    }
    Ok(())
}

fn check_same_len(what: &'static str, expected: usize, v: &[f64]) -> Result<(), PlantError> {
    if v.len() != expected {
        return Err(PlantError::Dimension {
            what,
            expected,
            got: v.len(),
        });
    }
    Ok(())
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0_f64, |m, x| m.max(x.abs()))
}

#[inline]
fn fill(out: &mut [f64], dim: usize, mut f: impl FnMut(usize) -> f64) {
    debug_assert_eq!(out.len(), dim, "attack buffer has the wrong length");
    for (j, o) in out.iter_mut().enumerate().take(dim) {
        *o = f(j);
    }
}

/// Implements [`Attack`] through the class's `component` method.
macro_rules! impl_attack {
    ($ty:ty) => {
        impl Attack for $ty {
            fn dim(&self) -> usize {
                self.dim_()
            }
            fn eval(&self, t: f64, out: &mut [f64]) {
                fill(out, self.dim_(), |j| self.component(t, j));
            }
            fn bound_hint(&self, t0: f64, t1: f64) -> Option<f64> {
                Some(self.bound_(t0, t1))
            }
            fn next_breakpoint(&self, t: f64) -> Option<f64> {
                self.breakpoint_(t)
            }
        }
    };
}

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

    fn dim_(&self) -> usize {
        self.k.len()
    }
    /// exp is monotone in τ, so the supremum is at an end of the interval.
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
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
    fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(EuFdi);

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
    fn dim_(&self) -> usize {
        self.bias.len()
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        if self.window.clip(t0, t1).is_some() {
            max_abs(&self.bias)
        } else {
            0.0
        }
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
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
    fn dim_(&self) -> usize {
        self.slope.len()
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        match self.window.clip(t0, t1) {
            Some((_, hi)) => max_abs(&self.slope) * (hi - self.window.onset),
            None => 0.0,
        }
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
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
    fn dim_(&self) -> usize {
        self.coeffs.len()
    }
    /// Σₖ |cⱼₖ|·τ_maxᵏ (τ ≥ 0 on the window).
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        let Some((_, hi)) = self.window.clip(t0, t1) else {
            return 0.0;
        };
        let tau = hi - self.window.onset;
        self.coeffs
            .iter()
            .map(|c| c.iter().rev().fold(0.0, |acc, &ck| acc * tau + ck.abs()))
            .fold(0.0, f64::max)
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(Polynomial);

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
    fn dim_(&self) -> usize {
        self.amplitude.len()
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        if self.window.clip(t0, t1).is_some() {
            max_abs(&self.amplitude)
        } else {
            0.0
        }
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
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
    fn dim_(&self) -> usize {
        self.amplitude.len()
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        if self.window.clip(t0, t1).is_some() {
            max_abs(&self.amplitude)
        } else {
            0.0
        }
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(BoundedDerivative);

/// Most grid values (nodes × components) a [`RandomWalk`] may precompute
/// (10⁷, 80 MB).
pub const MAX_RANDOM_WALK_VALUES: usize = 10_000_000;

/// A seeded Gaussian random walk: Wⱼ(onset) = 0 and, on the grid
/// tₖ = onset + k·h, Wⱼ(tₖ₊₁) = Wⱼ(tₖ) + σⱼ·√h·Nₖⱼ with Nₖⱼ standard normal
/// from SplitMix64 + Box–Muller seeded by `seed`. Between nodes the value is
/// interpolated linearly, so `eval(t)` is a continuous pure function of t on
/// the window (a discretised Brownian motion with variance σⱼ²·(t − onset)
/// at the nodes). The grid covers [onset, t_grid] with t_grid = min(end,
/// horizon) of those given; beyond t_grid (if the window is longer) the last
/// value is held. Same seed → same signal (bit-for-bit on one platform; libm
/// `ln`/`cos` may differ in the last bit across platforms).
#[derive(Debug, Clone, PartialEq)]
pub struct RandomWalk {
    sigma: Vec<f64>,
    step: f64,
    seed: u64,
    window: Window,
    n_nodes: usize,
    /// Node-major: `values[k * d + j]` = Wⱼ(tₖ).
    values: Vec<f64>,
}

impl RandomWalk {
    /// Intensities σ ≥ 0 (per √s, length d ≥ 1), grid step h > 0, optional
    /// `horizon` (absolute time) and seed. At least one of `horizon` and the
    /// window's end must be given.
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`], [`PlantError::NonFiniteVector`],
    /// [`PlantError::InvalidParameter`] (σ < 0, h ≤ 0 or non-finite, horizon
    /// not finite or not > onset), [`PlantError::MissingHorizon`],
    /// [`PlantError::TooManyNodes`] if the grid would exceed
    /// [`MAX_RANDOM_WALK_VALUES`].
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, RandomWalk, Window};
    ///
    /// let w = RandomWalk::new(vec![1.0, 0.0], 0.1, Some(10.0), 7, Window::from_onset(0.0)?)?;
    /// assert_eq!((w.sigma(), w.step(), w.seed()), (&[1.0, 0.0][..], 0.1, 7));
    /// assert_eq!((w.n_nodes(), w.window().onset()), (101, 0.0)); // nodes 0, 0.1, …, 10
    /// assert_eq!(w.component(0.0, 0), 0.0); // W(onset) = 0
    /// assert_eq!(w.component(5.0, 1), 0.0); // σ = 0: no motion
    /// // Linear between nodes, and the same seed gives the same signal.
    /// let mid = 0.5 * (w.component(0.1, 0) + w.component(0.2, 0));
    /// assert!((w.component(0.15, 0) - mid).abs() < 1e-12);
    /// let again = RandomWalk::new(vec![1.0, 0.0], 0.1, Some(10.0), 7, Window::from_onset(0.0)?)?;
    /// assert_eq!(again.component(3.33, 0), w.component(3.33, 0));
    /// // The bound is the largest bracketing node value.
    /// assert!(w.bound_hint(0.0, 10.0).unwrap() >= w.component(3.33, 0).abs());
    /// // Either a horizon or a window end is needed to size the grid.
    /// assert!(RandomWalk::new(vec![1.0], 0.1, None, 7, Window::default()).is_err());
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(
        sigma: Vec<f64>,
        step: f64,
        horizon: Option<f64>,
        seed: u64,
        window: Window,
    ) -> Result<Self, PlantError> {
        check_vector("random walk", "sigma", &sigma)?;
        if let Some(&s) = sigma.iter().find(|s| **s < 0.0) {
            return Err(PlantError::InvalidParameter {
                what: "sigma",
                value: s,
                requirement: "≥ 0",
            });
        }
        if !(step.is_finite() && step > 0.0) {
            return Err(PlantError::InvalidParameter {
                what: "step",
                value: step,
                requirement: "finite and > 0",
            });
        }
        if let Some(h) = horizon
            && !(h.is_finite() && h > window.onset)
        {
            return Err(PlantError::InvalidParameter {
                what: "horizon",
                value: h,
                requirement: "finite and > onset",
            });
        }
        let t_grid = match (horizon, window.end) {
            (Some(h), Some(e)) => h.min(e),
            (Some(h), None) => h,
            (None, Some(e)) => e,
            (None, None) => return Err(PlantError::MissingHorizon),
        };
        let d = sigma.len();
        let intervals = ((t_grid - window.onset) / step).ceil();
        let max_nodes = (MAX_RANDOM_WALK_VALUES / d) as f64;
        if intervals + 1.0 > max_nodes {
            return Err(PlantError::TooManyNodes {
                nodes: intervals + 1.0,
                components: d,
                max_values: MAX_RANDOM_WALK_VALUES,
            });
        }
        let n_nodes = intervals as usize + 1;
        let mut values = vec![0.0; n_nodes * d];
        let mut rng = SplitMix64::new(seed);
        let sq = step.sqrt();
        let mut spare: Option<f64> = None;
        for k in 1..n_nodes {
            for j in 0..d {
                let z = match spare.take() {
                    Some(z) => z,
                    None => {
                        let (a, b) = rng.normal_pair();
                        spare = Some(b);
                        a
                    }
                };
                values[k * d + j] = values[(k - 1) * d + j] + sigma[j] * sq * z;
            }
        }
        Ok(Self {
            sigma,
            step,
            seed,
            window,
            n_nodes,
            values,
        })
    }
    /// Intensities σ.
    /// See the example on [`RandomWalk::new`].
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }
    /// Grid step h.
    /// See the example on [`RandomWalk::new`].
    pub fn step(&self) -> f64 {
        self.step
    }
    /// The seed.
    /// See the example on [`RandomWalk::new`].
    pub fn seed(&self) -> u64 {
        self.seed
    }
    /// Number of grid nodes (including the one at onset).
    /// See the example on [`RandomWalk::new`].
    pub fn n_nodes(&self) -> usize {
        self.n_nodes
    }
    /// Active window. See the example on [`RandomWalk::new`].
    pub fn window(&self) -> Window {
        self.window
    }
    /// γⱼ(t) (0 for j ≥ d). See the example on [`RandomWalk::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        let d = self.sigma.len();
        if !self.window.contains(t) || j >= d {
            return 0.0;
        }
        let s = (t - self.window.onset) / self.step;
        let last = self.n_nodes - 1;
        let kf = s.floor();
        if kf >= last as f64 {
            return self.values[last * d + j];
        }
        let k = kf as usize;
        let frac = s - kf;
        let (w0, w1) = (self.values[k * d + j], self.values[(k + 1) * d + j]);
        w0 + frac * (w1 - w0)
    }
    fn dim_(&self) -> usize {
        self.sigma.len()
    }
    /// The largest |node value| among the nodes bracketing the interval
    /// (exact for a piecewise-linear signal).
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        let Some((lo, hi)) = self.window.clip(t0, t1) else {
            return 0.0;
        };
        let last = self.n_nodes - 1;
        let idx = |t: f64| (((t - self.window.onset) / self.step).max(0.0)) as usize;
        let k0 = idx(lo).min(last);
        let k1 = (idx(hi) + 1).min(last);
        let d = self.sigma.len();
        max_abs(&self.values[k0 * d..(k1 + 1) * d])
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(RandomWalk);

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
    fn dim_(&self) -> usize {
        self.k.len()
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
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
    fn breakpoint_(&self, t: f64) -> Option<f64> {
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
    fn dim_(&self) -> usize {
        self.inner.dim()
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        match self.window.clip(t0, t1) {
            Some((lo, hi)) => self.inner.bound_hint(lo, hi).unwrap_or(f64::INFINITY),
            None => 0.0,
        }
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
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

fn min_opt(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    match (a, b) {
        (Some(x), Some(y)) => Some(x.min(y)),
        (x, y) => x.or(y),
    }
}

/// The sum γ = Σₚ γₚ of attacks of the same dimension (each part keeps its
/// own window).
#[derive(Debug, Clone, PartialEq)]
pub struct AttackSum {
    parts: Vec<AttackSignal>,
    dim: usize,
}

impl AttackSum {
    /// The sum of `parts` (at least one; all of the same dimension).
    ///
    /// # Errors
    /// [`PlantError::EmptyAttack`] for no parts, [`PlantError::Dimension`]
    /// for a part of another dimension than the first.
    ///
    /// # Example
    /// ```
    /// use paboc_plant::{Attack, AttackSignal, AttackSum, ConstantBias, Ramp, Window};
    ///
    /// let bias: AttackSignal = ConstantBias::new(vec![1.0], Window::default())?.into();
    /// let ramp: AttackSignal = Ramp::new(vec![2.0], Window::from_onset(5.0)?)?.into();
    /// let a = AttackSum::new(vec![bias, ramp])?;
    /// assert_eq!((a.parts().len(), a.dim()), (2, 1));
    /// assert_eq!((a.component(4.0, 0), a.component(6.0, 0)), (1.0, 3.0));
    /// assert_eq!(a.next_breakpoint(0.0), Some(5.0)); // the ramp's onset
    /// assert_eq!(a.bound_hint(0.0, 6.0), Some(3.0)); // sum of the parts' bounds
    /// // Parts of different dimensions are rejected; so is an empty sum.
    /// let two: AttackSignal = ConstantBias::new(vec![1.0, 1.0], Window::default())?.into();
    /// assert!(AttackSum::new(vec![a.parts()[0].clone(), two]).is_err());
    /// assert!(AttackSum::new(vec![]).is_err());
    /// // AttackSignal dispatches every class, Zero(d) is γ ≡ 0.
    /// let sig = AttackSignal::Sum(a);
    /// assert_eq!(sig.component(6.0, 0), 3.0);
    /// let zero = AttackSignal::Zero(2);
    /// let mut g = [9.0; 2];
    /// zero.eval(1.0, &mut g);
    /// assert_eq!((g, zero.bound_hint(0.0, 1.0)), ([0.0; 2], Some(0.0)));
    /// # Ok::<(), paboc_plant::PlantError>(())
    /// ```
    pub fn new(parts: Vec<AttackSignal>) -> Result<Self, PlantError> {
        let Some(first) = parts.first() else {
            return Err(PlantError::EmptyAttack { class: "sum" });
        };
        let dim = first.dim();
        if let Some(p) = parts.iter().find(|p| p.dim() != dim) {
            return Err(PlantError::Dimension {
                what: "sum part",
                expected: dim,
                got: p.dim(),
            });
        }
        Ok(Self { parts, dim })
    }
    /// The parts.
    /// See the example on [`AttackSum::new`].
    pub fn parts(&self) -> &[AttackSignal] {
        &self.parts
    }
    /// γⱼ(t) = Σₚ γₚⱼ(t).
    /// See the example on [`AttackSum::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        self.parts.iter().map(|p| p.component(t, j)).sum()
    }
    fn dim_(&self) -> usize {
        self.dim
    }
    fn bound_(&self, t0: f64, t1: f64) -> f64 {
        self.parts
            .iter()
            .map(|p| p.bound_hint(t0, t1).unwrap_or(f64::INFINITY))
            .sum()
    }
    fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.parts
            .iter()
            .fold(None, |acc, p| min_opt(acc, p.next_breakpoint(t)))
    }
}
impl_attack!(AttackSum);

/// Every attack class of this crate in one enum, so scenario files can build
/// attacks without trait objects. Implements [`Attack`] by dispatch.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum AttackSignal {
    /// No attack: γ ≡ 0 of the given dimension.
    Zero(usize),
    /// [`EuFdi`], the paper's Definition 5.
    EuFdi(EuFdi),
    /// [`ConstantBias`].
    Constant(ConstantBias),
    /// [`Ramp`].
    Ramp(Ramp),
    /// [`Polynomial`].
    Polynomial(Polynomial),
    /// [`Sinusoid`].
    Sinusoid(Sinusoid),
    /// [`BoundedDerivative`].
    BoundedDerivative(BoundedDerivative),
    /// [`RandomWalk`].
    RandomWalk(RandomWalk),
    /// [`SuperExponential`].
    SuperExponential(SuperExponential),
    /// [`SignSwitch`].
    SignSwitch(SignSwitch),
    /// [`AttackSum`].
    Sum(AttackSum),
}

macro_rules! dispatch {
    ($self:ident, $a:ident => $e:expr, zero($d:ident) => $z:expr) => {
        match $self {
            AttackSignal::Zero($d) => $z,
            AttackSignal::EuFdi($a) => $e,
            AttackSignal::Constant($a) => $e,
            AttackSignal::Ramp($a) => $e,
            AttackSignal::Polynomial($a) => $e,
            AttackSignal::Sinusoid($a) => $e,
            AttackSignal::BoundedDerivative($a) => $e,
            AttackSignal::RandomWalk($a) => $e,
            AttackSignal::SuperExponential($a) => $e,
            AttackSignal::SignSwitch($a) => $e,
            AttackSignal::Sum($a) => $e,
        }
    };
}

impl AttackSignal {
    /// γⱼ(t) (0 for j ≥ d). See the example on [`AttackSum::new`].
    #[inline]
    pub fn component(&self, t: f64, j: usize) -> f64 {
        dispatch!(self, a => a.component(t, j), zero(_d) => 0.0)
    }
}

impl Attack for AttackSignal {
    fn dim(&self) -> usize {
        dispatch!(self, a => a.dim_(), zero(d) => *d)
    }
    fn eval(&self, t: f64, out: &mut [f64]) {
        dispatch!(self, a => a.eval(t, out), zero(d) => fill(out, *d, |_| 0.0))
    }
    fn bound_hint(&self, t0: f64, t1: f64) -> Option<f64> {
        dispatch!(self, a => Some(a.bound_(t0, t1)), zero(_d) => Some(0.0))
    }
    fn next_breakpoint(&self, t: f64) -> Option<f64> {
        dispatch!(self, a => a.breakpoint_(t), zero(_d) => None)
    }
}

macro_rules! from_class {
    ($($ty:ident => $var:ident),* $(,)?) => {
        $(impl From<$ty> for AttackSignal {
            fn from(a: $ty) -> Self {
                AttackSignal::$var(a)
            }
        })*
    };
}
from_class!(
    EuFdi => EuFdi,
    ConstantBias => Constant,
    Ramp => Ramp,
    Polynomial => Polynomial,
    Sinusoid => Sinusoid,
    BoundedDerivative => BoundedDerivative,
    RandomWalk => RandomWalk,
    SuperExponential => SuperExponential,
    SignSwitch => SignSwitch,
    AttackSum => Sum,
);
