//! Does the separation a pair loses in flight follow how far and how fast the two drones move
//! relative to each other? (issue 19, part 4; docs/SAFETY.md.)
//!
//! For the capt plan of each seeded random trial (`regroup_core::generate::random_trial`, the
//! flight-margin study's), flown through the nonlinear model with the LQR-I (synchronized
//! reference, 1 m/s peak): every pair whose planned closest approach is within `2 r_d + 2 m`,
//! its loss (planned closest approach under synchronized straight moves minus flown D_C), the
//! length of its relative displacement `|(to_a - from_a) - (to_b - from_b)|` and the peak of its
//! relative reference speed (1.875 x that length / the profile's duration). Prints how the loss
//! grows with each (binned upper envelope), the least-squares line through the origin of the
//! per-bin worst losses, the fitted margin `a + b d` that covers every loss seen, and its
//! largest residual.
//!
//! Run: `cargo run --release -p regroup-metrics --example margin_fit -- [COUNT]` (default 2000).

use rayon::prelude::*;
use regroup_core::geometry::closest_approach;
use regroup_metrics::pair_min_distances_within;
use regroup_mission::simulate_with;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::reference::MIN_JERK_PEAK_RATE;
use regroup_sim::{Controller, ReferenceKind, SimParams};

/// One pair's measurement: relative displacement (m), relative peak speed (m/s), loss (m),
/// relative reference speed at the planned closest approach (m/s).
type Sample = (f64, f64, f64, f64);

fn main() {
    let count: u64 = std::env::args()
        .nth(1)
        .map(|a| a.parse().expect("COUNT must be a whole number"))
        .unwrap_or(2000);
    let params = SimParams {
        reference: ReferenceKind::synchronized(),
        sample_rate_hz: 100.0,
        time_limit_s: 900.0,
        ..SimParams::default()
    };
    let max_speed = 1.0;
    let controller = Controller::design(&params.quad, &params.weights).expect("controller");
    let samples: Vec<Sample> = (0..count)
        .into_par_iter()
        .flat_map_iter(|seed| {
            let scenario = regroup_core::generate::random_trial(seed).expect("trial");
            let plan = PlannerKind::Capt
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .expect("plan");
            let trace = simulate_with(&scenario, &plan, &params, &controller).expect("flight");
            let required = plan.separation.required;
            let duration = MIN_JERK_PEAK_RATE * plan.max_distance / max_speed;
            let start = |d: usize| scenario.positions()[d];
            let slot = |d: usize| scenario.formation().slots()[plan.slot_of(d).expect("assigned")];
            pair_min_distances_within(&trace, required + 3.0)
                .into_iter()
                .filter_map(|pair| {
                    let (a, b) = (pair.p, pair.q);
                    let approach = closest_approach(&start(a), &slot(a), &start(b), &slot(b));
                    let planned = approach.distance;
                    if planned > required + 2.0 {
                        return None;
                    }
                    let relative = ((slot(a) - start(a)) - (slot(b) - start(b))).norm();
                    let speed = if duration > 0.0 {
                        MIN_JERK_PEAK_RATE * relative / duration
                    } else {
                        0.0
                    };
                    let at_approach = if duration > 0.0 {
                        relative * min_jerk_rate_at(approach.fraction) / duration
                    } else {
                        0.0
                    };
                    Some((relative, speed, planned - pair.distance, at_approach))
                })
                .collect::<Vec<_>>()
        })
        .collect();
    println!(
        "{count} random trials, capt, synchronized at {max_speed} m/s: {} pairs within 2 r_d + \
         2 m",
        samples.len()
    );
    envelope("relative displacement (m)", &samples, |s| s.0, 2.0);
    envelope("relative peak speed (m/s)", &samples, |s| s.1, 0.1);
    envelope(
        "relative speed at the planned closest approach (m/s)",
        &samples,
        |s| s.3,
        0.1,
    );

    let worst = samples
        .iter()
        .map(|s| s.2)
        .fold(f64::NEG_INFINITY, f64::max);
    println!();
    println!(
        "largest loss {worst:.4} m; correlation of loss with relative displacement {:.3}, with \
         relative peak speed {:.3}",
        pearson(&samples, |s| s.0),
        pearson(&samples, |s| s.1)
    );
    println!(
        "correlation with the relative speed at the planned closest approach {:.3}",
        pearson(&samples, |s| s.3)
    );
    covering_line("relative displacement", "m", &samples, |s| s.0, 2.0);
    covering_line("relative peak speed", "m/s", &samples, |s| s.1, 0.1);
    covering_line("speed at closest approach", "m/s", &samples, |s| s.3, 0.1);

    // The adopted margin against each bin's worst loss, at the bin's lower edge (where the
    // margin is least).
    let margin = regroup_plan::FLIGHT_MARGIN;
    println!();
    println!("the adopted flight margin, {margin}, against each relative-peak-speed bin:");
    println!(
        "| relative peak speed (m/s) | worst loss (m) | margin at the lower edge (m) | ratio |"
    );
    println!("| ---: | ---: | ---: | ---: |");
    let mut least_ratio = f64::INFINITY;
    for (middle, worst, _) in binned(&samples, |s| s.1, 0.1) {
        let edge = middle - 0.05;
        let m = (margin.base + margin.per_speed * edge).min(margin.cap);
        let ratio = if worst > 0.0 {
            m / worst
        } else {
            f64::INFINITY
        };
        least_ratio = least_ratio.min(ratio);
        println!(
            "| {edge:.1}-{:.1} | {worst:.4} | {m:.3} | {ratio:.2} |",
            edge + 0.1
        );
    }
    println!("least ratio of margin to worst loss: {least_ratio:.2}");
}

