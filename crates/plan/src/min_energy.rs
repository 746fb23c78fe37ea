//! min-energy: the plan of least energy E (the paper's Eq. 12), exact for the model's energy
//! table.
//!
//! The drones of regroup's simulator do not interact, so a swarm's E is the sum of each drone's
//! own, and under the paper's step reference each drone's E depends only on its own move
//! ([`regroup_sim::energy`]). So the plan of least E is a linear sum assignment on the cost
//! e(start -> slot), looked up in an [`EnergyTable`] flown with the nonlinear model and the LQR-I
//! (built once per model and cached for the process, and on disk where a cache directory is
//! set: [`crate::table_cache`]), and solved exactly by the dense solver.
//! Exact for the table: the plan it returns has the least table energy of all assignments. The
//! table's largest error observed on its validation moves is [`EnergyTable::relative_error`]
//! (an observation on a sample of moves, not a proven bound; and a plan's flight ends at its own
//! settling, which moves each drone's E a little): so its flown E can exceed another plan's
//! flown E by about that fraction of the two plans' E (docs/ENERGY.md: flown, it did not).
//!
//! Under the synchronized reference a move's E also depends on the common duration: see
//! [`MinEnergy`]'s `solve` (the duration is fixed first, at the least any plan can have).
//!
//! Out of the horizontal plane there is no table: under the step reference long steep climbs
//! saturate the rotors and E jumps with the elevation (no grid interpolates it), and under the
//! synchronized reference slow descents have E below 0, which the table's ln E cannot hold
//! (docs/ENERGY.md, "Not yet"). There every pair's move is flown with the model instead (each
//! distinct move once, up to [`MAX_FLOWN_MOVES`] of them) and the assignment solved on those E:
//! exact for the flown E, with no interpolation error at all.
//!
//! What it does not do yet: the sparse solver (the size is that of the dense solver), and
//! formations out of the plane beyond [`MAX_FLOWN_MOVES`] or under the synchronized reference
//! (there a slow move's E is mostly what the settling tolerance leaves: docs/ENERGY.md). A
//! replan in mid-flight out of the plane flies every pair again (each of its moves from hover:
//! least E only approximately, as with the table).
//! The sparse solver's certificate rules far pairs out by a cost that grows with distance, but
//! E stops growing past the
//! tracking error's clamp (docs/ENERGY.md: at the optimal prices of a 2,700-survivor grid a
//! distance bound leaves 178 pairs per row, and some optimal slots are a drone's farthest), so
//! the problem is not local and a sparse graph holding the optimum would be nearly dense.

use std::sync::{Arc, Mutex};

use regroup_sim::SimParams;
use regroup_sim::energy::{EnergyGrid, EnergyTable};

use crate::Planner;
use crate::error::PlanError;
use crate::plan::{Diagnostics, Solution};
use crate::problem::Problem;

/// The min-energy planner: the model whose E it minimises.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct MinEnergy {
    /// The simulation whose E is minimised: the quadcopter, the LQR weights, the step and the
    /// tracking error's clamp (the reference is the step, whatever this says). Default
    /// [`SimParams::default`], the model every other command flies. (Boxed: it is large
    /// beside the other planners' parameters.)
    pub sim: Box<SimParams>,
}

impl MinEnergy {
    /// The planner for the model of `sim`.
    pub fn for_model(sim: SimParams) -> Self {
        MinEnergy { sim: Box::new(sim) }
    }
}

/// Survivors and slots this far apart in height, m, or less, count as one horizontal plane, and
/// their moves as horizontal: drones replanned in mid-flight (after a failure during the
/// reconfiguration) are off their altitude by centimetres. Such a replan's E is least only
/// approximately: the table's moves start from hover, level.
const PLANAR_TOLERANCE_M: f64 = 0.1;

/// Up to this many pairs the costs are held in a matrix of f64 (8 bytes a pair: 200 MB).
const MATRIX_PAIRS: usize = 25_000_000;

/// Above [`MATRIX_PAIRS`] and up to this many, in a matrix of f32 (4 bytes a pair: 400 MB at
/// 10,000 x 10,000), since interpolating each cost as the solver asks for it (a logarithm, an
/// arctangent and an exponential, asked for O(n^3) times) was 7 times slower. The solve is then
/// exact for the costs rounded to f32 (a relative 6e-8, against the table's 1 % error).
const MATRIX_PAIRS_F32: usize = MAX_ROWS * MAX_ROWS;

/// The most survivors min-energy plans: its dense solver grows as n^3 (9,000 survivors of a
/// fill-first grid took 13 to 44 s on 2 cores, by the VM), and the cost matrix takes 4 bytes a
/// pair.
pub const MAX_ROWS: usize = 10_000;

/// The longest common duration min-energy flies a synchronized table for, s: each table's
/// flights last that long plus their settling, and a slower swarm's moves have E near 0.
pub const MAX_SYNCHRONIZED_DURATION_S: f64 = 600.0;

/// Tables kept in the process's cache at most (the oldest goes first): a synchronized table
/// is flown for each plan's own duration, so a long-running process (`live`) would pile them up.
const CACHED_TABLES: usize = 16;

