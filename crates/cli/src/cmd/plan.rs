//! `regroup plan`: which survivor takes which slot, by a chosen planner.

use std::process::ExitCode;
use std::time::Instant;

use regroup_core::number;
use regroup_plan::json::PlanJson;
use regroup_plan::{ChainSearch, FillPolicy, Plan, PlannerChoice, PlannerKind, Tps};
use serde::Serialize;

use super::{print_json, print_text};
use crate::UsageError;
use crate::table::{Table, fixed};

/// The fill policy, as a command-line value.
#[derive(Debug, Clone, Copy, clap::ValueEnum)]
pub enum Fill {
    /// The N survivors take slots 1..N (the paper).
    First,
    /// The N survivors take whichever N slots are best for the planner's objective.
    Best,
}

impl From<Fill> for FillPolicy {
    fn from(fill: Fill) -> Self {
        match fill {
            Fill::First => FillPolicy::First,
            Fill::Best => FillPolicy::Best,
        }
    }
}

/// Where the formation goes, as a command-line value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum PlacementArg {
    /// Where the scenario puts it (the paper).
    Fixed,
    /// Moved by the translation that, with the assignment, minimises the planner's objective.
    Translate,
    /// Moved, turned about the vertical axis and scaled within --scale-range, jointly with the
    /// assignment.
    Free,
}

/// `--planner`'s values: the registry's names (so `--help` and the error for a wrong name list
/// them all).
pub fn planner_parser() -> impl clap::builder::TypedValueParser<Value = PlannerKind> {
    use clap::builder::TypedValueParser;
    clap::builder::PossibleValuesParser::new(PlannerKind::ALL.iter().map(|k| k.name())).try_map(
        |name: String| {
            PlannerKind::from_name(&name).ok_or_else(|| format!("unknown planner {name:?}"))
        },
    )
}

/// The planner options shared by `plan` and `simulate`.
#[derive(Debug, clap::Args)]
pub struct PlannerArgs {
    /// The planner (`regroup plan --list` describes each).
    #[arg(long, short, default_value = "capt", value_parser = planner_parser())]
    pub planner: PlannerKind,
    /// Which slots to fill: `first` (slots 1..N, the paper) or `best` (exact planners only).
    #[arg(long, value_enum, default_value = "first")]
    pub fill: Fill,
    /// TPS regularisation lambda (>= 0; tps only).
    #[arg(long, allow_hyphen_values = true)]
    pub lambda: Option<f64>,
    /// Line-of-sight clearance in metres for doa and toa [default: 0.5].
    #[arg(long, value_name = "METRES", allow_hyphen_values = true)]
    pub los_clearance: Option<f64>,
    /// Search budget (explored nodes) for doa and toa [default: 10000000].
    #[arg(long, value_name = "NODES", allow_hyphen_values = true)]
    pub budget: Option<u64>,
    /// Never return a plan that fails the separation check (synchronized straight moves, every
    /// pair more than 2 r_d + its flight margin apart, 0.05-0.25 m by the pair's relative speed;
    /// docs/SAFETY.md): replace it by the capt plan when
    /// that passes, else repair it with start delays (moves flown in waves) or altitude layers
    /// (climb, cross, descend), else stop with exit code 3. What was changed is printed on
    /// stderr.
    #[arg(long)]
    pub safe: bool,
    /// Where the formation goes: `fixed` (where the scenario puts it), `translate` (all its
    /// slots moved by the translation that, with the assignment, minimises the planner's
    /// objective: the joint optimum for capt with --fill first, a local one otherwise) or
    /// `free` (moved, turned about the vertical axis through the slots' centroid and scaled
    /// within --scale-range: a local optimum from several starts). capt, min-total, min-max and
    /// min-energy (its E under the step reference). The drones stay where they are; the
    /// placement is printed on stderr and in --json's `placement` (docs/PLACEMENT.md).
    #[arg(long, value_enum, default_value = "fixed")]
    pub placement: PlacementArg,
    /// With --placement free: the scales the formation may take, LOW,HIGH (0 < LOW <= HIGH;
    /// LOW is raised if need be to keep the slots more than 2 r_d apart) [default: 1,1, no
    /// resizing].
    #[arg(
        long,
        value_name = "LOW,HIGH",
        value_delimiter = ',',
        num_args = 1,
        allow_hyphen_values = true
    )]
    pub scale_range: Option<Vec<f64>>,
}

