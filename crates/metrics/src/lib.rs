//! The paper's metrics, as pure functions over a [`Plan`] or a [`Trace`].
//!
//! | metric | paper | here |
//! | --- | --- | --- |
//! | D_C(p, q) | Eq. 10 | [`pair_min_distances`]: minimum over time of the 3D distance (the planar one for a flat formation), exact between samples |
//! | D_T | Eq. 2 | [`Plan::total_distance`] (planned); [`distance_flown`] (flown path length) |
//! | D_M | Eq. 3 | [`Plan::max_distance`] |
//! | KE | Eq. 11 | [`kinetic_energy`]: maximum over time of the swarm's total 0.5 m \|v\|^2, world frame |
//! | E | Eq. 12 | [`energy`]: sum over drones of the integral of total rotor power minus hover power |
//! | D_C%, D_T%, E% | Eqs. 13-15 | [`indices`], over planners run on one scenario |

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod json;

use regroup_core::geometry::closest_approach;
use regroup_plan::Plan;
use regroup_sim::Trace;

/// The smallest distance two drones came to during a flight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairDistance {
    /// One drone (0-based), the smaller index.
    pub p: usize,
    /// The other drone (0-based).
    pub q: usize,
    /// D_C(p, q), metres.
    pub distance: f64,
    /// When it happened, s.
    pub time_s: f64,
}

/// D_C(p, q) of the paper's Eq. 10 for every pair of simulated drones, by ascending (p, q).
///
/// Between two samples both drones are taken to move linearly, and the exact closest approach
/// of the two linear motions is used, so that a near miss between samples is not lost.
pub fn pair_min_distances(trace: &Trace) -> Vec<PairDistance> {
    pair_min_distances_within(trace, f64::INFINITY)
}

/// Like [`pair_min_distances`], but only the pairs that come within `horizon` metres of each
/// other at some time: for a large swarm the full list has n^2 / 2 entries, almost all far
/// apart. Candidate pairs are those whose flown paths' bounding boxes come within `horizon`
/// (a sweep along x), so the cost grows with the number of near pairs, not with n^2.
pub fn pair_min_distances_within(trace: &Trace, horizon: f64) -> Vec<PairDistance> {
    use rayon::prelude::*;
    let drones = &trace.drones;
    let boxes: Vec<([f64; 3], [f64; 3])> = drones
        .iter()
        .map(|d| {
            d.position.iter().fold(
                ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]),
                |(lo, hi), p| {
                    (
                        [lo[0].min(p.x), lo[1].min(p.y), lo[2].min(p.z)],
                        [hi[0].max(p.x), hi[1].max(p.y), hi[2].max(p.z)],
                    )
                },
            )
        })
        .collect();
    let mut order: Vec<usize> = (0..drones.len()).collect();
    order.sort_by(|&a, &b| boxes[a].0[0].total_cmp(&boxes[b].0[0]));
    let mut candidates = Vec::new();
    for (k, &i) in order.iter().enumerate() {
        for &j in &order[k + 1..] {
            if boxes[j].0[0] - boxes[i].1[0] > horizon {
                break;
            }
            let near = (1..3).all(|axis| {
                boxes[j].0[axis] - boxes[i].1[axis] <= horizon
                    && boxes[i].0[axis] - boxes[j].1[axis] <= horizon
            });
            if near {
                candidates.push((i.min(j), i.max(j)));
            }
        }
    }
    let mut out: Vec<PairDistance> = candidates
        .par_iter()
        .map(|&(i, j)| {
            let (a, b) = (&drones[i], &drones[j]);
            let mut best = PairDistance {
                p: a.drone.min(b.drone),
                q: a.drone.max(b.drone),
                distance: (a.position[0] - b.position[0]).norm(),
                time_s: 0.0,
            };
            for k in 1..a.position.len().min(b.position.len()) {
                let approach = closest_approach(
                    &a.position[k - 1],
                    &a.position[k],
                    &b.position[k - 1],
                    &b.position[k],
                );
                if approach.distance < best.distance {
                    best.distance = approach.distance;
                    best.time_s = trace.times[k - 1]
                        + approach.fraction * (trace.times[k] - trace.times[k - 1]);
                }
            }
            best
        })
        .filter(|p| p.distance <= horizon)
        .collect();
    out.sort_by_key(|d| (d.p, d.q));
    out
}

