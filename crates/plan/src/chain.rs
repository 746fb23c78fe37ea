//! The paper's combinatorial searches, DOA (Algorithm 1) and TOA (Algorithm 2).
//!
//! Both enumerate the same reconfigurations, read from the paper as follows (the reading under
//! which its Tables 3-6 come out; see the README's notes on the reference data):
//!
//! - **Chain filling.** Take the lowest-numbered vacant slot m among 1..N. The candidates are
//!   survivors n > m that have not moved yet (so they still sit where they hovered) and have line
//!   of sight to slot m. Branch on every candidate: n moves to m, and n's own slot becomes vacant,
//!   to be filled in turn. A drone that has moved never moves again. A branch ends when slots
//!   1..N are full; a branch with a vacancy and no candidate is dropped.
//! - **Line of sight.** The straight segment from the candidate to slot m keeps at least
//!   `los_clearance` metres from every other surviving drone where it is at that point of the
//!   sequential fill (drones already moved at their new slots).
//! - **DOA** picks the least D_T (Eq. 2), then the least D_M (Eq. 3), then the movement involving
//!   the smallest drone numbers (the sorted tuples of moved drones compared lexicographically).
//!   **TOA** picks the least D_M, then the least D_T, then the same.
//!
//! The search is depth-first with branch and bound on the primary objective (both D_T and D_M
//! only grow along a branch), on an explicit stack, and stops with an error past a budget of
//! explored nodes: it is exponential in the number of vacancies.

use std::cmp::Ordering;

use regroup_core::Point;
use regroup_core::geometry::point_segment_distance;

use crate::Planner;
use crate::error::PlanError;
use crate::plan::Solution;
use crate::problem::{FillPolicy, Problem};

/// How many explored nodes the search goes between looks at [`crate::request_stop`].
const STOP_CHECK: u64 = 4_096;

/// Costs closer than this (metres) are ties, so that sums that differ only by rounding go to the
/// tie-breaks the paper specifies.
const TIE_TOLERANCE: f64 = 1e-9;

/// Which objective the chain search minimises first.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// DOA, Algorithm 1: D_T first, then D_M.
    Distance,
    /// TOA, Algorithm 2: D_M first, then D_T.
    Time,
}

/// Parameters of the paper's chain searches.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ChainSearch {
    /// DOA or TOA.
    pub objective: Objective,
    /// Line-of-sight clearance, metres: a move is allowed only if its straight path keeps at
    /// least this far from every other drone. Default 0.5. The paper blocks paths through a
    /// drone and allows one 1.23 m from a drone (swarm 1 case 2), so any value in (0, 1.23]
    /// reproduces it.
    pub los_clearance: f64,
    /// Most search nodes (tentative moves) to explore before giving up. Default 10^7.
    pub budget: u64,
}

impl ChainSearch {
    /// Default line-of-sight clearance, metres.
    pub const DEFAULT_LOS_CLEARANCE: f64 = 0.5;
    /// Default search budget, explored nodes.
    pub const DEFAULT_BUDGET: u64 = 10_000_000;

    /// The paper's DOA (Algorithm 1) with default parameters.
    pub fn doa() -> Self {
        ChainSearch {
            objective: Objective::Distance,
            los_clearance: Self::DEFAULT_LOS_CLEARANCE,
            budget: Self::DEFAULT_BUDGET,
        }
    }

    /// The paper's TOA (Algorithm 2) with default parameters.
    pub fn toa() -> Self {
        ChainSearch {
            objective: Objective::Time,
            ..Self::doa()
        }
    }
}

/// A complete reconfiguration's costs, and its moves as (drone index, slot index).
#[derive(Debug, Clone)]
struct Candidate {
    total: f64,
    max: f64,
    moved: Vec<usize>,
    moves: Vec<(usize, usize)>,
}

fn compare_costs(a: f64, b: f64) -> Ordering {
    if (a - b).abs() <= TIE_TOLERANCE {
        Ordering::Equal
    } else {
        a.total_cmp(&b)
    }
}

impl Candidate {
    fn better_than(&self, other: &Candidate, objective: Objective) -> bool {
        let (first, second) = match objective {
            Objective::Distance => (
                compare_costs(self.total, other.total),
                compare_costs(self.max, other.max),
            ),
            Objective::Time => (
                compare_costs(self.max, other.max),
                compare_costs(self.total, other.total),
            ),
        };
        first
            .then(second)
            .then_with(|| self.moved.cmp(&other.moved))
            .is_lt()
    }
}

/// One level of the depth-first search: the vacant slot being filled, the next candidate drone
/// to try, and the move tried last (to undo).
struct Frame {
    slot: usize,
    next_drone: usize,
    applied: Option<Applied>,
}

struct Applied {
    drone: usize,
    from: Point,
    vacated_own_slot: bool,
    distance: f64,
    previous_max: f64,
}

impl Planner for ChainSearch {
    fn kind(&self) -> crate::PlannerKind {
        match self.objective {
            Objective::Distance => crate::PlannerKind::Doa,
            Objective::Time => crate::PlannerKind::Toa,
        }
    }

    fn parameters(&self) -> Vec<(&'static str, f64)> {
        vec![
            ("los_clearance", self.los_clearance),
            ("budget", self.budget as f64),
        ]
    }

