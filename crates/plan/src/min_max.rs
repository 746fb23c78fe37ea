//! min-max: the lexicographic bottleneck assignment. First the smallest possible longest move
//! (D_M, the paper's Eq. 3, the time-optimal objective when all drones fly in parallel), then,
//! among the assignments whose moves all respect it, the smallest sum of squared distances.
//!
//! Stage 1 finds the bottleneck t* without an n x n matrix. No threshold can be below the largest
//! of the survivors' nearest-slot distances (nor, when every slot must be filled, the slots'
//! nearest-survivor distances). From that bound the threshold grows by 25 % until the pairs
//! within it, found with a spatial grid and kept nearest first (so that the pairs within any
//! smaller threshold are a prefix of each row's list), admit a perfect matching (Hopcroft-Karp,
//! each threshold resuming from the last one's matching); t* is then one of the pair distances
//! above the last threshold that failed: bisection on values narrows the window, then a binary
//! search over the pair distances left in it, every matching resuming from the last perfect
//! one. That t* is the least is proven by the failed matching just below it.
//!
//! Stage 2 is the least sum of squares with every pair longer than t* forbidden. When the pairs
//! within t* are few (drones spread over an area: a few neighbours each), on the sparse graph of
//! exactly those pairs. When they are many (survivors that must close ranks over long
//! distances: hundreds of slots within t* of each), on capt's sparse solver with its certificate
//! over all pairs, for the cost d^2 plus a penalty on every pair longer than t*: an assignment
//! without a penalised pair that is optimal for the penalised cost is optimal among those within
//! t* (they cost the same under both). Should the optimum still hold a penalised pair, the
//! penalty grows and the solve is repeated. The solver is told the penalty: its prices must
//! climb by up to that much along whole chains, so its auction starts there (see
//! `sparse::solve_nearest_stepped`). Small problems solve stage 2 densely.
//!
//! Large fill-first problems first try the lower bound itself as the bottleneck (see
//! `solve_with`), with a relative slack of 1e-12 for rounding: there the plan's longest move
//! is the least to that precision (pair distances that exact arithmetic makes equal, such as two
//! chords of a ring of the same span, differ by about 1e-15 of themselves in floating point).

use rayon::prelude::*;
use regroup_core::spatial::{CellGrid, NearestTree};

use crate::Planner;
use crate::error::PlanError;
use crate::lsap;
use crate::matching::maximum_matching;
use crate::matching::maximum_matching_from;
use crate::plan::Solution;
use crate::problem::{FillPolicy, Problem};

/// The min-max planner; it has no parameters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct MinMax;

/// Each row's columns within a threshold, nearest first (ties by column), as `u32`: four bytes
/// a pair. The columns within any smaller threshold are a prefix of each list.
struct NearestFirst<'a, 'p> {
    problem: &'a Problem<'p>,
    lists: Vec<Vec<u32>>,
}

/// A row's columns, as `usize`, with `nth` in O(1) (Hopcroft-Karp's depth-first search resumes
/// a row's list where it left it).
struct Columns<'a>(std::slice::Iter<'a, u32>);

impl Iterator for Columns<'_> {
    type Item = usize;
    fn next(&mut self) -> Option<usize> {
        self.0.next().map(|&c| c as usize)
    }
    fn nth(&mut self, n: usize) -> Option<usize> {
        self.0.nth(n).map(|&c| c as usize)
    }
    fn size_hint(&self) -> (usize, Option<usize>) {
        self.0.size_hint()
    }
}

