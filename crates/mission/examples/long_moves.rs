//! One drone moving 1, 10, 25, 100 and 1,000 m from hover, with the step and the synchronized
//! reference, through the nonlinear model and the LQR-I with the default limits (thrust-to-weight
//! 2, tracking error clamped to 12 m): settling time, D_T flown / planned, peak speed and the
//! rotor thrust range, as a Markdown table (docs/FLIGHT.md).
//!
//! Run: `cargo run --release -p regroup-mission --example long_moves`

use regroup_core::Point;
use regroup_sim::{Leg, ReferenceKind, SimParams, simulate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    println!(
        "| move | reference | settled at | D_T flown / planned | peak speed | rotor thrust / hover, min-max |"
    );
    println!("| ---: | --- | ---: | ---: | ---: | ---: |");
    for length in [1.0, 10.0, 25.0, 100.0, 1000.0] {
        for reference in [ReferenceKind::Step, ReferenceKind::synchronized()] {
            let params = SimParams {
                reference,
                time_limit_s: 3000.0,
                sample_rate_hz: 10.0,
                ..SimParams::default()
            };
            let leg = Leg {
                drone: 0,
                slot: 0,
                from: Point::new(0.0, 0.0, 10.0),
                to: Point::new(length, 0.0, 10.0),
            };
            let trace = simulate(&[leg], &params)?;
            let d = &trace.drones[0];
            let flown: f64 = d.position.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
            let speed = d.velocity.iter().map(|v| v.norm()).fold(0.0, f64::max);
            let hover = params.quad.hover_thrust() / 4.0;
            let (low, high) = d
                .thrusts
                .iter()
                .flatten()
                .fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| {
                    (lo.min(*t), hi.max(*t))
                });
            println!(
                "| {length} m | {} | {} | {:.4} | {speed:.2} m/s | {:.2}-{:.2} |",
                reference.name(),
                trace
                    .settle_time_s
                    .map_or("not settled".to_owned(), |t| format!("{t:.1} s")),
                flown / length,
                low / hover,
                high / hover,
            );
        }
    }
    Ok(())
}
