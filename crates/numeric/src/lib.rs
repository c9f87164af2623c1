//! Small numerical kernels shared by the paboc layer crates (no paboc
//! dependency, no allocation):
//!
//! - [`exp_times`]: exp(a)·v without spurious overflow, the form in which the
//!   paper's adaptive gains enter every law: the observer's exp(ϑᵢ)ξ̆ᵢ and the
//!   compensator's exp(ρ̂ᵢ)·BᵀPεᵢ/(‖εᵢᵀPᵢBᵢ‖ + β) (Section III);
//! - [`norm2`]: the Euclidean norm scaled by the largest entry, so that
//!   ‖v‖ is finite whenever it is representable;
//! - [`first_non_finite`]: the first NaN or infinite entry of a slice, the
//!   witness every input check of the layer crates reports;
//! - [`SplitMix64`]: the seeded generator behind every random draw of the
//!   project (random-walk attacks, generated scenarios, multi-start fits), so
//!   that results depend only on the seed.
//!
//! # Example
//! ```
//! use paboc_numeric::{exp_times, norm2, SplitMix64};
//!
//! // exp(800) overflows, exp(800)·1e-300 does not.
//! let p = exp_times(800.0, 1e-300).unwrap();
//! assert!((p.ln() - (800.0 + 1e-300f64.ln())).abs() < 1e-12);
//! assert_eq!(exp_times(800.0, 1.0), None);
//! assert!((norm2(&[3e200, 4e200]) / 5e200 - 1.0).abs() < 1e-15); // 3e200² overflows
//! let mut g = SplitMix64::new(0);
//! assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
//! ```
//!
//! # References
//! - SplitMix64: G. L. Steele, D. Lea, C. H. Flood, "Fast splittable
//!   pseudorandom number generators", OOPSLA 2014; Box–Muller: G. E. P. Box,
//!   M. E. Muller, Ann. Math. Statist. 29 (1958) 610–611.
//! - Scaled norms: the scaling of LAPACK's `dnrm2` (Anderson et al., *LAPACK
//!   Users' Guide*, 3rd ed., SIAM 1999).

/// ln(f64::MAX): exp(x) is finite iff x ≤ this.
pub const LN_MAX: f64 = 709.782_712_893_384;

/// exp(log_gain)·v, finite whenever the true product is representable.
///
/// Uses the direct product when exp(log_gain) is a normal number and the
/// product is finite (then the result is bit-identical to
/// `log_gain.exp() * v`), and sign(v)·exp(log_gain + ln|v|) otherwise:
/// when exp(log_gain) overflows, or underflows to a subnormal or 0 while v is
/// large enough for the true product to be a normal number (exp(−800)·1e300
/// ≈ 3.1e-48, not 0). Relative error of the log-space branch ≤
/// |log_gain + ln|v||·ε ≈ 1.6e-13 at the overflow threshold. `v = 0` gives 0
/// (the true product of a finite exp(a) with 0). Returns `None` when
/// |exp(log_gain)·v| > f64::MAX. Inputs must be finite.
#[must_use]
#[inline]
pub fn exp_times(log_gain: f64, v: f64) -> Option<f64> {
    if v == 0.0 {
        return Some(0.0);
    }
    let g = log_gain.exp();
    if g.is_normal() {
        let p = g * v;
        if p.is_finite() {
            return Some(p);
        }
    }
    let e = log_gain + v.abs().ln();
    if e > LN_MAX {
        return None;
    }
    let p = e.exp().copysign(v);
    p.is_finite().then_some(p)
}

/// ‖v‖₂ without intermediate overflow or underflow: max|vₖ| ·
/// sqrt(Σ (vₖ/max)²). Returns 0 for an empty or zero slice and the
/// non-finite max itself when some entry is infinite or NaN.
#[must_use]
#[inline]
pub fn norm2(v: &[f64]) -> f64 {
    let max = v.iter().fold(0.0_f64, |m, x| m.max(x.abs()));
    if max == 0.0 || !max.is_finite() {
        return max;
    }
    max * v.iter().map(|x| (x / max) * (x / max)).sum::<f64>().sqrt()
}

/// The first entry of `v` that is NaN or infinite, as (index, value).
#[must_use]
#[inline]
pub fn first_non_finite(v: &[f64]) -> Option<(usize, f64)> {
    v.iter()
        .enumerate()
        .find(|(_, x)| !x.is_finite())
        .map(|(i, &x)| (i, x))
}

/// SplitMix64: a small, fast, deterministic 64-bit generator (not
/// cryptographic); its stream depends only on the seed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SplitMix64 {
    state: u64,
}

impl SplitMix64 {
    /// A generator from a seed.
    #[must_use]
    pub fn new(seed: u64) -> SplitMix64 {
        SplitMix64 { state: seed }
    }

