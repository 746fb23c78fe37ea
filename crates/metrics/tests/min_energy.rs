//! min-energy flown through the model: on the paper's twelve cases its E (Eq. 12, step
//! reference, the nonlinear model and the LQR-I) is at most every other planner's, within the
//! energy table's stated error. The flights are independent of the table: each plan is flown
//! whole, as `regroup simulate` flies it, and E is read from the trace.

use regroup_mission::simulate;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::SimParams;

#[test]
fn min_energy_uses_no_more_energy_than_any_planner_on_the_paper_cases() {
    let params = SimParams::default();
    let mut strictly_best = 0;
    let mut compared = 0;
    for swarm in 1..=6 {
        for case in 1..=2 {
            let name = format!("paper-s{swarm}-c{case}");
            let scenario = regroup_core::load(&name).unwrap();
            let flown = |kind: PlannerKind| {
                let plan = kind
                    .with_defaults()
                    .plan(&scenario, FillPolicy::First)
                    .ok()?;
                let trace = simulate(&scenario, &plan, &params).unwrap();
                assert!(trace.settled, "{name} {kind}");
                Some((plan, regroup_metrics::energy(&trace)))
            };
            let (plan, least) = flown(PlannerKind::MinEnergy).unwrap();
            let error = plan.energy().unwrap().table_relative_error;
            assert!(error < 0.02, "{name}: table error {error}");
            let mut best_of_others = f64::INFINITY;
            for &kind in PlannerKind::ALL {
                if kind == PlannerKind::MinEnergy {
                    continue;
                }
                let Some((_, e)) = flown(kind) else { continue };
                compared += 1;
                // The table is within `error` of each move flown: the two plans' flown E can
                // differ from their table E by that fraction of each.
                assert!(
                    least <= e + error * (least + e),
                    "{name}: min-energy flew {least} J, {kind} {e} J"
                );
                best_of_others = best_of_others.min(e);
            }
            if least < best_of_others * (1.0 - 1e-9) {
                strictly_best += 1;
            }
        }
    }
    assert!(compared >= 60, "{compared}");
    // Not a bound but what the flights show: on most cases some other planner's plan is not
    // the least energy one (the distance-optimal ones come close).
    eprintln!("min-energy strictly least E on {strictly_best} of 12 cases");
}

/// Under the synchronized reference (1 m/s): min-energy plans for the least duration any plan
/// can have (min-max's bottleneck). Flown, its plan's longest move is min-max's, so its flight
/// takes as long, and its E is at most min-max's, capt's when capt's D_M is the same, and the
/// table's prediction, within the table's error; planners with a longer D_M fly slower and may
/// use less (which the planner's own description says).
#[test]
fn synchronized_min_energy_uses_no_more_energy_than_the_quickest_plans() {
    use regroup_sim::ReferenceKind;
    let params = SimParams {
        reference: ReferenceKind::Synchronized { max_speed: 1.0 },
        ..SimParams::default()
    };
    let planner = regroup_plan::MinEnergy::for_model(params);
    let mut compared = 0;
    for swarm in 1..=6 {
        for case in 1..=2 {
            let name = format!("paper-s{swarm}-c{case}");
            let scenario = regroup_core::load(&name).unwrap();
            let plan = planner.plan(&scenario, FillPolicy::First).unwrap();
            let energy = plan.energy().unwrap();
            let trace = simulate(&scenario, &plan, &params).unwrap();
            assert!(trace.settled, "{name}");
            let least = regroup_metrics::energy(&trace);
            let error = energy.table_relative_error;
            assert!(error < 0.02, "{name}: table error {error}");
            assert!(
                (least - energy.planned_energy_j).abs() <= (error + 0.01) * least + 1e-6,
                "{name}: flown {least} J, table {} J",
                energy.planned_energy_j
            );
            for kind in [
                PlannerKind::MinMax,
                PlannerKind::Capt,
                PlannerKind::MinTotal,
            ] {
                let other = kind
                    .with_defaults()
                    .plan(&scenario, FillPolicy::First)
                    .unwrap();
                assert!(
                    other.max_distance >= plan.max_distance - 1e-9,
                    "{name} {kind}"
                );
                if other.max_distance > plan.max_distance + 1e-9 {
                    continue;
                }
                let e = regroup_metrics::energy(&simulate(&scenario, &other, &params).unwrap());
                compared += 1;
                assert!(
                    least <= e + error * (least + e) + 1e-6,
                    "{name}: min-energy flew {least} J, {kind} {e} J"
                );
            }
        }
    }
    assert!(compared >= 12, "{compared}");
}
