//! Exact Euclidean distance from a point to the convex hull of a finite point set
//! (Wolfe's nearest-point algorithm).
//!
//! # Problem
//!
//! Given points p₁, …, p_K ∈ ℝᶻ (any K ≥ 1, any z ≥ 1) and y ∈ ℝᶻ, compute
//!
//! ```text
//! dist(y, Co{p_k}) = min_{λ ∈ Δ_K} ‖ y − Σ_k λ_k p_k ‖₂ ,
//! Δ_K = { λ ∈ ℝᴷ : λ_k ≥ 0, Σ_k λ_k = 1 },
//! ```
//!
//! together with the nearest point x = Σ_k λ_k p_k and its convex coefficients λ.
//! In PABOC this is the containment metric dist(y_i, Co(Y_L)) of follower i, where
//! Y_L = {±y_r : r = N+1, …, N+M} is the set of the leaders' outputs and their
//! negatives (bipartite output containment; the paper's figures plot it).
//! [`HullProjector::symmetric_hull_distance`] takes the M leader outputs directly and
//! forms the K = 2M points ±y_r internally.
//!
//! # Algorithm
//!
//! Shift to q_k = p_k − y and find the minimum-norm point of Co{q_k} (Wolfe, 1976):
//!
//! 0. S = {k₀} with k₀ = argmin_k ‖q_k‖, weights w = (1), x = q_{k₀}.
//! 1. *Major cycle.* J = argmin_k x·q_k. Stop if ‖x‖² − x·q_J ≤ ε s² (see below).
//!    Otherwise S ← S ∪ {J} with w_J = 0.
//! 2. *Minor cycle.* Let v be the affine minimiser, min ‖Σ_{k∈S} v_k q_k‖ subject to
//!    Σ v_k = 1. If v_k > 0 for every k ∈ S, set w = v, x = Σ w_k q_k and go to 1.
//!    Otherwise take the largest step θ = min_{v_k ≤ 0} w_k / (w_k − v_k) ∈ [0, 1)
//!    towards v that stays in Co(S), set w ← (1 − θ) w + θ v, drop the points whose
//!    weight vanished (at least the one attaining θ) and repeat 2.
//!
//! In exact arithmetic ‖x‖ decreases strictly from one major cycle to the next, S stays
//! affinely independent (|S| ≤ z + 1), no S repeats, so the algorithm is finite and
//! ends at the exact nearest point. The affine minimiser is computed as the linear
//! least-squares problem min_u ‖q_{s₀} + Σ_j u_j (q_{s_j} − q_{s₀})‖ by Householder QR,
//! v = (1 − Σu, u); Wolfe updated a Cholesky factor of eeᵀ + QᵀQ instead, which gives
//! the same iterates in exact arithmetic but squares the condition number. The point x
//! itself is taken as minus the least-squares residual, formed from the orthogonal factor
//! (not as Σ v_k q_k), so that its direction stays accurate when ‖x‖ is tiny compared
//! with the points (y near the boundary of a thin hull). The sizes are small (at most z
//! columns), so refactoring per minor cycle costs O(z³) flops and no allocation.
//!
//! # Certificate and tolerance
//!
//! x* is the nearest point if and only if the variational inequality
//! (y − x*)·(p_k − x*) ≤ 0 holds for every k. With Q = max_k ‖p_k − y‖ and
//! R_S = max_{k∈S} ‖p_k − y‖, the iteration stops at the first iterate x (a convex
//! combination of the p_k) with
//!
//! ```text
//! max_{k∉S} (y − x)·(p_k − x) ≤ ε ‖y − x‖ Q     or     ‖y − x‖ ≤ ε R_S,
//! ε = max(tol, 8 z ε_mach),   tol = 1e-12 by default ([`DEFAULT_TOLERANCE`]);
//! ```
//!
//! the points of S satisfy the inequality with equality (x is their affine minimiser).
//! In both cases |‖y − x‖ − dist(y, Co)| ≤ ε Q ≤ ε s with the scale
//! s = max_k ‖p_k‖ + ‖y‖: in the first, 0 ≤ ‖y − x‖ − dist ≤ gap / ‖y − x‖ where
//! gap = max_k (y − x)·(p_k − x) ≥ ‖y − x‖² − (y − x)·(y − x*); in the second,
//! 0 ≤ dist ≤ ‖y − x‖. The full residual gap / s² over all k (S included, so it also shows
//! the rounding of the affine minimiser, of order ε_mach) is returned as
//! [`HullDistance::relative_gap`]; the tests check it against 1e-12 + 64 (z + K) ε_mach,
//! the distance against a brute-force 2-D reference to 1e-9 s, and points inside the
//! hull to distance ≤ 1e-12 √z s.
//!
//! Degenerate sets need no special input: duplicate, collinear or otherwise affinely
//! dependent points are never both in S (a candidate whose offset from aff(S) is below
//! 1e-12 of its distance to S's base point, or below 1e-14 R_S, is rejected), y at a
//! vertex gives S = {that vertex} and distance 0 after no major cycle, and y inside the
//! hull ends with ‖y − x‖ ≤ ε R_S. If rounding makes progress impossible before the test
//! passes (a numerically dependent candidate, or no decrease of ‖y − x‖), the previous
//! iterate is returned if gap ≤ 10⁴ ε max(R_S², ‖y − x‖ Q) or ‖y − x‖ ≤ 10⁴ ε R_S, and
//! [`HullError::Stalled`] otherwise; 10⁶ random and degenerate test instances (duplicates,
//! collinear, coplanar, integer lattices, 1e-9-thin and 1e-7-small sets) never stalled.
//!
//! # Example
//!
//! ```
//! use paboc_sim::hull::HullProjector;
//!
//! // Leaders' outputs (1, 1) and (1, −1): Co{±y_r} is the square [−1, 1]².
//! let leaders = [1.0, 1.0, 1.0, -1.0];
//! let mut hull = HullProjector::new(2, 4)?;
//! let d = hull.symmetric_hull_distance(&leaders, &[3.0, 0.5])?;
//! assert!((d.distance - 2.0).abs() < 1e-14);
//! assert!((hull.nearest()[0] - 1.0).abs() < 1e-14 && (hull.nearest()[1] - 0.5).abs() < 1e-14);
//! // Coefficients of +y_1, +y_2, −y_1, −y_2: a convex combination of the edge x = 1.
//! let lambda = hull.coefficients();
//! assert!((lambda[0] - 0.75).abs() < 1e-14 && (lambda[1] - 0.25).abs() < 1e-14);
//!
//! // A point inside the hull has distance 0.
//! let d = hull.symmetric_hull_distance(&leaders, &[0.2, -0.3])?;
//! assert!(d.distance < 1e-14);
//! # Ok::<(), paboc_sim::hull::HullError>(())
//! ```
//!
//! # References
//!
//! - Wolfe's algorithm: P. Wolfe, "Finding the nearest point in a polytope",
//!   Mathematical Programming 11 (1976) 128–149.
//! - Least squares by Householder QR: G. H. Golub and C. F. Van Loan, *Matrix
//!   Computations*, 4th ed., Johns Hopkins University Press, 2013, §5.2–5.3.