/// An error for min-energy with `--placement translate` or `free` under the synchronized
/// reference: the placement minimises the step reference's E (a synchronized table depends on
/// the plan's longest move, so each trial placement would fly one), which is not what that
/// flight uses.
pub fn refuse_synchronized_energy_placement(
    args: &PlannerArgs,
    synchronized: bool,
) -> Result<(), UsageError> {
    if synchronized
        && args.planner == PlannerKind::MinEnergy
        && args.placement != PlacementArg::Fixed
    {
        return Err(UsageError(
            "--placement with min-energy minimises E under the step reference: add --reference \
             step, or under the synchronized reference use --placement with min-max (whose D_M \
             sets the duration min-energy plans for)"
                .into(),
        ));
    }
    Ok(())
}

/// The scenario with its formation placed as `args.placement` asks (unchanged for `fixed`),
/// and what the placement did; says so on stderr.
pub fn place(
    scenario: regroup_core::Scenario,
    args: &PlannerArgs,
) -> anyhow::Result<(regroup_core::Scenario, Option<regroup_plan::Placed>)> {
    use regroup_plan::{Placement, ScaleRange};
    let placement = match args.placement {
        PlacementArg::Fixed => Placement::Fixed,
        PlacementArg::Translate => Placement::Translate,
        PlacementArg::Free => Placement::Free,
    };
    let scales = match (&args.scale_range, placement) {
        (None, _) => ScaleRange::default(),
        (Some(_), Placement::Fixed | Placement::Translate) => {
            return Err(UsageError(format!(
                "--scale-range applies to --placement free only (here --placement {})",
                placement.name()
            ))
            .into());
        }
        (Some(v), Placement::Free) => match v.as_slice() {
            [low, high] => ScaleRange {
                low: *low,
                high: *high,
            },
            _ => {
                return Err(UsageError(format!(
                    "--scale-range takes two numbers LOW,HIGH (e.g. 0.8,1.25), not {} of them",
                    v.len()
                ))
                .into());
            }
        },
    };
    if placement == Placement::Fixed {
        return Ok((scenario, None));
    }
    // Each start of the alternation plans the scenario again, and min-energy's plans are dense
    // (BENCHMARKS.md, "--placement": 900 survivors take 5 s with translate, 83 s with free).
    let survivors = scenario.survivor_count();
    if args.planner == PlannerKind::MinEnergy && survivors > 100 {
        crate::note!(
            "regroup: note: --placement {} with min-energy plans {survivors} survivors many times \
             over (900 took {} s on 2 cores); capt's placement takes a fraction of that",
            placement.name(),
            if placement == Placement::Free { 83 } else { 5 }
        );
    }
    let placed = regroup_plan::placement::place(
        &scenario,
        args.planner,
        args.fill.into(),
        placement,
        scales,
    )?;
    // Shown to 4 places: a rounding residue is 0, not -0.0000.
    let shown = |x: f64| if x.abs() < 5e-5 { 0.0 } else { x };
    let s = placed.similarity;
    let (what, unit) = match args.planner {
        PlannerKind::Capt => ("sum of squares", "m^2"),
        PlannerKind::MinMax => ("D_M", "m"),
        PlannerKind::MinEnergy => ("E (the step reference's table)", "J"),
        _ => ("D_T", "m"),
    };
    let turned = if placement == Placement::Free {
        format!(
            ", turned {:.4} deg and scaled {:.6} about ({:.4}, {:.4}, {:.4})",
            shown(s.rotation_rad.to_degrees()),
            s.scale,
            shown(s.pivot.x),
            shown(s.pivot.y),
            shown(s.pivot.z)
        )
    } else {
        String::new()
    };
    crate::note!(
        "regroup: --placement {}: the formation moved by ({:.4}, {:.4}, {:.4}) m{turned}; {what} \
         {:.4} -> {:.4} {unit} ({})",
        placement.name(),
        shown(s.translation.x),
        shown(s.translation.y),
        shown(s.translation.z),
        placed.objective_fixed,
        placed.objective_placed,
        if placed.global || placed.objective_placed <= 1e-12 {
            "the joint optimum"
        } else {
            "a local optimum of the alternation"
        }
    );
    let scenario = placed.scenario.clone();
    Ok((scenario, Some(placed)))
}

