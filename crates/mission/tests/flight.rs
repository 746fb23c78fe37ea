//! Flights from plans, through the mission layer's `simulate` (the simulator itself takes legs).

use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::{ReferenceKind, SimParams};

use regroup_mission::simulate;

#[test]
fn synchronized_reference_also_settles() {
    let scenario = regroup_core::load("paper-s1-c2").unwrap();
    let plan = PlannerKind::Capt
        .with_defaults()
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    let params = SimParams {
        reference: ReferenceKind::synchronized(),
        ..SimParams::default()
    };
    let trace = simulate(&scenario, &plan, &params).unwrap();
    assert!(trace.settled);
    for d in &trace.drones {
        let end = d.position.last().unwrap();
        assert!((end - d.target).norm() <= 0.01);
    }
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let scenario = regroup_core::load("paper-s6-c2").unwrap();
    let plan = PlannerKind::Toa
        .with_defaults()
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| simulate(&scenario, &plan, &SimParams::default()).unwrap())
    };
    assert_eq!(run(1), run(2));
}