/// ds/dtau of the min-jerk profile s = 10 tau^3 - 15 tau^4 + 6 tau^5 where s = `fraction`
/// (tau found by bisection; s is increasing).
fn min_jerk_rate_at(fraction: f64) -> f64 {
    let s = |t: f64| t * t * t * (10.0 - 15.0 * t + 6.0 * t * t);
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if s(mid) < fraction {
            lo = mid
        } else {
            hi = mid
        }
    }
    let t = 0.5 * (lo + hi);
    30.0 * t * t * (1.0 - t) * (1.0 - t)
}

/// The margin a + b x covering every loss: b from the least-squares line through the origin
/// and the per-bin worst losses, a the largest residual above b x; printed with its smallest
/// headroom (margin - loss, 0 at the pair that sets a).
fn covering_line(
    what: &str,
    unit: &str,
    samples: &[Sample],
    key: impl Fn(&Sample) -> f64 + Copy,
    width: f64,
) {
    let bins = binned(samples, key, width);
    let (sxy, sxx) = bins
        .iter()
        .filter(|b| b.2 > 0)
        .fold((0.0, 0.0), |(sxy, sxx), &(x, worst, _)| {
            (sxy + x * worst, sxx + x * x)
        });
    let b = if sxx > 0.0 { sxy / sxx } else { 0.0 };
    let a = samples
        .iter()
        .map(|s| s.2 - b * key(s))
        .fold(f64::NEG_INFINITY, f64::max)
        .max(0.0);
    let residual = samples
        .iter()
        .map(|s| a + b * key(s) - s.2)
        .fold(f64::INFINITY, f64::min);
    let largest = samples.iter().map(key).fold(0.0, f64::max);
    println!(
        "covering margin against {what}: {a:.4} m + {b:.5} m per {unit}; at the largest \
         {what} seen ({largest:.2} {unit}): {:.3} m; smallest headroom under it: {residual:.4} m",
        a + b * largest
    );
}

/// Per bin of `key` (width `width`): the bin's middle, the worst loss, the count.
fn binned(samples: &[Sample], key: impl Fn(&Sample) -> f64, width: f64) -> Vec<(f64, f64, usize)> {
    let mut bins: std::collections::BTreeMap<u64, (f64, usize)> = Default::default();
    for s in samples {
        let k = (key(s) / width).floor().max(0.0) as u64;
        let e = bins.entry(k).or_insert((f64::NEG_INFINITY, 0));
        e.0 = e.0.max(s.2);
        e.1 += 1;
    }
    bins.into_iter()
        .map(|(k, (worst, n))| ((k as f64 + 0.5) * width, worst, n))
        .collect()
}

fn envelope(what: &str, samples: &[Sample], key: impl Fn(&Sample) -> f64, width: f64) {
    println!();
    println!("| {what} | pairs | worst loss (m) |");
    println!("| ---: | ---: | ---: |");
    for (middle, worst, n) in binned(samples, key, width) {
        println!(
            "| {:.2}-{:.2} | {n} | {worst:.4} |",
            middle - width / 2.0,
            middle + width / 2.0
        );
    }
}

fn pearson(samples: &[Sample], key: impl Fn(&Sample) -> f64) -> f64 {
    let n = samples.len() as f64;
    if n < 2.0 {
        return 0.0;
    }
    let (mx, my) = samples
        .iter()
        .fold((0.0, 0.0), |(x, y), s| (x + key(s) / n, y + s.2 / n));
    let (sxy, sxx, syy) = samples.iter().fold((0.0, 0.0, 0.0), |(a, b, c), s| {
        let (dx, dy) = (key(s) - mx, s.2 - my);
        (a + dx * dy, b + dx * dx, c + dy * dy)
    });
    sxy / (sxx * syy).sqrt().max(f64::MIN_POSITIVE)
}
