//! The seeded Gaussian random walk.

use super::{Attack, PlantError, Window, check_vector, fill, max_abs};
use paboc_numeric::SplitMix64;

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
    pub(super) fn dim_(&self) -> usize {
        self.sigma.len()
    }
    /// The largest |node value| among the nodes bracketing the interval
    /// (exact for a piecewise-linear signal).
    pub(super) fn bound_(&self, t0: f64, t1: f64) -> f64 {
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
    pub(super) fn breakpoint_(&self, t: f64) -> Option<f64> {
        self.window.next_breakpoint(t)
    }
}
impl_attack!(RandomWalk);
