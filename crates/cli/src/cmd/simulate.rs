//! `regroup simulate`: plan, fly the plan through the nonlinear model with the LQR-I, measure.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use regroup_core::number;
use regroup_metrics::Metrics;
use regroup_mission::SimWorld;
use regroup_sim::{ReferenceKind, SimError, SimParams, Trace};
use serde::Serialize;

use super::plan::{PlannerArgs, SeparationJson, TargetJson, choose, supervisor, warn_if_invalid};
use super::{print_json, print_text, write_atomically};
use crate::UsageError;
use crate::table::Table;

/// The reference, as a command-line value.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Reference {
    /// The paper's: every reference jumps to its target slot at t = 0.
    Step,
    /// All references slide along their straight segments on one shared minimum-jerk profile.
    Synchronized,
}

/// Arguments of `regroup simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scenario name (`regroup scenarios` lists them) or a .toml or .json file.
    #[arg(value_name = "SCENARIO")]
    scenario: String,
    #[command(flatten)]
    planner: PlannerArgs,
    /// How the references move: `step` (the paper) or `synchronized` [default: step, and
    /// synchronized with --safe, whose check is for synchronized moves].
    #[arg(long, value_enum)]
    reference: Option<Reference>,
    /// Peak reference speed of the longest move with `--reference synchronized`, m/s.
    #[arg(long, value_name = "M_PER_S", default_value_t = 1.0)]
    max_speed: f64,
    /// RK4 step, s.
    #[arg(long, value_name = "SECONDS", default_value_t = 1e-3)]
    dt: f64,
    /// Thrust-to-weight ratio of each drone: each rotor gives between 0 and this times its
    /// share of the weight (must exceed 1; docs/FLIGHT.md).
    #[arg(long, value_name = "RATIO", default_value_t = 2.0)]
    thrust_to_weight: f64,
    /// Stop here if the swarm has not settled, s.
    #[arg(long, value_name = "SECONDS", default_value_t = 120.0)]
    time_limit: f64,
    /// Samples kept per second (1 / (rate x dt) must be a whole number). A sample costs about
    /// 100 bytes per drone: lower it for very large swarms.
    #[arg(long, value_name = "HZ", default_value_t = 100.0)]
    sample_rate: f64,
    /// List D_C only for the pairs that came within this many metres (default: every pair for
    /// up to 200 survivors, 10 m beyond, where the full list has n^2 / 2 entries).
    #[arg(long, value_name = "METRES")]
    pairs_within: Option<f64>,
    /// Write every drone's samples to this CSV file: t,drone,slot,x,y,z,vx,vy,vz,power (slot:
    /// the one it is flying to, which changes when a failure during the flight is replanned).
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Print JSON on stdout instead of text.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct SimulationJson<'a> {
    planner: &'static str,
    scenario: &'a str,
    reference: &'static str,
    assignment: Vec<TargetJson>,
    /// The plan's separation check (synchronized straight moves), before flying it.
    separation: SeparationJson,
    /// With `--safe`: what was changed to get a certified first plan (as `plan --safe --json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    repair: Option<&'a str>,
    /// One entry per failure during the flight: who failed, and the new plan.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    replans: Vec<ReplanJson<'a>>,
    metrics: MetricsJson,
}

#[derive(Serialize)]
struct ReplanJson<'a> {
    time_s: f64,
    failed: Vec<usize>,
    planner: &'static str,
    assignment: Vec<TargetJson>,
    separation: SeparationJson,
    /// With `--safe`: what was changed to get this replan certified.
    #[serde(skip_serializing_if = "Option::is_none")]
    repair: Option<&'a str>,
}

#[derive(Serialize)]
struct PairJson {
    p: usize,
    q: usize,
    distance: f64,
}

#[derive(Serialize)]
struct MetricsJson {
    /// `null`: `pair_min_distance` lists every pair; a number: only those that came that close.
    pairs_within: Option<f64>,
    min_separation: Option<f64>,
    min_separation_pair: Option<[usize; 2]>,
    pair_min_distance: Vec<PairJson>,
    distance_flown: f64,
    distance_planned: f64,
    max_distance: f64,
    kinetic_energy: f64,
    energy: f64,
    settled: bool,
    settle_time_s: Option<f64>,
}

