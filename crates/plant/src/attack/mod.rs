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
/// module docs); 0 for k = 0. [`paboc_numeric::exp_times`] with ±inf for its
/// `None`.
#[inline]
pub(crate) fn scaled_exp(k: f64, arg: f64) -> f64 {
    paboc_numeric::exp_times(arg, k).unwrap_or(f64::INFINITY.copysign(k))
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

mod growth;
mod periodic;
mod polynomial;
mod random_walk;

pub use growth::{EuFdi, SignSwitch, SuperExponential};
pub use periodic::{BoundedDerivative, Sinusoid};
pub use polynomial::{ConstantBias, Polynomial, Ramp};
pub use random_walk::{MAX_RANDOM_WALK_VALUES, RandomWalk};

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
    pub(super) fn dim_(&self) -> usize {
        self.dim
    }
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
        self.parts
            .iter()
            .map(|p| p.bound_hint(t0, t1).unwrap_or(f64::INFINITY))
            .sum()
    }
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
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
