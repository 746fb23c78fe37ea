//! The separation certificate: does a plan, flown as synchronized straight lines, keep every
//! pair of drones more than 2 r_d apart?
//!
//! Synchronized straight-line motion means every survivor moves from its position to its slot
//! along the straight segment, all on one common timing profile s(t) from 0 to 1 (regroup's
//! `synchronized` reference; drones that keep their slot hover). Two drones' relative position is
//! then linear in s, so their closest approach is closed form
//! ([`regroup_core::geometry::closest_approach`]). The check finds the exact minimum over all
//! pairs without looking at all n^2 / 2 of them: a pair that comes within R of each other has
//! bounding boxes within R, so the boxes, grown by R / 2, are hashed into a grid and only pairs
//! sharing a cell are measured. R starts at 2 r_d and grows until some pair is found within it;
//! the closest pair found is then the closest of all.
//!
//! A plan is certified when its closest pair stays more than 2 r_d + [`FLIGHT_MARGIN`] apart.
//! The margin is for the flown paths: the LQR-I lags its reference by up to 2.4 m at the default
//! 1 m/s peak speed, but the drones lag alike, so the separation they lose against the straight
//! lines is far smaller; the largest loss measured over the paper's cases and 100,000 random
//! trials, and how the margin was chosen from it, are in docs/SAFETY.md.
//!
//! This is independent of every planner, CAPT's bound included, so it catches any planner's
//! unsafe plan. It says nothing about the paper's `step` reference, under which drones do not
//! move in step: fly those through the simulation and read D_C instead.

use std::collections::HashMap;

use regroup_core::Point;
use regroup_core::geometry::closest_approach;

/// The closest pair of a plan under synchronized straight-line motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorstPair {
    /// The first drone (0-based), the smaller number.
    pub first: usize,
    /// The second drone (0-based).
    pub second: usize,
    /// Their closest approach, metres.
    pub distance: f64,
    /// When, as the fraction s in [0, 1] of the move.
    pub fraction: f64,
}

/// Metres kept beyond 2 r_d by every certified plan, for the separation the flown paths lose
/// against the straight lines under the LQR-I and the synchronized reference (docs/SAFETY.md:
/// the largest loss measured is 0.082 m at the default 1 m/s peak speed; the margin is three
/// times that, rounded up).
pub const FLIGHT_MARGIN: f64 = 0.25;

/// The verdict of [`certify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationCertificate {
    /// 2 r_d, metres: the separation every pair must exceed.
    pub required: f64,
    /// Metres kept beyond `required` for the flown paths ([`FLIGHT_MARGIN`] for plans).
    pub margin: f64,
    /// The closest pair, `None` with fewer than two survivors.
    pub worst: Option<WorstPair>,
    /// Whether every pair stays more than `required + margin` apart throughout.
    pub certified: bool,
}

/// Certifies drones `drones[k]` moving from `from[k]` to `to[k]` (synchronized straight lines)
/// against the separation `required` (2 r_d, metres) plus `margin` (metres).
///
/// # Panics
/// If the three slices differ in length.
pub fn certify(
    drones: &[usize],
    from: &[Point],
    to: &[Point],
    required: f64,
    margin: f64,
) -> SeparationCertificate {
    assert!(drones.len() == from.len() && from.len() == to.len());
    let threshold = required + margin;
    let worst = closest_pair(drones, from, to, threshold.max(1e-9));
    SeparationCertificate {
        required,
        margin,
        worst,
        certified: worst.is_none_or(|w| w.distance > threshold),
    }
}

/// The exact closest pair, searched within `radius` first and then within growing radii.
fn closest_pair(drones: &[usize], from: &[Point], to: &[Point], radius: f64) -> Option<WorstPair> {
    let n = drones.len();
    if n < 2 {
        return None;
    }
    let boxes: Vec<(Point, Point)> = (0..n)
        .map(|k| (from[k].inf(&to[k]), from[k].sup(&to[k])))
        .collect();
    let (lo, hi) = boxes
        .iter()
        .fold((boxes[0].0, boxes[0].1), |(lo, hi), (a, b)| {
            (lo.inf(a), hi.sup(b))
        });
    let diameter = (hi - lo).norm();
    // Cells no smaller than the typical box, so that long moves do not fill thousands of cells.
    let mean_extent = boxes.iter().map(|(a, b)| (b - a).max()).sum::<f64>() / n as f64;
    let mut radius = radius;
    loop {
        let covers_everything = radius > diameter;
        let cell = if covers_everything {
            // One cell: every pair is measured.
            f64::INFINITY
        } else {
            radius.max(mean_extent)
        };
        if let Some(found) = search(drones, from, to, &boxes, lo, radius, cell) {
            if found.distance <= radius || covers_everything {
                return Some(found);
            }
        } else if covers_everything {
            return None;
        }
        radius *= 4.0;
    }
}

