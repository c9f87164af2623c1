//! The observer layer (OL) of the paper's Section III: the standard and
//! attack-resilient distributed observers and the privacy masks.
//!
//! # Conventions
//!
//! Follower i (0-based here, 1..N in the paper) keeps an observer state
//! ζᵢ ∈ ℝˡ (l = order of the leaders' exosystem ẋ_r = Sx_r) and an adaptive
//! gain ϑᵢ. It receives from each in-neighbour j (weight a_ij ≠ 0) and each
//! pinning leader r (gain g_ir ≠ 0) of the signed digraph
//! [`paboc_graph::SignedDigraph`].
//!
//! **Neighbourhood bipartite state containment error (eq. 18).**
//!
//! ```text
//! ξᵢ = Σ_j a_ij ζ_j − (Σ_j |a_ij|) ζᵢ + Σ_r g_ir x_r − (Σ_r |g_ir|) ζᵢ
//! ```
//!
//! stacked: ξ = −(ΣΦʳ ⊗ I_l) ζ + Σ_r (G_r 1 ⊗ x_r) with ΣΦʳ = Lˢ + Σ_r Ḡ_r
//! (Lˢ the signed Laplacian with Σ_j |a_ij| on its diagonal, Ḡ_r =
//! diag(|g_ir|), G_r = diag(g_ir)). This is the stabilising sign: the
//! observers below add +ϑξ.
//!
//! **Masked error (eq. 21).** ξ̆ᵢ is the same expression with every *received*
//! quantity masked, ζ_j → hᶠ(t, ζ_j) and x_r → hˡ(t, x_r); the receiver's own
//! ζᵢ is unmasked. Masks ([`LeaderMask`], [`FollowerMask`]):
//!
//! ```text
//! hˡ(t, x_r) = (1 + φˡ e^{−σˡt}) (x_r + ℘ˡ e^{−δˡt})
//! hᶠ(t, ζ_j) = (1 + φᶠ e^{−σᶠt}) (ζ_j + ℘ᶠ e^{−ϑ_j(t)})      (sender's ϑ_j)
//! ```
//!
//! component-wise in the offset vector ℘, with φ, σ, δ > 0 and every
//! component of ℘ non-zero. Definition 8 asks of a mask C1: h(0, x) ≠ x,
//! C4: h strictly increasing in x, C5: |h − x| decreasing in t and → 0. C4
//! holds for every x; **C1 and C5 do not hold for every x** (C1 fails at
//! x_k = −(1 + φ)℘_k/φ, C5's monotonicity fails e.g. for x_k/℘_k in
//! (−2 − 1/φ, −1/φ) when σ = δ, and for the follower mask |h − x| → 0 only if
//! ϑ_j → ∞). The exact statements, with counterexamples, are in
//! `docs/masks.md` and in this crate's tests.
//!
//! **Resilient observer ([`ResilientObserver`], Section III).**
//! ζ̇ᵢ = Sζᵢ + exp(ϑᵢ) ξ̆ᵢ + γᴼᴸᵢ, ϑ̇ᵢ = qᵢ ξ̆ᵢᵀξ̆ᵢ, ϑᵢ(0) = 0, with γᴼᴸᵢ the
//! observer-layer EU-FDI injection. exp(ϑᵢ)ξ̆ᵢ is formed by [`exp_times`]:
//! finite whenever the true product is, [`ObserverError::Overflow`] when not.
//!
//! **Standard observer (eq. 31, [`StandardObserver`]).**
//! ζ̇ᵢ = Sζᵢ + ϑᵢ ξᵢ (+ γᴼᴸᵢ under attack), ϑ̇ᵢ = qᵢ ξᵢᵀξᵢ.
//!
//! **Fixed-gain observer ([`ConsensusObserver`]).** ζ̇ᵢ = Sζᵢ + c ξᵢ + γᵢ
//! with a constant coupling gain c and no adaptation (ϑ̇ᵢ = 0): the classical
//! distributed observer, and with S = 0 the dynamic-consensus average
//! estimator of the DC-microgrid case (γᵢ then carries the local signal's
//! derivative).
//!
//! **Masks with per-agent secrets** (module `privacy`, docs/privacy.md):
//! [`secret_leader_mask`] / [`secret_follower_mask`] (the paper's masks with
//! parameters drawn from a per-agent key), [`MultiExpMask`] (a sum of damped
//! oscillations with secret rates, frequencies, phases and amplitudes) and
//! [`NoiseMask`] (Laplace or Gaussian noise with a decaying scale on a fixed
//! grid, differentially private for leaders).
//!
//! # Use in a simulator
//!
//! Per right-hand-side evaluation: fill flat buffers of what is sent
//! (followers: N×l, leaders: M×l) with [`mask_all`] (or copy the true states
//! for the unmasked ξ), then for each i call [`containment_error`] and
//! [`DistributedObserver::derivative`]. None of these allocate. For a sampled
//! (discrete-time) loop call [`DistributedObserver::step`] instead.
//!
//! # Example
//!
//! Two followers (1 → 2 antagonistic), one leader pinning follower 1, paper's
//! S and masks; one sampled step of 10 ms.
//!
//! ```
//! use nalgebra::DMatrix;
//! use paboc_graph::SignedDigraph;
//! use paboc_observer::{
//!     containment_error, mask_all, DistributedObserver, FollowerMask, LeaderMask, Mask,
//!     ResilientObserver,
//! };
//!
//! let graph = SignedDigraph::builder(2, 1).edge(0, 1, -1.0).pin(0, 0, 1.0).build()?;
//! let s = DMatrix::from_row_slice(2, 2, &[0.0, -2.0, 1.0, 0.0]);
//! let obs = ResilientObserver::new(s, 1.0)?;
//! let hl = LeaderMask::new(0.5, 0.3, 0.3, vec![1.0, -1.0])?;
//! let hf = FollowerMask::new(0.5, 0.3, vec![-1.0, 1.0])?;
//!
//! let t = 0.0;
//! let mut zeta = vec![0.0; 4]; // ζ₁, ζ₂ stacked
//! let mut theta = vec![0.0; 2];
//! let leaders = [1.0, 0.0]; // x₃(0)
//! let (mut f_sent, mut l_sent) = (vec![0.0; 4], vec![0.0; 2]);
//! mask_all(&hf, t, &zeta, &theta, &mut f_sent)?;
//! mask_all(&hl, t, &leaders, &[], &mut l_sent)?;
//! assert_eq!(l_sent, [1.5 * 2.0, 1.5 * -1.0]); // (1 + φ)(x + ℘) at t = 0
//!
//! let mut xi = [0.0; 2];
//! containment_error(&graph, 0, &zeta[0..2], &f_sent, &l_sent, &mut xi)?;
//! assert_eq!(xi, [3.0, -1.5]); // g·h(x₃) − |g|·ζ₁ with ζ₁ = 0
//!
//! let (z1, th1) = (&mut zeta[0..2], &mut theta[0]);
//! obs.step(0.01, z1, th1, &xi, &[])?;
//! assert!((theta[0] - 0.01 * (9.0 + 2.25)).abs() < 1e-12);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! # References
//!
//! - Containment errors, masks, resilient observer: Wang, Rajabinezhad,
//!   Zhang, Zuo, "Cyber-physical Defense for Heterogeneous Multi-agent Systems
//!   Against Exponentially Unbounded Attacks on Signed Digraphs", IEEE TNSE
//!   2025 (arXiv:2501.00990), eqs. (18), (21), Definition 8, the OL design of Section III.
//! - Standard adaptive observer: same paper, eq. (31) (the comparison protocol).
//! - Sampled-data step: classical RK4 under a zero-order hold (Hairer, Nørsett,
//!   Wanner, *Solving ODEs I*, §II.1).

mod containment;
mod error;
mod mask;
mod observer;
mod privacy;

pub use containment::containment_error;
pub use error::ObserverError;
pub use mask::{AdditiveMask, FollowerMask, LeaderMask, Mask, NoMask, mask_all};
pub use observer::{
    ConsensusObserver, DistributedObserver, ResilientObserver, STACK_DIM, StandardObserver,
    exp_times,
};
pub use privacy::{
    DampedTerm, MAX_NOISE_DIM, MultiExpMask, NoiseKind, NoiseMask, agent_seed,
    secret_follower_mask, secret_leader_mask,
};
