//! `regroup simulate`: plan, fly the plan through the nonlinear model with the LQR-I, measure.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use regroup_core::number;
use regroup_metrics::Metrics;
use regroup_mission::SimWorld;
use regroup_sim::{ReferenceKind, SimError, SimParams, Trace};
use serde::Serialize;

use super::plan::{PlannerArgs, choose, note_if_slow, supervisor, warn_if_invalid};
use super::{print_json, print_text, write_atomically};
use crate::UsageError;
use crate::table::{Table, fixed};
use regroup_metrics::json::MetricsJson;
use regroup_plan::json::{RepairJson, SeparationJson, TargetJson};

/// The reference, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Reference {
    /// The paper's: every reference jumps to its target slot at t = 0.
    Step,
    /// All references slide along their straight segments on one shared minimum-jerk profile.
    Synchronized,
}

impl Reference {
    /// The reference a run flies: `--reference` if given, else synchronized under `--safe` and
    /// the paper's step otherwise. `--safe` with `--reference step` is refused: the separation
    /// certificate is for synchronized moves (`simulate`, `view` and `report` alike).
    pub fn chosen(reference: Option<Reference>, safe: bool) -> Result<Reference, UsageError> {
        match (reference, safe) {
            (Some(Reference::Step), true) => Err(UsageError(
                "--safe certifies synchronized straight-line moves; it cannot be combined with \
                 --reference step, under which drones do not move in step"
                    .into(),
            )),
            (Some(r), _) => Ok(r),
            (None, true) => Ok(Reference::Synchronized),
            (None, false) => Ok(Reference::Step),
        }
    }

    /// The simulator's reference, synchronized ones at `--max-speed` (m/s, default 1); the step
    /// reference has no speed, so a `--max-speed` given with it is refused rather than ignored.
    pub fn with_speed(self, max_speed: Option<f64>) -> Result<ReferenceKind, UsageError> {
        match (self, max_speed) {
            (Reference::Step, Some(_)) => Err(UsageError(
                "--max-speed sets the speed of synchronized references; under --reference step \
                 every reference jumps to its slot at t = 0, so it would be ignored"
                    .into(),
            )),
            (reference, speed) => Ok(reference.kind(speed.unwrap_or(1.0))),
        }
    }

    /// The simulator's reference, synchronized ones at peak speed `max_speed` (m/s).
    pub fn kind(self, max_speed: f64) -> ReferenceKind {
        match self {
            Reference::Step => ReferenceKind::Step,
            Reference::Synchronized => ReferenceKind::Synchronized { max_speed },
        }
    }
}

/// Arguments of `regroup simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scenario name (`regroup scenarios` lists them), a .toml or .json file, or `-`
    /// for standard input.
    #[arg(value_name = "SCENARIO")]
    scenario: String,
    #[command(flatten)]
    planner: PlannerArgs,
    /// How the references move: `step` (the paper) or `synchronized` [default: step, and
    /// synchronized with --safe, whose check is for synchronized moves].
    #[arg(long, value_enum)]
    reference: Option<Reference>,
    /// Peak reference speed of the longest move with `--reference synchronized`, m/s
    /// [default: 1]. Refused with `step`, whose references do not move.
    #[arg(long, value_name = "M_PER_S", allow_hyphen_values = true)]
    max_speed: Option<f64>,
    /// RK4 step, s.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 1e-3,
        allow_hyphen_values = true
    )]
    dt: f64,
    /// Thrust-to-weight ratio of each drone: each rotor gives between 0 and this times its
    /// share of the weight (must exceed 1; docs/FLIGHT.md).
    #[arg(
        long,
        value_name = "RATIO",
        default_value_t = 2.0,
        allow_hyphen_values = true
    )]
    thrust_to_weight: f64,
    /// Stop here if the swarm has not settled, s.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 120.0,
        allow_hyphen_values = true
    )]
    time_limit: f64,
    /// Samples kept per second (1 / (rate x dt) must be a whole number). A sample costs about
    /// 100 bytes per drone: lower it for very large swarms.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 100.0,
        allow_hyphen_values = true
    )]
    sample_rate: f64,
    /// List D_C only for the pairs that came within this many metres (default: every pair for
    /// up to 200 survivors, 10 m beyond, where the full list has n^2 / 2 entries).
    #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
    pairs_within: Option<f64>,
    /// Write every drone's samples to this CSV file: t,drone,slot,x,y,z,vx,vy,vz,power (slot:
    /// the one it is flying to, which changes when a failure during the flight is replanned).
    /// `-` writes it to stdout, and the summary to stderr.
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
    repair: Option<RepairJson<'a>>,
    /// One entry per failure during the flight: who failed, and the new plan.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    replans: Vec<ReplanJson<'a>>,
    /// With `--placement translate` or `free`: where the formation went (as `plan --json`).
    #[serde(skip_serializing_if = "Option::is_none")]
    placement: Option<regroup_plan::json::PlacementJson>,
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
    repair: Option<RepairJson<'a>>,
}

