//! How far LQR-I flights stray from their synchronized straight-line references, and whether
//! certified plans stay apart in flight: the measurement behind docs/SAFETY.md.
//!
//! Flies (with `--reference synchronized`, peak speed 1 m/s) every planner's plan on the twelve
//! paper cases, then the capt plan of `COUNT` random trials (`regroup_core::generate::random_trial`,
//! seeds 0..COUNT), and prints the largest tracking error, the largest loss of separation
//! (planned closest approach minus flown D_C), how many plans are certified (closest approach
//! above 2 r_d + the flight margin) and how many of those came within 2 r_d in flight; and the
//! same for plans that pass 2 r_d without the margin.
//!
//! Run: `cargo run --release -p regroup-metrics --example flight_margin -- [COUNT]` (default 1000;
//! BENCHMARKS.md quotes the 100,000 run).

use rayon::prelude::*;
use regroup_core::Scenario;
use regroup_metrics::{evaluate, max_tracking_error};
use regroup_mission::simulate_with;
use regroup_plan::{FillPolicy, FlightMargin, Plan, Planner, PlannerKind};
use regroup_sim::{Controller, ReferenceKind, SimParams};

#[derive(Clone, Copy)]
struct Tally {
    flights: usize,
    certified: usize,
    certified_too_close: usize,
    /// Plans certified with the constant 0.25 m margin of earlier releases, and those of them
    /// too close in flight.
    constant_certified: usize,
    constant_certified_too_close: usize,
    /// The least flown D_C - 2 r_d of a certified plan.
    least_certified_headroom: f64,
    /// Plans whose straight lines pass 2 r_d (no margin), and those of them too close in flight.
    straight_clear: usize,
    straight_clear_too_close: usize,
    worst_error: f64,
    worst_loss: f64,
}

impl Default for Tally {
    fn default() -> Self {
        Tally {
            flights: 0,
            certified: 0,
            certified_too_close: 0,
            constant_certified: 0,
            constant_certified_too_close: 0,
            least_certified_headroom: f64::INFINITY,
            straight_clear: 0,
            straight_clear_too_close: 0,
            worst_error: 0.0,
            worst_loss: 0.0,
        }
    }
}

impl Tally {
    fn merge(self, o: Tally) -> Tally {
        Tally {
            flights: self.flights + o.flights,
            certified: self.certified + o.certified,
            certified_too_close: self.certified_too_close + o.certified_too_close,
            constant_certified: self.constant_certified + o.constant_certified,
            constant_certified_too_close: self.constant_certified_too_close
                + o.constant_certified_too_close,
            least_certified_headroom: self
                .least_certified_headroom
                .min(o.least_certified_headroom),
            straight_clear: self.straight_clear + o.straight_clear,
            straight_clear_too_close: self.straight_clear_too_close + o.straight_clear_too_close,
            worst_error: self.worst_error.max(o.worst_error),
            worst_loss: self.worst_loss.max(o.worst_loss),
        }
    }
}

fn fly(scenario: &Scenario, plan: &Plan, params: &SimParams, controller: &Controller) -> Tally {
    let trace = simulate_with(scenario, plan, params, controller).expect("flight");
    let metrics = evaluate(plan, &trace, None);
    let error = max_tracking_error(&trace).map_or(0.0, |e| e.error);
    let flown = metrics.min_separation.map_or(f64::INFINITY, |p| p.distance);
    let required = plan.separation.required;
    let constant = plan.certify_with(scenario, FlightMargin::constant(0.25));
    let planned = plan
        .closest_pair(scenario)
        .map_or(f64::INFINITY, |w| w.distance);
    let certified = plan.separation.certified;
    let clear = planned > required;
    let too_close = flown <= required;
    Tally {
        straight_clear: usize::from(clear),
        straight_clear_too_close: usize::from(clear && too_close),
        flights: 1,
        certified: usize::from(certified),
        certified_too_close: usize::from(certified && too_close),
        constant_certified: usize::from(constant.certified),
        constant_certified_too_close: usize::from(constant.certified && too_close),
        least_certified_headroom: if certified {
            flown - required
        } else {
            f64::INFINITY
        },
        worst_error: error,
        worst_loss: if planned.is_finite() {
            planned - flown
        } else {
            0.0
        },
    }
}

fn main() {
    let count: u64 = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("COUNT must be a whole number"))
        .unwrap_or(1000);
    let params = SimParams {
        reference: ReferenceKind::synchronized(),
        ..SimParams::default()
    };
    let controller = Controller::design(&params.quad, &params.weights).expect("controller");

    let paper = regroup_core::builtin::BUILTINS
        .iter()
        .flat_map(|b| PlannerKind::ALL.iter().map(move |kind| (b, *kind)))
        .collect::<Vec<_>>()
        .par_iter()
        .map(|(builtin, kind)| {
            let scenario = builtin.load().expect("built-in");
            let plan = kind
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .expect("plan");
            fly(&scenario, &plan, &params, &controller)
        })
        .reduce(Tally::default, Tally::merge);
    report("paper cases, every planner", paper);

    let started = std::time::Instant::now();
    let trials = (0..count)
        .into_par_iter()
        .map(|seed| {
            let scenario = regroup_core::generate::random_trial(seed).expect("trial");
            let plan = PlannerKind::Capt
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .expect("plan");
            fly(&scenario, &plan, &params, &controller)
        })
        .reduce(Tally::default, Tally::merge);
    report(&format!("{count} random trials, capt"), trials);
    println!("  ({:.1} s)", started.elapsed().as_secs_f64());
}

fn report(what: &str, t: Tally) {
    println!(
        "{what}: {} flights; {} certified (margin {}), {} of those within 2 r_d in flight, the \
         closest of them {:.4} m above 2 r_d; {} certified with the constant 0.25 m margin, {} \
         of those within 2 r_d in flight; {} \
         clear of 2 r_d on straight lines, {} of those within 2 r_d in flight; largest tracking \
         error {:.4} m; largest loss of separation (planned - flown) {:.4} m",
        t.flights,
        t.certified,
        regroup_plan::FLIGHT_MARGIN,
        t.certified_too_close,
        t.least_certified_headroom,
        t.constant_certified,
        t.constant_certified_too_close,
        t.straight_clear,
        t.straight_clear_too_close,
        t.worst_error,
        t.worst_loss
    );
}
