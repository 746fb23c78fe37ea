//! `regroup report`: the paper report's machinery for any scenario.

use std::path::PathBuf;
use std::process::ExitCode;

use regroup_plan::PlannerKind;
use regroup_sim::SimParams;

use super::bench::parse_planner;
use super::paper::check_report_folder;
use super::simulate::Reference;

/// Above this many survivors the paper's planners (tps, doa, toa) are left out by default: they
/// take minutes there (`note_if_slow`).
const PAPER_PLANNERS_UP_TO: usize = 50;

/// Above this many survivors the default comparison leaves min-energy out: its dense solver
/// takes seconds at 2,000 and minutes at 10,000.
const MIN_ENERGY_UP_TO: usize = 5_000;

/// Arguments of `regroup report`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scenario name, a .toml or .json file, or `-` for standard input.
    #[arg(value_name = "SCENARIO")]
    scenario: String,
    /// The planners to compare, comma-separated [default: all seven, or min-total, min-max,
    /// capt (and min-energy) above 50 survivors, where the paper's take minutes; a default
    /// planner that cannot plan the scenario, or whose plan is not valid, is left out, with its
    /// reason].
    #[arg(long, value_delimiter = ',', value_parser = parse_planner, value_name = "NAMES")]
    planners: Vec<PlannerKind>,
    /// The report's folder [default: regroup-report-NAME, NAME the scenario's].
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// How the references move: `step` (the paper's) or `synchronized` [default: step;
    /// synchronized with --safe, whose check is for synchronized moves].
    #[arg(long, value_enum)]
    reference: Option<Reference>,
    /// Peak reference speed of the longest move with `--reference synchronized`, m/s [default:
    /// 1].
    #[arg(long, value_name = "M_PER_S", allow_hyphen_values = true)]
    max_speed: Option<f64>,
    /// Stop a planner's flight here if its swarm has not settled, s. A flight cut off by it is
    /// warned of: its D_C, KE and E cover only that long (under the synchronized reference a
    /// plan's flight takes 1.875 D_M / --max-speed, plus settling).
    #[arg(
        long,
        value_name = "SECONDS",
        default_value_t = 120.0,
        allow_hyphen_values = true
    )]
    time_limit: f64,
    /// Make each planner's plan safe before flying it, as `regroup plan --safe` does: keep it if
    /// certified, else capt's plan, start delays or altitude layers (flown stage by stage); the
    /// report says which. Where no certified plan exists the planner's own plan is flown and
    /// marked refused, and the exit code is 3.
    #[arg(long)]
    safe: bool,
}