mod planar;

pub use planar::PlanarHull;

/// Default relative tolerance ε of the optimality gap, relative to s² with
/// s = max_k ‖p_k‖ + ‖y‖ (see the module documentation).
pub const DEFAULT_TOLERANCE: f64 = 1e-12;

/// A candidate whose offset from the affine hull of the current support is below this
/// fraction of its distance to the support's base point counts as affinely dependent.
const DEPENDENCE_RELATIVE: f64 = 1e-12;

/// A candidate whose offset from the affine hull of the current support is below this
/// fraction of R_S = max_{k∈S} ‖p_k − y‖ counts as affinely dependent.
const DEPENDENCE_ABSOLUTE: f64 = 1e-14;

/// When rounding stops progress, an iterate that passes the stopping test with the
/// tolerance multiplied by this factor is still returned as the answer.
const STALL_ACCEPT_FACTOR: f64 = 1e4;

/// Errors of the convex-hull distance computation.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HullError {
    /// The dimension z must be at least 1.
    #[error("the point dimension z must be at least 1, got 0")]
    ZeroDimension,
    /// The point capacity K_max must be at least 1.
    #[error("the point capacity must be at least 1, got 0")]
    ZeroCapacity,
    /// The point set is empty (K = 0).
    #[error("the point set is empty: the convex hull needs at least one point")]
    NoPoints,
    /// The flat point buffer is not a whole number of rows of length z.
    #[error("the point buffer has {len} entries, not a multiple of the dimension z = {dim}")]
    PointsLength {
        /// Length of the flat buffer.
        len: usize,
        /// The projector's dimension z.
        dim: usize,
    },
    /// More points than the projector was built for.
    #[error("{points} points exceed the projector's capacity of {capacity}")]
    TooManyPoints {
        /// Number of points K given (2M for the symmetric hull).
        points: usize,
        /// The capacity given to [`HullProjector::new`].
        capacity: usize,
    },
    /// The query point y has the wrong length.
    #[error("the query point has {found} coordinates, the projector's dimension is {expected}")]
    QueryLength {
        /// The projector's dimension z.
        expected: usize,
        /// Length of y.
        found: usize,
    },
    /// A coordinate of a point is NaN or infinite.
    #[error("coordinate {coord} of point {point} (0-based) is not finite: {value}")]
    NonFinitePoint {
        /// Index of the point (row), 0-based.
        point: usize,
        /// Index of the coordinate, 0-based.
        coord: usize,
        /// The offending value.
        value: f64,
    },
    /// A coordinate of the query point is NaN or infinite.
    #[error("coordinate {coord} (0-based) of the query point is not finite: {value}")]
    NonFiniteQuery {
        /// Index of the coordinate, 0-based.
        coord: usize,
        /// The offending value.
        value: f64,
    },
    /// The tolerance must be finite and in (0, 1).
    #[error("the tolerance must be finite and in (0, 1), got {value}")]
    InvalidTolerance {
        /// The rejected tolerance.
        value: f64,
    },
    /// The iteration bound must be at least 1.
    #[error("the iteration bound must be at least 1, got 0")]
    InvalidIterationBound,
    /// The major-cycle bound was reached before the optimality gap met the tolerance.
    #[error(
        "Wolfe's algorithm did not converge in {limit} major cycles: relative gap {relative_gap:e} > tolerance {tolerance:e}"
    )]
    IterationLimit {
        /// The bound on major cycles.
        limit: usize,
        /// gap / s² of the last iterate.
        relative_gap: f64,
        /// The effective relative tolerance ε.
        tolerance: f64,
    },
    /// Rounding stopped progress with an optimality gap above 10⁴ times the stopping
    /// threshold (see the module documentation).
    #[error(
        "Wolfe's algorithm stalled on rounding after {major_iterations} major cycles (relative gap {relative_gap:e}, tolerance {tolerance:e})"
    )]
    Stalled {
        /// Major cycles done.
        major_iterations: usize,
        /// gap / s² of the last iterate.
        relative_gap: f64,
        /// The effective relative tolerance ε.
        tolerance: f64,
    },
    /// The distance overflowed f64 (coordinates near f64::MAX).
    #[error("the distance overflows f64 (coordinates too close to f64::MAX)")]
    Overflow,
}

