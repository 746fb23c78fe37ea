//! min-max: the lexicographic bottleneck assignment. First the smallest possible longest move
//! (D_M, the paper's Eq. 3, the time-optimal objective when all drones fly in parallel), then,
//! among the assignments whose moves all respect it, the smallest sum of squared distances.
//!
//! The threshold is found by binary search over the candidate distances with a perfect-matching
//! test (Hopcroft-Karp). The candidates are bracketed first: no threshold can be below the
//! largest of the survivors' nearest-slot distances (nor, when every slot must be filled, the
//! slots' nearest-survivor distances), and the capt assignment's longest move is achievable.

use crate::Planner;
use crate::error::PlanError;
use crate::lsap;
use crate::matching::bottleneck_threshold;
use crate::plan::Solution;
use crate::problem::{FillPolicy, Problem};

/// The min-max planner; it has no parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MinMax;

impl Planner for MinMax {
    fn name(&self) -> &'static str {
        "min-max"
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        let (rows, columns) = (problem.rows(), problem.columns());
        let infeasible = |_| PlanError::Infeasible { planner: "min-max" };
        let distance = |r: usize, c: usize| problem.distance(r, c);

        // Upper end: any assignment's longest move is achievable; the sum-of-squares one is
        // usually close to the bottleneck.
        let start = lsap::solve(rows, columns, |r, c| problem.squared_distance(r, c))
            .map_err(infeasible)?;
        let upper = start
            .column_of
            .iter()
            .enumerate()
            .map(|(r, &c)| distance(r, c))
            .fold(0.0, f64::max);
        // Lower end: every survivor must go somewhere.
        let mut lower = (0..rows)
            .map(|r| {
                (0..columns)
                    .map(|c| distance(r, c))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        if problem.fill == FillPolicy::First {
            // Square problem: every slot must be reached too.
            let slot_bound = (0..columns)
                .map(|c| {
                    (0..rows)
                        .map(|r| distance(r, c))
                        .fold(f64::INFINITY, f64::min)
                })
                .fold(0.0, f64::max);
            lower = lower.max(slot_bound);
        }
        let mut candidates: Vec<f64> = (0..rows)
            .flat_map(|r| (0..columns).map(move |c| (r, c)))
            .map(|(r, c)| distance(r, c))
            .filter(|&d| d >= lower && d <= upper)
            .collect();
        candidates.sort_by(f64::total_cmp);
        candidates.dedup_by(|a, b| a.total_cmp(b).is_eq());
        let threshold = bottleneck_threshold(rows, columns, &candidates, distance)
            .ok_or(PlanError::Infeasible { planner: "min-max" })?;

        // Second stage: least sum of squares among the moves no longer than the threshold.
        let assignment = lsap::solve(rows, columns, |r, c| {
            if distance(r, c) <= threshold {
                problem.squared_distance(r, c)
            } else {
                f64::INFINITY
            }
        })
        .map_err(infeasible)?;
        Ok(Solution {
            column_of: assignment.column_of,
            ..Solution::default()
        })
    }
}
