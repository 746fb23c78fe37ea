//! min-energy: the plan of least energy E (the paper's Eq. 12), exact for the model's energy
//! table.
//!
//! The drones of regroup's simulator do not interact, so a swarm's E is the sum of each drone's
//! own, and under the paper's step reference each drone's E depends only on its own move
//! ([`regroup_sim::energy`]). So the plan of least E is a linear sum assignment on the cost
//! e(start -> slot), looked up in an [`EnergyTable`] flown with the nonlinear model and the LQR-I
//! (built once per model and cached for the process), and solved exactly by the dense solver.
//! Exact for the table: the plan it returns has the least table energy of all assignments. The
//! table's largest error observed on its validation moves is [`EnergyTable::relative_error`]
//! (an observation on a sample of moves, not a proven bound; and a plan's flight ends at its own
//! settling, which moves each drone's E a little): so its flown E can exceed another plan's
//! flown E by about that fraction of the two plans' E (docs/ENERGY.md: flown, it did not).
//!
//! What it does not do yet: moves out of the horizontal plane (the table's elevation axis; some
//! steep climbs of 19 m diverge in the model itself), the synchronized reference (whose E also
//! depends on the common duration), and the sparse solver (the cost depends on the heading, not
//! on the distance alone, which the sparse solver's certificate needs): formations must lie in
//! one horizontal plane, and the size is that of the dense solver.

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

/// Above this many pairs the costs are computed as the solver asks for them instead of held
/// in a matrix (8 bytes a pair: 200 MB).
const MATRIX_PAIRS: usize = 25_000_000;

/// The most survivors min-energy plans: its dense solver grows as n^3 (9,000 survivors of a
/// fill-first grid took 535 s on 2 cores), and beyond this it would take hours.
pub const MAX_ROWS: usize = 10_000;

/// What the min-energy planner found out about its plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EnergyDiagnostics {
    /// The plan's E from the table, J: the sum of its moves' E.
    pub planned_energy_j: f64,
    /// The table's measured error ([`EnergyTable::relative_error`]), a fraction.
    pub table_relative_error: f64,
}

impl Planner for MinEnergy {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::MinEnergy
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        check(problem)?;
        let table = table_for(&self.sim, longest_move(problem))?;
        let (rows, columns) = (problem.rows(), problem.columns());
        let cost = |r: usize, c: usize| table.energy(problem.targets[c] - problem.starts[r]);
        let solved = if rows.saturating_mul(columns) <= MATRIX_PAIRS {
            use rayon::prelude::*;
            let matrix: Vec<f64> = (0..rows * columns)
                .into_par_iter()
                .map(|k| cost(k / columns, k % columns))
                .collect();
            crate::lsap::solve(rows, columns, |r, c| matrix[r * columns + c])
        } else {
            crate::lsap::solve(rows, columns, cost)
        };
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
            }),
        })
    }
}

/// Whether min-energy can plan `problem`: survivors and slots in one horizontal plane, at most
/// [`MAX_ROWS`] survivors; the error says why not.
fn check(problem: &Problem<'_>) -> Result<(), PlanError> {
    let finite = |p: &regroup_core::Point| p.iter().all(|v| v.is_finite());
    if !(problem.starts.iter().all(finite) && problem.targets.iter().all(finite)) {
        return Err(PlanError::InvalidParameter {
            parameter: "min-energy",
            reason: "a survivor or slot position is not a finite number".into(),
        });
    }
    let heights = problem.starts.iter().chain(&problem.targets).map(|p| p.z);
    let (low, high) = heights.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
        (lo.min(z), hi.max(z))
    });
    if high - low > PLANAR_TOLERANCE_M {
        return Err(PlanError::InvalidParameter {
            parameter: "min-energy",
            reason: format!(
                "the survivors and slots span {:.3} m in height; min-energy plans formations \
                 in one horizontal plane only (its energy table has no climbs yet): use \
                 capt, min-total or min-max",
                high - low
            ),
        });
    }
    if problem.rows() > MAX_ROWS {
        return Err(PlanError::InvalidParameter {
            parameter: "min-energy",
            reason: format!(
                "{} survivors: min-energy solves the dense assignment (O(n^3)) and plans at \
                 most {MAX_ROWS}; use capt, whose plans flew within 8.1 % of min-energy's E \
                 on 1,000 random cases (docs/ENERGY.md)",
                problem.rows()
            ),
        });
    }
    Ok(())
}

/// Whether min-energy can plan `scenario` under `fill` (a formation in one horizontal plane, at
/// most [`MAX_ROWS`] survivors): for callers choosing planners to compare.
pub fn can_plan(scenario: &regroup_core::Scenario, fill: crate::FillPolicy) -> bool {
    check(&Problem::new(scenario, fill)).is_ok()
}

/// The longest move any pair of `problem` can ask for, m (the diagonal of the box around the
/// survivors and slots): the table must reach it.
fn longest_move(problem: &Problem<'_>) -> f64 {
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
    let step = SimParams {
        reference: regroup_sim::ReferenceKind::Step,
        ..*sim
    };
    // Reused only for the very same grid: a table flown to another longest move has slightly
    // other values at the same lengths (its flight, and so each move's tail of E, lasts longer),
    // and the same problem must get the same plan whatever was planned before it.
    let grid = EnergyGrid::horizontal(&step, longest);
    let same_model = |t: &EnergyTable| {
        let p = t.params();
        p.quad == step.quad
            && p.weights == step.weights
            && p.dt.to_bits() == step.dt.to_bits()
            && p.max_tracking_error_m.to_bits() == step.max_tracking_error_m.to_bits()
            && p.settle_distance_m.to_bits() == step.settle_distance_m.to_bits()
            && p.settle_speed_m_s.to_bits() == step.settle_speed_m_s.to_bits()
    };
    let mut tables = TABLES
        .lock()
        .unwrap_or_else(|poisoned| poisoned.into_inner());
    if let Some(t) = tables.iter().find(|t| same_model(t) && t.grid() == &grid) {
        return Ok(Arc::clone(t));
    }
    let table = EnergyTable::fly(&step, grid).map_err(|e| PlanError::Numerical {
        planner: "min-energy",
        reason: format!("the energy table could not be flown: {e}"),
    })?;
    let table = Arc::new(table);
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

    #[test]
    fn formations_out_of_one_plane_are_refused_with_a_reason() {
        let spec = ScenarioSpec::from_slots(
            vec![
                vec![0.0, 0.0, 10.0],
                vec![3.0, 0.0, 12.0],
                vec![6.0, 0.0, 10.0],
            ],
            vec![1],
            None,
        );
        let scenario = Scenario::from_spec(spec, "test", "3d").unwrap();
        let err = PlannerKind::MinEnergy
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap_err();
        assert!(err.is_input_error());
        assert!(err.to_string().contains("horizontal plane"), "{err}");
    }
}