/// Arguments of `regroup plan`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scenario name (`regroup scenarios` lists them), a .toml or .json file, or `-`
    /// for standard input.
    #[arg(value_name = "SCENARIO", required_unless_present = "list")]
    scenario: Option<String>,
    #[command(flatten)]
    planner: PlannerArgs,
    /// Print JSON on stdout instead of text (with --list: the planners as JSON).
    #[arg(long)]
    json: bool,
    /// List the planners with one line each, and exit.
    #[arg(
        long,
        conflicts_with_all = ["scenario", "planner", "fill", "lambda", "los_clearance", "budget", "safe"]
    )]
    list: bool,
}

/// The planner `args` ask for, with their parameters; parameters for another planner are a
/// usage error rather than silently ignored.
pub fn choose(args: &PlannerArgs) -> Result<PlannerChoice, UsageError> {
    let misplaced = |flag: &str, owner: &str| {
        UsageError(format!(
            "{flag} applies to {owner} only, not to --planner {}",
            args.planner
        ))
    };
    let kind = args.planner;
    let non_negative = |flag: &str, value: Option<f64>| match value {
        Some(x) if !(x.is_finite() && x >= 0.0) => Err(UsageError(format!(
            "{flag} must be a finite number >= 0, not {x}"
        ))),
        // -0 is 0 (and prints as 0 in the plan's parameters).
        other => Ok(other.map(|x| x + 0.0)),
    };
    let lambda = non_negative("--lambda", args.lambda)?;
    let los_clearance = non_negative("--los-clearance", args.los_clearance)?;
    if args.budget == Some(0) {
        return Err(UsageError(
            "--budget must be at least 1 explored node, not 0".into(),
        ));
    }
    let chain = |base: ChainSearch| ChainSearch {
        los_clearance: los_clearance.unwrap_or(base.los_clearance),
        budget: args.budget.unwrap_or(base.budget),
        ..base
    };
    if args.lambda.is_some() && kind != PlannerKind::Tps {
        return Err(misplaced("--lambda", "tps"));
    }
    if !matches!(kind, PlannerKind::Doa | PlannerKind::Toa) {
        if args.los_clearance.is_some() {
            return Err(misplaced("--los-clearance", "doa and toa"));
        }
        if args.budget.is_some() {
            return Err(misplaced("--budget", "doa and toa"));
        }
    }
    Ok(match kind {
        PlannerKind::Tps => PlannerChoice::Tps(Tps::with_lambda(lambda.unwrap_or(0.0))),
        PlannerKind::Doa => PlannerChoice::Doa(chain(ChainSearch::doa())),
        PlannerKind::Toa => PlannerChoice::Toa(chain(ChainSearch::toa())),
        other => other.with_defaults(),
    })
}

