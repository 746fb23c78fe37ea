//! `regroup live`: fly the scenario's vehicles over MAVLink, detect failures, replan, command.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use regroup_live::{LiveParams, LiveWorld, LostVehicles, observed_positions, parse_connect};
use regroup_mission::{MissionEnd, Supervisor};
use regroup_plan::PlannerKind;
use regroup_sim::ReferenceKind;

use super::check_output_path;
use super::plan::{Fill, PlannerArgs, choose, planner_parser};
use crate::UsageError;

/// Arguments of `regroup live`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The formation and its vehicles: a built-in scenario name, a .toml or .json file, or `-`.
    /// Drone k is the vehicle with MAVLink system id k unless the file's `[vehicles]` table
    /// gives `system_ids`; drones listed as failed are not waited for.
    #[arg(value_name = "SCENARIO")]
    scenario: String,
    /// Where to listen for the vehicles' MAVLink (UDP), as udpin:HOST:PORT; repeat for several.
    /// Each vehicle is answered at the address its packets come from.
    #[arg(long, value_name = "udpin:HOST:PORT", required = true)]
    connect: Vec<String>,
    /// A vehicle whose heartbeat (or position) has been missing this long has failed, s.
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 1.5,
        allow_hyphen_values = true
    )]
    heartbeat_timeout: f64,
    /// Setpoints per second to each vehicle (SET_POSITION_TARGET_LOCAL_NED), Hz.
    #[arg(
        long,
        value_name = "HZ",
        default_value_t = 20.0,
        allow_hyphen_values = true
    )]
    rate: f64,
    /// End the run after this many seconds, with exit code 0 [default: run until Ctrl-C].
    #[arg(long, value_name = "SECONDS", allow_hyphen_values = true)]
    duration: Option<f64>,
    /// At the start, wait at most this long for a heartbeat and a position from every vehicle, s
    /// (and no longer than --duration).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 30.0,
        allow_hyphen_values = true
    )]
    wait: f64,
    /// Write every event as a JSON line to this file (written as it happens).
    #[arg(long, value_name = "FILE.jsonl")]
    log: Option<PathBuf>,
    /// Record every vehicle's reported position and velocity to this CSV file, 10 times a
    /// second from when every vehicle is heard (time_s, drone, x, y, z, vx, vy, vz,
    /// report_age_s, status; scenario frame, z up; written as it happens: docs/LIVE.md).
    #[arg(long, value_name = "FILE.csv")]
    trace: Option<PathBuf>,
    /// Plan and log, but send no setpoints (the bridge's own heartbeat is still sent).
    #[arg(long)]
    dry_run: bool,
    /// The planner for every replan (`regroup plan --list`); its plan is always made safe
    /// (`--safe`): certified, or replaced by the certified capt plan, or repaired with start
    /// delays or altitude layers (each stage begun once every vehicle has arrived), or everyone
    /// holds.
    #[arg(long, short, default_value = "capt", value_parser = planner_parser())]
    planner: PlannerKind,
    /// Which slots to fill: `first` (slots 1..N) or `best`.
    #[arg(long, value_enum, default_value = "first")]
    fill: Fill,
    /// Peak reference speed of the longest move, m/s (the synchronized minimum-jerk profile).
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    max_speed: f64,
    /// A vehicle has arrived when it is this close to its slot, m.
    #[arg(
        long,
        value_name = "METRES",
        default_value_t = 0.3,
        allow_hyphen_values = true
    )]
    arrival_tolerance: f64,
    /// Vehicles no longer commanded (declared failed, or failed in the scenario) whose position
    /// the bridge has heard: `obstacles` (they may still be in the air where they last
    /// reported: no plan passes within 2 r_d and the flight margin of it, the swarm holds
    /// instead) or `gone` (they have left the sky: the paper's assumption; only when you know
    /// they have landed or fallen clear).
    #[arg(long, value_enum, default_value = "obstacles")]
    lost_vehicles: LostVehiclesArg,
}

/// `--lost-vehicles`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum LostVehiclesArg {
    Obstacles,
    Gone,
}

