//! Flights through the nonlinear model with the LQR-I, against closed-form and published values.

use regroup_core::{Scenario, ScenarioSpec};
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::{ReferenceKind, SimParams, simulate};

/// Two slots 2 sqrt 2 m apart on the diagonal; drone 1 fails, so drone 2 steps diagonally from
/// (2, 2) to (0, 0).
fn diagonal_step() -> Scenario {
    let spec = ScenarioSpec::from_slots(vec![vec![0.0, 0.0], vec![2.0, 2.0]], vec![1], None);
    Scenario::from_spec(spec, "test", "diagonal").unwrap()
}

fn path_length(points: &[regroup_core::Point]) -> f64 {
    points.windows(2).map(|w| (w[1] - w[0]).norm()).sum()
}

#[test]
fn hover_is_an_equilibrium_for_60_seconds() {
    let scenario = regroup_core::load("paper-s1-c1").unwrap();
    // A plan in which nobody moves: no failure among slots 1..N is needed for that, so use a
    // scenario with the last drone failed and min-total, which keeps everybody.
    let slots = scenario
        .formation()
        .slots()
        .iter()
        .map(|p| vec![p.x, p.y, p.z])
        .collect();
    let spec = ScenarioSpec::from_slots(slots, vec![5], None);
    let hovering = Scenario::from_spec(spec, "test", "hover").unwrap();
    let plan = PlannerKind::MinTotal
        .with_defaults()
        .plan(&hovering, FillPolicy::First)
        .unwrap();
    assert!(plan.moves.is_empty());
    let params = SimParams {
        time_limit_s: 60.0,
        settle_distance_m: -1.0, // never settled: fly the whole minute
        ..SimParams::default()
    };
    let trace = simulate(&hovering, &plan, &params).unwrap();
    assert!((trace.end_time() - 60.0).abs() < 1e-9);
    for d in &trace.drones {
        let worst = d
            .position
            .iter()
            .map(|p| (p - d.start).norm())
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "drone {} drifted {worst:e} m", d.drone + 1);
    }
}

#[test]
fn diagonal_step_matches_the_paper_reading() {
    let scenario = diagonal_step();
    let plan = PlannerKind::MinTotal
        .with_defaults()
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    assert!((plan.total_distance - 8.0_f64.sqrt()).abs() < 1e-12);
    let trace = simulate(&scenario, &plan, &SimParams::default()).unwrap();
    let d = &trace.drones[0];
    let ke = d
        .velocity
        .iter()
        .map(|v| 0.5 * trace.mass * v.norm_squared())
        .fold(0.0, f64::max);
    let length = path_length(&d.position);
    assert!((ke - 0.4427).abs() <= 0.01 * 0.4427, "KE {ke} J");
    assert!((length - 2.832).abs() <= 0.005 * 2.832, "path {length} m");
    let settle = trace.settle_time_s.expect("settles");
    assert!(settle < 10.0, "settled at {settle} s");
    // No overshoot past the target along the direction of travel.
    let direction = (d.target - d.start).normalize();
    let beyond = d
        .position
        .iter()
        .map(|p| (p - d.target).dot(&direction))
        .fold(f64::NEG_INFINITY, f64::max);
    assert!(beyond < 0.01, "overshoot {beyond} m");
}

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
