//! Masks with per-agent secrets (docs/privacy.md, threat model): the paper's
//! masks with secret parameters, a non-identifiable sum of decaying
//! oscillations, and differentially private noise with a decaying scale.
//!
//! Every secret is drawn from [`paboc_numeric::SplitMix64`] seeded by
//! [`agent_seed`]`(key, agent)`, so a mask is a deterministic function of the
//! (unpublished) master key and the agent's label.
//!
//! Which of Definition 8's conditions each mask meets (C1: h(0, x) ≠ x; C4:
//! h strictly increasing in x; C5: |h − x| decreasing and → 0; plus the
//! bounded derivative of d(t) = h − x the containment proof uses) is stated on
//! each type and checked by `tests/privacy_masks.rs`.
//!
//! References: the paper's masks, Wang, Rajabinezhad, Zhang, Zuo (IEEE TNSE
//! 2025), Definition 8 and Section III-A; decaying-variance Laplace noise,
//! J. Le Ny, G. J. Pappas, "Differentially private filtering", IEEE TAC 59
//! (2014), and E. Nozari, P. Tallapragada, J. Cortés, "Differentially private
//! average consensus: obstructions, trade-offs, and optimal algorithm design",
//! Automatica 81 (2017); Gaussian mechanism under zero-concentrated DP,
//! M. Bun, T. Steinke, TCC 2016.

use paboc_numeric::SplitMix64;

use crate::error::{check_len, positive};
use crate::{FollowerMask, LeaderMask, Mask, ObserverError};

/// Largest mask dimension the noise mask supports (its e^{Sτ}w is evaluated
/// on a stack buffer so that [`Mask::apply`] does not allocate).
pub const MAX_NOISE_DIM: usize = 16;

/// The seed of agent `agent`'s secrets under master key `key`: one SplitMix64
/// output of `key ⊕ (agent · golden ratio)`, so that neighbouring labels give
/// unrelated streams.
///
/// # Example
/// ```
/// use paboc_observer::agent_seed;
///
/// assert_eq!(agent_seed(7, 1), agent_seed(7, 1)); // deterministic
/// assert_ne!(agent_seed(7, 1), agent_seed(7, 2)); // per agent
/// assert_ne!(agent_seed(7, 1), agent_seed(8, 1)); // per master key
/// ```
#[must_use]
pub fn agent_seed(key: u64, agent: u64) -> u64 {
    SplitMix64::new(key ^ agent.wrapping_mul(0x9E37_79B9_7F4A_7C15)).next_u64()
}

fn draw_offset(rng: &mut SplitMix64, dim: usize) -> Vec<f64> {
    (0..dim).map(|_| rng.sign() * rng.range(0.5, 2.0)).collect()
}

/// The paper's leader mask with secret parameters drawn for agent `agent`:
/// φ ∈ [0.2, 1], σ, δ ∈ [0.1, 0.6], ℘_k = ±[0.5, 2] (uniform, random sign).
///
/// # Errors
/// [`ObserverError::DimensionMismatch`] for `dim == 0`.
///
/// # Example
/// ```
/// use paboc_observer::{secret_follower_mask, secret_leader_mask};
///
/// let m = secret_leader_mask(0x5ec2e7, 7, 2)?;
/// assert!((0.2..1.0).contains(&m.phi()) && (0.1..0.6).contains(&m.sigma()));
/// assert!((0.1..0.6).contains(&m.delta()));
/// assert!(m.offset().iter().all(|o| (0.5..2.0).contains(&o.abs())));
/// assert_eq!(m, secret_leader_mask(0x5ec2e7, 7, 2)?); // same key, same secret
/// assert_ne!(m, secret_leader_mask(0x5ec2e7, 8, 2)?); // another agent
///
/// // Followers: φ below the gain margin φ_max.
/// let f = secret_follower_mask(0x5ec2e7, 1, 2, 0.5)?;
/// assert!((0.2..0.5).contains(&f.phi()) && f.offset().len() == 2);
/// assert!(secret_follower_mask(0x5ec2e7, 1, 2, 0.0).is_err());
/// assert!(secret_leader_mask(0x5ec2e7, 7, 0).is_err());
/// # Ok::<(), paboc_observer::ObserverError>(())
/// ```
pub fn secret_leader_mask(key: u64, agent: u64, dim: usize) -> Result<LeaderMask, ObserverError> {
    let mut rng = SplitMix64::new(agent_seed(key, agent));
    let phi = rng.range(0.2, 1.0);
    let sigma = rng.range(0.1, 0.6);
    let delta = rng.range(0.1, 0.6);
    LeaderMask::new(phi, sigma, delta, draw_offset(&mut rng, dim))
}

