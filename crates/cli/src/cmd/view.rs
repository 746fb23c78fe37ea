//! `regroup view`: the flight as one self-contained HTML page that plays it.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use regroup_core::Point;
use regroup_mission::SimWorld;
use regroup_report::player::{FlightFrames, PlayerOptions, player_html};
use regroup_sim::SimParams;

use super::plan::{PlannerArgs, choose, note_if_slow, supervisor};
use super::simulate::Reference;
use super::{check_output_path, write_atomically};
use crate::UsageError;

/// Arguments of `regroup view`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scenario name, a .toml or .json file, or `-` for standard input.
    #[arg(value_name = "SCENARIO")]
    scenario: String,
    #[command(flatten)]
    planner: PlannerArgs,
    /// How the references move: `step` (the paper) or `synchronized` [default: step, and
    /// synchronized with --safe].
    #[arg(long, value_enum)]
    reference: Option<Reference>,
    /// Peak reference speed of the longest move with `--reference synchronized`, m/s [default:
    /// 1].
    #[arg(long, value_name = "M_PER_S", allow_hyphen_values = true)]
    max_speed: Option<f64>,
    /// Stop the flight here if the swarm has not settled, s.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 120.0,
        allow_hyphen_values = true
    )]
    time_limit: f64,
    /// Play a trace written by `regroup simulate --trace FILE.csv` instead of flying the
    /// scenario (the planner options are then not used; replans are marked where a drone's
    /// slot changes). `-` reads it from standard input: `regroup simulate S --trace - |
    /// regroup view S --trace - -o flight.html`.
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Frames per second kept in the page, 1 to 100 (the page interpolates between them);
    /// lower it for very large swarms.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 10.0,
        allow_hyphen_values = true
    )]
    frame_rate: f64,
    /// The HTML file to write (`-`: standard output).
    #[arg(long, short, value_name = "FILE.html")]
    output: PathBuf,
}

/// Runs `regroup view`.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let trace_from_stdin = args
        .trace
        .as_ref()
        .is_some_and(|p| p.as_os_str() == regroup_core::STDIN);
    if trace_from_stdin && args.scenario == regroup_core::STDIN {
        return Err(UsageError(
            "the scenario and --trace cannot both be read from standard input (-); give one \
             of them a file name"
                .into(),
        )
        .into());
    }
    let scenario = regroup_core::load(&args.scenario)?;
    super::plan::refuse_synchronized_energy_placement(
        &args.planner,
        Reference::chosen(args.reference, args.planner.safe)? == Reference::Synchronized,
    )?;
    let (scenario, _) = super::plan::place(scenario, &args.planner)?;
    check_output_path(&args.output)?;
    let options = PlayerOptions {
        frame_rate_hz: args.frame_rate,
        title: None,
    };
    if !(args.frame_rate.is_finite() && (1.0..=100.0).contains(&args.frame_rate)) {
        return Err(UsageError(format!(
            "--frame-rate must be 1 to 100 frames per second, not {}",
            args.frame_rate
        ))
        .into());
    }
    let (flight, collided) = match &args.trace {
        Some(path) => (read_trace(path, &scenario)?, None),
        None => fly(args, &scenario)?,
    };
    let page = player_html(&scenario, &flight, &options)?;
    write_atomically(&args.output, |out| Ok(out.write_all(page.as_bytes())?))?;
    if args.output.as_os_str() != regroup_core::STDIN {
        crate::note!(
            "regroup: wrote the flight of {} drones, {:.1} s, to {} ({} kB); open it in a browser",
            flight.drones.len(),
            flight.times.last().copied().unwrap_or(0.0),
            args.output.display(),
            page.len() / 1000
        );
    }
    // As `simulate`: a flight that collided is written (to be seen), warned of, and exit 3.
    if let Some((pair, certified, reference)) = collided {
        super::simulate::warn_collision(&scenario, &pair, "");
        super::simulate::explain_certified_collision(certified, reference);
        return Ok(ExitCode::from(crate::EXIT_UNACCEPTABLE));
    }
    Ok(ExitCode::SUCCESS)
}

/// A flight's collision: the closest pair, whether the plan flown was certified, and the
/// reference it was flown with.
type Collision = (
    regroup_metrics::PairDistance,
    bool,
    regroup_sim::ReferenceKind,
);