/// The pairs of moving drones whose straight paths cross or touch, as (p, q) with p < q,
/// 0-based. The paper claims that distance- or time-optimal paths never cross.
///
/// Paths are compared with a millionth of their length trimmed off both ends, so that a chain
/// of moves (one drone flying into the slot another has just left) does not count as crossing at
/// the shared point; segments then closer than `tolerance` metres cross.
pub fn crossing_paths(moves: &[regroup_plan::Move], tolerance: f64) -> Vec<(usize, usize)> {
    const TRIM: f64 = 1e-6;
    let trimmed = |from: &regroup_core::Point, to: &regroup_core::Point| {
        let d = to - from;
        (from + d * TRIM, to - d * TRIM)
    };
    let mut out = Vec::new();
    for (i, a) in moves.iter().enumerate() {
        let (a0, a1) = trimmed(&a.from, &a.to);
        for b in &moves[i + 1..] {
            let (b0, b1) = trimmed(&b.from, &b.to);
            let d = regroup_core::geometry::segment_segment_distance(&a0, &a1, &b0, &b1);
            if d <= tolerance {
                out.push((a.drone.min(b.drone), a.drone.max(b.drone)));
            }
        }
    }
    out.sort_unstable();
    out
}

/// The smallest D_C over all pairs, with the pair; `None` with fewer than two drones.
pub fn min_separation(pairs: &[PairDistance]) -> Option<PairDistance> {
    pairs
        .iter()
        .copied()
        .min_by(|a, b| a.distance.total_cmp(&b.distance))
}

/// The total length of the flown paths, metres (the flown D_T), from the samples.
pub fn distance_flown(trace: &Trace) -> f64 {
    trace
        .drones
        .iter()
        .map(|d| {
            d.position
                .windows(2)
                .map(|w| (w[1] - w[0]).norm())
                .sum::<f64>()
        })
        .sum()
}

/// KE of Eq. 11: the largest, over the samples, of the swarm's total kinetic energy
/// `sum 0.5 m |v|^2` with world-frame velocities, joules.
pub fn kinetic_energy(trace: &Trace) -> f64 {
    (0..trace.samples())
        .map(|k| {
            trace
                .drones
                .iter()
                // A drone that failed during the flight has no samples after it left.
                .filter_map(|d| d.velocity.get(k))
                .map(|v| 0.5 * trace.mass * v.norm_squared())
                .sum::<f64>()
        })
        .fold(0.0, f64::max)
}

/// The smallest energy [`energy`] reports as other than zero, joules.
///
/// E is the difference of two integrals of similar size (rotor power and hover power, some
/// 20 W per drone over the flight), so a swarm that never moves gets not 0 but their rounding
/// error, about 1e-12 J (`-9.18e-13` on a settled two-drone swarm). A nanojoule is far above that
/// error and far below any energy a move costs (a 1 mm move: about 1e-3 J).
pub const ENERGY_RESOLUTION_J: f64 = 1e-9;

/// E of Eq. 12: the sum over drones of the integral of (total rotor power - hover power) from
/// t = 0 to the end of the run (the settling time when the run settled), joules; exactly 0 when
/// its magnitude is below [`ENERGY_RESOLUTION_J`].
pub fn energy(trace: &Trace) -> f64 {
    let e: f64 = trace
        .drones
        .iter()
        .map(|d| d.energy.last().copied().unwrap_or(0.0))
        .sum();
    if e.abs() < ENERGY_RESOLUTION_J {
        0.0
    } else {
        e
    }
}

/// The largest tracking error of a flight: over every drone and sample, the distance between
/// where the drone is and where its reference is at that moment, metres, with the drone and time.
///
/// Two drones whose references stay `d` apart are at least `d - 2 e` apart in flight when neither
/// strays more than `e` from its reference; this is the margin the separation certificate must
/// keep for flown paths (docs/SAFETY.md). `None` for a trace without phases or drones.
pub fn max_tracking_error(trace: &Trace) -> Option<TrackingError> {
    let mut worst: Option<TrackingError> = None;
    for d in &trace.drones {
        for (k, &t) in trace.times.iter().enumerate().take(d.position.len()) {
            let Some(reference) = trace.phase_at(t).and_then(|p| p.reference(d.drone, t)) else {
                continue;
            };
            let error = (d.position[k] - reference).norm();
            if worst.is_none_or(|w| error > w.error) {
                worst = Some(TrackingError {
                    drone: d.drone,
                    time_s: t,
                    error,
                });
            }
        }
    }
    worst
}

/// A drone's largest distance from its reference, see [`max_tracking_error`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingError {
    /// The drone (0-based).
    pub drone: usize,
    /// When, s.
    pub time_s: f64,
    /// How far from its reference, m.
    pub error: f64,
}

