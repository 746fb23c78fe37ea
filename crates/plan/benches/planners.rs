//! Criterion benchmarks of the exact planners on n random drones in a 1 km box
//! (`regroup_core::generate::random_pairing`, the instance `regroup bench` uses): n survivors
//! starting at random points, n target slots at other random points, every survivor assigned. Seeded; building the scenario
//! stays out of the timed part.
//!
//! Run: `cargo bench -p regroup-plan --bench planners` (medians go in BENCHMARKS.md).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use regroup_core::generate::random_pairing;
use regroup_plan::{FillPolicy, Planner, PlannerKind};

fn exact_planners(c: &mut Criterion) {
    let mut group = c.benchmark_group("exact");
    group.sample_size(10);
    for n in [100, 1_000, 5_000] {
        let scenario = random_pairing(n, 42).expect("the generated swarm is valid");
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
