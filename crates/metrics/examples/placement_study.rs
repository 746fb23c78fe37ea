//! `--placement translate` and `--placement free` on the paper's twelve cases and on generated
//! formations: for capt, min-total and min-energy, the formation where it is, translated, free
//! (moved and turned) and free with `--scale-range 0.8,1.25`, for min-max too; D_T (D_M for
//! min-max) and E flown (step reference, the nonlinear model and the LQR-I) of each; the tables
//! of docs/PLACEMENT.md.
//!
//! Run: `cargo run --release -p regroup-metrics --example placement_study`

use regroup_core::generate::{GenerateOptions, Shape, generate};
use regroup_mission::simulate;
use regroup_plan::placement::{Placement, ScaleRange, place};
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
    let placements = [
        (Placement::Fixed, ScaleRange::default()),
        (Placement::Translate, ScaleRange::default()),
        (Placement::Free, ScaleRange::default()),
        (
            Placement::Free,
            ScaleRange {
                low: 0.8,
                high: 1.25,
            },
        ),
    ];
    // One placement of a scenario's formation for a planner, planned and flown: the plan, the
    // similarity and E.
    let fly = |scenario: &regroup_core::Scenario,
               kind: PlannerKind,
               (placement, scales): (Placement, ScaleRange)|
     -> Result<
        (regroup_plan::Plan, regroup_plan::Similarity, f64),
        Box<dyn std::error::Error>,
    > {
        let placed = place(scenario, kind, FillPolicy::First, placement, scales)?;
        let plan = kind
            .with_defaults()
            .plan(&placed.scenario, FillPolicy::First)?;
        let trajectory = simulate(&placed.scenario, &plan, &params)?;
        Ok((
            plan,
            placed.similarity,
            regroup_metrics::energy(&trajectory),
        ))
    };
    println!(
        "| scenario | planner | D_T (m): fixed / translate / free / free 0.8-1.25 | E flown (J): \
         fixed / translate / free / free 0.8-1.25 | free 0.8-1.25: turn (deg), scale |"
    );
    println!("| --- | --- | ---: | ---: | --- |");
    for scenario in &scenarios {
        for kind in [
            PlannerKind::Capt,
            PlannerKind::MinTotal,
            PlannerKind::MinEnergy,
        ] {
            let (mut distances, mut energies, mut last) = (Vec::new(), Vec::new(), None);
            for chosen in placements {
                let (plan, similarity, energy) = fly(scenario, kind, chosen)?;
                distances.push(format!("{:.2}", plan.total_distance));
                energies.push(format!("{energy:.3}"));
                last = Some(similarity);
            }
            let last = last.expect("four placements");
            println!(
                "| {} | {kind} | {} | {} | {:.1}, {:.3} |",
                scenario.name(),
                distances.join(" / "),
                energies.join(" / "),
                last.rotation_rad.to_degrees() + 0.0,
                last.scale
            );
        }
    }
    println!();
    println!(
        "| scenario | min-max D_M (m): fixed / translate / free / free 0.8-1.25 | E flown (J): \
         fixed / translate / free / free 0.8-1.25 |"
    );
    println!("| --- | ---: | ---: |");
    for scenario in &scenarios {
        let kind = PlannerKind::MinMax;
        let (mut longest, mut energies) = (Vec::new(), Vec::new());
        for chosen in placements {
            let (plan, _, energy) = fly(scenario, kind, chosen)?;
            longest.push(format!("{:.2}", plan.max_distance));
            energies.push(format!("{energy:.3}"));
        }
        println!(
            "| {} | {} | {} |",
            scenario.name(),
            longest.join(" / "),
            energies.join(" / ")
        );
    }
    Ok(())
}