/// What the min-energy planner found out about its plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyDiagnostics {
    /// The plan's E from the table, J: the sum of its moves' E.
    pub planned_energy_j: f64,
    /// The table's measured error ([`EnergyTable::relative_error`]), a fraction.
    pub table_relative_error: f64,
    /// Under the synchronized reference: the common duration the plan was made for, s (the
    /// least any plan can have, set by min-max's bottleneck); `None` under the step.
    pub duration_s: Option<f64>,
    /// For a formation out of the horizontal plane: how many distinct moves were flown (every
    /// pair's, no table; `table_relative_error` is then 0); `None` when the table was used.
    pub flown_moves: Option<usize>,
    /// Of those, how many the model cannot fly (it diverges: under the step reference a steep
    /// climb or descent of several metres asks more of the rotors than they give); their pairs
    /// are not used. 0 with the table.
    pub unflyable_moves: usize,
}

impl Planner for MinEnergy {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::MinEnergy
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        check(problem)?;
        let (rows, columns) = (problem.rows(), problem.columns());
        // Under the synchronized reference a move's E depends on the common duration too, which
        // the plan's longest move sets. The duration is fixed first, as the least any plan can
        // have: min-max's bottleneck D_M* gives T = 1.875 D_M* / max_speed. Then the plan of
        // least E among those that fit in it (no move longer than D_M*) is an assignment on the
        // table flown at T, with the longer pairs forbidden: exact for that table.
        let planar = is_planar(problem);
        if !planar && self.sim.reference != regroup_sim::ReferenceKind::Step {
            return Err(PlanError::InvalidParameter {
                parameter: "min-energy",
                reason: "under the synchronized reference min-energy plans formations in one \
                         horizontal plane only: out of it a slow move's E is mostly the height a \
                         drone is still off when its flight counts as settled (on a 40-slot \
                         sphere the same plans flew 0.52 J settled to 1 cm and 0.27 J to 0.1 mm: \
                         docs/ENERGY.md), so no plan of least E can be told apart; use the step \
                         reference, or min-max (the same duration)"
                    .into(),
            });
        }
        let (bottleneck, duration) = match self.sim.reference {
            regroup_sim::ReferenceKind::Step => (f64::INFINITY, None),
            regroup_sim::ReferenceKind::Synchronized { max_speed } => {
                let quickest = crate::MinMax.solve(problem)?;
                let bottleneck = quickest
                    .column_of
                    .iter()
                    .enumerate()
                    .map(|(r, &c)| (problem.targets[c] - problem.starts[r]).norm())
                    .fold(0.0, f64::max);
                if bottleneck == 0.0 {
                    // Every survivor on a slot of its own: nobody moves, E is 0.
                    return Ok(Solution {
                        column_of: quickest.column_of,
                        diagnostics: Diagnostics::Energy(EnergyDiagnostics {
                            planned_energy_j: 0.0,
                            table_relative_error: 0.0,
                            duration_s: Some(0.0),
                            flown_moves: None,
                            unflyable_moves: 0,
                        }),
                    });
                }
                let duration = regroup_sim::reference::MIN_JERK_PEAK_RATE * bottleneck / max_speed;
                if duration.is_nan() || duration > MAX_SYNCHRONIZED_DURATION_S {
                    return Err(PlanError::InvalidParameter {
                        parameter: "min-energy",
                        reason: format!(
                            "under the synchronized reference min-energy flies its energy table \
                             at the plan's common duration, here {duration:.0} s (the least \
                             longest move {bottleneck:.3} m at a peak speed of {max_speed} m/s), \
                             and does so up to {MAX_SYNCHRONIZED_DURATION_S} s: raise \
                             --max-speed, or use min-max (the same duration)"
                        ),
                    });
                }
                (bottleneck, Some(duration))
            }
        };
        // The same rounded distance as the one min-max measured passes; a hair more keeps its
        // own plan feasible whatever the order of the sums.
        let within = bottleneck * (1.0 + 1e-12);
        if !planar {
            return solve_flown(&self.sim, problem, within, duration);
        }
        let table = match duration {
            None => table_for(&self.sim, longest_move(problem))?,
            Some(duration) => synchronized_table_for(&self.sim, bottleneck, duration)?,
        };
        let cost = |r: usize, c: usize| {
            let d = problem.targets[c] - problem.starts[r];
            if d.norm() <= within {
                table.energy(d)
            } else {
                f64::INFINITY
            }
        };
        let pairs = rows.saturating_mul(columns);
        let storage = if pairs <= MATRIX_PAIRS {
            Storage::F64
        } else if pairs <= MATRIX_PAIRS_F32 {
            Storage::F32
        } else {
            Storage::OnTheFly
        };
        let solved = dense_solve(rows, columns, &cost, storage);
        let column_of = solved
            .map_err(|_| PlanError::Infeasible {
                planner: "min-energy",
            })?
            .column_of;
        let planned_energy_j = column_of.iter().enumerate().map(|(r, &c)| cost(r, c)).sum();
        Ok(Solution {
            column_of,
            diagnostics: Diagnostics::Energy(EnergyDiagnostics {
                planned_energy_j,
                table_relative_error: table.relative_error(),
                duration_s: table.duration_s(),
                flown_moves: None,
                unflyable_moves: 0,
            }),
        })
    }
}

/// How the dense solve holds its costs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Storage {
    F64,
    F32,
    OnTheFly,
}

