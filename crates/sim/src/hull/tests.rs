//! Tests of the hull projector (moved out of `hull/mod.rs`): hand-computed
//! distances, certificates, degenerate and extreme inputs, and property tests.

use super::*;
use proptest::prelude::*;
use proptest::test_runner::{FileFailurePersistence, RngSeed};

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        rng_seed: RngSeed::Fixed(0x5EED_4011),
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(
            "proptest-regressions/hull.txt",
        ))),
        ..ProptestConfig::default()
    }
}

/// Distance, nearest point and coefficients with a fresh projector.
fn solve(points: &[f64], z: usize, y: &[f64]) -> (HullDistance, Vec<f64>, Vec<f64>) {
    let mut h = HullProjector::new(z, points.len() / z).unwrap();
    let d = h.distance(points, y).unwrap();
    (d, h.nearest().to_vec(), h.coefficients().to_vec())
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

/// Checks (a) the variational inequality and (b) λ ∈ Δ_K with x = Σ λ_k p_k for a
/// result, in units of c = max |entry| so that extreme magnitudes stay finite.
fn check_certificate(
    points: &[f64],
    z: usize,
    y: &[f64],
    d: &HullDistance,
    x: &[f64],
    lambda: &[f64],
) {
    let k = points.len() / z;
    let c = points.iter().chain(y).fold(0.0f64, |m, v| m.max(v.abs()));
    let c = if c > 0.0 { c } else { 1.0 };
    let norm = |v: &[f64]| v.iter().map(|a| (a / c) * (a / c)).sum::<f64>().sqrt();
    // Scale s / c, computed independently of the projector.
    let s = (0..k)
        .map(|kk| norm(&points[kk * z..(kk + 1) * z]))
        .fold(0.0, f64::max)
        + norm(y);
    // A literal 1e-12 (not DEFAULT_TOLERANCE), so that a looser default fails here.
    let tol = (1e-12 + 64.0 * (z + k) as f64 * f64::EPSILON) * s * s;
    let yx: Vec<f64> = y.iter().zip(x).map(|(a, b)| a / c - b / c).collect();
    for kk in 0..k {
        let p = &points[kk * z..(kk + 1) * z];
        let vi: f64 = yx
            .iter()
            .zip(p.iter().zip(x))
            .map(|(a, (p, x))| a * (p / c - x / c))
            .sum();
        assert!(vi <= tol, "VI violated at point {kk}: {vi:e} > {tol:e}");
    }
    assert_eq!(lambda.len(), k);
    assert!(
        lambda.iter().all(|&l| l >= 0.0),
        "negative coefficient: {lambda:?}"
    );
    let sum: f64 = lambda.iter().sum();
    assert!(close(sum, 1.0, 1e-14 * k as f64), "Σλ = {sum}");
    assert!(lambda.iter().filter(|&&l| l > 0.0).count() <= (z + 1).min(k));
    for i in 0..z {
        let xi: f64 = (0..k).map(|kk| lambda[kk] * (points[kk * z + i] / c)).sum();
        assert!(
            close(xi, x[i] / c, 1e-14 * (k as f64) * s),
            "x_{i}: {xi} vs {}",
            x[i] / c
        );
    }
    let dist = yx.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        close(dist, d.distance / c, 1e-13 * s),
        "‖y − x‖/c = {dist} vs {}",
        d.distance / c
    );
    assert!(close(d.scale / c, s, 1e-14 * s) || (d.scale.is_infinite() && s * c > f64::MAX / 2.0));
    assert!(
        d.relative_gap <= 1e-12 + 64.0 * (z + k) as f64 * f64::EPSILON,
        "{:e}",
        d.relative_gap
    );
}

fn check(points: &[f64], z: usize, y: &[f64]) -> (HullDistance, Vec<f64>, Vec<f64>) {
    let (d, x, l) = solve(points, z, y);
    check_certificate(points, z, y, &d, &x, &l);
    (d, x, l)
}

// ---------------------------------------------------------------- hand cases