    fn supports(&self, fill: FillPolicy) -> bool {
        fill == FillPolicy::First
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        if !(self.los_clearance.is_finite() && self.los_clearance >= 0.0) {
            return Err(PlanError::InvalidParameter {
                parameter: "los_clearance",
                reason: format!(
                    "must be a non-negative number of metres, not {}",
                    self.los_clearance
                ),
            });
        }
        let scenario = problem.scenario;
        let slots = scenario.formation().slots();
        let n_fill = problem.rows();
        let drones = scenario.drone_count();
        // By drone index: where it is now in the sequential fill, whether it survives and moved.
        let mut position: Vec<Point> = scenario.positions().to_vec();
        let alive: Vec<bool> = (0..drones).map(|d| !scenario.is_failed(d)).collect();
        let mut moved = vec![false; drones];
        // Slots 0..n_fill: occupied by a survivor that has not moved from it, or filled by a move.
        let mut occupied: Vec<bool> = (0..n_fill).map(|k| alive[k]).collect();
        let survivors = &problem.drones;

        let lowest_vacant = |occupied: &[bool], from: usize| (from..n_fill).find(|&k| !occupied[k]);
        let has_line_of_sight = |position: &[Point], drone: usize, to: &Point| {
            survivors.iter().all(|&other| {
                other == drone
                    || point_segment_distance(&position[other], &position[drone], to)
                        >= self.los_clearance
            })
        };

        let mut best: Option<Candidate> = None;
        let mut explored: u64 = 0;
        let mut moves: Vec<(usize, usize, f64)> = Vec::new();
        let (mut total, mut max) = (0.0_f64, 0.0_f64);

        let mut stack: Vec<Frame> = Vec::new();
        match lowest_vacant(&occupied, 0) {
            None => {
                best = Some(Candidate {
                    total: 0.0,
                    max: 0.0,
                    moved: Vec::new(),
                    moves: Vec::new(),
                })
            }
            Some(slot) => stack.push(Frame {
                slot,
                next_drone: slot + 1,
                applied: None,
            }),
        }

        while let Some(frame) = stack.last_mut() {
            if let Some(applied) = frame.applied.take() {
                // Undo the last move tried at this level.
                position[applied.drone] = applied.from;
                moved[applied.drone] = false;
                occupied[frame.slot] = false;
                if applied.vacated_own_slot {
                    occupied[applied.drone] = true;
                }
                total -= applied.distance;
                max = applied.previous_max;
                moves.pop();
            }
            let slot = frame.slot;
            let target = slots[slot];
            let mut chosen = None;
            while frame.next_drone < drones {
                let drone = frame.next_drone;
                frame.next_drone += 1;
                if !alive[drone] || moved[drone] {
                    continue;
                }
                let distance = (target - position[drone]).norm();
                if let Some(b) = &best {
                    let bound_exceeded = match self.objective {
                        Objective::Distance => total + distance > b.total + TIE_TOLERANCE,
                        Objective::Time => max.max(distance) > b.max + TIE_TOLERANCE,
                    };
                    if bound_exceeded {
                        continue;
                    }
                }
                if !has_line_of_sight(&position, drone, &target) {
                    continue;
                }
                chosen = Some((drone, distance));
                break;
            }
            let Some((drone, distance)) = chosen else {
                stack.pop();
                continue;
            };

            explored += 1;
            if explored.is_multiple_of(STOP_CHECK) && crate::stop_requested() {
                return Err(PlanError::Interrupted {
                    planner: self.name(),
                });
            }
            if explored > self.budget {
                return Err(PlanError::SearchBudgetExceeded {
                    planner: self.name(),
                    budget: self.budget,
                });
            }
            let vacated_own_slot = drone < n_fill;
            frame.applied = Some(Applied {
                drone,
                from: position[drone],
                vacated_own_slot,
                distance,
                previous_max: max,
            });
            position[drone] = target;
            moved[drone] = true;
            occupied[slot] = true;
            if vacated_own_slot {
                occupied[drone] = false;
            }
            total += distance;
            max = max.max(distance);
            moves.push((drone, slot, distance));

            match lowest_vacant(&occupied, slot + 1) {
                Some(next) => stack.push(Frame {
                    slot: next,
                    next_drone: next + 1,
                    applied: None,
                }),
                None => {
                    let mut moved_drones: Vec<usize> = moves.iter().map(|m| m.0).collect();
                    moved_drones.sort_unstable();
                    let candidate = Candidate {
                        // Recomputed from the moves so that the value does not carry the
                        // rounding of the running sum's additions and subtractions.
                        total: moves.iter().map(|m| m.2).sum(),
                        max,
                        moved: moved_drones,
                        moves: moves.iter().map(|m| (m.0, m.1)).collect(),
                    };
                    if best
                        .as_ref()
                        .is_none_or(|b| candidate.better_than(b, self.objective))
                    {
                        best = Some(candidate);
                    }
                }
            }
        }

        let best = best.ok_or(PlanError::NoReconfiguration {
            planner: self.name(),
            los_clearance: self.los_clearance,
        })?;
        // Survivors that never moved keep their own slot; the chain guarantees that is < N.
        let column_of = survivors
            .iter()
            .map(|&drone| {
                best.moves
                    .iter()
                    .find(|m| m.0 == drone)
                    .map_or(drone, |m| m.1)
            })
            .collect();
        Ok(Solution {
            column_of,
            diagnostics: crate::Diagnostics::Search {
                explored_nodes: explored,
            },
        })
    }
}