/// Result of one distance computation. The nearest point and the convex coefficients stay
/// in the projector: [`HullProjector::nearest`], [`HullProjector::coefficients`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct HullDistance {
    /// dist(y, Co{p_k}) = ‖y − x‖ (0 up to rounding when y is in the hull).
    pub distance: f64,
    /// Relative optimality gap max_k (y − x)·(p_k − x) / s² of the returned x, over all
    /// points: at most about ε plus the rounding of the affine minimiser (see the module
    /// documentation).
    pub relative_gap: f64,
    /// The scale s = max_k ‖p_k‖ + ‖y‖ the tolerance refers to (+∞ if it overflows for
    /// coordinates near f64::MAX; the distance itself is then still finite or an error).
    pub scale: f64,
    /// Number of major cycles (points added to the support).
    pub major_iterations: usize,
    /// Number of minor cycles (steps that removed points from the support).
    pub minor_iterations: usize,
    /// Number of points with a positive coefficient (|S| ≤ min(K, z + 1)).
    pub support_size: usize,
}

/// Reusable, allocation-free solver for the distance of a point to a convex hull.
///
/// Built once for a dimension z and a capacity K_max; [`distance`](Self::distance) and
/// [`symmetric_hull_distance`](Self::symmetric_hull_distance) then never allocate.
#[derive(Debug, Clone)]
pub struct HullProjector {
    dim: usize,
    capacity: usize,
    tolerance: f64,
    max_iterations: usize,
    /// Number of points of the last call (0 before the first successful call).
    points: usize,
    /// Shifted and scaled points q_k = (p_k − y)/c, K_max × z row-major.
    q: Vec<f64>,
    /// ‖q_k‖², length K_max.
    qn2: Vec<f64>,
    /// Support S (indices into q), length z + 1, first `n_support` used.
    support: Vec<usize>,
    n_support: usize,
    /// Support and weights before the current major cycle.
    saved_support: Vec<usize>,
    saved_w: Vec<f64>,
    saved_x: Vec<f64>,
    saved_n: usize,
    /// Weights of S.
    w: Vec<f64>,
    /// Affine minimiser coefficients of S.
    v: Vec<f64>,
    /// Current iterate in scaled units, length z.
    x: Vec<f64>,
    /// Householder QR work matrix, z columns of length z, column-major.
    qr: Vec<f64>,
    /// Norms of the QR columns before factorisation.
    col_norm: Vec<f64>,
    /// Diagonal of R.
    diag: Vec<f64>,
    /// ‖u_j‖² of the Householder vectors.
    hh_norm2: Vec<f64>,
    /// The affine minimiser as a point (minus the least-squares residual), length z.
    x_aff: Vec<f64>,
    /// Right-hand side and solution of the least-squares problem, length z.
    rhs: Vec<f64>,
    /// Dense convex coefficients of the last call, length K_max.
    lambda: Vec<f64>,
    /// Nearest point of the last call, length z.
    nearest: Vec<f64>,
}

