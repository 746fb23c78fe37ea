//! Issue 19: the supervisor flies `--safe`'s staged repairs (delays, layers) stage by stage,
//! each stage begun once the drones are at rest, and repairs again at a replan.

use regroup_core::{Scenario, ScenarioSpec, spec::FailureEventSpec};
use regroup_metrics::evaluate;
use regroup_mission::{MissionEnd, SimWorld, Supervisor};
use regroup_plan::{PlannerKind, RepairKind};
use regroup_sim::{Controller, ReferenceKind, SimParams};

/// Slots 1 and 2 are 1.3 m apart; survivors 1 and 2 start 0.9 m above and below their midpoint,
/// so that no single synchronized move and no order of two waves keeps them 1.25 m apart:
/// capt's plan needs a layer (regroup-plan's safe.rs proves the geometry). Drone 3 failed far
/// away; drone 4 sits on slot 4 away from both.
fn layered_scenario(events: Vec<FailureEventSpec>) -> Scenario {
    let mut spec = ScenarioSpec::from_slots(
        vec![
            vec![0.0, 0.0],
            vec![1.3, 0.0],
            vec![20.0, 20.0],
            vec![8.0, 0.0],
        ],
        vec![3],
        Some(vec![
            vec![0.65, 0.9],
            vec![0.65, -0.9],
            vec![20.0, 20.0],
            vec![8.0, 0.0],
        ]),
    );
    spec.safety.drone_radius = 0.5;
    spec.failure.events = events;
    Scenario::from_spec(spec, "test", "layered").unwrap()
}

fn params() -> SimParams {
    SimParams {
        reference: ReferenceKind::synchronized(),
        time_limit_s: 300.0,
        ..SimParams::default()
    }
}

fn controller() -> Controller {
    let params = params();
    Controller::design(&params.quad, &params.weights).unwrap()
}

/// Flies `scenario` under the supervisor with capt made safe: its log and trace.
fn fly_safe(
    scenario: &Scenario,
    params: &SimParams,
    controller: &Controller,
) -> (regroup_mission::MissionLog, regroup_sim::Trace) {
    let supervisor = Supervisor {
        safe: true,
        ..Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference)
    };
    let mut world = SimWorld::new(scenario, params, controller);
    let log = supervisor.run(scenario, &mut world).unwrap();
    (log, world.finish().unwrap())
}

#[test]
fn a_layered_repair_is_flown_in_its_three_stages_and_keeps_apart() {
    let scenario = layered_scenario(Vec::new());
    let (params, controller) = (params(), controller());
    let (log, trace) = fly_safe(&scenario, &params, &controller);
    let plan = &log.decisions[0].plan;
    assert_eq!(
        RepairKind::of(plan, log.decisions[0].repair.as_deref()),
        Some(RepairKind::Layers)
    );
    assert!(matches!(log.end, MissionEnd::Arrived(_)));
    assert!(trace.settled);
    // One phase per stage, each begun after the one before had come to rest.
    assert_eq!(trace.phases.len(), 3);
    let staging = plan.staging.as_ref().unwrap();
    for (phase, stage) in trace.phases.iter().zip(&staging.stages) {
        assert_eq!(phase.legs.len(), stage.len());
        for (leg, s) in phase.legs.iter().zip(stage) {
            assert_eq!((leg.drone, leg.from, leg.to), (s.drone, s.from, s.to));
        }
    }
    let lifted = staging.lifts[0];
    let climb_end = trace.phases[1].start_s;
    let k = trace.times.iter().position(|&t| t >= climb_end).unwrap();
    let drone = trace
        .drones
        .iter()
        .find(|d| d.drone == lifted.drone)
        .unwrap();
    // At the second stage's start the lifted drone is at its layer (at rest within 1 cm).
    assert!((drone.position[k].z - lifted.altitude).abs() < 0.02);
    // The same flight by the fast path is the same trace.
    let fast = regroup_mission::simulate_with(&scenario, plan, &params, &controller).unwrap();
    assert_eq!(fast.times, trace.times);
    let flown = evaluate(plan, &trace, None).min_separation.unwrap();
    assert!(flown.distance > 1.0, "{flown:?}");
    // The layer kept the pair apart: closest in flight near the 1.3 m of the slots.
    assert!(flown.distance > 1.2, "{flown:?}");
}

#[test]
fn a_failure_during_a_staged_plan_replans_from_where_the_drones_are() {
    // Drone 4 fails while the lifted drone climbs: the replan (2 survivors, same slots 1 and 2)
    // is made safe again from the drones' positions in mid-climb.
    let scenario = layered_scenario(vec![FailureEventSpec {
        time: 2.0,
        drones: vec![4],
    }]);
    let (params, controller) = (params(), controller());
    let (log, trace) = fly_safe(&scenario, &params, &controller);
    assert_eq!(log.decisions.len(), 2);
    assert!(log.decisions[1].plan.separation.certified);
    assert!(matches!(log.end, MissionEnd::Arrived(_)));
    assert_eq!(trace.phases[1].failed, vec![3]);
    assert!((trace.phases[1].start_s - 2.0).abs() < 1e-9);
    let flown = evaluate(&log.decisions[1].plan, &trace, None)
        .min_separation
        .unwrap();
    assert!(flown.distance > 1.0, "{flown:?}");
}
