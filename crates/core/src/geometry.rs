//! Geometry the planners and metrics share: distances between points and segments in 3D, the
//! exact closest approach of two points moving linearly over the same time interval, and a
//! spatial-grid search for pairs of points that are too close.
//!
//! Every function here is total on finite input: degenerate (zero-length) segments and parallel
//! segments have their own branches, so no input of finite numbers gives a NaN.

/// A point or a vector in the world frame, in metres: x, y and z (up).
pub type Point = nalgebra::Vector3<f64>;

/// The parameter `t` in `[0, 1]` of the point `a + t (b - a)` of the segment `[a, b]` nearest to
/// `p`; 0 for a zero-length segment.
pub fn closest_parameter_on_segment(p: &Point, a: &Point, b: &Point) -> f64 {
    let ab = b - a;
    let length_squared = ab.norm_squared();
    if length_squared > 0.0 {
        // The ratio can overflow to +-inf for a nearly degenerate segment far from p; the clamp
        // maps that to an end point, which is then the right answer. Written out rather than
        // `clamp`, which keeps -0.0 (printed "-0 %" of a move).
        let t = (p - a).dot(&ab) / length_squared;
        if t > 0.0 { t.min(1.0) } else { 0.0 }
    } else {
        0.0
    }
}

/// The distance in metres from `p` to the segment `[a, b]` (to `a` when `a == b`).
pub fn point_segment_distance(p: &Point, a: &Point, b: &Point) -> f64 {
    let t = closest_parameter_on_segment(p, a, b);
    (p - (a + (b - a) * t)).norm()
}

/// The smallest distance in metres between a point of segment `[p0, p1]` and a point of segment
/// `[q0, q1]`.
///
/// The closest-points construction of Ericson, *Real-Time Collision Detection* (2005), section
/// 5.1.9: minimise over the first parameter with the second eliminated, clamp, then re-solve the
/// other. Parallel segments (where the 2x2 system is singular) start from `s = 0`; the clamping that
/// follows still finds a closest pair, because for parallel lines every `s` whose optimal `t` lies
/// in `[0, 1]` is optimal.
pub fn segment_segment_distance(p0: &Point, p1: &Point, q0: &Point, q1: &Point) -> f64 {
    let d1 = p1 - p0;
    let d2 = q1 - q0;
    let r = p0 - q0;
    let a = d1.norm_squared();
    let e = d2.norm_squared();
    if a <= 0.0 && e <= 0.0 {
        return r.norm();
    }
    let (s, t) = if a <= 0.0 {
        (0.0, closest_parameter_on_segment(p0, q0, q1))
    } else if e <= 0.0 {
        (closest_parameter_on_segment(q0, p0, p1), 0.0)
    } else {
        let b = d1.dot(&d2);
        let c = d1.dot(&r);
        let f = d2.dot(&r);
        let denominator = a * e - b * b;
        // Relative test: a * e - b^2 = |d1|^2 |d2|^2 sin^2(angle), so this treats angles below
        // about 1e-8 rad as parallel.
        let mut s = if denominator > f64::EPSILON * a * e {
            ((b * f - c * e) / denominator).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let mut t = (b * s + f) / e;
        if t < 0.0 {
            t = 0.0;
            s = (-c / a).clamp(0.0, 1.0);
        } else if t > 1.0 {
            t = 1.0;
            s = ((b - c) / a).clamp(0.0, 1.0);
        }
        (s, t)
    };
    ((p0 + d1 * s) - (q0 + d2 * t)).norm()
}

/// The closest approach of two points moving at constant velocity over the same time interval.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Fraction of the interval, in `[0, 1]`, at which the distance is smallest (the earliest such
    /// time when the distance is constant).
    pub fraction: f64,
    /// The smallest distance, in metres.
    pub distance: f64,
}

/// The exact closest approach of point A moving linearly from `a0` to `a1` and point B moving
/// linearly from `b0` to `b1`, both over the same interval.
///
/// This is D_C (the paper's Eq. 10) for two drones on synchronized straight-line moves, and for a
/// moving drone and a hovering one (`b0 == b1`). The relative position `(a0 - b0) + s ((a1 - a0) -
/// (b1 - b0))` is linear in the fraction `s`, so the answer is the distance from the origin to the
/// segment `[a0 - b0, a1 - b1]`.
pub fn closest_approach(a0: &Point, a1: &Point, b0: &Point, b1: &Point) -> Approach {
    let start = a0 - b0;
    let end = a1 - b1;
    let origin = Point::zeros();
    let fraction = closest_parameter_on_segment(&origin, &start, &end);
    Approach {
        fraction,
        distance: (start + (end - start) * fraction).norm(),
    }
}

