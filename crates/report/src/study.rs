//! The paper study: every built-in case, planned by every planner, flown with the paper's
//! step reference, measured, and set beside the paper's numbers.

use rayon::prelude::*;
use regroup_core::{Scenario, ScenarioError, number};
use regroup_metrics::{Indices, Metrics, crossing_paths, evaluate};
use regroup_mission::{MissionError, simulate};
use regroup_plan::{FillPolicy, Plan, PlanError, Planner, PlannerKind, Tps};
use regroup_sim::{SimParams, Trace};
use serde::Serialize;

use crate::paper_data::PaperTables;

/// Why the study could not be run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A scenario could not be loaded.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// A planner failed.
    #[error("{case}")]
    Plan {
        /// The case.
        case: String,
        /// What the planner said.
        #[source]
        source: PlanError,
    },
    /// A simulation failed.
    #[error("{case}, {planner}")]
    Simulation {
        /// The case.
        case: String,
        /// The planner.
        planner: PlannerKind,
        /// What the simulator (or the plan check before it) said.
        #[source]
        source: MissionError,
    },
    /// A case name that is not one of the paper's (`paper-sS-cC`).
    #[error(
        "{0} is not one of the paper's cases (paper-s1-c1 ... paper-s6-c2); for any other \
         scenario, `regroup report {0}` writes the same kind of report"
    )]
    NotAPaperCase(String),
}

/// One drone's flown path in the plane, for the figures (10 Hz), m.
#[derive(Debug, Clone, Serialize)]
pub struct FlownPath {
    /// The drone, 1-based.
    pub drone: usize,
    /// (x, y) samples.
    pub xy: Vec<[f64; 2]>,
}

/// D_C of one pair: ours beside the paper's.
#[derive(Debug, Clone, Serialize)]
pub struct PairComparison {
    /// Drone, 1-based.
    pub p: usize,
    /// Drone, 1-based.
    pub q: usize,
    /// Ours, flown, m.
    pub ours: f64,
    /// The paper's Tables 3-5, m, when it lists the pair for this method.
    pub paper: Option<f64>,
}

/// The paper's Table 6 row for a method, when it has one.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct PaperRow {
    /// D_T, m.
    pub total_distance: f64,
    /// KE, J.
    pub kinetic_energy: f64,
    /// E, J.
    pub energy: f64,
}

/// A planner as its command-line name, in JSON.
fn planner_name<S: serde::Serializer>(kind: &PlannerKind, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(kind.name())
}

/// One planner on one case.
#[derive(Debug, Clone, Serialize)]
pub struct MethodStudy {
    /// The planner (serialised by its name).
    #[serde(serialize_with = "planner_name")]
    pub planner: PlannerKind,
    /// One of the paper's three.
    pub from_paper: bool,
    /// Whether the plan passed the validity check.
    pub valid: bool,
    /// With `--safe`: what was changed to get a certified plan (the repair's kind and
    /// description, or why none exists, the planner's own plan being flown then); `None`
    /// without `--safe` or when the plan was certified as it was.
    pub repair: Option<String>,
    /// (drone, slot), 1-based, every survivor.
    pub assignment: Vec<[usize; 2]>,
    /// D_T, m.
    pub total_distance: f64,
    /// D_M, m.
    pub max_distance: f64,
    /// Sum of squared move lengths, m^2.
    pub sum_squared_distance: f64,
    /// Flown path length, m.
    pub distance_flown: f64,
    /// Smallest flown D_C, m.
    pub min_separation: Option<f64>,
    /// The pair that reached it, 1-based.
    pub min_separation_pair: Option<[usize; 2]>,
    /// Smallest D_C if flown as synchronized straight lines, m.
    pub planned_min_separation: Option<f64>,
    /// Whether the plan passes regroup's separation check (synchronized straight lines, every
    /// pair more than 2 r_d + its flight margin apart).
    pub certified: bool,
    /// The closest pair under synchronized straight lines, 1-based (the check's decisive pair, of
    /// least clearance under the flight margin, can be another).
    pub certificate_pair: Option<[usize; 2]>,
    /// When the closest pair is closest, as the fraction of the move in [0, 1].
    pub certificate_fraction: Option<f64>,
    /// KE, J.
    pub kinetic_energy: f64,
    /// E, J.
    pub energy: f64,
    /// Settling time, s.
    pub settle_time_s: Option<f64>,
    /// D_C of every pair, ours and the paper's.
    pub pairs: Vec<PairComparison>,
    /// Pairs of drones whose straight paths cross (1-based).
    pub crossing_paths: Vec<[usize; 2]>,
    /// The paper's Table 6 values for this method.
    pub paper: Option<PaperRow>,
    /// Eqs. 13-15 among the paper's three methods (for those three only), %.
    pub indices: Option<IndicesRow>,
    /// Flown paths, for the figures.
    #[serde(skip)]
    pub paths: Vec<FlownPath>,
    /// The flight at the samples the report's players read ([`crate::player::FlightFrames::of_trace_at`]
    /// at the default frame rate), for the players.
    #[serde(skip)]
    pub flight: crate::player::FlightFrames,
}

