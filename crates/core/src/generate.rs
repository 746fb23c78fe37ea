//! Test formations of any size: grids, rings, jittered random layouts and spheres, with a
//! random set of failed drones. Seeded, so the same arguments give the same scenario (for one
//! version of the `rand` crate: its `StdRng` stream may change between its major versions).

use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::error::ScenarioError;
use crate::geometry::{Point, min_pair_distance};
use crate::scenario::Scenario;
use crate::spec::{DEFAULT_ALTITUDE, ScenarioSpec};

/// The shape of a generated formation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Shape {
    /// A square grid, row by row, `spacing` apart.
    Grid,
    /// A circle whose neighbouring slots are `spacing` apart (along the chord).
    Ring,
    /// A jittered grid: one slot per `spacing`-sized cell of a square, placed uniformly in the
    /// middle 60 % of its cell, cells in random order; slots are thus at least 0.4 `spacing`
    /// apart, and random otherwise.
    Random,
    /// A Fibonacci lattice on a sphere scaled so that its closest two slots are `spacing`
    /// apart, centred `DEFAULT_ALTITUDE` plus its radius above the ground (3D).
    Sphere,
    /// A cubic lattice `spacing` apart, layer by layer from `DEFAULT_ALTITUDE` up (3D): a
    /// cube of side ceil(cbrt n) slots, its top layer partly filled.
    Lattice,
}

impl Shape {
    /// The shape called `name` (`grid`, `ring`, `random`, `sphere`, `lattice`).
    pub fn from_name(name: &str) -> Option<Shape> {
        match name {
            "grid" => Some(Shape::Grid),
            "ring" => Some(Shape::Ring),
            "random" => Some(Shape::Random),
            "sphere" => Some(Shape::Sphere),
            "lattice" => Some(Shape::Lattice),
            _ => None,
        }
    }

    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Shape::Grid => "grid",
            Shape::Ring => "ring",
            Shape::Random => "random",
            Shape::Sphere => "sphere",
            Shape::Lattice => "lattice",
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GenerateOptions {
    /// The shape.
    pub shape: Shape,
    /// Number of slots (drones before the failure), at least 1.
    pub drones: usize,
    /// Distance between the closest two slots, m (for `random`: the width of the jittered
    /// grid's cells, whose slots keep at least 0.4 of it). Positive; a scenario also needs it
    /// above [`least_spacing`].
    pub spacing: f64,
    /// Fraction of the drones that fail, in [0, 1); at least one drone survives.
    pub fail_fraction: f64,
    /// Seed of the random choices (failures; positions for `random`).
    pub seed: u64,
}

/// Why [`generate`] refused its options.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum GenerateError {
    /// An option is out of range.
    #[error("{option}: {reason}")]
    InvalidOption {
        /// The [`GenerateOptions`] field (`drones`, `spacing`, `fail_fraction`).
        option: &'static str,
        /// Why it is not acceptable.
        reason: String,
    },
}

impl GenerateError {
    /// The [`GenerateOptions`] field the error is about.
    pub fn option(&self) -> &'static str {
        match self {
            GenerateError::InvalidOption { option, .. } => option,
        }
    }
}

/// The smallest spacing at which `shape`'s slots stay more than 2 `drone_radius` apart, as a
/// scenario's must: 2 r_d, and 5 r_d for `random`, whose jittered grid keeps only 0.4 of its
/// spacing between slots. ([`generate`] itself takes any positive spacing: the benchmark
/// instances set their own, smaller r_d.)
pub fn least_spacing(shape: Shape, drone_radius: f64) -> f64 {
    match shape {
        Shape::Random => 2.0 * drone_radius / 0.4,
        _ => 2.0 * drone_radius,
    }
}

/// The most slots [`generate`] makes: ten million (about 1 GB as a file).
pub const MAX_GENERATED: usize = 10_000_000;

fn invalid(option: &'static str, reason: String) -> GenerateError {
    GenerateError::InvalidOption { option, reason }
}

