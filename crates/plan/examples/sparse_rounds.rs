//! How the certified sparse solver behaves on n random drones: rounds, final candidates per row,
//! the certificate's worst reduced cost, and the time, for both cost functions.
//!
//! Run: `cargo run --release -p regroup-plan --example sparse_rounds -- 30000 8` (n, first k)

use std::time::Instant;

use rand::{RngExt, SeedableRng};
use regroup_core::Point;

/// `n` seeded random points of a `side`-metre square at 10 m.
fn scatter(n: usize, side: f64, seed: u64) -> Vec<Point> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            Point::new(
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
                10.0,
            )
        })
        .collect()
}

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(30_000);
    let k: usize = std::env::args()
        .nth(2)
        .and_then(|a| a.parse().ok())
        .unwrap_or(8);
    let starts = scatter(n, 1000.0, 1);
    let targets = scatter(n, 1000.0, 2);
    for (name, squared) in [("distance", false), ("squared", true)] {
        let started = Instant::now();
        let a = regroup_plan::sparse::solve_nearest(
            &starts,
            &targets,
            |d| if squared { d * d } else { d },
            k,
            1e-6,
        )
        .unwrap();
        println!(
            "{name}: {:.3} s, rounds {}, k {}, capped rows {}, worst reduced cost {:.3e}, total {:.3}",
            started.elapsed().as_secs_f64(),
            a.rounds,
            a.candidates_per_row,
            a.capped_rows,
            a.worst_reduced_cost,
            a.total
        );
    }
}
