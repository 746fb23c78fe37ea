//! The `regroup` command-line tool: a thin layer over the regroup libraries that parses
//! arguments, calls them, and prints results (stdout) and messages (stderr).
//!
//! Exit codes: 0 success; 2 bad input (a scenario that cannot be read or is invalid, bad
//! arguments, an output path that cannot be written); 3 the run finished but its result is not
//! acceptable (an invalid plan, a collision in flight, no plan within the search budget, no
//! certified plan under `--safe`); 1 an internal error.

#![forbid(unsafe_code)]

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod cmd;
mod progress;
mod table;

const EXAMPLES: &str = "\
Examples:
  regroup paper                     reproduce the paper: report in regroup-report/
  regroup scenarios                 list the paper's twelve built-in cases
  regroup show paper-s5-c2          a built-in case: formation, failed and surviving drones
  regroup show my-swarm.toml --json a scenario file of your own, as JSON
  regroup plan paper-s1-c2 --planner doa   the paper's distance-optimal plan
  regroup plan --list               every planner, one line each";

const EXIT_CODES: &str = "\
Exit codes:
  0  success
  2  bad input: an unreadable or invalid scenario, bad arguments, an unwritable output path
  3  ran, but the result is invalid or unsafe: an invalid plan, a collision in flight, no plan
     within the search budget, no certified plan under --safe (the result, if any, is
     printed), every vehicle of a live run failed
  1  internal error
Results go to stdout, messages to stderr; --quiet hides progress bars and notes.

Environment:
  REGROUP_CACHE_DIR  where min-energy keeps the energy tables it flies (1-3 s each), to read
                     them back in later runs; `off` or empty for nowhere (warned of when a
                     table cannot be written there) [default: regroup/energy-tables
                     in the user's cache directory, ~/.cache on Linux]";

/// Exit code 3: the run finished, but its result is not one to use (see `EXIT_CODES`).
pub const EXIT_UNACCEPTABLE: u8 = 3;

/// Restore a drone swarm's formation after some of its drones fail.
#[derive(Debug, Parser)]
#[command(name = "regroup", version, after_help = EXAMPLES, after_long_help = format!("{EXAMPLES}\n\n{EXIT_CODES}"))]
struct Cli {
    /// No progress bars and no notes on stderr. Still printed: warnings, errors, what a run
    /// changed (`--safe` repairs, replans after failures) and `paper`'s summary line.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Reproduce the paper: all twelve cases, every planner, flown and measured, beside the
    /// paper's Tables 3-7 and Figures 5-9, written as an HTML report with JSON and CSV.
    #[command(
        after_help = "Examples:\n  regroup paper\n  regroup paper --out /tmp/report --cases paper-s1-c1,paper-s1-c2\n  \
                      regroup paper --json > results.json"
    )]
    Paper(cmd::paper::Args),
    /// List the built-in scenarios (the paper's six swarms, two failure cases each).
    #[command(after_help = "Example:\n  regroup scenarios --json")]
    Scenarios(cmd::scenarios::Args),
    /// Print a scenario: its formation, the failed and surviving drones, and the slots to fill.
    #[command(
        after_help = "Examples:\n  regroup show paper-s5-c2\n  regroup show swarm.toml --json\n\n\
                      SCENARIO is a built-in name (see `regroup scenarios`) or a .toml or .json file."
    )]
    Show(cmd::show::Args),
    /// Decide which surviving drone takes which slot, with one of the planners (`regroup plan --list`).
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  regroup plan paper-s1-c2 --planner doa\n  \
                      regroup plan paper-s6-c2 --planner min-max --fill best --json\n  \
                      regroup plan paper-s3-c2 --planner tps --lambda 1000\n  \
                      regroup plan paper-s4-c2 --placement free --scale-range 0.8,1.25\n  \
                      regroup plan --list"
    )]
    Plan(cmd::plan::Args),
    /// Plan, then fly the plan through the nonlinear quadcopter model with the LQR-I, and
    /// measure D_C, D_T, KE and E (the paper's metrics).
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  regroup simulate paper-s1-c2 --planner doa\n  \
                      regroup simulate paper-s6-c2 --planner capt --reference synchronized --json\n  \
                      regroup simulate paper-s1-c1 --planner toa --trace s1c1.csv"
    )]
    Simulate(cmd::simulate::Args),
    /// Write a test formation of any size (grid, ring, random, sphere, lattice) as a scenario file.
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  regroup generate grid --n 10000 --spacing 4 --fail-fraction 0.1 -o grid.toml\n  \
                      regroup generate sphere --n 500 -o sphere.json"
    )]
    Generate(cmd::generate::Args),
    /// Time the planners on seeded random instances (n drones in a 1 km square) on this machine.
    #[command(
        after_help = "Examples:\n  regroup bench\n  regroup bench --n 1000,5000,10000 --planner min-total,capt --json"
    )]
    Bench(cmd::bench::Args),
    /// Fly real vehicles over MAVLink: wait for them, hold, and on failures (lost heartbeat,
    /// critical status, lost position) replan from where the survivors are, certified, and
    /// stream the new setpoints (docs/LIVE.md).
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  regroup live swarm.toml --connect udpin:0.0.0.0:14550 --log run.jsonl\n  \
                      regroup live swarm.toml --connect udpin:127.0.0.1:14550 --dry-run --duration 60\n\n\
                      Every vehicle reports LOCAL_POSITION_NED in one shared local frame; scenario x, y, z\n\
                      are north, east and up. regroup never arms, takes off, lands or changes modes."
    )]
    Live(cmd::live::Args),
    /// Write the flight as one self-contained HTML page that plays it: top and side views,
    /// trails, slots, failures and replans, the closest pair and D_C so far.
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  regroup view paper-s5-c2 --planner capt -o flight.html\n  \
                      regroup view swarm.toml --reference synchronized --safe -o flight.html\n  \
                      regroup view swarm.toml --trace flight.csv -o flight.html"
    )]
    View(cmd::view::Args),
    /// The paper report's machinery for any scenario: the chosen planners side by side, planned,
    /// flown and measured (D_T, D_M, the certificate, D_C, KE, E, settling), a before/after
    /// figure and a player per flight, as HTML with results.json and CSVs. A collision in
    /// flight is one of the results it compares (shown, and warned of on stderr), not a failure:
    /// the exit code is 0 unless the report cannot be made, or --safe refuses a plan (3).
    #[command(
        allow_negative_numbers = true,
        after_help = "Examples:\n  regroup report my-swarm.toml\n  \
                      regroup report my-swarm.toml --planners capt,min-total --out /tmp/report\n  \
                      regroup report paper-s5-c2 --reference synchronized"
    )]
    Report(cmd::report::Args),
}

