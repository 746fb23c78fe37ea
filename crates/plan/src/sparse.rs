//! The assignment problem for large swarms, on a sparse graph, with a certificate of optimality
//! over all pairs.
//!
//! When costs grow with distance (a distance, or its square), a drone's slot in an optimal
//! assignment is almost always among its nearest few. So: (1) take each row's `k` nearest columns
//! (a k-d tree: `regroup_core::spatial`) as candidate pairs; (2) solve on those by shortest augmenting paths, a
//! Dijkstra with a binary heap per row, touching only the columns it reaches; (3) certify: the
//! final dual prices `u`, `v` prove the assignment optimal over *all* pairs if every reduced cost
//! `c(i, j) - u_i - v_j` is non-negative. A k-d tree over the slots that keeps the largest price
//! of each region finds, for each row, every pair below `-tolerance` without visiting the
//! regions that cannot hold one (`cost(box distance) - max price` is already too high); the most
//! violated such pairs (at most 8 per row and round) are added to the candidates and the problem
//! solved again, until none is left. (4) When a row cannot be matched within its candidates, `k`
//! doubles.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

use rayon::prelude::*;
use regroup_core::Point;
use regroup_core::spatial::NearestTree;

use crate::price_tree::PriceTree;

const NONE: usize = usize::MAX;

/// A sparse solution and its certificate.
#[derive(Debug, Clone)]
pub struct SparseAssignment {
    /// `column_of[row]`.
    pub column_of: Vec<usize>,
    /// The sum of the assigned costs.
    pub total: f64,
    /// Row prices.
    pub row_price: Vec<f64>,
    /// Column prices (non-positive; 0 on unassigned columns).
    pub column_price: Vec<f64>,
    /// Candidate pairs per row in the last round.
    pub candidates_per_row: usize,
    /// Rounds of solving (1 when the first candidate set sufficed).
    pub rounds: usize,
    /// The most negative reduced cost among the pairs the certificate examined, at most 0 (every
    /// pair it skipped has at least `-tolerance`); at least `-tolerance` once certified.
    pub worst_reduced_cost: f64,
    /// How often a certificate round found more violating pairs for a row than it adds at once
    /// (8, the most violated), summed over rounds and rows.
    pub capped_rows: usize,
}

/// A heap entry ordered by distance, then column (so ties pop deterministically).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Entry(f64, usize);

impl Eq for Entry {}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

/// A matching with its row and column prices.
pub(crate) type Warm = (Vec<usize>, Vec<f64>, Vec<f64>);