#[test]
fn interval_1d() {
    let pts = [2.0, -1.0, 0.5];
    let (d, x, l) = check(&pts, 1, &[5.0]);
    assert!(close(d.distance, 3.0, 1e-15) && close(x[0], 2.0, 1e-15));
    assert_eq!(l, vec![1.0, 0.0, 0.0]);
    let (d, x, _) = check(&pts, 1, &[-4.0]);
    assert!(close(d.distance, 3.0, 1e-15) && close(x[0], -1.0, 1e-15));
    let (d, x, l) = check(&pts, 1, &[1.25]);
    assert!(d.distance <= 1e-15 && close(x[0], 1.25, 1e-15));
    assert!(close(l[0] * 2.0 - l[1] + 0.5 * l[2], 1.25, 1e-15));
    // On an endpoint.
    let (d, _, _) = check(&pts, 1, &[-1.0]);
    assert_eq!(d.distance, 0.0);
}

#[test]
fn wolfe_paper_triangle_needs_a_minor_cycle() {
    // Wolfe's example: nearest point of Co{(0,2), (3,0), (−2,1)} to the origin is
    // (3/26, 15/26) on the edge (3,0)–(−2,1), λ = (0, 11/26, 15/26); the iteration
    // passes through the full triangle and drops (0,2) in a minor cycle.
    let pts = [0.0, 2.0, 3.0, 0.0, -2.0, 1.0];
    let (d, x, l) = check(&pts, 2, &[0.0, 0.0]);
    assert!(
        close(x[0], 3.0 / 26.0, 1e-15) && close(x[1], 15.0 / 26.0, 1e-15),
        "{x:?}"
    );
    assert!(close(d.distance, 234f64.sqrt() / 26.0, 1e-15));
    assert!(l[0] == 0.0 && close(l[1], 11.0 / 26.0, 1e-15) && close(l[2], 15.0 / 26.0, 1e-15));
    assert_eq!(d.major_iterations, 2);
    assert_eq!(d.minor_iterations, 1);
    assert_eq!(d.support_size, 2);
}

#[test]
fn triangle_2d_edge_vertex_inside() {
    let tri = [0.0, 0.0, 4.0, 0.0, 0.0, 3.0];
    // Outside near the hypotenuse (3x + 4y = 12): distance (3·2 + 4·2.5 − 12)/5 = 0.8.
    let (d, x, _) = check(&tri, 2, &[2.0, 2.5]);
    assert!(close(d.distance, 0.8, 1e-14), "{}", d.distance);
    assert!(close(x[0], 2.0 - 0.8 * 0.6, 1e-14) && close(x[1], 2.5 - 0.8 * 0.8, 1e-14));
    // Outside near the vertex (4, 0), in its normal cone.
    let (d, x, l) = check(&tri, 2, &[5.0, -1.0]);
    assert!(close(d.distance, 2f64.sqrt(), 1e-14) && x == vec![4.0, 0.0]);
    assert_eq!(l, vec![0.0, 1.0, 0.0]);
    // Below the bottom edge.
    let (d, x, _) = check(&tri, 2, &[1.5, -0.25]);
    assert!(close(d.distance, 0.25, 1e-15) && close(x[0], 1.5, 1e-15) && x[1].abs() < 1e-15);
    // Inside.
    let (d, x, _) = check(&tri, 2, &[1.0, 1.0]);
    assert!(d.distance < 1e-14 && close(x[0], 1.0, 1e-14) && close(x[1], 1.0, 1e-14));
    // At a vertex: no major cycle at all.
    let (d, _, l) = check(&tri, 2, &[0.0, 3.0]);
    assert_eq!((d.distance, d.major_iterations), (0.0, 0));
    assert_eq!(l, vec![0.0, 0.0, 1.0]);
    // On an edge.
    let (d, _, _) = check(&tri, 2, &[2.0, 1.5]);
    assert!(d.distance < 1e-14);
}

