//! min-max: the lexicographic bottleneck assignment. First the smallest possible longest move
//! (D_M, the paper's Eq. 3, the time-optimal objective when all drones fly in parallel), then,
//! among the assignments whose moves all respect it, the smallest sum of squared distances.
//!
//! Stage 1 finds the bottleneck t* without an n x n matrix. No threshold can be below the largest
//! of the survivors' nearest-slot distances (nor, when every slot must be filled, the slots'
//! nearest-survivor distances). From that bound the threshold grows by 25 % until the pairs
//! within it, found with a spatial grid, admit a perfect matching (Hopcroft-Karp); t* is then one
//! of the pair distances in the last step, found by binary search over them. The graphs are
//! sparse for drones spread over an area (a few neighbours each), so this costs little next to
//! stage 2: the least sum of squares with every pair longer than t* forbidden, a linear sum
//! assignment ([`crate::lsap`]).

use regroup_core::spatial::{CellGrid, NearestTree};

use crate::Planner;
use crate::error::PlanError;
use crate::lsap;
use crate::matching::{bottleneck_threshold, maximum_matching};
use crate::plan::Solution;
use crate::problem::{FillPolicy, Problem};

/// The min-max planner; it has no parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MinMax;

/// Each row's columns within `threshold`, with their distances, ascending by column; or `None`
/// when there would be more than `budget` pairs in all.
fn pairs_within(
    problem: &Problem<'_>,
    threshold: f64,
    cell: f64,
    budget: usize,
) -> Option<Vec<Vec<(usize, f64)>>> {
    // Cells of side `cell` >= threshold: every pair within the threshold is in a neighbouring
    // cell.
    let grid = CellGrid::new(&problem.targets, cell);
    let mut total = 0;
    let mut adjacency = Vec::with_capacity(problem.rows());
    for (r, start) in problem.starts.iter().enumerate() {
        let mut list = Vec::new();
        grid.for_each_near(start, threshold, |c| {
            let d = problem.distance(r, c);
            if d <= threshold {
                list.push((c, d));
            }
        });
        total += list.len();
        if total > budget {
            return None;
        }
        list.sort_unstable_by_key(|e| e.0);
        adjacency.push(list);
    }
    Some(adjacency)
}

/// The distance from each of `from` to the nearest of `to`, by a k-d tree: O(n log n)
/// rather than the O(n m) of comparing every pair.
fn nearest_distances(
    from: &[regroup_core::Point],
    to: &[regroup_core::Point],
) -> Result<Vec<f64>, PlanError> {
    let tree = NearestTree::new(to).map_err(|e| PlanError::Numerical {
        planner: "min-max",
        reason: e.to_string(),
    })?;
    Ok(from.iter().map(|p| tree.nearest_distance(p)).collect())
}

/// Most pairs kept in memory for the sparse search (16 bytes each); beyond, the search scans
/// pairs on the fly.
const PAIR_BUDGET: usize = 20_000_000;

/// The bottleneck value, and (when the sparse search found it) every pair within it with its
/// distance, by row.
type Bottleneck = (f64, Option<Vec<Vec<(usize, f64)>>>);

fn bottleneck(problem: &Problem<'_>, pair_budget: usize) -> Result<Bottleneck, PlanError> {
    let (rows, columns) = (problem.rows(), problem.columns());
    let distance = |r: usize, c: usize| problem.distance(r, c);
    let mut lower = nearest_distances(&problem.starts, &problem.targets)?
        .into_iter()
        .fold(0.0, f64::max);
    if problem.fill == FillPolicy::First {
        // Square problem: every slot must be reached too.
        let slot_bound = nearest_distances(&problem.targets, &problem.starts)?
            .into_iter()
            .fold(0.0, f64::max);
        lower = lower.max(slot_bound);
    }
    // The tree sums squares in its own order; a bound a few ulps too high could cut the true
    // bottleneck off the candidates, so give it a margin.
    lower *= 1.0 - 1e-12;
    // The largest distance there is: every pair is within it.
    let extent = problem
        .starts
        .iter()
        .chain(&problem.targets)
        .fold((f64::MAX, f64::MIN), |(lo, hi), p| {
            (lo.min(p.x.min(p.y).min(p.z)), hi.max(p.x.max(p.y).max(p.z)))
        });
    let diameter = (extent.1 - extent.0) * 3f64.sqrt() + 1e-9;
    let tiny = diameter * 1e-9;

    let mut threshold = lower.max(tiny);
    loop {
        let cell = threshold.max(tiny);
        match pairs_within(problem, threshold, cell, pair_budget) {
            Some(adjacency) => {
                let perfect =
                    maximum_matching(rows, columns, |r| adjacency[r].iter().map(|e| e.0)) == rows;
                if perfect {
                    let mut candidates: Vec<f64> = adjacency
                        .iter()
                        .flatten()
                        .map(|e| e.1)
                        .filter(|&d| d >= lower)
                        .collect();
                    candidates.sort_by(f64::total_cmp);
                    candidates.dedup_by(|a, b| a.total_cmp(b).is_eq());
                    let t = bottleneck_threshold(rows, columns, &candidates, &adjacency)
                        .ok_or(PlanError::Infeasible { planner: "min-max" })?;
                    let within: Vec<Vec<(usize, f64)>> = adjacency
                        .into_iter()
                        .map(|list| list.into_iter().filter(|e| e.1 <= t).collect())
                        .collect();
                    return Ok((t, Some(within)));
                }
            }
            None => {
                // Too many pairs to hold: test on the fly, then bisect on values.
                let feasible = |t: f64| {
                    maximum_matching(rows, columns, |r| {
                        (0..columns).filter(move |&c| distance(r, c) <= t)
                    }) == rows
                };
                if feasible(threshold) {
                    let (mut low, mut high) = (threshold / 1.25, threshold);
                    // The bottleneck is a pair distance: stop once no pair lies strictly
                    // between the bounds.
                    loop {
                        let strictly_below = maximum_matching(rows, columns, |r| {
                            (0..columns).filter(move |&c| distance(r, c) < high)
                        }) == rows;
                        if !strictly_below {
                            return Ok((high, None));
                        }
                        let middle = 0.5 * (low + high);
                        if feasible(middle) {
                            // Snap down to the longest pair actually needed at `middle`.
                            high = (0..rows)
                                .flat_map(|r| (0..columns).map(move |c| distance(r, c)))
                                .filter(|&d| d <= middle)
                                .fold(0.0, f64::max);
                        } else {
                            low = middle;
                        }
                    }
                }
            }
        }
        if threshold >= diameter {
            return Err(PlanError::Infeasible { planner: "min-max" });
        }
        threshold = (threshold * 1.25).min(diameter);
    }
}

