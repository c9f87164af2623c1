//! The resilient and standard (eq. 31) distributed observers.

use crate::ObserverError;
use crate::error::check_len;
use nalgebra::DMatrix;

pub use paboc_numeric::exp_times;

/// Dimension up to which [`DistributedObserver::step`] keeps its RK4 stages
/// on the stack; larger observers fall back to one heap allocation per step.
pub const STACK_DIM: usize = 32;

fn check_finite(what: &'static str, v: &[f64]) -> Result<(), ObserverError> {
    match paboc_numeric::first_non_finite(v) {
        Some((index, value)) => Err(ObserverError::NonFinite { what, index, value }),
        None => Ok(()),
    }
}

/// The shared capability of the two observers: one follower's observer
/// ζ̇ᵢ = Sζᵢ + coupling(ϑᵢ, ξᵢ) + γᴼᴸᵢ, ϑ̇ᵢ = qᵢ ξᵢᵀξᵢ, driven by a
/// containment error `xi` computed by the caller with
/// [`crate::containment_error`] (masked or unmasked).
///
/// `attack` is the additive observer-layer injection γᴼᴸᵢ(t): a slice of
/// length l, or empty for "no attack".
pub trait DistributedObserver {
    /// Dimension l of ζᵢ (the order of S).
    /// See the example on [`ResilientObserver::new`].
    fn dim(&self) -> usize;

    /// Writes ζ̇ᵢ into `dzeta` and returns ϑ̇ᵢ. Allocation-free.
    /// See the example on [`ResilientObserver::new`].
    ///
    /// # Errors
    /// [`ObserverError::DimensionMismatch`] on a wrong slice length,
    /// [`ObserverError::NonFinite`] on a non-finite input or result,
    /// [`ObserverError::Overflow`] when the adaptive coupling is not
    /// representable.
    fn derivative(
        &self,
        zeta: &[f64],
        theta: f64,
        xi: &[f64],
        attack: &[f64],
        dzeta: &mut [f64],
    ) -> Result<f64, ObserverError>;

    /// One sampled-data step of length `dt` for use in a discrete-time loop.
    /// See the example on [`StandardObserver::new`] (and the crate-level example).
    ///
    /// Model: zero-order hold: `xi` and `attack` are held constant over
    /// [t, t + dt] (what a sampled implementation receives). Under the hold
    /// ϑ̇ is constant, so ϑ⁺ = ϑ + dt·q·ξᵀξ exactly; ζ is advanced by one
    /// classical RK4 step of ζ̇ = Sζ + coupling(ϑ(τ), ξ) + γ with the exact
    /// ϑ(τ) in every stage. Local error O(dt⁵) with respect to the held
    /// model; for S with spectral radius ω, RK4 is stable for ω·dt < 2.78
    /// (paper's S: ω = √2). The error with respect to the continuous law
    /// with continuously measured ξ is the sampling error O(dt) of the hold.
    /// Allocation-free for l ≤ [`STACK_DIM`].
    ///
    /// # Errors
    /// [`ObserverError::InvalidParameter`] if `dt` is not > 0 and finite, and
    /// everything [`DistributedObserver::derivative`] returns. On error,
    /// `zeta` and `theta` are left unchanged.
    fn step(
        &self,
        dt: f64,
        zeta: &mut [f64],
        theta: &mut f64,
        xi: &[f64],
        attack: &[f64],
    ) -> Result<(), ObserverError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(ObserverError::InvalidParameter {
                name: "dt",
                value: dt,
                requirement: "> 0 and finite",
            });
        }
        let l = self.dim();
        check_len("zeta", l, zeta.len())?;
        let mut stack = [0.0_f64; 3 * STACK_DIM];
        let mut heap;
        let buf: &mut [f64] = if l <= STACK_DIM {
            &mut stack[..3 * l]
        } else {
            heap = vec![0.0; 3 * l];
            &mut heap
        };
        let (acc, rest) = buf.split_at_mut(l);
        let (stage, k) = rest.split_at_mut(l);
        let th = *theta;
        // Stage 1.
        let dth = self.derivative(zeta, th, xi, attack, k)?;
        for a in 0..l {
            acc[a] = k[a];
            stage[a] = zeta[a] + 0.5 * dt * k[a];
        }
        // Stage 2.
        self.derivative(stage, th + 0.5 * dt * dth, xi, attack, k)?;
        for a in 0..l {
            acc[a] += 2.0 * k[a];
            stage[a] = zeta[a] + 0.5 * dt * k[a];
        }
        // Stage 3.
        self.derivative(stage, th + 0.5 * dt * dth, xi, attack, k)?;
        for a in 0..l {
            acc[a] += 2.0 * k[a];
            stage[a] = zeta[a] + dt * k[a];
        }
        // Stage 4.
        self.derivative(stage, th + dt * dth, xi, attack, k)?;
        for a in 0..l {
            acc[a] = zeta[a] + dt / 6.0 * (acc[a] + k[a]);
        }
        check_finite("zeta after step", acc)?;
        zeta.copy_from_slice(acc);
        *theta = th + dt * dth;
        Ok(())
    }
}