/// The dense assignment on `cost`, its costs held as `storage` says.
fn dense_solve(
    rows: usize,
    columns: usize,
    cost: &(impl Fn(usize, usize) -> f64 + Sync),
    storage: Storage,
) -> Result<crate::lsap::Assignment, crate::lsap::Infeasible> {
    use rayon::prelude::*;
    match storage {
        Storage::F64 => {
            let matrix: Vec<f64> = (0..rows * columns)
                .into_par_iter()
                .map(|k| cost(k / columns, k % columns))
                .collect();
            crate::lsap::solve(rows, columns, |r, c| matrix[r * columns + c])
        }
        Storage::F32 => {
            let matrix: Vec<f32> = (0..rows * columns)
                .into_par_iter()
                .map(|k| cost(k / columns, k % columns) as f32)
                .collect();
            crate::lsap::solve(rows, columns, |r, c| f64::from(matrix[r * columns + c]))
        }
        Storage::OnTheFly => crate::lsap::solve(rows, columns, cost),
    }
}

/// Whether min-energy can plan `problem`: at most [`MAX_ROWS`] survivors, and survivors and
/// slots in one horizontal plane or at most [`MAX_FLOWN_MOVES`] distinct moves (and
/// [`MAX_FLOWN_PAIRS`] pairs); the error says why not.
fn check(problem: &Problem<'_>) -> Result<(), PlanError> {
    let finite = |p: &regroup_core::Point| p.iter().all(|v| v.is_finite());
    if !(problem.starts.iter().all(finite) && problem.targets.iter().all(finite)) {
        return Err(PlanError::InvalidParameter {
            parameter: "min-energy",
            reason: "a survivor or slot position is not a finite number".into(),
        });
    }
    let pairs = problem.rows().saturating_mul(problem.columns());
    if !is_planar(problem) {
        let why = |limit: String| PlanError::InvalidParameter {
            parameter: "min-energy",
            reason: format!(
                "the survivors and slots span {:.3} m in height, and out of one horizontal \
                 plane min-energy flies every distinct move (a survivor to a slot, equal to the \
                 micrometre) with the model (no energy table holds climbs: docs/ENERGY.md, \
                 \"Not yet\", says why), up to {MAX_FLOWN_MOVES} moves among at most \
                 {MAX_FLOWN_PAIRS} pairs; here {} survivors x {} slots = {pairs} pairs{limit}: \
                 use capt, min-total or min-max",
                height_span(problem),
                problem.rows(),
                problem.columns()
            ),
        };
        if pairs > MAX_FLOWN_PAIRS {
            return Err(why(String::new()));
        }
        if distinct_moves(problem, MAX_FLOWN_MOVES).is_none() {
            return Err(why(format!(
                " with more than {MAX_FLOWN_MOVES} distinct moves"
            )));
        }
    }
    if problem.rows() > MAX_ROWS {
        return Err(PlanError::InvalidParameter {
            parameter: "min-energy",
            reason: format!(
                "{} survivors: min-energy solves the dense assignment (O(n^3)) and plans at \
                 most {MAX_ROWS}; use min-total where the survivors close ranks (on a \
                 fill-first grid of 9,000 survivors its E was 1.13x min-energy's, capt's 8.8x; \
                 but its far moves cross the formation: fly it with --safe, or use capt, \
                 certified) or capt where a failure leaves few holes (within 8.1 % of \
                 min-energy's E on 1,000 small random cases): docs/ENERGY.md",
                problem.rows()
            ),
        });
    }
    Ok(())
}

/// How far apart in height the survivors and slots are, m.
fn height_span(problem: &Problem<'_>) -> f64 {
    let heights = problem.starts.iter().chain(&problem.targets).map(|p| p.z);
    let (low, high) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
        (lo.min(z), hi.max(z))
    });
    (high - low).max(0.0)
}

/// Whether the survivors and slots lie in one horizontal plane (to 0.1 m in height),
/// where min-energy looks its moves up in the horizontal table ([`table_for`]).
pub fn is_planar(problem: &Problem<'_>) -> bool {
    height_span(problem) <= PLANAR_TOLERANCE_M
}

/// Whether min-energy plans `scenario` with `fill` by flying every pair's move (its survivors
/// and the slots it fills not in one horizontal plane) rather than with the table: for callers
/// that say how long it takes. The same slots as the planner's own test: with `First`, spare
/// slots out of the plane do not count.
pub fn flies_every_pair(scenario: &regroup_core::Scenario, fill: crate::FillPolicy) -> bool {
    !is_planar(&Problem::new(scenario, fill))
}

/// How many distinct moves min-energy would fly to plan `scenario` with `fill` out of the
/// horizontal plane (each about 1 ms on 2 cores), or `None` when it uses the table or would
/// refuse (more than [`MAX_FLOWN_MOVES`], [`MAX_FLOWN_PAIRS`] pairs or [`MAX_ROWS`]
/// survivors): for callers that say how long it takes. (The moves are counted once here, where
/// `can_plan` and this would count them twice.)
pub fn moves_to_fly(scenario: &regroup_core::Scenario, fill: crate::FillPolicy) -> Option<usize> {
    let problem = Problem::new(scenario, fill);
    if is_planar(&problem)
        || problem.rows() > MAX_ROWS
        || problem.rows().saturating_mul(problem.columns()) > MAX_FLOWN_PAIRS
    {
        return None;
    }
    distinct_moves(&problem, MAX_FLOWN_MOVES)
}

