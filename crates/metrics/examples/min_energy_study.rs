//! min-energy against every other planner, each plan flown through the model (step reference):
//! the paper's twelve cases (E of every planner, the paper's TOA beside min-energy), then
//! seeded random cases (`generate random`, 6 to 20 slots 3 m apart, 10 to 30 % failed, slots 1..N
//! filled): per planner the median and largest ratio of its E to min-energy's, and how often
//! min-energy is strictly least; the largest excess of min-energy over the least other E, if any.
//!
//! Run: `cargo run --release -p regroup-metrics --example min_energy_study -- [CASES]`
//! (default 1000); the tables in docs/ENERGY.md come from it.

use rayon::prelude::*;
use regroup_core::generate::{GenerateOptions, Shape, generate};
use regroup_mission::simulate;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::SimParams;

/// E flown of each planner on `scenario` (None where the planner gives no plan).
fn energies(scenario: &regroup_core::Scenario, params: &SimParams) -> Vec<Option<f64>> {
    PlannerKind::ALL
        .iter()
        .map(|&kind| {
            // doa and toa find no chain on some cases (line of sight), tps leaves two drones on
            // one slot on others: those planners have no E there.
            let plan = kind
                .with_defaults()
                .plan(scenario, FillPolicy::First)
                .ok()?;
            let trace = simulate(scenario, &plan, params).ok()?;
            trace.settled.then(|| regroup_metrics::energy(&trace))
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let cases: u64 = std::env::args()
        .nth(1)
        .map(|a| a.parse())
        .transpose()?
        .unwrap_or(1000);
    let params = SimParams::default();
    let me = PlannerKind::ALL
        .iter()
        .position(|&k| k == PlannerKind::MinEnergy)
        .unwrap();
    let table = regroup_plan::min_energy::table_for(&params, 48.0)?;
    println!(
        "energy table: largest relative error {:.3} % on its validation moves\n",
        100.0 * table.relative_error()
    );

    print!("| case |");
    for k in PlannerKind::ALL {
        print!(" {k} |");
    }
    println!("\n|{}", " --- |".repeat(PlannerKind::ALL.len() + 1));
    for swarm in 1..=6 {
        for case in 1..=2 {
            let name = format!("paper-s{swarm}-c{case}");
            let scenario = regroup_core::load(&name)?;
            let e = energies(&scenario, &params);
            print!("| {name} |");
            for x in &e {
                match x {
                    Some(x) => print!(" {x:.4} J |"),
                    None => print!(" - |"),
                }
            }
            println!();
        }
    }

    let started = std::time::Instant::now();
    let results: Vec<Vec<Option<f64>>> = (0..cases)
        .into_par_iter()
        .map(|seed| {
            let drones = 6 + (seed % 15) as usize;
            let spec = generate(&GenerateOptions {
                shape: Shape::Random,
                drones,
                spacing: 3.0,
                fail_fraction: 0.1 + 0.2 * ((seed / 15) % 3) as f64 / 2.0,
                seed,
            })
            .expect("generate");
            let scenario =
                regroup_core::Scenario::from_spec(spec, "generated", "random").expect("scenario");
            energies(&scenario, &params)
        })
        .collect();
    println!(
        "\n{cases} random cases flown in {:.0} s\n",
        started.elapsed().as_secs_f64()
    );
    println!("| planner | cases | median E / min-energy's | largest | min-energy strictly less |");
    println!("| --- | ---: | ---: | ---: | ---: |");
    let mut excess: f64 = 0.0;
    let mut strictly_least = 0;
    for r in &results {
        let least_other = r
            .iter()
            .enumerate()
            .filter(|&(k, _)| k != me)
            .filter_map(|(_, e)| *e)
            .fold(f64::INFINITY, f64::min);
        if let Some(m) = r[me] {
            excess = excess.max((m - least_other) / least_other);
            if m < least_other * (1.0 - 1e-9) {
                strictly_least += 1;
            }
        }
    }
    for (k, kind) in PlannerKind::ALL.iter().enumerate() {
        if k == me {
            continue;
        }
        // Cases where somebody moves (where nobody does, every E is 0).
        let mut ratios: Vec<f64> = results
            .iter()
            .filter_map(|r| Some(r[k]? / r[me]?))
            .filter(|x| x.is_finite())
            .collect();
        ratios.sort_by(f64::total_cmp);
        let less = results
            .iter()
            .filter(|r| matches!((r[k], r[me]), (Some(o), Some(m)) if m < o * (1.0 - 1e-9)))
            .count();
        if ratios.is_empty() {
            continue;
        }
        println!(
            "| {kind} | {} | {:.4} | {:.4} | {less} |",
            ratios.len(),
            ratios[ratios.len() / 2],
            ratios[ratios.len() - 1]
        );
    }
    println!(
        "\nmin-energy strictly least of all planners on {strictly_least} of {cases} cases; its \
         largest excess over the least other planner's E: {:+.3} %",
        100.0 * excess
    );
    Ok(())
}