/// The paper's follower mask with secret parameters: φ ∈ [0.4·φ_max, φ_max],
/// σ ∈ [0.1, 0.6], ℘_k = ±[0.5, 2]. φ_max keeps 1 + φ inside the observer's
/// gain margin (docs/masks.md; e.g. `paboc_sim::generate::follower_mask_phi`).
///
/// # Errors
/// [`ObserverError::InvalidParameter`] for φ_max not > 0 and finite;
/// [`ObserverError::DimensionMismatch`] for `dim == 0`.
/// See the example on [`secret_leader_mask`].
pub fn secret_follower_mask(
    key: u64,
    agent: u64,
    dim: usize,
    phi_max: f64,
) -> Result<FollowerMask, ObserverError> {
    let phi_max = positive("phi_max", phi_max)?;
    let mut rng = SplitMix64::new(agent_seed(key, agent));
    let phi = rng.range(0.4 * phi_max, phi_max);
    let sigma = rng.range(0.1, 0.6);
    FollowerMask::new(phi, sigma, draw_offset(&mut rng, dim))
}

/// One damped oscillation a·e^{−λt}·cos(ωt + ψ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DampedTerm {
    /// Amplitude a.
    pub amplitude: f64,
    /// Decay rate λ > 0.
    pub rate: f64,
    /// Angular frequency ω ≥ 0.
    pub omega: f64,
    /// Phase ψ.
    pub phase: f64,
}

impl DampedTerm {
    fn value(&self, t: f64) -> f64 {
        self.amplitude * (-self.rate * t).exp() * (self.omega * t + self.phase).cos()
    }
}

/// The additive mask h(t, x)_k = x_k + d_k(t), d_k(t) = Σ_{m=1}^{K}
/// a_{km}e^{−λ_{km}t}cos(ω_{km}t + ψ_{km}), with K terms per component and
/// all of a, λ, ω, ψ secret.
///
/// Why it is hard to invert: with ω near the exosystem's frequencies the
/// terms look like the leader's own motion during the transient, and a sum of
/// K damped oscillations with nearby rates is ill-conditioned to fit (the
/// Fisher information of the rates is nearly singular); it is *not*
/// non-identifiable from noise-free data over an unbounded window, since
/// d → 0 and x_r(t) = e^{St}x_r(0) does not.
///
/// Definition 8: **C4** holds for every x (slope 1). **C1** holds for every
/// x iff d_k(0) = Σ_m a_{km}cos ψ_{km} ≠ 0 for each k (independent of x;
/// [`MultiExpMask::new`] rejects |d_k(0)| < 10⁻³·Σ|a_{km}|). **C5, → 0**
/// holds: |d_k(t)| ≤ Σ|a|e^{−λ_min t}. **C5, decreasing**: fails in general
/// (d oscillates; it is only bounded by a decreasing envelope). **Bounded
/// derivative**: |ḋ_k(t)| ≤ Σ|a|(λ + ω)e^{−λ_min t}, bounded and vanishing.
#[derive(Debug, Clone, PartialEq)]
pub struct MultiExpMask {
    dim: usize,
    /// K terms per component, component-major.
    terms: Vec<DampedTerm>,
}

