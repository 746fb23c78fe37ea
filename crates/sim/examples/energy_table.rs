//! The energy table of the min-energy planner, flown with the default model: how long it takes,
//! its measured error, and E of a few moves by length and heading (the figures quoted in
//! `regroup_sim::energy`'s documentation and docs/ENERGY.md).
//!
//! `cargo run --release -p regroup-sim --example energy_table`

use regroup_core::Point;
use regroup_sim::SimParams;
use regroup_sim::energy::{EnergyGrid, EnergyTable};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = SimParams::default();
    let grid = EnergyGrid::horizontal(&params, 48.0);
    let moves = grid.lengths.len() * grid.azimuths.len();
    let started = std::time::Instant::now();
    let table = EnergyTable::fly(&params, grid)?;
    println!(
        "horizontal table: {moves} moves flown and validated in {:.2} s, longest {:.1} m, \
         largest relative error {:.3} % (the move {:.3?} m)",
        started.elapsed().as_secs_f64(),
        table.longest(),
        100.0 * table.relative_error(),
        table.worst_move().as_slice()
    );
    let headings = [
        ("east", Point::new(1.0, 0.0, 0.0)),
        ("north-east", Point::new(1.0, 1.0, 0.0).normalize()),
        ("north", Point::new(0.0, 1.0, 0.0)),
        ("north-west", Point::new(-1.0, 1.0, 0.0).normalize()),
    ];
    print!("\n| L (m) |");
    for (name, _) in &headings {
        print!(" {name} |");
    }
    println!();
    println!("|{}", " ---: |".repeat(headings.len() + 1));
    for length in [0.1, 0.5, 1.0, 2.0, 4.0, 8.0, 12.0, 16.0, 24.0, 48.0] {
        print!("| {length} |");
        for (_, d) in &headings {
            print!(" {:.4} |", table.energy(d * length));
        }
        println!();
    }
    Ok(())
}