/// Plans a scenario, or lists the planners.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    if args.list {
        if args.json {
            #[derive(Serialize)]
            struct PlannerJson {
                name: &'static str,
                from_paper: bool,
                summary: &'static str,
            }
            let planners: Vec<PlannerJson> = PlannerKind::ALL
                .iter()
                .map(|k| PlannerJson {
                    name: k.name(),
                    from_paper: k.is_from_paper(),
                    summary: k.summary(),
                })
                .collect();
            print_json(&planners)?;
            return Ok(ExitCode::SUCCESS);
        }
        let mut table = Table::new(&["planner", "what it does"]);
        for &kind in PlannerKind::ALL {
            table.row(vec![kind.name().to_owned(), kind.summary().to_owned()]);
        }
        print_text(&table.render())?;
        return Ok(ExitCode::SUCCESS);
    }
    let name = args.scenario.as_deref().unwrap_or_default();
    let scenario = regroup_core::load(name)?;
    let planner = choose(&args.planner)?;
    let (scenario, placed) = place(scenario, &args.planner)?;
    let started = Instant::now();
    // The reference does not matter for planning alone.
    let supervisor = supervisor(planner, &args.planner, regroup_sim::ReferenceKind::Step);
    note_if_slow(args.planner.planner, &scenario, args.planner.fill.into());
    let spinner = crate::progress::spinner(format!(
        "planning {} survivors with {}",
        scenario.survivor_count(),
        args.planner.planner
    ));
    let planned = supervisor.plan(&scenario);
    spinner.finish_and_clear();
    let (plan, change) = planned?;
    if let Some(change) = &change {
        eprintln!("regroup: --safe: {change}");
    }
    let seconds = started.elapsed().as_secs_f64();
    if args.json {
        print_json(
            &PlanJson::new(&plan, scenario.name(), seconds)
                .repaired(&plan, change.as_deref())
                .placed(placed.as_ref()),
        )?;
    } else {
        print_text(&to_text(&plan, &scenario, seconds))?;
    }
    warn_if_invalid(&plan);
    Ok(if plan.valid() {
        ExitCode::SUCCESS
    } else {
        // Printed in full, so the user sees what is wrong, but not a plan to use.
        ExitCode::from(crate::EXIT_UNACCEPTABLE)
    })
}

/// Warns when a certified flight runs at another peak speed than the one the flight margin was
/// measured at (its relative speeds are those of the 1 m/s reference: docs/SAFETY.md).
pub fn warn_if_margin_unmeasured(max_speed: f64) {
    let measured = regroup_plan::FLIGHT_MARGIN.peak_speed;
    if (max_speed - measured).abs() > 1e-9 {
        eprintln!(
            "regroup: warning: the certificate's flight margin was measured at a {measured} m/s \
             peak speed; at --max-speed {max_speed} it is not validated (docs/SAFETY.md: re-run \
             the margin_fit and flight_margin studies at that speed)"
        );
    }
}

/// Tells the user, before a long wait, that the paper's planners do not scale: TPS anneals a
/// dense spline over all survivors (measured on 2 cores: 0.3 s at 45 survivors, 1.8 s at 90,
/// 8.6 s at 180, so about n^2.4, and minutes from some 500), and doa and toa search
/// exponentially many chains (a 2,700-survivor grid exhausts the 10^7-node budget after 142 s).
pub fn note_if_slow(
    kind: PlannerKind,
    scenario: &regroup_core::Scenario,
    fill: regroup_plan::FillPolicy,
) {
    let survivors = scenario.survivor_count();
    let slow = match kind {
        PlannerKind::Tps => survivors > 300,
        PlannerKind::Doa | PlannerKind::Toa => survivors > 50,
        _ => false,
    };
    if slow {
        crate::note!(
            "regroup: note: {kind} on {survivors} survivors can take minutes (it is one of the \
             paper's planners, which grow {} with the swarm); min-total, min-max and capt plan \
             this in well under a second",
            if kind == PlannerKind::Tps {
                "as about n^2.4"
            } else {
                "exponentially"
            }
        );
    }
    // Only when min-energy will plan them (past `MAX_FLOWN_MOVES` it refuses at once, and
    // says why).
    if kind == PlannerKind::MinEnergy
        && let Some(moves) = regroup_plan::min_energy::moves_to_fly(scenario, fill)
        && moves > 5_000
    {
        crate::note!(
            "regroup: note: out of one horizontal plane min-energy flies every distinct move \
             (survivor to slot) with the model, here {moves}: about 1 ms a move on 2 cores, so \
             up to {:.0} s",
            moves as f64 * 1e-3
        );
    }
    if kind == PlannerKind::MinEnergy
        && survivors > 5_000
        && regroup_plan::min_energy::can_plan(scenario, fill)
    {
        crate::note!(
            "regroup: note: min-energy on {survivors} survivors can take minutes (its dense \
             solver grows as n^3; 9,000 survivors of a fill-first grid took 13 s); min-total plans \
             this in a second, and where survivors close ranks its E came within 1.13x of \
             min-energy's, though its far moves cross the formation (fly it with --safe; \
             docs/ENERGY.md)"
        );
    }
}