impl<'a, 'p> NearestFirst<'a, 'p> {
    /// The pairs within `threshold`; `None` when there would be more than `budget` in all, or
    /// more columns than a `u32` counts.
    fn within(problem: &'a Problem<'p>, threshold: f64, budget: usize) -> Option<Self> {
        if problem.columns() > u32::MAX as usize {
            return None;
        }
        // Cells of side `threshold`: every pair within it is in a neighbouring cell.
        let grid = CellGrid::new(&problem.targets, threshold);
        let total = std::sync::atomic::AtomicUsize::new(0);
        let lists = (0..problem.rows())
            .into_par_iter()
            .map(|r| {
                // Once over the budget, the other rows need not be built.
                if total.load(std::sync::atomic::Ordering::Relaxed) > budget {
                    return None;
                }
                let mut near: Vec<(f64, u32)> = Vec::new();
                grid.for_each_near(&problem.starts[r], threshold, |c| {
                    let d = problem.distance(r, c);
                    if d <= threshold {
                        near.push((d, c as u32));
                    }
                });
                let before = total.fetch_add(near.len(), std::sync::atomic::Ordering::Relaxed);
                if before + near.len() > budget {
                    return None;
                }
                near.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
                Some(near.into_iter().map(|e| e.1).collect::<Vec<u32>>())
            })
            .collect::<Option<Vec<_>>>()?;
        Some(NearestFirst { problem, lists })
    }

    /// How many of each row's columns lie within `t`.
    fn limits(&self, t: f64) -> Vec<usize> {
        self.lists
            .par_iter()
            .enumerate()
            .map(|(r, list)| list.partition_point(|&c| self.problem.distance(r, c as usize) <= t))
            .collect()
    }

    /// A maximum matching within the first `limits[row]` columns of each row, resuming from
    /// `initial`: its size and the matching.
    fn matching(&self, limits: &[usize], initial: Option<&[usize]>) -> (usize, Vec<usize>) {
        maximum_matching_from(
            self.problem.rows(),
            self.problem.columns(),
            |r| Columns(self.lists[r][..limits[r]].iter()),
            initial,
        )
    }

    /// The longest pair of a perfect matching.
    fn longest(&self, column_of: &[usize]) -> f64 {
        column_of
            .iter()
            .enumerate()
            .map(|(r, &c)| self.problem.distance(r, c))
            .fold(0.0, f64::max)
    }

    /// The bottleneck, given a perfect matching within these pairs and a value `floor` that
    /// every assignment's longest move exceeds; with a perfect matching within it.
    fn refine(&self, floor: f64, mut perfect: Vec<usize>) -> (f64, Vec<usize>) {
        let rows = self.problem.rows();
        let mut high = self.longest(&perfect);
        let mut low = floor;
        if high <= 0.0 || high <= low {
            // Every survivor on a slot (or nothing to place): nothing to search.
            return (high.max(0.0), perfect);
        }
        // Bisection on values while the window is wide (each step one matching, resumed from the
        // last perfect one, so only the rows whose pair is now too long are augmented again).
        for _ in 0..BISECTIONS {
            if high - low <= 1e-3 * high {
                break;
            }
            let middle = 0.5 * (low + high);
            let (size, matching) = self.matching(&self.limits(middle), Some(&perfect));
            if size == rows {
                perfect = matching;
                high = self.longest(&perfect);
            } else {
                low = middle;
            }
        }
        // Then exactly: t* is the least pair distance in (low, high] with a perfect matching.
        let low_limits = self.limits(low);
        let high_limits = self.limits(high);
        let mut candidates: Vec<f64> = (0..rows)
            .into_par_iter()
            .flat_map_iter(|r| {
                self.lists[r][low_limits[r]..high_limits[r]]
                    .iter()
                    .map(move |&c| self.problem.distance(r, c as usize))
            })
            .collect();
        candidates.par_sort_unstable_by(f64::total_cmp);
        candidates.dedup_by(|a, b| a.total_cmp(b).is_eq());
        if candidates.is_empty() {
            return (high, perfect);
        }
        // candidates[hi] is feasible (`high` is among them: the longest pair of `perfect`);
        // everything below candidates[lo] is not.
        let (mut lo, mut hi) = (0, candidates.len() - 1);
        while lo < hi {
            let middle = lo + (hi - lo) / 2;
            let (size, matching) = self.matching(&self.limits(candidates[middle]), Some(&perfect));
            if size == rows {
                hi = middle;
                perfect = matching;
            } else {
                lo = middle + 1;
            }
        }
        (candidates[hi], perfect)
    }