/// How the iteration ended.
enum Exit {
    Converged,
    Stalled,
    IterationLimit,
}

/// State of an iterate of the core iteration (scaled units).
struct Run {
    /// ‖x‖².
    xx: f64,
    /// gap(x) = ‖x‖² − min_k x·q_k over all points (the reported certificate).
    gap: f64,
    /// ‖x‖² − min_{k∉S} x·q_k (−∞ if every point is in S): the stopping test.
    gap_out: f64,
    /// R_S² = max_{k∈S} ‖q_k‖².
    r2: f64,
    /// Q = max_k ‖q_k‖.
    q_max: f64,
    major: usize,
    minor: usize,
}

impl Run {
    /// The stopping rule with relative tolerance ε: gap_out ≤ ε ‖x‖ Q or ‖x‖ ≤ ε R_S.
    fn converged(&self, eps: f64) -> bool {
        self.gap_out <= eps * self.xx.sqrt() * self.q_max || self.xx <= eps * eps * self.r2
    }

    /// The acceptance rule after a rounding stall: gap ≤ f max(R_S², ‖x‖ Q) or
    /// ‖x‖ ≤ f R_S, with f = 10⁴ ε.
    fn accepts_stall(&self, f: f64) -> bool {
        self.gap <= f * self.r2.max(self.xx.sqrt() * self.q_max) || self.xx <= f * f * self.r2
    }
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| p * q).sum()
}

impl HullProjector {
    /// A projector for points in ℝ^`dim` and up to `capacity` points (use 2M for the
    /// symmetric hull of M leaders), with tolerance [`DEFAULT_TOLERANCE`] and a bound of
    /// 100 + 10 (K_max + z) major cycles.
    ///
    /// # Errors
    /// [`HullError::ZeroDimension`] if `dim == 0`, [`HullError::ZeroCapacity`] if
    /// `capacity == 0`.
    pub fn new(dim: usize, capacity: usize) -> Result<Self, HullError> {
        if dim == 0 {
            return Err(HullError::ZeroDimension);
        }
        if capacity == 0 {
            return Err(HullError::ZeroCapacity);
        }
        Ok(Self {
            dim,
            capacity,
            tolerance: DEFAULT_TOLERANCE,
            max_iterations: 100 + 10 * (capacity + dim),
            points: 0,
            q: vec![0.0; capacity * dim],
            qn2: vec![0.0; capacity],
            support: vec![0; dim + 1],
            n_support: 0,
            saved_support: vec![0; dim + 1],
            saved_w: vec![0.0; dim + 1],
            saved_x: vec![0.0; dim],
            saved_n: 0,
            w: vec![0.0; dim + 1],
            v: vec![0.0; dim + 1],
            x: vec![0.0; dim],
            qr: vec![0.0; dim * dim],
            col_norm: vec![0.0; dim],
            diag: vec![0.0; dim],
            hh_norm2: vec![0.0; dim],
            x_aff: vec![0.0; dim],
            rhs: vec![0.0; dim],
            lambda: vec![0.0; capacity],
            nearest: vec![0.0; dim],
        })
    }

    /// Sets the relative tolerance ε of the optimality gap (gap ≤ ε s²); the effective
    /// value is max(tol, 8 z ε_mach).
    ///
    /// # Errors
    /// [`HullError::InvalidTolerance`] unless `0 < tol < 1`.
    pub fn with_tolerance(mut self, tol: f64) -> Result<Self, HullError> {
        if !(tol > 0.0 && tol < 1.0) {
            return Err(HullError::InvalidTolerance { value: tol });
        }
        self.tolerance = tol;
        Ok(self)
    }