/// The flight of `scenario` as the page's frames, and its collision if it had one.
fn fly(
    args: &Args,
    scenario: &regroup_core::Scenario,
) -> anyhow::Result<(FlightFrames, Option<Collision>)> {
    let planner = choose(&args.planner)?;
    let reference =
        Reference::chosen(args.reference, args.planner.safe)?.with_speed(args.max_speed)?;
    if args.planner.safe {
        super::plan::warn_if_margin_unmeasured(args.max_speed.unwrap_or(1.0));
    }
    // The page keeps `--frame-rate` frames per second, so the flight need record no more
    // samples than about that (a 10,000-drone flight at 100 Hz would hold gigabytes): a whole
    // number of RK4 steps per sample, the rate just above `--frame-rate`.
    let defaults = SimParams::default();
    let steps = (1.0 / (args.frame_rate * defaults.dt)).floor().max(1.0);
    let params = SimParams {
        reference,
        time_limit_s: args.time_limit,
        sample_rate_hz: 1.0 / (steps * defaults.dt),
        // The page shows positions only.
        record_rotors: false,
        ..defaults
    };
    params.validate().map_err(super::simulate::sim_flag)?;
    let controller = regroup_sim::Controller::design(&params.quad, &params.weights)
        .map_err(|e| crate::InputOr::classify(regroup_sim::SimError::from(e)))?;
    note_if_slow(args.planner.planner, scenario, args.planner.fill.into());
    let spinner = crate::progress::spinner(format!(
        "planning and flying {} survivors with {}",
        scenario.survivor_count(),
        args.planner.planner
    ));
    let supervisor = supervisor(planner, &args.planner, params.reference);
    let mut world = SimWorld::new(scenario, &params, &controller);
    let flown = supervisor.run(scenario, &mut world);
    spinner.finish_and_clear();
    let log = flown?;
    let trace = world.finish()?;
    if !trace.settled {
        eprintln!(
            "regroup: warning: not every drone settled within {} s",
            args.time_limit
        );
    }
    for (t, phase) in trace.phases.iter().map(|p| (p.start_s, p)).skip(1) {
        if phase.failed.is_empty() {
            // The next stage of a staged `--safe` plan (delays, layers), not a replan.
            eprintln!("regroup: t = {t} s: next stage of the plan");
            continue;
        }
        eprintln!(
            "regroup: t = {t} s: drone(s) {} failed; replanned",
            super::number_list(&phase.failed)
        );
    }
    let collided = super::simulate::collision(scenario, &trace).map(|pair| {
        let certified = log
            .decisions
            .first()
            .is_some_and(|d| d.plan.separation.certified);
        (pair, certified, params.reference)
    });
    Ok((FlightFrames::of_trace(&trace), collided))
}