fn validate(s: &DMatrix<f64>, q: f64) -> Result<(), ObserverError> {
    if s.nrows() != s.ncols() || s.nrows() == 0 {
        return Err(ObserverError::NotSquare {
            rows: s.nrows(),
            cols: s.ncols(),
        });
    }
    for c in 0..s.ncols() {
        for r in 0..s.nrows() {
            let v = s[(r, c)];
            if !v.is_finite() {
                return Err(ObserverError::NonFiniteMatrix {
                    name: "S",
                    row: r,
                    col: c,
                    value: v,
                });
            }
        }
    }
    if !(q.is_finite() && q > 0.0) {
        return Err(ObserverError::InvalidParameter {
            name: "q",
            value: q,
            requirement: "> 0 and finite",
        });
    }
    Ok(())
}

/// Shared body: checks, Sζ + γ into `dzeta`, returns q·ξᵀξ.
fn linear_part(
    s: &DMatrix<f64>,
    q: f64,
    zeta: &[f64],
    theta: f64,
    xi: &[f64],
    attack: &[f64],
    dzeta: &mut [f64],
) -> Result<f64, ObserverError> {
    let l = s.nrows();
    check_len("zeta", l, zeta.len())?;
    check_len("xi", l, xi.len())?;
    check_len("dzeta", l, dzeta.len())?;
    if !attack.is_empty() {
        check_len("attack (or empty)", l, attack.len())?;
    }
    check_finite("zeta", zeta)?;
    check_finite("xi", xi)?;
    check_finite("attack", attack)?;
    if !theta.is_finite() {
        return Err(ObserverError::NonFinite {
            what: "theta",
            index: 0,
            value: theta,
        });
    }
    for (r, d) in dzeta.iter_mut().enumerate() {
        let mut acc = 0.0;
        for (c, &z) in zeta.iter().enumerate() {
            acc += s[(r, c)] * z;
        }
        *d = acc + if attack.is_empty() { 0.0 } else { attack[r] };
    }
    let dtheta = q * xi.iter().map(|x| x * x).sum::<f64>();
    if !dtheta.is_finite() {
        return Err(ObserverError::NonFinite {
            what: "dtheta",
            index: 0,
            value: dtheta,
        });
    }
    Ok(dtheta)
}

/// The attack-resilient observer of follower i (the paper's Section III):
///
/// ```text
/// ζ̇ᵢ = Sζᵢ + exp(ϑᵢ) ξ̆ᵢ + γᴼᴸᵢ,   ϑ̇ᵢ = qᵢ ξ̆ᵢᵀξ̆ᵢ,   ϑᵢ(0) = 0.
/// ```
///
/// exp(ϑᵢ)ξ̆ᵢ is evaluated with [`exp_times`], so it stays finite whenever the
/// true product is representable even if exp(ϑᵢ) alone is not.
#[derive(Debug, Clone, PartialEq)]
pub struct ResilientObserver {
    s: DMatrix<f64>,
    q: f64,
}

