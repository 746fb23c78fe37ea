//! One drone stepping 2 sqrt 2 m diagonally from hover, with the paper's LQR-I: its peak kinetic
//! energy, path length, settling time and energy above hover. The figures the paper's reading
//! predicts are KE = 0.4427 J and a nearly straight path of 2.832 m.
//!
//! Run: `cargo run --release -p regroup-sim --example diagonal_step`

use regroup_core::Point;
use regroup_sim::{Controller, Leg, LqrWeights, QuadParams, SimParams, simulate};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let leg = Leg {
        drone: 1,
        slot: 0,
        from: Point::new(2.0, 2.0, 10.0),
        to: Point::new(0.0, 0.0, 10.0),
    };
    let controller = Controller::design(&QuadParams::default(), &LqrWeights::default())?;
    println!(
        "Riccati residual {:.3e}, slowest closed-loop pole {:.4} 1/s",
        controller.care.residual, controller.care.max_closed_loop_real
    );
    let trace = simulate(&[leg], &SimParams::default())?;
    let d = &trace.drones[0];
    let ke = d
        .velocity
        .iter()
        .map(|v| 0.5 * trace.mass * v.norm_squared())
        .fold(0.0, f64::max);
    let length: f64 = d.position.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
    println!("peak KE          {ke:.4} J");
    println!("path length      {length:.4} m");
    println!("settled at       {:?} s", trace.settle_time_s);
    println!(
        "energy above hover {:.4} J (k_P = 1)",
        d.energy.last().unwrap()
    );
    Ok(())
}
