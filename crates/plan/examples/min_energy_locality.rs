//! Why min-energy has no sparse path: on fill-first grids, at min-energy's optimal dual prices,
//! how many pairs a lower bound on E by distance alone could not rule out (what the sparse
//! solver's certificate needs to be small), and how far down each drone's list of nearest slots
//! its optimal slot is.
//!
//! The bound: the least E over 64 headings at each distance (a quarter-metre table), made
//! non-decreasing from the far end. Sampling headings can only put the bound above the true
//! least, so the count of pairs it cannot rule out is, if anything, too low.
//!
//! Run: `cargo run --release -p regroup-plan --example min_energy_locality -- 300 1000 3000`
//! (grid sizes; `regroup generate grid --n N --spacing 4 --fail-fraction 0.1`, seed 1).

use regroup_core::Point;
use regroup_core::generate::{GenerateOptions, Shape, generate};
use regroup_plan::{FillPolicy, Problem};
use regroup_sim::SimParams;
use regroup_sim::energy::{EnergyGrid, EnergyTable};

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
        "| grid | survivors | pairs not ruled out, per row (max) | longest optimal move (m) | \
         farthest rank of an optimal slot among a drone's nearest |"
    );
    println!("| ---: | ---: | ---: | ---: | ---: |");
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
        let (rows, columns) = (problem.rows(), problem.columns());
        let distance = |r: usize, c: usize| (problem.targets[c] - problem.starts[r]).norm();
        let longest = (0..rows)
            .flat_map(|r| (0..columns).map(move |c| (r, c)))
            .map(|(r, c)| distance(r, c))
            .fold(0.0, f64::max);
        let params = SimParams::default();
        let table = EnergyTable::fly(&params, EnergyGrid::horizontal(&params, longest))?;
        let matrix: Vec<f64> = (0..rows * columns)
            .map(|k| table.energy(problem.targets[k % columns] - problem.starts[k / columns]))
            .collect();
        let solved = regroup_plan::lsap::solve(rows, columns, |r, c| matrix[r * columns + c])
            .map_err(|_| "infeasible")?;
        const STEP: f64 = 0.25;
        let steps = (longest / STEP) as usize + 2;
        let mut bound: Vec<f64> = (0..steps)
            .map(|i| {
                let d = i as f64 * STEP;
                (0..64)
                    .map(|k| {
                        let h = f64::from(k) * std::f64::consts::TAU / 64.0;
                        table.energy(Point::new(d * h.cos(), d * h.sin(), 0.0))
                    })
                    .fold(f64::INFINITY, f64::min)
            })
            .collect();
        for i in (0..steps - 1).rev() {
            bound[i] = bound[i].min(bound[i + 1]);
        }
        let bound_at = |d: f64| bound[((d / STEP).floor() as usize).min(steps - 1)];
        let (mut open, mut open_max, mut longest_move, mut rank_max) = (0, 0, 0.0_f64, 0);
        for r in 0..rows {
            let here = (0..columns)
                .filter(|&c| {
                    bound_at(distance(r, c)) - solved.row_price[r] - solved.column_price[c] < -1e-9
                })
                .count();
            open += here;
            open_max = open_max.max(here);
            let d = distance(r, solved.column_of[r]);
            longest_move = longest_move.max(d);
            rank_max = rank_max.max((0..columns).filter(|&c| distance(r, c) < d).count());
        }
        println!(
            "| {n} | {rows} | {:.1} ({open_max}) | {longest_move:.1} | {rank_max} of {columns} |",
            open as f64 / rows as f64
        );
    }
    Ok(())
}