impl MultiExpMask {
    /// The mask of dimension `dim` with `terms.len() / dim` terms per
    /// component (component-major).
    ///
    /// # Errors
    /// [`ObserverError::DimensionMismatch`] when `dim == 0` or `terms.len()`
    /// is not a positive multiple of `dim`; [`ObserverError::InvalidParameter`]
    /// for a non-finite value, a rate not > 0, ω < 0, or a component with
    /// |d_k(0)| < 10⁻³·Σ|a| (C1 would fail).
    ///
    /// # Example
    /// ```
    /// use paboc_observer::{DampedTerm, Mask, MultiExpMask};
    ///
    /// // d(t) = 2e^{−t}cos(3t) + e^{−0.5t}: one component, two terms.
    /// let terms = vec![
    ///     DampedTerm { amplitude: 2.0, rate: 1.0, omega: 3.0, phase: 0.0 },
    ///     DampedTerm { amplitude: 1.0, rate: 0.5, omega: 0.0, phase: 0.0 },
    /// ];
    /// let m = MultiExpMask::new(1, terms)?;
    /// assert_eq!((m.terms_per_component(), m.terms().len()), (2, 2));
    /// assert_eq!(m.offset(0.0, 0), 3.0); // C1: d(0) ≠ 0
    /// let t: f64 = 1.5;
    /// let d = 2.0 * (-t).exp() * (3.0 * t).cos() + (-0.5 * t).exp();
    /// assert!((m.offset(t, 0) - d).abs() < 1e-15);
    /// let mut h = [0.0];
    /// m.apply(t, &[4.0], 0.0, &mut h)?; // C4: h = x + d(t)
    /// assert!((h[0] - 4.0 - d).abs() < 1e-15);
    /// // |ḋ(t)| ≤ Σ|a|(λ + ω)e^{−λ_min t} = (2·4 + 1·0.5)e^{−0.5t}.
    /// assert!((m.derivative_bound(t, 0) - 8.5 * (-0.5 * t).exp()).abs() < 1e-14);
    /// // d(0) = 0 would break C1; a rate must be > 0.
    /// let cancel = vec![
    ///     DampedTerm { amplitude: 1.0, rate: 1.0, omega: 0.0, phase: 0.0 },
    ///     DampedTerm { amplitude: -1.0, rate: 2.0, omega: 0.0, phase: 0.0 },
    /// ];
    /// assert!(MultiExpMask::new(1, cancel).is_err());
    ///
    /// // Secret terms per agent, deterministic per key.
    /// let s = MultiExpMask::secret(9, 3, 2, 3, 0.2, 0.8)?;
    /// assert_eq!((s.terms_per_component(), s), (3, MultiExpMask::secret(9, 3, 2, 3, 0.2, 0.8)?));
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(dim: usize, terms: Vec<DampedTerm>) -> Result<Self, ObserverError> {
        if dim == 0 || terms.is_empty() || !terms.len().is_multiple_of(dim) {
            return Err(ObserverError::DimensionMismatch {
                what: "damped terms (a positive multiple of the dimension)",
                expected: dim.max(1),
                got: terms.len(),
            });
        }
        for t in &terms {
            for (name, v) in [("amplitude", t.amplitude), ("phase", t.phase)] {
                if !v.is_finite() {
                    return Err(ObserverError::InvalidParameter {
                        name,
                        value: v,
                        requirement: "finite",
                    });
                }
            }
            positive("rate", t.rate)?;
            if !(t.omega.is_finite() && t.omega >= 0.0) {
                return Err(ObserverError::InvalidParameter {
                    name: "omega",
                    value: t.omega,
                    requirement: ">= 0 and finite",
                });
            }
        }
        let k = terms.len() / dim;
        for c in terms.chunks_exact(k) {
            let d0: f64 = c.iter().map(|t| t.value(0.0)).sum();
            let total: f64 = c.iter().map(|t| t.amplitude.abs()).sum();
            if d0.abs() < 1e-3 * total || total == 0.0 {
                return Err(ObserverError::InvalidParameter {
                    name: "d_k(0) = sum of a cos(phase)",
                    value: d0,
                    requirement: "|d_k(0)| >= 1e-3 * sum |a| (Definition 8, C1)",
                });
            }
        }
        Ok(Self { dim, terms })
    }

    /// Secret terms for agent `agent`: per component K terms with
    /// a = ±[0.5, 1.5], λ uniform in [λ_min, λ_max], ω uniform in [0, 2.5]
    /// rad/s, ψ uniform in [0, 2π); redrawn (same stream) until C1 holds.
    ///
    /// # Errors
    /// [`ObserverError::InvalidParameter`] for 0 < λ_min ≤ λ_max violated or
    /// `k == 0`; [`ObserverError::DimensionMismatch`] for `dim == 0`.
    /// See the example on [`MultiExpMask::new`].
    pub fn secret(
        key: u64,
        agent: u64,
        dim: usize,
        k: usize,
        rate_min: f64,
        rate_max: f64,
    ) -> Result<Self, ObserverError> {
        positive("rate_min", rate_min)?;
        if !(rate_max.is_finite() && rate_max >= rate_min) {
            return Err(ObserverError::InvalidParameter {
                name: "rate_max",
                value: rate_max,
                requirement: ">= rate_min and finite",
            });
        }
        if k == 0 {
            return Err(ObserverError::InvalidParameter {
                name: "terms",
                value: 0.0,
                requirement: ">= 1",
            });
        }
        let mut rng = SplitMix64::new(agent_seed(key, agent));
        let mut terms = Vec::with_capacity(dim * k);
        for _ in 0..dim {
            loop {
                let c: Vec<DampedTerm> = (0..k)
                    .map(|_| DampedTerm {
                        amplitude: rng.sign() * rng.range(0.5, 1.5),
                        rate: rng.range(rate_min, rate_max),
                        omega: rng.range(0.0, 2.5),
                        phase: rng.range(0.0, std::f64::consts::TAU),
                    })
                    .collect();
                let d0: f64 = c.iter().map(|t| t.value(0.0)).sum();
                let total: f64 = c.iter().map(|t| t.amplitude.abs()).sum();
                if d0.abs() >= 0.1 * total {
                    terms.extend(c);
                    break;
                }
            }
        }
        Self::new(dim, terms)
    }