/// The indices of Eqs. 13-15, %.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct IndicesRow {
    /// D_C%.
    pub collision: f64,
    /// D_T%.
    pub distance: f64,
    /// E%.
    pub energy: f64,
}

/// The TPS lambda limit of one case (Table 7).
#[derive(Debug, Clone, Serialize)]
pub struct LambdaLimit {
    /// The largest lambda found for which TPS's plan is valid and collision-free: the limit when
    /// `first_failure` is set, otherwise the end of the sweep (10^6; no limit found).
    pub limit: f64,
    /// The smallest lambda found above it at which it is not (None: none up to the sweep's end).
    pub first_failure: Option<f64>,
    /// Why the plan at `first_failure` fails.
    pub failure: Option<String>,
    /// The paper's Table 7 value.
    pub paper: Option<f64>,
}

/// One case.
#[derive(Debug, Clone, Serialize)]
pub struct CaseStudy {
    /// `paper-sS-cC`.
    pub name: String,
    /// Swarm 1-6.
    pub swarm: u32,
    /// Failure case 1-2.
    pub case: u32,
    /// Drones before the failure.
    pub drones: usize,
    /// Failed drones, 1-based.
    pub failed: Vec<usize>,
    /// 2 r_d, m.
    pub min_separation_required: f64,
    /// Every planner, in `PlannerKind::ALL` order.
    pub methods: Vec<MethodStudy>,
    /// Table 7.
    pub lambda_limit: LambdaLimit,
    /// The scenario, for the figures and the players.
    #[serde(skip)]
    pub scenario: Scenario,
}

/// The whole study.
#[derive(Debug, Clone, Serialize)]
pub struct Study {
    /// regroup's version.
    pub version: &'static str,
    /// The command that produced it.
    pub command: String,
    /// The rotor power constant used, W/N^1.5.
    pub power_constant: f64,
    /// Where the paper's numbers come from.
    pub paper_source: String,
    /// The cases.
    pub cases: Vec<CaseStudy>,
    /// Fig. 9's plan: TPS just above its lambda limit on swarm 1 case 2, or on the first case
    /// that has a limit (`None` when no case has one). Not in results.json, whose cases hold
    /// the limit itself.
    #[serde(skip)]
    pub stiff_tps: Option<StiffTps>,
}

/// A TPS plan just above a case's lambda limit (Fig. 9).
#[derive(Debug, Clone)]
pub struct StiffTps {
    /// Index of the case in [`Study::cases`].
    pub case: usize,
    /// The lambda planned with: the first that failed.
    pub lambda: f64,
    /// (drone, slot), both 1-based, of the (invalid) plan.
    pub assignment: Vec<[usize; 2]>,
}

