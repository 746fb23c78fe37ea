//! Criterion benchmarks of the exact planners on n random drones in a 1 km box: n survivors
//! starting at random points, n target slots at other random points (both on jittered grids so
//! that no two are within 2 r_d), every survivor to be assigned. Seeded; building the scenario
//! stays out of the timed part.
//!
//! Run: `cargo bench -p regroup-plan --bench planners` (medians go in BENCHMARKS.md).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use regroup_core::{Scenario, ScenarioSpec};
use regroup_plan::{FillPolicy, Planner, PlannerKind};

/// `n` points in a 1 km square: a grid of cells with one point jittered inside each, cells
/// shuffled, so points are random but at least a few metres apart.
fn jittered(n: usize, rng: &mut StdRng) -> Vec<Vec<f64>> {
    let side = (n as f64).sqrt().ceil() as usize;
    let cell = 1000.0 / side as f64;
    let mut cells: Vec<usize> = (0..side * side).collect();
    for i in (1..cells.len()).rev() {
        cells.swap(i, rng.random_range(0..=i));
    }
    cells[..n]
        .iter()
        .map(|&c| {
            let (i, j) = ((c % side) as f64, (c / side) as f64);
            vec![
                (i + rng.random_range(0.2..0.8)) * cell,
                (j + rng.random_range(0.2..0.8)) * cell,
            ]
        })
        .collect()
}

fn random_swarm(n: usize, seed: u64) -> Scenario {
    let mut rng = StdRng::seed_from_u64(seed);
    let slots = jittered(n, &mut rng);
    let positions = jittered(n, &mut rng);
    let spec = ScenarioSpec::from_slots(slots, Vec::new(), Some(positions));
    Scenario::from_spec(spec, "bench", "bench").expect("the generated swarm is valid")
}

fn exact_planners(c: &mut Criterion) {
    let mut group = c.benchmark_group("exact");
    group.sample_size(10);
    for n in [100, 1_000, 5_000] {
        let scenario = random_swarm(n, 42);
        for kind in [
            PlannerKind::MinTotal,
            PlannerKind::MinMax,
            PlannerKind::Capt,
        ] {
            let planner = kind.with_defaults();
            group.bench_with_input(BenchmarkId::new(kind.name(), n), &scenario, |b, s| {
                b.iter(|| planner.plan(s, FillPolicy::First).unwrap())
            });
        }
    }
    group.finish();
}

criterion_group!(benches, exact_planners);
criterion_main!(benches);
