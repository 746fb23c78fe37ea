//! `--placement translate` on the paper's twelve cases and on generated formations: for capt and
//! min-total, the formation where it is and translated, D_T, the sum of squares and E flown
//! (step reference, the nonlinear model and the LQR-I); the tables of docs/PLACEMENT.md.
//!
//! Run: `cargo run --release -p regroup-metrics --example placement_study`

use regroup_core::generate::{GenerateOptions, Shape, generate};
use regroup_mission::simulate;
use regroup_plan::placement::translate;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::SimParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = SimParams::default();
    let mut scenarios: Vec<regroup_core::Scenario> = Vec::new();
    for swarm in 1..=6 {
        for case in 1..=2 {
            scenarios.push(regroup_core::load(&format!("paper-s{swarm}-c{case}"))?);
        }
    }
    for (shape, drones, fail) in [
        (Shape::Grid, 100, 0.1),
        (Shape::Ring, 40, 0.2),
        (Shape::Random, 30, 0.3),
    ] {
        let spec = generate(&GenerateOptions {
            shape,
            drones,
            spacing: 3.0,
            fail_fraction: fail,
            seed: 1,
        })?;
        scenarios.push(regroup_core::Scenario::from_spec(
            spec,
            "generated",
            "generated",
        )?);
    }
    println!(
        "| scenario | planner | translation (m) | D_T fixed -> placed (m) | sum of squares fixed -> \
         placed (m^2) | E flown fixed -> placed (J) | placement |"
    );
    println!("| --- | --- | --- | ---: | ---: | ---: | --- |");
    for scenario in &scenarios {
        for kind in [PlannerKind::Capt, PlannerKind::MinTotal] {
            let fixed = kind.with_defaults().plan(scenario, FillPolicy::First)?;
            let placed = translate(scenario, kind, FillPolicy::First)?;
            let moved = kind
                .with_defaults()
                .plan(&placed.scenario, FillPolicy::First)?;
            let e = |s: &regroup_core::Scenario, p: &regroup_plan::Plan| {
                simulate(s, p, &params).map(|t| regroup_metrics::energy(&t))
            };
            let t = placed.translation;
            println!(
                "| {} | {kind} | ({:.2}, {:.2}) | {:.2} -> {:.2} | {:.1} -> {:.1} | {:.3} -> {:.3} | {} |",
                scenario.name(),
                t.x,
                t.y,
                fixed.total_distance,
                moved.total_distance,
                fixed.sum_squared_distance,
                moved.sum_squared_distance,
                e(scenario, &fixed)?,
                e(&placed.scenario, &moved)?,
                if placed.global {
                    "joint optimum"
                } else {
                    "local (alternation)"
                }
            );
        }
    }
    Ok(())
}
