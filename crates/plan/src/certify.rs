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
//! an upper bound on the least slack plus the largest margin (at least 2 r_d + the largest
//! margin), and grows only if the pair of least slack is not found within it.
//!
//! A plan is certified when every pair stays more than 2 r_d + its flight margin apart
//! ([`FLIGHT_MARGIN`]). The margin is for the flown paths: the LQR-I lags its reference by up to
//! 2.4 m at the default 1 m/s peak speed, but the drones lag alike, so the separation they lose
//! against the straight lines is far smaller, and it grows with how fast the two move relative to
//! each other (two drones moving in step lag identically). So a pair's margin grows with its
//! relative peak speed, up to a cap; the measurements behind it are in docs/SAFETY.md. With a
//! pair-dependent margin the pair that decides the verdict is the one of least slack (closest
//! approach minus 2 r_d minus its margin), not always the closest pair.
//!
//! This is independent of every planner, CAPT's bound included, so it catches any planner's
//! unsafe plan. It says nothing about the paper's `step` reference, under which drones do not
//! move in step: fly those through the simulation and read D_C instead.

use regroup_core::spatial::CellGrid;

use regroup_core::Point;
use regroup_core::geometry::{Approach, closest_approach};

/// The pair of a plan with the least slack under synchronized straight-line motion.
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
    /// The flight margin this pair must keep beyond 2 r_d, metres ([`FlightMargin::of_pair`]).
    pub margin: f64,
}

impl WorstPair {
    /// How far the pair stays beyond its margin: `distance - margin` (metres); the certificate
    /// compares it with 2 r_d.
    pub fn clearance(&self) -> f64 {
        self.distance - self.margin
    }
}

/// The flight margin: metres a pair of a certified plan keeps beyond 2 r_d, for the separation
/// the flown paths lose against the straight lines under the LQR-I and the synchronized
/// reference. A pair's margin is `min(cap, base + per_speed x v)`, where v is the pair's relative
/// peak reference speed, `peak_speed x |relative displacement| / longest move` (every drone on
/// one minimum-jerk profile whose duration the longest move sets).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlightMargin {
    /// The margin of a pair that moves in step (relative speed 0), metres.
    pub base: f64,
    /// Margin added per m/s of relative peak speed, metres per (m/s), i.e. seconds.
    pub per_speed: f64,
    /// The largest margin any pair is given, metres.
    pub cap: f64,
    /// The synchronized reference's peak speed the margin was measured at, m/s.
    pub peak_speed: f64,
}

impl FlightMargin {
    /// The same margin for every pair, metres.
    pub const fn constant(margin: f64) -> Self {
        FlightMargin {
            base: margin,
            per_speed: 0.0,
            cap: margin,
            peak_speed: 1.0,
        }
    }

    /// The margin of a pair whose relative displacement `|(to_a - from_a) - (to_b - from_b)|` is
    /// `relative` metres, when the longest move flown on the same profile is `longest` metres.
    pub fn of_pair(&self, relative: f64, longest: f64) -> f64 {
        let speed = if longest > 0.0 {
            self.peak_speed * relative / longest
        } else {
            0.0
        };
        (self.base + self.per_speed * speed).min(self.cap)
    }

    /// The largest margin of any pair (relative displacements are at most twice the longest
    /// move), metres.
    pub fn largest(&self) -> f64 {
        (self.base + self.per_speed * 2.0 * self.peak_speed).min(self.cap)
    }
}

impl std::fmt::Display for FlightMargin {
    /// "0.05 m + 0.3 m per m/s of the pair's relative peak speed (reference at 1 m/s), at most
    /// 0.25 m", or "0.25 m" for a constant margin.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.per_speed == 0.0 || self.cap <= self.base {
            write!(f, "{} m", self.base.min(self.cap))
        } else {
            write!(
                f,
                "{} m + {} m per m/s of the pair's relative peak speed (reference at {} m/s), at \
                 most {} m",
                self.base, self.per_speed, self.peak_speed, self.cap
            )
        }
    }
}

