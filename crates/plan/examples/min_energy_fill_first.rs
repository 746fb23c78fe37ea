//! How much energy min-energy saves where survivors close ranks: on fill-first grids (4 m
//! apart, 10 % failed, slots 1..N filled), each exact planner's E from min-energy's energy table,
//! how many drones move, and the longest move.
//!
//! Why: on the 1,000 small random cases of docs/ENERGY.md capt's E is within 8.1 % of
//! min-energy's, but there a failure leaves few holes. On a fill-first formation min-energy
//! leaves most survivors where they are and flies a few far (past the tracking error's clamp a
//! move's E hardly grows with its length: docs/ENERGY.md), where capt shifts whole rows a slot
//! each.
//!
//! Run: `cargo run --release -p regroup-plan --example min_energy_fill_first -- 300 1000 3000 10000`
//! (grid sizes; `regroup generate grid --n N --spacing 4 --fail-fraction 0.1`, seed 1).

use regroup_core::generate::{GenerateOptions, Shape, generate};
use regroup_plan::{Capt, FillPolicy, MinEnergy, MinMax, MinTotal, Planner, Problem};
use regroup_sim::SimParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes: Vec<usize> = std::env::args()
        .skip(1)
        .map(|s| s.parse())
        .collect::<Result<_, _>>()?;
    let sizes = if sizes.is_empty() {
        vec![300, 1000, 3000]
    } else {
        sizes
    };
    println!(
        "| grid | survivors | planner | E, table (J) | E / min-energy's | drones moving | \
         longest move (m) | planning (s) |"
    );
    println!("| ---: | ---: | --- | ---: | ---: | ---: | ---: | ---: |");
    let planners: [(&str, Box<dyn Planner>); 4] = [
        ("min-energy", Box::new(MinEnergy::default())),
        ("capt", Box::new(Capt)),
        ("min-total", Box::new(MinTotal)),
        ("min-max", Box::new(MinMax)),
    ];
    for n in sizes {
        let spec = generate(&GenerateOptions {
            shape: Shape::Grid,
            drones: n,
            spacing: 4.0,
            fail_fraction: 0.1,
            seed: 1,
        })?;
        let scenario = regroup_core::Scenario::from_spec(spec, "grid", "grid")?;
        let problem = Problem::new(&scenario, FillPolicy::First);
        let table = regroup_plan::min_energy::table_for(
            &SimParams::default(),
            regroup_plan::min_energy::longest_move(&problem),
        )?;
        let mut least = None;
        for (name, planner) in &planners {
            let started = std::time::Instant::now();
            let column_of = planner.solve(&problem)?.column_of;
            let seconds = started.elapsed().as_secs_f64();
            let moves: Vec<_> = column_of
                .iter()
                .enumerate()
                .map(|(r, &c)| problem.targets[c] - problem.starts[r])
                .collect();
            let energy: f64 = moves.iter().map(|&d| table.energy(d)).sum();
            let least = *least.get_or_insert(energy);
            let moving = moves.iter().filter(|d| d.norm() > 1e-3).count();
            let longest = moves.iter().map(|d| d.norm()).fold(0.0, f64::max);
            println!(
                "| {n} | {} | {name} | {energy:.1} | {:.2} | {moving} | {longest:.1} | {seconds:.2} |",
                problem.rows(),
                energy / least
            );
        }
    }
    Ok(())
}