/// Fig. 9's plan for `cases` (see [`Study::stiff_tps`]).
fn stiff_tps(cases: &[CaseStudy]) -> Result<Option<StiffTps>, StudyError> {
    let has_limit = |c: &&CaseStudy| c.lambda_limit.first_failure.is_some();
    let Some(c) = cases
        .iter()
        .filter(has_limit)
        .find(|c| c.name == "paper-s1-c2")
        .or_else(|| cases.iter().find(has_limit))
    else {
        return Ok(None);
    };
    let lambda = c.lambda_limit.first_failure.unwrap_or(0.0);
    let scenario = regroup_core::load(&c.name)?;
    let plan = Tps::with_lambda(lambda)
        .plan(&scenario, FillPolicy::First)
        .map_err(|source| StudyError::Plan {
            case: c.name.clone(),
            source,
        })?;
    Ok(Some(StiffTps {
        case: cases.iter().position(|x| x.name == c.name).unwrap_or(0),
        lambda,
        assignment: plan
            .assignment
            .iter()
            .map(|t| [number(t.drone), number(t.slot)])
            .collect(),
    }))
}

/// Options of the study.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    /// Which built-in cases (names); all twelve when empty.
    pub cases: Vec<String>,
    /// Simulation parameters (the paper's step reference by default).
    pub sim: SimParams,
    /// The command line to record in the report.
    pub command: String,
}

impl Default for StudyOptions {
    fn default() -> Self {
        StudyOptions {
            cases: Vec::new(),
            sim: SimParams::default(),
            command: "regroup paper".to_owned(),
        }
    }
}

fn parse_case(name: &str) -> Option<(u32, u32)> {
    let rest = name.strip_prefix("paper-s")?;
    let (s, c) = rest.split_once("-c")?;
    Some((s.parse().ok()?, c.parse().ok()?))
}

fn paper_method(kind: PlannerKind) -> Option<&'static str> {
    match kind {
        PlannerKind::Tps => Some("TPS"),
        PlannerKind::Doa => Some("DOA"),
        PlannerKind::Toa => Some("TOA"),
        _ => None,
    }
}

/// Whether TPS at `lambda` gives a valid plan with no pair within 2 r_d when flown as
/// synchronized straight lines; the reason when not.
fn tps_verdict(scenario: &Scenario, lambda: f64) -> Result<Option<String>, PlanError> {
    let plan = Tps::with_lambda(lambda).plan(scenario, FillPolicy::First)?;
    if !plan.valid() {
        return Ok(Some(plan.problems.join("; ")));
    }
    // The closest pair under synchronized straight moves: Table 7 asks for 2 r_d, without the
    // flight margin (the certificate's worst pair is the one of least clearance under it).
    let required = scenario.min_separation();
    Ok(plan
        .closest_pair(scenario)
        .filter(|w| w.distance <= required)
        .map(|w| {
            format!(
                "drones {} and {} come within {:.3} m (2 r_d = {required} m)",
                number(w.first),
                number(w.second),
                w.distance
            )
        }))
}

/// The Table 7 search: lambda on a geometric sweep from 1e-3 to 1e6 (plus 0), and the first
/// failure refined by bisection to a relative width of 1e-4.
pub fn lambda_limit(scenario: &Scenario) -> Result<LambdaLimit, PlanError> {
    let mut good = 0.0;
    if tps_verdict(scenario, 0.0)?.is_some() {
        return Ok(LambdaLimit {
            limit: 0.0,
            first_failure: Some(0.0),
            failure: tps_verdict(scenario, 0.0)?,
            paper: None,
        });
    }
    let sweep: Vec<f64> = (0..=54)
        .map(|k| 1e-3 * 10f64.powf(k as f64 / 6.0))
        .collect();
    let mut bad = None;
    for &lambda in &sweep {
        if tps_verdict(scenario, lambda)?.is_some() {
            bad = Some(lambda);
            break;
        }
        good = lambda;
    }
    let Some(mut bad) = bad else {
        return Ok(LambdaLimit {
            limit: good,
            first_failure: None,
            failure: None,
            paper: None,
        });
    };
    while bad - good > 1e-4 * bad {
        let middle = 0.5 * (good + bad);
        if tps_verdict(scenario, middle)?.is_some() {
            bad = middle;
        } else {
            good = middle;
        }
    }
    Ok(LambdaLimit {
        limit: good,
        first_failure: Some(bad),
        failure: tps_verdict(scenario, bad)?,
        paper: None,
    })
}

