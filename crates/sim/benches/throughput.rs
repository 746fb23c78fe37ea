//! Simulation throughput, in drone-steps per second: n drones on a 4 m grid, each displaced 1 m
//! from its slot and flying back to it with the step reference, for 1,000 RK4 steps of 1 ms (the
//! full nonlinear model, LQR-I, rotor mixing, power and 100 trace samples). The legs
//! are built outside the timed part; the controller design (one Riccati solve) is inside it.
//!
//! Run: `cargo bench -p regroup-sim --bench throughput` (medians go in BENCHMARKS.md).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use regroup_core::Point;
use regroup_sim::{Leg, SimParams, simulate};

const STEPS: usize = 1000;

fn displaced_grid(n: usize) -> Vec<Leg> {
    let side = (n as f64).sqrt().ceil() as usize;
    // Drone k back to slot k, given rather than planned: planning is not what is timed.
    (0..n)
        .map(|k| {
            let to = Point::new(4.0 * (k % side) as f64, 4.0 * (k / side) as f64, 10.0);
            Leg {
                drone: k,
                slot: k,
                from: to + Point::new(1.0, 0.0, 0.0),
                to,
            }
        })
        .collect()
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
