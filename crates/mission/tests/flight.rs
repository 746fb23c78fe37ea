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

/// The limits that make long moves flyable (issue 14) must not change the paper's flights: in
/// every paper case flown by every planner with the paper's step, no rotor reaches 0 or T_max
/// and no move is longer than the tracking-error clamp, so neither acts (and every Table 6
/// number and D_C is what it was).
#[test]
fn the_flight_limits_never_act_on_the_paper_cases() {
    let params = SimParams::default();
    let top = params.quad.max_rotor_thrust();
    for builtin in regroup_core::BUILTINS {
        let scenario = builtin.load().unwrap();
        for &kind in PlannerKind::ALL {
            let plan = kind
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .unwrap();
            let what = format!("{} {kind}", builtin.name);
            assert!(plan.max_distance < params.max_tracking_error_m, "{what}");
            let trace = simulate(&scenario, &plan, &params).unwrap();
            for d in &trace.drones {
                let (low, high) = d
                    .thrusts
                    .iter()
                    .flatten()
                    .fold((f64::INFINITY, 0.0_f64), |(lo, hi), t| {
                        (lo.min(*t), hi.max(*t))
                    });
                assert!(low > 0.0 && high < top, "{what}: {low}-{high} N");
            }
        }
    }
}

/// Issue 14's report: `regroup generate grid --n 3000 -o g.toml; regroup simulate g.toml` ended in
/// `drone 2888 diverged at t = 4.2 s` (filling slots 1..N moves the last survivors some 25 m).
/// The same grid, planned by the default capt and flown with the default step, settles with
/// every drone on its slot and no pair closer than 2 r_d.
#[test]
fn a_generated_3000_drone_grid_settles_with_default_flags() {
    use regroup_core::generate::{GenerateOptions, Shape, generate};
    let spec = generate(&GenerateOptions {
        shape: Shape::Grid,
        drones: 3000,
        spacing: 4.0,
        fail_fraction: 0.1,
        seed: 1,
    })
    .unwrap();
    let scenario = regroup_core::Scenario::from_spec(spec, "test", "grid-3000").unwrap();
    let plan = PlannerKind::Capt
        .with_defaults()
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    assert!(plan.max_distance > 20.0, "the premise: long moves");
    let params = SimParams {
        sample_rate_hz: 10.0,
        ..SimParams::default()
    };
    let trace = simulate(&scenario, &plan, &params).unwrap();
    assert!(trace.settled);
    for d in &trace.drones {
        assert!((d.position.last().unwrap() - d.target).norm() <= 0.01);
    }
    let metrics = regroup_metrics::evaluate(&plan, &trace, Some(2.0));
    assert!(metrics.min_separation.unwrap().distance > 2.0 * scenario.drone_radius());
}