/// Shortest augmenting paths on the candidate graph `adjacency[row] = [(column, cost)]`.
/// `None` when some row cannot be matched within its candidates.
///
/// `warm` resumes from an earlier round's matching and prices on a graph that has since gained
/// pairs (square problems only): each row's price is lowered until all its pairs have
/// non-negative reduced cost again, rows whose matched pair is then no longer tight are
/// unmatched, and only those are augmented again. Column prices stay, so the invariants of the
/// method hold.
pub(crate) fn solve_graph(
    rows: usize,
    columns: usize,
    adjacency: &[Vec<(usize, f64)>],
    warm: Option<Warm>,
) -> Option<Warm> {
    let (mut column_of, mut u, v) =
        warm.unwrap_or_else(|| (vec![NONE; rows], vec![0.0; rows], vec![0.0; columns]));
    let mut v = v;
    let mut row_of = vec![NONE; columns];
    for (r, &c) in column_of.iter().enumerate() {
        if c != NONE {
            row_of[c] = r;
        }
    }
    for r in 0..rows {
        let lowest = adjacency[r]
            .iter()
            .map(|&(c, cost)| cost - v[c])
            .fold(f64::INFINITY, f64::min);
        if lowest < u[r] {
            u[r] = lowest;
            let c = column_of[r];
            if c != NONE {
                let matched_cost = adjacency[r]
                    .iter()
                    .find(|e| e.0 == c)
                    .map_or(f64::INFINITY, |e| e.1);
                if matched_cost - u[r] - v[c] > 0.0 {
                    column_of[r] = NONE;
                    row_of[c] = NONE;
                }
            }
        }
    }
    let mut distance = vec![f64::INFINITY; columns];
    let mut path_row = vec![NONE; columns];
    let mut scanned = vec![false; columns];
    let mut touched: Vec<usize> = Vec::new();
    let mut scanned_columns: Vec<usize> = Vec::new();
    let mut scanned_rows: Vec<usize> = Vec::new();
    let mut heap: BinaryHeap<Reverse<Entry>> = BinaryHeap::new();

    for start in 0..rows {
        if column_of[start] != NONE {
            continue;
        }
        for &c in &touched {
            distance[c] = f64::INFINITY;
            path_row[c] = NONE;
            scanned[c] = false;
        }
        touched.clear();
        scanned_columns.clear();
        scanned_rows.clear();
        heap.clear();

        let mut row = start;
        let mut shortest = 0.0_f64;
        let sink = loop {
            scanned_rows.push(row);
            for &(c, cost) in &adjacency[row] {
                if scanned[c] {
                    continue;
                }
                let reduced = shortest + cost - u[row] - v[c];
                if reduced < distance[c] {
                    if distance[c].is_infinite() {
                        touched.push(c);
                    }
                    distance[c] = reduced;
                    path_row[c] = row;
                    heap.push(Reverse(Entry(reduced, c)));
                }
            }
            // The closest column not yet scanned (stale heap entries are skipped).
            let column = loop {
                let Reverse(Entry(d, c)) = heap.pop()?;
                #[allow(clippy::float_cmp)] // the entry is current iff it is the stored value
                let current = !scanned[c] && d == distance[c];
                if current {
                    break c;
                }
            };
            shortest = distance[column];
            scanned[column] = true;
            scanned_columns.push(column);
            if row_of[column] == NONE {
                break column;
            }
            row = row_of[column];
        };

        u[start] += shortest;
        for &r in &scanned_rows[1..] {
            u[r] += shortest - distance[column_of[r]];
        }
        for &c in &scanned_columns {
            v[c] -= shortest - distance[c];
        }
        let mut column = sink;
        loop {
            let r = path_row[column];
            row_of[column] = r;
            let previous = std::mem::replace(&mut column_of[r], column);
            if r == start {
                break;
            }
            column = previous;
        }
    }
    Some((column_of, u, v))
}

/// Why the sparse solver found no assignment.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SparseError {
    /// The k-d tree of slots could not be built.
    #[error(transparent)]
    KdTree(regroup_core::spatial::TreeError),
    /// Even with every pair as a candidate, no assignment covers every row.
    #[error("no complete assignment exists")]
    NoCompleteAssignment,
}