fn flown_paths(trace: &Trace) -> Vec<FlownPath> {
    trace
        .drones
        .iter()
        .map(|d| FlownPath {
            drone: number(d.drone),
            xy: d.position.iter().step_by(10).map(|p| [p.x, p.y]).collect(),
        })
        .collect()
}

/// Which of the paper's cases a study is of, and the paper's numbers.
struct PaperCase<'a> {
    tables: &'a PaperTables,
    swarm: u32,
    case: u32,
}

fn method_study(
    kind: PlannerKind,
    scenario: &Scenario,
    plan: &Plan,
    repair: Option<String>,
    trace: &Trace,
    metrics: &Metrics,
    paper_case: Option<&PaperCase<'_>>,
) -> MethodStudy {
    let method = paper_case.and_then(|_| paper_method(kind));
    let paper_pairs: Vec<_> = paper_case
        .map(|p| p.tables.pairs(p.swarm, p.case).collect())
        .unwrap_or_default();
    let pairs = metrics
        .pairs
        .iter()
        .map(|p| {
            let (pn, qn) = (number(p.p), number(p.q));
            let paper = paper_pairs
                .iter()
                .find(|e| e.p == pn && e.q == qn)
                .and_then(|e| match method {
                    Some("TPS") => e.tps,
                    Some("DOA") => e.doa,
                    Some("TOA") => e.toa,
                    _ => None,
                });
            PairComparison {
                p: pn,
                q: qn,
                ours: p.distance,
                paper,
            }
        })
        .collect();
    let closest = plan.closest_pair(scenario);
    MethodStudy {
        planner: kind,
        from_paper: kind.is_from_paper(),
        valid: plan.valid(),
        repair,
        assignment: plan
            .assignment
            .iter()
            .map(|t| [number(t.drone), number(t.slot)])
            .collect(),
        total_distance: plan.total_distance,
        max_distance: plan.max_distance,
        sum_squared_distance: plan.sum_squared_distance,
        distance_flown: metrics.distance_flown,
        min_separation: metrics.min_separation.map(|p| p.distance),
        min_separation_pair: metrics.min_separation.map(|p| [number(p.p), number(p.q)]),
        planned_min_separation: closest.map(|w| w.distance),
        certified: plan.separation.certified,
        certificate_pair: closest.map(|w| [number(w.first), number(w.second)]),
        certificate_fraction: closest.map(|w| w.fraction),
        kinetic_energy: metrics.kinetic_energy,
        energy: metrics.energy,
        settle_time_s: metrics.settle_time_s,
        pairs,
        crossing_paths: crossing_paths(&plan.moves, 1e-9)
            .into_iter()
            .map(|(p, q)| [number(p), number(q)])
            .collect(),
        paper: method
            .zip(paper_case)
            .and_then(|(m, p)| p.tables.table6(p.swarm, p.case, m))
            .map(|r| PaperRow {
                total_distance: r.d_t,
                kinetic_energy: r.ke,
                energy: r.e,
            }),
        indices: None,
        paths: flown_paths(trace),
        // Only what the report's players read (the whole flight would be 10 times larger).
        flight: crate::player::FlightFrames::of_trace_at(
            trace,
            crate::player::PlayerOptions::default().frame_rate_hz,
        ),
    }
}