    /// Sets the bound on major cycles.
    ///
    /// # Errors
    /// [`HullError::InvalidIterationBound`] if `max_iterations == 0`.
    pub fn with_max_iterations(mut self, max_iterations: usize) -> Result<Self, HullError> {
        if max_iterations == 0 {
            return Err(HullError::InvalidIterationBound);
        }
        self.max_iterations = max_iterations;
        Ok(self)
    }

    /// The dimension z.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The maximal number of points K_max.
    #[must_use]
    pub fn capacity(&self) -> usize {
        self.capacity
    }

    /// The effective relative tolerance ε = max(tol, 8 z ε_mach).
    #[must_use]
    pub fn tolerance(&self) -> f64 {
        self.tolerance.max(8.0 * self.dim as f64 * f64::EPSILON)
    }

    /// The bound on major cycles.
    #[must_use]
    pub fn max_iterations(&self) -> usize {
        self.max_iterations
    }

    /// The nearest point x of the last call (length z; zeros before any call and after an
    /// error).
    #[must_use]
    pub fn nearest(&self) -> &[f64] {
        &self.nearest
    }

    /// The convex coefficients λ of the last call (empty before any call and after an
    /// error), one per point (length K of
    /// that call, 2M for the symmetric hull: +y_1, …, +y_M, then −y_1, …, −y_M): λ ≥ 0,
    /// Σλ = 1 and x = Σ λ_k p_k up to rounding; at most z + 1 are nonzero.
    #[must_use]
    pub fn coefficients(&self) -> &[f64] {
        &self.lambda[..self.points]
    }

    /// The indices of the points with a positive coefficient after the last successful
    /// call (Wolfe's final corral S, affinely independent, in no particular order).
    #[must_use]
    pub fn support(&self) -> &[usize] {
        &self.support[..self.n_support]
    }

    /// Distance of `y` (length z) to the convex hull of `points` (K × z, row-major, with
    /// 1 ≤ K ≤ K_max). Allocation-free.
    ///
    /// # Errors
    /// Typed errors for wrong lengths, K = 0, K > K_max, non-finite entries, and for
    /// [`HullError::IterationLimit`] / [`HullError::Stalled`] / [`HullError::Overflow`].
    pub fn distance(&mut self, points: &[f64], y: &[f64]) -> Result<HullDistance, HullError> {
        let z = self.dim;
        let k = self.check_inputs(points, y, 1)?;
        // Computational scale c = max |entry| keeps every intermediate finite.
        let c = max_abs(points).max(max_abs(y));
        let c = if c > 0.0 { c } else { 1.0 };
        let y_norm = scaled_norm(y, c);
        let mut p_max: f64 = 0.0;
        for kk in 0..k {
            let p = &points[kk * z..(kk + 1) * z];
            p_max = p_max.max(scaled_norm(p, c));
            let qk = &mut self.q[kk * z..(kk + 1) * z];
            for ((qi, &pi), &yi) in qk.iter_mut().zip(p).zip(y) {
                *qi = pi / c - yi / c;
            }
        }
        let result = self.finish(k, c, p_max + y_norm)?;
        // Nearest point as the convex combination of the original points.
        self.nearest.fill(0.0);
        for &kk in &self.support[..self.n_support] {
            let l = self.lambda[kk];
            for (xi, &pi) in self.nearest.iter_mut().zip(&points[kk * z..(kk + 1) * z]) {
                *xi += l * pi;
            }
        }
        Ok(result)
    }

    /// Distance of `y` (length z) to Co{±y_r}, the convex hull of the M leader outputs
    /// `leaders` (M × z, row-major, 2M ≤ K_max) and their negatives, without building
    /// the negated list. Point k < M is +y_{k}, point M + r is −y_r (0-based r), which
    /// is the order of [`coefficients`](Self::coefficients). Allocation-free.
    ///
    /// # Errors
    /// As [`distance`](Self::distance), with the leader rows as the points.
    pub fn symmetric_hull_distance(
        &mut self,
        leaders: &[f64],
        y: &[f64],
    ) -> Result<HullDistance, HullError> {
        let z = self.dim;
        let m = self.check_inputs(leaders, y, 2)?;
        let c = max_abs(leaders).max(max_abs(y));
        let c = if c > 0.0 { c } else { 1.0 };
        let y_norm = scaled_norm(y, c);
        let mut p_max: f64 = 0.0;
        for r in 0..m {
            let p = &leaders[r * z..(r + 1) * z];
            p_max = p_max.max(scaled_norm(p, c));
            for i in 0..z {
                let (pi, yi) = (p[i] / c, y[i] / c);
                self.q[r * z + i] = pi - yi;
                self.q[(m + r) * z + i] = -pi - yi;
            }
        }
        let result = self.finish(2 * m, c, p_max + y_norm)?;
        self.nearest.fill(0.0);
        for &kk in &self.support[..self.n_support] {
            let (r, sign) = if kk < m { (kk, 1.0) } else { (kk - m, -1.0) };
            let l = sign * self.lambda[kk];
            for (xi, &pi) in self.nearest.iter_mut().zip(&leaders[r * z..(r + 1) * z]) {
                *xi += l * pi;
            }
        }
        Ok(result)
    }

