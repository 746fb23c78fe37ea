//! How long the separation certificate takes on large swarms (BENCHMARKS.md quotes it).
//!
//! For n = 1,000 / 10,000 / 100,000 drones of `generate::random_pairing`: the capt plan's moves
//! (short: each drone to a nearby slot), and drone k sent to slot k (long moves criss-crossing
//! the whole square, the grid's bad case). Median of 3 runs of `certify`.
//!
//! Run: `cargo run --release -p regroup-plan --example certify_scale`, or with scenario files
//! (`-- ring.toml sphere.toml`, e.g. from `regroup generate ring --n 100000`) to time the
//! certificate of each one's capt plan (fill-first) instead.

use regroup_plan::{FLIGHT_MARGIN, FillPolicy, Planner, PlannerKind, certify};
use std::time::Instant;

fn median_seconds(mut f: impl FnMut()) -> f64 {
    let mut times: Vec<f64> = (0..3)
        .map(|_| {
            let start = Instant::now();
            f();
            start.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[1]
}

fn time_scenario_files(paths: &[String]) {
    for path in paths {
        let scenario = regroup_core::load_file(std::path::Path::new(path)).expect("scenario");
        let plan = PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .expect("plan");
        let mut verdict = None;
        let t = median_seconds(|| {
            verdict = Some(plan.certify_with(&scenario, FLIGHT_MARGIN));
        });
        let v = verdict.expect("ran");
        println!(
            "{path}: {} drones, capt plan: {t:.3} s, certified {}, decisive pair {:.4} m apart",
            plan.assignment.len(),
            v.certified,
            v.worst.map_or(f64::NAN, |w| w.distance)
        );
    }
}

fn main() {
    let paths: Vec<String> = std::env::args().skip(1).collect();
    if !paths.is_empty() {
        time_scenario_files(&paths);
        return;
    }
    for n in [1_000, 10_000, 100_000] {
        let scenario = regroup_core::generate::random_pairing(n, 1).expect("instance");
        let required = 2.0 * scenario.drone_radius();
        let drones: Vec<usize> = (0..n).collect();
        let starts = scenario.positions().to_vec();
        let plan = PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .expect("plan");
        let capt_targets: Vec<_> = plan
            .assignment
            .iter()
            .map(|t| scenario.formation().slots()[t.slot])
            .collect();
        let identity_targets = scenario.formation().slots().to_vec();
        for (what, targets) in [
            ("capt plan", &capt_targets),
            ("drone k to slot k", &identity_targets),
        ] {
            let mut verdict = None;
            let t = median_seconds(|| {
                verdict = Some(certify(&drones, &starts, targets, required, FLIGHT_MARGIN));
            });
            let v = verdict.expect("ran");
            println!(
                "n = {n:>7}, {what:<18}: {:>8.3} s, certified {}, closest {:.4} m",
                t,
                v.certified,
                v.worst.map_or(f64::NAN, |w| w.distance)
            );
        }
    }
}