/// Plans, simulates and measures one scenario.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let scenario = regroup_core::load(&args.scenario)?;
    let reference = Reference::chosen(args.reference, args.planner.safe)?;
    super::plan::refuse_synchronized_energy_placement(
        &args.planner,
        reference == Reference::Synchronized,
    )?;
    let (scenario, placed) = super::plan::place(scenario, &args.planner)?;
    let planner = choose(&args.planner)?;
    let trace_to_stdout = args
        .trace
        .as_ref()
        .is_some_and(|p| p.as_os_str() == regroup_core::STDIN);
    if trace_to_stdout && args.json {
        return Err(UsageError(
            "--trace - and --json both write to stdout; give --trace a file name".into(),
        )
        .into());
    }
    let params = SimParams {
        reference: match (reference, args.max_speed) {
            (Reference::Step, Some(_)) => {
                return Err(UsageError(
                    "--max-speed sets the speed of synchronized references; under --reference \
                     step every reference jumps to its slot at t = 0, so it would be ignored"
                        .into(),
                )
                .into());
            }
            (Reference::Step, None) => ReferenceKind::Step,
            (Reference::Synchronized, speed) => {
                if args.planner.safe {
                    super::plan::warn_if_margin_unmeasured(speed.unwrap_or(1.0));
                }
                ReferenceKind::Synchronized {
                    max_speed: speed.unwrap_or(1.0),
                }
            }
        },
        dt: args.dt,
        sample_rate_hz: args.sample_rate,
        time_limit_s: args.time_limit,
        // The rotors' power is written only to `--trace`'s CSV.
        record_rotors: args.trace.is_some(),
        quad: regroup_sim::QuadParams {
            thrust_to_weight: args.thrust_to_weight,
            ..regroup_sim::QuadParams::default()
        },
        ..SimParams::default()
    };
    // Everything that can be refused is refused before the planning and the flight, which
    // take minutes on large swarms.
    params.validate().map_err(sim_flag)?;
    if let Some(h) = args.pairs_within
        && !(h.is_finite() && h > 0.0)
    {
        return Err(UsageError(format!(
            "--pairs-within must be a positive number of metres, not {h}"
        ))
        .into());
    }
    if let Some(path) = &args.trace {
        super::check_output_path(path)?;
    }
    let controller = regroup_sim::Controller::design(&params.quad, &params.weights)
        .map_err(|e| crate::InputOr::classify(SimError::from(e)))?;
    // The mission layer plans at t = 0 and replans after every failure during the flight,
    // with the same planner, fill policy and `--safe`.
    let supervisor = supervisor(planner, &args.planner, params.reference);
    // A progress bar in simulated seconds, for long flights. Its length is a guess of 20 s
    // that is stretched if the flight runs longer.
    note_if_slow(args.planner.planner, &scenario, args.planner.fill.into());
    let bar = crate::progress::bar(200, "{elapsed_precise} [{bar:40}] {msg}");
    // Until the flight starts, the planner runs: the bar's clock keeps ticking meanwhile.
    bar.set_message(format!(
        "planning {} survivors with {}",
        scenario.survivor_count(),
        args.planner.planner
    ));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let mut world = SimWorld::new(&scenario, &params, &controller).with_progress(|t| {
        let tenths = (t * 10.0).round() as u64;
        if tenths > bar.length().unwrap_or(0) {
            bar.set_length(tenths);
        }
        bar.set_position(tenths);
        bar.set_message(format!("t = {t:.1} s simulated"));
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
            "regroup: t = {} s: drone(s) {} failed; replanned with {}: {}",
            decision.time_s,
            super::number_list(&failed),
            replanned.planner,
            drone_to_slot(replanned)
        );
        warn_if_invalid(replanned);
    }
    let pairs_within = args.pairs_within.or_else(|| {
        (plan.assignment.len() > 200).then(|| {
            crate::note!(
                "regroup: listing D_C only for the pairs that came within 10 m (--pairs-within)"
            );
            10.0
        })
    });
    let plans: Vec<&regroup_plan::Plan> = log.decisions.iter().map(|d| &d.plan).collect();
    let metrics = regroup_metrics::evaluate_phases(&plans, &trace, pairs_within);
    if let Some(path) = &args.trace {
        write_atomically(path, |out| write_trace_csv(&trace, out))?;
        if !trace_to_stdout {
            crate::note!("regroup: wrote the trace to {}", path.display());
        }
    }
    if !trace.settled {
        // A staged repair flies several moves, each waiting for rest: it may need longer.
        let staged = log.decisions.iter().any(|d| d.plan.staging.is_some());
        eprintln!(
            "regroup: warning: not every drone settled within {} s{}",
            args.time_limit,
            if staged {
                " (the plan is flown in stages: a longer --time-limit may let it finish)"
            } else {
                ""
            }
        );
    }
    // (An event within the time limit always happens: the flight runs on to it even once the
    // swarm has settled, unless no drone is left.)
    for event in &log.unreached_events {
        eprintln!(
            "regroup: warning: the failure of drone(s) {} at t = {} s did not happen: the flight \
             ended first (--time-limit {} s, or no drone left)",
            super::number_list(&event.drones),
            regroup_core::shown(event.time_s),
            args.time_limit
        );
    }
    if args.json {
        // The stages' added reference time at the flight's own peak speed.
        let max_speed = match params.reference {
            ReferenceKind::Synchronized { max_speed } => max_speed,
            ReferenceKind::Step => 1.0,
        };
        print_json(&SimulationJson {
            planner: plan.planner.name(),
            scenario: scenario.name(),
            reference: params.reference.name(),
            assignment: TargetJson::all(plan),
            separation: SeparationJson::of(plan),
            repair: RepairJson::of(plan, log.decisions[0].repair.as_deref(), max_speed),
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
                    repair: RepairJson::of(&d.plan, d.repair.as_deref(), max_speed),
                })
                .collect(),
            placement: placed.as_ref().map(regroup_plan::json::PlacementJson::of),
            metrics: MetricsJson::new(&metrics),
        })?;
    } else {
        let text = to_text(
            scenario.name(),
            plan.planner.name(),
            params.reference.name(),
            &metrics,
            scenario.min_separation(),
        );
        if trace_to_stdout {
            eprint!("{text}");
        } else {
            print_text(&text)?;
        }
    }
    // The collision check looks at every pair that came within 2 r_d, whatever
    // `--pairs-within` listed.
    let required = scenario.min_separation();
    let closest = match metrics.pairs_within {
        Some(h) if h < required => regroup_metrics::min_separation(
            &regroup_metrics::pair_min_distances_within(&trace, required),
        ),
        _ => metrics.min_separation,
    };
    if let Some(worst) = closest.filter(|p| p.distance <= required) {
        warn_collision(&scenario, &worst, "");
        explain_certified_collision(plan.separation.certified, params.reference);
        return Ok(ExitCode::from(crate::EXIT_UNACCEPTABLE));
    }
    Ok(ExitCode::SUCCESS)
}