    /// Terms per component K. See the example on [`MultiExpMask::new`].
    #[must_use]
    pub fn terms_per_component(&self) -> usize {
        self.terms.len() / self.dim
    }

    /// All terms, component-major. See the example on [`MultiExpMask::new`].
    #[must_use]
    pub fn terms(&self) -> &[DampedTerm] {
        &self.terms
    }

    /// d_k(t) = h_k(t, x) − x_k. See the example on [`MultiExpMask::new`].
    #[must_use]
    pub fn offset(&self, t: f64, k: usize) -> f64 {
        let kk = self.terms_per_component();
        self.terms[k * kk..(k + 1) * kk]
            .iter()
            .map(|m| m.value(t))
            .sum()
    }

    /// The bound Σ|a|(λ + ω)e^{−λ_min t} on |ḋ_k(t)| (C5's envelope for the
    /// derivative). See the example on [`MultiExpMask::new`].
    #[must_use]
    pub fn derivative_bound(&self, t: f64, k: usize) -> f64 {
        let kk = self.terms_per_component();
        let c = &self.terms[k * kk..(k + 1) * kk];
        let lmin = c.iter().map(|m| m.rate).fold(f64::INFINITY, f64::min);
        c.iter()
            .map(|m| m.amplitude.abs() * (m.rate + m.omega))
            .sum::<f64>()
            * (-lmin * t).exp()
    }
}

impl Mask for MultiExpMask {
    fn dim(&self) -> usize {
        self.dim
    }

    fn apply(&self, t: f64, x: &[f64], _aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        check_len("multi-exp mask input", self.dim, x.len())?;
        check_len("multi-exp mask output", self.dim, out.len())?;
        for (k, (o, &xk)) in out.iter_mut().zip(x).enumerate() {
            *o = xk + self.offset(t, k);
        }
        Ok(())
    }
}

/// The distribution of the noise mask's samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NoiseKind {
    /// Laplace(0, b): density e^{−|w|/b}/(2b), variance 2b².
    Laplace,
    /// Normal(0, s²).
    Gaussian,
}

/// Differentially private noise mask: on the grid t_n = nΔ the sender draws
/// w_n ∈ ℝˡ, i.i.d. per component with scale b_n = b₀e^{−λt_n} (Laplace
/// scale or Gaussian standard deviation), and sends
///
/// ```text
/// h(t, x) = x + e^{S(t − t_n)} w_n,   t ∈ [t_n, t_{n+1}).
/// ```
///
/// For a leader (x(t) = e^{S(t−t_n)}x(t_n)) the whole transmission on
/// [t_n, t_{n+1}) is e^{S(t−t_n)}(x(t_n) + w_n), a function of the noisy
/// sample alone, so the eavesdropper's record is a post-processing of the
/// samples x(t_n) + w_n and the DP budget of the samples applies
/// (`paboc_sim::privacy_study::dp_budget`). For a follower the same holds
/// only for the sample, not for ζ's motion within an interval.
///
/// The draw w_n is a pure function of (seed, n) (a fresh SplitMix64 per grid
/// point), so the right-hand side is deterministic and the noise needs no
/// storage: the integrator may evaluate any t in any order. The mask jumps at
/// every t_n: use `rk4` with a step that divides Δ (each step then sees a
/// smooth right-hand side), or an adaptive method with `max_step` ≤ Δ.
///
/// Definition 8: **C4** holds (slope 1). **C1** holds with probability 1
/// (w_0 ≠ 0 a.s.). **C5, → 0** holds almost surely: b_n → 0 geometrically and
/// the tails are exponential, so Σ_n P(|w_n| > e^{−λt_n/2}) < ∞
/// (Borel–Cantelli). **C5, decreasing**: fails (the noise is random).
/// **Bounded derivative**: fails at the grid points (jumps of size up to
/// |w_n − e^{SΔ}w_{n−1}|); between them ḋ = S·d is bounded by ‖S‖‖d‖.
#[derive(Debug, Clone, PartialEq)]
pub struct NoiseMask {
    dim: usize,
    s: Vec<f64>,
    s_norm: f64,
    grid: f64,
    scale0: f64,
    decay: f64,
    kind: NoiseKind,
    seed: u64,
}