/// A pair of points found closer than a threshold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClosePair {
    /// Index of the earlier point of the pair (0-based).
    pub first: usize,
    /// Index of the later point of the pair (0-based), `first < second`.
    pub second: usize,
    /// Their distance, in metres.
    pub distance: f64,
}

/// Finds a pair of points at a distance of at most `threshold` metres, or `None` when every pair
/// is farther apart.
///
/// The answer is deterministic: the pair with the smallest `second` index, and for that the
/// smallest `first`. Points are hashed into a grid of cubic cells of side `threshold`, so only
/// neighbouring cells are compared and `n` well-spread points cost O(n) rather than O(n^2).
/// `threshold` must be positive and finite.
pub fn find_close_pair(points: &[Point], threshold: f64) -> Option<ClosePair> {
    debug_assert!(threshold > 0.0 && threshold.is_finite());
    let grid = crate::spatial::CellGrid::new(points, threshold);
    for (second, p) in points.iter().enumerate() {
        let mut best: Option<ClosePair> = None;
        grid.for_each_earlier_neighbour(second, |first| {
            let distance = (points[first] - p).norm();
            if distance <= threshold && best.is_none_or(|b| first < b.first) {
                best = Some(ClosePair {
                    first,
                    second,
                    distance,
                });
            }
        });
        if best.is_some() {
            return best;
        }
    }
    None
}