impl MetricsJson {
    fn new(m: &Metrics) -> Self {
        MetricsJson {
            pairs_within: m.pairs_within,
            min_separation: m.min_separation.map(|p| p.distance),
            min_separation_pair: m.min_separation.map(|p| [number(p.p), number(p.q)]),
            pair_min_distance: m
                .pairs
                .iter()
                .map(|p| PairJson {
                    p: number(p.p),
                    q: number(p.q),
                    distance: p.distance,
                })
                .collect(),
            distance_flown: m.distance_flown,
            distance_planned: m.distance_planned,
            max_distance: m.max_distance,
            kinetic_energy: m.kinetic_energy,
            energy: m.energy,
            settled: m.settle_time_s.is_some(),
            settle_time_s: m.settle_time_s,
        }
    }
}

/// Plans, simulates and measures one scenario.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let scenario = regroup_core::load(&args.scenario)?;
    let planner = choose(&args.planner)?;
    let reference = match (args.reference, args.planner.safe) {
        (Some(Reference::Step), true) => {
            return Err(UsageError(
                "--safe certifies synchronized straight-line moves; it cannot be combined with \
                 --reference step, under which drones do not move in step"
                    .into(),
            )
            .into());
        }
        (Some(r), _) => r,
        (None, true) => Reference::Synchronized,
        (None, false) => Reference::Step,
    };
    let params = SimParams {
        reference: match reference {
            Reference::Step => ReferenceKind::Step,
            Reference::Synchronized => ReferenceKind::Synchronized {
                max_speed: args.max_speed,
            },
        },
        dt: args.dt,
        sample_rate_hz: args.sample_rate,
        time_limit_s: args.time_limit,
        quad: regroup_sim::QuadParams {
            thrust_to_weight: args.thrust_to_weight,
            ..regroup_sim::QuadParams::default()
        },
        ..SimParams::default()
    };
    let controller = regroup_sim::Controller::design(&params.quad, &params.weights)
        .map_err(|e| crate::InputOr::classify(SimError::from(e)))?;
    // The mission layer plans at t = 0 and replans after every failure during the flight,
    // with the same planner, fill policy and `--safe`.
    let supervisor = supervisor(planner, &args.planner, params.reference);
    // A progress bar in simulated seconds, for long flights; indicatif draws nothing when
    // stderr is not a terminal. Its length is a guess of 20 s that is stretched if the flight
    // runs longer.
    let bar = indicatif::ProgressBar::new(200);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{elapsed_precise} [{bar:40}] t = {msg} s simulated",
        )
        .expect("a valid template")
        .progress_chars("=> "),
    );
    let mut world = SimWorld::new(&scenario, &params, &controller).with_progress(|t| {
        let tenths = (t * 10.0).round() as u64;
        if tenths > bar.length().unwrap_or(0) {
            bar.set_length(tenths);
        }
        bar.set_position(tenths);
        bar.set_message(format!("{t:.1}"));
    });
    let flown = supervisor.run(&scenario, &mut world);
    bar.finish_and_clear();
    let log = flown?;
    let trace = world.finish()?;
    for decision in &log.decisions {
        if let Some(change) = &decision.repair {
            eprintln!("regroup: --safe: {change}");
        }
    }
    let plan = &log.decisions[0].plan;
    for decision in log.decisions.iter().skip(1) {
        let replanned = &decision.plan;
        let failed: Vec<usize> = decision.failed.iter().map(|d| d.drone).collect();
        eprintln!(
            "regroup: t = {} s: drone(s) {} failed; replanned with {}: {} drones to slots {}",
            decision.time_s,
            super::number_list(&failed),
            replanned.planner,
            replanned.assignment.len(),
            super::number_list(
                &replanned
                    .assignment
                    .iter()
                    .map(|t| t.slot)
                    .collect::<Vec<_>>()
            )
        );
        warn_if_invalid(replanned);
    }
    if let Some(h) = args.pairs_within
        && !(h.is_finite() && h > 0.0)
    {
        return Err(UsageError(format!(
            "--pairs-within must be a positive number of metres, not {h}"
        ))
        .into());
    }
    let pairs_within = args.pairs_within.or_else(|| {
        (plan.assignment.len() > 200).then(|| {
            eprintln!(
                "regroup: listing D_C only for the pairs that came within 10 m (--pairs-within)"
            );
            10.0
        })
    });
    let metrics = regroup_metrics::evaluate(plan, &trace, pairs_within);
    if let Some(path) = &args.trace {
        write_atomically(path, |out| write_trace_csv(&trace, out))?;
        eprintln!("regroup: wrote the trace to {}", path.display());
    }
    if !trace.settled {
        eprintln!(
            "regroup: warning: not every drone settled within {} s",
            args.time_limit
        );
    }
    for event in &log.unreached_events {
        eprintln!(
            "regroup: warning: the failure of drone(s) {} at t = {} s did not happen: the flight \
             ended first (--time-limit {} s)",
            super::number_list(&event.drones),
            event.time_s,
            args.time_limit
        );
    }
    if args.json {
        print_json(&SimulationJson {
            planner: plan.planner.name(),
            scenario: scenario.name(),
            reference: params.reference.name(),
            assignment: TargetJson::all(plan),
            separation: SeparationJson::of(plan),
            repair: log.decisions[0].repair.as_deref(),
            replans: log
                .decisions
                .iter()
                .skip(1)
                .map(|d| ReplanJson {
                    time_s: d.time_s,
                    failed: d.failed.iter().map(|f| number(f.drone)).collect(),
                    planner: d.plan.planner.name(),
                    assignment: TargetJson::all(&d.plan),
                    separation: SeparationJson::of(&d.plan),
                    repair: d.repair.as_deref(),
                })
                .collect(),
            metrics: MetricsJson::new(&metrics),
        })?;
    } else {
        print_text(&to_text(
            scenario.name(),
            plan.planner.name(),
            params.reference.name(),
            &metrics,
            scenario.min_separation(),
        ))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// One row per drone per sample; refuses a non-finite number rather than write it.
fn write_trace_csv(trace: &Trace, out: &mut dyn Write) -> anyhow::Result<()> {
    writeln!(out, "t,drone,slot,x,y,z,vx,vy,vz,power")?;
    for (k, t) in trace.times.iter().enumerate() {
        for d in &trace.drones {
            // A drone that failed during the flight has no rows after it left.
            let (Some(p), Some(v), Some(power)) =
                (d.position.get(k), d.velocity.get(k), d.power.get(k))
            else {
                continue;
            };
            // The slot of the latest phase begun by now that the drone flies in.
            let slot = trace
                .phases
                .iter()
                .rev()
                .filter(|phase| phase.start_s <= *t)
                .find_map(|phase| {
                    phase
                        .legs
                        .binary_search_by_key(&d.drone, |leg| leg.drone)
                        .ok()
                        .map(|i| phase.legs[i].slot)
                })
                .unwrap_or(d.slot);
            let values = [*t, p.x, p.y, p.z, v.x, v.y, v.z, *power];
            if let Some(bad) = values.iter().find(|x| !x.is_finite()) {
                anyhow::bail!(
                    "drone {} at t = {t} s has a non-finite value ({bad}); the trace was not written",
                    number(d.drone)
                );
            }
            writeln!(
                out,
                "{},{},{},{},{},{},{},{},{},{}",
                values[0],
                number(d.drone),
                number(slot),
                values[1],
                values[2],
                values[3],
                values[4],
                values[5],
                values[6],
                values[7]
            )?;
        }
    }
    Ok(())
}

fn to_text(scenario: &str, planner: &str, reference: &str, m: &Metrics, required: f64) -> String {
    let mut out = format!("{scenario}: planner {planner}, reference {reference}\n\n");
    let mut table = Table::new(&["p", "q", "D_C (m)"]);
    for p in &m.pairs {
        table.row(vec![
            number(p.p).to_string(),
            number(p.q).to_string(),
            format!("{:.4}", p.distance),
        ]);
    }
    if !m.pairs.is_empty() {
        out.push_str(&table.render());
        out.push('\n');
    }
    if let Some(worst) = m.min_separation {
        out.push_str(&format!(
            "min separation D_C   {:.4} m (drones {} and {} at t = {:.2} s); 2 r_d = {} m: {}\n",
            worst.distance,
            number(worst.p),
            number(worst.q),
            worst.time_s,
            required,
            if worst.distance > required {
                "no collision"
            } else {
                "COLLISION"
            }
        ));
    }
    out.push_str(&format!(
        "D_T planned          {:.4} m\nD_T flown            {:.4} m\nD_M                  {:.4} m\n\
         KE                   {:.4} J\nE                    {:.4} J\nsettled              {}\n",
        m.distance_planned,
        m.distance_flown,
        m.max_distance,
        m.kinetic_energy,
        m.energy,
        m.settle_time_s
            .map_or("no (time limit)".to_owned(), |t| format!("at {t:.2} s")),
    ));
    out
}
