//! Simulation throughput, in drone-steps per second: n drones on a 4 m grid, each displaced 1 m
//! from its slot and flying back to it with the step reference, for 1,000 RK4 steps of 1 ms (the
//! full nonlinear model, LQR-I, rotor mixing, power and 100 trace samples). The legs
//! are built outside the timed part; the controller design (one Riccati solve) is inside it.
//!
//! Run: `cargo bench -p regroup-sim --bench throughput` (medians go in BENCHMARKS.md).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use regroup_sim::{SimParams, simulate};

// The test suite's swarms (one definition for the tests and what is timed).
#[path = "../tests/common/mod.rs"]
mod common;
use common::displaced_grid;

const STEPS: usize = 1000;

fn throughput(c: &mut Criterion) {
    let params = SimParams {
        time_limit_s: STEPS as f64 * 1e-3,
        settle_distance_m: -1.0, // never settled: always STEPS steps
        ..SimParams::default()
    };
    let mut group = c.benchmark_group("simulate");
    group.sample_size(10);
    for n in [1, 100, 10_000] {
        let legs = displaced_grid(n);
        group.throughput(Throughput::Elements((n * STEPS) as u64));
        group.bench_with_input(BenchmarkId::new("drone-steps", n), &n, |b, _| {
            b.iter(|| simulate(&legs, &params).unwrap())
        });
    }
    group.finish();
}

criterion_group!(benches, throughput);
criterion_main!(benches);
