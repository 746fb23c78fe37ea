//! Issue 19's property: on formations too tight for CAPT's guarantee, `--safe` repairs instead of
//! refusing, and what it returns is safe in flight.
//!
//! Seeded tight trials (`regroup_core::generate::tight_trial`: grid, ring, random and sphere
//! formations of 6-48 slots 1.3-1.4 m apart at r_d = 0.5 m, a quarter of the flat ones lifted
//! to 3D, three in five with every drone displaced off its slot), where capt's plan alone is not
//! certified in at least a third. For each, the supervisor's `--safe` plan (keep, capt, delays,
//! layers): it must be certified whenever it is returned, it must be returned in every trial
//! (each trial has a repair: the ones found; a refusal would fail the test with its reason), and
//! flown through the nonlinear model with the LQR-I (synchronized reference, stages begun from
//! rest) every pair must stay more than 2 r_d apart. The 10,000-trial table of the same
//! property is `cargo run --release -p regroup-metrics --example safe_repairs -- 10000`
//! (docs/SAFETY.md).

use regroup_metrics::evaluate;
use regroup_mission::{Supervisor, simulate_with};
use regroup_plan::{FillPolicy, Planner, PlannerKind, RepairKind};
use regroup_sim::{Controller, ReferenceKind, SimParams};

/// Some 30 s on CI's two cores with the optimised simulator (Cargo.toml's dev profile).
const TRIALS: u64 = 1000;

#[test]
fn safe_repairs_tight_formations_and_the_repairs_keep_their_distance_in_flight() {
    let params = SimParams {
        reference: ReferenceKind::synchronized(),
        sample_rate_hz: 20.0,
        time_limit_s: 900.0,
        ..SimParams::default()
    };
    let controller = Controller::design(&params.quad, &params.weights).unwrap();
    let supervisor = Supervisor {
        safe: true,
        ..Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference)
    };
    use rayon::prelude::*;
    let outcomes: Vec<(u64, bool, Option<RepairKind>, f64, f64)> = (0..TRIALS)
        .into_par_iter()
        .map(|seed| {
            let scenario = regroup_core::generate::tight_trial(seed).unwrap();
            let capt = PlannerKind::Capt
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .unwrap();
            let (plan, change) = supervisor
                .plan(&scenario)
                .unwrap_or_else(|e| panic!("seed {seed}: refused: {e}"));
            assert!(plan.valid(), "seed {seed}: {:?}", plan.problems);
            assert!(plan.separation.certified, "seed {seed}: not certified");
            let kind = RepairKind::of(&plan, change.as_deref());
            assert_eq!(kind.is_none(), capt.separation.certified, "seed {seed}");
            let trace = simulate_with(&scenario, &plan, &params, &controller).unwrap();
            assert!(trace.settled, "seed {seed}: did not settle ({kind:?})");
            let flown = evaluate(&plan, &trace, None)
                .min_separation
                .map_or(f64::INFINITY, |p| p.distance);
            (
                seed,
                capt.separation.certified,
                kind,
                flown,
                plan.separation.required,
            )
        })
        .collect();
    let uncertified = outcomes.iter().filter(|o| !o.1).count();
    assert!(
        3 * uncertified >= TRIALS as usize,
        "capt alone uncertified in only {uncertified} of {TRIALS}: the trials are not tight"
    );
    for kind in [RepairKind::Delays, RepairKind::Layers] {
        assert!(
            outcomes.iter().any(|o| o.2 == Some(kind)),
            "no trial needed {kind:?}"
        );
    }
    for kind in [None, Some(RepairKind::Delays), Some(RepairKind::Layers)] {
        let flown: Vec<f64> = outcomes
            .iter()
            .filter(|o| o.2 == kind)
            .map(|o| o.3)
            .collect();
        eprintln!(
            "{kind:?}: {} trials, closest approach in flight {:.3} m",
            flown.len(),
            flown.iter().copied().fold(f64::INFINITY, f64::min)
        );
    }
    for &(seed, _, kind, flown, required) in &outcomes {
        assert!(
            flown > required,
            "seed {seed} ({kind:?}): came within {flown} m in flight (2 r_d = {required} m)"
        );
    }
}
