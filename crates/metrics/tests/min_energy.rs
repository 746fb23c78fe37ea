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

/// Out of the horizontal plane (generated spheres and cubic lattices, 20 % failed), where
/// min-energy flies every pair's move instead of looking it up: each plan flown whole, its E
/// read from the trace. min-energy's E is at most every other planner's, to within each swarm's
/// tail (a pair's move is charged until it settles, a swarm's until its slowest drone does:
/// `TAIL`), and its planned E is within that tail of its own flight.
#[test]
fn out_of_the_plane_min_energy_uses_no_more_energy_than_any_planner() {
    use regroup_core::generate::{GenerateOptions, Shape, generate_scenario};
    let params = SimParams::default();
    let mut compared = 0;
    let mut worst_excess = f64::NEG_INFINITY;
    let mut worst_tail = 0.0_f64;
    let mut strictly_least = 0;
    for (shape, drones) in [
        (Shape::Sphere, 24),
        (Shape::Sphere, 40),
        (Shape::Lattice, 27),
        (Shape::Lattice, 48),
    ] {
        for seed in 1..=3 {
            let scenario = generate_scenario(&GenerateOptions {
                shape,
                drones,
                spacing: 3.0,
                fail_fraction: 0.2,
                seed,
            })
            .unwrap();
            let name = format!("{shape:?} {drones} seed {seed}");
            let flown = |plan: &regroup_plan::Plan| {
                let trace = simulate(&scenario, plan, &params).unwrap();
                assert!(trace.settled, "{name}");
                regroup_metrics::energy(&trace)
            };
            let plan = PlannerKind::MinEnergy
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .unwrap();
            let energy = plan.energy().unwrap();
            assert!(energy.flown_moves.is_some(), "{name}");
            let least = flown(&plan);
            worst_tail = worst_tail.max((least - energy.planned_energy_j).abs() / least);
            // (The paper's searches, doa and toa, are left out: at 20 to 40 survivors they
            // spend seconds on each formation, mostly to stop at their node budget.)
            let others = [
                PlannerKind::Capt,
                PlannerKind::MinTotal,
                PlannerKind::MinMax,
                PlannerKind::Tps,
            ];
            for kind in others {
                // (TPS's plans can leave a slot empty; a plan that is not valid is not flown.)
                let Ok(other) = kind.with_defaults().plan(&scenario, FillPolicy::First) else {
                    continue;
                };
                if !other.valid() {
                    continue;
                }
                let e = flown(&other);
                compared += 1;
                worst_excess = worst_excess.max((least - e) / e);
                assert!(
                    least <= e + TAIL * (least + e),
                    "{name}: min-energy flew {least} J, {kind} {e} J"
                );
                strictly_least += usize::from(least < e * (1.0 - 1e-9));
            }
        }
    }
    assert!(worst_tail <= TAIL, "planned and flown E {worst_tail} apart");
    assert!(compared >= 40, "{compared}");
    // What the flights show (measured 2026-12-18: 47 plans compared, min-energy's E above
    // none by more than 1e-14 of it, strictly below 36 of them; tails up to 3.3 %).
    eprintln!(
        "compared {compared}, strictly least {strictly_least}, worst excess {worst_excess:e}, \
         worst tail {worst_tail:e}"
    );
}

/// How far a plan's planned E (each pair's move charged until it settles) and its flown E (each
/// drone charged until the whole swarm settles) may be apart, a fraction: measured up to 3.3 %
/// on the generated spheres and lattices of the test above.
const TAIL: f64 = 0.05;