    /// Validates lengths, finiteness and capacity; returns the number of rows.
    fn check_inputs(&mut self, rows: &[f64], y: &[f64], mult: usize) -> Result<usize, HullError> {
        // No stale results after an error.
        self.points = 0;
        self.n_support = 0;
        self.nearest.fill(0.0);
        let z = self.dim;
        if y.len() != z {
            return Err(HullError::QueryLength {
                expected: z,
                found: y.len(),
            });
        }
        if rows.is_empty() {
            return Err(HullError::NoPoints);
        }
        if !rows.len().is_multiple_of(z) {
            return Err(HullError::PointsLength {
                len: rows.len(),
                dim: z,
            });
        }
        let n = rows.len() / z;
        if n * mult > self.capacity {
            return Err(HullError::TooManyPoints {
                points: n * mult,
                capacity: self.capacity,
            });
        }
        if let Some(idx) = rows.iter().position(|v| !v.is_finite()) {
            return Err(HullError::NonFinitePoint {
                point: idx / z,
                coord: idx % z,
                value: rows[idx],
            });
        }
        if let Some(coord) = y.iter().position(|v| !v.is_finite()) {
            return Err(HullError::NonFiniteQuery {
                coord,
                value: y[coord],
            });
        }
        Ok(n)
    }

    /// Runs Wolfe's iteration on the k scaled points and fills λ and the result, with
    /// `c` the computational scale and `s_c` = s / c.
    fn finish(&mut self, k: usize, c: f64, s_c: f64) -> Result<HullDistance, HullError> {
        let tol = self.tolerance();
        self.points = 0;
        let (run, exit) = self.wolfe(k, tol);
        let relative_gap = if s_c > 0.0 {
            run.gap / (s_c * s_c)
        } else {
            0.0
        };
        match exit {
            Exit::Converged => {}
            Exit::Stalled if run.accepts_stall(STALL_ACCEPT_FACTOR * tol) => {}
            Exit::Stalled => {
                self.n_support = 0;
                return Err(HullError::Stalled {
                    major_iterations: run.major,
                    relative_gap,
                    tolerance: tol,
                });
            }
            Exit::IterationLimit => {
                self.n_support = 0;
                return Err(HullError::IterationLimit {
                    limit: self.max_iterations,
                    relative_gap,
                    tolerance: tol,
                });
            }
        }
        let distance = c * run.xx.sqrt();
        if !distance.is_finite() {
            self.n_support = 0;
            return Err(HullError::Overflow);
        }
        self.lambda[..k].fill(0.0);
        for i in 0..self.n_support {
            self.lambda[self.support[i]] = self.w[i];
        }
        self.points = k;
        Ok(HullDistance {
            distance,
            relative_gap: relative_gap.max(0.0),
            scale: s_c * c,
            major_iterations: run.major,
            minor_iterations: run.minor,
            support_size: self.n_support,
        })
    }

    /// The row q_k.
    fn q_row(&self, k: usize) -> &[f64] {
        &self.q[k * self.dim..(k + 1) * self.dim]
    }

    /// x = Σ_{i∈S} w_i q_{S_i}; returns ‖x‖².
    fn update_x(&mut self) -> f64 {
        let z = self.dim;
        self.x.fill(0.0);
        for i in 0..self.n_support {
            let (wi, row) = (self.w[i], self.support[i] * z);
            for (xj, &qj) in self.x.iter_mut().zip(&self.q[row..row + z]) {
                *xj += wi * qj;
            }
        }
        dot(&self.x, &self.x)
    }

    /// max_{k∈S} ‖q_k‖².
    fn support_radius2(&self) -> f64 {
        self.support[..self.n_support]
            .iter()
            .fold(0.0, |m: f64, &kk| m.max(self.qn2[kk]))
    }