/// Runs `regroup report`.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let scenario = regroup_core::load(&args.scenario)?;
    let reference = Reference::chosen(args.reference, args.safe)?.with_speed(args.max_speed)?;
    if args.safe {
        super::plan::warn_if_margin_unmeasured(args.max_speed.unwrap_or(1.0));
    }
    // Why the default comparison leaves min-energy out, if it does (then said like any planner
    // that could not plan: on stderr and in the report).
    let mut energy_left_out = None;
    let planners: Vec<PlannerKind> = if args.planners.is_empty() {
        let large = scenario.survivor_count() > PAPER_PLANNERS_UP_TO;
        if large {
            crate::note!(
                "regroup: {} survivors: comparing the exact planners only (the paper's tps, doa \
                 and toa take minutes on this many; name them with --planners to include them)",
                scenario.survivor_count()
            );
        }
        // min-energy plans densely, and out of one horizontal plane flies every pair: left out
        // of the default comparison beyond (named with --planners it says why it cannot plan).
        energy_left_out = min_energy_left_out(&scenario, reference);
        PlannerKind::ALL
            .iter()
            .copied()
            .filter(|k| !(large && k.is_from_paper()))
            .filter(|&k| energy_left_out.is_none() || k != PlannerKind::MinEnergy)
            .collect()
    } else {
        let mut seen = Vec::new();
        for &k in &args.planners {
            if !seen.contains(&k) {
                seen.push(k);
            }
        }
        seen
    };
    for &k in &planners {
        super::plan::note_if_slow(k, &scenario, regroup_plan::FillPolicy::First);
    }
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from(format!(
            "regroup-report-{}",
            scenario
                .name()
                .chars()
                .map(|c| if c.is_alphanumeric() || c == '-' {
                    c
                } else {
                    '_'
                })
                .collect::<String>()
        ))
    });
    check_report_folder(&out)?;
    let sim = SimParams {
        reference,
        time_limit_s: args.time_limit,
        ..SimParams::default()
    };
    sim.validate().map_err(super::simulate::sim_flag)?;
    let command = std::iter::once("regroup".to_owned())
        .chain(std::env::args().skip(1))
        .collect::<Vec<_>>()
        .join(" ");
    let bar = crate::progress::bar(planners.len() as u64, "{elapsed_precise} [{bar:40}] {msg}");
    bar.set_message(format!(
        "planning and flying {} survivors with {} planners",
        scenario.survivor_count(),
        planners.len()
    ));
    bar.enable_steady_tick(std::time::Duration::from_millis(200));
    let study = regroup_report::study::scenario_study(
        &scenario,
        &planners,
        &sim,
        args.safe,
        // The default comparison leaves out a planner that cannot plan this scenario (doa's
        // search on a 3D formation, say) instead of failing the whole report; one named with
        // --planners still fails it.
        args.planners.is_empty(),
        command,
        &|_| bar.inc(1),
    );
    bar.finish_and_clear();
    let mut study = study?;
    if let Some(reason) = energy_left_out {
        study.not_planned.push(regroup_report::study::NotPlanned {
            planner: PlannerKind::MinEnergy,
            reason,
        });
    }
    for left in &study.not_planned {
        eprintln!(
            "regroup: {} left out of the report: {} (name it with --planners to include it; one \
             that cannot plan then fails the report)",
            left.planner.name(),
            left.reason
        );
    }
    regroup_report::write::write_scenario_report(&study, &out)?;
    for m in &study.methods {
        println!(
            "{:<10} D_T {:>12.4} m  D_M {:>9.4} m  min D_C {:>8} m  E {:>10.4} J  {}",
            m.planner.name(),
            m.total_distance,
            m.max_distance,
            m.min_separation
                .map_or("-".to_owned(), |d| format!("{d:.4}")),
            m.energy,
            if m.certified {
                "certified"
            } else {
                "not certified"
            }
        );
    }
    let required = scenario.min_separation();
    let mut certified_collided = false;
    for m in &study.methods {
        if let (Some(d), Some([p, q])) = (m.min_separation, m.min_separation_pair)
            && d <= required
        {
            eprintln!(
                "regroup: warning: collision ({}): drones {p} and {q} came within {d:.4} m of \
                 each other (2 r_d = {required} m)",
                m.planner.name()
            );
            certified_collided |= m.certified;
        }
    }
    super::simulate::explain_certified_collision(certified_collided, sim.reference);
    for m in study.methods.iter().filter(|m| m.settle_time_s.is_none()) {
        eprintln!(
            "regroup: warning: {}'s flight did not settle within the {} s time limit: its D_C, KE \
             and E cover those {} s only, not the whole flight; raise --time-limit to compare \
             whole flights",
            m.planner.name(),
            args.time_limit,
            args.time_limit
        );
    }
    // What --safe changed is always printed (as `plan --safe` does), refusals too.
    let mut refused = false;
    for m in &study.methods {
        if let Some(repair) = &m.repair {
            refused |= repair.starts_with("refused");
            eprintln!("regroup: --safe ({}): {repair}", m.planner.name());
        }
    }
    crate::note!(
        "regroup: wrote {}/index.html (and results.json, plans.csv, pairs.csv, figures, players)",
        out.display()
    );
    Ok(if refused {
        ExitCode::from(3)
    } else {
        ExitCode::SUCCESS
    })
}

/// Why the default comparison leaves min-energy out of `scenario`'s report, or `None` when it
/// compares it: beyond [`MIN_ENERGY_UP_TO`] survivors (its dense solver), where it cannot plan
/// the scenario at all (its own reason), or out of one horizontal plane under another reference
/// than the step (where it refuses to plan).
fn min_energy_left_out(
    scenario: &regroup_core::Scenario,
    reference: regroup_sim::ReferenceKind,
) -> Option<String> {
    let survivors = scenario.survivor_count();
    if survivors > MIN_ENERGY_UP_TO {
        return Some(format!(
            "{survivors} survivors; by default the report compares min-energy on at most \
             {MIN_ENERGY_UP_TO} (its dense solver grows as n^3: docs/ENERGY.md)"
        ));
    }
    if let Some(error) =
        regroup_plan::min_energy::why_not(scenario, regroup_plan::FillPolicy::First)
    {
        return Some(error.to_string());
    }
    (regroup_plan::min_energy::flies_every_pair(scenario, regroup_plan::FillPolicy::First)
        && reference != regroup_sim::ReferenceKind::Step)
        .then(|| {
            "under the synchronized reference min-energy plans formations in one horizontal \
             plane only (a slow climb's E is mostly the height still off when it counts as \
             settled: docs/ENERGY.md); --reference step compares it"
                .to_owned()
        })
}
