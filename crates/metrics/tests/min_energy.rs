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
