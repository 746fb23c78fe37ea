//! capt: the minimum sum of squared distances, with CAPT's collision-free certificate.
//!
//! Turpin, Michael and Kumar, "CAPT: Concurrent assignment and planning of trajectories for
//! multiple robots", IJRR 33(1), 2014, Theorem 4: with the assignment that minimises the sum of
//! squared distances and synchronized straight-line motion (every drone starts and arrives
//! together on one common timing profile), no two drones ever come closer than Delta / sqrt(2),
//! where Delta is the smallest start-start and goal-goal distance. So if Delta > 2 sqrt(2) r_d,
//! the plan is collision-free.

use regroup_core::geometry::min_pair_distance;

use crate::Planner;
use crate::error::PlanError;
use crate::plan::Solution;
use crate::problem::Problem;

/// The capt planner; it has no parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Capt;

/// The separation guarantee of CAPT's Theorem 4 for one plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaptCertificate {
    /// Delta, metres: the smallest start-start and goal-goal distance among the survivors; `None`
    /// with a single survivor (no pair can collide).
    pub delta: Option<f64>,
    /// Delta / sqrt(2), metres: no two drones come closer under synchronized motion.
    pub separation_bound: Option<f64>,
    /// 2 r_d, metres: the separation that must be exceeded.
    pub required: f64,
    /// Whether the bound proves the plan collision-free: Delta / sqrt(2) > 2 r_d.
    pub holds: bool,
}

impl CaptCertificate {
    /// The certificate for survivors starting at `starts` and ending at `goals`, with drone
    /// radius `drone_radius`.
    pub fn new(
        starts: &[regroup_core::Point],
        goals: &[regroup_core::Point],
        drone_radius: f64,
    ) -> Self {
        let delta = match (min_pair_distance(starts), min_pair_distance(goals)) {
            (Some(a), Some(b)) => Some(a.min(b)),
            _ => None,
        };
        let separation_bound = delta.map(|d| d / std::f64::consts::SQRT_2);
        let required = 2.0 * drone_radius;
        CaptCertificate {
            delta,
            separation_bound,
            required,
            holds: separation_bound.is_none_or(|b| b > required),
        }
    }
}

impl Planner for Capt {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::Capt
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        let column_of = crate::sparse::assign_by_distance(problem, |d| d * d, false, "capt")?;
        let goals: Vec<_> = column_of.iter().map(|&c| problem.targets[c]).collect();
        Ok(Solution {
            diagnostics: crate::Diagnostics::Capt(CaptCertificate::new(
                &problem.starts,
                &goals,
                problem.scenario.drone_radius(),
            )),
            column_of,
        })
    }
}
