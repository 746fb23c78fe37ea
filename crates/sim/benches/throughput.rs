//! Simulation throughput, in drone-steps per second: n drones on a 4 m grid, each displaced 1 m
//! from its slot and flying back to it with the step reference, for 1,000 RK4 steps of 1 ms (the
//! full nonlinear model, LQR-I, rotor mixing, power and 100 trace samples). The scenario and plan
//! are built outside the timed part; the controller design (one Riccati solve) is inside it.
//!
//! Run: `cargo bench -p regroup-sim --bench throughput` (medians go in BENCHMARKS.md).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use regroup_core::{Scenario, ScenarioSpec};
use regroup_plan::{FillPolicy, Plan, Target};
use regroup_sim::{SimParams, simulate};

const STEPS: usize = 1000;

fn displaced_grid(n: usize) -> (Scenario, Plan) {
    let side = (n as f64).sqrt().ceil() as usize;
    let slots: Vec<Vec<f64>> = (0..n)
        .map(|k| vec![4.0 * (k % side) as f64, 4.0 * (k / side) as f64])
        .collect();
    let positions = slots.iter().map(|s| vec![s[0] + 1.0, s[1]]).collect();
    let spec = ScenarioSpec::from_slots(slots, Vec::new(), Some(positions));
    let scenario = Scenario::from_spec(spec, "bench", "grid").unwrap();
    // Drone k back to slot k, given rather than planned: planning is not what is timed.
    let identity: Vec<Target> = (0..n).map(|k| Target { drone: k, slot: k }).collect();
    let plan = Plan::from_assignment(&scenario, FillPolicy::First, "identity", &identity);
    (scenario, plan)
}

fn throughput(c: &mut Criterion) {
    let params = SimParams {
        time_limit_s: STEPS as f64 * 1e-3,
        settle_distance_m: -1.0, // never settled: always STEPS steps
        ..SimParams::default()
    };
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    for n in [1, 100, 10_000] {
        let (scenario, plan) = displaced_grid(n);
        group.throughput(Throughput::Elements((n * STEPS) as u64));
        group.bench_with_input(BenchmarkId::new("drone-steps", n), &n, |b, _| {
            b.iter(|| simulate(&scenario, &plan, &params).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, throughput);
criterion_main!(benches);