/// After a collision: when the plan flown was certified but the flight used the step reference,
/// why both hold (the certificate is for synchronized straight moves, which the step reference
/// does not fly), and what to fly instead.
pub fn explain_certified_collision(certified: bool, reference: regroup_sim::ReferenceKind) {
    if certified && reference == regroup_sim::ReferenceKind::Step {
        eprintln!(
            "regroup: the plan's separation check is certified for synchronized straight moves; \
             this flight used the step reference (the paper's, the default), under which each \
             drone's reference jumps to its slot and the drones do not keep to those lines or \
             times: fly it with --reference synchronized (as --safe does, docs/SAFETY.md)"
        );
    }
}

/// The closest pair of `trace` if it came within 2 r_d of `scenario`: a collision.
pub fn collision(
    scenario: &regroup_core::Scenario,
    trace: &Trace,
) -> Option<regroup_metrics::PairDistance> {
    let required = scenario.min_separation();
    regroup_metrics::min_separation(&regroup_metrics::pair_min_distances_within(trace, required))
        .filter(|p| p.distance <= required)
}

/// Tells the user, on stderr, that `pair` collided (`who`: which flight, or empty).
pub fn warn_collision(
    scenario: &regroup_core::Scenario,
    pair: &regroup_metrics::PairDistance,
    who: &str,
) {
    eprintln!(
        "regroup: warning: collision{who}: drones {} and {} came within {} m of each other at \
         t = {} s (2 r_d = {} m)",
        number(pair.p),
        number(pair.q),
        fixed(pair.distance, 4),
        fixed(pair.time_s, 2),
        scenario.min_separation()
    );
}

/// A simulator parameter's error, naming the command-line flag rather than the field.
pub(crate) fn sim_flag(error: SimError) -> anyhow::Error {
    match error {
        SimError::InvalidParameter { parameter, reason } => {
            let flag = match parameter {
                "dt" => "--dt",
                "sample_rate_hz" => "--sample-rate",
                "time_limit_s" => "--time-limit",
                "thrust_to_weight" => "--thrust-to-weight",
                "max_speed" => "--max-speed",
                other => other,
            };
            UsageError(format!("{flag} {reason}")).into()
        }
        other => crate::InputOr::classify(other),
    }
}

