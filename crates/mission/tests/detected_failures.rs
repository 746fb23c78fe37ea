//! A world that detects failures itself (as a live bridge does when heartbeats stop) drives the
//! same loop as scripted `[[failure.events]]`: a failure detected at 2 s flies exactly like the
//! same failure scripted at 2 s.

use regroup_core::{Format, Scenario, ScenarioSpec, spec::FailureEventSpec};
use regroup_mission::{
    Advance, Detection, FailureCause, MissionError, SimWorld, Supervisor, Until, World,
};
use regroup_plan::PlannerKind;
use regroup_sim::{Controller, DroneSnapshot, Leg, SimParams, Timing};

/// The simulated world, reporting drones lost (as a live bridge does when heartbeats stop) at
/// the times of `script`: (time, drones, cause), in order.
struct Reports<'a> {
    inner: SimWorld<'a>,
    script: Vec<(f64, Vec<usize>, FailureCause)>,
}

impl<'a> Reports<'a> {
    fn new(inner: SimWorld<'a>, script: Vec<(f64, Vec<usize>, FailureCause)>) -> Self {
        Reports { inner, script }
    }
}

impl World for Reports<'_> {
    type Error = MissionError;
    fn now_s(&self) -> f64 {
        self.inner.now_s()
    }
    fn reaches(&self, t_s: f64) -> bool {
        self.inner.reaches(t_s)
    }
    fn drones(&self) -> Vec<DroneSnapshot> {
        self.inner.drones()
    }
    fn remove(&mut self, drones: &[usize]) -> Result<(), MissionError> {
        self.inner.remove(drones)
    }
    fn command(&mut self, legs: Vec<Leg>, timing: Timing) -> Result<(), MissionError> {
        self.inner.command(legs, timing)
    }
    fn advance(&mut self, until: Until) -> Result<Advance, MissionError> {
        if self.script.is_empty() {
            return self.inner.advance(until);
        }
        let (at, drones, cause) = self.script.remove(0);
        match self.inner.advance(Until::Time(at))? {
            Advance::Reached => Ok(Advance::Detected(
                drones
                    .into_iter()
                    .map(|drone| Detection { drone, cause })
                    .collect(),
            )),
            other => Ok(other),
        }
    }
}

#[test]
fn a_detected_failure_flies_like_the_same_failure_scripted() {
    let builtin = regroup_core::find_builtin("paper-s2-c1").unwrap();
    let spec = ScenarioSpec::parse(builtin.toml, Format::Toml, builtin.name).unwrap();
    let plain = Scenario::from_spec(spec.clone(), "test", builtin.name).unwrap();
    let victim = plain.survivors()[1];
    let mut scripted_spec = spec;
    scripted_spec.failure.events.push(FailureEventSpec {
        time: 2.0,
        drones: vec![victim as i64 + 1],
    });
    let scripted = Scenario::from_spec(scripted_spec, "test", builtin.name).unwrap();

    let params = SimParams::default();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let supervisor = Supervisor::new(PlannerKind::MinTotal.with_defaults(), params.reference);

    let mut world = SimWorld::new(&scripted, &params, &controller);
    let scripted_log = supervisor.run(&scripted, &mut world).unwrap();
    let scripted_trace = world.finish().unwrap();

    let mut detecting = Reports::new(
        SimWorld::new(&plain, &params, &controller),
        vec![(2.0, vec![victim], FailureCause::HeartbeatTimeout)],
    );
    let detected_log = supervisor.run(&plain, &mut detecting).unwrap();
    let detected_trace = detecting.inner.finish().unwrap();

    assert_eq!(detected_log.decisions.len(), 2);
    assert_eq!(
        detected_log.decisions[1].failed,
        vec![Detection {
            drone: victim,
            cause: FailureCause::HeartbeatTimeout
        }]
    );
    assert_eq!(
        scripted_log.decisions[1].failed[0].cause,
        FailureCause::Scripted
    );
    for (a, b) in scripted_log.decisions.iter().zip(&detected_log.decisions) {
        assert_eq!(a.plan.assignment, b.plan.assignment);
        assert!((a.time_s - b.time_s).abs() < 1e-12);
    }
    assert_eq!(
        scripted_trace, detected_trace,
        "the same flight, sample for sample"
    );
    assert!(detected_trace.settled);
}

/// A world that reports a drone the scenario does not have gets an error, not a panic.
#[test]
fn a_world_reporting_an_unknown_drone_is_an_error() {
    let scenario = regroup_core::load("paper-s1-c2").unwrap();
    let params = SimParams::default();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let supervisor = Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference);
    let mut world = Reports::new(
        SimWorld::new(&scenario, &params, &controller),
        vec![(1.0, vec![99], FailureCause::HeartbeatTimeout)],
    );
    let err = supervisor.run(&scenario, &mut world).unwrap_err();
    assert!(
        matches!(
            err,
            MissionError::UnknownDrone {
                drone: 100,
                drones: 5
            }
        ),
        "{err}"
    );
}

/// A world that reports the same lost drone twice, and then every drone lost: the second report
/// is ignored (no second replan), and the mission ends when none is left.
#[test]
fn repeated_reports_are_ignored_and_a_swarm_with_none_left_ends() {
    let scenario = regroup_core::load("paper-s1-c2").unwrap(); // survivors 1, 3, 4, 5
    let params = SimParams::default();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let supervisor = Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference);
    let status = FailureCause::Status;
    let mut world = Reports::new(
        SimWorld::new(&scenario, &params, &controller),
        vec![
            (1.0, vec![0], status),
            (1.5, vec![0], status),
            (2.0, vec![2, 3, 4], status),
        ],
    );
    let log = supervisor.run(&scenario, &mut world).unwrap();
    assert_eq!(log.decisions.len(), 2, "the plan at t = 0 and one replan");
    assert_eq!(log.decisions[1].failed.len(), 1);
    assert_eq!(log.end, regroup_mission::MissionEnd::NoneLeft);
}