/// The mission's policy for `planner` with the fill policy and `--safe` of `args`.
pub fn supervisor(
    planner: PlannerChoice,
    args: &PlannerArgs,
    reference: regroup_sim::ReferenceKind,
) -> regroup_mission::Supervisor {
    regroup_mission::Supervisor {
        fill: args.fill.into(),
        safe: args.safe,
        ..regroup_mission::Supervisor::new(planner, reference)
    }
}

/// Tells the user, on stderr, that a plan failed the validity check.
pub fn warn_if_invalid(plan: &Plan) {
    if !plan.valid() {
        eprintln!(
            "regroup: warning: the {} plan is not valid: {}",
            plan.planner,
            plan.problems.join("; ")
        );
    }
}

fn to_text(plan: &Plan, scenario: &regroup_core::Scenario, seconds: f64) -> String {
    let parameters: Vec<String> = plan
        .parameters
        .iter()
        .map(|(k, v)| format!("{k} = {v}"))
        .collect();
    let mut out = format!(
        "{}: planner {}{} , fill {}\n\n",
        scenario.name(),
        plan.planner,
        if parameters.is_empty() {
            String::new()
        } else {
            format!(" ({})", parameters.join(", "))
        },
        plan.fill.name()
    )
    .replace(" ,", ",");
    if plan.moves.is_empty() {
        out.push_str("no drone moves: every survivor is already on its slot\n");
    } else {
        let mut table = Table::new(&[
            "drone",
            "from x",
            "from y",
            "from z",
            "slot",
            "distance (m)",
        ]);
        for m in &plan.moves {
            table.row(vec![
                number(m.drone).to_string(),
                fixed(m.from.x, 3),
                fixed(m.from.y, 3),
                fixed(m.from.z, 3),
                number(m.slot).to_string(),
                fixed(m.distance, 4),
            ]);
        }
        out.push_str(&table.render());
    }
    let stays: Vec<String> = plan
        .assignment
        .iter()
        .filter(|t| plan.moves.iter().all(|m| m.drone != t.drone))
        .map(|t| number(t.drone).to_string())
        .collect();
    if !stays.is_empty() && !plan.moves.is_empty() {
        out.push_str(&format!("staying on their slots: {}\n", stays.join(", ")));
    }
    if let Some(staging) = &plan.staging {
        out.push_str(&stages_text(plan, staging));
    }
    out.push_str(&format!(
        "\nD_T (total distance)  {:.4} m\nD_M (longest move)    {:.4} m\nsum of squares        {:.4} m^2\n",
        plan.total_distance, plan.max_distance, plan.sum_squared_distance
    ));
    if let Some(c) = plan.capt() {
        out.push_str(&match c.separation_bound {
            // Delta: the least start-start and slot-slot distance (Turpin et al., Theorem 4).
            Some(bound) if c.holds => format!(
                "CAPT certificate      holds: with synchronized straight moves no two drones come \
                 closer than Delta / sqrt 2 = {bound:.4} m > 2 r_d = {} m (Delta: the least \
                 distance between two starts or two slots; no flight margin, which the \
                 separation check adds)\n",
                c.required
            ),
            Some(bound) => format!(
                "CAPT certificate      proves nothing here: its bound Delta / sqrt 2 = {bound:.4} \
                 m is not above 2 r_d = {} m (Delta: the least distance between two starts or \
                 two slots); the separation check decides\n",
                c.required
            ),
            None => "CAPT certificate      holds: a single drone cannot collide\n".to_owned(),
        });
    }
    out.push_str(&format!(
        "separation check      {}: {} (needs > 2 r_d + their flight margin = {} + {:.3} m; \
         synchronized straight moves{})\n",
        if plan.separation.certified {
            "certified"
        } else {
            "NOT certified"
        },
        regroup_plan::safe::describe_plan_worst(plan),
        plan.separation.required,
        plan.separation.worst_margin(),
        if plan.staging.is_some() {
            " in every stage"
        } else {
            ""
        }
    ));
    // The decisive pair is the one of least clearance; say which pair is closest when that is
    // another (its margin is smaller).
    if let (Some(closest), Some(worst)) = (plan.closest_pair(scenario), plan.separation.worst)
        && (closest.first, closest.second) != (worst.first, worst.second)
        && closest.distance < worst.distance
    {
        out.push_str(&format!(
            "closest pair          drones {} and {}, {:.4} m: closer, but they move slower \
             relative to each other, so their flight margin is smaller and the pair above is \
             the one nearest its limit\n",
            number(closest.first),
            number(closest.second),
            closest.distance
        ));
    }
    if let Some(n) = plan.explored_nodes() {
        out.push_str(&format!("search nodes          {n}\n"));
    }
    if let Some(e) = plan.energy() {
        out.push_str(&match e.flown_moves {
            None => format!(
                "energy E (table)      {:.4} J, step reference (the table is within {:.2} % of \
                 the model; `regroup simulate` flies it)\n",
                e.planned_energy_j,
                100.0 * e.table_relative_error
            ),
            Some(moves) => format!(
                "energy E (flown)      {:.4} J, step reference (out of the horizontal plane \
                 every pair's move is flown with the model: {moves} distinct moves{})\n",
                e.planned_energy_j,
                match e.unflyable_moves {
                    0 => String::new(),
                    1 => ", 1 of them diverges in the model and is not used".to_string(),
                    n => format!(", {n} of them diverge in the model and are not used"),
                }
            ),
        });
    }
    out.push_str(&format!(
        "valid                 {}\nplanning time         {:.3} ms\n",
        if plan.valid() { "yes" } else { "NO" },
        seconds * 1e3
    ));
    for problem in &plan.problems {
        out.push_str(&format!("  problem: {problem}\n"));
    }
    out
}