impl NoiseMask {
    /// The mask for exosystem matrix S (`s`, row-major l × l), grid Δ, initial
    /// scale b₀, decay rate λ ≥ 0, distribution `kind` and seed.
    ///
    /// # Errors
    /// [`ObserverError::DimensionMismatch`] for `s` not l × l with
    /// 1 ≤ l ≤ [`MAX_NOISE_DIM`]; [`ObserverError::InvalidParameter`] for
    /// Δ or b₀ not > 0 and finite, λ < 0 or non-finite, a non-finite entry of S.
    ///
    /// # Example
    /// ```
    /// use paboc_observer::{Mask, NoiseKind, NoiseMask};
    ///
    /// // S = 0 (a constant leader), grid 0.1 s, b₀ = 0.5, λ = 0.2, Laplace.
    /// let m = NoiseMask::new(1, vec![0.0], 0.1, 0.5, 0.2, NoiseKind::Laplace, 42)?;
    /// assert_eq!((m.grid(), m.scale0(), m.decay(), m.kind()), (0.1, 0.5, 0.2, NoiseKind::Laplace));
    /// assert_eq!((m.index(0.0), m.index(0.25), m.index(0.3)), (0, 2, 3)); // t = nΔ is in piece n
    /// assert!((m.scale(10) - 0.5 * (-0.2f64).exp()).abs() < 1e-15); // b_n = b₀e^{−λnΔ}
    /// // w_n = b_n·z_n, a pure function of (seed, n): the same draw every time.
    /// let mut w = [0.0];
    /// m.sample(2, &mut w);
    /// assert_eq!(w[0], m.scale(2) * m.unit_draw(2, 0));
    /// // With S = 0 the offset is w_n over the whole piece, and h = x + w_n.
    /// assert_eq!(m.offset(0.21), vec![w[0]]);
    /// let mut h = [0.0];
    /// m.apply(0.29, &[3.0], 0.0, &mut h)?;
    /// assert_eq!(h[0], 3.0 + w[0]);
    /// assert!(NoiseMask::new(1, vec![0.0], 0.0, 0.5, 0.2, NoiseKind::Gaussian, 1).is_err());
    /// # Ok::<(), paboc_observer::ObserverError>(())
    /// ```
    pub fn new(
        dim: usize,
        s: Vec<f64>,
        grid: f64,
        scale0: f64,
        decay: f64,
        kind: NoiseKind,
        seed: u64,
    ) -> Result<Self, ObserverError> {
        if dim == 0 || dim > MAX_NOISE_DIM {
            return Err(ObserverError::DimensionMismatch {
                what: "noise mask dimension (1..=16)",
                expected: MAX_NOISE_DIM,
                got: dim,
            });
        }
        check_len("noise mask S (l x l, row-major)", dim * dim, s.len())?;
        if let Some((_, v)) = paboc_numeric::first_non_finite(&s) {
            return Err(ObserverError::InvalidParameter {
                name: "S",
                value: v,
                requirement: "finite",
            });
        }
        if !(decay.is_finite() && decay >= 0.0) {
            return Err(ObserverError::InvalidParameter {
                name: "noise decay",
                value: decay,
                requirement: ">= 0 and finite",
            });
        }
        let s_norm = (0..dim)
            .map(|i| (0..dim).map(|j| s[i * dim + j].abs()).sum::<f64>())
            .fold(0.0, f64::max);
        Ok(Self {
            dim,
            s,
            s_norm,
            grid: positive("noise grid", grid)?,
            scale0: positive("noise scale", scale0)?,
            decay,
            kind,
            seed,
        })
    }

