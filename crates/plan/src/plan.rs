//! The plan a planner returns, with its totals and the one shared validity check.

use std::collections::BTreeSet;

use regroup_core::{Point, number};

use crate::PlannerKind;
use crate::capt::CaptCertificate;
use crate::certify::{FLIGHT_MARGIN, FlightMargin, SeparationCertificate, certify};
use crate::problem::{FillPolicy, Problem};

/// One survivor's target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Target {
    /// The drone (0-based).
    pub drone: usize,
    /// The slot it is to take (0-based).
    pub slot: usize,
}

/// One survivor's straight move (a survivor already at its target slot makes none).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Move {
    /// The drone (0-based).
    pub drone: usize,
    /// Where it is now, metres.
    pub from: Point,
    /// The slot it goes to (0-based).
    pub slot: usize,
    /// The slot's position, metres.
    pub to: Point,
    /// Straight-line length of the move, metres.
    pub distance: f64,
}

/// A planner's answer: which survivor takes which slot, and what that costs.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The planner that made it (its name, `doa`, `capt`, ..., is `planner.name()`).
    pub planner: PlannerKind,
    /// The planner's parameters, by name, with their values.
    pub parameters: Vec<(&'static str, f64)>,
    /// The fill policy planned for.
    pub fill: FillPolicy,
    /// Every survivor's target, by ascending drone.
    pub assignment: Vec<Target>,
    /// The moves of the survivors that do move, by ascending drone.
    pub moves: Vec<Move>,
    /// D_T, the paper's Eq. 2: the sum of the moves' straight-line lengths, metres.
    pub total_distance: f64,
    /// D_M, the paper's Eq. 3: the longest move, metres (0 when nothing moves).
    pub max_distance: f64,
    /// The sum of squared move lengths, square metres (the CAPT objective).
    pub sum_squared_distance: f64,
    /// The problems the shared check found; empty for a valid plan.
    pub problems: Vec<String>,
    /// What the planner knows besides the assignment (CAPT's certificate, the searches'
    /// explored nodes).
    pub diagnostics: Diagnostics,
    /// Every plan's separation check under synchronized straight-line motion
    /// ([`mod@crate::certify`]): certified or not, and the closest pair. For a staged plan, the
    /// check of its stages ([`crate::stages::certify_stages`]).
    pub separation: SeparationCertificate,
    /// How the plan is flown when `--safe` repaired it with start delays or altitude layers
    /// ([`mod@crate::stages`]); `None` for the usual one synchronized move of every drone straight
    /// to its slot. The totals above stay those of the straight moves (a layered path is longer:
    /// [`Staging::path_length`](crate::stages::Staging::path_length)).
    pub staging: Option<crate::stages::Staging>,
}

/// Planner-specific results, one value per plan.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Diagnostics {
    /// Nothing beyond the assignment.
    #[default]
    None,
    /// The capt planner: Turpin et al.'s collision-free certificate.
    Capt(CaptCertificate),
    /// The combinatorial searches (doa, toa): how many search nodes they explored.
    Search {
        /// Search nodes explored.
        explored_nodes: u64,
    },
    /// The min-energy planner: the plan's E from its energy table, and the table's error.
    Energy(crate::EnergyDiagnostics),
}

impl Plan {
    /// Whether the plan passed the shared check: every survivor assigned once, each target slot
    /// used once, and the targets the slots the fill policy asks for.
    pub fn valid(&self) -> bool {
        self.problems.is_empty()
    }

    /// The plan for an assignment made elsewhere (by hand, by another tool), recorded as
    /// `planner`'s (the planner whose objective it is meant for): it gets the same totals,
    /// validity check and separation certificate as every planner's plan. `targets`
    /// gives each survivor's slot (0-based); survivors missing from it, or slots outside what
    /// `fill` allows, are reported in [`Plan::problems`].
    pub fn from_assignment(
        scenario: &regroup_core::Scenario,
        fill: FillPolicy,
        planner: PlannerKind,
        targets: &[Target],
    ) -> Plan {
        let problem = Problem::new(scenario, fill);
        let slot_of: std::collections::HashMap<usize, usize> =
            targets.iter().map(|t| (t.drone, t.slot)).collect();
        let column_of_slot: std::collections::HashMap<usize, usize> = problem
            .slots
            .iter()
            .enumerate()
            .map(|(column, &slot)| (slot, column))
            .collect();
        let column_of = problem
            .drones
            .iter()
            .filter_map(|drone| slot_of.get(drone))
            .map(|slot| column_of_slot.get(slot).copied().unwrap_or(usize::MAX))
            .collect();
        build(
            &problem,
            planner,
            Vec::new(),
            Solution {
                column_of,
                ..Solution::default()
            },
        )
    }

    /// CAPT's certificate, for a capt plan.
    pub fn capt(&self) -> Option<&CaptCertificate> {
        match &self.diagnostics {
            Diagnostics::Capt(c) => Some(c),
            _ => None,
        }
    }

    /// The plan's energy from the min-energy planner's table, for min-energy plans.
    pub fn energy(&self) -> Option<&crate::EnergyDiagnostics> {
        match &self.diagnostics {
            Diagnostics::Energy(e) => Some(e),
            _ => None,
        }
    }

    /// How many search nodes the combinatorial search explored, for doa and toa plans.
    pub fn explored_nodes(&self) -> Option<u64> {
        match self.diagnostics {
            Diagnostics::Search { explored_nodes } => Some(explored_nodes),
            _ => None,
        }
    }