/// Generates a scenario file's content; [`Scenario::from_spec`] checks it like any file.
pub fn generate(options: &GenerateOptions) -> Result<ScenarioSpec, GenerateError> {
    let n = options.drones;
    let s = options.spacing;
    if n == 0 {
        return Err(invalid("drones", "must be at least 1".into()));
    }
    if n > MAX_GENERATED {
        return Err(invalid(
            "drones",
            format!("must be at most {MAX_GENERATED} (ten million), not {n}"),
        ));
    }
    if !(s.is_finite() && s > 0.0) {
        return Err(invalid(
            "spacing",
            format!("must be a positive number of metres, not {s}"),
        ));
    }
    if !(0.0..1.0).contains(&options.fail_fraction) {
        return Err(invalid(
            "fail_fraction",
            format!("must be in [0, 1), not {}", options.fail_fraction),
        ));
    }
    let mut rng = StdRng::seed_from_u64(options.seed);
    let side = (n as f64).sqrt().ceil() as usize;
    let slots: Vec<Vec<f64>> = match options.shape {
        Shape::Grid => (0..n)
            .map(|k| vec![s * (k % side) as f64, s * (k / side) as f64])
            .collect(),
        Shape::Ring => {
            // Neighbours one chord apart: 2 R sin(pi / n) = s (one slot sits at the centre).
            let radius = if n == 1 {
                0.0
            } else {
                s / (2.0 * (std::f64::consts::PI / n as f64).sin())
            };
            (0..n)
                .map(|k| {
                    let angle = std::f64::consts::TAU * k as f64 / n as f64;
                    vec![radius * angle.cos(), radius * angle.sin()]
                })
                .collect()
        }
        Shape::Random => {
            let mut cells: Vec<usize> = (0..side * side).collect();
            for i in (1..cells.len()).rev() {
                cells.swap(i, rng.random_range(0..=i));
            }
            cells[..n]
                .iter()
                .map(|&c| {
                    vec![
                        s * ((c % side) as f64 + rng.random_range(0.2..0.8)),
                        s * ((c / side) as f64 + rng.random_range(0.2..0.8)),
                    ]
                })
                .collect()
        }
        Shape::Sphere => {
            // A Fibonacci lattice on the unit sphere, then scaled so that its closest two points
            // are exactly `s` apart: its nearest-neighbour distances vary by some 70 % over the
            // sphere, and `spacing` promises the smallest.
            let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
            let unit: Vec<Point> = (0..n)
                .map(|k| {
                    let z = if n == 1 {
                        0.0
                    } else {
                        1.0 - 2.0 * k as f64 / (n - 1) as f64
                    };
                    let r = (1.0 - z * z).sqrt();
                    let angle = golden * k as f64;
                    Point::new(r * angle.cos(), r * angle.sin(), z)
                })
                .collect();
            let radius = min_pair_distance(&unit).map_or(0.0, |d| s / d);
            unit.iter()
                .map(|p| {
                    vec![
                        radius * p.x,
                        radius * p.y,
                        DEFAULT_ALTITUDE + radius + radius * p.z,
                    ]
                })
                .collect()
        }
        Shape::Lattice => {
            // The smallest cube that holds n: side^3 >= n, counted without floating cbrt.
            let side = (1..).find(|k: &usize| k.pow(3) >= n).unwrap_or(1);
            (0..n)
                .map(|k| {
                    vec![
                        s * (k % side) as f64,
                        s * ((k / side) % side) as f64,
                        DEFAULT_ALTITUDE + s * (k / (side * side)) as f64,
                    ]
                })
                .collect()
        }
    };
    let reach = slots.iter().flatten().fold(0.0_f64, |m, x| m.max(x.abs()));
    if reach > crate::scenario::MAX_COORDINATE_M {
        return Err(invalid(
            "spacing",
            format!(
                "{} m puts {n} slots up to {reach:e} m out, beyond the +-1e7 m a scenario may hold",
                crate::scenario::shown(s)
            ),
        ));
    }
    let failures = ((options.fail_fraction * n as f64).round() as usize).min(n - 1);
    let mut order: Vec<i64> = (1..=n as i64).collect();
    for i in (1..order.len()).rev() {
        order.swap(i, rng.random_range(0..=i));
    }
    let mut failed = order[..failures].to_vec();
    failed.sort_unstable();
    let mut spec = ScenarioSpec::from_slots(slots, failed, None);
    spec.name = Some(format!("{}-{n}", options.shape.name()));
    spec.description = Some(format!(
        "generated by regroup: {} of {n} slots {s} m apart, {failures} failed, seed {}",
        options.shape.name(),
        options.seed
    ));
    Ok(spec)
}