/// One planner on one scenario, planned (fill first), flown through the model and measured:
/// the path both `regroup paper` and `regroup report` take. `pairs_within`: list D_C only for
/// the pairs that came that close (large swarms).
fn measure(
    scenario: &Scenario,
    name: &str,
    kind: PlannerKind,
    sim: &regroup_sim::SimParams,
    pairs_within: Option<f64>,
    safe: bool,
    paper_case: Option<&PaperCase<'_>>,
) -> Result<(MethodStudy, Metrics), StudyError> {
    // The metrics and players need positions, velocities and energies only: without the
    // rotors' samples a trace is 56 bytes a drone-sample instead of 96.
    let sim = &regroup_sim::SimParams {
        record_rotors: false,
        ..*sim
    };
    let plan_error = |source| StudyError::Plan {
        case: name.to_owned(),
        source,
    };
    // min-energy minimises the E of the reference the drones will fly, as the mission's
    // supervisor has it do for `simulate` and `live`.
    let planner = match kind.with_defaults() {
        regroup_plan::PlannerChoice::MinEnergy(_) => {
            regroup_plan::PlannerChoice::MinEnergy(regroup_plan::MinEnergy::for_model(*sim))
        }
        other => other,
    };
    let flight_error = |source| StudyError::Simulation {
        case: name.to_owned(),
        planner: kind,
        source,
    };
    let (plan, repair, trace, metrics) = if scenario.events().is_empty() {
        let plan = planner
            .plan(scenario, FillPolicy::First)
            .map_err(plan_error)?;
        // `--safe` as `regroup plan --safe` does it; when no certified plan exists the
        // planner's own plan is flown, marked as refused, so that the comparison still shows it.
        let (plan, repair) = if safe {
            match regroup_plan::safe::make_safe(scenario, FillPolicy::First, plan.clone()) {
                Ok(safe) => {
                    let repair = safe.kind.map(|k| {
                        format!(
                            "{}: {}",
                            k.name(),
                            safe.change.as_deref().unwrap_or_default()
                        )
                    });
                    (safe.plan, repair)
                }
                Err(e @ PlanError::NotCertified { .. }) => (plan, Some(format!("refused: {e}"))),
                Err(e) => return Err(plan_error(e)),
            }
        } else {
            (plan, None)
        };
        let trace = simulate(scenario, &plan, sim).map_err(flight_error)?;
        let metrics = evaluate(&plan, &trace, pairs_within);
        (plan, repair, trace, metrics)
    } else {
        // Failures during the flight: the mission layer plans (made safe with `--safe`) and
        // replans after each, with `planner`'s choice (min-energy for the reference flown).
        let controller = regroup_sim::Controller::design(&sim.quad, &sim.weights)
            .map_err(|e| flight_error(regroup_sim::SimError::from(e).into()))?;
        let fly = |safe: bool| {
            let supervisor = regroup_mission::Supervisor {
                safe,
                ..regroup_mission::Supervisor::new(planner.clone(), sim.reference)
            };
            let mut world = regroup_mission::SimWorld::new(scenario, sim, &controller);
            let log = supervisor.run(scenario, &mut world)?;
            Ok::<_, regroup_mission::MissionError>((log, world.finish()?))
        };
        // A planner that cannot plan is its error, as without failures in flight (the study
        // may leave it out); the rest is the flight's.
        let study_error = |e: regroup_mission::MissionError| match e {
            regroup_mission::MissionError::Plan(source) => plan_error(source),
            other => flight_error(other),
        };
        let (log, trace, refused) = match fly(safe) {
            Ok((log, trace)) => (log, trace, None),
            // No certified plan at the start or after a failure: as without failures in
            // flight, the planner's own plans are flown, marked refused.
            Err(e) if safe && not_certified(&e) => {
                let reason = with_causes(&e);
                let (log, trace) = fly(false).map_err(study_error)?;
                (log, trace, Some(format!("refused: {reason}")))
            }
            Err(e) => return Err(study_error(e)),
        };
        let plans: Vec<&Plan> = log.decisions.iter().map(|d| &d.plan).collect();
        let metrics = regroup_metrics::evaluate_phases(&plans, &trace, pairs_within);
        // The plan the supervisor flew first (with `--safe`, possibly not the planner's own:
        // capt's, or staged) is the one the row describes, with what each replan changed.
        let repairs: Vec<String> = log
            .decisions
            .iter()
            .filter_map(|d| {
                // As without failures in flight: "kind: what was changed".
                let r = d.repair.as_deref()?;
                let kind = regroup_plan::RepairKind::of(&d.plan, Some(r))?.name();
                Some(match d.time_s {
                    0.0 => format!("{kind}: {r}"),
                    t => format!("after the failure at t = {t} s, {kind}: {r}"),
                })
            })
            .collect();
        let repair = refused.or_else(|| (!repairs.is_empty()).then(|| repairs.join("; ")));
        let Some(first) = log.decisions.into_iter().next().map(|d| d.plan) else {
            return Err(flight_error(regroup_mission::MissionError::NotCommanded));
        };
        (first, repair, trace, metrics)
    };
    Ok((
        method_study(kind, scenario, &plan, repair, &trace, &metrics, paper_case),
        metrics,
    ))
}

