//! How planning and simulation time grow with the number of drones: measures the exact planners
//! on seeded random instances (n drones in a 1 km square to n random slots), capt and min-total
//! on fill-first grids (a grid 4 m apart with 10 % failed, the survivors closing ranks to fill
//! slots 1..N: `regroup generate grid --n N --spacing 4 --fail-fraction 0.1`), and the simulator
//! (n drones each 1 m from its slot, 100 steps of 1 ms), fits a line to log(time) against log(n), and draws both on a
//! log-log plot, `docs/scaling.svg`.
//!
//! Run: `cargo run --release -p regroup-report --example scaling` (a few minutes).

use std::time::Instant;

use plotters::prelude::*;
use regroup_core::Scenario;
use regroup_core::generate::{GenerateOptions, Shape, generate, random_pairing};
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::{Leg, SimParams, simulate};

fn median_time(mut f: impl FnMut(), repeat: usize) -> f64 {
    let mut times: Vec<f64> = (0..repeat)
        .map(|_| {
            let started = Instant::now();
            f();
            started.elapsed().as_secs_f64()
        })
        .collect();
    times.sort_by(f64::total_cmp);
    times[times.len() / 2]
}

/// Least-squares slope and intercept of log10(t) on log10(n).
fn fit(points: &[(f64, f64)]) -> (f64, f64) {
    let xs: Vec<f64> = points.iter().map(|p| p.0.log10()).collect();
    let ys: Vec<f64> = points.iter().map(|p| p.1.log10()).collect();
    let n = xs.len() as f64;
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    let slope = sxy / sxx;
    (slope, my - slope * mx)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let sizes = [250, 500, 1000, 2000, 4000, 8000];
    let mut series: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for kind in [
        PlannerKind::MinTotal,
        PlannerKind::MinMax,
        PlannerKind::Capt,
    ] {
        let planner = kind.with_defaults();
        let points: Vec<(f64, f64)> = sizes
            .iter()
            .map(|&n| {
                let scenario = random_pairing(n, 42).unwrap();
                let t = median_time(
                    || {
                        planner.plan(&scenario, FillPolicy::First).unwrap();
                    },
                    3,
                );
                eprintln!("{kind} n={n}: {t:.4} s");
                (n as f64, t)
            })
            .collect();
        series.push((format!("plan: {kind}"), points));
    }
    // Survivors closing ranks (issue 15): the fill-first grid. min-max is left out: its second
    // stage does not scale there yet (BENCHMARKS.md).
    for kind in [PlannerKind::MinTotal, PlannerKind::Capt] {
        let planner = kind.with_defaults();
        let points: Vec<(f64, f64)> = [1000, 2000, 4000, 8000, 16_000]
            .iter()
            .map(|&n| {
                let spec = generate(&GenerateOptions {
                    shape: Shape::Grid,
                    drones: n,
                    spacing: 4.0,
                    fail_fraction: 0.1,
                    seed: 1,
                })
                .unwrap();
                let scenario = Scenario::from_spec(spec, "scaling", "grid").unwrap();
                let t = median_time(
                    || {
                        planner.plan(&scenario, FillPolicy::First).unwrap();
                    },
                    3,
                );
                eprintln!("{kind} fill-first n={n}: {t:.4} s");
                (n as f64, t)
            })
            .collect();
        series.push((format!("plan: {kind}, fill-first grid"), points));
    }
    let params = SimParams {
        time_limit_s: 0.1,
        settle_distance_m: -1.0,
        ..SimParams::default()
    };
    let sim_points: Vec<(f64, f64)> = [10, 100, 1000, 10_000]
        .iter()
        .map(|&n| {
            // Each drone 1 m from its slot: long step moves would make the step reference
            // diverge (see `regroup simulate --reference synchronized` for long moves).
            let mut spec = generate(&GenerateOptions {
                shape: Shape::Grid,
                drones: n,
                spacing: 4.0,
                fail_fraction: 0.0,
                seed: 1,
            })
            .unwrap();
            spec.failure.positions = Some(
                spec.formation
                    .slots
                    .iter()
                    .map(|s| vec![s[0] + 1.0, s[1]])
                    .collect(),
            );
            let scenario = Scenario::from_spec(spec, "scaling", "grid").unwrap();
            // Drone k back to slot k, given rather than planned: planning is not what is timed.
            let legs: Vec<Leg> = (0..n)
                .map(|k| Leg {
                    drone: k,
                    slot: k,
                    from: scenario.positions()[k],
                    to: scenario.formation().slots()[k],
                })
                .collect();
            let t = median_time(
                || {
                    simulate(&legs, &params).unwrap();
                },
                3,
            );
            eprintln!("simulate n={n}: {t:.4} s");
            (n as f64, t)
        })
        .collect();
    series.push(("simulate 100 steps".to_owned(), sim_points));

    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 620)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(
                "regroup: time against the number of drones (log-log)",
                ("sans-serif", 20),
            )
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d((5f64..20_000f64).log_scale(), (1e-5f64..100f64).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("drones n")
            .y_desc("time (s)")
            .label_style(("sans-serif", 13))
            .draw()?;
        let colours = [
            RGBColor(31, 119, 180),
            RGBColor(214, 39, 40),
            RGBColor(44, 160, 44),
            RGBColor(148, 103, 189),
            RGBColor(255, 127, 14),
            RGBColor(23, 190, 207),
        ];
        for (k, (name, points)) in series.iter().enumerate() {
            let (slope, _) = fit(points);
            let colour = colours[k % colours.len()];
            println!("{name}: fitted slope {slope:.2}");
            chart
                .draw_series(LineSeries::new(
                    points.iter().copied(),
                    colour.stroke_width(2),
                ))?
                .label(format!("{name} (slope {slope:.2})"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], colour.stroke_width(2))
                });
            chart.draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .label_font(("sans-serif", 13))
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .draw()?;
        root.present()?;
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/scaling.svg");
    std::fs::write(&path, svg)?;
    println!("wrote {}", path.display());
    Ok(())
}