/// The smallest distance in metres between two of `points`, or `None` for fewer than two.
///
/// A sweep along x: points sorted by x, each compared only with those after it whose x lies
/// within the best distance so far. O(n log n) for well-spread points.
pub fn min_pair_distance(points: &[Point]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let mut order: Vec<usize> = (0..points.len()).collect();
    order.sort_by(|&a, &b| points[a].x.total_cmp(&points[b].x));
    let mut best = f64::INFINITY;
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if points[j].x - points[i].x >= best {
                break;
            }
            best = best.min((points[j] - points[i]).norm());
        }
    }
    Some(best)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn p(x: f64, y: f64, z: f64) -> Point {
        Point::new(x, y, z)
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn point_segment_interior_end_and_degenerate() {
        let a = p(0.0, 0.0, 0.0);
        let b = p(4.0, 0.0, 0.0);
        // Foot of the perpendicular inside the segment: distance is the height.
        assert!(close(
            point_segment_distance(&p(1.0, 3.0, 0.0), &a, &b),
            3.0
        ));
        // Beyond b: distance to b, a 3-4-5 triangle.
        assert!(close(
            point_segment_distance(&p(7.0, 4.0, 0.0), &a, &b),
            5.0
        ));
        // Before a, in 3D: sqrt(1 + 4 + 4) = 3.
        assert!(close(
            point_segment_distance(&p(-1.0, 2.0, 2.0), &a, &b),
            3.0
        ));
        // Zero-length segment: the distance between two points, sqrt(1 + 4 + 4) = 3.
        let c = p(1.0, 1.0, 1.0);
        assert!(close(
            point_segment_distance(&p(2.0, 3.0, 3.0), &c, &c),
            3.0
        ));
        // A point on the segment.
        assert!(close(
            point_segment_distance(&p(2.5, 0.0, 0.0), &a, &b),
            0.0
        ));
    }

    #[test]
    fn segments_crossing_skew_and_disjoint() {
        let o = Point::zeros();
        // Crossing in a plane.
        let d = segment_segment_distance(
            &p(-1.0, 0.0, 0.0),
            &p(1.0, 0.0, 0.0),
            &p(0.0, -1.0, 0.0),
            &p(0.0, 1.0, 0.0),
        );
        assert!(close(d, 0.0));
        // Skew: x axis and a parallel of the y axis at height 2.
        let d = segment_segment_distance(
            &p(-1.0, 0.0, 0.0),
            &p(1.0, 0.0, 0.0),
            &p(0.0, -1.0, 2.0),
            &p(0.0, 1.0, 2.0),
        );
        assert!(close(d, 2.0));
        // Skew, with the lines' closest points outside the first segment: the nearest pair is its
        // end (1,0,0) and (3,0,2) on the second, sqrt(4 + 4) apart.
        let d =
            segment_segment_distance(&o, &p(1.0, 0.0, 0.0), &p(3.0, -1.0, 2.0), &p(3.0, 1.0, 2.0));
        assert!(close(d, 8.0_f64.sqrt()));
        // Collinear, disjoint: gap of 1.
        let d =
            segment_segment_distance(&o, &p(1.0, 0.0, 0.0), &p(2.0, 0.0, 0.0), &p(5.0, 0.0, 0.0));
        assert!(close(d, 1.0));
        // An end point touching the other segment's interior (a T).
        let d = segment_segment_distance(
            &p(-1.0, 0.0, 0.0),
            &p(1.0, 0.0, 0.0),
            &p(0.0, 0.0, 0.0),
            &p(0.0, 3.0, 0.0),
        );
        assert!(close(d, 0.0));
    }

    #[test]
    fn parallel_segments() {
        // Overlapping parallels 3 apart.
        let d = segment_segment_distance(
            &p(0.0, 0.0, 0.0),
            &p(4.0, 0.0, 0.0),
            &p(2.0, 3.0, 0.0),
            &p(6.0, 3.0, 0.0),
        );
        assert!(close(d, 3.0));
        // Same but the second runs the other way.
        let d = segment_segment_distance(
            &p(0.0, 0.0, 0.0),
            &p(4.0, 0.0, 0.0),
            &p(6.0, 3.0, 0.0),
            &p(2.0, 3.0, 0.0),
        );
        assert!(close(d, 3.0));
        // Parallel, not overlapping: from (4,0,0) to (7,4,0) is 5.
        let d = segment_segment_distance(
            &p(0.0, 0.0, 0.0),
            &p(4.0, 0.0, 0.0),
            &p(7.0, 4.0, 0.0),
            &p(9.0, 4.0, 0.0),
        );
        assert!(close(d, 5.0));
        // Parallel in 3D, stacked 1.5 m in z, overlapping.
        let d = segment_segment_distance(
            &p(0.0, 0.0, 10.0),
            &p(2.0, 2.0, 10.0),
            &p(1.0, 1.0, 11.5),
            &p(3.0, 3.0, 11.5),
        );
        assert!(close(d, 1.5));
    }

    #[test]
    fn degenerate_segments() {
        let a = p(0.0, 0.0, 0.0);
        let b = p(4.0, 0.0, 0.0);
        // First segment a point above the middle of the second.
        let q = p(2.0, 0.0, 2.0);
        assert!(close(segment_segment_distance(&q, &q, &a, &b), 2.0));
        // Second segment a point beyond the first's end: 3-4-5.
        let r = p(7.0, 4.0, 0.0);
        assert!(close(segment_segment_distance(&a, &b, &r, &r), 5.0));
        // Both points.
        assert!(close(
            segment_segment_distance(&a, &a, &r, &r),
            65.0_f64.sqrt()
        ));
        // Symmetric in the order of the segments.
        let d1 = segment_segment_distance(&a, &b, &q, &r);
        let d2 = segment_segment_distance(&q, &r, &a, &b);
        assert!(close(d1, d2));
    }

    #[test]
    fn closest_approach_head_on_and_crossing() {
        // Head on along x at the same speed: they meet in the middle at fraction 0.5.
        let ap = closest_approach(
            &p(0.0, 0.0, 0.0),
            &p(4.0, 0.0, 0.0),
            &p(4.0, 0.0, 0.0),
            &p(0.0, 0.0, 0.0),
        );
        assert!(close(ap.distance, 0.0) && close(ap.fraction, 0.5));
        // Crossing paths at right angles but staggered: A along x from -2 to 2, B along y from
        // -4 to 0 -> relative (-2, 4) to (2, 0); nearest to the origin at s = 0.75, point (1, 1),
        // distance sqrt 2. The paths cross, yet the drones never meet.
        let ap = closest_approach(
            &p(-2.0, 0.0, 0.0),
            &p(2.0, 0.0, 0.0),
            &p(0.0, -4.0, 0.0),
            &p(0.0, 0.0, 0.0),
        );
        assert!(close(ap.fraction, 0.75));
        assert!(close(ap.distance, 2.0_f64.sqrt()));
    }

    #[test]
    fn closest_approach_parallel_hovering_and_diverging() {
        // Same velocity: the distance is constant; earliest time reported.
        let ap = closest_approach(
            &p(0.0, 0.0, 0.0),
            &p(2.0, 2.0, 0.0),
            &p(0.0, 3.0, 0.0),
            &p(2.0, 5.0, 0.0),
        );
        assert!(close(ap.distance, 3.0) && close(ap.fraction, 0.0));
        // A moving drone passing a hovering one: the paper's swarm 1 case 2 geometry, drone 3
        // from (2,2) to (-2,2) passing the point (0,0.77) at 1.23 m.
        let h = p(0.0, 0.77, 10.0);
        let ap = closest_approach(&p(2.0, 2.0, 10.0), &p(-2.0, 2.0, 10.0), &h, &h);
        assert!(close(ap.distance, 1.23) && close(ap.fraction, 0.5));
        // Diverging: the start is the closest moment.
        let ap = closest_approach(
            &p(0.0, 0.0, 0.0),
            &p(-1.0, 0.0, 0.0),
            &p(1.0, 0.0, 0.0),
            &p(2.0, 0.0, 0.0),
        );
        assert!(close(ap.distance, 1.0) && close(ap.fraction, 0.0));
        // Converging but stopping short: end is the closest moment, 4 - 1 - 1 = 2.
        let ap = closest_approach(
            &p(0.0, 0.0, 0.0),
            &p(1.0, 0.0, 0.0),
            &p(4.0, 0.0, 0.0),
            &p(3.0, 0.0, 0.0),
        );
        assert!(close(ap.distance, 2.0) && close(ap.fraction, 1.0));
        // Both hovering: a point-point distance.
        let a = p(1.0, 2.0, 3.0);
        let b = p(4.0, 6.0, 3.0);
        assert!(close(closest_approach(&a, &a, &b, &b).distance, 5.0));
    }

    /// Seeded random points in a cube of side `box_side` centred on the origin, for the grid
    /// test (the same points, and the same failure if any, on every run).
    fn scatter(n: usize, box_side: f64, seed: u64) -> Vec<Point> {
        use rand::{RngExt, SeedableRng};
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let half = box_side / 2.0;
        let mut next = move || rng.random_range(-half..half);
        (0..n).map(|_| p(next(), next(), next())).collect()
    }

    fn brute_force_close_pair(points: &[Point], threshold: f64) -> Option<ClosePair> {
        for second in 0..points.len() {
            for first in 0..second {
                let distance = (points[first] - points[second]).norm();
                if distance <= threshold {
                    return Some(ClosePair {
                        first,
                        second,
                        distance,
                    });
                }
            }
        }
        None
    }

    #[test]
    fn close_pair_grid_matches_brute_force() {
        for seed in 0..200_u64 {
            let n = 2 + (seed as usize % 40);
            let points = scatter(n, 20.0, seed);
            for threshold in [0.5, 1.0, 3.0, 7.0] {
                assert_eq!(
                    find_close_pair(&points, threshold),
                    brute_force_close_pair(&points, threshold),
                    "seed {seed}, threshold {threshold}"
                );
            }
        }
    }

    #[test]
    fn min_pair_distance_matches_brute_force() {
        assert_eq!(min_pair_distance(&[p(1.0, 2.0, 3.0)]), None);
        for seed in 0..100_u64 {
            let points = scatter(2 + seed as usize % 50, 30.0, seed + 1000);
            let mut expected = f64::INFINITY;
            for i in 0..points.len() {
                for j in 0..i {
                    expected = expected.min((points[i] - points[j]).norm());
                }
            }
            assert_eq!(min_pair_distance(&points), Some(expected), "seed {seed}");
        }
    }

    #[test]
    fn close_pair_on_cell_boundaries_and_negative_coordinates() {
        // Exactly the threshold apart, across a cell boundary at x = 0: found (at most threshold).
        let points = vec![p(-0.5, 0.0, 0.0), p(0.5, 0.0, 0.0)];
        assert_eq!(find_close_pair(&points, 1.0).map(|c| c.second), Some(1));
        // Just over: none.
        let points = vec![p(-0.5, 0.0, 0.0), p(0.5000001, 0.0, 0.0)];
        assert_eq!(find_close_pair(&points, 1.0), None);
        // Coincident points far out, where cell indices saturate.
        let points = vec![p(1e300, 0.0, 0.0), p(1e300, 0.0, 0.0)];
        assert_eq!(find_close_pair(&points, 1.0).map(|c| c.first), Some(0));
    }
}