/// Sorts a library error into bad input (exit 2) or an internal failure (exit 1).
pub struct InputOr;

impl InputOr {
    /// Simulation errors about parameters are the user's to fix.
    pub fn classify(error: regroup_sim::SimError) -> anyhow::Error {
        if error.is_input_error() {
            UsageError(error.to_string()).into()
        } else {
            error.into()
        }
    }
}

/// A request the user can fix: reported like bad input, with exit code 2.
#[derive(Debug)]
pub struct UsageError(pub String);

impl std::fmt::Display for UsageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for UsageError {}

/// Set once from `--quiet`, before any command runs.
static QUIET: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Whether `--quiet` was given.
pub fn quiet() -> bool {
    QUIET.load(std::sync::atomic::Ordering::Relaxed)
}

/// A note on stderr (what was done, where it was written), which `--quiet` hides.
#[macro_export]
macro_rules! note {
    ($($arg:tt)*) => {
        if !$crate::quiet() {
            eprintln!($($arg)*);
        }
    };
}

fn main() -> ExitCode {
    use clap::{CommandFactory, FromArgMatches};
    // Every subcommand's --help ends with the exit codes too (a script author reads that page).
    let command = Cli::command().mut_subcommands(|sub| {
        let examples = sub
            .get_after_help()
            .map(|h| format!("{h}\n\n"))
            .unwrap_or_default();
        sub.after_long_help(format!("{examples}{EXIT_CODES}"))
    });
    let cli = Cli::from_arg_matches(&command.get_matches()).unwrap_or_else(|e| e.exit());
    QUIET.store(cli.quiet, std::sync::atomic::Ordering::Relaxed);
    // min-energy's energy tables, flown once and kept for the next runs (REGROUP_CACHE_DIR).
    regroup_plan::table_cache::set_table_cache_dir(
        regroup_plan::table_cache::default_table_cache_dir(),
    );
    // `live` has its own Ctrl-C handler (stop commanding, exit 0).
    if !matches!(cli.command, Command::Live(_)) {
        remove_pending_on_interrupt();
    }
    let result = run(cli);
    // A table flown but not kept is flown again by every run (1-3 s): worth a warning, once.
    if let Some(reason) = regroup_plan::table_cache::take_write_error() {
        eprintln!(
            "regroup: warning: min-energy's energy table could not be kept for later runs \
             ({reason}); each run flies it again: set REGROUP_CACHE_DIR to a writable folder, \
             or to `off`"
        );
    }
    match result {
        Ok(code) => code,
        // `regroup ... | head`: the reader left, which is no failure of ours.
        Err(error) if is_broken_pipe(&error) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("regroup: error: {error:#}");
            exit_code_for(&error)
        }
    }
}

