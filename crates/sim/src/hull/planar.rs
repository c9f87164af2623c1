//! Distances of many points to one convex polygon in the plane.
//!
//! At a record time every follower's output yᵢ is measured against the same hull
//! Co{±y_r} of the M leader outputs. In the plane (z = 2) that hull is a convex polygon
//! with at most 2M vertices, built once per record time by Andrew's monotone chain
//! (O(M log M)); each distance is then a point-in-polygon test (one cross product per
//! edge) and, outside, the smallest point-to-edge distance: O(M) flops with no
//! iteration, where Wolfe's algorithm ([`super::HullProjector`]) runs its major and
//! minor cycles for every follower.
//!
//! Exact up to rounding: a point inside (or on the boundary) has distance 0, and
//! outside the nearest point of a convex polygon lies on one of its edges, so the
//! smallest edge distance is the distance. A hull with fewer than three vertices (all
//! leader outputs on a line through the origin, or all zero) is refused by
//! [`PlanarHull::build_symmetric`]; the caller then uses Wolfe's algorithm, which handles
//! degenerate sets. Points within rounding (10⁻¹⁴ of the scale) of collinear with their
//! neighbours are dropped from the vertex list, which moves the boundary by at most
//! that much.
//!
//! Reference: A. M. Andrew, "Another efficient algorithm for convex hulls in two
//! dimensions", Information Processing Letters 9 (1979) 216–219.

/// A convex polygon (counter-clockwise, no three consecutive vertices collinear)
/// for repeated distance queries; the buffers are reused across builds.
#[derive(Debug, Clone, Default)]
pub struct PlanarHull {
    /// The candidate points, then the vertices in counter-clockwise order.
    points: Vec<[f64; 2]>,
    vertices: Vec<[f64; 2]>,
    /// max ‖p‖ over the points (the scale of the collinearity threshold).
    scale: f64,
}

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

impl PlanarHull {
    /// An empty hull (build it before querying).
    #[must_use]
    pub fn new() -> PlanarHull {
        PlanarHull::default()
    }

    /// Builds Co{±y_r} from the M leader outputs `leaders` (M × 2, row-major). Returns
    /// `false` (and leaves no usable hull) when an entry is not finite or the hull has
    /// fewer than three vertices (a segment or a point).
    pub fn build_symmetric(&mut self, leaders: &[f64]) -> bool {
        self.vertices.clear();
        self.points.clear();
        if leaders.is_empty()
            || !leaders.len().is_multiple_of(2)
            || !leaders.iter().all(|v| v.is_finite())
        {
            return false;
        }
        for p in leaders.chunks_exact(2) {
            self.points.push([p[0], p[1]]);
            self.points.push([-p[0], -p[1]]);
        }
        self.scale = self
            .points
            .iter()
            .map(|p| p[0].hypot(p[1]))
            .fold(0.0, f64::max);
        if !(self.scale > 0.0 && self.scale.is_finite()) {
            return false;
        }
        self.points
            .sort_unstable_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        self.points.dedup();
        // A turn counts as one when its parallelogram exceeds this (rounding of a cross
        // product of vectors of length ≤ 2·scale is a few ε·scale²).
        let eps = 1e-14 * self.scale * self.scale;
        let pts = &self.points;
        let hull = &mut self.vertices;
        // Lower chain left to right, then upper chain right to left.
        for pass in 0..2 {
            let start = hull.len();
            let push = |p: [f64; 2], hull: &mut Vec<[f64; 2]>| {
                while hull.len() >= start + 2
                    && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= eps
                {
                    hull.pop();
                }
                hull.push(p);
            };
            if pass == 0 {
                for &p in pts.iter() {
                    push(p, hull);
                }
            } else {
                for &p in pts.iter().rev() {
                    push(p, hull);
                }
            }
            // The chain's last point starts the other chain.
            hull.pop();
        }
        if self.vertices.len() < 3 {
            self.vertices.clear();
            return false;
        }
        true
    }

    /// Number of vertices of the last successful build (0 if none).
    #[must_use]
    pub fn vertex_count(&self) -> usize {
        self.vertices.len()
    }

