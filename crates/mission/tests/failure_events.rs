//! Issue 7: failures during the reconfiguration. On every paper case a second drone fails at
//! t = 2 s; with every planner the swarm replans and settles with slots 1..N filled, and capt
//! flown synchronized (the certified combination) keeps D_C > 2 r_d throughout.

use regroup_core::{Format, Scenario, ScenarioSpec, spec::FailureEventSpec};
use regroup_metrics::evaluate;
use regroup_mission::{MissionError, SimWorld, Supervisor};
use regroup_plan::Plan;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::{Controller, ReferenceKind, SimParams, Trace};

/// Flies `scenario` with `kind`'s planner under the supervisor: the trace and every plan flown.
fn fly(
    scenario: &Scenario,
    kind: PlannerKind,
    params: &SimParams,
    controller: &Controller,
) -> Result<(Trace, Vec<Plan>), MissionError> {
    let supervisor = Supervisor::new(kind.with_defaults(), params.reference);
    let mut world = SimWorld::new(scenario, params, controller);
    let log = supervisor.run(scenario, &mut world)?;
    let plans = log.decisions.into_iter().map(|d| d.plan).collect();
    Ok((world.finish()?, plans))
}

/// The paper case `builtin` with its first survivor failing at 2 s as well.
fn with_second_failure(builtin: &regroup_core::Builtin) -> Scenario {
    let mut spec = ScenarioSpec::parse(builtin.toml, Format::Toml, builtin.name).unwrap();
    let first = Scenario::from_spec(spec.clone(), "test", builtin.name).unwrap();
    let victim = first.survivors()[0];
    spec.failure.events.push(FailureEventSpec {
        time: 2.0,
        drones: vec![victim as i64 + 1],
    });
    Scenario::from_spec(spec, "test", builtin.name).unwrap()
}

#[test]
fn a_second_failure_at_two_seconds_is_replanned_with_every_planner() {
    for builtin in regroup_core::BUILTINS {
        let scenario = with_second_failure(builtin);
        let victim = scenario.events()[0].drones[0];
        for &kind in PlannerKind::ALL {
            let certified_combination = kind == PlannerKind::Capt;
            let params = SimParams {
                reference: if certified_combination {
                    ReferenceKind::synchronized()
                } else {
                    ReferenceKind::Step
                },
                ..SimParams::default()
            };
            let controller = Controller::design(&params.quad, &params.weights).unwrap();
            let what = format!("{} {}", builtin.name, kind.name());
            let (trace, plans) = fly(&scenario, kind, &params, &controller)
                .unwrap_or_else(|e| panic!("{what}: {e}"));

            assert_eq!(plans.len(), 2, "{what}: one replan");
            assert_eq!(trace.phases.len(), 2, "{what}");
            assert_eq!(trace.phases[1].failed, vec![victim], "{what}");
            assert!((trace.phases[1].start_s - 2.0).abs() < 1e-9, "{what}");
            assert!(trace.settled, "{what}: did not settle");

            // The victim's samples stop at 2 s; everyone else flies to the end.
            let n = scenario.survivor_count() - 1;
            let victim_trace = trace.drones.iter().find(|d| d.drone == victim).unwrap();
            assert_eq!(
                victim_trace.position.len(),
                201,
                "{what}: 0 to 2 s at 100 Hz"
            );
            let flying: Vec<_> = trace.drones.iter().filter(|d| d.drone != victim).collect();
            assert_eq!(flying.len(), n, "{what}");
            let mut slots: Vec<usize> = flying.iter().map(|d| d.slot).collect();
            slots.sort_unstable();
            assert_eq!(
                slots,
                (0..n).collect::<Vec<_>>(),
                "{what}: slots 1..N filled"
            );
            for d in &flying {
                assert_eq!(d.position.len(), trace.samples(), "{what}");
                let end = d.position.last().unwrap();
                let slot = scenario.formation().slots()[d.slot];
                assert!(
                    (end - slot).norm() <= 0.01,
                    "{what}: drone {} off its slot",
                    d.drone
                );
            }
            if certified_combination {
                let metrics = evaluate(&plans[0], &trace, None);
                let flown = metrics.min_separation.unwrap().distance;
                assert!(flown > 1.0, "{what}: D_C {flown} m");
                assert!(plans.iter().all(|p| p.separation.certified), "{what}");
            }
        }
    }
}