    /// The pairs within `t`, with their distances, ascending by column (stage 2's sparse graph).
    fn graph_within(&self, t: f64) -> Vec<Vec<(usize, f64)>> {
        let limits = self.limits(t);
        self.lists
            .par_iter()
            .zip(limits)
            .enumerate()
            .map(|(r, (list, limit))| {
                let mut row: Vec<(usize, f64)> = list[..limit]
                    .iter()
                    .map(|&c| (c as usize, self.problem.distance(r, c as usize)))
                    .collect();
                row.sort_unstable_by_key(|e| e.0);
                row
            })
            .collect()
    }
}

/// Bisection steps on values before the exact search over pair distances.
const BISECTIONS: usize = 16;

/// Stage 2 runs on the sparse graph of the pairs within the bottleneck when they average at
/// most this many per row; beyond, on the penalised sparse solver (see the module's docs).
const GRAPH_PAIRS_PER_ROW: usize = 64;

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

/// Most pairs kept in memory for the sparse search (4 bytes each: 1.6 GB); beyond, the search
/// scans pairs on the fly.
const PAIR_BUDGET: usize = 400_000_000;

/// The bottleneck value t*; when the sparse search found it, every pair within it with its
/// distance, by row (if they are few); and the sum of squares of an assignment within t* (an
/// upper bound on stage 2's optimum).
struct Bottleneck {
    threshold: f64,
    within: Option<Vec<Vec<(usize, f64)>>>,
    squares_within: Option<f64>,
}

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

    // Every assignment's longest move exceeds `floor` (the lower bound, then each threshold
    // whose pairs held no perfect matching); `matching` is the largest matching found so far.
    let mut floor = if lower > 0.0 { lower } else { -1.0 };
    let mut matching: Option<Vec<usize>> = None;
    // The first threshold just above the bound: after failures the bound is often the
    // bottleneck itself (the survivor farthest from every slot sets both).
    let mut threshold = (lower * (1.0 + 1e-9)).max(tiny);
    loop {
        match NearestFirst::within(problem, threshold, pair_budget) {
            Some(pairs) => {
                let all: Vec<usize> = pairs.lists.iter().map(Vec::len).collect();
                let (size, found) = pairs.matching(&all, matching.as_deref());
                if size == rows {
                    let (t, perfect) = pairs.refine(floor, found);
                    let count: usize = pairs.limits(t).iter().sum();
                    // Only large problems solve stage 2 on this graph (small ones densely).
                    let within = (rows >= crate::sparse::SPARSE_FROM_ROWS
                        && count <= GRAPH_PAIRS_PER_ROW * rows)
                        .then(|| pairs.graph_within(t));
                    let squares = perfect
                        .iter()
                        .enumerate()
                        .map(|(r, &c)| problem.squared_distance(r, c))
                        .sum();
                    return Ok(Bottleneck {
                        threshold: t,
                        within,
                        squares_within: Some(squares),
                    });
                }
                floor = floor.max(threshold);
                matching = Some(found);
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
                            return Ok(Bottleneck {
                                threshold: high,
                                within: None,
                                squares_within: None,
                            });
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

/// The penalties stage 2 tries, in units of t^2, until one keeps the optimum within t. A small
/// one first: a large one distorts the prices of the coarse start (its problems on a quarter of
/// the drones need longer moves) and costs certificate rounds. Measured (2 cores): on the
/// fill-first grid of 100,000, 0.01 t^2 keeps the optimum within in one solve of 12 s, where
/// t^2 takes 19 s; on the grid of 10,000 with a clustered failure, whose capt plan moves 97 m
/// against a bottleneck of 72 m, 0.01 t^2 and 0.16 t^2 are not enough, 2.56 t^2 is, each solve
/// about 3 s.
const PENALTIES: [f64; 4] = [0.01, 4.0, 64.0, 1024.0];

/// How many of [`PENALTIES`] the bound-first attempt of [`solve_with`] tries.
const BOUND_FIRST_PENALTIES: usize = 2;

/// Stage 2 on capt's sparse solver: the least sum of squares among assignments whose moves are
/// all within `threshold`, as the optimum of `d^2 + penalty` on longer pairs that uses none of
/// them (see the module's docs), for each of `penalties` (x t^2) in turn. `None` if none keeps
/// the optimum within.
fn penalised_squares(
    problem: &Problem<'_>,
    threshold: f64,
    penalties: &[f64],
) -> Option<Vec<usize>> {
    // The certificate's tolerance relative to the largest cost an allowed pair has (t^2), so
    // that neither a large penalty nor the formation's width loosens it.
    let scale = (threshold * threshold).max(1.0);
    for &factor in penalties {
        let penalty = factor * threshold * threshold;
        let cost = |d: f64| {
            if d <= threshold {
                d * d
            } else {
                d * d + penalty
            }
        };
        let solved = crate::sparse::solve_nearest_stepped(
            &problem.starts,
            &problem.targets,
            cost,
            crate::sparse::initial_candidates(problem.rows()),
            1e-9 * scale,
            penalty,
        )
        .ok()?;
        let within = solved
            .column_of
            .iter()
            .enumerate()
            .all(|(r, &c)| problem.distance(r, c) <= threshold);
        if within {
            return Some(solved.column_of);
        }
    }
    None
}

impl Planner for MinMax {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::MinMax
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        solve_with(problem, &Tuning::default())
    }
}

/// Where min-max's paths begin (a parameter so that the tests reach each on small problems).
#[derive(Debug, Clone, Copy)]
struct Tuning {
    /// Pairs kept in memory for stage 1 (see [`PAIR_BUDGET`]).
    pair_budget: usize,
    /// Try the bound first (see [`solve_with`]) when the pairs within it average more than
    /// this many per row.
    bound_first_pairs_per_row: f64,
}

impl Default for Tuning {
    fn default() -> Self {
        Tuning {
            pair_budget: PAIR_BUDGET,
            bound_first_pairs_per_row: BOUND_FIRST_PAIRS_PER_ROW,
        }
    }
}

/// See [`Tuning::bound_first_pairs_per_row`]. At 4 x [`GRAPH_PAIRS_PER_ROW`] the graph of stage
/// 1 costs more to build and match than a stage 2 solve (fill-first grid of 100,000: 17 s
/// against 12 s).
const BOUND_FIRST_PAIRS_PER_ROW: f64 = 256.0;

/// How far above the lower bound, relatively, the bound-first attempt of [`solve_with`] lets
/// moves reach: distances computed in floating point differ by rounding where exact arithmetic
/// would make them equal (on a ring of 30,000 slots the bound was 5,975.356422382558 m and the
/// bottleneck 5,975.356422382573 m, two chords of the same span), and a bound-first solve held
/// to the bound to the last bit failed twice there (11 s) before stage 1 found that 1.5e-11 m
/// more. With the slack the plan's longest move is the least to 1e-12 of itself, about the
/// certificates' own tolerance, and its sum of squares no more than the least among the moves
/// within the exact bottleneck.
const BOUND_SLACK: f64 = 1e-12;

/// Both stages. Large problems whose lower bound holds many pairs first try the bound itself:
/// after failures it is often the bottleneck (the survivor farthest from every slot, or the
/// slot farthest from every survivor, sets both), and a stage 2 solve at the bound (with
/// [`BOUND_SLACK`]) that keeps every move within it proves it: no assignment does better than
/// the bound, and this one reaches it. Only if it does not is stage 1 run.
fn solve_with(problem: &Problem<'_>, tuning: &Tuning) -> Result<Solution, PlanError> {
    if problem.rows() == 0 {
        return Ok(Solution::default());
    }
    let infeasible = PlanError::Infeasible { planner: "min-max" };
    let large = problem.rows() >= crate::sparse::SPARSE_FROM_ROWS;
    let mut tried_at_bound = None;
    // Only when every slot must be filled: there the slot side of the bound is what closing
    // ranks makes tight; with spare slots (fill best) the bound is rarely the bottleneck.
    if large && problem.fill == FillPolicy::First {
        let bound = slackened_bound(problem);
        if pairs_per_row(problem, bound) > tuning.bound_first_pairs_per_row {
            if let Some(column_of) =
                penalised_squares(problem, bound, &PENALTIES[..BOUND_FIRST_PENALTIES])
            {
                return Ok(Solution {
                    column_of,
                    ..Solution::default()
                });
            }
            tried_at_bound = Some(bound);
        }
    }
    let Bottleneck {
        threshold,
        within,
        squares_within,
    } = bottleneck(problem, tuning.pair_budget)?;
    // Stage 2: least sum of squares among the moves no longer than the threshold. For large
    // problems on the sparse graph of exactly those pairs when they are few (every other pair
    // is forbidden, so no certificate is needed), else on the penalised sparse solver; for
    // small ones densely, with the others forbidden.
    let dense = || {
        lsap::solve(problem.rows(), problem.columns(), |r, c| {
            if problem.distance(r, c) <= threshold {
                problem.squared_distance(r, c)
            } else {
                f64::INFINITY
            }
        })
        .map(|a| a.column_of)
        .map_err(|_| infeasible.clone())
    };
    let column_of = match within {
        Some(pairs) if large => {
            let squared: Vec<Vec<(usize, f64)>> = pairs
                .into_iter()
                .map(|list| list.into_iter().map(|(c, d)| (c, d * d)).collect())
                .collect();
            crate::sparse::solve_graph(problem.rows(), problem.columns(), &squared, None)
                .ok_or(infeasible)?
                .0
        }
        None if large => {
            // Penalties already tried at this threshold need not be tried again; and last, one
            // that cannot fail: above the sum of squares of an assignment within t*, which no
            // assignment with a penalised pair can then beat.
            let tried = tried_at_bound.is_some_and(|b: f64| b.total_cmp(&threshold).is_eq());
            let mut penalties = PENALTIES[if tried { BOUND_FIRST_PENALTIES } else { 0 }..].to_vec();
            if let Some(squares) = squares_within {
                let sure = (squares + 1.0) / (threshold * threshold).max(f64::MIN_POSITIVE);
                if penalties.last().is_none_or(|&p| sure > p) {
                    penalties.push(sure * (1.0 + 1e-9));
                }
            }
            match penalised_squares(problem, threshold, &penalties) {
                Some(column_of) => column_of,
                None => dense()?,
            }
        }
        _ => dense()?,
    };
    Ok(Solution {
        column_of,
        ..Solution::default()
    })
}

/// A lower bound on every assignment's longest move, exactly a pair distance: the survivor
/// farthest from its nearest slot must move at least that far (and, when every slot must be
/// filled, some survivor must reach the slot farthest from its nearest survivor). The k-d tree
/// finds which survivor and slot; their nearest distances are then taken over every pair, so
/// that the bound is the same number `Problem::distance` gives.
fn exact_lower_bound(problem: &Problem<'_>) -> f64 {
    let farthest = |distances: Vec<f64>| {
        distances
            .iter()
            .enumerate()
            .fold((0, f64::NEG_INFINITY), |best, (i, &d)| {
                if d > best.1 { (i, d) } else { best }
            })
            .0
    };
    let Ok(rows) = nearest_distances(&problem.starts, &problem.targets) else {
        return 0.0;
    };
    let row = farthest(rows);
    let mut bound = (0..problem.columns())
        .map(|c| problem.distance(row, c))
        .fold(f64::INFINITY, f64::min);
    if problem.fill == FillPolicy::First
        && let Ok(slots) = nearest_distances(&problem.targets, &problem.starts)
    {
        let slot = farthest(slots);
        bound = bound.max(
            (0..problem.rows())
                .map(|r| problem.distance(r, slot))
                .fold(f64::INFINITY, f64::min),
        );
    }
    bound
}

/// The bound the bound-first attempt of [`solve_with`] tries: [`exact_lower_bound`] with
/// [`BOUND_SLACK`].
fn slackened_bound(problem: &Problem<'_>) -> f64 {
    exact_lower_bound(problem) * (1.0 + BOUND_SLACK)
}

/// About how many columns lie within `radius` of a row, on average: counted for up to 64 rows
/// spread over the problem.
fn pairs_per_row(problem: &Problem<'_>, radius: f64) -> f64 {
    let rows = problem.rows();
    if rows == 0 || radius.is_nan() || radius <= 0.0 {
        return 0.0;
    }
    let grid = CellGrid::new(&problem.targets, radius);
    let sample: Vec<usize> = (0..64.min(rows)).map(|i| i * rows / 64.min(rows)).collect();
    let mut count = 0usize;
    for &r in &sample {
        grid.for_each_near(&problem.starts[r], radius, |c| {
            count += usize::from(problem.distance(r, c) <= radius);
        });
    }
    count as f64 / sample.len() as f64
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
        let threshold = bottleneck(&problem, PAIR_BUDGET).unwrap().threshold;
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
                let sparse = bottleneck(&problem, PAIR_BUDGET).unwrap().threshold;
                let dense = bottleneck(&problem, 0).unwrap().threshold;
                assert!(
                    sparse.total_cmp(&dense).is_eq(),
                    "{} {fill:?}: {sparse} vs {dense}",
                    scenario.name()
                );
            }
        }
    }

    /// Fill-first grids whose survivors must close ranks (10 % failed anywhere, or in one
    /// region), large enough for the sparse paths.
    fn closing_ranks(drones: usize, seed: u64, cluster: bool) -> regroup_core::Scenario {
        let mut spec = regroup_core::generate::generate(&GenerateOptions {
            shape: Shape::Grid,
            drones,
            spacing: 4.0,
            fail_fraction: 0.1,
            seed,
        })
        .unwrap();
        if cluster {
            regroup_core::generate::cluster_failures(&mut spec, seed);
        }
        regroup_core::Scenario::from_spec(spec, "test", "test").unwrap()
    }

    /// The dense reference: the on-the-fly bottleneck search (no pairs kept), then every pair
    /// longer than it forbidden in the dense solver. Returns (longest move, sum of squares).
    fn dense_reference(problem: &Problem<'_>) -> (f64, f64) {
        let t = bottleneck(problem, 0).unwrap().threshold;
        let dense = lsap::solve(problem.rows(), problem.columns(), |r, c| {
            if problem.distance(r, c) <= t {
                problem.squared_distance(r, c)
            } else {
                f64::INFINITY
            }
        })
        .unwrap();
        (t, dense.total)
    }

    fn longest_and_squares(problem: &Problem<'_>, column_of: &[usize]) -> (f64, f64) {
        column_of
            .iter()
            .enumerate()
            .fold((0.0, 0.0), |(longest, squares), (r, &c)| {
                (
                    f64::max(longest, problem.distance(r, c)),
                    squares + problem.squared_distance(r, c),
                )
            })
    }

    /// Every path of min-max on formations that must close ranks (far slots: the survivors of
    /// the last rows move across the grid), against the dense reference: the bound tried first
    /// (forced), stage 1 with its pairs kept and stage 2 on the penalised sparse solver, and
    /// stage 2 on the graph of the pairs within the bottleneck.
    #[test]
    fn closing_ranks_every_path_equals_the_dense_reference() {
        let mut bound_first_hits = 0;
        for (drones, seed, cluster) in [(500, 1, false), (700, 2, true), (900, 3, false)] {
            let scenario = closing_ranks(drones, seed, cluster);
            let problem = Problem::new(&scenario, FillPolicy::First);
            assert!(problem.rows() >= crate::sparse::SPARSE_FROM_ROWS);
            let (t, squares) = dense_reference(&problem);
            // The bound never exceeds the bottleneck.
            let bound = exact_lower_bound(&problem);
            assert!(bound <= t, "bound {bound} above the bottleneck {t}");
            bound_first_hits += usize::from(bound.total_cmp(&t).is_eq());

            let forced = Tuning {
                bound_first_pairs_per_row: -1.0,
                ..Tuning::default()
            };
            let never = Tuning {
                bound_first_pairs_per_row: f64::INFINITY,
                ..Tuning::default()
            };
            for tuning in [forced, never] {
                let column_of = solve_with(&problem, &tuning).unwrap().column_of;
                let (longest, got) = longest_and_squares(&problem, &column_of);
                assert!(longest.total_cmp(&t).is_eq(), "{drones}: {longest} vs {t}");
                assert!(
                    (got - squares).abs() <= 1e-9 * squares,
                    "{drones}: {got} vs {squares}"
                );
            }
            // Stage 1's kept pairs give the dense search's bottleneck.
            let Bottleneck {
                threshold: sparse_t,
                within,
                squares_within,
            } = bottleneck(&problem, PAIR_BUDGET).unwrap();
            assert!(sparse_t.total_cmp(&t).is_eq());
            // Stage 2 both ways: the penalised sparse solver and the graph within t.
            let penalised = penalised_squares(&problem, t, &PENALTIES).unwrap();
            let (longest, got) = longest_and_squares(&problem, &penalised);
            assert!(longest <= t && (got - squares).abs() <= 1e-9 * squares);
            // The last resort alone: a penalty above a within-t* assignment's sum of squares.
            let sure = (squares_within.unwrap() + 1.0) / (t * t);
            let penalised = penalised_squares(&problem, t, &[sure]).unwrap();
            let (longest, got) = longest_and_squares(&problem, &penalised);
            assert!(longest <= t && (got - squares).abs() <= 1e-9 * squares);
            let squared: Vec<Vec<(usize, f64)>> = within
                .unwrap()
                .into_iter()
                .map(|list| list.into_iter().map(|(c, d)| (c, d * d)).collect())
                .collect();
            let graph =
                crate::sparse::solve_graph(problem.rows(), problem.columns(), &squared, None)
                    .unwrap()
                    .0;
            let (longest, got) = longest_and_squares(&problem, &graph);
            assert!(longest <= t && (got - squares).abs() <= 1e-9 * squares);
        }
        // Closing ranks, the bound is the bottleneck (the path that makes 100,000 fast).
        assert!(bound_first_hits >= 2, "{bound_first_hits} of 3");
    }

    /// A formation whose bound is far below its bottleneck: 500 slots 4 m apart, the last 50 of
    /// them 1 km away; 475 drones on the near slots, 25 of them 2 m off, and 25 on far slots.
    /// Every drone and slot has a neighbour within a few metres, yet 25 drones must cross the
    /// kilometre:
    /// trying the bound first must fall through to stage 1 and still give the dense reference
    /// (both fill policies; with spare slots the bound is not tried, see `solve_with`).
    #[test]
    fn a_bound_below_the_bottleneck_falls_through() {
        let mut spec = regroup_core::generate::generate(&GenerateOptions {
            shape: Shape::Grid,
            drones: 500,
            spacing: 4.0,
            fail_fraction: 0.0,
            seed: 1,
        })
        .unwrap();
        for slot in &mut spec.formation.slots[450..] {
            slot[0] += 1000.0;
        }
        let slots = spec.formation.slots.clone();
        let mut positions: Vec<Vec<f64>> = slots[..475].to_vec();
        positions.extend(slots[..25].iter().map(|p| {
            let mut q = p.clone();
            q[1] += 2.0;
            q
        }));
        spec.failure.positions = Some(positions);
        spec.failure.failed = vec![500];
        let scenario = regroup_core::Scenario::from_spec(spec, "test", "test").unwrap();
        for fill in [FillPolicy::First, FillPolicy::Best] {
            let problem = Problem::new(&scenario, fill);
            let (t, squares) = dense_reference(&problem);
            let bound = exact_lower_bound(&problem);
            assert!(
                bound < 10.0 && t > 900.0,
                "{fill:?}: bound {bound}, bottleneck {t}"
            );
            let forced = Tuning {
                bound_first_pairs_per_row: -1.0,
                ..Tuning::default()
            };
            let column_of = solve_with(&problem, &forced).unwrap().column_of;
            let (longest, got) = longest_and_squares(&problem, &column_of);
            assert!(longest.total_cmp(&t).is_eq(), "{fill:?}: {longest} vs {t}");
            assert!(
                (got - squares).abs() <= 1e-9 * squares,
                "{fill:?}: {got} vs {squares}"
            );
        }
    }

    /// Rounding twins: on a ring of 600 slots (10 % failed, fill-first) the lower bound and the
    /// bottleneck are two chords of the same span that differ in the last bits (119.50767429026975
    /// and ...996 m). Held to the bound exactly, no assignment exists; with [`BOUND_SLACK`] the
    /// bound-first solve finds one, within 1e-12 of the bottleneck and with no larger a sum of
    /// squares than the least within the bottleneck itself.
    #[test]
    fn the_bound_first_solve_takes_rounding_twins() {
        let scenario = generate_scenario(&GenerateOptions {
            shape: Shape::Ring,
            drones: 600,
            spacing: 4.0,
            fail_fraction: 0.1,
            seed: 0,
        })
        .unwrap();
        let problem = Problem::new(&scenario, FillPolicy::First);
        assert!(problem.rows() >= crate::sparse::SPARSE_FROM_ROWS);
        let (t, squares) = dense_reference(&problem);
        let bound = exact_lower_bound(&problem);
        assert!(bound < t && t <= bound * (1.0 + BOUND_SLACK), "{bound} {t}");
        assert!(penalised_squares(&problem, bound, &PENALTIES).is_none());
        let first = &PENALTIES[..BOUND_FIRST_PENALTIES];
        assert!(penalised_squares(&problem, slackened_bound(&problem), first).is_some());

        let forced = Tuning {
            bound_first_pairs_per_row: -1.0,
            ..Tuning::default()
        };
        let column_of = solve_with(&problem, &forced).unwrap().column_of;
        let (longest, got) = longest_and_squares(&problem, &column_of);
        let allowed = slackened_bound(&problem);
        assert!(t <= longest && longest <= allowed, "{longest} vs {t}");
        assert!(got <= squares * (1.0 + 1e-9), "{got} vs {squares}");
        // And it is the least sum of squares within the slackened bound (the dense reference).
        let within = lsap::solve(problem.rows(), problem.columns(), |r, c| {
            if problem.distance(r, c) <= allowed {
                problem.squared_distance(r, c)
            } else {
                f64::INFINITY
            }
        })
        .unwrap();
        assert!((got - within.total).abs() <= 1e-9 * within.total);
    }

    /// The same plan with one thread as with two (stage 1's pairs and matchings, the
    /// penalised solve), on a grid that takes the bound-first path.
    #[test]
    fn one_thread_and_two_give_the_same_plan() {
        let scenario = closing_ranks(3_000, 4, false);
        let problem = Problem::new(&scenario, FillPolicy::First);
        let run = |threads: usize, tuning: Tuning| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| solve_with(&problem, &tuning).unwrap().column_of)
        };
        for tuning in [
            Tuning {
                bound_first_pairs_per_row: -1.0,
                ..Tuning::default()
            },
            Tuning {
                bound_first_pairs_per_row: f64::INFINITY,
                ..Tuning::default()
            },
        ] {
            assert_eq!(run(1, tuning), run(2, tuning));
        }
    }

    /// No survivor to place (a replan after every drone failed): an empty plan, whatever the
    /// fill policy, not a panic.
    #[test]
    fn no_survivors_give_an_empty_plan() {
        let scenario = closing_ranks(500, 9, false);
        for fill in [FillPolicy::First, FillPolicy::Best] {
            let mut problem = Problem::new(&scenario, fill);
            problem.drones.clear();
            problem.starts.clear();
            if fill == FillPolicy::First {
                problem.slots.clear();
                problem.targets.clear();
            }
            assert!(
                solve_with(&problem, &Tuning::default())
                    .unwrap()
                    .column_of
                    .is_empty()
            );
        }
    }
}