impl ResilientObserver {
    /// Validates and builds the observer for the exosystem matrix `s` and the
    /// adaptation gain `q`.
    ///
    /// # Errors
    /// [`ObserverError::NotSquare`], [`ObserverError::NonFiniteMatrix`],
    /// [`ObserverError::InvalidParameter`] (q not > 0 and finite).
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_observer::{DistributedObserver, ResilientObserver};
    ///
    /// let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
    /// let obs = ResilientObserver::new(s.clone(), 2.0)?;
    /// assert_eq!((obs.dim(), obs.q(), obs.s()), (2, 2.0, &s));
    /// // ζ̇ = Sζ + exp(ϑ)ξ + γ, ϑ̇ = qξᵀξ at ζ = (1, 0), ϑ = ln 2, ξ = (0.5, −1), no attack:
    /// let mut dz = [0.0; 2];
    /// let dtheta = obs.derivative(&[1.0, 0.0], 2f64.ln(), &[0.5, -1.0], &[], &mut dz)?;
    /// assert!((dz[0] - 1.0).abs() < 1e-15 && (dz[1] + 1.0).abs() < 1e-15);
    /// assert!((dtheta - 2.0 * 1.25).abs() < 1e-15);
    /// // An additive observer-layer attack γ enters ζ̇ unchanged.
    /// obs.derivative(&[1.0, 0.0], 2f64.ln(), &[0.5, -1.0], &[10.0, 0.0], &mut dz)?;
    /// assert!((dz[0] - 11.0).abs() < 1e-14);
    /// // exp(800) overflows, exp(800)·1e-300 does not: the product stays finite ...
    /// obs.derivative(&[0.0, 0.0], 800.0, &[1e-300, 0.0], &[], &mut dz)?;
    /// assert!(dz[0].is_finite() && dz[0] > 1e46);
    /// // ... and a product that is not representable is an error, not an infinity.
    /// assert!(obs.derivative(&[0.0, 0.0], 800.0, &[1.0, 0.0], &[], &mut dz).is_err());
    /// assert!(ResilientObserver::new(s, 0.0).is_err()); // q must be > 0
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(s: DMatrix<f64>, q: f64) -> Result<Self, ObserverError> {
        validate(&s, q)?;
        Ok(Self { s, q })
    }

    /// The exosystem matrix S. See the example on [`ResilientObserver::new`].
    #[must_use]
    pub fn s(&self) -> &DMatrix<f64> {
        &self.s
    }

    /// The adaptation gain qᵢ. See the example on [`ResilientObserver::new`].
    #[must_use]
    pub fn q(&self) -> f64 {
        self.q
    }
}

impl DistributedObserver for ResilientObserver {
    fn dim(&self) -> usize {
        self.s.nrows()
    }

    fn derivative(
        &self,
        zeta: &[f64],
        theta: f64,
        xi: &[f64],
        attack: &[f64],
        dzeta: &mut [f64],
    ) -> Result<f64, ObserverError> {
        let dtheta = linear_part(&self.s, self.q, zeta, theta, xi, attack, dzeta)?;
        for (k, (d, &x)) in dzeta.iter_mut().zip(xi).enumerate() {
            let c = exp_times(theta, x).ok_or(ObserverError::Overflow {
                theta,
                component: k,
                xi: x,
            })?;
            *d += c;
            if !d.is_finite() {
                return Err(ObserverError::NonFinite {
                    what: "dzeta",
                    index: k,
                    value: *d,
                });
            }
        }
        Ok(dtheta)
    }
}

