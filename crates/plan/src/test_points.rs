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

/// `n` points (x, y) in a `side`-metre square offset `offset` m east, more than 1.5 m (2 r_d
/// and more) apart, from `rng`.
pub(crate) fn apart(rng: &mut impl rand::Rng, n: usize, side: f64, offset: f64) -> Vec<[f64; 2]> {
    let mut out: Vec<[f64; 2]> = Vec::new();
    while out.len() < n {
        let p = [
            offset + rng.random_range(0.0..side),
            rng.random_range(0.0..side),
        ];
        if out.iter().all(|q| (p[0] - q[0]).hypot(p[1] - q[1]) > 1.5) {
            out.push(p);
        }
    }
    out
}

/// A scenario of `slots` (x, y) with the drones hovering at `positions`, the drones `failed`
/// (1-based) failed.
pub(crate) fn planar_scenario(
    slots: &[[f64; 2]],
    positions: &[[f64; 2]],
    failed: Vec<i64>,
) -> regroup_core::Scenario {
    let spec = regroup_core::ScenarioSpec::from_slots(
        slots.iter().map(|p| p.to_vec()).collect(),
        failed,
        Some(positions.iter().map(|p| p.to_vec()).collect()),
    );
    regroup_core::Scenario::from_spec(spec, "test", "test").unwrap()
}

/// The least of `cost` over every way of giving `rows` rows distinct columns of `columns`.
pub(crate) fn brute_force(rows: usize, columns: usize, cost: &dyn Fn(usize, usize) -> f64) -> f64 {
    fn go(row: usize, rows: usize, used: &mut [bool], cost: &dyn Fn(usize, usize) -> f64) -> f64 {
        if row == rows {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        for c in 0..used.len() {
            if !used[c] {
                used[c] = true;
                best = best.min(cost(row, c) + go(row + 1, rows, used, cost));
                used[c] = false;
            }
        }
        best
    }
    go(0, rows, &mut vec![false; columns], cost)
}
