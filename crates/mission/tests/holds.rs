//! The supervisor's holds (what a live mission uses): holding at the start until the first
//! failure, and holding when no certified plan exists instead of ending the mission.

use regroup_core::{Format, Scenario, ScenarioSpec};
use regroup_mission::{MissionEnd, SimWorld, Supervisor};
use regroup_plan::PlannerKind;
use regroup_sim::{Controller, ReferenceKind, SimParams};

fn scenario(toml: &str) -> Scenario {
    let spec = ScenarioSpec::parse(toml, Format::Toml, "test").unwrap();
    Scenario::from_spec(spec, "test", "test").unwrap()
}

/// Survivors 1.04 m apart: legal (more than 2 r_d = 1 m), but closer than the certificate's
/// 2 r_d + the least flight margin (0.05 m, for drones moving in step), so no plan of theirs can
/// be certified: moving or not, the pair starts too close.
const TOO_CLOSE: &str = "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n\
    [failure]\nfailed = [3]\npositions = [[4, 0], [5.04, 0], [8, 0]]\n";

fn params() -> SimParams {
    SimParams {
        reference: ReferenceKind::synchronized(),
        ..SimParams::default()
    }
}

#[test]
fn without_a_certified_plan_the_mission_holds_instead_of_failing() {
    let scenario = scenario(TOO_CLOSE);
    let params = params();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let strict = Supervisor {
        safe: true,
        ..Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference)
    };
    let mut world = SimWorld::new(&scenario, &params, &controller);
    let err = strict.run(&scenario, &mut world).unwrap_err();
    assert!(err.is_no_acceptable_result(), "{err}");

    let holding = Supervisor {
        hold_without_plan: true,
        ..strict
    };
    let mut world = SimWorld::new(&scenario, &params, &controller);
    let log = holding.run(&scenario, &mut world).unwrap();
    assert!(log.decisions.is_empty(), "no plan was flown");
    assert_eq!(log.holds.len(), 1);
    assert!(
        log.holds[0].reason.contains("certif"),
        "{}",
        log.holds[0].reason
    );
    assert!(matches!(log.end, MissionEnd::Arrived(_)));
    // Held: each drone ends where it began (within the controller's settling).
    let trace = world.finish().unwrap();
    for drone in &trace.drones {
        let start = scenario.positions()[drone.drone];
        let end = *drone.position.last().unwrap();
        assert!(
            (end - start).norm() < 0.05,
            "drone {} moved",
            drone.drone + 1
        );
    }
}

#[test]
fn holding_at_the_start_plans_nothing_until_a_failure() {
    // Nobody failed yet, drones displaced from their slots: without the hold they would move.
    let scenario = scenario(
        "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n\
         [failure]\npositions = [[0, 1], [4, 1], [8, 1]]\n",
    );
    let params = params();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let supervisor = Supervisor {
        safe: true,
        hold_at_start: true,
        ..Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference)
    };
    let mut world = SimWorld::new(&scenario, &params, &controller);
    let log = supervisor.run(&scenario, &mut world).unwrap();
    assert!(log.decisions.is_empty());
    assert_eq!(log.holds.len(), 1);
    assert_eq!(log.holds[0].reason, "start");
    let trace = world.finish().unwrap();
    for drone in &trace.drones {
        let end = *drone.position.last().unwrap();
        assert!((end - scenario.positions()[drone.drone]).norm() < 0.05);
    }

    // The same supervisor on a scenario with failed drones plans at once.
    let failed =
        self::scenario("[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n[failure]\nfailed = [1]\n");
    let mut world = SimWorld::new(&failed, &params, &controller);
    let log = supervisor.run(&failed, &mut world).unwrap();
    assert_eq!(log.decisions.len(), 1);
    assert!(log.holds.is_empty());
}