    /// The closest pair of the plan as it is flown (synchronized straight moves, stage by stage
    /// for a staged plan), without any margin: its least planned separation. The certificate's
    /// [`SeparationCertificate::worst`] is the pair of least clearance under the flight margin,
    /// which need not be this one. `scenario` is the one the plan was made for.
    pub fn closest_pair(&self, scenario: &regroup_core::Scenario) -> Option<crate::WorstPair> {
        let none = FlightMargin::constant(0.0);
        match &self.staging {
            Some(staging) => {
                crate::stages::certify_stages(&staging.stages, self.separation.required, none)
                    .0
                    .worst
            }
            None => self.certify_with(scenario, none).worst,
        }
    }

    /// The separation certificate of the plan's straight synchronized moves (one move, whatever
    /// the staging) under another flight margin, e.g. to compare margins.
    pub fn certify_with(
        &self,
        scenario: &regroup_core::Scenario,
        margin: FlightMargin,
    ) -> SeparationCertificate {
        let drones: Vec<usize> = self.assignment.iter().map(|t| t.drone).collect();
        let from: Vec<regroup_core::Point> =
            drones.iter().map(|&d| scenario.positions()[d]).collect();
        let to: Vec<regroup_core::Point> = self
            .assignment
            .iter()
            .map(|t| scenario.formation().slots()[t.slot])
            .collect();
        certify(&drones, &from, &to, self.separation.required, margin)
    }

    /// The slot drone `drone` (0-based) is assigned, if it is a survivor.
    pub fn slot_of(&self, drone: usize) -> Option<usize> {
        self.assignment
            .binary_search_by_key(&drone, |t| t.drone)
            .ok()
            .map(|i| self.assignment[i].slot)
    }
}

/// What a planner returns to the shared code: a column (index into [`Problem::slots`]) for each
/// row (survivor), and whatever it knows besides.
#[derive(Debug, Clone, Default)]
pub struct Solution {
    /// `column_of[row]`, one per survivor. Need not be a permutation: the check says if not.
    pub column_of: Vec<usize>,
    /// See [`Plan::diagnostics`].
    pub diagnostics: Diagnostics,
}

impl Plan {
    /// The plan for a planner's `solution` of `problem`: its totals, the shared validity check
    /// and the separation certificate, exactly as [`Planner::plan`](crate::Planner::plan)
    /// builds it. For timing the search apart from the rest (`regroup bench`).
    pub fn from_solution(
        problem: &Problem<'_>,
        planner: PlannerKind,
        parameters: Vec<(&'static str, f64)>,
        solution: Solution,
    ) -> Plan {
        build(problem, planner, parameters, solution)
    }
}

/// Builds the plan for `solution`, computing its totals and running the shared check.
pub(crate) fn build(
    problem: &Problem<'_>,
    planner: PlannerKind,
    parameters: Vec<(&'static str, f64)>,
    solution: Solution,
) -> Plan {
    let mut problems = Vec::new();
    if solution.column_of.len() != problem.rows() {
        problems.push(format!(
            "{} survivors but {} assignments",
            problem.rows(),
            solution.column_of.len()
        ));
    }
    let mut assignment = Vec::with_capacity(problem.rows());
    let mut moves = Vec::new();
    let (mut total, mut max, mut squares) = (0.0_f64, 0.0_f64, 0.0_f64);
    for (row, &column) in solution.column_of.iter().enumerate().take(problem.rows()) {
        let drone = problem.drones[row];
        let Some(&slot) = problem.slots.get(column) else {
            problems.push(format!(
                "drone {} is assigned a slot outside the formation",
                number(drone)
            ));
            continue;
        };
        assignment.push(Target { drone, slot });
        let from = problem.starts[row];
        let to = problem.targets[column];
        let distance = (to - from).norm();
        if distance > 0.0 {
            moves.push(Move {
                drone,
                from,
                slot,
                to,
                distance,
            });
            total += distance;
            max = max.max(distance);
            squares += distance * distance;
        }
    }

    let mut drones_of_slot: std::collections::BTreeMap<usize, Vec<usize>> = Default::default();
    for t in &assignment {
        drones_of_slot.entry(t.slot).or_default().push(t.drone);
    }
    for (slot, drones) in &drones_of_slot {
        if drones.len() > 1 {
            let list: Vec<String> = drones.iter().map(|&d| number(d).to_string()).collect();
            problems.push(format!(
                "slot {} is taken by {} drones ({})",
                number(*slot),
                drones.len(),
                list.join(", ")
            ));
        }
    }
    if problem.fill == FillPolicy::First {
        let used: BTreeSet<usize> = drones_of_slot.keys().copied().collect();
        let missing: Vec<String> = (0..problem.rows())
            .filter(|k| !used.contains(k))
            .map(|k| number(k).to_string())
            .collect();
        if !missing.is_empty() {
            problems.push(format!(
                "fill policy `first` needs slots 1 to {} filled; empty: {}",
                problem.rows(),
                missing.join(", ")
            ));
        }
    }

    let (drones, from, to): (Vec<usize>, Vec<_>, Vec<_>) = solution
        .column_of
        .iter()
        .enumerate()
        .take(problem.rows())
        .filter_map(|(row, &column)| {
            let to = *problem.targets.get(column)?;
            Some((problem.drones[row], problem.starts[row], to))
        })
        .fold(Default::default(), |(mut d, mut f, mut t), (a, b, c)| {
            d.push(a);
            f.push(b);
            t.push(c);
            (d, f, t)
        });
    let separation = certify(
        &drones,
        &from,
        &to,
        2.0 * problem.scenario.drone_radius(),
        FLIGHT_MARGIN,
    );

    Plan {
        planner,
        parameters,
        fill: problem.fill,
        assignment,
        moves,
        total_distance: total,
        max_distance: max,
        sum_squared_distance: squares,
        problems,
        diagnostics: solution.diagnostics,
        separation,
        staging: None,
    }
}