/// Whether the mission failed because no plan passed the separation check (`--safe`), at the
/// start or after a failure in flight.
fn not_certified(error: &regroup_mission::MissionError) -> bool {
    use regroup_mission::MissionError;
    matches!(
        error,
        MissionError::Plan(PlanError::NotCertified { .. })
            | MissionError::Replan {
                source: PlanError::NotCertified { .. },
                ..
            }
    )
}

/// An error's message with its causes', joined by ": ".
fn with_causes(error: &dyn std::error::Error) -> String {
    let mut text = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        text.push_str(&format!(": {cause}"));
        source = cause.source();
    }
    text
}

/// Above this many bytes of trace a flight may hold, `regroup report` flies its planners one
/// at a time (see [`scenario_study`]): 1 GiB, some 1,600 survivors flying to the default time limit
/// of 120 s.
const PARALLEL_FLIGHT_BYTES: f64 = 1024.0 * 1024.0 * 1024.0;

/// The most a flight of `drones` survivors with `sim` holds in its trace, bytes: every sample to
/// the time limit, each with a position, a velocity and an energy (56 bytes: [`measure`] keeps
/// no rotor samples).
fn flight_bytes(drones: usize, sim: &regroup_sim::SimParams) -> f64 {
    drones as f64 * (sim.time_limit_s * sim.sample_rate_hz).ceil() * 56.0
}

/// Every chosen planner on one scenario of the user's: `regroup report`.
#[derive(Debug, Clone, Serialize)]
pub struct ScenarioStudy {
    /// regroup's version.
    pub version: &'static str,
    /// The command that produced it.
    pub command: String,
    /// The scenario's name.
    pub name: String,
    /// Drones before the failure.
    pub drones: usize,
    /// Failed drones, 1-based.
    pub failed: Vec<usize>,
    /// 2 r_d, m.
    pub min_separation_required: f64,
    /// The reference the flights used (`step` or `synchronized`).
    pub reference: &'static str,
    /// Whether each plan was made safe (`--safe`).
    pub safe: bool,
    /// Failures during the flight: when, s, and which drones (1-based).
    pub events: Vec<(f64, Vec<usize>)>,
    /// D_C is listed for the pairs that came within this many metres (`None`: every pair).
    pub pairs_within: Option<f64>,
    /// The planners, in the order asked for.
    pub methods: Vec<MethodStudy>,
    /// The planners left out because they could not plan this scenario (with `skip_unplannable`),
    /// each with its reason.
    pub not_planned: Vec<NotPlanned>,
    /// The scenario, for the figures and the players.
    #[serde(skip)]
    pub scenario: Scenario,
}