    /// The state of the current iterate and J = argmin_{k∉S} x·q_k (first index on
    /// ties; `None` if every point is in S).
    fn state(
        &self,
        k: usize,
        xx: f64,
        q_max: f64,
        major: usize,
        minor: usize,
    ) -> (Option<usize>, Run) {
        let support = &self.support[..self.n_support];
        let mut min_all = f64::INFINITY;
        let mut best: Option<(usize, f64)> = None;
        for kk in 0..k {
            let d = dot(&self.x, self.q_row(kk));
            min_all = min_all.min(d);
            if !support.contains(&kk) && best.is_none_or(|(_, b)| d < b) {
                best = Some((kk, d));
            }
        }
        let run = Run {
            xx,
            gap: xx - min_all,
            gap_out: best.map_or(f64::NEG_INFINITY, |(_, d)| xx - d),
            r2: self.support_radius2(),
            q_max,
            major,
            minor,
        };
        (best.map(|(j, _)| j), run)
    }

    /// Restores the support saved before the last major cycle and returns ‖x‖².
    fn restore(&mut self) -> f64 {
        let n = self.saved_n;
        self.support[..n].copy_from_slice(&self.saved_support[..n]);
        self.w[..n].copy_from_slice(&self.saved_w[..n]);
        self.n_support = n;
        self.x.copy_from_slice(&self.saved_x);
        dot(&self.x, &self.x)
    }

    /// Wolfe's major and minor cycles on the first k scaled points, with the relative
    /// tolerance `tol` of the stopping rule ([`Run::converged`]).
    fn wolfe(&mut self, k: usize, tol: f64) -> (Run, Exit) {
        let z = self.dim;
        // Step 0: the point of minimum norm; keep every ‖q_k‖².
        let mut k0 = 0;
        let mut best = f64::INFINITY;
        let mut q2_max: f64 = 0.0;
        for kk in 0..k {
            let nn = dot(self.q_row(kk), self.q_row(kk));
            self.qn2[kk] = nn;
            q2_max = q2_max.max(nn);
            if nn < best {
                best = nn;
                k0 = kk;
            }
        }
        let q_max = q2_max.sqrt();
        self.support[0] = k0;
        self.w[0] = 1.0;
        self.n_support = 1;
        let mut xx = self.update_x();
        let mut major = 0;
        let mut minor = 0;
        loop {
            let (j, run) = self.state(k, xx, q_max, major, minor);
            let Some(j) = j.filter(|_| !run.converged(tol)) else {
                return (run, Exit::Converged);
            };
            if major == self.max_iterations {
                return (run, Exit::IterationLimit);
            }
            if self.n_support == z + 1 {
                return (run, Exit::Stalled);
            }
            major += 1;
            let n = self.n_support;
            self.saved_n = n;
            self.saved_support[..n].copy_from_slice(&self.support[..n]);
            self.saved_w[..n].copy_from_slice(&self.w[..n]);
            self.saved_x.copy_from_slice(&self.x);
            self.support[n] = j;
            self.w[n] = 0.0;
            self.n_support = n + 1;
            loop {
                if !self.affine_minimizer() {
                    // A numerically dependent support: keep the previous iterate.
                    let xx_old = self.restore();
                    return (self.state(k, xx_old, q_max, major, minor).1, Exit::Stalled);
                }
                let n = self.n_support;
                if self.v[..n].iter().all(|&vi| vi > 0.0) {
                    self.w[..n].copy_from_slice(&self.v[..n]);
                    break;
                }
                minor += 1;
                self.minor_step();
            }
            self.x.copy_from_slice(&self.x_aff);
            let xx_new = dot(&self.x, &self.x);
            if xx_new >= xx {
                // No decrease: rounding has taken over; keep the previous iterate.
                let xx_old = self.restore();
                return (self.state(k, xx_old, q_max, major, minor).1, Exit::Stalled);
            }
            xx = xx_new;
        }
    }

    /// One minor cycle: step from w towards v until a weight vanishes, drop the points
    /// with zero weight (at least the one attaining the step) and renormalise.
    fn minor_step(&mut self) {
        let n = self.n_support;
        let mut theta = f64::INFINITY;
        let mut kmin = 0;
        for i in 0..n {
            let (wi, vi) = (self.w[i], self.v[i]);
            if vi <= 0.0 {
                let denom = wi - vi;
                let t = if denom > 0.0 { wi / denom } else { 0.0 };
                if t < theta {
                    theta = t;
                    kmin = i;
                }
            }
        }
        let theta = theta.clamp(0.0, 1.0);
        for i in 0..n {
            self.w[i] = (1.0 - theta) * self.w[i] + theta * self.v[i];
        }
        // The largest weight survives whatever rounding did.
        let mut imax = 0;
        for i in 1..n {
            if self.w[i] > self.w[imax] {
                imax = i;
            }
        }
        let keep_if_empty = self.support[imax];
        self.w[kmin] = 0.0;
        let mut m = 0;
        let mut sum = 0.0;
        for i in 0..n {
            if self.w[i] > 0.0 {
                self.support[m] = self.support[i];
                self.w[m] = self.w[i];
                sum += self.w[i];
                m += 1;
            }
        }
        if m == 0 {
            self.support[0] = keep_if_empty;
            self.w[0] = 1.0;
            m = 1;
        } else {
            for wi in &mut self.w[..m] {
                *wi /= sum;
            }
        }
        self.n_support = m;
    }