/// Makes the failures of a generated `spec` one contiguous region instead of a random set: the
/// same number of drones, those whose slots are nearest to one slot drawn with `seed` (ties by
/// slot number). A swarm hit in one place (a gust, a jammer) leaves a hole that the survivors
/// around it must close, the hard case for the planners at scale (issue 15).
pub fn cluster_failures(spec: &mut ScenarioSpec, seed: u64) {
    let slots = &spec.formation.slots;
    let count = spec.failure.failed.len();
    if count == 0 || slots.is_empty() {
        return;
    }
    let point = |s: &Vec<f64>| Point::new(s[0], s[1], s.get(2).copied().unwrap_or(0.0));
    let mut rng = StdRng::seed_from_u64(seed ^ 0x0063_6c75_7374_6572); // "cluster"
    let centre = point(&slots[rng.random_range(0..slots.len())]);
    let mut order: Vec<(f64, usize)> = slots
        .iter()
        .enumerate()
        .map(|(k, s)| ((point(s) - centre).norm(), k))
        .collect();
    order.select_nth_unstable_by(count - 1, |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut failed: Vec<i64> = order[..count].iter().map(|&(_, k)| k as i64 + 1).collect();
    failed.sort_unstable();
    spec.failure.failed = failed;
    if let Some(description) = &mut spec.description {
        description.push_str(", the failed ones in one cluster");
    }
}

/// [`generate`], validated.
pub fn generate_scenario(options: &GenerateOptions) -> Result<Scenario, ScenarioError> {
    let spec = generate(options)?;
    let name = spec.name.clone().unwrap_or_default();
    Scenario::from_spec(spec, "generate", &name)
}

/// The benchmark instance: `n` drones at random points of a 1 km square (a jittered grid, seed
/// `seed`) to `n` slots at other random points (seed `seed + 1`), no failures, so an n x n
/// assignment; r_d is 0.5 m or a tenth of the grid cell if that is smaller. Used by `regroup
/// bench` and the scaling study.
pub fn random_pairing(n: usize, seed: u64) -> Result<Scenario, ScenarioError> {
    let spacing = 1000.0 / (n.max(1) as f64).sqrt().ceil();
    let layout = |seed| {
        generate(&GenerateOptions {
            shape: Shape::Random,
            drones: n,
            spacing,
            fail_fraction: 0.0,
            seed,
        })
    };
    let mut spec = layout(seed)?;
    spec.failure.positions = Some(layout(seed.wrapping_add(1))?.formation.slots);
    spec.safety.drone_radius = (0.1 * spacing).min(0.5);
    Scenario::from_spec(spec, "random pairing", &format!("random-{n}"))
}

/// One random trial scenario for the safety studies (the property test and its long run):
/// from `seed`, a shape among the four (sphere is 3D; a quarter of the planar trials are lifted
/// to random altitudes too), 2 to 60 slots, a spacing of 1.3 to 5 m (2.6 to 6 m for `random`;
/// r_d = 0.5 m, so some are too tight for CAPT's certificate), and 5 to 60 % of the drones
/// failed.
pub fn random_trial(seed: u64) -> Result<Scenario, ScenarioError> {
    let mut rng = StdRng::seed_from_u64(seed);
    let shape = [Shape::Grid, Shape::Ring, Shape::Random, Shape::Sphere][rng.random_range(0..4)];
    let drones = rng.random_range(2..=60);
    // `random` keeps slots only 0.4 spacing apart, so it needs a wider spacing than 2 r_d.
    let spacing = match shape {
        Shape::Random => rng.random_range(2.6..6.0),
        _ => rng.random_range(1.3..5.0),
    };
    let options = GenerateOptions {
        shape,
        drones,
        spacing,
        fail_fraction: rng.random_range(0.05..0.6),
        seed: rng.random(),
    };
    let mut spec = generate(&options)?;
    if shape != Shape::Sphere && rng.random_range(0..4) == 0 {
        // Lifted: every slot at its own altitude within two spacings, so the trial is 3D.
        // Slots only move apart vertically, so they stay as far apart as before, or farther.
        for slot in &mut spec.formation.slots {
            let z = DEFAULT_ALTITUDE + rng.random_range(0.0..2.0 * options.spacing);
            if slot.len() == 2 {
                slot.push(z);
            } else {
                slot[2] = z;
            }
        }
    }
    spec.name = Some(format!("trial-{seed}"));
    Scenario::from_spec(spec, "random trial", &format!("trial-{seed}"))
}

/// The seeded random scenario `seed` of `--safe`'s repair study (issue 19): formations too
/// tight for CAPT's guarantee. Slots 1.3-1.4 m apart (their closest pair) at r_d = 0.5 m, so
/// above 2 r_d plus the largest flight margin (1.25 m) but below the 2 sqrt 2 x 1.25 = 3.54 m
/// that Turpin et al.'s bound needs; 6-48 slots as a grid, a ring, a random layout (darts thrown at
/// a square, kept at least the spacing apart, then scaled to it) or a sphere, a quarter of the
/// flat ones lifted to 3D; 20-50 % failed. In three of five trials every drone is displaced off
/// its slot (up to 0.6 of the spacing horizontally, as after a disturbance or a replan in mid-flight), staying
/// 1.3 m clear of every other drone. Same seed, same scenario.
pub fn tight_trial(seed: u64) -> Result<Scenario, ScenarioError> {
    let mut rng = StdRng::seed_from_u64(seed ^ 0x7419_7419);
    let shape = [Shape::Grid, Shape::Ring, Shape::Random, Shape::Sphere][rng.random_range(0..4)];
    let drones = rng.random_range(6..=48);
    let spacing = rng.random_range(1.3..1.4);
    let options = GenerateOptions {
        shape,
        drones,
        spacing,
        fail_fraction: rng.random_range(0.2..0.5),
        seed: rng.random(),
    };
    let mut spec = generate(&options)?;
    if shape == Shape::Random {
        // `generate`'s random layout keeps only 0.4 spacing: throw darts instead.
        let mut side = spacing * (drones as f64).sqrt() * 1.6;
        let mut slots: Vec<Point> = Vec::new();
        let mut attempts = 0;
        while slots.len() < drones {
            let p = Point::new(
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
                DEFAULT_ALTITUDE,
            );
            if slots.iter().all(|q| (p - q).norm() >= spacing) {
                slots.push(p);
            }
            attempts += 1;
            if attempts % 2000 == 0 {
                side *= 1.1;
            }
        }
        // Scaled so that the closest two are exactly `spacing` apart, as in the other shapes.
        let scale = spacing / min_pair_distance(&slots).unwrap_or(spacing);
        spec.formation.slots = slots
            .iter()
            .map(|p| vec![p.x * scale, p.y * scale, p.z])
            .collect();
    }
    if shape != Shape::Sphere && rng.random_range(0..4) == 0 {
        for slot in &mut spec.formation.slots {
            let z = DEFAULT_ALTITUDE + rng.random_range(0.0..2.0 * spacing);
            if slot.len() == 2 {
                slot.push(z);
            } else {
                slot[2] = z;
            }
        }
    }
    if rng.random_range(0..5) < 3 {
        let altitude = spec.formation.altitude;
        let at = |v: &Vec<f64>| Point::new(v[0], v[1], v.get(2).copied().unwrap_or(altitude));
        let mut positions: Vec<Point> = spec.formation.slots.iter().map(at).collect();
        for k in 0..positions.len() {
            for _ in 0..20 {
                let angle = rng.random_range(0.0..std::f64::consts::TAU);
                let length = rng.random_range(0.0..0.6 * spacing);
                let p = positions[k] + Point::new(length * angle.cos(), length * angle.sin(), 0.0);
                if positions
                    .iter()
                    .enumerate()
                    .all(|(j, q)| j == k || (p - q).norm() >= 1.3)
                {
                    positions[k] = p;
                    break;
                }
            }
        }
        spec.failure.positions = Some(positions.iter().map(|p| vec![p.x, p.y, p.z]).collect());
    }
    spec.safety.drone_radius = 0.5;
    spec.name = Some(format!("tight-{seed}"));
    Scenario::from_spec(spec, "tight trial", &format!("tight-{seed}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options(shape: Shape, drones: usize) -> GenerateOptions {
        GenerateOptions {
            shape,
            drones,
            spacing: 4.0,
            fail_fraction: 0.1,
            seed: 7,
        }
    }

    #[test]
    fn tight_trials_are_valid_and_as_tight_as_promised() {
        for seed in 0..2_000 {
            let trial = tight_trial(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            let closest = min_pair_distance(trial.formation().slots()).unwrap();
            assert!(closest >= 1.3 - 1e-9, "seed {seed}: {closest}");
            let flat = trial
                .formation()
                .slots()
                .iter()
                .all(|p| (p.z - DEFAULT_ALTITUDE).abs() < 1e-12);
            assert!(!flat || closest <= 1.5 + 1e-9, "seed {seed}: {closest}");
            let starts = min_pair_distance(trial.positions()).unwrap();
            assert!(starts >= 1.3 - 1e-9, "seed {seed}: starts {starts} apart");
            assert!((trial.drone_radius() - 0.5).abs() < 1e-15);
            assert!(!trial.survivors().is_empty());
        }
    }

    #[test]
    fn random_trials_are_valid_scenarios() {
        for seed in 0..20_000 {
            let trial = random_trial(seed).unwrap_or_else(|e| panic!("seed {seed}: {e}"));
            assert!((2..=60).contains(&trial.formation().slots().len()));
            assert!(!trial.survivors().is_empty());
        }
    }

    #[test]
    fn every_shape_is_valid_and_spaced_as_promised() {
        for shape in [
            Shape::Grid,
            Shape::Ring,
            Shape::Random,
            Shape::Sphere,
            Shape::Lattice,
        ] {
            for n in [1, 2, 10, 27, 500] {
                let s = generate_scenario(&options(shape, n)).unwrap();
                assert_eq!(s.drone_count(), n);
                assert_eq!(
                    s.failed().len(),
                    ((0.1 * n as f64).round() as usize).min(n - 1)
                );
                if let Some(d) = min_pair_distance(s.formation().slots()) {
                    // Grid, ring and sphere: the closest two slots are exactly `spacing` apart
                    // (the distances are computed here by a sweep, not by the generator's
                    // formulas). Random: a jittered grid of cells `spacing` wide keeps 0.4 of it.
                    match shape {
                        Shape::Random => assert!(d >= 0.4 * 4.0 - 1e-9, "{shape:?} n={n}: {d}"),
                        _ => assert!((d - 4.0).abs() < 1e-9, "{shape:?} n={n}: {d} != 4"),
                    }
                }
            }
        }
    }

    #[test]
    fn clustered_failures_are_the_slots_nearest_one_centre() {
        let mut spec = generate(&GenerateOptions {
            fail_fraction: 0.2,
            ..options(Shape::Grid, 400)
        })
        .unwrap();
        let random = spec.failure.failed.clone();
        cluster_failures(&mut spec, 7);
        let failed = &spec.failure.failed;
        assert_eq!(failed.len(), random.len());
        assert_ne!(failed, &random);
        // Brute force: some slot is the centre, and every failed slot is at least as near to
        // it as every surviving one.
        let slots: Vec<Point> = spec
            .formation
            .slots
            .iter()
            .map(|s| Point::new(s[0], s[1], 0.0))
            .collect();
        let is_failed = |k: usize| failed.contains(&(k as i64 + 1));
        let nearest_first = slots.iter().any(|&centre| {
            let far_failed = (0..slots.len())
                .filter(|&k| is_failed(k))
                .map(|k| (slots[k] - centre).norm())
                .fold(0.0, f64::max);
            let near_alive = (0..slots.len())
                .filter(|&k| !is_failed(k))
                .map(|k| (slots[k] - centre).norm())
                .fold(f64::INFINITY, f64::min);
            far_failed <= near_alive
        });
        assert!(nearest_first, "{failed:?}");
        let scenario = Scenario::from_spec(spec, "test", "cluster").unwrap();
        assert_eq!(scenario.failed().len(), 80);
    }

    #[test]
    fn same_seed_same_scenario() {
        let a = generate(&options(Shape::Random, 300)).unwrap();
        let b = generate(&options(Shape::Random, 300)).unwrap();
        assert_eq!(a, b);
        let c = generate(&GenerateOptions {
            seed: 8,
            ..options(Shape::Random, 300)
        })
        .unwrap();
        assert_ne!(a, c);
    }

    #[test]
    fn bad_options_name_their_key() {
        let e = generate(&GenerateOptions {
            spacing: -1.0,
            ..options(Shape::Grid, 5)
        })
        .unwrap_err();
        assert!(matches!(
            e,
            GenerateError::InvalidOption {
                option: "spacing",
                ..
            }
        ));
        let e = generate(&GenerateOptions {
            fail_fraction: 1.0,
            ..options(Shape::Grid, 5)
        })
        .unwrap_err();
        assert_eq!(e.option(), "fail_fraction");
    }
}