/// A planner a scenario report left out, and why.
#[derive(Debug, Clone, Serialize)]
pub struct NotPlanned {
    /// The planner (serialised by its name).
    #[serde(serialize_with = "planner_name")]
    pub planner: PlannerKind,
    /// What it said.
    pub reason: String,
}

/// Plans `scenario` with each of `planners` (made safe as `regroup plan --safe` does when `safe`;
/// `sim` must then use the synchronized reference), flies each plan with `sim` and measures it
/// (planners in parallel, or one at a time where a flight may hold over 1 GiB of trace; the result
/// does not depend on the thread count). `on_progress` is
/// called with each planner's name when it is done.
///
/// A planner that cannot plan the scenario (its search budget, a blocked chain, a refusal of the
/// scenario or its parameters) or whose plan cannot be flown (not valid: tps's two drones on one
/// slot) fails the study, unless `skip_unplannable`: then it is listed in [`ScenarioStudy::not_planned`] with its reason (the
/// CLI's default comparison, where the user did not ask for that planner). If every planner is
/// left out the study fails with the first one's error.
pub fn scenario_study(
    scenario: &Scenario,
    planners: &[PlannerKind],
    sim: &regroup_sim::SimParams,
    safe: bool,
    skip_unplannable: bool,
    command: String,
    on_progress: &(dyn Fn(&str) + Sync),
) -> Result<ScenarioStudy, StudyError> {
    use rayon::prelude::*;
    let name = scenario.name();
    // Every pair of a large swarm would be n^2 / 2 rows: list those that came within 10 m.
    let pairs_within = (scenario.survivor_count() > 200).then_some(10.0);
    let run = |&kind: &PlannerKind| {
        let measured = measure(scenario, name, kind, sim, pairs_within, safe, None);
        on_progress(kind.name());
        (kind, measured.map(|(m, _)| m))
    };
    // Each flight's trace is held whole until it is measured; where one may be large, the
    // planners take their turns (each plan and flight still uses every thread), so that only
    // one is held at a time: on a 3,000-slot grid (2,700 survivors, 10 % failed) the peak fell
    // from 3.9 GB to 2.2 GB, and the report took 17.5 s instead of 18.6 s.
    let measured: Vec<_> = if flight_bytes(scenario.survivor_count(), sim) > PARALLEL_FLIGHT_BYTES {
        planners.iter().map(run).collect()
    } else {
        planners.par_iter().map(run).collect()
    };
    let mut methods = Vec::new();
    let mut not_planned = Vec::new();
    let mut first_error = None;
    for (kind, result) in measured {
        match result {
            Ok(m) => methods.push(m),
            // Only a planner that cannot plan this scenario as asked (its search budget, a
            // blocked chain, a refusal of the scenario); a fault (no assignment found where
            // one exists, a numerical failure) still fails the study.
            Err(StudyError::Plan { source, case })
                if skip_unplannable
                    && (source.is_no_acceptable_result() || source.is_input_error()) =>
            {
                not_planned.push(NotPlanned {
                    planner: kind,
                    reason: source.to_string(),
                });
                first_error.get_or_insert(StudyError::Plan { case, source });
            }
            // A plan that cannot be flown (tps's collapse: two drones sent to one slot) is the
            // planner's result on this scenario too, as the others are; left out in the same way.
            Err(StudyError::Simulation {
                case,
                planner,
                source: source @ regroup_mission::MissionError::InvalidPlan { .. },
            }) if skip_unplannable => {
                not_planned.push(NotPlanned {
                    planner: kind,
                    reason: source.to_string(),
                });
                first_error.get_or_insert(StudyError::Simulation {
                    case,
                    planner,
                    source,
                });
            }
            Err(e) => return Err(e),
        }
    }
    if methods.is_empty()
        && let Some(e) = first_error
    {
        return Err(e);
    }
    Ok(ScenarioStudy {
        version: env!("CARGO_PKG_VERSION"),
        command,
        name: name.to_owned(),
        drones: scenario.drone_count(),
        failed: scenario.failed().iter().map(|&d| number(d)).collect(),
        min_separation_required: scenario.min_separation(),
        reference: sim.reference.name(),
        safe,
        events: scenario
            .events()
            .iter()
            .map(|e| (e.time_s, e.drones.iter().map(|&d| number(d)).collect()))
            .collect(),
        pairs_within,
        methods,
        not_planned,
        scenario: scenario.clone(),
    })
}