#[test]
fn square_and_segment_2d() {
    let sq = [1.0, 1.0, -1.0, 1.0, -1.0, -1.0, 1.0, -1.0];
    let (d, x, _) = check(&sq, 2, &[1.0 + 1e-9, 0.3]);
    assert!(close(d.distance, 1e-9, 1e-15) && close(x[0], 1.0, 1e-15) && close(x[1], 0.3, 1e-15));
    let (d, x, _) = check(&sq, 2, &[3.0, 5.0]);
    assert!(close(d.distance, 20f64.sqrt(), 1e-14) && x == vec![1.0, 1.0]);
    let (d, _, _) = check(&sq, 2, &[0.999, -0.999]);
    assert!(d.distance < 1e-14);
    let seg = [0.0, 0.0, 2.0, 2.0];
    let (d, x, l) = check(&seg, 2, &[2.0, 0.0]);
    assert!(
        close(d.distance, 2f64.sqrt(), 1e-15) && close(x[0], 1.0, 1e-15) && close(x[1], 1.0, 1e-15)
    );
    assert!(close(l[0], 0.5, 1e-15) && close(l[1], 0.5, 1e-15));
    let (d, x, _) = check(&seg, 2, &[3.0, 4.0]);
    assert!(close(d.distance, 5f64.sqrt(), 1e-15) && x == vec![2.0, 2.0]);
    let (d, _, _) = check(&seg, 2, &[0.5, 0.5]);
    assert!(d.distance < 1e-15);
}

#[test]
fn tetrahedron_3d() {
    let tet = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    // Beyond the face x + y + z = 1: distance (3 − 1)/√3, foot (1/3, 1/3, 1/3).
    let (d, x, l) = check(&tet, 3, &[1.0, 1.0, 1.0]);
    assert!(close(d.distance, 2.0 / 3f64.sqrt(), 1e-15));
    assert!(x.iter().all(|&v| close(v, 1.0 / 3.0, 1e-15)));
    assert!(l[0] == 0.0 && l[1..].iter().all(|&v| close(v, 1.0 / 3.0, 1e-15)));
    // Near the edge between (1,0,0) and (0,1,0), outside both adjacent faces.
    let (d, x, _) = check(&tet, 3, &[0.6, 0.6, -0.5]);
    assert!(
        close(d.distance, (2.0 * 0.01 + 0.25f64).sqrt(), 1e-15),
        "{}",
        d.distance
    );
    assert!(close(x[0], 0.5, 1e-15) && close(x[1], 0.5, 1e-15) && x[2].abs() < 1e-15);
    // Near a vertex.
    let (d, x, _) = check(&tet, 3, &[-1.0, -2.0, -2.0]);
    assert!(close(d.distance, 3.0, 1e-15) && x == vec![0.0, 0.0, 0.0]);
    // Inside.
    let (d, _, l) = check(&tet, 3, &[0.1, 0.2, 0.3]);
    assert!(d.distance < 1e-15);
    assert!(close(l[1], 0.1, 1e-14) && close(l[2], 0.2, 1e-14) && close(l[3], 0.3, 1e-14));
}

#[test]
fn degenerate_sets() {
    // All points equal.
    let same = [1.0, -2.0, 3.0, 1.0, -2.0, 3.0, 1.0, -2.0, 3.0];
    let (d, x, l) = check(&same, 3, &[1.0, 2.0, 0.0]);
    assert!(close(d.distance, 5.0, 1e-15) && x == vec![1.0, -2.0, 3.0]);
    assert_eq!(l.iter().filter(|&&v| v > 0.0).count(), 1);
    let (d, _, _) = check(&same, 3, &[1.0, -2.0, 3.0]);
    assert_eq!(d.distance, 0.0);
    // Collinear in 3-D (on the line t·(1, 2, 2), t ∈ [−1, 3]), with duplicates.
    let line = [
        1.0, 2.0, 2.0, -1.0, -2.0, -2.0, 3.0, 6.0, 6.0, 0.0, 0.0, 0.0, 3.0, 6.0, 6.0, 2.0, 4.0, 4.0,
    ];
    // Perpendicular offset of 3 from the point t = 1.
    let y = [1.0 + 2.0, 2.0 - 2.0, 2.0 + 1.0];
    let (d, x, _) = check(&line, 3, &y);
    assert!(close(d.distance, 3.0, 1e-14), "{}", d.distance);
    assert!(close(x[0], 1.0, 1e-14) && close(x[1], 2.0, 1e-14) && close(x[2], 2.0, 1e-14));
    assert!(d.support_size <= 2);
    // Beyond the end t = 3.
    let (d, x, _) = check(&line, 3, &[4.0, 8.0, 8.0]);
    assert!(close(d.distance, 3.0, 1e-14) && x == vec![3.0, 6.0, 6.0]);
    // On the line, inside the segment.
    let (d, _, _) = check(&line, 3, &[0.5, 1.0, 1.0]);
    assert!(d.distance < 1e-14);
    // Duplicated square vertices and a repeated centre in 2-D.
    let dup = [
        1.0, 1.0, 1.0, 1.0, -1.0, 1.0, 0.0, 0.0, -1.0, -1.0, 1.0, -1.0, -1.0, 1.0, 0.0, 0.0,
    ];
    let (d, _, _) = check(&dup, 2, &[2.0, 2.0]);
    assert!(close(d.distance, 2f64.sqrt(), 1e-15));
    let (d, _, _) = check(&dup, 2, &[0.0, 0.0]);
    assert_eq!(d.distance, 0.0);
    // Coplanar points in 3-D, y off the plane above an interior point.
    let plane = [
        0.0, 0.0, 1.0, 2.0, 0.0, 1.0, 0.0, 2.0, 1.0, 2.0, 2.0, 1.0, 1.0, 1.0, 1.0,
    ];
    let (d, _, _) = check(&plane, 3, &[0.5, 1.5, -1.5]);
    assert!(close(d.distance, 2.5, 1e-15));
    // All points zero and y zero.
    let (d, x, _) = check(&[0.0; 6], 2, &[0.0, 0.0]);
    assert_eq!((d.distance, d.scale), (0.0, 0.0));
    assert_eq!(x, vec![0.0, 0.0]);
    // A single point.
    let (d, _, l) = check(&[3.0, 4.0], 2, &[0.0, 0.0]);
    assert_eq!((d.distance, l), (5.0, vec![1.0]));
}