/// The standard adaptive observer used for comparison (the paper's eq. 31),
/// with the same additive observer-layer attack:
///
/// ```text
/// ζ̇ᵢ = Sζᵢ + ϑᵢ ξᵢ + γᴼᴸᵢ,   ϑ̇ᵢ = qᵢ ξᵢᵀξᵢ.
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct StandardObserver {
    s: DMatrix<f64>,
    q: f64,
}

impl StandardObserver {
    /// Validates and builds the observer.
    ///
    /// # Errors
    /// As [`ResilientObserver::new`].
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_observer::{DistributedObserver, StandardObserver};
    ///
    /// let obs = StandardObserver::new(DMatrix::zeros(1, 1), 1.0)?;
    /// assert_eq!((obs.dim(), obs.q(), obs.s()[(0, 0)]), (1, 1.0, 0.0));
    /// // Eq. (31): ζ̇ = Sζ + ϑξ, ϑ̇ = qξᵀξ (a linear, not exponential, gain).
    /// let mut dz = [0.0];
    /// assert_eq!(obs.derivative(&[0.0], 3.0, &[2.0], &[], &mut dz)?, 4.0);
    /// assert_eq!(dz, [6.0]);
    ///
    /// // A sampled step with ξ = 1 held: ϑ(τ) = ϑ₀ + τ, so ζ⁺ = ζ + ξ(ϑ₀dt + dt²/2),
    /// // which RK4 integrates exactly (a quadratic in τ).
    /// let (mut zeta, mut theta) = ([0.0], 0.0);
    /// obs.step(0.1, &mut zeta, &mut theta, &[1.0], &[])?;
    /// assert!((theta - 0.1).abs() < 1e-15 && (zeta[0] - 0.005).abs() < 1e-15);
    /// // A non-positive step is rejected and leaves the state unchanged.
    /// assert!(obs.step(0.0, &mut zeta, &mut theta, &[1.0], &[]).is_err());
    /// assert_eq!(theta, 0.1);
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(s: DMatrix<f64>, q: f64) -> Result<Self, ObserverError> {
        validate(&s, q)?;
        Ok(Self { s, q })
    }

    /// The exosystem matrix S. See the example on [`StandardObserver::new`].
    #[must_use]
    pub fn s(&self) -> &DMatrix<f64> {
        &self.s
    }

    /// The adaptation gain qᵢ. See the example on [`StandardObserver::new`].
    #[must_use]
    pub fn q(&self) -> f64 {
        self.q
    }
}

impl DistributedObserver for StandardObserver {
    fn dim(&self) -> usize {
        self.s.nrows()
    }