/// Ctrl-C (SIGINT) or SIGTERM mid-write would leave the hidden temporary file or report folder
/// that is renamed into place when complete: a thread waits for either, removes what is being
/// written ([`regroup_core::pending`]), then lets the signal do what it does by default (the
/// process ends by it, so that a shell running regroup in a loop or script stops too, and
/// reports 130 or 143). SIGHUP is left alone (`nohup` runs keep running).
#[cfg(unix)]
fn remove_pending_on_interrupt() {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM]) else {
        return;
    };
    std::thread::spawn(move || {
        if let Some(signal) = signals.forever().next() {
            regroup_core::pending::remove_pending();
            let _ = signal_hook::low_level::emulate_default_handler(signal);
            // (Only if the default action could not be taken.)
            std::process::exit(128 + signal);
        }
    });
}

#[cfg(not(unix))]
fn remove_pending_on_interrupt() {}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Paper(args) => cmd::paper::run_paper(&args),
        Command::Scenarios(args) => cmd::scenarios::run(&args),
        Command::Show(args) => cmd::show::run(&args),
        Command::Plan(args) => cmd::plan::run(&args),
        Command::Simulate(args) => cmd::simulate::run(&args),
        Command::Generate(args) => cmd::generate::run(&args),
        Command::Bench(args) => cmd::bench::run(&args),
        Command::Live(args) => cmd::live::run(&args),
        Command::View(args) => cmd::view::run(&args),
        Command::Report(args) => cmd::report::run(&args),
    }
}

/// 2 for errors in what the user gave us, 3 for a run that found no acceptable result, 1 for
/// everything else.
fn exit_code_for(error: &anyhow::Error) -> ExitCode {
    let is_unacceptable = |e: &(dyn std::error::Error + 'static)| {
        e.downcast_ref::<regroup_plan::PlanError>()
            .is_some_and(regroup_plan::PlanError::is_no_acceptable_result)
            || e.downcast_ref::<regroup_mission::MissionError>()
                .is_some_and(regroup_mission::MissionError::is_no_acceptable_result)
    };
    let is_input = |e: &(dyn std::error::Error + 'static)| {
        e.is::<regroup_core::ScenarioError>()
            || e.is::<UsageError>()
            || matches!(
                e.downcast_ref::<regroup_report::StudyError>(),
                Some(regroup_report::StudyError::NotAPaperCase(_))
            )
            || e.downcast_ref::<regroup_plan::PlanError>()
                .is_some_and(regroup_plan::PlanError::is_input_error)
            || e.downcast_ref::<regroup_mission::MissionError>()
                .is_some_and(regroup_mission::MissionError::is_input_error)
            || e.downcast_ref::<regroup_live::LiveError>()
                .is_some_and(regroup_live::LiveError::is_input_error)
    };
    if error.chain().any(is_input) {
        ExitCode::from(2)
    } else if error.chain().any(is_unacceptable) {
        ExitCode::from(EXIT_UNACCEPTABLE)
    } else {
        ExitCode::from(1)
    }
}

fn is_broken_pipe(error: &anyhow::Error) -> bool {
    error.chain().any(|e| {
        let kind = match e.downcast_ref::<std::io::Error>() {
            Some(io) => Some(io.kind()),
            None => e
                .downcast_ref::<serde_json::Error>()
                .and_then(serde_json::Error::io_error_kind),
        };
        kind == Some(std::io::ErrorKind::BrokenPipe)
    })
}