    /// Euclidean distance of `y` to the polygon (0 inside and on the boundary); `None`
    /// without a successful build.
    #[must_use]
    pub fn distance(&self, y: [f64; 2]) -> Option<f64> {
        let v = &self.vertices;
        let k = v.len();
        if k < 3 {
            return None;
        }
        let mut best = f64::INFINITY;
        let mut inside = true;
        for i in 0..k {
            let a = v[i];
            let b = v[(i + 1) % k];
            let e = [b[0] - a[0], b[1] - a[1]];
            let d = [y[0] - a[0], y[1] - a[1]];
            if e[0] * d[1] - e[1] * d[0] < 0.0 {
                inside = false;
            }
            let len2 = e[0] * e[0] + e[1] * e[1];
            let t = ((e[0] * d[0] + e[1] * d[1]) / len2).clamp(0.0, 1.0);
            let (rx, ry) = (d[0] - t * e[0], d[1] - t * e[1]);
            best = best.min(rx * rx + ry * ry);
        }
        // Squared distances compared, one square root (coordinates are far from f64's
        // overflow for any recordable state: the run stops at the blow-up bound).
        Some(if inside { 0.0 } else { best.sqrt() })
    }
}

#[cfg(test)]
mod tests {
    use super::PlanarHull;
    use crate::hull::HullProjector;
    use paboc_numeric::SplitMix64;

    /// Against Wolfe's algorithm on random leader sets and query points (inside, near
    /// the boundary and far outside), including leaders that repeat or lie on one line.
    #[test]
    fn agrees_with_wolfe_on_random_and_degenerate_sets() {
        let mut g = SplitMix64::new(0x4011);
        let mut wolfe = HullProjector::new(2, 16).unwrap();
        let mut planar = PlanarHull::new();
        let (mut built, mut refused, mut outside) = (0, 0, 0);
        for case in 0..4000 {
            let m = 1 + case % 8;
            let mut leaders: Vec<f64> = (0..2 * m).map(|_| g.range(-2.0, 2.0)).collect();
            match case % 5 {
                // A repeated leader.
                1 if m > 1 => {
                    leaders[2] = leaders[0];
                    leaders[3] = leaders[1];
                }
                // Every leader on one line through the origin: a segment.
                2 => {
                    for r in 0..m {
                        let s = g.range(-2.0, 2.0);
                        leaders[2 * r] = 0.3 * s;
                        leaders[2 * r + 1] = -0.7 * s;
                    }
                }
                // Leaders 1e6 larger.
                3 => leaders.iter_mut().for_each(|v| *v *= 1e6),
                _ => {}
            }
            if !planar.build_symmetric(&leaders) {
                refused += 1;
                continue;
            }
            built += 1;
            let s = leaders.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            for _ in 0..20 {
                let spread = if g.range(0.0, 1.0) < 0.5 { 1.5 } else { 6.0 };
                let y = [g.range(-spread, spread) * s, g.range(-spread, spread) * s];
                let w = wolfe.symmetric_hull_distance(&leaders, &y).unwrap();
                let p = planar.distance(y).unwrap();
                let scale = w.scale;
                assert!(
                    (p - w.distance).abs() <= 1e-11 * scale,
                    "case {case}: planar {p} vs Wolfe {} (scale {scale})",
                    w.distance
                );
                if p > 0.0 {
                    outside += 1;
                }
            }
        }
        // Every kind of case occurred.
        assert!(
            built > 2000 && refused > 500 && outside > 10_000,
            "{built} {refused} {outside}"
        );
    }

    #[test]
    fn square_hull_by_hand_and_refusals() {
        let mut h = PlanarHull::new();
        // Co{±(1, 1), ±(1, −1)} = [−1, 1]²; the extra leader (0.5, 0) is inside.
        assert!(h.build_symmetric(&[1.0, 1.0, 1.0, -1.0, 0.5, 0.0]));
        assert_eq!(h.vertex_count(), 4);
        assert_eq!(h.distance([3.0, 0.5]), Some(2.0));
        assert_eq!(h.distance([0.2, -0.3]), Some(0.0));
        assert_eq!(h.distance([1.0, 1.0]), Some(0.0));
        let corner = h.distance([4.0, 5.0]).unwrap();
        assert!((corner - 5.0).abs() < 1e-15);
        // A segment, a point, the origin, non-finite and malformed input are refused.
        assert!(!h.build_symmetric(&[1.0, 2.0, 2.0, 4.0]));
        assert!(!h.build_symmetric(&[0.0, 0.0]));
        assert!(!h.build_symmetric(&[1.0, f64::NAN, 0.0, 1.0]));
        assert!(!h.build_symmetric(&[1.0]));
        assert!(!h.build_symmetric(&[]));
        assert_eq!(h.distance([0.0, 0.0]), None);
    }
}
