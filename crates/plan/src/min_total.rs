//! min-total: the minimum sum of straight-line distances (D_T, the paper's Eq. 2), exactly, as a
//! linear sum assignment ([`crate::lsap`]). Polynomial, where the paper's DOA is exponential.

use crate::Planner;
use crate::error::PlanError;
use crate::plan::Solution;
use crate::problem::Problem;

/// The min-total planner; it has no parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MinTotal;

impl Planner for MinTotal {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::MinTotal
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        let column_of = crate::sparse::assign_by_distance(problem, |d| d, true, "min-total")?;
        Ok(Solution {
            column_of,
            ..Solution::default()
        })
    }
}