/// Up to this many distinct moves (survivor to slot, equal to the micrometre) min-energy plans
/// formations out of the horizontal plane, by flying each with the model (the module's docs):
/// about 1 ms a move on 2 cores (BENCHMARKS.md), so some 40 s. On a lattice most pairs share
/// their move (a 10 x 10 x 10 lattice has at most 19^3 = 6,859 for its 810,000 pairs); on an
/// irregular formation nearly every pair has its own.
pub const MAX_FLOWN_MOVES: usize = 40_000;

/// Up to this many pairs (survivors x slots) min-energy plans formations out of the horizontal
/// plane: each pair's move is looked up (4 bytes a pair, 100 MB here) and the dense solver
/// reads them.
pub const MAX_FLOWN_PAIRS: usize = 25_000_000;

/// A move rounded to the micrometre: moves with the same key are flown once.
fn move_key(d: &regroup_core::Point) -> [i64; 3] {
    [d.x, d.y, d.z].map(|v| (v * 1e6).round() as i64)
}

/// How many distinct moves ([`move_key`]) the pairs of `problem` have, or `None` past `limit`
/// (counting stops there).
fn distinct_moves(problem: &Problem<'_>, limit: usize) -> Option<usize> {
    let mut seen = std::collections::HashSet::new();
    for s in &problem.starts {
        for t in &problem.targets {
            if seen.insert(move_key(&(t - s))) && seen.len() > limit {
                return None;
            }
        }
    }
    Some(seen.len())
}

/// min-energy out of the horizontal plane: no table, every pair's move within `within` m flown
/// with the model ([`regroup_sim::energy::fly_displacements`]; over `duration` under the
/// synchronized reference), and the dense assignment on those E. Exact for the flown E: the
/// least sum of them over every assignment (what a swarm flies differs from the sum only by each
/// drone's tail of E until its own flight settles, as for the table). Moves equal to the
/// micrometre are flown once: the model does not depend on where a drone is, so on a lattice
/// most pairs share their move with others.
fn solve_flown(
    sim: &SimParams,
    problem: &Problem<'_>,
    within: f64,
    duration: Option<f64>,
) -> Result<Solution, PlanError> {
    let (rows, columns) = (problem.rows(), problem.columns());
    let mut index = std::collections::HashMap::new();
    let mut moves: Vec<regroup_core::Point> = Vec::new();
    // (`check` bounds the moves by `MAX_FLOWN_MOVES`, far below u32::MAX.)
    let mut move_of = vec![u32::MAX; rows * columns];
    for r in 0..rows {
        for c in 0..columns {
            let d = problem.targets[c] - problem.starts[r];
            if d.norm() <= within {
                move_of[r * columns + c] = *index.entry(move_key(&d)).or_insert_with(|| {
                    moves.push(d);
                    (moves.len() - 1) as u32
                });
            }
        }
    }
    let flown = regroup_sim::energy::fly_displacements(sim, &moves, duration).map_err(|e| {
        PlanError::Numerical {
            planner: "min-energy",
            reason: format!("the moves could not be flown: {e}"),
        }
    })?;
    // A move the model cannot fly (it diverged) has an E of infinity: forbidden, like a pair
    // too long for the synchronized duration.
    if let Some(bad) = flown
        .iter()
        .position(|e| e.is_nan() || *e == f64::NEG_INFINITY)
    {
        return Err(PlanError::Numerical {
            planner: "min-energy",
            reason: format!(
                "the model's E of the move {:?} is {}",
                moves[bad], flown[bad]
            ),
        });
    }
    let cost = |r: usize, c: usize| match move_of[r * columns + c] {
        u32::MAX => f64::INFINITY,
        k => flown[k as usize],
    };
    let column_of = crate::lsap::solve(rows, columns, cost)
        .map_err(|_| PlanError::Infeasible {
            planner: "min-energy",
        })?
        .column_of;
    let unflyable = flown.iter().filter(|e| e.is_infinite()).count();
    let planned_energy_j = column_of.iter().enumerate().map(|(r, &c)| cost(r, c)).sum();
    Ok(Solution {
        column_of,
        diagnostics: Diagnostics::Energy(EnergyDiagnostics {
            planned_energy_j,
            table_relative_error: 0.0,
            duration_s: duration,
            flown_moves: Some(moves.len()),
            unflyable_moves: unflyable,
        }),
    })
}

/// Whether min-energy can plan `scenario` under `fill` (at most [`MAX_ROWS`] survivors; a
/// formation in one horizontal plane, or at most [`MAX_FLOWN_MOVES`] distinct moves out of it): for
/// callers choosing planners to compare.
pub fn can_plan(scenario: &regroup_core::Scenario, fill: crate::FillPolicy) -> bool {
    why_not(scenario, fill).is_none()
}

/// Why min-energy cannot plan `scenario` under `fill` (the error planning would return), or
/// `None` when it can.
pub fn why_not(scenario: &regroup_core::Scenario, fill: crate::FillPolicy) -> Option<PlanError> {
    check(&Problem::new(scenario, fill)).err()
}