    /// Grid Δ. See the example on [`NoiseMask::new`].
    #[must_use]
    pub fn grid(&self) -> f64 {
        self.grid
    }
    /// b₀. See the example on [`NoiseMask::new`].
    #[must_use]
    pub fn scale0(&self) -> f64 {
        self.scale0
    }
    /// λ. See the example on [`NoiseMask::new`].
    #[must_use]
    pub fn decay(&self) -> f64 {
        self.decay
    }
    /// The distribution. See the example on [`NoiseMask::new`].
    #[must_use]
    pub fn kind(&self) -> NoiseKind {
        self.kind
    }

    /// The scale b_n = b₀e^{−λnΔ} of sample n. See the example on [`NoiseMask::new`].
    #[must_use]
    pub fn scale(&self, n: u64) -> f64 {
        self.scale0 * (-self.decay * n as f64 * self.grid).exp()
    }

    /// The grid index n with t ∈ [t_n, t_{n+1}) (0 for t < 0). See the
    /// example on [`NoiseMask::new`].
    #[must_use]
    pub fn index(&self, t: f64) -> u64 {
        if t <= 0.0 {
            0
        } else {
            // Round-off guard: t = nΔ computed as n*Δ must land in piece n.
            ((t / self.grid) * (1.0 + 1e-15)).floor() as u64
        }
    }

    /// The unit-scale draw z_{n,k} (Laplace(0, 1) or N(0, 1)); w_{n,k} =
    /// b_n·z_{n,k}. A pure function of (seed, n, k). See the example on
    /// [`NoiseMask::new`].
    #[must_use]
    pub fn unit_draw(&self, n: u64, k: usize) -> f64 {
        let mut rng = SplitMix64::new(agent_seed(self.seed, n.wrapping_mul(64) + k as u64));
        match self.kind {
            NoiseKind::Laplace => {
                let u = rng.open01() - 0.5;
                -u.signum() * (1.0 - 2.0 * u.abs()).max(f64::MIN_POSITIVE).ln()
            }
            NoiseKind::Gaussian => rng.normal_pair().0,
        }
    }

    /// w_n into `out` (length l). See the example on [`NoiseMask::new`].
    pub fn sample(&self, n: u64, out: &mut [f64]) {
        let b = self.scale(n);
        for (k, o) in out.iter_mut().enumerate() {
            *o = b * self.unit_draw(n, k);
        }
    }

    /// d(t) = e^{S(t − t_n)}w_n into `out` (length l): Taylor series of
    /// e^{Sτ}w summed until the term is below 10⁻¹⁷ of the sum (at most 60
    /// terms; τ ≤ Δ keeps ‖S‖τ small).
    fn offset_into(&self, t: f64, out: &mut [f64]) {
        let l = self.dim;
        let n = self.index(t);
        let tau = (t - n as f64 * self.grid).max(0.0);
        let mut term = [0.0; MAX_NOISE_DIM];
        let mut next = [0.0; MAX_NOISE_DIM];
        self.sample(n, &mut term[..l]);
        out.copy_from_slice(&term[..l]);
        if tau == 0.0 || self.s_norm == 0.0 {
            return;
        }
        for m in 1..60 {
            for i in 0..l {
                next[i] = (0..l).map(|j| self.s[i * l + j] * term[j]).sum::<f64>() * tau / m as f64;
            }
            term[..l].copy_from_slice(&next[..l]);
            let tn = term[..l].iter().map(|v| v.abs()).fold(0.0, f64::max);
            for i in 0..l {
                out[i] += term[i];
            }
            let on = out.iter().map(|v| v.abs()).fold(0.0, f64::max);
            if tn <= 1e-17 * on || tn == 0.0 {
                break;
            }
        }
    }

    /// d(t) = h(t, x) − x, allocated (for analysis). See the example on
    /// [`NoiseMask::new`].
    #[must_use]
    pub fn offset(&self, t: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.dim];
        self.offset_into(t, &mut out);
        out
    }
}

impl Mask for NoiseMask {
    fn dim(&self) -> usize {
        self.dim
    }

    fn apply(&self, t: f64, x: &[f64], _aux: f64, out: &mut [f64]) -> Result<(), ObserverError> {
        check_len("noise mask input", self.dim, x.len())?;
        check_len("noise mask output", self.dim, out.len())?;
        self.offset_into(t, out);
        for (o, &xk) in out.iter_mut().zip(x) {
            *o += xk;
        }
        Ok(())
    }
}