/// Solves the assignment of `starts` (rows) to `targets` (columns, at least as many) with cost
/// `cost_of(distance)`, which must grow with the distance, starting from `k` candidates per
/// row. Optimal over all pairs, as certified by the dual prices (to `tolerance`).
pub fn solve_nearest(
    starts: &[Point],
    targets: &[Point],
    cost_of: impl Fn(f64) -> f64 + Sync,
    k: usize,
    tolerance: f64,
) -> Result<SparseAssignment, SparseError> {
    let (rows, columns) = (starts.len(), targets.len());
    assert!(rows <= columns, "more rows than columns");
    if rows == 0 {
        return Ok(SparseAssignment {
            column_of: vec![],
            total: 0.0,
            row_price: vec![],
            column_price: vec![0.0; columns],
            candidates_per_row: 0,
            rounds: 0,
            worst_reduced_cost: 0.0,
            capped_rows: 0,
        });
    }
    let tree = NearestTree::new(targets).map_err(SparseError::KdTree)?;
    let cost = |r: usize, c: usize| cost_of((targets[c] - starts[r]).norm());
    let mut prices = PriceTree::new(targets);

    let mut k = k.clamp(1, columns);
    let nearest = |k: usize| -> Vec<Vec<(usize, f64)>> {
        let nonzero = std::num::NonZero::new(k).expect("k >= 1");
        (0..rows)
            .into_par_iter()
            .map(|r| {
                tree.nearest_n(&starts[r], nonzero)
                    .into_iter()
                    .map(|c| (c, cost(r, c)))
                    .collect()
            })
            .collect()
    };
    // Each row's k nearest, then the pairs the certificate adds.
    let mut adjacency = nearest(k);
    let mut rounds = 0;
    let mut capped_rows = 0;
    let mut warm = None;
    loop {
        rounds += 1;
        let Some((column_of, u, v)) = solve_graph(rows, columns, &adjacency, warm.take()) else {
            if k == columns {
                return Err(SparseError::NoCompleteAssignment);
            }
            // Only before the first certificate: once a round is solved, later graphs only
            // gain pairs. (Were certificate pairs dropped here, it would find them again.)
            k = (2 * k).min(columns);
            adjacency = nearest(k);
            continue;
        };

        // The certificate over all pairs: a search of the column tree bounded by the prices
        // near each row (see `price_tree`). Candidates' own reduced costs are non-negative by
        // construction, so every pair it finds below -tolerance is a new one.
        prices.set_prices(&v);
        let found: Vec<(f64, bool, Vec<usize>)> = (0..rows)
            .into_par_iter()
            .map(|r| {
                let mut violating: Vec<(f64, usize)> = Vec::new();
                let smallest = prices.below(starts[r], u[r], -tolerance, &cost_of, |c, reduced| {
                    if !adjacency[r].iter().any(|e| e.0 == c) {
                        violating.push((reduced, c));
                    }
                });
                // Only the most violated pairs of each row enter the graph: early prices can
                // leave hundreds per row below zero (linear costs on uniform points), and
                // the next round's prices clear most of them anyway. The certificate is
                // unchanged: the loop ends only when no pair at all is below -tolerance.
                let capped = violating.len() > ADDED_PER_ROW;
                if capped {
                    violating.select_nth_unstable_by(ADDED_PER_ROW, |a, b| {
                        a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
                    });
                    violating.truncate(ADDED_PER_ROW);
                }
                violating.sort_unstable_by_key(|&(_, c)| c);
                let columns: Vec<usize> = violating.into_iter().map(|(_, c)| c).collect();
                (smallest, capped, columns)
            })
            .collect();
        let mut worst = 0.0_f64;
        let mut violated = false;
        for (r, (smallest, capped, violating)) in found.into_iter().enumerate() {
            worst = worst.min(smallest);
            capped_rows += usize::from(capped);
            violated |= !violating.is_empty();
            adjacency[r].extend(violating.into_iter().map(|c| (c, cost(r, c))));
        }
        if violated {
            // Square problems resume from this round's prices and matching (see `solve_graph`).
            if rows == columns {
                warm = Some((column_of, u, v));
            }
        } else {
            let total = column_of.iter().enumerate().map(|(r, &c)| cost(r, c)).sum();
            return Ok(SparseAssignment {
                column_of,
                total,
                row_price: u,
                column_price: v,
                candidates_per_row: k,
                rounds,
                worst_reduced_cost: worst,
                capped_rows,
            });
        }
    }
}

/// Most pairs one certificate round adds to a row's candidates (the most violated ones).
const ADDED_PER_ROW: usize = 8;

/// Problems with at least this many survivors are solved on the sparse graph; smaller ones by
/// the dense solver, which is faster there (measured on random and jittered-grid instances of
/// 50 to 5,000 drones: the two meet between 200 and 500).
pub const SPARSE_FROM_ROWS: usize = 400;

/// Candidates per row to start from, by the number of rows. On small problems more candidates
/// cost little and save certificate rounds where the layouts differ (uniform random points: 32
/// nearest take 40 % less time than 8 at 1,000 drones); on large near-regular ones (jittered
/// grids of 100,000) every extra candidate costs search time and 8 are the fastest.
fn initial_candidates(rows: usize) -> usize {
    if rows < 20_000 { 32 } else { 8 }
}