/// The margin of every certified plan (docs/SAFETY.md): `min(0.25 m, 0.05 m + 0.3 s x v)`, v
/// the pair's relative peak speed. The loss a pair suffers in flight, measured per pair over the
/// first 1,000 random trials of the flight-margin study (`cargo run --release -p regroup-metrics
/// --example margin_fit -- 1000`), grows with v to some 0.11 m at 0.7 m/s and no further beyond;
/// this margin is at least twice the worst loss of every 0.1 m/s bin (taken at the bin's lower
/// edge), at least 0.05 m (seven times the worst below 0.1 m/s, and room for the 1 cm to which a
/// staged flight's drones settle between stages), and never more than the constant 0.25 m with
/// which 100,000 trials flew and no certified plan came within 2 r_d.
pub const FLIGHT_MARGIN: FlightMargin = FlightMargin {
    base: 0.05,
    per_speed: 0.3,
    cap: 0.25,
    peak_speed: 1.0,
};

/// The verdict of [`certify`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeparationCertificate {
    /// 2 r_d, metres: the separation every pair must exceed.
    pub required: f64,
    /// The rule for the metres each pair keeps beyond `required` ([`FLIGHT_MARGIN`] for plans).
    pub margin: FlightMargin,
    /// The pair of least clearance, `None` with fewer than two survivors.
    pub worst: Option<WorstPair>,
    /// Whether every pair stays more than `required` + its margin apart throughout.
    pub certified: bool,
}

impl SeparationCertificate {
    /// The margin of the worst pair (the base margin without one), metres: the plan is certified
    /// when the worst pair's distance exceeds `required` plus this.
    pub fn worst_margin(&self) -> f64 {
        self.worst
            .map_or(self.margin.base.min(self.margin.cap), |w| w.margin)
    }
}

/// Certifies drones `drones[k]` moving from `from[k]` to `to[k]` (synchronized straight lines)
/// against the separation `required` (2 r_d, metres) plus each pair's `margin` (metres).
///
/// # Panics
/// If the three slices differ in length.
pub fn certify(
    drones: &[usize],
    from: &[Point],
    to: &[Point],
    required: f64,
    margin: FlightMargin,
) -> SeparationCertificate {
    assert!(drones.len() == from.len() && from.len() == to.len());
    let worst = least_clearance(drones, from, to, required, &margin);
    SeparationCertificate {
        required,
        margin,
        worst,
        certified: worst.is_none_or(|w| w.clearance() > required),
    }
}

