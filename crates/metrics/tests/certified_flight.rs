//! Issue 7's property: no certified plan comes closer than 2 r_d when flown through the
//! nonlinear model with the LQR-I (synchronized reference, the certificate's motion).
//!
//! Seeded random trials (`regroup_core::generate::random_trial`: grid, ring, random and sphere
//! formations, 2-60 slots, 5-60 % failed, a quarter of the planar ones lifted to random
//! altitudes), planned with capt and with min-total (whose tied optima can collide), and every
//! plan's certificate checked against the flight. The long run of the same property is
//! `cargo run --release -p regroup-metrics --example flight_margin -- 100000` (BENCHMARKS.md).

use regroup_metrics::{evaluate, max_tracking_error};
use regroup_mission::simulate_with;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::{Controller, ReferenceKind, SimParams};

/// Trials per planner: 2,000 flights in all, some three minutes on CI's two cores with the
/// optimised simulator (Cargo.toml's dev profile overrides).
const TRIALS: u64 = 1000;

#[test]
fn certified_plans_keep_their_distance_in_flight() {
    let params = SimParams {
        reference: ReferenceKind::synchronized(),
        // 20 samples a second: D_C is exact between samples for linear motion, and the drones
        // move at most 5 cm between two of them.
        sample_rate_hz: 20.0,
        // The longest trials fly 100 m and more at the reference's 1 m/s peak.
        time_limit_s: 900.0,
        ..SimParams::default()
    };
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let outcomes: Vec<(u64, &str, bool, f64, f64)> = {
        use rayon::prelude::*;
        (0..TRIALS)
            .into_par_iter()
            .flat_map_iter(|seed| {
                let scenario = regroup_core::generate::random_trial(seed).unwrap();
                [PlannerKind::Capt, PlannerKind::MinTotal].map(|kind| {
                    let plan = kind
                        .with_defaults()
                        .plan(&scenario, FillPolicy::First)
                        .unwrap();
                    assert!(plan.valid(), "seed {seed}: {:?}", plan.problems);
                    let trace = simulate_with(&scenario, &plan, &params, &controller).unwrap();
                    assert!(
                        trace.settled,
                        "seed {seed} {}: did not settle",
                        plan.planner
                    );
                    let flown = evaluate(&plan, &trace, None)
                        .min_separation
                        .map_or(f64::INFINITY, |p| p.distance);
                    let error = max_tracking_error(&trace).map_or(0.0, |e| e.error);
                    (
                        seed,
                        plan.planner.name(),
                        plan.separation.certified,
                        flown,
                        error,
                    )
                })
            })
            .collect()
    };
    let certified = outcomes.iter().filter(|o| o.2).count();
    let violations: Vec<_> = outcomes.iter().filter(|o| o.2 && o.3 <= 1.0).collect();
    assert!(
        violations.is_empty(),
        "certified plans that came within 2 r_d in flight: {violations:?}"
    );
    // The property must not hold vacuously: most trials are certified, and some are not
    // (tight spacings, min-total's crossing ties), so the certificate discriminates.
    assert!(
        certified > outcomes.len() / 2,
        "{certified} of {}",
        outcomes.len()
    );
    assert!(certified < outcomes.len(), "every plan certified");
    // ... and the uncertified ones include real conflicts, not only near misses.
    assert!(outcomes.iter().any(|o| !o.2 && o.3 <= 1.0));
}