/// A trace CSV of `regroup simulate --trace` (t,drone,slot,x,y,z,...; drones and slots 1-based)
/// as frames.
fn read_trace(path: &Path, scenario: &regroup_core::Scenario) -> anyhow::Result<FlightFrames> {
    let (text, name) = if path.as_os_str() == regroup_core::STDIN {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut std::io::stdin().lock(), &mut text)
            .map_err(|e| UsageError(format!("cannot read the trace from standard input: {e}")))?;
        (text, "the trace on standard input".to_owned())
    } else {
        let text = std::fs::read_to_string(path)
            .map_err(|e| UsageError(format!("cannot read the trace {}: {e}", path.display())))?;
        (text, path.display().to_string())
    };
    let bad = |line: usize, reason: String| UsageError(format!("{name}, line {line}: {reason}"));
    let mut lines = text.lines().enumerate();
    // Every row has the header's fields (t,drone,slot,x,y,z,vx,vy,vz,power).
    let columns = match lines.next() {
        Some((_, header)) if header.starts_with("t,drone,slot,x,y,z") => header.split(',').count(),
        _ => {
            return Err(bad(
                1,
                "not a trace of `regroup simulate --trace` (its header is t,drone,slot,x,y,z,...)"
                    .into(),
            )
            .into());
        }
    };
    let drones = scenario.drone_count();
    let mut times: Vec<f64> = Vec::new();
    let mut by_drone: Vec<Option<Vec<Point>>> = vec![None; drones];
    let mut last_slot: Vec<Option<usize>> = vec![None; drones];
    let mut replans: Vec<f64> = Vec::new();
    for (i, line) in lines {
        let number = i + 1;
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != columns {
            return Err(bad(
                number,
                format!(
                    "{} fields, expected {columns} as in the header (is the trace cut short?)",
                    fields.len()
                ),
            )
            .into());
        }
        let value = |k: usize, name: &str| -> Result<f64, UsageError> {
            fields[k]
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    bad(
                        number,
                        format!("{name} is not a finite number: {:?}", fields[k]),
                    )
                })
        };
        let t = value(0, "t")?;
        let drone = value(1, "drone")? as usize;
        let slot = value(2, "slot")? as usize;
        if drone == 0 || drone > drones {
            return Err(bad(
                number,
                format!(
                    "there is no drone {drone} in {} ({drones} drones)",
                    scenario.name()
                ),
            )
            .into());
        }
        let p = Point::new(value(3, "x")?, value(4, "y")?, value(5, "z")?);
        if times.last().is_none_or(|&last| t > last) {
            times.push(t);
        } else if t < *times.last().unwrap_or(&0.0) {
            return Err(bad(number, format!("t = {t} goes back in time")).into());
        }
        let k = drone - 1;
        // A drone has a sample at every time from 0 until it leaves (fails): rows in time
        // order, none missing, none after its last.
        let held = by_drone[k].as_ref().map_or(0, Vec::len);
        if held + 1 != times.len() {
            return Err(bad(
                number,
                format!(
                    "drone {drone} has {held} samples before t = {t}, which is sample {} of the \
                     trace: rows are missing or out of order",
                    times.len()
                ),
            )
            .into());
        }
        if let Some(previous) = last_slot[k]
            && previous != slot
            && replans.last().is_none_or(|&r| r < t)
        {
            replans.push(t);
        }
        last_slot[k] = Some(slot);
        by_drone[k].get_or_insert_with(Vec::new).push(p);
    }
    if times.is_empty() {
        return Err(bad(2, "the trace has no samples".into()).into());
    }
    // A trace of another scenario would play over the wrong slots: each drone must start where
    // the scenario puts it, and no drone the scenario lists as failed may fly.
    for (d, positions) in by_drone.iter().enumerate() {
        let Some(first) = positions.as_ref().and_then(|p| p.first()) else {
            continue;
        };
        let expected = scenario.positions()[d];
        if scenario.is_failed(d) || (first - expected).norm() > 1.0 {
            return Err(UsageError(format!(
                "{}: drone {} {} in {}; is this trace of {}? (`regroup simulate {} --trace \
                 FILE.csv` writes one that is)",
                name,
                d + 1,
                if scenario.is_failed(d) {
                    "flies in the trace but has failed".to_owned()
                } else {
                    format!(
                        "starts at ({}, {}, {}) in the trace but at ({}, {}, {})",
                        first.x, first.y, first.z, expected.x, expected.y, expected.z
                    )
                },
                scenario.name(),
                scenario.name(),
                scenario.name()
            ))
            .into());
        }
    }
    // Every survivor flies from t = 0, to the end unless the scenario has it fail in flight
    // (checked after the start positions, so that another scenario's trace is named as such).
    let fails_in_flight = |d: usize| scenario.events().iter().any(|e| e.drones.contains(&d));
    for &d in &scenario.survivors() {
        let held = by_drone[d].as_ref().map_or(0, Vec::len);
        let problem = if held == 0 {
            format!("drone {} is not in the trace", d + 1)
        } else if held < times.len() && !fails_in_flight(d) {
            format!(
                "drone {} has samples up to t = {} only, the trace up to t = {}, and {} does not \
                 have it fail during the flight",
                d + 1,
                times[held - 1],
                times[times.len() - 1],
                scenario.name()
            )
        } else {
            continue;
        };
        return Err(UsageError(format!(
            "{name}: {problem}: is the trace cut short or edited? (`regroup simulate {} --trace \
             FILE.csv` writes it whole)",
            scenario.name()
        ))
        .into());
    }
    Ok(FlightFrames {
        times,
        drones: by_drone
            .into_iter()
            .enumerate()
            .filter_map(|(d, p)| p.map(|p| (d, p)))
            .collect(),
        replans,
        kept_for_hz: None,
    })
}