/// The longest move any pair of `problem` can ask for, m (the diagonal of the box around the
/// survivors and slots): the table must reach it ([`table_for`]'s `longest`).
pub fn longest_move(problem: &Problem<'_>) -> f64 {
    let mut low = [f64::INFINITY; 3];
    let mut high = [f64::NEG_INFINITY; 3];
    for p in problem.starts.iter().chain(&problem.targets) {
        for k in 0..3 {
            low[k] = low[k].min(p[k]);
            high[k] = high[k].max(p[k]);
        }
    }
    (0..3)
        .map(|k| (high[k] - low[k]).max(0.0).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Tables flown so far in this process, for reuse by every plan with the same model.
static TABLES: Mutex<Vec<Arc<EnergyTable>>> = Mutex::new(Vec::new());

/// The horizontal energy table of the model `sim` reaching `longest` m
/// ([`EnergyGrid::horizontal`]): the cached one of that very grid, else flown now (1-3 s for
/// formations up to a few hundred metres across; longer for wider ones, whose longest moves take
/// longer to fly) and cached.
pub fn table_for(sim: &SimParams, longest: f64) -> Result<Arc<EnergyTable>, PlanError> {
    cached_table(sim, EnergyGrid::horizontal(sim, longest), None)
}

/// The horizontal energy table of the model `sim` under the synchronized reference at
/// `duration_s` seconds, for moves up to `longest` m: cached as [`table_for`]'s.
pub fn synchronized_table_for(
    sim: &SimParams,
    longest: f64,
    duration_s: f64,
) -> Result<Arc<EnergyTable>, PlanError> {
    cached_table(
        sim,
        EnergyGrid::horizontal(sim, longest).up_to(longest),
        Some(duration_s),
    )
}

fn cached_table(
    sim: &SimParams,
    grid: EnergyGrid,
    duration_s: Option<f64>,
) -> Result<Arc<EnergyTable>, PlanError> {
    let step = SimParams {
        reference: regroup_sim::ReferenceKind::Step,
        ..*sim
    };
    // Reused only for the very same grid and duration: a table flown to another longest move
    // has slightly other values at the same lengths (its flight, and so each move's tail of E,
    // lasts longer), and the same problem must get the same plan whatever was planned before.
    let same_model = |t: &EnergyTable| {
        let p = t.params();
        p.quad == step.quad
            && p.weights == step.weights
            && p.dt.to_bits() == step.dt.to_bits()
            && p.max_tracking_error_m.to_bits() == step.max_tracking_error_m.to_bits()
            && p.settle_distance_m.to_bits() == step.settle_distance_m.to_bits()
            && p.settle_speed_m_s.to_bits() == step.settle_speed_m_s.to_bits()
            && t.duration_s().map(f64::to_bits) == duration_s.map(f64::to_bits)
    };
    let mut tables = TABLES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(t) = tables.iter().find(|t| same_model(t) && t.grid() == &grid) {
        return Ok(Arc::clone(t));
    }
    // Then the disk, where a table flown by an earlier run of this very model is kept
    // (`table_cache`: read back to the bit, so a plan does not depend on which run flew it).
    let on_disk = crate::table_cache::CachedTable::find(&step, &grid, duration_s);
    let kept = on_disk
        .as_ref()
        .and_then(|entry| entry.read(&step, &grid, duration_s));
    let table = match kept {
        Some(table) => table,
        None => {
            let flown = match duration_s {
                None => EnergyTable::fly(&step, grid),
                Some(duration) => EnergyTable::fly_synchronized(&step, grid, duration),
            };
            let table = flown.map_err(|e| PlanError::Numerical {
                planner: "min-energy",
                reason: format!("the energy table could not be flown: {e}"),
            })?;
            if let Some(entry) = &on_disk {
                entry.write(&table);
            }
            table
        }
    };
    let table = Arc::new(table);
    if tables.len() >= CACHED_TABLES {
        tables.remove(0);
    }
    tables.push(Arc::clone(&table));
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_points::{apart, brute_force, planar_scenario};
    use crate::{FillPolicy, PlannerKind};
    use rand::SeedableRng;
    use regroup_core::{Scenario, ScenarioSpec};

    /// D_M* by brute force: the least over assignments of the longest move (the max as a "sum"
    /// is not `brute_force`'s, so: the least threshold admitting a complete assignment, over the
    /// distinct pair lengths).
    fn brute_force_bottleneck(problem: &Problem<'_>) -> f64 {
        let (rows, columns) = (problem.rows(), problem.columns());
        let length = |r: usize, c: usize| (problem.targets[c] - problem.starts[r]).norm();
        let mut lengths: Vec<f64> = (0..rows)
            .flat_map(|r| (0..columns).map(move |c| (r, c)))
            .map(|(r, c)| length(r, c))
            .collect();
        lengths.sort_by(f64::total_cmp);
        let fits = |b: f64| {
            let allowed = |r: usize, c: usize| {
                if length(r, c) <= b {
                    0.0
                } else {
                    f64::INFINITY
                }
            };
            brute_force(rows, columns, &allowed).is_finite()
        };
        *lengths.iter().find(|&&b| fits(b)).unwrap()
    }

    /// Under the synchronized reference, brute force over every assignment: the least possible
    /// longest move D_M* (found by brute force too), the duration it sets, and among the
    /// assignments with no move longer than D_M* the least E of the table flown at that
    /// duration: min-energy's plan has it, with that duration. And where the heading decides, it
    /// is not min-max's plan (the least sum of squares within D_M*).
    #[test]
    fn synchronized_min_energy_is_the_brute_force_optimum_among_the_quickest_plans() {
        let sim = SimParams {
            reference: regroup_sim::ReferenceKind::Synchronized { max_speed: 1.0 },
            ..SimParams::default()
        };
        let planner = MinEnergy::for_model(sim);
        let mut rng = rand::rngs::StdRng::seed_from_u64(17);
        for case in 0..10 {
            let slots = 5 + case % 3;
            let formation = apart(&mut rng, slots, 12.0, 0.0);
            let positions = apart(&mut rng, slots, 12.0, 0.0);
            let scenario = planar_scenario(&formation, &positions, vec![2]);
            let problem = Problem::new(&scenario, FillPolicy::First);
            let length = |r: usize, c: usize| (problem.targets[c] - problem.starts[r]).norm();
            let (rows, columns) = (problem.rows(), problem.columns());
            let bottleneck = brute_force_bottleneck(&problem);
            let duration = regroup_sim::reference::MIN_JERK_PEAK_RATE * bottleneck;
            let table = synchronized_table_for(&sim, bottleneck, duration).unwrap();
            let cost = |r: usize, c: usize| {
                if length(r, c) <= bottleneck * (1.0 + 1e-12) {
                    table.energy(problem.targets[c] - problem.starts[r])
                } else {
                    f64::INFINITY
                }
            };
            let best = brute_force(rows, columns, &cost);
            let plan = planner.plan(&scenario, FillPolicy::First).unwrap();
            let Diagnostics::Energy(d) = plan.diagnostics else {
                panic!("no energy diagnostics")
            };
            assert_eq!(d.duration_s, Some(duration), "case {case}");
            assert!(
                (plan.max_distance - bottleneck).abs() <= 1e-9,
                "case {case}"
            );
            assert!(
                (d.planned_energy_j - best).abs() <= 1e-12 * best.max(1.0),
                "case {case}: {} J against brute force's {best} J",
                d.planned_energy_j
            );
            let min_max = PlannerKind::MinMax
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .unwrap();
            let of = |p: &crate::Plan| -> f64 {
                p.moves.iter().map(|m| table.energy(m.to - m.from)).sum()
            };
            assert!((of(&plan) - d.planned_energy_j).abs() <= 1e-9 * best.max(1.0));
            // min-max's plan is one of the quickest too: never below min-energy's.
            assert!(of(&plan) <= of(&min_max) * (1.0 + 1e-12), "case {case}");
        }
        // On random cases the two mostly agree (slow moves are in the model's linear regime,
        // E close to a constant times L^2, and min-max's second stage is the least sum of
        // squares); they part where the heading decides. Drones 1 and 2 swap two slots either
        // along x (sum of squares 32.0009 m^2) or along y (31.7609 m^2, 0.75 % less); drone 3's
        // 6 m move sets D_M* for both. min-max takes the y swap; E along y is 1.5 % dearer at
        // these speeds, and min-energy takes x.
        let scenario = planar_scenario(
            &[[4.0, 0.0], [0.0, 3.97], [26.0, 0.0], [50.0, 50.0]],
            &[[0.0, 0.0], [4.0, 4.0], [20.0, 0.0], [60.0, 60.0]],
            vec![4],
        );
        let plan = planner.plan(&scenario, FillPolicy::First).unwrap();
        let min_max = PlannerKind::MinMax
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        let slot_of =
            |p: &crate::Plan, drone: usize| p.moves.iter().find(|m| m.drone == drone).unwrap().slot;
        assert_eq!((slot_of(&min_max, 0), slot_of(&min_max, 1)), (1, 0));
        assert_eq!((slot_of(&plan, 0), slot_of(&plan, 1)), (0, 1));
        assert!((plan.max_distance - 6.0).abs() < 1e-12);
    }

    /// The three ways of holding the costs give the same optimum: f32 rounding moves the total
    /// by no more than its 6e-8 relative error per cost, and the solve on the costs as computed
    /// is the one of f64.
    #[test]
    fn the_f32_matrix_and_costs_on_the_fly_give_the_f64_optimum() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        for case in 0..10 {
            let n = 30 + 7 * case;
            let formation = apart(&mut rng, n, 60.0, 0.0);
            let positions = apart(&mut rng, n, 60.0, 0.0);
            let scenario = planar_scenario(&formation, &positions, vec![1, 2, 3]);
            let problem = Problem::new(&scenario, FillPolicy::First);
            let table = table_for(&SimParams::default(), longest_move(&problem)).unwrap();
            let cost = |r: usize, c: usize| table.energy(problem.targets[c] - problem.starts[r]);
            let (rows, columns) = (problem.rows(), problem.columns());
            let total = |storage| {
                let a = dense_solve(rows, columns, &cost, storage).unwrap();
                a.column_of
                    .iter()
                    .enumerate()
                    .map(|(r, &c)| cost(r, c))
                    .sum::<f64>()
            };
            let exact = total(Storage::F64);
            assert!((total(Storage::OnTheFly) - exact).abs() <= 1e-12 * exact);
            let rounded = total(Storage::F32);
            assert!(
                rounded >= exact - 1e-12
                    && rounded <= exact * (1.0 + 2.0 * f64::from(f32::EPSILON)),
                "case {case}: {rounded} against {exact}"
            );
        }
    }

    /// Brute force over every assignment on small planar problems: min-energy's table energy is
    /// the least of them all.
    #[test]
    fn min_energy_is_the_brute_force_optimum_of_the_table() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for case in 0..30 {
            let slots = 4 + case % 4;
            let failed: Vec<i64> = (0..1 + case % 2).map(|k| (1 + 2 * k) as i64).collect();
            let formation = apart(&mut rng, slots, 30.0, 0.0);
            let positions = apart(&mut rng, slots, 30.0, 0.0);
            let scenario = planar_scenario(&formation, &positions, failed);
            for fill in [FillPolicy::First, FillPolicy::Best] {
                let plan = PlannerKind::MinEnergy
                    .with_defaults()
                    .plan(&scenario, fill)
                    .unwrap();
                assert!(plan.valid());
                let problem = Problem::new(&scenario, fill);
                let table = table_for(&SimParams::default(), longest_move(&problem)).unwrap();
                let cost =
                    |r: usize, c: usize| table.energy(problem.targets[c] - problem.starts[r]);
                let best = brute_force(problem.rows(), problem.columns(), &cost);
                let planned = match plan.diagnostics {
                    Diagnostics::Energy(d) => d.planned_energy_j,
                    _ => panic!("no energy diagnostics"),
                };
                let of_moves: f64 = plan
                    .moves
                    .iter()
                    .map(|m| {
                        let r = problem.drones.iter().position(|&d| d == m.drone).unwrap();
                        let c = problem.slots.iter().position(|&s| s == m.slot).unwrap();
                        cost(r, c)
                    })
                    .sum();
                assert!((of_moves - planned).abs() <= 1e-12 * best.max(1.0));
                assert!(
                    planned <= best + 1e-12 * best.max(1.0),
                    "case {case}: {planned} J > {best} J"
                );
            }
        }
    }

    /// Out of the horizontal plane, brute force over every assignment on E flown move by move
    /// (each pair's move alone, one simulation each: independent of the planner's grouping of
    /// moves into batches and of its merging of equal moves), under the step reference (the
    /// planner's plan) and the synchronized one (its flown solve, with the longer pairs than
    /// the brute-force D_M* forbidden, and E may be below 0; the planner itself refuses): the
    /// least E, and it says it flew its moves.
    #[test]
    fn out_of_the_plane_min_energy_is_the_brute_force_optimum_of_flown_moves() {
        // (Under the synchronized reference the solve is as exact, but the planner refuses
        // such formations: see `solve`. Its flights are tested here all the same.)
        let references = [
            regroup_sim::ReferenceKind::Step,
            regroup_sim::ReferenceKind::Synchronized { max_speed: 1.0 },
        ];
        for reference in references {
            let sim = SimParams {
                reference,
                ..SimParams::default()
            };
            let synchronized = reference != regroup_sim::ReferenceKind::Step;
            let planner = MinEnergy::for_model(sim);
            for case in 0..4_u64 {
                let slots = 5 + case as usize % 2;
                let point = |p: &regroup_core::Point| vec![p.x, p.y, p.z];
                // The first seeds whose points are all more than 2 r_d apart.
                let scenario = (0..)
                    .find_map(|attempt: u64| {
                        let seed = 1_000 * case + 2 * attempt;
                        let formation = crate::test_points::scatter(slots, 16.0, 12.0, seed);
                        let positions = crate::test_points::scatter(slots, 16.0, 12.0, seed + 1);
                        let spec = ScenarioSpec::from_slots(
                            formation.iter().map(point).collect(),
                            vec![2],
                            Some(positions.iter().map(point).collect()),
                        );
                        Scenario::from_spec(spec, "test", "3d").ok()
                    })
                    .unwrap();
                for fill in [FillPolicy::First, FillPolicy::Best] {
                    let problem = Problem::new(&scenario, fill);
                    let (rows, columns) = (problem.rows(), problem.columns());
                    let length =
                        |r: usize, c: usize| (problem.targets[c] - problem.starts[r]).norm();
                    let within = if synchronized {
                        brute_force_bottleneck(&problem)
                    } else {
                        f64::INFINITY
                    };
                    let duration = synchronized
                        .then(|| regroup_sim::reference::MIN_JERK_PEAK_RATE * within / 1.0);
                    let flown: Vec<f64> = (0..rows * columns)
                        .map(|k| {
                            let (r, c) = (k / columns, k % columns);
                            if length(r, c) > within * (1.0 + 1e-12) {
                                return f64::INFINITY;
                            }
                            let d = problem.targets[c] - problem.starts[r];
                            regroup_sim::energy::fly_displacements(&sim, &[d], duration).unwrap()[0]
                        })
                        .collect();
                    let best = brute_force(rows, columns, &|r, c| flown[r * columns + c]);
                    if synchronized {
                        let err = planner.plan(&scenario, fill).unwrap_err();
                        assert!(err.to_string().contains("synchronized"), "{err}");
                    }
                    let problem = Problem::new(&scenario, fill);
                    let solved = solve_flown(&sim, &problem, within * (1.0 + 1e-12), duration);
                    let Diagnostics::Energy(energy) = solved.unwrap().diagnostics else {
                        panic!("no energy diagnostics")
                    };
                    assert!(energy.flown_moves.is_some(), "{reference:?} case {case}");
                    assert_eq!(energy.duration_s, duration, "{reference:?} case {case}");
                    assert!(
                        (energy.planned_energy_j - best).abs() <= 1e-9 * best.abs().max(1e-3),
                        "{reference:?} case {case} {fill:?}: {} J, brute force {best} J",
                        energy.planned_energy_j
                    );
                    if !synchronized {
                        let plan = planner.plan(&scenario, fill).unwrap();
                        let planned = plan.energy().unwrap().planned_energy_j;
                        assert!((planned - best).abs() <= 1e-9 * best.abs().max(1e-3));
                    }
                }
            }
        }
    }

    /// The CLI's "every pair is flown" judges the slots the fill policy uses, as the planner
    /// does: a spare slot above the plane counts only when the plan may choose it.
    #[test]
    fn flying_every_pair_is_judged_on_the_slots_the_plan_fills() {
        // Ten slots 3 m apart at 10 m, the tenth (a spare once drone 10 fails) at 15 m.
        let slots = (0..10)
            .map(|k| vec![3.0 * k as f64, 0.0, if k == 9 { 15.0 } else { 10.0 }])
            .collect();
        let spec = ScenarioSpec::from_slots(slots, vec![10], None);
        let scenario = Scenario::from_spec(spec, "test", "spare above").unwrap();
        assert!(!flies_every_pair(&scenario, FillPolicy::First));
        assert!(flies_every_pair(&scenario, FillPolicy::Best));
        // The planner agrees: the table with First (no move flown), the model with Best.
        for (fill, flown) in [(FillPolicy::First, false), (FillPolicy::Best, true)] {
            let plan = PlannerKind::MinEnergy
                .with_defaults()
                .plan(&scenario, fill)
                .unwrap();
            let Diagnostics::Energy(d) = plan.diagnostics else {
                panic!("no energy diagnostics")
            };
            assert_eq!(d.flown_moves.is_some(), flown, "{fill:?}");
        }
    }

    /// Out of the plane beyond [`MAX_FLOWN_MOVES`] distinct moves min-energy says why it does
    /// not plan: an irregular formation of 201 slots, each of its 40,200 pairs a move of its own.
    #[test]
    fn large_formations_out_of_one_plane_are_refused_with_a_reason() {
        let slots = 201;
        // More than 1.5 m apart in the plane, at heights 10 to 13 m.
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let points = apart(&mut rng, slots, 60.0, 0.0);
        let spec = ScenarioSpec::from_slots(
            points
                .iter()
                .enumerate()
                .map(|(k, p)| vec![p[0], p[1], 10.0 + (k % 4) as f64])
                .collect(),
            vec![1],
            None,
        );
        let scenario = Scenario::from_spec(spec, "test", "3d").unwrap();
        let problem = Problem::new(&scenario, FillPolicy::Best);
        assert!(!is_planar(&problem));
        assert_eq!(distinct_moves(&problem, MAX_FLOWN_MOVES), None);
        let err = PlannerKind::MinEnergy
            .with_defaults()
            .plan(&scenario, FillPolicy::Best)
            .unwrap_err();
        assert!(err.is_input_error());
        let message = err.to_string();
        assert!(
            message.contains("horizontal") && message.contains("more than 40000 distinct moves"),
            "{message}"
        );
    }

    /// A lattice out of the plane with more pairs than distinct moves is planned (two layers of
    /// 15 x 12, 3 m apart, 2 m between the layers; 36 failed: 324 x 324 = 104,976 pairs, at most
    /// 29 x 23 x 3 = 2,001 moves): each distinct move flown once, the plan's E is the sum of its
    /// moves' E each flown on its own here, and no other planner's plan has less.
    #[test]
    fn a_lattice_out_of_the_plane_flies_each_distinct_move_once() {
        let slots: Vec<Vec<f64>> = (0..360)
            .map(|k| {
                let layer = k / 180;
                let (x, y) = ((k % 180) % 15, (k % 180) / 15);
                vec![3.0 * x as f64, 3.0 * y as f64, 10.0 + 2.0 * layer as f64]
            })
            .collect();
        let failed: Vec<i64> = (1..=36).map(|k| k * 10).collect();
        let spec = ScenarioSpec::from_slots(slots, failed, None);
        let scenario = Scenario::from_spec(spec, "test", "layers").unwrap();
        let problem = Problem::new(&scenario, FillPolicy::First);
        let pairs = problem.rows() * problem.columns();
        assert!(pairs > 100_000, "{pairs}");
        let moves = distinct_moves(&problem, MAX_FLOWN_MOVES).expect("few moves");
        assert!(moves <= 29 * 23 * 3, "{moves}");
        let plan = PlannerKind::MinEnergy
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        let Diagnostics::Energy(d) = &plan.diagnostics else {
            panic!("no energy diagnostics")
        };
        assert_eq!(d.flown_moves, Some(moves));
        let sim = SimParams::default();
        let energy_of = |p: &crate::Plan| -> f64 {
            let legs: Vec<regroup_core::Point> = p.moves.iter().map(|m| m.to - m.from).collect();
            regroup_sim::energy::fly_displacements(&sim, &legs, None)
                .unwrap()
                .iter()
                .sum()
        };
        let own = energy_of(&plan);
        assert!(
            (own - d.planned_energy_j).abs() <= 1e-9 * own,
            "{own} J flown move by move, {} J planned",
            d.planned_energy_j
        );
        for other in [
            PlannerKind::Capt,
            PlannerKind::MinTotal,
            PlannerKind::MinMax,
        ] {
            let theirs = other
                .with_defaults()
                .plan(&scenario, FillPolicy::First)
                .unwrap();
            assert!(
                own <= energy_of(&theirs) * (1.0 + 1e-12),
                "{other}: {} J against min-energy's {own} J",
                energy_of(&theirs)
            );
        }
    }
}
