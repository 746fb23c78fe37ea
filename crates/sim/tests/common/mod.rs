//! Swarms shared by the simulator's tests and its benchmark (which includes this file by path).
#![allow(dead_code)]

use regroup_core::Point;
use regroup_sim::Leg;

/// Drones on a 4 m grid, each displaced 1 m east of its slot and sent back to it: given rather
/// than planned, so that only the flight is exercised (or timed).
pub fn displaced_grid(n: usize) -> Vec<Leg> {
    let side = (n as f64).sqrt().ceil() as usize;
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

/// One drone flying `length` metres east at 10 m altitude.
pub fn move_east(length: f64) -> Leg {
    Leg {
        drone: 0,
        slot: 0,
        from: Point::new(0.0, 0.0, 10.0),
        to: Point::new(length, 0.0, 10.0),
    }
}
