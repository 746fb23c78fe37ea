//! min-total: the minimum sum of straight-line distances (D_T, the paper's Eq. 2), exactly, as a
//! linear sum assignment ([`crate::lsap`]). Polynomial, where the paper's DOA is exponential.

use crate::Planner;
use crate::error::PlanError;
use crate::lsap;
use crate::plan::Solution;
use crate::problem::Problem;

/// The min-total planner; it has no parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MinTotal;

impl Planner for MinTotal {
    fn name(&self) -> &'static str {
        "min-total"
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        let assignment = lsap::solve(problem.rows(), problem.columns(), |r, c| {
            problem.distance(r, c)
        })
        .map_err(|_| PlanError::Infeasible {
            planner: "min-total",
        })?;
        Ok(Solution {
            column_of: assignment.column_of,
            ..Solution::default()
        })
    }
}