/// The closest pair among those whose grown boxes share a grid cell of side `cell`.
fn search(
    drones: &[usize],
    from: &[Point],
    to: &[Point],
    boxes: &[(Point, Point)],
    origin: Point,
    radius: f64,
    cell: f64,
) -> Option<WorstPair> {
    let half = radius / 2.0;
    let index = |v: f64, o: f64| -> i64 {
        if cell.is_finite() {
            ((v - o) / cell).floor() as i64
        } else {
            0
        }
    };
    let range = |(a, b): &(Point, Point)| -> ([i64; 3], [i64; 3]) {
        (
            [
                index(a.x - half, origin.x),
                index(a.y - half, origin.y),
                index(a.z - half, origin.z),
            ],
            [
                index(b.x + half, origin.x),
                index(b.y + half, origin.y),
                index(b.z + half, origin.z),
            ],
        )
    };
    let ranges: Vec<([i64; 3], [i64; 3])> = boxes.iter().map(range).collect();
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (k, (lo, hi)) in ranges.iter().enumerate() {
        for x in lo[0]..=hi[0] {
            for y in lo[1]..=hi[1] {
                for z in lo[2]..=hi[2] {
                    grid.entry([x, y, z]).or_default().push(k);
                }
            }
        }
    }
    let mut best: Option<WorstPair> = None;
    for (cell_index, members) in &grid {
        for (i, &a) in members.iter().enumerate() {
            for &b in &members[i + 1..] {
                // Measure each pair once: in the lowest cell both boxes reach.
                let (la, lb) = (ranges[a].0, ranges[b].0);
                let first_shared = [la[0].max(lb[0]), la[1].max(lb[1]), la[2].max(lb[2])];
                if &first_shared != cell_index {
                    continue;
                }
                let approach = closest_approach(&from[a], &to[a], &from[b], &to[b]);
                let (first, second) = (drones[a].min(drones[b]), drones[a].max(drones[b]));
                let candidate = WorstPair {
                    first,
                    second,
                    distance: approach.distance,
                    fraction: approach.fraction,
                };
                // Ties go to the lowest pair of drone numbers, whatever the hash order.
                let better = best.is_none_or(|w| {
                    (candidate.distance, candidate.first, candidate.second)
                        .partial_cmp(&(w.distance, w.first, w.second))
                        .is_some_and(|o| o.is_lt())
                });
                if better {
                    best = Some(candidate);
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute_force(drones: &[usize], from: &[Point], to: &[Point]) -> Option<(f64, usize, usize)> {
        let mut best: Option<(f64, usize, usize)> = None;
        for a in 0..drones.len() {
            for b in a + 1..drones.len() {
                let d = closest_approach(&from[a], &to[a], &from[b], &to[b]).distance;
                let key = (d, drones[a].min(drones[b]), drones[a].max(drones[b]));
                if best.is_none_or(|w| key.partial_cmp(&w).is_some_and(|o| o.is_lt())) {
                    best = Some(key);
                }
            }
        }
        best
    }

    #[test]
    fn equals_brute_force_on_random_motions() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..400 {
            let n = rng.random_range(2..80);
            let planar = case % 2 == 0;
            let side = rng.random_range(5.0..60.0);
            let reach = rng.random_range(0.0..30.0);
            let point = |rng: &mut rand::rngs::StdRng| {
                Point::new(
                    rng.random_range(0.0..side),
                    rng.random_range(0.0..side),
                    if planar {
                        10.0
                    } else {
                        rng.random_range(0.0..side)
                    },
                )
            };
            let from: Vec<Point> = (0..n).map(|_| point(&mut rng)).collect();
            let to: Vec<Point> = from
                .iter()
                .map(|p| {
                    if rng.random_range(0.0..1.0) < 0.3 {
                        *p // hovering
                    } else {
                        p + Point::new(
                            rng.random_range(-reach..=reach),
                            rng.random_range(-reach..=reach),
                            if planar {
                                0.0
                            } else {
                                rng.random_range(-reach..=reach)
                            },
                        )
                    }
                })
                .collect();
            let drones: Vec<usize> = (0..n).map(|k| 3 * k + 1).collect();
            let required = rng.random_range(0.2..3.0);
            let got = certify(&drones, &from, &to, required, 0.0);
            let (distance, first, second) = brute_force(&drones, &from, &to).unwrap();
            let worst = got.worst.unwrap();
            assert!(
                (worst.distance - distance).abs() <= 1e-12,
                "case {case}: {} vs {distance}",
                worst.distance
            );
            assert_eq!((worst.first, worst.second), (first, second), "case {case}");
            assert_eq!(got.certified, distance > required, "case {case}");
        }
    }

    #[test]
    fn head_on_swap_is_caught_and_a_hovering_neighbour_measured() {
        // Two drones swapping along x meet in the middle; a third hovers 0.6 m off the line.
        let from = [
            Point::new(0.0, 0.0, 5.0),
            Point::new(10.0, 0.0, 5.0),
            Point::new(5.0, 0.6, 5.0),
        ];
        let to = [from[1], from[0], from[2]];
        let got = certify(&[0, 1, 2], &from, &to, 1.0, 0.0);
        assert!(!got.certified);
        let worst = got.worst.unwrap();
        assert_eq!((worst.first, worst.second), (0, 1));
        assert!(worst.distance.abs() < 1e-12 && (worst.fraction - 0.5).abs() < 1e-12);

        // Parallel moves 2 m apart never come closer than 2 m.
        let from = [Point::new(0.0, 0.0, 5.0), Point::new(0.0, 2.0, 5.0)];
        let to = [Point::new(7.0, 0.0, 5.0), Point::new(7.0, 2.0, 5.0)];
        let got = certify(&[0, 1], &from, &to, 1.0, 0.0);
        assert!(got.certified);
        assert!((got.worst.unwrap().distance - 2.0).abs() < 1e-12);
        // ... but not with a margin of a metre.
        assert!(!certify(&[0, 1], &from, &to, 1.0, 1.0).certified);
    }

    #[test]
    fn one_drone_is_certified_with_no_pair() {
        let p = Point::new(1.0, 2.0, 3.0);
        let got = certify(&[4], &[p], &[p], 1.0, 0.25);
        assert!(got.certified && got.worst.is_none());
    }

    #[test]
    fn far_apart_drones_are_found_by_growing_the_radius() {
        let from = [Point::new(0.0, 0.0, 0.0), Point::new(1000.0, 0.0, 0.0)];
        let got = certify(&[0, 1], &from, &from, 1.0, 0.25);
        assert!(got.certified);
        assert!((got.worst.unwrap().distance - 1000.0).abs() < 1e-9);
    }
}