    fn derivative(
        &self,
        zeta: &[f64],
        theta: f64,
        xi: &[f64],
        attack: &[f64],
        dzeta: &mut [f64],
    ) -> Result<f64, ObserverError> {
        let dtheta = linear_part(&self.s, self.q, zeta, theta, xi, attack, dzeta)?;
        for (k, (d, &x)) in dzeta.iter_mut().zip(xi).enumerate() {
            *d += theta * x;
            if !d.is_finite() {
                return Err(ObserverError::NonFinite {
                    what: "dzeta",
                    index: k,
                    value: *d,
                });
            }
        }
        Ok(dtheta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_times_matches_direct_product_in_range() {
        for &(t, v) in &[(0.0, 1.5), (3.0, -2.0), (-50.0, 1e300), (700.0, 1e-3)] {
            let direct = f64::exp(t) * v;
            let got = exp_times(t, v).unwrap();
            assert!(
                (got - direct).abs() <= 1e-14 * direct.abs(),
                "{t} {v}: {got} vs {direct}"
            );
        }
    }

    #[test]
    fn exp_times_survives_infinite_gain_with_small_factor() {
        // exp(800) = inf in f64, but exp(800)·1e-300 = exp(800 − 690.7755) ≈ 1.07e47.
        let got = exp_times(800.0, 1e-300).unwrap();
        let expected = (800.0_f64 - 300.0 * std::f64::consts::LN_10).exp();
        assert!(
            (got - expected).abs() <= 1e-12 * expected,
            "{got} vs {expected}"
        );
        let neg = exp_times(800.0, -1e-300).unwrap();
        assert_eq!(neg, -got);
        assert_eq!(exp_times(1e6, 0.0), Some(0.0));
    }

    #[test]
    fn exp_times_reports_true_overflow() {
        assert_eq!(exp_times(710.0, 1.0), None);
        assert_eq!(exp_times(1.0, f64::MAX), None);
        assert!(exp_times(709.0, 1.0).is_some());
    }

    #[test]
    fn resilient_derivative_hand_values() {
        let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
        let obs = ResilientObserver::new(s, 2.0).unwrap();
        let mut dz = [0.0; 2];
        // Sζ = [−2·2, 1·1] = [−4, 1]; exp(ln 3)·ξ = [3, −6]; γ = [0.5, 0.25].
        let dth = obs
            .derivative(
                &[1.0, 2.0],
                3.0_f64.ln(),
                &[1.0, -2.0],
                &[0.5, 0.25],
                &mut dz,
            )
            .unwrap();
        assert!((dz[0] - (-4.0 + 3.0 + 0.5)).abs() < 1e-12);
        assert!((dz[1] - (1.0 - 6.0 + 0.25)).abs() < 1e-12);
        assert!((dth - 2.0 * 5.0).abs() < 1e-12);
        let err = obs
            .derivative(&[1.0, 2.0], 800.0, &[1.0, 0.0], &[], &mut dz)
            .unwrap_err();
        assert!(
            matches!(err, ObserverError::Overflow { component: 0, .. }),
            "{err:?}"
        );
        let err = obs
            .derivative(&[f64::NAN, 2.0], 0.0, &[1.0, 0.0], &[], &mut dz)
            .unwrap_err();
        assert!(
            matches!(
                err,
                ObserverError::NonFinite {
                    what: "zeta",
                    index: 0,
                    ..
                }
            ),
            "{err:?}"
        );
    }

    #[test]
    fn standard_derivative_hand_values() {
        let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
        let obs = StandardObserver::new(s, 1.0).unwrap();
        let mut dz = [0.0; 2];
        let dth = obs
            .derivative(&[1.0, 2.0], 3.0, &[1.0, -2.0], &[], &mut dz)
            .unwrap();
        assert_eq!(dz, [-4.0 + 3.0, 1.0 - 6.0]);
        assert_eq!(dth, 5.0);
    }

    #[test]
    fn builders_reject_bad_input() {
        let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
        assert!(matches!(
            ResilientObserver::new(s.clone(), 0.0),
            Err(ObserverError::InvalidParameter { name: "q", .. })
        ));
        assert!(matches!(
            StandardObserver::new(s, f64::NAN),
            Err(ObserverError::InvalidParameter { .. })
        ));
        assert!(matches!(
            ResilientObserver::new(DMatrix::zeros(2, 3), 1.0),
            Err(ObserverError::NotSquare { .. })
        ));
        let mut bad = DMatrix::zeros(2, 2);
        bad[(1, 0)] = f64::INFINITY;
        assert!(matches!(
            ResilientObserver::new(bad, 1.0),
            Err(ObserverError::NonFiniteMatrix { row: 1, col: 0, .. })
        ));
    }

    #[test]
    fn step_matches_exact_rotation_without_coupling() {
        // ξ = 0, γ = 0: ζ⁺ = e^{S dt} ζ; S = [[0,−2],[1,0]], ω = √2.
        let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
        let obs = ResilientObserver::new(s, 1.0).unwrap();
        let (mut z, mut th) = ([1.0, 0.5], 0.0);
        let dt = 0.01;
        for _ in 0..100 {
            obs.step(dt, &mut z, &mut th, &[0.0, 0.0], &[]).unwrap();
        }
        let w = 2.0_f64.sqrt();
        let exact = [
            (w).cos() - w * 0.5 * (w).sin(),
            0.5 * (w).cos() + (w).sin() / w,
        ];
        assert!(
            (z[0] - exact[0]).abs() < 1e-9 && (z[1] - exact[1]).abs() < 1e-9,
            "{z:?} vs {exact:?}"
        );
        assert_eq!(th, 0.0);
    }

    #[test]
    fn step_is_exact_in_theta_and_fourth_order_in_zeta() {
        // S = 0, held ξ: ζ(dt) = ζ + ξ ∫ exp(ϑ + cτ) dτ = ζ + ξ e^ϑ (e^{c dt} − 1)/c, c = q|ξ|².
        let obs = ResilientObserver::new(DMatrix::zeros(1, 1), 1.0).unwrap();
        let exact = |dt: f64| (1.0_f64 * dt).exp() - 1.0;
        let mut errs = Vec::new();
        for &dt in &[0.2, 0.1] {
            let (mut z, mut th) = ([0.0], 0.0);
            obs.step(dt, &mut z, &mut th, &[1.0], &[]).unwrap();
            assert!((th - dt).abs() < 1e-15);
            errs.push((z[0] - exact(dt)).abs());
        }
        let order = (errs[0] / errs[1]).log2();
        assert!(order > 4.8, "local order {order} (errors {errs:?})");
        let (mut z, mut th) = ([0.0], 0.0);
        assert!(obs.step(-1.0, &mut z, &mut th, &[1.0], &[]).is_err());
    }
}

/// The fixed-gain distributed observer ζ̇ᵢ = Sζᵢ + c·ξᵢ + γᵢ, ϑ̇ᵢ = 0: no
/// adaptation (ϑᵢ is ignored and stays constant).
///
/// With S = 0 and γᵢ = the derivative of a local measurement, this is the
/// dynamic-consensus estimator of the network average used by the
/// conventional DC-microgrid secondary control (Nasirian et al., IEEE TEC
/// 29(4), 2014).
#[derive(Debug, Clone, PartialEq)]
pub struct ConsensusObserver {
    s: DMatrix<f64>,
    gain: f64,
}

impl ConsensusObserver {
    /// Validates and builds the observer for `s` and the coupling gain `gain`
    /// (> 0, finite).
    ///
    /// # Errors
    /// As [`ResilientObserver::new`], with `gain` in the place of q.
    ///
    /// # Example
    /// ```
    /// use nalgebra::DMatrix;
    /// use paboc_observer::{ConsensusObserver, DistributedObserver};
    /// let obs = ConsensusObserver::new(DMatrix::zeros(1, 1), 1.0)?;
    /// let mut dz = [0.0];
    /// // ξ = 0.5 (neighbours above), local derivative 0.1.
    /// let dtheta = obs.derivative(&[48.0], 0.0, &[0.5], &[0.1], &mut dz)?;
    /// assert_eq!((dz[0], dtheta), (0.6, 0.0));
    /// assert_eq!(obs.gain(), 1.0);
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(s: DMatrix<f64>, gain: f64) -> Result<Self, ObserverError> {
        validate(&s, gain)?;
        Ok(Self { s, gain })
    }

    /// The coupling gain c.
    /// See the example on [`ConsensusObserver::new`].
    #[must_use]
    pub fn gain(&self) -> f64 {
        self.gain
    }
}

impl DistributedObserver for ConsensusObserver {
    fn dim(&self) -> usize {
        self.s.nrows()
    }

    fn derivative(
        &self,
        zeta: &[f64],
        theta: f64,
        xi: &[f64],
        attack: &[f64],
        dzeta: &mut [f64],
    ) -> Result<f64, ObserverError> {
        linear_part(&self.s, 0.0, zeta, theta, xi, attack, dzeta)?;
        for (k, (d, &x)) in dzeta.iter_mut().zip(xi).enumerate() {
            *d += self.gain * x;
            if !d.is_finite() {
                return Err(ObserverError::NonFinite {
                    what: "dzeta",
                    index: k,
                    value: *d,
                });
            }
        }
        Ok(0.0)
    }
}