impl Planner for MinMax {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::MinMax
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        let (threshold, within) = bottleneck(problem, PAIR_BUDGET)?;
        let infeasible = PlanError::Infeasible { planner: "min-max" };
        // Stage 2: least sum of squares among the moves no longer than the threshold. For large
        // problems on the sparse graph of exactly those pairs (every other pair is forbidden, so
        // no certificate is needed); for small ones densely, with the others forbidden.
        let column_of = match within {
            Some(pairs) if problem.rows() >= crate::sparse::SPARSE_FROM_ROWS => {
                let squared: Vec<Vec<(usize, f64)>> = pairs
                    .into_iter()
                    .map(|list| list.into_iter().map(|(c, d)| (c, d * d)).collect())
                    .collect();
                crate::sparse::solve_graph(problem.rows(), problem.columns(), &squared, None)
                    .ok_or(infeasible)?
                    .0
            }
            _ => {
                lsap::solve(problem.rows(), problem.columns(), |r, c| {
                    if problem.distance(r, c) <= threshold {
                        problem.squared_distance(r, c)
                    } else {
                        f64::INFINITY
                    }
                })
                .map_err(|_| infeasible)?
                .column_of
            }
        };
        Ok(Solution {
            column_of,
            ..Solution::default()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use regroup_core::generate::{GenerateOptions, Shape, generate_scenario};

    /// Large problems solve stage 2 on the sparse graph of the pairs within the bottleneck: the
    /// same optimum as the dense solver with every longer pair forbidden.
    #[test]
    fn sparse_second_stage_equals_the_dense_one() {
        let n = crate::sparse::SPARSE_FROM_ROWS + 100;
        let layout = |seed| {
            regroup_core::generate::generate(&GenerateOptions {
                shape: Shape::Random,
                drones: n,
                spacing: 10.0,
                fail_fraction: 0.0,
                seed,
            })
            .unwrap()
        };
        let mut spec = layout(1);
        spec.failure.positions = Some(layout(2).formation.slots);
        let scenario = regroup_core::Scenario::from_spec(spec, "test", "test").unwrap();
        let problem = Problem::new(&scenario, FillPolicy::First);
        let sparse = MinMax.solve(&problem).unwrap().column_of;
        let (threshold, _) = bottleneck(&problem, PAIR_BUDGET).unwrap();
        let dense = lsap::solve(problem.rows(), problem.columns(), |r, c| {
            if problem.distance(r, c) <= threshold {
                problem.squared_distance(r, c)
            } else {
                f64::INFINITY
            }
        })
        .unwrap();
        let squares: f64 = sparse
            .iter()
            .enumerate()
            .map(|(r, &c)| problem.squared_distance(r, c))
            .sum();
        let longest = sparse
            .iter()
            .enumerate()
            .map(|(r, &c)| problem.distance(r, c))
            .fold(0.0, f64::max);
        assert!((squares - dense.total).abs() <= 1e-9 * dense.total);
        assert!(longest <= threshold);
    }

    /// The on-the-fly search (no pair budget) finds the same bottleneck as the sparse one.
    #[test]
    fn dense_fallback_agrees_with_the_sparse_search() {
        let mut cases: Vec<regroup_core::Scenario> = regroup_core::builtins().unwrap();
        for seed in 0..6 {
            for shape in [Shape::Random, Shape::Sphere] {
                cases.push(
                    generate_scenario(&GenerateOptions {
                        shape,
                        drones: 40,
                        spacing: 3.0,
                        fail_fraction: 0.25,
                        seed,
                    })
                    .unwrap(),
                );
            }
        }
        for scenario in &cases {
            for fill in [FillPolicy::First, FillPolicy::Best] {
                let problem = Problem::new(scenario, fill);
                let sparse = bottleneck(&problem, PAIR_BUDGET).unwrap().0;
                let dense = bottleneck(&problem, 0).unwrap().0;
                assert!(
                    sparse.total_cmp(&dense).is_eq(),
                    "{} {fill:?}: {sparse} vs {dense}",
                    scenario.name()
                );
            }
        }
    }
}
