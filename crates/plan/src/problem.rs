//! What a planner sees: the survivors' positions and the candidate target slots.

use regroup_core::{Point, Scenario};

/// Which slots the survivors are to take (the paper's question 1: "what is the best shape of the
/// reduced swarm").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FillPolicy {
    /// The N survivors take slots 1..N (the paper).
    #[default]
    First,
    /// The N survivors take whichever N slots of the formation minimise the planner's objective.
    Best,
}

impl FillPolicy {
    /// The name used on the command line and in output.
    pub fn name(self) -> &'static str {
        match self {
            FillPolicy::First => "first",
            FillPolicy::Best => "best",
        }
    }
}

/// A scenario seen as an assignment problem: rows are the survivors, columns the candidate slots.
#[derive(Debug, Clone)]
pub struct Problem<'a> {
    /// The scenario it comes from.
    pub scenario: &'a Scenario,
    /// The fill policy that chose the candidate slots.
    pub fill: FillPolicy,
    /// The surviving drones (0-based), ascending: row `i` is drone `drones[i]`.
    pub drones: Vec<usize>,
    /// Where each survivor is now, by row.
    pub starts: Vec<Point>,
    /// The candidate slots (0-based), ascending: column `j` is slot `slots[j]`.
    pub slots: Vec<usize>,
    /// The candidate slots' positions, by column.
    pub targets: Vec<Point>,
}

impl<'a> Problem<'a> {
    /// The survivors of `scenario` and the slots that `fill` offers them: slots 1..N for
    /// [`FillPolicy::First`], all slots for [`FillPolicy::Best`].
    pub fn new(scenario: &'a Scenario, fill: FillPolicy) -> Problem<'a> {
        let drones = scenario.survivors();
        let starts = drones.iter().map(|&d| scenario.positions()[d]).collect();
        let slots: Vec<usize> = match fill {
            FillPolicy::First => (0..scenario.slots_to_fill()).collect(),
            FillPolicy::Best => (0..scenario.drone_count()).collect(),
        };
        let targets = slots
            .iter()
            .map(|&k| scenario.formation().slots()[k])
            .collect();
        Problem {
            scenario,
            fill,
            drones,
            starts,
            slots,
            targets,
        }
    }

    /// The number of survivors (rows).
    pub fn rows(&self) -> usize {
        self.drones.len()
    }

    /// The number of candidate slots (columns), at least [`Problem::rows`].
    pub fn columns(&self) -> usize {
        self.slots.len()
    }

    /// Straight-line distance in metres from survivor `row` to candidate slot `column`.
    pub fn distance(&self, row: usize, column: usize) -> f64 {
        (self.targets[column] - self.starts[row]).norm()
    }

    /// Squared distance in square metres from survivor `row` to candidate slot `column`.
    pub fn squared_distance(&self, row: usize, column: usize) -> f64 {
        (self.targets[column] - self.starts[row]).norm_squared()
    }
}
