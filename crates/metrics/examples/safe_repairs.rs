//! `--safe`'s repairs over many tight trials (issue 19; docs/SAFETY.md's table): how often each
//! repair was needed, the time it added, and the planning time; optionally the first FLY trials
//! flown through the nonlinear model (closest approach in flight against 2 r_d).
//!
//! Run: `cargo run --release -p regroup-metrics --example safe_repairs -- [COUNT] [FLY]`
//! (defaults 10000 and 0). Trials are `regroup_core::generate::tight_trial(0..COUNT)`, planned
//! with capt and made safe by the mission supervisor, as `regroup plan --safe` does.

use std::time::Instant;

use rayon::prelude::*;
use regroup_metrics::evaluate;
use regroup_mission::{Supervisor, simulate_with};
use regroup_plan::{PlannerKind, RepairKind};
use regroup_sim::{Controller, ReferenceKind, SimParams};

struct Outcome {
    kind: Option<RepairKind>,
    refused: Option<String>,
    added_s: f64,
    planning_s: f64,
    flown: Option<(f64, f64, f64)>,
    drones: usize,
}

/// The median and the largest of `v`, as "m (worst)" with `unit`; "-" when empty.
fn median_worst(v: &mut [f64], digits: usize, unit: &str) -> String {
    if v.is_empty() {
        return "-".to_owned();
    }
    v.sort_by(f64::total_cmp);
    format!(
        "{:.digits$} {unit} ({:.digits$} {unit})",
        v[v.len() / 2],
        v[v.len() - 1]
    )
}

fn main() {
    let mut args = std::env::args().skip(1);
    let count: u64 = args
        .next()
        .map(|a| a.parse().expect("COUNT must be a whole number"))
        .unwrap_or(10_000);
    let fly: u64 = args
        .next()
        .map(|a| a.parse().expect("FLY must be a whole number"))
        .unwrap_or(0);
    let params = SimParams {
        reference: ReferenceKind::synchronized(),
        sample_rate_hz: 20.0,
        time_limit_s: 900.0,
        ..SimParams::default()
    };
    let controller = Controller::design(&params.quad, &params.weights).expect("controller");
    let supervisor = Supervisor {
        safe: true,
        ..Supervisor::new(PlannerKind::Capt.with_defaults(), params.reference)
    };
    let started = Instant::now();
    let outcomes: Vec<Outcome> = (0..count)
        .into_par_iter()
        .map(|seed| {
            let scenario = regroup_core::generate::tight_trial(seed).expect("trial");
            let t = Instant::now();
            let planned = supervisor.plan(&scenario);
            let planning_s = t.elapsed().as_secs_f64();
            match planned {
                Ok((plan, change)) => {
                    let kind = RepairKind::of(&plan, change.as_deref());
                    let added_s = plan
                        .staging
                        .as_ref()
                        .map_or(0.0, |s| s.added_time_s(plan.max_distance, 1.0));
                    let flown = (seed < fly).then(|| {
                        let trace =
                            simulate_with(&scenario, &plan, &params, &controller).expect("flight");
                        let single = 1.875 * plan.max_distance;
                        let d = evaluate(&plan, &trace, None)
                            .min_separation
                            .map_or(f64::INFINITY, |p| p.distance);
                        (
                            d,
                            trace.settle_time_s.unwrap_or(f64::INFINITY),
                            single + added_s,
                        )
                    });
                    Outcome {
                        kind,
                        refused: None,
                        added_s,
                        planning_s,
                        flown,
                        drones: scenario.survivor_count(),
                    }
                }
                Err(e) => Outcome {
                    kind: None,
                    refused: Some(format!("tight-{seed}: {e}")),
                    added_s: 0.0,
                    planning_s,
                    flown: None,
                    drones: scenario.survivor_count(),
                },
            }
        })
        .collect();
    println!(
        "{count} tight trials (survivors {}-{}), capt + --safe, {:.1} s",
        outcomes.iter().map(|o| o.drones).min().unwrap_or(0),
        outcomes.iter().map(|o| o.drones).max().unwrap_or(0),
        started.elapsed().as_secs_f64()
    );
    println!();
    println!(
        "| repair | trials | share | added reference time, median (worst) | planning time, median (worst) |"
    );
    println!("| --- | ---: | ---: | ---: | ---: |");
    type Pick = Box<dyn Fn(&Outcome) -> bool>;
    let rows: [(&str, Pick); 5] = [
        (
            "none (capt certified)",
            Box::new(|o: &Outcome| o.kind.is_none() && o.refused.is_none()),
        ),
        (
            "delays",
            Box::new(|o: &Outcome| o.kind == Some(RepairKind::Delays)),
        ),
        (
            "layers",
            Box::new(|o: &Outcome| o.kind == Some(RepairKind::Layers)),
        ),
        ("refused", Box::new(|o: &Outcome| o.refused.is_some())),
        ("all", Box::new(|_: &Outcome| true)),
    ];
    for (name, pick) in rows {
        let chosen: Vec<&Outcome> = outcomes.iter().filter(|o| pick(o)).collect();
        let mut added: Vec<f64> = chosen.iter().map(|o| o.added_s).collect();
        let mut planning: Vec<f64> = chosen.iter().map(|o| o.planning_s * 1e3).collect();
        println!(
            "| {name} | {} | {:.1} % | {} | {} |",
            chosen.len(),
            100.0 * chosen.len() as f64 / count.max(1) as f64,
            median_worst(&mut added, 1, "s"),
            median_worst(&mut planning, 2, "ms"),
        );
    }
    for o in outcomes.iter().filter(|o| o.refused.is_some()).take(5) {
        println!("refused: {}", o.refused.as_deref().unwrap_or_default());
    }
    let flown: Vec<(f64, f64, f64)> = outcomes.iter().filter_map(|o| o.flown).collect();
    if !flown.is_empty() {
        let closest = flown.iter().map(|f| f.0).fold(f64::INFINITY, f64::min);
        let too_close = flown.iter().filter(|f| f.0 <= 1.0).count();
        println!();
        println!(
            "flown: {} plans; closest approach in flight {closest:.3} m; {too_close} within 2 r_d \
             (1 m)",
            flown.len()
        );
    }
}