#[test]
fn symmetric_hull_matches_explicit_list() {
    // The paper's leaders at t = 0 (y_r = x_r(0), R = I): 7, 8, 9.
    let leaders = [1.0, 0.0, 0.0, 1.2, -0.8, 0.6];
    let mut both = leaders.to_vec();
    both.extend(leaders.iter().map(|v| -v));
    let mut h = HullProjector::new(2, 6).unwrap();
    for y in [
        [2.0, 1.5],
        [0.1, 0.2],
        [-3.0, 0.4],
        [0.9, -0.05],
        [0.0, 1.2],
    ] {
        let ds = h.symmetric_hull_distance(&leaders, &y).unwrap();
        let (xs, ls) = (h.nearest().to_vec(), h.coefficients().to_vec());
        let de = h.distance(&both, &y).unwrap();
        assert!(close(ds.distance, de.distance, 1e-15), "{y:?}");
        assert_eq!(xs, h.nearest());
        assert_eq!(ls, h.coefficients());
        check_certificate(&both, 2, &y, &ds, &xs, &ls);
    }
    // Collinear leaders (y_2 = −2 y_1) make ±y_r collinear: a segment.
    let d = h
        .symmetric_hull_distance(&[1.0, 1.0, -2.0, -2.0], &[0.0, 3.0])
        .unwrap();
    assert!(close(d.distance, 4.5f64.sqrt(), 1e-14), "{}", d.distance);
    // A zero leader.
    let d = h.symmetric_hull_distance(&[0.0, 0.0], &[0.0, 3.0]).unwrap();
    assert_eq!(d.distance, 3.0);
    // Capacity: 3 leaders need 6.
    let mut small = HullProjector::new(2, 5).unwrap();
    assert_eq!(
        small.symmetric_hull_distance(&leaders, &[0.0, 0.0]),
        Err(HullError::TooManyPoints {
            points: 6,
            capacity: 5
        })
    );
}

#[test]
fn scale_invariance_and_large_coordinates() {
    let tri = [0.0, 0.0, 4.0, 0.0, 0.0, 3.0];
    for e in [-200, -20, 0, 20, 200, 300] {
        let f = 10f64.powi(e);
        let pts: Vec<f64> = tri.iter().map(|v| v * f).collect();
        let y = [2.0 * f, 2.5 * f];
        let (d, _, _) = check(&pts, 2, &y);
        assert!(
            close(d.distance / f, 0.8, 1e-14),
            "e = {e}: {}",
            d.distance / f
        );
    }
    let big = f64::MAX / 2.0;
    let (d, _, _) = check(&[big, big, big, -big], 2, &[big, 0.0]);
    assert!(d.distance < 1e-12 * big);
}

