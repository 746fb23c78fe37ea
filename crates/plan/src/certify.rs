//! The separation certificate: does a plan, flown as synchronized straight lines, keep every
//! pair of drones more than 2 r_d apart?
//!
//! Synchronized straight-line motion means every survivor moves from its position to its slot
//! along the straight segment, all on one common timing profile s(t) from 0 to 1 (regroup's
//! `synchronized` reference; drones that keep their slot hover). Two drones' relative position is
//! then linear in s, so their closest approach is closed form
//! ([`regroup_core::geometry::closest_approach`]). The check finds the exact minimum over all
//! pairs without looking at all n^2 / 2 of them: the move is cut into slices short enough that
//! a drone stays near its position at the slice's middle, and in each slice the middles are hashed
//! into a grid so that only neighbours are measured (see `search`). The search radius R starts at
//! 2 r_d + margin and grows until some pair is found within it; the closest pair found is then the
//! closest of all.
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

use regroup_core::spatial::CellGrid;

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
/// chosen as three times the largest loss in 1,000 random trials, 0.082 m; over 100,000 trials
/// the largest loss was 0.185 m and no certified plan came within 2 r_d in flight).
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
    let (lo, hi) = from
        .iter()
        .chain(to)
        .fold((from[0], from[0]), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    let diameter = (hi - lo).norm();
    let mut radius = radius;
    loop {
        let found = search(drones, from, to, radius);
        if let Some(found) = found
            && found.distance <= radius
        {
            return Some(found);
        }
        if radius > diameter {
            // Every pair is within `radius` of each other: the search saw them all.
            return found;
        }
        radius *= 4.0;
    }
}

/// The closest pair among those that may come within `radius` of each other (every such pair is
/// examined; others may be too).
///
/// The move is cut into K slices of the common progress s, K = longest move / radius. In a slice
/// drone k stays within L_k / 2K of where it is at the slice's middle, so two drones that come
/// within `radius` in it have middles at most `radius + (L_a + L_b) / 2K <= 2 radius` apart: each
/// slice hashes the middles into a grid of cells `2 radius` wide and measures only neighbours.
/// Short moves (a planner's) need one slice or a few; long criss-crossing moves need many, which
/// keeps each slice's cells small instead of making every pair a candidate.
fn search(drones: &[usize], from: &[Point], to: &[Point], radius: f64) -> Option<WorstPair> {
    use rayon::prelude::*;
    let n = drones.len();
    let lengths: Vec<f64> = (0..n).map(|k| (to[k] - from[k]).norm()).collect();
    let longest = lengths.iter().copied().fold(0.0, f64::max);
    // Capped so that absurd inputs cannot ask for billions of slices; past the cap the slices
    // are wider and the cells hold more drones, which costs time, never correctness.
    let slices = ((longest / radius).ceil() as usize).clamp(1, 100_000);
    let slack: Vec<f64> = lengths.iter().map(|l| l / (2.0 * slices as f64)).collect();
    let cell = 2.0 * radius + 2.0 * slack.iter().copied().fold(0.0, f64::max) - radius;
    let better = |a: &WorstPair, b: &WorstPair| {
        (a.distance, a.first, a.second)
            .partial_cmp(&(b.distance, b.first, b.second))
            .is_some_and(|o| o.is_lt())
    };
    let measure = |a: usize, b: usize| {
        let approach = closest_approach(&from[a], &to[a], &from[b], &to[b]);
        WorstPair {
            first: drones[a].min(drones[b]),
            second: drones[a].max(drones[b]),
            distance: approach.distance,
            fraction: approach.fraction,
        }
    };
    // Many slices of few drones cost more than measuring every pair: a slice costs some 30
    // pair measurements' worth per drone (27 cells looked up and walked).
    if (n as f64) * (slices as f64) * 30.0 >= (n as f64) * (n as f64) / 2.0 {
        return (0..n)
            .into_par_iter()
            .filter_map(|a| {
                (a + 1..n)
                    .map(|b| measure(a, b))
                    .reduce(|x, y| if better(&y, &x) { y } else { x })
            })
            .reduce_with(|x, y| if better(&y, &x) { y } else { x });
    }
    (0..slices)
        .into_par_iter()
        .filter_map(|slice| {
            let s = (slice as f64 + 0.5) / slices as f64;
            let middles: Vec<Point> = (0..n).map(|k| from[k] + (to[k] - from[k]) * s).collect();
            let grid = CellGrid::new(&middles, cell);
            let mut best: Option<WorstPair> = None;
            for b in 0..n {
                grid.for_each_earlier_neighbour(b, |a| {
                    let reach = radius + slack[a] + slack[b];
                    if (middles[a] - middles[b]).norm() > reach {
                        return;
                    }
                    let candidate = measure(a, b);
                    if best.is_none_or(|w| better(&candidate, &w)) {
                        best = Some(candidate);
                    }
                });
            }
            best
        })
        // Ties go to the lowest pair of drone numbers, whatever the order slices finish in.
        .reduce_with(|a, b| if better(&b, &a) { b } else { a })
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
    fn the_sliced_grid_equals_brute_force_on_large_swarms() {
        // Enough drones, and moves long enough for several slices, that `search` takes the
        // sliced grid rather than measuring every pair.
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        for case in 0..6 {
            let n = 1500;
            let side = [60.0, 200.0, 400.0][case % 3];
            let reach = [3.0, 12.0][case % 2];
            let planar = case < 3;
            let from: Vec<Point> = (0..n)
                .map(|_| {
                    Point::new(
                        rng.random_range(0.0..side),
                        rng.random_range(0.0..side),
                        if planar {
                            5.0
                        } else {
                            rng.random_range(0.0..side / 4.0)
                        },
                    )
                })
                .collect();
            let to: Vec<Point> = from
                .iter()
                .map(|p| {
                    p + Point::new(
                        rng.random_range(-reach..=reach),
                        rng.random_range(-reach..=reach),
                        if planar {
                            0.0
                        } else {
                            rng.random_range(-reach..=reach)
                        },
                    )
                })
                .collect();
            let drones: Vec<usize> = (0..n).collect();
            let slices = (reach * 1.5 / 1.0_f64).ceil();
            assert!(
                slices * 30.0 < n as f64 / 2.0,
                "case {case} would not take the grid"
            );
            let got = certify(&drones, &from, &to, 1.0, 0.0).worst.unwrap();
            let (distance, first, second) = brute_force(&drones, &from, &to).unwrap();
            assert!((got.distance - distance).abs() <= 1e-12, "case {case}");
            assert_eq!((got.first, got.second), (first, second), "case {case}");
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
