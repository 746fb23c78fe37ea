//! Why min-energy has no table for moves out of the horizontal plane (docs/ENERGY.md, "Not
//! yet"): E of one drone's move by its length and its elevation (its angle above the
//! horizontal), every 5 degrees, heading east, flown with the default model and the LQR-I under
//! the paper's step reference and under the synchronized one (one duration for every move).
//! Each move is flown on its own, so each value is the model's, not a table's. Last, the
//! measured error of an energy table with an elevation every 5 degrees (step reference).
//!
//! `cargo run --release -p regroup-sim --example energy_climbs [-- DURATION_S]` (the
//! synchronized reference's duration, default 30 s).

use regroup_core::Point;
use regroup_sim::energy::{EnergyGrid, EnergyTable};
use regroup_sim::{Leg, ReferenceKind, SimParams, simulate};

const LENGTHS_M: [f64; 6] = [1.0, 4.0, 8.0, 12.0, 16.0, 24.0];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let duration_s: f64 = match std::env::args().nth(1) {
        Some(s) => s
            .parse()
            .map_err(|_| format!("DURATION_S: not a number: {s}"))?,
        None => 30.0,
    };
    let elevations: Vec<i32> = (-18..=18).map(|k| k * 5).collect();
    let step = SimParams {
        reference: ReferenceKind::Step,
        sample_rate_hz: 10.0,
        ..SimParams::default()
    };
    for (title, params) in [
        ("step reference".to_owned(), step),
        (
            format!("synchronized reference, every move in {duration_s} s"),
            step,
        ),
    ] {
        let synchronized = title.starts_with("synchronized");
        println!("\nE (J) by elevation (deg), {title}:\n");
        print!("| elevation |");
        for l in LENGTHS_M {
            print!(" {l} m |");
        }
        println!("\n| ---: |{}", " ---: |".repeat(LENGTHS_M.len()));
        for &e in &elevations {
            print!("| {e} |");
            for length in LENGTHS_M {
                let angle = f64::from(e).to_radians();
                let from = Point::new(0.0, 0.0, 100.0);
                let leg = Leg {
                    drone: 0,
                    slot: 0,
                    from,
                    to: from + Point::new(angle.cos(), 0.0, angle.sin()) * length,
                };
                let params = if synchronized {
                    // The peak speed that makes this move last `duration_s`.
                    SimParams {
                        reference: ReferenceKind::Synchronized {
                            max_speed: regroup_sim::reference::MIN_JERK_PEAK_RATE * length
                                / duration_s,
                        },
                        time_limit_s: 600.0 + duration_s,
                        ..params
                    }
                } else {
                    params
                };
                let trace = simulate(&[leg], &params)?;
                let energy = trace.drones[0].energy.last().copied().unwrap_or(f64::NAN);
                print!(" {energy:.4} |");
            }
            println!();
        }
    }
    let grid = EnergyGrid {
        lengths: vec![1.0, 4.0, 8.0, 12.0, 16.0, 19.0, 24.0, 32.0],
        azimuths: vec![0.0, std::f64::consts::FRAC_PI_2],
        elevations: elevations
            .iter()
            .map(|&e| f64::from(e).to_radians())
            .collect(),
    };
    let table = EnergyTable::fly(&step, grid)?;
    println!(
        "\nA step-reference table, elevations every 5 degrees, lengths 1 to 32 m, two headings: \
         largest relative error at its validation moves {:.1} % (the move {:.2?} m)",
        100.0 * table.relative_error(),
        table.worst_move().as_slice()
    );
    Ok(())
}