/// The stages of a plan `--safe` repaired with delays or layers: what each drone does in each.
fn stages_text(plan: &Plan, staging: &regroup_plan::Staging) -> String {
    let mut out = format!(
        "\nflown in {} stages ({}), each begun once every drone is at rest; {} m of reference \
         path, {:.1} s more reference time than one move at 1 m/s peak:\n",
        staging.stages.len(),
        match staging.kind {
            regroup_plan::StagingKind::Delays => format!(
                "start delays: {}",
                staging
                    .delays
                    .iter()
                    .map(|&(d, w)| format!("drone {} in wave {}", number(d), w + 1))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            regroup_plan::StagingKind::Layers => format!(
                "altitude layers {} m apart: {}",
                staging.layer_spacing,
                staging
                    .lifts
                    .iter()
                    .map(|l| format!(
                        "drone {} through layer {} at {} m",
                        number(l.drone),
                        l.layer,
                        fixed(l.altitude, 3)
                    ))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        },
        fixed(staging.path_length(), 4),
        staging.added_time_s(plan.max_distance, 1.0)
    );
    let mut table = Table::new(&[
        "stage", "drone", "from x", "from y", "from z", "to x", "to y", "to z",
    ]);
    for (k, legs) in staging.stages.iter().enumerate() {
        for leg in legs.iter().filter(|l| l.from != l.to) {
            table.row(vec![
                (k + 1).to_string(),
                number(leg.drone).to_string(),
                fixed(leg.from.x, 3),
                fixed(leg.from.y, 3),
                fixed(leg.from.z, 3),
                fixed(leg.to.x, 3),
                fixed(leg.to.y, 3),
                fixed(leg.to.z, 3),
            ]);
        }
    }
    out.push_str(&table.render());
    out
}