    /// Affine minimiser of the support into `v` by Householder least squares; false if
    /// the support is numerically affinely dependent (an offset from the span of the
    /// previous columns below `DEPENDENCE_RELATIVE` of the column norm or below
    /// `DEPENDENCE_ABSOLUTE` R_S).
    fn affine_minimizer(&mut self) -> bool {
        let z = self.dim;
        let n = self.n_support;
        if n == 1 {
            self.v[0] = 1.0;
            let row = self.support[0] * z;
            self.x_aff.copy_from_slice(&self.q[row..row + z]);
            return true;
        }
        let m = n - 1;
        if m > z {
            return false;
        }
        let base = self.support[0] * z;
        let abs_floor = DEPENDENCE_ABSOLUTE * self.support_radius2().sqrt();
        for j in 0..m {
            let row = self.support[j + 1] * z;
            let col = &mut self.qr[j * z..(j + 1) * z];
            for i in 0..z {
                col[i] = self.q[row + i] - self.q[base + i];
            }
            self.col_norm[j] = dot(col, col).sqrt();
        }
        for i in 0..z {
            self.rhs[i] = -self.q[base + i];
        }
        for j in 0..m {
            let (head, tail) = self.qr.split_at_mut((j + 1) * z);
            let col = &mut head[j * z..];
            let alpha = dot(&col[j..], &col[j..]).sqrt();
            if alpha <= DEPENDENCE_RELATIVE * self.col_norm[j] || alpha <= abs_floor {
                return false;
            }
            let a0 = col[j];
            let beta = if a0 >= 0.0 { -alpha } else { alpha };
            col[j] = a0 - beta;
            // ‖u‖² of the Householder vector u = col[j..] (with u_0 = a0 − β).
            let unorm2 = 2.0 * alpha * (alpha + a0.abs());
            let u = &col[j..];
            for l in 0..(m - j - 1) {
                let other = &mut tail[l * z + j..(l + 1) * z];
                let f = 2.0 * dot(u, other) / unorm2;
                for (o, &ui) in other.iter_mut().zip(u) {
                    *o -= f * ui;
                }
            }
            let f = 2.0 * dot(u, &self.rhs[j..]) / unorm2;
            for (o, &ui) in self.rhs[j..].iter_mut().zip(u) {
                *o -= f * ui;
            }
            self.diag[j] = beta;
            self.hh_norm2[j] = unorm2;
        }
        // The minimiser itself is minus the least-squares residual Q (0, c₂): accurate in
        // direction even when it is tiny compared with the points (a near-boundary y).
        self.x_aff[..m].fill(0.0);
        self.x_aff[m..].copy_from_slice(&self.rhs[m..]);
        for j in (0..m).rev() {
            let u = &self.qr[j * z + j..(j + 1) * z];
            let r = &mut self.x_aff[j..];
            let f = 2.0 * dot(u, r) / self.hh_norm2[j];
            for (o, &ui) in r.iter_mut().zip(u) {
                *o -= f * ui;
            }
        }
        for xi in &mut self.x_aff {
            *xi = -*xi;
        }
        // Back substitution R u = (Qᵀ b)[..m]; R_{jl} = qr[l z + j] for l > j.
        for j in (0..m).rev() {
            let mut s = self.rhs[j];
            for l in (j + 1)..m {
                s -= self.qr[l * z + j] * self.rhs[l];
            }
            self.rhs[j] = s / self.diag[j];
        }
        let mut sum = 0.0;
        for j in 0..m {
            self.v[j + 1] = self.rhs[j];
            sum += self.rhs[j];
        }
        self.v[0] = 1.0 - sum;
        self.v[..n].iter().all(|v| v.is_finite())
    }
}

/// max_i |v_i| (0 for an empty slice).
fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m: f64, x| m.max(x.abs()))
}

/// ‖v / c‖ without overflow for c ≥ max |v_i|.
fn scaled_norm(v: &[f64], c: f64) -> f64 {
    v.iter().map(|x| (x / c) * (x / c)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests;