/// The exact pair of least clearance, searched within an upper bound on it + the largest margin
/// (at least `required` + the largest margin) and, should rounding leave it short, within
/// growing radii: a pair found within radius R with clearance c is the least when
/// c <= R - largest margin, since every pair farther than R has clearance above that.
fn least_clearance(
    drones: &[usize],
    from: &[Point],
    to: &[Point],
    required: f64,
    margin: &FlightMargin,
) -> Option<WorstPair> {
    let n = drones.len();
    if n < 2 {
        return None;
    }
    let (lo, hi) = from
        .iter()
        .chain(to)
        .fold((from[0], from[0]), |(lo, hi), p| (lo.inf(p), hi.sup(p)));
    let diameter = (hi - lo).norm();
    let largest = margin.largest();
    // Within `required + largest` lie all the pairs that decide the verdict; the exact worst pair
    // lies within its clearance + largest, and any pair's clearance bounds that from above. So
    // the first search goes out to `clearance_bound + largest` at once: on a certified plan of
    // drones 4 m apart that is one search instead of two or three, each of which walks every
    // slice (the ring of 100,000 closing ranks spent 9 s in them).
    let longest = from
        .iter()
        .zip(to)
        .map(|(a, b)| (b - a).norm())
        .fold(0.0, f64::max);
    let bound = clearance_bound(from, to, margin, longest);
    // A hair wider than the bound: the pair that gives it lies on the radius otherwise, where
    // rounding could leave it (or a tie of lower drone numbers) out of the search.
    let mut radius = (required + largest)
        .max((bound + largest) * (1.0 + 1e-9))
        .max(1e-9);
    loop {
        let found = search(drones, from, to, radius, margin);
        if let Some(found) = found
            && found.clearance() <= radius - largest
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

/// An upper bound on the least clearance of any pair, metres: the least clearance of the
/// 6 (n - 1) pairs likely to be close, those next to each other in three sorted orders of the
/// starts and of the ends (x then y then z, y then z then x, z then x then y). O(n log n); tight
/// on grids, rings and shells, whose closest pairs share a row somewhere.
fn clearance_bound(from: &[Point], to: &[Point], margin: &FlightMargin, longest: f64) -> f64 {
    use rayon::prelude::*;
    let n = from.len();
    let orders: [[usize; 3]; 3] = [[0, 1, 2], [1, 2, 0], [2, 0, 1]];
    [from, to]
        .into_par_iter()
        .flat_map(|points| orders.into_par_iter().map(move |axes| (points, axes)))
        .map(|(points, axes)| {
            let mut order: Vec<usize> = (0..n).collect();
            order.sort_unstable_by(|&a, &b| {
                let key = |k: usize| axes.map(|d| points[k][d]);
                let (ka, kb) = (key(a), key(b));
                (0..3)
                    .map(|d| ka[d].total_cmp(&kb[d]))
                    .find(|o| o.is_ne())
                    .unwrap_or(std::cmp::Ordering::Equal)
                    .then(a.cmp(&b))
            });
            order
                .windows(2)
                .map(|w| {
                    let (a, b) = (w[0], w[1]);
                    let approach = closest_approach(&from[a], &to[a], &from[b], &to[b]);
                    let relative = ((to[a] - from[a]) - (to[b] - from[b])).norm();
                    approach.distance - margin.of_pair(relative, longest)
                })
                .fold(f64::INFINITY, f64::min)
        })
        .reduce(|| f64::INFINITY, f64::min)
}

/// The pair of least clearance among those that may come within `radius` of each other (every
/// such pair is examined; others may be too).
///
/// The move is cut into K slices of the common progress s, K = longest move / radius. In a slice
/// drone k stays within L_k / 2K of where it is at the slice's middle, so two drones that come
/// within `radius` in it have middles at most `radius + (L_a + L_b) / 2K <= 2 radius` apart: each
/// slice hashes the middles into a grid of cells `2 radius` wide and measures only neighbours,
/// each pair in the one slice that holds its closest approach.
/// Short moves (a planner's) need one slice or a few; long criss-crossing moves need many, which
/// keeps each slice's cells small instead of making every pair a candidate.
fn search(
    drones: &[usize],
    from: &[Point],
    to: &[Point],
    radius: f64,
    margin: &FlightMargin,
) -> Option<WorstPair> {
    use rayon::prelude::*;
    let n = drones.len();
    let lengths: Vec<f64> = (0..n).map(|k| (to[k] - from[k]).norm()).collect();
    let longest = lengths.iter().copied().fold(0.0, f64::max);
    // Drones that keep their slot are where they are in every slice: when they are most of the
    // swarm (after failures most survivors stay put, under min-total all of them on their slots)
    // they are hashed once, and only the moving ones per slice.
    let (moving, hovering): (Vec<usize>, Vec<usize>) =
        if 2 * lengths.iter().filter(|&&l| l == 0.0).count() >= n {
            (0..n).partition(|&k| lengths[k] > 0.0)
        } else {
            ((0..n).collect(), Vec::new())
        };
    // A slice no shorter than the moving drones' typical spacing: shorter ones only look up more
    // cells that hold nobody (a few thousand long moves across a kilometre-wide formation are
    // tens of metres apart, and slicing them to `radius` cost 1,000 grids of mostly empty cells).
    let spacing = typical_spacing(
        moving.iter().flat_map(|&k| [from[k], to[k]]),
        moving.len(),
        radius,
    );
    // Capped so that absurd inputs cannot ask for billions of slices; past the cap the slices
    // are wider and the cells hold more drones, which costs time, never correctness.
    let slices = ((longest / radius.max(spacing)).ceil() as usize).clamp(1, 100_000);
    let slack: Vec<f64> = lengths.iter().map(|l| l / (2.0 * slices as f64)).collect();
    let cell = 2.0 * radius + 2.0 * slack.iter().copied().fold(0.0, f64::max) - radius;
    let better = |a: &WorstPair, b: &WorstPair| {
        (a.clearance(), a.first, a.second)
            .partial_cmp(&(b.clearance(), b.first, b.second))
            .is_some_and(|o| o.is_lt())
    };
    let measure_at = |a: usize, b: usize, approach: Approach| {
        let relative = ((to[a] - from[a]) - (to[b] - from[b])).norm();
        WorstPair {
            first: drones[a].min(drones[b]),
            second: drones[a].max(drones[b]),
            distance: approach.distance,
            fraction: approach.fraction,
            margin: margin.of_pair(relative, longest),
        }
    };
    let measure =
        |a: usize, b: usize| measure_at(a, b, closest_approach(&from[a], &to[a], &from[b], &to[b]));
    // A pair is measured only in the slice that holds its closest approach (its global minimum
    // over the move), where it is found whenever it comes within `radius` at all (the argument
    // above, at that instant): drones moving side by side stay neighbours in every slice, and a
    // ring of 100,000 closing ranks measured each such pair in all of its 500-1,500 slices.
    // Within a billionth of a slice of either edge it counts for both (rounding).
    let half_slice = 0.5 / slices as f64;
    let measure_in = |a: usize, b: usize, middle: f64| {
        let approach = closest_approach(&from[a], &to[a], &from[b], &to[b]);
        ((approach.fraction - middle).abs() <= half_slice * (1.0 + 1e-9))
            .then(|| measure_at(a, b, approach))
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
    let displacements: Vec<nalgebra::Vector3<f64>> =
        moving.iter().map(|&k| to[k] - from[k]).collect();
    let hover_points: Vec<Point> = hovering.iter().map(|&k| from[k]).collect();
    // Wide enough that one cell's neighbours hold every hovering drone within `radius` of
    // another, and within `radius + slack` of a moving drone's middle.
    let hover_cell = radius + slack.iter().copied().fold(0.0, f64::max);
    let hover_grid = CellGrid::new(&hover_points, hover_cell);
    let keep_better = |best: &mut Option<WorstPair>, candidate: WorstPair| {
        if best.is_none_or(|w| better(&candidate, &w)) {
            *best = Some(candidate);
        }
    };
    let among_hovering = (0..hovering.len())
        .into_par_iter()
        .filter_map(|j| {
            let mut best: Option<WorstPair> = None;
            hover_grid.for_each_earlier_neighbour(j, |i| {
                if (hover_points[i] - hover_points[j]).norm() <= radius {
                    keep_better(&mut best, measure(hovering[i], hovering[j]));
                }
            });
            best
        })
        .reduce_with(|a, b| if better(&b, &a) { b } else { a });
    let in_slices = (0..slices)
        .into_par_iter()
        .filter_map(|slice| {
            let s = (slice as f64 + 0.5) / slices as f64;
            let middles: Vec<Point> = moving
                .iter()
                .map(|&k| from[k] + (to[k] - from[k]) * s)
                .collect();
            let grid = CellGrid::new(&middles, cell);
            let mut best: Option<WorstPair> = None;
            for (j, &b) in moving.iter().enumerate() {
                grid.for_each_earlier_neighbour(j, |i| {
                    let a = moving[i];
                    // In the slice the pair's relative position moves by at most half a
                    // slice times its relative displacement, which for neighbours moving
                    // alike (a ring closing ranks) is far below `slack[a] + slack[b]`: only
                    // pairs that may truly come within `radius` get their approach computed.
                    // The looser bound first, which needs no square root.
                    let apart = (middles[i] - middles[j]).norm_squared();
                    let loose = radius + slack[a] + slack[b];
                    if apart > loose * loose {
                        return;
                    }
                    let reach = radius + half_slice * (displacements[i] - displacements[j]).norm();
                    if apart <= reach * reach
                        && let Some(pair) = measure_in(a, b, s)
                    {
                        keep_better(&mut best, pair);
                    }
                });
                let reach = radius + slack[b];
                hover_grid.for_each_near(&middles[j], reach, |i| {
                    if (hover_points[i] - middles[j]).norm() <= reach
                        && let Some(pair) = measure_in(hovering[i], b, s)
                    {
                        keep_better(&mut best, pair);
                    }
                });
            }
            best
        })
        .reduce_with(|a, b| if better(&b, &a) { b } else { a });
    // Ties go to the lowest pair of drone numbers, whatever the order slices finish in.
    [among_hovering, in_slices]
        .into_iter()
        .flatten()
        .reduce(|a, b| if better(&b, &a) { b } else { a })
}

/// The typical distance between `count` points spread over the bounding box of `points` (its
/// volume, area or length per point, over the axes it spans more than `resolution` along),
/// metres; 0 for fewer than two points.
fn typical_spacing(points: impl Iterator<Item = Point>, count: usize, resolution: f64) -> f64 {
    let Some((lo, hi)) = points.fold(None, |bounds: Option<(Point, Point)>, p| {
        Some(bounds.map_or((p, p), |(lo, hi)| (lo.inf(&p), hi.sup(&p))))
    }) else {
        return 0.0;
    };
    if count < 2 {
        return 0.0;
    }
    let extent = hi - lo;
    let spans: Vec<f64> = [extent.x, extent.y, extent.z]
        .into_iter()
        .filter(|&e| e > resolution)
        .collect();
    if spans.is_empty() {
        return 0.0;
    }
    let size: f64 = spans.iter().product();
    (size / count as f64).powf(1.0 / spans.len() as f64)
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
                    // Some cases mostly hover, so that the hovering drones are hashed apart.
                    let hovering = if case % 3 == 0 { 0.8 } else { 0.3 };
                    if rng.random_range(0.0..1.0) < hovering {
                        *p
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
            let got = certify(&drones, &from, &to, required, FlightMargin::constant(0.0));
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

    /// The least clearance (distance - the pair's margin) over every pair, by brute force.
    fn brute_force_clearance(
        drones: &[usize],
        from: &[Point],
        to: &[Point],
        margin: &FlightMargin,
    ) -> Option<(f64, usize, usize)> {
        let longest = (0..from.len())
            .map(|k| (to[k] - from[k]).norm())
            .fold(0.0, f64::max);
        let mut best: Option<(f64, usize, usize)> = None;
        for a in 0..drones.len() {
            for b in a + 1..drones.len() {
                let d = closest_approach(&from[a], &to[a], &from[b], &to[b]).distance;
                // The margin from its definition: min(cap, base + per_speed x relative peak speed).
                let relative = ((to[a] - from[a]) - (to[b] - from[b])).norm();
                let speed = margin.peak_speed * relative / longest.max(f64::MIN_POSITIVE);
                let m = (margin.base + margin.per_speed * speed).min(margin.cap);
                let key = (d - m, drones[a].min(drones[b]), drones[a].max(drones[b]));
                if best.is_none_or(|w| key.partial_cmp(&w).is_some_and(|o| o.is_lt())) {
                    best = Some(key);
                }
            }
        }
        best
    }

    #[test]
    fn the_speed_dependent_margin_finds_the_least_clearance_of_brute_force() {
        // Margins that vary a lot between pairs (up to 2 m), so that the pair of least clearance
        // is often not the closest pair.
        let margin = FlightMargin {
            base: 0.05,
            per_speed: 1.0,
            cap: 2.0,
            peak_speed: 1.0,
        };
        let mut rng = rand::rngs::StdRng::seed_from_u64(13);
        let mut not_closest = 0;
        for case in 0..300 {
            let n = rng.random_range(2..60);
            let side = rng.random_range(5.0..40.0);
            let reach = rng.random_range(0.5..20.0);
            let planar = case % 2 == 0;
            let point = |rng: &mut rand::rngs::StdRng, scale: f64| {
                Point::new(
                    rng.random_range(-scale..=scale),
                    rng.random_range(-scale..=scale),
                    if planar {
                        0.0
                    } else {
                        rng.random_range(-scale..=scale)
                    },
                )
            };
            let from: Vec<Point> = (0..n)
                .map(|_| point(&mut rng, side) + Point::new(side, side, 10.0))
                .collect();
            let to: Vec<Point> = from
                .iter()
                .map(|p| {
                    if rng.random_range(0.0..1.0) < 0.3 {
                        *p
                    } else {
                        p + point(&mut rng, reach)
                    }
                })
                .collect();
            let drones: Vec<usize> = (0..n).map(|k| 2 * k).collect();
            let required = rng.random_range(0.2..2.0);
            let got = certify(&drones, &from, &to, required, margin);
            let (clearance, first, second) =
                brute_force_clearance(&drones, &from, &to, &margin).unwrap();
            let worst = got.worst.unwrap();
            assert!(
                (worst.clearance() - clearance).abs() <= 1e-12,
                "case {case}: {} vs {clearance}",
                worst.clearance()
            );
            assert_eq!((worst.first, worst.second), (first, second), "case {case}");
            assert_eq!(got.certified, clearance > required, "case {case}");
            let (closest, ..) = brute_force(&drones, &from, &to).unwrap();
            if closest < worst.distance {
                not_closest += 1;
            }
        }
        assert!(
            not_closest > 20,
            "only {not_closest} cases had a worst pair other than the closest"
        );
    }

    #[test]
    fn pairs_moving_in_step_keep_the_base_margin_and_fast_ones_the_cap() {
        let m = FLIGHT_MARGIN;
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!(close(m.of_pair(0.0, 10.0), 0.05));
        assert!(close(m.of_pair(20.0, 10.0), 0.25));
        // A drone moving 2 m of the longest 10 m past a hovering one: 0.2 m/s relative.
        assert!(close(m.of_pair(2.0, 10.0), 0.05 + 0.3 * 0.2));
        // Nobody moves: the base margin.
        assert!(close(m.of_pair(0.0, 0.0), 0.05));
        assert!(close(m.largest(), 0.25));
        assert!(close(FlightMargin::constant(0.3).of_pair(7.0, 7.0), 0.3));
    }

    #[test]
    fn the_sliced_grid_equals_brute_force_on_large_swarms() {
        // Enough drones, and moves long enough for several slices, that `search` takes the
        // sliced grid rather than measuring every pair.
        // Cases 6 to 9 are min-total's plans after failures: most drones hover on their slots
        // (hashed once, apart from the moving ones) and the rest move far.
        let mut rng = rand::rngs::StdRng::seed_from_u64(12);
        for case in 0..10 {
            let n = 1500;
            let side = [60.0, 200.0, 400.0][case % 3];
            let hovering = case >= 6;
            let reach = if hovering {
                60.0
            } else {
                [3.0, 12.0][case % 2]
            };
            let planar = case < 3 || case == 6 || case == 7;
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
                .enumerate()
                .map(|(k, p)| {
                    if hovering && k % 10 != 0 {
                        return *p;
                    }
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
            // The slices `search` takes at its first radius (at most 2 r_d + 1.5 m of margin).
            let moving: Vec<Point> = (0..n)
                .filter(|&k| from[k] != to[k])
                .flat_map(|k| [from[k], to[k]])
                .collect();
            let spacing = typical_spacing(moving.iter().copied(), moving.len() / 2, 1.0);
            let slices = (reach * 1.75 / spacing.max(1.0)).ceil();
            assert!(
                slices * 30.0 < n as f64 / 2.0,
                "case {case} would not take the grid"
            );
            let got = certify(&drones, &from, &to, 1.0, FlightMargin::constant(0.0))
                .worst
                .unwrap();
            let (distance, first, second) = brute_force(&drones, &from, &to).unwrap();
            assert!((got.distance - distance).abs() <= 1e-12, "case {case}");
            assert_eq!((got.first, got.second), (first, second), "case {case}");
            // And the pair of least clearance under a margin that varies between pairs.
            let margin = FlightMargin {
                base: 0.05,
                per_speed: 0.8,
                cap: 1.5,
                peak_speed: 1.0,
            };
            let got = certify(&drones, &from, &to, 1.0, margin).worst.unwrap();
            let (clearance, first, second) =
                brute_force_clearance(&drones, &from, &to, &margin).unwrap();
            assert!((got.clearance() - clearance).abs() <= 1e-12, "case {case}");
            assert_eq!((got.first, got.second), (first, second), "case {case}");
        }
    }

    /// Drones sliding side by side far beyond their spacing (an arc of a ring closing ranks)
    /// stay neighbours in every slice, and each pair is measured only in the slice of its closest
    /// approach: the least clearance is still brute force's, with and without a margin.
    #[test]
    fn drones_sliding_side_by_side_equal_brute_force() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(31);
        let (n, arc_radius) = (1500, 3000.0);
        let on_arc = |metres: f64, height: f64| {
            let angle = metres / arc_radius;
            Point::new(arc_radius * angle.cos(), arc_radius * angle.sin(), height)
        };
        let from: Vec<Point> = (0..n).map(|k| on_arc(4.0 * k as f64, 10.0)).collect();
        // Each slides 300 m along the arc, give or take 3 m, and changes height a little:
        // neighbours close in on each other and open up again mid-move.
        let to: Vec<Point> = (0..n)
            .map(|k| {
                on_arc(
                    4.0 * k as f64 + 300.0 + rng.random_range(-3.0..3.0),
                    10.0 + rng.random_range(-0.5..0.5),
                )
            })
            .collect();
        let drones: Vec<usize> = (0..n).collect();
        // The sliced grid, not every pair (as `search` decides at its first radius).
        let endpoints: Vec<Point> = from.iter().chain(&to).copied().collect();
        let spacing = typical_spacing(endpoints.iter().copied(), n, 1.0);
        let slices = (306.0 / spacing.max(1.0)).ceil();
        assert!(
            slices >= 4.0 && slices * 30.0 < n as f64 / 2.0,
            "{slices} slices"
        );
        let got = certify(&drones, &from, &to, 1.0, FlightMargin::constant(0.0))
            .worst
            .unwrap();
        let (distance, first, second) = brute_force(&drones, &from, &to).unwrap();
        assert!(distance < 4.0 && got.fraction > 0.0 && got.fraction < 1.0);
        assert!((got.distance - distance).abs() <= 1e-12);
        assert_eq!((got.first, got.second), (first, second));
        let got = certify(&drones, &from, &to, 1.0, FLIGHT_MARGIN)
            .worst
            .unwrap();
        let (clearance, first, second) =
            brute_force_clearance(&drones, &from, &to, &FLIGHT_MARGIN).unwrap();
        assert!((got.clearance() - clearance).abs() <= 1e-12);
        assert_eq!((got.first, got.second), (first, second));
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
        let got = certify(&[0, 1, 2], &from, &to, 1.0, FlightMargin::constant(0.0));
        assert!(!got.certified);
        let worst = got.worst.unwrap();
        assert_eq!((worst.first, worst.second), (0, 1));
        assert!(worst.distance.abs() < 1e-12 && (worst.fraction - 0.5).abs() < 1e-12);

        // Parallel moves 2 m apart never come closer than 2 m.
        let from = [Point::new(0.0, 0.0, 5.0), Point::new(0.0, 2.0, 5.0)];
        let to = [Point::new(7.0, 0.0, 5.0), Point::new(7.0, 2.0, 5.0)];
        let got = certify(&[0, 1], &from, &to, 1.0, FlightMargin::constant(0.0));
        assert!(got.certified);
        assert!((got.worst.unwrap().distance - 2.0).abs() < 1e-12);
        // ... but not with a margin of a metre.
        assert!(!certify(&[0, 1], &from, &to, 1.0, FlightMargin::constant(1.0)).certified);
    }

    #[test]
    fn one_drone_is_certified_with_no_pair() {
        let p = Point::new(1.0, 2.0, 3.0);
        let got = certify(&[4], &[p], &[p], 1.0, FlightMargin::constant(0.25));
        assert!(got.certified && got.worst.is_none());
    }

    #[test]
    fn far_apart_drones_are_found_by_growing_the_radius() {
        let from = [Point::new(0.0, 0.0, 0.0), Point::new(1000.0, 0.0, 0.0)];
        let got = certify(&[0, 1], &from, &from, 1.0, FlightMargin::constant(0.25));
        assert!(got.certified);
        assert!((got.worst.unwrap().distance - 1000.0).abs() < 1e-9);
    }
}