fn case_study(
    name: &str,
    options: &StudyOptions,
    tables: &PaperTables,
    on_progress: &(dyn Fn(&str) + Sync),
) -> Result<CaseStudy, StudyError> {
    let (swarm, case) = parse_case(name).ok_or_else(|| StudyError::NotAPaperCase(name.into()))?;
    let scenario = regroup_core::find_builtin(name)
        .ok_or_else(|| StudyError::NotAPaperCase(name.into()))?
        .load()?;
    let plan_error = |source| StudyError::Plan {
        case: name.to_owned(),
        source,
    };
    let mut methods = Vec::new();
    let mut paper_metrics = Vec::new();
    let paper_case = PaperCase {
        tables,
        swarm,
        case,
    };
    for kind in PlannerKind::ALL {
        let (method, metrics) = measure(
            &scenario,
            name,
            *kind,
            &options.sim,
            None,
            false,
            Some(&paper_case),
        )?;
        methods.push(method);
        if kind.is_from_paper() {
            paper_metrics.push(metrics);
        }
        on_progress(&format!("{name} {}", kind.name()));
    }
    let refs: Vec<&Metrics> = paper_metrics.iter().collect();
    for (
        method,
        Indices {
            collision,
            distance,
            energy,
        },
    ) in methods.iter_mut().zip(regroup_metrics::indices(&refs))
    {
        method.indices = Some(IndicesRow {
            collision,
            distance,
            energy,
        });
    }
    let mut lambda = lambda_limit(&scenario).map_err(plan_error)?;
    lambda.paper = tables.lambda_limit(swarm, case);
    on_progress(&format!("{name} lambda limit"));
    Ok(CaseStudy {
        name: name.to_owned(),
        swarm,
        case,
        drones: scenario.drone_count(),
        failed: scenario.failed().iter().map(|&d| number(d)).collect(),
        min_separation_required: scenario.min_separation(),
        methods,
        lambda_limit: lambda,
        scenario,
    })
}

/// The number of progress steps [`run`] reports for `cases` cases: one per planner and one for
/// the lambda search, per case.
pub fn progress_steps(cases: usize) -> usize {
    cases * (PlannerKind::ALL.len() + 1)
}

/// Runs the study. Cases run in parallel; the result does not depend on the thread count.
/// `on_progress` is called after each planner of each case and each lambda search.
pub fn run(
    options: &StudyOptions,
    on_progress: &(dyn Fn(&str) + Sync),
) -> Result<Study, StudyError> {
    let tables = PaperTables::load();
    let names: Vec<String> = if options.cases.is_empty() {
        regroup_core::BUILTINS
            .iter()
            .map(|b| b.name.to_owned())
            .collect()
    } else {
        options.cases.clone()
    };
    let cases = names
        .par_iter()
        .map(|name| case_study(name, options, &tables, on_progress))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(Study {
        version: env!("CARGO_PKG_VERSION"),
        command: options.command.clone(),
        power_constant: options.sim.quad.power_constant,
        paper_source: tables.source.clone(),
        stiff_tps: stiff_tps(&cases)?,
        cases,
    })
}
