//! `regroup bench`: time the planners on seeded random instances (or given scenarios), on this
//! machine.

use anyhow::Context as _;
use std::process::ExitCode;
use std::time::Instant;

use regroup_core::Scenario;
use regroup_core::generate::random_pairing;
use regroup_plan::{FillPolicy, Plan, Planner, PlannerKind, Problem};
use serde::Serialize;

use super::{print_json, print_text};
use crate::UsageError;
use crate::table::Table;

pub fn parse_planner(name: &str) -> Result<PlannerKind, String> {
    PlannerKind::from_name(name).ok_or_else(|| format!("unknown planner {name:?}"))
}

/// The generated instances of `regroup bench`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Layout {
    /// n drones to n slots, both at random points of a 1 km square.
    Random,
    /// A grid 4 m apart with 10 % failed anywhere; the survivors fill slots 1..N.
    FillFirst,
    /// The same grid with 30 % failed anywhere.
    #[value(name = "fill-first-30")]
    FillFirst30,
    /// The same grid with the 10 % failed in one region.
    Cluster,
    /// A sphere whose closest slots are 4 m apart, 10 % failed, fill-first (3D).
    Sphere,
    /// A ring whose neighbouring slots are 4 m apart, 10 % failed, fill-first: the survivors
    /// shift round it in one long chain.
    Ring,
}

/// A fill-first instance of `n` slots (see [`Layout`]).
fn closing_ranks(n: usize, seed: u64, layout: Layout) -> anyhow::Result<Scenario> {
    use regroup_core::generate::{GenerateOptions, Shape, cluster_failures, generate};
    let (shape, fail_fraction, name) = match layout {
        Layout::Random | Layout::FillFirst => (Shape::Grid, 0.1, "fill-first"),
        Layout::FillFirst30 => (Shape::Grid, 0.3, "fill-first-30"),
        Layout::Cluster => (Shape::Grid, 0.1, "cluster"),
        Layout::Sphere => (Shape::Sphere, 0.1, "sphere"),
        Layout::Ring => (Shape::Ring, 0.1, "ring"),
    };
    let mut spec = generate(&GenerateOptions {
        shape,
        drones: n,
        spacing: 4.0,
        fail_fraction,
        seed,
    })?;
    if layout == Layout::Cluster {
        cluster_failures(&mut spec, seed);
    }
    let name = format!("{name}-{n}");
    spec.name = Some(name.clone());
    Ok(Scenario::from_spec(spec, "bench", &name)?)
}

/// Arguments of `regroup bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Numbers of drones, comma-separated: each instance is n drones at random points of a 1 km
    /// square (a jittered grid) to n other random points, or with `--layout` a formation of n
    /// slots whose survivors must close ranks.
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "100,1000",
        allow_hyphen_values = true
    )]
    n: Vec<usize>,
    /// The generated instances: `random` (drones to slots at random points), or a formation of
    /// n slots whose survivors fill slots 1..N after failures: `fill-first` (a grid 4 m apart
    /// with 10 % failed anywhere), `fill-first-30` (30 % failed), `cluster` (the 10 % in one
    /// region), `sphere` or `ring` (closest slots 4 m apart, 10 % failed).
    #[arg(long, value_enum, default_value = "random")]
    layout: Layout,
    /// Time these scenarios (files or built-in names, comma-separated) instead of generated
    /// instances.
    #[arg(long, value_delimiter = ',', conflicts_with_all = ["n", "seed", "layout"])]
    scenario: Vec<String>,
    /// Planners, comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "min-total,min-max,capt", value_parser = parse_planner)]
    planner: Vec<PlannerKind>,
    /// Timed runs per instance; the median is reported.
    #[arg(long, default_value_t = 3, allow_hyphen_values = true)]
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
    /// The scenario's name.
    scenario: String,
    n: usize,
    planner: &'static str,
    /// The whole plan: the search, the plan's totals, validity check and separation certificate.
    median_time_s: f64,
    /// The planner's search alone (what a bare assignment solver does).
    median_solve_time_s: f64,
    /// Whether the plan passed the validity check (every survivor on a slot of its own, the
    /// slots the fill policy asks for): tps's can fail it, and then its totals are those of a
    /// plan that cannot be flown, not comparable with the others'.
    valid: bool,
    total_distance: f64,
    max_distance: f64,
    sum_squared_distance: f64,
}