/// The optimal assignment of `problem` for the cost `cost_of(distance)` (a distance, or its
/// square): dense for small problems, sparse with its certificate for large ones.
pub fn assign_by_distance(
    problem: &crate::Problem<'_>,
    cost_of: impl Fn(f64) -> f64 + Sync,
    planner: &'static str,
) -> Result<Vec<usize>, crate::PlanError> {
    if problem.rows() < SPARSE_FROM_ROWS {
        return crate::lsap::solve(problem.rows(), problem.columns(), |r, c| {
            cost_of(problem.distance(r, c))
        })
        .map(|a| a.column_of)
        .map_err(|_| crate::PlanError::Infeasible { planner });
    }
    // Reduced costs are certified to a tolerance relative to the costs' scale.
    let scale = problem
        .starts
        .iter()
        .zip(&problem.targets)
        .map(|(a, b)| cost_of((a - b).norm()))
        .fold(1.0, f64::max);
    solve_nearest(
        &problem.starts,
        &problem.targets,
        cost_of,
        initial_candidates(problem.rows()),
        1e-9 * scale,
    )
    .map(|a| a.column_of)
    .map_err(|e| match e {
        SparseError::NoCompleteAssignment => crate::PlanError::Infeasible { planner },
        SparseError::KdTree(_) => crate::PlanError::Numerical {
            planner,
            reason: e.to_string(),
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_points::scatter;

    #[test]
    fn sparse_equals_dense_and_is_certified() {
        let (mut pairs_added, mut capped) = (false, false);
        for (seed, n, m, k) in [
            (1, 200, 200, 4),
            (2, 300, 300, 2),
            (3, 150, 230, 3),
            (4, 100, 100, 1),
            // Uniform points, linear costs, 2 candidates: the first prices leave dozens of
            // violating pairs on many rows, of which only the most violated are added.
            (5, 1500, 1500, 2),
        ] {
            let starts = scatter(n, 100.0, 0.0, seed);
            let targets = scatter(m, 100.0, 0.0, seed + 100);
            for squared in [false, true] {
                let cost_of = |d: f64| if squared { d * d } else { d };
                let sparse = solve_nearest(&starts, &targets, cost_of, k, 1e-9).unwrap();
                let dense =
                    crate::lsap::solve(n, m, |r, c| cost_of((targets[c] - starts[r]).norm()))
                        .unwrap();
                assert!(
                    (sparse.total - dense.total).abs() <= 1e-9 * dense.total,
                    "seed {seed} squared {squared}: {} vs {}",
                    sparse.total,
                    dense.total
                );
                assert!(sparse.worst_reduced_cost >= -1e-9);
                // The certificate, checked by brute force over every pair: dual feasibility,
                // tight matched pairs, non-positive column prices, zero on unused columns.
                let (u, v) = (&sparse.row_price, &sparse.column_price);
                for r in 0..n {
                    for c in 0..m {
                        let reduced = cost_of((targets[c] - starts[r]).norm()) - u[r] - v[c];
                        assert!(reduced >= -1e-9, "seed {seed}: pair {r}, {c}: {reduced}");
                        if sparse.column_of[r] == c {
                            assert!(reduced.abs() <= 1e-9);
                        }
                    }
                }
                for (c, &price) in v.iter().enumerate() {
                    assert!(price <= 0.0);
                    if !sparse.column_of.contains(&c) {
                        assert!(price.abs() <= 0.0, "unused column {c} has price {price}");
                    }
                }
                let doublings = (sparse.candidates_per_row / k).trailing_zeros() as usize;
                pairs_added |= sparse.rounds > 1 + doublings;
                capped |= sparse.capped_rows > 0;
                let mut used = sparse.column_of.clone();
                used.sort_unstable();
                used.dedup();
                assert_eq!(used.len(), n);
            }
        }
        // Some case needed pairs from the certificate (more rounds at the same k), and some
        // round found more for a row than it adds at once.
        assert!(pairs_added && capped);
    }

    #[test]
    fn a_far_translation_needs_more_rounds_but_stays_exact() {
        // Every drone must shift: the nearest slots of the first rows are all taken.
        let starts: Vec<Point> = (0..60).map(|i| Point::new(i as f64, 0.0, 10.0)).collect();
        let targets: Vec<Point> = (0..60)
            .map(|i| Point::new(i as f64 + 30.5, 0.0, 10.0))
            .collect();
        let sparse = solve_nearest(&starts, &targets, |d| d * d, 2, 1e-9).unwrap();
        let dense =
            crate::lsap::solve(60, 60, |r, c| (targets[c] - starts[r]).norm_squared()).unwrap();
        assert!((sparse.total - dense.total).abs() <= 1e-9 * dense.total);
    }
}