/// Runs `regroup live`.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let scenario = regroup_core::load(&args.scenario)?;
    let planner = choose(&PlannerArgs {
        planner: args.planner,
        fill: args.fill,
        lambda: None,
        los_clearance: None,
        budget: None,
        safe: true,
        placement: super::plan::PlacementArg::Fixed,
        scale_range: None,
    })?;
    if !(args.max_speed.is_finite() && args.max_speed > 0.0) {
        return Err(UsageError(format!(
            "--max-speed must be a positive number of m/s, not {}",
            args.max_speed
        ))
        .into());
    }
    super::plan::warn_if_margin_unmeasured(args.max_speed);
    let listen = args
        .connect
        .iter()
        .map(|c| parse_connect(c).map_err(|e| UsageError(format!("--connect {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let params = LiveParams {
        heartbeat_timeout_s: args.heartbeat_timeout,
        rate_hz: args.rate,
        duration_s: args.duration,
        wait_s: args.wait,
        dry_run: args.dry_run,
        arrival_tolerance_m: args.arrival_tolerance,
        lost_vehicles: match args.lost_vehicles {
            LostVehiclesArg::Obstacles => LostVehicles::Obstacles,
            LostVehiclesArg::Gone => LostVehicles::Gone,
        },
        ..LiveParams::new(listen)
    };
    params.validate()?;
    for path in [&args.log, &args.trace].into_iter().flatten() {
        check_output_path(path)?;
    }

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        // Ctrl-C stops commanding: each vehicle keeps its last setpoint, which is a hold.
        let on_interrupt = stop.clone();
        ctrlc::set_handler(move || on_interrupt.store(true, Ordering::Relaxed))?;
        // SIGTERM (a service manager, `kill`) likewise; SIGHUP is left alone, so that a run
        // under `nohup` outlives its terminal.
        #[cfg(unix)]
        signal_hook::flag::register(signal_hook::consts::SIGTERM, stop)?;
    }
    if !scenario.events().is_empty() {
        return Err(UsageError(format!(
            "{} has scripted [[failure.events]]: those are for `regroup simulate`; a live run \
             detects its failures",
            scenario.name()
        ))
        .into());
    }
    let expected = scenario.survivor_count();
    let wait = args.duration.map_or(args.wait, |d| d.min(args.wait));
    let spinner = crate::progress::spinner(format!("waiting for {expected} vehicles"));
    let mut last_missing = usize::MAX;
    let world = LiveWorld::connect_reporting(
        &scenario,
        &params,
        args.log.as_deref(),
        stop.clone(),
        // Said once the sockets are bound (a port 0 is then the port chosen).
        &mut |bound| {
            let addresses: Vec<String> = bound.iter().map(|a| format!("udpin:{a}")).collect();
            spinner.suspend(|| {
                crate::note!(
                    "regroup live: listening on {}; waiting up to {} s for {expected} vehicles{}",
                    addresses.join(", "),
                    wait,
                    if args.dry_run {
                        " (dry run: no setpoints will be sent)"
                    } else {
                        ""
                    }
                )
            });
        },
        &mut |missing| {
            // Who is still missing, as it changes (the first ten named).
            if missing.len() != last_missing {
                last_missing = missing.len();
                let named: Vec<String> = missing
                    .iter()
                    .take(10)
                    .map(|d| (d + 1).to_string())
                    .collect();
                spinner.set_message(format!(
                    "waiting for {expected} vehicles: {} heard; missing drone{} {}{}",
                    expected - missing.len(),
                    if missing.len() == 1 { "" } else { "s" },
                    named.join(", "),
                    if missing.len() > 10 { ", ..." } else { "" }
                ));
            }
        },
    );
    let world = match world {
        Ok(world) => world,
        Err(regroup_live::LiveError::Stopped) => {
            spinner.finish_and_clear();
            eprintln!(
                "regroup live: stopped before every vehicle was heard from; nothing was sent"
            );
            return Ok(ExitCode::SUCCESS);
        }
        Err(e) => {
            spinner.finish_and_clear();
            return Err(e.into());
        }
    };
    let status_bar = spinner.clone();
    let event_bar = spinner.clone();
    let mut world = world;
    if let Some(path) = &args.trace
        && let Err(e) = world.record_to(path)
    {
        spinner.finish_and_clear();
        let _ = world.finish("error");
        return Err(e.into());
    }
    let mut world = world
        .with_status(move |s| {
            status_bar.set_message(format!(
                "t {:.1} s  {} flying  {} failed  {} plans  {}  {} setpoint rounds  {} datagrams",
                s.t_s,
                s.flying,
                s.failed,
                s.plans,
                if s.arrived { "holding" } else { "moving" },
                s.traffic.setpoint_rounds,
                s.traffic.datagrams
            ))
        })
        .with_events(move |line| {
            if line.contains("WARNING") || !crate::quiet() {
                event_bar.suspend(|| eprintln!("regroup live: {line}"));
            }
        });
    let observed = observed_positions(&scenario, &world);
    warn_if_far_from_the_scenario(&scenario, &observed, scenario.geodetic_origin().is_some());
    let unarmed = world.unarmed();
    if !unarmed.is_empty() && !args.dry_run {
        let named: Vec<String> = unarmed
            .iter()
            .take(20)
            .map(|d| (d + 1).to_string())
            .collect();
        eprintln!(
            "regroup live: WARNING: drone{} {}{} report{} not being armed (HEARTBEAT base_mode): \
             setpoints move a vehicle only once it is armed and in an offboard (PX4) or guided \
             (ArduPilot) mode, which regroup never sets",
            if unarmed.len() == 1 { "" } else { "s" },
            named.join(", "),
            if unarmed.len() > 20 { ", ..." } else { "" },
            if unarmed.len() == 1 { "s" } else { "" }
        );
    }
    // (What the fleet noticed during the wait went to the log only.)
    let lost = regroup_mission::World::lost(&world);
    for &k in scenario.failed() {
        if args.lost_vehicles == LostVehiclesArg::Gone {
            break;
        }
        match lost.iter().find(|l| l.drone == k) {
            Some(l) => eprintln!(
                "regroup live: WARNING: drone {} is failed in the scenario but reports a \
                 position ({:.2}, {:.2}, {:.2}) m: it is not commanded, and plans keep clear of it",
                k + 1,
                l.from.x,
                l.from.y,
                l.from.z
            ),
            None => eprintln!(
                "regroup live: note: drone {} is failed in the scenario and has not been heard: if \
                 it is in the air, plans cannot keep clear of it",
                k + 1
            ),
        }
    }
    let start = scenario.mid_flight(scenario.failed(), observed);
    let supervisor = Supervisor {
        fill: args.fill.into(),
        safe: true,
        hold_at_start: true,
        hold_without_plan: true,
        ..Supervisor::new(
            planner,
            ReferenceKind::Synchronized {
                max_speed: args.max_speed,
            },
        )
    };
    let outcome = supervisor.run(&start, &mut world);
    let interrupted = stop.load(Ordering::Relaxed);
    let reason = match &outcome {
        Err(_) => "error",
        Ok(log) if log.end == MissionEnd::NoneLeft => "none_left",
        Ok(_) if interrupted => "interrupted",
        Ok(_) => "duration",
    };
    let finished = world.finish(reason);
    spinner.finish_and_clear();
    let log = outcome?;
    finished?;
    let traffic = world.traffic();
    // Every failure detected, whether a plan or a hold followed it.
    let failed = world.failures_detected();
    eprintln!(
        "regroup live: {} after {:.1} s: {failed} failure{} detected, {} plan{}, {} hold{}; {} \
         setpoint rounds ({} late){}, {} datagrams ({} bad bytes, {} bad checksums)",
        match reason {
            "none_left" => "every vehicle has failed; stopped",
            "interrupted" => {
                "stopped (Ctrl-C or SIGTERM; each vehicle keeps its last setpoint, at rest)"
            }
            _ => "done",
        },
        regroup_mission::World::now_s(&world),
        if failed == 1 { "" } else { "s" },
        log.decisions.len(),
        if log.decisions.len() == 1 { "" } else { "s" },
        log.holds.len(),
        if log.holds.len() == 1 { "" } else { "s" },
        traffic.setpoint_rounds,
        traffic.late_rounds,
        if args.dry_run {
            ", none sent (dry run)"
        } else {
            ""
        },
        traffic.datagrams,
        traffic.damage.stray_bytes,
        traffic.damage.crc_errors
    );
    // A swarm still holding for want of a plan it may fly (a lost vehicle in the way, no
    // certified plan): said again at the end, as it is what the run came to.
    if let Some(last) = log.holds.last()
        && last.reason != "start"
        && log.decisions.last().is_none_or(|d| d.time_s < last.time_s)
    {
        eprintln!(
            "regroup live: the swarm ended holding since t {:.2} s: {}",
            last.time_s, last.reason
        );
    }
    Ok(if reason == "none_left" {
        // No swarm is left to fly: not a result to use.
        ExitCode::from(crate::EXIT_UNACCEPTABLE)
    } else {
        ExitCode::SUCCESS
    })
}

/// Vehicles further than this from where the scenario puts them are warned of at the start, m.
const FAR_FROM_THE_SCENARIO_M: f64 = 25.0;

/// Warns of vehicles that report positions far from the scenario's (a frame or origin
/// mistake: every later move would start there) or below the origin (NED's z is minus the
/// height: a sign error puts a vehicle underground).
fn warn_if_far_from_the_scenario(
    scenario: &regroup_core::Scenario,
    observed: &[regroup_core::Point],
    geodetic: bool,
) {
    for (k, (seen, expected)) in observed.iter().zip(scenario.positions()).enumerate() {
        if scenario.failed().contains(&k) {
            continue;
        }
        let off = (seen - expected).norm();
        if off > FAR_FROM_THE_SCENARIO_M {
            eprintln!(
                "regroup live: WARNING: drone {} reports ({:.2}, {:.2}, {:.2}) m, {off:.1} m from \
                 where the scenario puts it ({:.2}, {:.2}, {:.2}): check the vehicles' frame and \
                 origin (docs/LIVE.md); the first plan's moves start where they report",
                k + 1,
                seen.x,
                seen.y,
                seen.z,
                expected.x,
                expected.y,
                expected.z
            );
        }
        // (A metre of tolerance: a vehicle on the ground at the origin reads a little below.)
        if seen.z < -1.0 {
            eprintln!(
                "regroup live: WARNING: drone {} reports a height of {:.2} m, below the origin{}",
                k + 1,
                seen.z,
                if geodetic {
                    " (the scenario's origin altitude): check its altitude reference (MSL)"
                } else {
                    ": LOCAL_POSITION_NED's z is minus the height"
                }
            );
        }
    }
}