/// Everything regroup measures for one flown plan.
#[derive(Debug, Clone, PartialEq)]
pub struct Metrics {
    /// D_C for every pair of survivors, or for those that came within [`Metrics::pairs_within`].
    pub pairs: Vec<PairDistance>,
    /// `None`: `pairs` lists every pair; `Some(h)`: only those that came within h metres.
    pub pairs_within: Option<f64>,
    /// The smallest D_C and its pair (`None` with a single survivor, or when no pair came within
    /// `pairs_within`).
    pub min_separation: Option<PairDistance>,
    /// Flown path length, all drones, m.
    pub distance_flown: f64,
    /// D_T (Eq. 2) planned, m: of the one plan, or summed over the plans of every phase when
    /// failures during the flight caused replans (each from where the drones were then). A
    /// staged plan's is the length of its stages' legs (with layers, longer than its moves).
    pub distance_planned: f64,
    /// D_T of each phase's plan, m, in order (one entry without replans).
    pub distance_planned_by_phase: Vec<f64>,
    /// D_M (Eq. 3), m: the longest planned move in any phase.
    pub max_distance: f64,
    /// KE (Eq. 11), J.
    pub kinetic_energy: f64,
    /// E (Eq. 12), J.
    pub energy: f64,
    /// When every drone had settled, s; `None` if the time limit came first.
    pub settle_time_s: Option<f64>,
}

/// Measures a flown plan; `pairs_within` limits the pair list to the pairs that came that close
/// (see [`pair_min_distances_within`]), `None` lists them all.
pub fn evaluate(plan: &Plan, trace: &Trace, pairs_within: Option<f64>) -> Metrics {
    evaluate_phases(&[plan], trace, pairs_within)
}

/// [`evaluate`] for a flight replanned after failures: `plans` are the plans of its phases in
/// order (the first from t = 0), and the planned D_T and D_M count them all.
///
/// # Panics
/// If `plans` is empty: a flight flies at least one plan.
pub fn evaluate_phases(plans: &[&Plan], trace: &Trace, pairs_within: Option<f64>) -> Metrics {
    assert!(!plans.is_empty(), "a flight flies at least one plan");
    let pairs = pair_min_distances_within(trace, pairs_within.unwrap_or(f64::INFINITY));
    // A staged plan (`--safe`'s delays and layers) is planned to travel its stages' legs.
    let by_phase: Vec<f64> = plans
        .iter()
        .map(|p| {
            p.staging
                .as_ref()
                .map_or(p.total_distance, |s| s.path_length())
        })
        .collect();
    Metrics {
        min_separation: min_separation(&pairs),
        pairs,
        pairs_within,
        distance_flown: distance_flown(trace),
        distance_planned: by_phase.iter().sum(),
        distance_planned_by_phase: by_phase,
        max_distance: plans.iter().map(|p| p.max_distance).fold(0.0, f64::max),
        kinetic_energy: kinetic_energy(trace),
        energy: energy(trace),
        settle_time_s: trace.settle_time_s,
    }
}

/// The performance indices of Eqs. 13-15 for one method among several run on one scenario, in
/// percent (100 is the best among them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Indices {
    /// D_C% (Eq. 13): this method's smallest separation over the largest among the methods.
    /// The equation as printed has the smallest over the methods in the numerator, which would
    /// give every method the same value; Fig. 8 shows one bar per method, so the method's own
    /// value is used.
    pub collision: f64,
    /// D_T% (Eq. 14): the smallest D_T among the methods over this method's.
    pub distance: f64,
    /// E% (Eq. 15): the smallest E among the methods over this method's.
    pub energy: f64,
}

