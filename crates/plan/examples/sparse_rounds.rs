//! How the certified sparse solver behaves on n random drones: rounds, final candidates per row,
//! the certificate's worst reduced cost, and the time, for both cost functions.
//!
//! Run: `cargo run --release -p regroup-plan --example sparse_rounds -- 30000 8` (n, first k)

use std::time::Instant;

use regroup_core::Point;

fn scatter(n: usize, side: f64, mut state: u64) -> Vec<Point> {
    let mut next = move || {
        state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (state >> 11) as f64 / (1u64 << 53) as f64 * side
    };
    (0..n).map(|_| Point::new(next(), next(), 10.0)).collect()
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
            "{name}: {:.3} s, rounds {}, k {}, worst reduced cost {:.3e}, total {:.3}",
            started.elapsed().as_secs_f64(),
            a.rounds,
            a.candidates_per_row,
            a.worst_reduced_cost,
            a.total
        );
    }
}