/// Times the planners.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    if args.repeat == 0 || args.n.contains(&0) {
        return Err(UsageError("--repeat and every --n must be at least 1".into()).into());
    }
    let most = regroup_core::generate::MAX_GENERATED;
    if let Some(n) = args.n.iter().find(|&&n| n > most) {
        return Err(
            UsageError(format!("--n must be at most {most} (ten million), not {n}")).into(),
        );
    }
    let scenarios: Vec<Scenario> = if args.scenario.is_empty() {
        args.n
            .iter()
            .map(|&n| match args.layout {
                Layout::Random => Ok(random_pairing(n, args.seed)?),
                layout => closing_ranks(n, args.seed, layout),
            })
            .collect::<anyhow::Result<_>>()?
    } else {
        args.scenario
            .iter()
            .map(|name| regroup_core::load(name))
            .collect::<Result<_, _>>()?
    };
    let median = |mut times: Vec<f64>| {
        times.sort_by(f64::total_cmp);
        times[times.len() / 2]
    };
    let mut rows = Vec::new();
    let bar = crate::progress::bar(
        (scenarios.len() * args.planner.len() * args.repeat) as u64,
        "{elapsed_precise} [{bar:40}] {pos}/{len} runs {msg}",
    );
    for scenario in &scenarios {
        let n = scenario.survivor_count();
        for &kind in &args.planner {
            let planner = kind.with_defaults();
            bar.set_message(format!("{}, {kind}", scenario.name()));
            // min-energy's energy table is flown once per model and kept (1-3 s, more for wide
            // formations): made ready here, untimed, so that every run times the planning alone
            // (with --repeat 1 the first run would otherwise time the flights too).
            if kind == PlannerKind::MinEnergy
                && regroup_plan::min_energy::can_plan(scenario, FillPolicy::First)
            {
                let problem = Problem::new(scenario, FillPolicy::First);
                if regroup_plan::min_energy::is_planar(&problem) {
                    let started = Instant::now();
                    regroup_plan::min_energy::table_for(
                        &regroup_sim::SimParams::default(),
                        regroup_plan::min_energy::longest_move(&problem),
                    )
                    .with_context(|| format!("scenario {}, {kind}", scenario.name()))?;
                    bar.suspend(|| {
                        crate::note!(
                            "regroup: {}: min-energy's energy table ready in {:.1} s (flown, or \
                             read from the cache; not in the times below)",
                            scenario.name(),
                            started.elapsed().as_secs_f64()
                        )
                    });
                }
            }
            let (mut times, mut solve_times) = (Vec::new(), Vec::new());
            let mut plan = None;
            for _ in 0..args.repeat {
                // One run timed in two parts, the search and then the plan built from its
                // solution (totals, validity check, certificate), so the search alone is never
                // longer than the whole: per run it is a part of it, and so are the medians.
                let started = Instant::now();
                let problem = Problem::new(scenario, FillPolicy::First);
                let solution = planner
                    .solve(&problem)
                    .with_context(|| format!("scenario {}, {kind}", scenario.name()))?;
                let searched = started.elapsed().as_secs_f64();
                let built = Plan::from_solution(&problem, kind, planner.parameters(), solution);
                times.push(started.elapsed().as_secs_f64());
                solve_times.push(searched);
                plan = Some(built);
                bar.inc(1);
            }
            let plan = plan.expect("at least one run");
            if !plan.valid() {
                bar.suspend(|| {
                    eprintln!(
                        "regroup: warning: {}, {kind}: the plan is not valid ({}); its D_T, D_M \
                         and sum of squares are those of a plan that cannot be flown",
                        scenario.name(),
                        plan.problems.join("; ")
                    )
                });
            }
            let (time, solve_time) = (median(times), median(solve_times));
            bar.suspend(|| {
                crate::note!(
                    "regroup: {}, n = {n}, {kind}: {time:.4} s (search {solve_time:.4} s)",
                    scenario.name()
                )
            });
            rows.push(Row {
                scenario: scenario.name().to_owned(),
                n,
                planner: kind.name(),
                median_time_s: time,
                median_solve_time_s: solve_time,
                valid: plan.valid(),
                total_distance: plan.total_distance,
                max_distance: plan.max_distance,
                sum_squared_distance: plan.sum_squared_distance,
            });
        }
    }
    bar.finish_and_clear();
    if args.json {
        print_json(&rows)?;
    } else {
        let mut table = Table::new(&[
            "scenario",
            "n",
            "planner",
            "median time (s)",
            "search alone (s)",
            "valid",
            "D_T (m)",
            "D_M (m)",
            "sum sq (m^2)",
        ]);
        for r in &rows {
            table.row(vec![
                r.scenario.clone(),
                r.n.to_string(),
                r.planner.to_owned(),
                format!("{:.6}", r.median_time_s),
                format!("{:.6}", r.median_solve_time_s),
                if r.valid { "yes" } else { "NO" }.to_owned(),
                format!("{:.3}", r.total_distance),
                format!("{:.3}", r.max_distance),
                format!("{:.1}", r.sum_squared_distance),
            ]);
        }
        print_text(&table.render())?;
    }
    Ok(ExitCode::SUCCESS)
}
