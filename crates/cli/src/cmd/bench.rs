//! `regroup bench`: time the planners on seeded random instances, on this machine.

use std::process::ExitCode;
use std::time::Instant;

use regroup_core::generate::random_pairing;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use serde::Serialize;

use super::{print_json, print_text};
use crate::UsageError;
use crate::table::Table;

fn parse_planner(name: &str) -> Result<PlannerKind, String> {
    PlannerKind::from_name(name).ok_or_else(|| format!("unknown planner {name:?}"))
}

/// Arguments of `regroup bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Numbers of drones, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "100,1000")]
    n: Vec<usize>,
    /// Planners, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "min-total,min-max,capt", value_parser = parse_planner)]
    planner: Vec<PlannerKind>,
    /// Timed runs per instance; the median is reported.
    #[arg(long, default_value_t = 3)]
    repeat: usize,
    /// Seed of the instances.
    #[arg(long, default_value_t = 42)]
    seed: u64,
    /// Print JSON on stdout instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Row {
    n: usize,
    planner: &'static str,
    median_time_s: f64,
    total_distance: f64,
    max_distance: f64,
    sum_squared_distance: f64,
}

/// Times the planners.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    if args.repeat == 0 || args.n.contains(&0) {
        return Err(UsageError("--repeat and every --n must be at least 1".into()).into());
    }
    let mut rows = Vec::new();
    for &n in &args.n {
        let scenario = random_pairing(n, args.seed)?;
        for &kind in &args.planner {
            let planner = kind.with_defaults();
            let mut times = Vec::new();
            let mut plan = None;
            for _ in 0..args.repeat {
                let started = Instant::now();
                plan = Some(planner.plan(&scenario, FillPolicy::First)?);
                times.push(started.elapsed().as_secs_f64());
            }
            times.sort_by(f64::total_cmp);
            let plan = plan.expect("at least one run");
            eprintln!("regroup: n = {n}, {kind}: {:.4} s", times[times.len() / 2]);
            rows.push(Row {
                n,
                planner: kind.name(),
                median_time_s: times[times.len() / 2],
                total_distance: plan.total_distance,
                max_distance: plan.max_distance,
                sum_squared_distance: plan.sum_squared_distance,
            });
        }
    }
    if args.json {
        print_json(&rows)?;
    } else {
        let mut table = Table::new(&[
            "n",
            "planner",
            "median time (s)",
            "D_T (m)",
            "D_M (m)",
            "sum sq (m^2)",
        ]);
        for r in &rows {
            table.row(vec![
                r.n.to_string(),
                r.planner.to_owned(),
                format!("{:.6}", r.median_time_s),
                format!("{:.3}", r.total_distance),
                format!("{:.3}", r.max_distance),
                format!("{:.1}", r.sum_squared_distance),
            ]);
        }
        print_text(&table.render())?;
    }
    Ok(ExitCode::SUCCESS)
}
