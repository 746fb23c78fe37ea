//! Seeded random points for the unit tests (the same points, and the same failure if any, on
//! every run).

use rand::{RngExt, SeedableRng};
use regroup_core::Point;

/// `n` points uniformly in a `side`-metre square, at heights from 10 m to 10 m + `depth`.
pub(crate) fn scatter(n: usize, side: f64, depth: f64, seed: u64) -> Vec<Point> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    (0..n)
        .map(|_| {
            let (x, y) = (rng.random_range(0.0..side), rng.random_range(0.0..side));
            let z = if depth > 0.0 {
                10.0 + rng.random_range(0.0..depth)
            } else {
                10.0
            };
            Point::new(x, y, z)
        })
        .collect()
}