#[test]
fn bad_input_is_typed() {
    assert_eq!(
        HullProjector::new(0, 3).unwrap_err(),
        HullError::ZeroDimension
    );
    assert_eq!(
        HullProjector::new(2, 0).unwrap_err(),
        HullError::ZeroCapacity
    );
    let h = HullProjector::new(2, 3).unwrap();
    for tol in [0.0, -1.0, 1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            h.clone().with_tolerance(tol),
            Err(HullError::InvalidTolerance { .. })
        ));
    }
    assert_eq!(
        h.clone().with_max_iterations(0).unwrap_err(),
        HullError::InvalidIterationBound
    );
    let mut h = h;
    assert_eq!(h.distance(&[], &[0.0, 0.0]), Err(HullError::NoPoints));
    assert_eq!(
        h.distance(&[1.0, 2.0, 3.0], &[0.0, 0.0]),
        Err(HullError::PointsLength { len: 3, dim: 2 })
    );
    assert_eq!(
        h.distance(&[0.0; 8], &[0.0, 0.0]),
        Err(HullError::TooManyPoints {
            points: 4,
            capacity: 3
        })
    );
    assert_eq!(
        h.distance(&[0.0; 4], &[0.0]),
        Err(HullError::QueryLength {
            expected: 2,
            found: 1
        })
    );
    assert!(matches!(
        h.distance(&[0.0, 1.0, f64::NAN, 0.0], &[0.0, 0.0]),
        Err(HullError::NonFinitePoint {
            point: 1,
            coord: 0,
            ..
        })
    ));
    assert!(matches!(
        h.distance(&[0.0, 1.0], &[0.0, f64::NEG_INFINITY]),
        Err(HullError::NonFiniteQuery { coord: 1, .. })
    ));
    assert_eq!(
        h.symmetric_hull_distance(&[], &[0.0, 0.0]),
        Err(HullError::NoPoints)
    );
    assert!(matches!(
        h.symmetric_hull_distance(&[f64::INFINITY, 0.0], &[0.0, 0.0]),
        Err(HullError::NonFinitePoint {
            point: 0,
            coord: 0,
            ..
        })
    ));
    // An error leaves no stale result behind.
    h.distance(&[1.0, 2.0], &[0.0, 0.0]).unwrap();
    assert_eq!(
        (h.coefficients(), h.nearest()),
        (&[1.0][..], &[1.0, 2.0][..])
    );
    assert!(h.distance(&[1.0, f64::NAN], &[0.0, 0.0]).is_err());
    assert!(h.coefficients().is_empty() && h.support().is_empty());
    assert_eq!(h.nearest(), &[0.0, 0.0]);
    // Overflow of the distance itself.
    let m = f64::MAX;
    assert_eq!(h.distance(&[m, m], &[-m, -m]), Err(HullError::Overflow));
    let msg = h
        .distance(&[0.0, 1.0, f64::NAN, 0.0], &[0.0, 0.0])
        .unwrap_err()
        .to_string();
    assert!(msg.contains("point 1"), "{msg}");
}

#[test]
fn iteration_bound_is_enforced() {
    // Wolfe's triangle needs two major cycles.
    let pts = [0.0, 2.0, 3.0, 0.0, -2.0, 1.0];
    let mut h = HullProjector::new(2, 3)
        .unwrap()
        .with_max_iterations(1)
        .unwrap();
    assert!(matches!(
        h.distance(&pts, &[0.0, 0.0]),
        Err(HullError::IterationLimit { limit: 1, .. })
    ));
    let mut h = h.with_max_iterations(2).unwrap();
    assert!(h.distance(&pts, &[0.0, 0.0]).is_ok());
}