    /// The next 64 random bits.
    #[inline]
    pub fn next_u64(&mut self) -> u64 {
        self.state = self.state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform on [0, 1) with 53 random bits.
    #[inline]
    pub fn unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform on (0, 1] with 53 random bits (safe under `ln`).
    #[inline]
    pub fn open01(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Uniform on [a, b).
    #[inline]
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.unit()
    }

    /// Uniform integer in 0..n (n > 0; modulo bias below 2⁻⁴⁰ for n < 2²⁴).
    #[inline]
    pub fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }

    /// ±1 with equal probability.
    #[inline]
    pub fn sign(&mut self) -> f64 {
        if self.next_u64() & 1 == 0 { 1.0 } else { -1.0 }
    }

    /// A pair of independent standard normal variates (Box–Muller).
    pub fn normal_pair(&mut self) -> (f64, f64) {
        let u1 = self.open01();
        let u2 = self.open01();
        let r = (-2.0 * u1.ln()).sqrt();
        let th = std::f64::consts::TAU * u2;
        (r * th.cos(), r * th.sin())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// exp(−800) underflows to 0 but exp(−800)·1e300 = e^{−109.24…} is a
    /// normal number (reference: −800 + 300·ln 10 = −109.2244…, e^that
    /// = 3.0e-48 by the identity itself, no library value needed).
    #[test]
    fn exp_times_survives_an_underflowing_gain() {
        let p = exp_times(-800.0, 1e300).unwrap();
        let e = -800.0 + 300.0 * std::f64::consts::LN_10;
        assert!((p.ln() - e).abs() <= 1e-12 * e.abs(), "{p:e}");
        assert_eq!(exp_times(-800.0, -1e300).unwrap(), -p);
        assert_eq!(exp_times(-800.0, 1.0).unwrap(), 0.0);
        let q = exp_times(800.0, 1e-300).unwrap();
        let r = (800.0 - 300.0 * std::f64::consts::LN_10).exp();
        assert!((q - r).abs() <= 1e-12 * r, "{q:e} vs {r:e}");
    }

    #[test]
    fn splitmix_reference_values() {
        // Reference outputs of SplitMix64 for seed 0 (the published algorithm,
        // as in Vigna's splitmix64.c).
        let mut g = SplitMix64::new(0);
        assert_eq!(g.next_u64(), 0xE220_A839_7B1D_CDAF);
        assert_eq!(g.next_u64(), 0x6E78_9E6A_A1B9_65F4);
    }

    #[test]
    fn normals_have_unit_variance() {
        let mut g = SplitMix64::new(7);
        let n = 100_000;
        let (mut s, mut s2) = (0.0, 0.0);
        for _ in 0..n / 2 {
            let (a, b) = g.normal_pair();
            s += a + b;
            s2 += a * a + b * b;
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        // 5 standard errors: sd(mean) = 1/√n ≈ 0.0032, sd(var) ≈ √(2/n) ≈ 0.0045.
        assert!(mean.abs() < 0.016, "mean {mean}");
        assert!((var - 1.0).abs() < 0.023, "variance {var}");
    }

    #[test]
    fn open01_never_zero_unit_never_one() {
        let mut g = SplitMix64::new(1);
        for _ in 0..10_000 {
            let (a, b) = (g.open01(), g.unit());
            assert!(a > 0.0 && a <= 1.0 && (0.0..1.0).contains(&b));
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        /// exp_times agrees with the direct product where exp(a) is normal
        /// and the product finite, and with the log-space value (relative
        /// 1e-12 in the logarithm) elsewhere — also where exp(a) underflows
        /// and the direct product would be a wrong 0.
        #[test]
        fn exp_times_is_the_true_product(a in -800.0f64..800.0, v in -1e300f64..1e300) {
            let g = a.exp();
            let direct = g * v;
            let e = a + v.abs().ln();
            match exp_times(a, v) {
                Some(p) if g.is_normal() && direct.is_finite() => prop_assert_eq!(p, direct),
                Some(p) if e > -708.0 => {
                    prop_assert!(((p.abs().ln() - e) / e.abs().max(1.0)).abs() < 1e-12);
                    prop_assert_eq!(p.signum(), v.signum());
                }
                // The true product is below the normal range itself.
                Some(p) => prop_assert!(p.abs() < 2.0 * f64::MIN_POSITIVE),
                None => prop_assert!(e > LN_MAX - 1e-9),
            }
        }

        /// norm2 is scale-equivariant: ‖c·v‖ = |c|·‖v‖ (relative 1e-14·n) for
        /// scales across the whole exponent range.
        #[test]
        fn norm2_scales(v in proptest::collection::vec(-1.0f64..1.0, 1..16), e in -300i32..300) {
            let c = 10f64.powi(e);
            let scaled: Vec<f64> = v.iter().map(|x| x * c).collect();
            let (a, b) = (norm2(&scaled), c * norm2(&v));
            prop_assert!((a - b).abs() <= 1e-14 * v.len() as f64 * b.max(f64::MIN_POSITIVE));
        }
    }
}