/// Eqs. 13-15 for each of `methods` (in the same order). A ratio with a zero denominator (no
/// method moved anything, or no pair) is 100.
pub fn indices(methods: &[&Metrics]) -> Vec<Indices> {
    let separation = |m: &Metrics| m.min_separation.map_or(f64::INFINITY, |p| p.distance);
    let best_separation = methods.iter().map(|m| separation(m)).fold(0.0, f64::max);
    let least_distance = methods
        .iter()
        .map(|m| m.distance_planned)
        .fold(f64::INFINITY, f64::min);
    let least_energy = methods
        .iter()
        .map(|m| m.energy)
        .fold(f64::INFINITY, f64::min);
    let percent = |numerator: f64, denominator: f64| {
        if denominator > 0.0 && denominator.is_finite() && numerator.is_finite() {
            100.0 * numerator / denominator
        } else {
            100.0
        }
    };
    methods
        .iter()
        .map(|m| Indices {
            collision: percent(separation(m), best_separation),
            distance: percent(least_distance, m.distance_planned),
            energy: percent(least_energy, m.energy),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use regroup_core::Point;
    use regroup_sim::DroneTrace;

    fn drone(index: usize, path: &[(f64, f64)], speed: &[f64], energy: f64) -> DroneTrace {
        let position: Vec<Point> = path.iter().map(|&(x, y)| Point::new(x, y, 10.0)).collect();
        DroneTrace {
            drone: index,
            slot: index,
            start: position[0],
            target: *position.last().unwrap(),
            velocity: speed.iter().map(|&s| Point::new(s, 0.0, 0.0)).collect(),
            thrusts: vec![[0.0; 4]; path.len()],
            power: vec![0.0; path.len()],
            energy: (0..path.len()).map(|k| energy * k as f64).collect(),
            position,
        }
    }

    fn trace(drones: Vec<DroneTrace>) -> Trace {
        let samples = drones[0].position.len();
        Trace {
            times: (0..samples).map(|k| k as f64).collect(),
            drones,
            dt: 1e-3,
            mass: 2.0,
            settled: true,
            settle_time_s: Some((samples - 1) as f64),
            phases: Vec::new(),
        }
    }

    #[test]
    fn crossing_between_samples_is_caught() {
        // A goes (-1, 0) -> (1, 0) and B (0, -1) -> (0, 1) in one sample interval: both sample
        // points are sqrt 2 apart, but they meet at the origin half-way.
        let t = trace(vec![
            drone(0, &[(-1.0, 0.0), (1.0, 0.0)], &[0.0, 0.0], 0.0),
            drone(3, &[(0.0, -1.0), (0.0, 1.0)], &[0.0, 0.0], 0.0),
        ]);
        let pairs = pair_min_distances(&t);
        assert_eq!(pairs.len(), 1);
        assert_eq!((pairs[0].p, pairs[0].q), (0, 3));
        assert!(pairs[0].distance.abs() < 1e-12);
        assert!((pairs[0].time_s - 0.5).abs() < 1e-12);
    }

    #[test]
    fn pairs_within_a_horizon_are_the_near_ones_of_all_pairs() {
        // Five drones on a line 3 m apart, the middle one flying 2.5 m towards its neighbour.
        let path = |x: f64, dx: f64| vec![(x, 0.0), (x + dx / 2.0, 0.0), (x + dx, 0.0)];
        let drones = (0..5)
            .map(|k| {
                let dx = if k == 2 { 2.5 } else { 0.0 };
                drone(k, &path(3.0 * k as f64, dx), &[0.0; 3], 0.0)
            })
            .collect();
        let t = trace(drones);
        let all = pair_min_distances(&t);
        assert_eq!(all.len(), 10);
        let near = pair_min_distances_within(&t, 3.0);
        let expected: Vec<PairDistance> =
            all.iter().copied().filter(|p| p.distance <= 3.0).collect();
        assert_eq!(near, expected);
        // Drones 3 (index 2, ends at 8.5) and 4 (index 3, at 9): 0.5 m.
        assert!((min_separation(&near).unwrap().distance - 0.5).abs() < 1e-12);
    }

    #[test]
    fn distances_energies_and_kinetic_energy() {
        let t = trace(vec![
            drone(
                0,
                &[(0.0, 0.0), (3.0, 4.0), (3.0, 4.0)],
                &[0.0, 2.0, 0.0],
                0.5,
            ),
            drone(
                1,
                &[(10.0, 0.0), (10.0, 0.0), (10.0, 1.0)],
                &[1.0, 1.0, 3.0],
                0.25,
            ),
        ]);
        assert!((distance_flown(&t) - 6.0).abs() < 1e-12);
        // Sample 1: 0.5*2*(4 + 1) = 5; sample 2: 0.5*2*9 = 9.
        assert!((kinetic_energy(&t) - 9.0).abs() < 1e-12);
        // Final cumulative energies 1.0 and 0.5.
        assert!((energy(&t) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn rounding_noise_in_energy_is_zero_and_real_energy_is_kept() {
        // A swarm at rest: its energy is the rounding error of two equal integrals.
        let still = |e: f64| trace(vec![drone(0, &[(0.0, 0.0), (0.0, 0.0)], &[0.0, 0.0], e)]);
        assert_eq!(energy(&still(-9.18e-13)).to_bits(), 0.0f64.to_bits());
        assert_eq!(energy(&still(4e-10)).to_bits(), 0.0f64.to_bits());
        // A descent spends less than hovering: a real negative E stays.
        assert!((energy(&still(-2e-3)) + 2e-3).abs() < 1e-15);
    }

    #[test]
    fn planned_distance_counts_every_phase() {
        // Three drones on a line; drone 1 fails. First plan: drone 2 to slot 1 (3 m), drone 3 to
        // slot 2 (3 m); replanned from midway (drone 2 at x = 1.5, drone 3 at 4.5) after drone 3
        // fails too: drone 2 to slot 1, 1.5 m.
        let spec = regroup_core::ScenarioSpec::from_slots(
            vec![vec![0.0, 0.0], vec![3.0, 0.0], vec![6.0, 0.0]],
            vec![1],
            None,
        );
        let scenario = regroup_core::Scenario::from_spec(spec, "test", "line").unwrap();
        let first = Plan::from_assignment(
            &scenario,
            regroup_plan::FillPolicy::First,
            regroup_plan::PlannerKind::MinTotal,
            &[
                regroup_plan::Target { drone: 1, slot: 0 },
                regroup_plan::Target { drone: 2, slot: 1 },
            ],
        );
        let spec = regroup_core::ScenarioSpec::from_slots(
            vec![vec![0.0, 0.0], vec![3.0, 0.0], vec![6.0, 0.0]],
            vec![1, 3],
            Some(vec![vec![0.0, 0.0], vec![1.5, 0.0], vec![4.5, 0.0]]),
        );
        let midway = regroup_core::Scenario::from_spec(spec, "test", "midway").unwrap();
        let second = Plan::from_assignment(
            &midway,
            regroup_plan::FillPolicy::First,
            regroup_plan::PlannerKind::MinTotal,
            &[regroup_plan::Target { drone: 1, slot: 0 }],
        );
        let t = trace(vec![
            drone(1, &[(3.0, 0.0), (1.5, 0.0), (0.0, 0.0)], &[0.0; 3], 0.0),
            drone(2, &[(6.0, 0.0), (4.5, 0.0)], &[0.0; 2], 0.0),
        ]);
        let m = evaluate_phases(&[&first, &second], &t, None);
        let expected = [6.0, 1.5];
        assert_eq!(m.distance_planned_by_phase.len(), 2);
        for (got, want) in m.distance_planned_by_phase.iter().zip(expected) {
            assert!((got - want).abs() < 1e-12, "{got} {want}");
        }
        assert!((m.distance_planned - 7.5).abs() < 1e-12);
        assert!((m.max_distance - 3.0).abs() < 1e-12);
        assert!((evaluate(&first, &t, None).distance_planned - 6.0).abs() < 1e-12);
    }

    fn metrics(separation: f64, distance: f64, energy: f64) -> Metrics {
        Metrics {
            pairs: vec![],
            pairs_within: None,
            min_separation: Some(PairDistance {
                p: 0,
                q: 1,
                distance: separation,
                time_s: 0.0,
            }),
            distance_flown: distance,
            distance_planned: distance,
            distance_planned_by_phase: vec![distance],
            max_distance: distance,
            kinetic_energy: 0.0,
            energy,
            settle_time_s: None,
        }
    }

    #[test]
    fn crossing_paths_but_not_chains() {
        use regroup_plan::Move;
        let mv = |drone, from: (f64, f64), to: (f64, f64)| Move {
            drone,
            from: Point::new(from.0, from.1, 10.0),
            slot: drone,
            to: Point::new(to.0, to.1, 10.0),
            distance: 0.0,
        };
        // An X: crossing.
        let x = vec![mv(0, (0.0, 0.0), (2.0, 2.0)), mv(1, (0.0, 2.0), (2.0, 0.0))];
        assert_eq!(crossing_paths(&x, 1e-9), vec![(0, 1)]);
        // A chain: drone 1 flies into the slot drone 0 left; they share a point only.
        let chain = vec![mv(0, (0.0, 0.0), (2.0, 0.0)), mv(1, (2.0, 2.0), (0.0, 0.0))];
        assert!(crossing_paths(&chain, 1e-9).is_empty());
        // Parallel, apart.
        let apart = vec![mv(0, (0.0, 0.0), (2.0, 0.0)), mv(1, (0.0, 1.0), (2.0, 1.0))];
        assert!(crossing_paths(&apart, 1e-9).is_empty());
    }

    #[test]
    fn indices_follow_eqs_13_to_15() {
        let a = metrics(2.0, 10.0, 4.0);
        let b = metrics(1.0, 8.0, 5.0);
        let i = indices(&[&a, &b]);
        assert!((i[0].collision - 100.0).abs() < 1e-12 && (i[1].collision - 50.0).abs() < 1e-12);
        assert!((i[0].distance - 80.0).abs() < 1e-12 && (i[1].distance - 100.0).abs() < 1e-12);
        assert!((i[0].energy - 100.0).abs() < 1e-12 && (i[1].energy - 80.0).abs() < 1e-12);
    }
}