/// Which drone takes which slot, for the replan line on stderr: `2->1, 3->2` (1-based), the
/// first 20 and a count of the rest.
fn drone_to_slot(plan: &regroup_plan::Plan) -> String {
    const SHOWN: usize = 20;
    let mut pairs: Vec<String> = plan
        .assignment
        .iter()
        .take(SHOWN)
        .map(|t| format!("{}->{}", number(t.drone), number(t.slot)))
        .collect();
    if plan.assignment.len() > SHOWN {
        pairs.push(format!(
            "... and {} more (--json lists them all)",
            plan.assignment.len() - SHOWN
        ));
    }
    format!("drone->slot {}", pairs.join(", "))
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
            let [t, x, y, z, vx, vy, vz, power] = values.map(csv_number);
            writeln!(
                out,
                "{t},{},{},{x},{y},{z},{vx},{vy},{vz},{power}",
                number(d.drone),
                number(slot),
            )?;
        }
    }
    Ok(())
}

/// A trace value in the CSV: the shortest text that reads back as the same number, in
/// exponent form when tiny or huge (`-3.009e-35`, where plain decimals would print 35 zeros),
/// and 0 for either zero.
fn csv_number(x: f64) -> String {
    if x == 0.0 {
        "0".to_owned()
    } else if (1e-5..1e16).contains(&x.abs()) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// Up to this many pairs the text lists each (the paper's swarms have at most 45).
const LISTED_PAIRS: usize = 50;

/// Beyond [`LISTED_PAIRS`], the text lists this many, the closest.
const CLOSEST_LISTED: usize = 20;

fn to_text(scenario: &str, planner: &str, reference: &str, m: &Metrics, required: f64) -> String {
    let mut out = format!("{scenario}: planner {planner}, reference {reference}\n\n");
    let mut table = Table::new(&["p", "q", "D_C (m)"]);
    // The paper's tables list every pair (at most 45 for its 10 drones); a large swarm's
    // thousands would bury the summary, so only its closest pairs are listed, least first.
    let mut shown: Vec<&regroup_metrics::PairDistance> = m.pairs.iter().collect();
    if shown.len() > LISTED_PAIRS {
        shown.sort_by(|a, b| {
            a.distance
                .total_cmp(&b.distance)
                .then((a.p, a.q).cmp(&(b.p, b.q)))
        });
        shown.truncate(CLOSEST_LISTED);
    }
    for p in &shown {
        table.row(vec![
            number(p.p).to_string(),
            number(p.q).to_string(),
            fixed(p.distance, 4),
        ]);
    }
    if !m.pairs.is_empty() {
        out.push_str(&table.render());
        if shown.len() < m.pairs.len() {
            out.push_str(&format!(
                "(the {} closest of {} pairs{}; all of them in --json)\n",
                shown.len(),
                m.pairs.len(),
                m.pairs_within
                    .map(|h| format!(" that came within {h} m"))
                    .unwrap_or_default()
            ));
        }
        out.push('\n');
    }
    if let Some(worst) = m.min_separation {
        out.push_str(&format!(
            "min separation D_C   {} m (drones {} and {} at t = {} s); 2 r_d = {} m: {}\n",
            fixed(worst.distance, 4),
            number(worst.p),
            number(worst.q),
            fixed(worst.time_s, 2),
            required,
            if worst.distance > required {
                "no collision"
            } else {
                "COLLISION"
            }
        ));
    }
    // With replans, the planned distance of each phase and their sum.
    let by_phase = if m.distance_planned_by_phase.len() > 1 {
        format!(
            " ({} phases: {}; each phase's plan counted whole, also where the next replan cut \
             it short)",
            m.distance_planned_by_phase.len(),
            m.distance_planned_by_phase
                .iter()
                .map(|d| fixed(*d, 4))
                .collect::<Vec<_>>()
                .join(" + ")
        )
    } else {
        String::new()
    };
    out.push_str(&format!(
        "D_T planned          {} m{by_phase}\nD_T flown            {} m\nD_M                  {} m\n\
         KE                   {} J\nE                    {} J\nsettled              {}\n",
        fixed(m.distance_planned, 4),
        fixed(m.distance_flown, 4),
        fixed(m.max_distance, 4),
        fixed(m.kinetic_energy, 4),
        fixed(m.energy, 4),
        m.settle_time_s
            .map_or("no (time limit)".to_owned(), |t| format!("at {} s", fixed(t, 2))),
    ));
    out
}