#[test]
fn reuse_with_fewer_points_and_accessors() {
    let mut h = HullProjector::new(2, 4).unwrap();
    assert_eq!((h.dim(), h.capacity()), (2, 4));
    assert_eq!(h.tolerance(), DEFAULT_TOLERANCE);
    h.distance(&[0.0, 0.0, 4.0, 0.0, 0.0, 3.0, 4.0, 3.0], &[5.0, 5.0])
        .unwrap();
    assert_eq!(h.coefficients(), &[0.0, 0.0, 0.0, 1.0]);
    assert_eq!(h.support(), &[3]);
    let d = h.distance(&[0.0, 0.0, 4.0, 0.0], &[2.0, 1.0]).unwrap();
    assert_eq!(h.coefficients().len(), 2);
    assert!(close(d.distance, 1.0, 1e-15));
    let coarse = HullProjector::new(3, 2)
        .unwrap()
        .with_tolerance(1e-6)
        .unwrap();
    assert_eq!(coarse.tolerance(), 1e-6);
}

// ------------------------------------------------------------ brute force 2-D

fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

fn segment_distance(y: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let dd = d[0] * d[0] + d[1] * d[1];
    let t = if dd > 0.0 {
        (((y[0] - a[0]) * d[0] + (y[1] - a[1]) * d[1]) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    ((y[0] - a[0] - t * d[0]).powi(2) + (y[1] - a[1] - t * d[1]).powi(2)).sqrt()
}

/// Distance to the convex polygon of a monotone-chain hull (Andrew's algorithm).
fn brute_force_2d(points: &[f64], y: [f64; 2]) -> f64 {
    // `+ 0.0` turns −0 into +0 so that the lexicographic order is the numeric one.
    let mut p: Vec<[f64; 2]> = points.chunks(2).map(|c| [c[0] + 0.0, c[1] + 0.0]).collect();
    p.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    p.dedup();
    if p.len() == 1 {
        return segment_distance(y, p[0], p[0]);
    }
    let mut hull: Vec<[f64; 2]> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let iter: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
            Box::new(p.iter())
        } else {
            Box::new(p.iter().rev())
        };
        for &q in iter {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], q) <= 0.0
            {
                hull.pop();
            }
            hull.push(q);
        }
        hull.pop();
    }
    let n = hull.len();
    let inside = n >= 3 && (0..n).all(|i| cross(hull[i], hull[(i + 1) % n], y) >= 0.0);
    if inside {
        return 0.0;
    }
    (0..n.max(2))
        .map(|i| segment_distance(y, hull[i % n], hull[(i + 1) % n]))
        .fold(f64::INFINITY, f64::min)
}

// ---------------------------------------------------------------- properties

/// (dimension, points, query): general, duplicated, collinear, coplanar, integer
/// lattice, nearly collinear and tightly clustered point sets, z ∈ 1..=8, K ∈ 1..=20,
/// magnitudes 1e-3..1e3.
fn instance(max_z: usize) -> impl Strategy<Value = (usize, Vec<f64>, Vec<f64>)> {
    (1..=max_z, 1usize..=20, 0u8..7, -3i32..=3).prop_flat_map(|(z, k, mode, e)| {
        (
            proptest::collection::vec(-1.0f64..1.0, k * z),
            proptest::collection::vec(-1.5f64..1.5, z),
            proptest::collection::vec(-1.0f64..1.0, 3 * z),
        )
            .prop_map(move |(raw, y, basis)| {
                let f = 10f64.powi(e);
                let mut pts = raw.clone();
                match mode {
                    // Duplicates: only three distinct points.
                    1 => {
                        for kk in 3..k {
                            for i in 0..z {
                                pts[kk * z + i] = raw[(kk % 3) * z + i];
                            }
                        }
                    }
                    // Collinear: a + t b.
                    2 => {
                        for kk in 0..k {
                            for i in 0..z {
                                pts[kk * z + i] = basis[i] + raw[kk * z] * basis[z + i];
                            }
                        }
                    }
                    // Coplanar: a + t b + u c.
                    3 => {
                        for kk in 0..k {
                            let (t, u) = (raw[kk * z], raw[kk * z + (z - 1)]);
                            for i in 0..z {
                                pts[kk * z + i] =
                                    basis[i] + t * basis[z + i] + u * basis[2 * z + i];
                            }
                        }
                    }
                    // Small integer lattice: ties, cospherical and coplanar subsets.
                    4 => {
                        for v in &mut pts {
                            *v = (*v * 2.0).round();
                        }
                    }
                    // Nearly collinear: a + t b + 1e-9 noise.
                    5 => {
                        for kk in 0..k {
                            for i in 0..z {
                                pts[kk * z + i] = basis[i]
                                    + raw[kk * z] * basis[z + i]
                                    + 1e-9 * raw[(kk * z + i + 1) % (k * z)];
                            }
                        }
                    }
                    // A tiny cluster (radius 1e-7) around a, far from y relative to its size.
                    6 => {
                        for kk in 0..k {
                            for i in 0..z {
                                pts[kk * z + i] = basis[i] + 1e-7 * raw[kk * z + i];
                            }
                        }
                    }
                    _ => {}
                }
                let mut y = y;
                if mode == 4 {
                    for v in &mut y {
                        *v = (*v * 2.0).round() / 2.0;
                    }
                }
                (
                    z,
                    pts.iter().map(|v| v * f).collect(),
                    y.iter().map(|v| v * f).collect(),
                )
            })
    })
}

