//! The cost of one drone-step of the simulator's inner loop on one core, without threads,
//! samples or allocation: one block of drones flying 1 m, advanced for many steps.
//!
//! Run: `cargo run --release -p regroup-sim --example step_cost` (BENCHMARKS.md quotes it).

use regroup_sim::lanes::{Block, LANES, StepConstants};
use regroup_sim::{Controller, LqrWeights, QuadParams};
use std::time::Instant;

fn main() {
    let quad = QuadParams::default();
    let controller = Controller::design(&quad, &LqrWeights::default()).expect("controller");
    let constants = StepConstants::new(&quad, &controller, 1e-3);
    let hover: Vec<[f64; 3]> = (0..LANES).map(|l| [4.0 * l as f64, 0.0, 10.0]).collect();
    let to: Vec<[f64; 3]> = hover.iter().map(|p| [p[0] + 1.0, p[1], p[2]]).collect();
    let steps = 200_000;
    let mut times = Vec::new();
    for _ in 0..7 {
        let mut block = Block::new(&hover, &hover, &to, &constants);
        let start = Instant::now();
        block.advance(&constants, 0, steps, |_| 1.0);
        times.push(start.elapsed().as_secs_f64());
        assert!(block.finite());
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    let per_step = median / (steps * LANES) as f64;
    println!(
        "{LANES} lanes x {steps} steps: median {:.1} ms, {:.1} ns per drone-step, {:.2} M drone-steps/s on one core",
        median * 1e3,
        per_step * 1e9,
        1e-6 / per_step
    );
}