#[test]
fn an_event_after_the_time_limit_does_not_keep_the_swarm_from_settling() {
    let builtin = &regroup_core::BUILTINS[0];
    let mut spec = ScenarioSpec::parse(builtin.toml, Format::Toml, builtin.name).unwrap();
    spec.failure.events.push(FailureEventSpec {
        time: 500.0,
        drones: vec![2],
    });
    let scenario = Scenario::from_spec(spec, "test", builtin.name).unwrap();
    let params = SimParams::default(); // 120 s limit
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let (trace, plans) = fly(&scenario, PlannerKind::Doa, &params, &controller).unwrap();
    assert!(trace.settled);
    assert!(trace.end_time() < 20.0, "settled at {}", trace.end_time());
    assert_eq!(plans.len(), 1);

    // `simulate` has no planner to replan with, so it refuses a schedule rather than ignore it.
    let plan = PlannerKind::Doa
        .with_defaults()
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    let err = regroup_mission::simulate(&scenario, &plan, &params).unwrap_err();
    assert!(
        matches!(err, MissionError::EventsNeedASupervisor { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("failure.events"), "{err}");
}

#[test]
fn events_are_validated_with_the_key_named() {
    let builtin = &regroup_core::BUILTINS[0]; // swarm 1 case 1: drones 1 and 5 failed
    let bad = |time: f64, drones: Vec<i64>| {
        let mut spec = ScenarioSpec::parse(builtin.toml, Format::Toml, builtin.name).unwrap();
        spec.failure.events.push(FailureEventSpec {
            time: 1.0,
            drones: vec![2],
        });
        spec.failure.events.push(FailureEventSpec { time, drones });
        Scenario::from_spec(spec, "file.toml", "x")
            .unwrap_err()
            .to_string()
    };
    let cases = [
        (0.0, vec![3], "failure.events[1].time"),
        (f64::NAN, vec![3], "failure.events[1].time"),
        (3.0, vec![], "failure.events[1].drones"),
        (3.0, vec![9], "failure.events[1].drones[0]"),
        (3.0, vec![0], "failure.events[1].drones[0]"),
        (3.0, vec![1], "failure.events[1].drones[0]"), // failed at t = 0
        (3.0, vec![2], "failure.events[1].drones[0]"), // failed at t = 1
        (3.0, vec![3, 3], "failure.events[1].drones[1]"),
        (3.0, vec![3, 4], "failure.events[1]"), // nobody left
    ];
    for (time, drones, key) in cases {
        let message = bad(time, drones.clone());
        assert!(message.contains(key), "{time} {drones:?}: {message}");
        assert!(message.contains("file.toml"), "{message}");
    }
}

/// The planner's error at a replan keeps its cause: the same `PlanError` variant as at t = 0,
/// inside `MissionError::Replan` with the time, and the same input-error verdict.
#[test]
fn a_planner_error_at_a_replan_keeps_its_cause() {
    let mut spec = ScenarioSpec::parse(
        regroup_core::find_builtin("paper-s1-c2").unwrap().toml,
        Format::Toml,
        "paper-s1-c2",
    )
    .unwrap();
    spec.failure.events.push(FailureEventSpec {
        time: 2.0,
        drones: vec![1],
    });
    let scenario = Scenario::from_spec(spec, "test", "s1c2").unwrap();
    let params = SimParams::default();
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let run = |budget: u64| {
        let planner = regroup_plan::PlannerChoice::Doa(regroup_plan::ChainSearch {
            budget,
            ..regroup_plan::ChainSearch::doa()
        });
        let mut world = SimWorld::new(&scenario, &params, &controller);
        Supervisor::new(planner, params.reference)
            .run(&scenario, &mut world)
            .unwrap_err()
    };
    let at_start = run(2);
    assert!(
        matches!(
            at_start,
            MissionError::Plan(regroup_plan::PlanError::SearchBudgetExceeded { budget: 2, .. })
        ),
        "{at_start}"
    );
    let at_replan = run(6);
    assert!(
        matches!(
            &at_replan,
            MissionError::Replan {
                source: regroup_plan::PlanError::SearchBudgetExceeded { budget: 6, .. },
                time_s,
            } if (time_s - 2.0).abs() < 1e-9
        ),
        "{at_replan}"
    );
    // The budget ran out: no acceptable plan, the same at t = 0 and at a replan.
    assert!(at_start.is_no_acceptable_result() && at_replan.is_no_acceptable_result());
    assert!(!at_start.is_input_error() && !at_replan.is_input_error());
    assert_eq!(
        at_start.plan_error().map(std::mem::discriminant),
        at_replan.plan_error().map(std::mem::discriminant)
    );
}