proptest! {
    #![proptest_config(config(384))]

    /// (a) variational inequality, (b) λ ∈ Δ_K reproducing x, (e) z ∈ 1..=8, K ∈ 1..=20.
    #[test]
    fn prop_certificate((z, pts, y) in instance(8)) {
        check(&pts, z, &y);
    }

    /// (c) a convex combination of the points is at distance ≈ 0.
    #[test]
    fn prop_inside((z, pts, _y) in instance(8), w in proptest::collection::vec(0.0f64..1.0, 20)) {
        let k = pts.len() / z;
        let sum: f64 = w[..k].iter().sum::<f64>() + 1e-3;
        let y: Vec<f64> = (0..z)
            .map(|i| (0..k).map(|kk| pts[kk * z + i] * (w[kk] + 1e-3 / k as f64) / sum).sum())
            .collect();
        let (d, _, _) = check(&pts, z, &y);
        prop_assert!(d.distance <= 1e-12 * (z as f64).sqrt() * d.scale.max(1e-300), "{:e}", d.distance / d.scale);
    }

    /// (d) agreement with the monotone-chain reference in 2-D, to 1e-9 of the scale.
    #[test]
    fn prop_brute_force_2d((_z, pts, y) in instance(2).prop_filter("2-D", |(z, _, _)| *z == 2)) {
        let (d, _, _) = check(&pts, 2, &y);
        let reference = brute_force_2d(&pts, [y[0], y[1]]);
        prop_assert!((d.distance - reference).abs() <= 1e-9 * d.scale, "{} vs {reference}", d.distance);
    }

    /// The symmetric hull agrees with the explicit ± list.
    #[test]
    fn prop_symmetric((z, pts, y) in instance(8)) {
        let m = pts.len() / z;
        let mut both = pts.clone();
        both.extend(pts.iter().map(|v| -v));
        let mut h = HullProjector::new(z, 2 * m).unwrap();
        let ds = h.symmetric_hull_distance(&pts, &y).unwrap();
        let (xs, ls) = (h.nearest().to_vec(), h.coefficients().to_vec());
        check_certificate(&both, z, &y, &ds, &xs, &ls);
        let de = h.distance(&both, &y).unwrap();
        prop_assert!((ds.distance - de.distance).abs() <= 1e-12 * ds.scale);
    }
}

/// Many more cases in release mode: `cargo test --release -- --ignored hull`.
#[test]
#[ignore = "stress run, about a minute in release mode"]
fn stress_many_cases() {
    let mut runner = proptest::test_runner::TestRunner::new(config(200_000));
    runner
        .run(&instance(8), |(z, pts, y)| {
            let (d, _, _) = check(&pts, z, &y);
            if z == 2 {
                let reference = brute_force_2d(&pts, [y[0], y[1]]);
                assert!(
                    (d.distance - reference).abs() <= 1e-9 * d.scale,
                    "{} vs {reference}",
                    d.distance
                );
            }
            // The centroid is inside.
            let k = pts.len() / z;
            let centroid: Vec<f64> = (0..z)
                .map(|i| (0..k).map(|kk| pts[kk * z + i]).sum::<f64>() / k as f64)
                .collect();
            let (d, _, _) = check(&pts, z, &centroid);
            assert!(
                d.distance <= 1e-12 * (z as f64).sqrt() * d.scale,
                "{:e}",
                d.distance / d.scale
            );
            Ok(())
        })
        .unwrap();
}
