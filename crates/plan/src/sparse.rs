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
//! solved again, until none is left. (4) When a row cannot be matched within its candidates,
//! the survivors must close ranks over distances (fill-first after failures: whole regions
//! shift), and more nearest candidates would only grow the graph: the solve restarts from the
//! prices of a coarser problem (one in four rows and columns, solved the same way, so
//! recursively), whose candidates per row are the columns of least reduced cost under those
//! prices; only problems where that cannot be done double `k`.
//!
//! For the distance itself (min-total) a survivor sitting on a target slot may stay
//! ([`solve_metric`]), so only the displaced survivors and the free slots are solved, and the
//! certificate is rebuilt over every pair.

use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;
use std::sync::atomic::{AtomicBool, Ordering as AtomicOrdering};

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
    /// Column prices. For rectangular problems non-positive and 0 on unassigned columns (what
    /// optimality needs there); square problems may have any sign.
    pub column_price: Vec<f64>,
    /// Candidate pairs per row in the last round.
    pub candidates_per_row: usize,
    /// Rounds of solving (1 when the first candidate set sufficed).
    pub rounds: usize,
    /// The most negative reduced cost among the pairs the certificate examined, at most 0 (every
    /// pair it skipped has at least `-tolerance`); at least `-tolerance` once certified.
    pub worst_reduced_cost: f64,
    /// How often a certificate round found more violating pairs for a row than it adds at once
    /// (the most violated: 8, twice as many each time the row had more), summed over rounds and
    /// rows.
    pub capped_rows: usize,
    /// Whether the solve restarted from a coarser problem's prices (see `coarse_start`).
    pub coarse_start: bool,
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
    let mut row_of = rows_of(&column_of, columns);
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
    solve_nearest_from(starts, targets, cost_of, k, tolerance, Start::default())
}

/// [`solve_nearest`] for a cost that jumps by `step` where it crosses a distance (min-max's
/// penalised stage 2: d^2 within a threshold, d^2 + `step` beyond). The optimal prices then
/// differ from those of the cost without the jump by up to `step` along whole displacement
/// chains, and an auction that starts at the costs' own scale spends its bids climbing there:
/// its first epsilon is [`AUCTION_STEP_FRACTION`] of `step` instead (when that is more), and its
/// bids are bounded by [`AUCTION_STEPPED_BIDS_PER_ROW`]. The result is the same optimum,
/// certified the same way.
pub(crate) fn solve_nearest_stepped(
    starts: &[Point],
    targets: &[Point],
    cost_of: impl Fn(f64) -> f64 + Sync,
    k: usize,
    tolerance: f64,
    step: f64,
) -> Result<SparseAssignment, SparseError> {
    let start = Start {
        auction_floor: AUCTION_STEP_FRACTION * step.max(0.0),
        ..Start::default()
    };
    solve_nearest_from(starts, targets, cost_of, k, tolerance, start)
}

/// How [`solve_nearest_from`] starts its solves: parameters so that the tests reach each path
/// on small problems, and so that a cost with a jump can say how large it is.
#[derive(Debug, Clone, Copy)]
struct Start {
    /// Square problems of at least this many rows start from a coarser one's prices
    /// ([`MULTISCALE_FROM_ROWS`] outside the tests).
    multiscale_from: usize,
    /// The auction's first epsilon is at least this (the costs' unit; 0: the auction's own
    /// choice, see [`auction_epsilons`]).
    auction_floor: f64,
    /// The coarse start's first search of priced candidates looks [`PRICED_LOOKAHEAD`] times
    /// as far at once, as later searches do when the first count fell far short: for problems
    /// where it always does. Min-total's reduced problems (linear costs, the displaced
    /// survivors and the open slots): on the 30 %-failed grid of 100,000 the 24 candidates
    /// left 6,406 of 20,965 rows unmatched, and that search took 2.2 s against 2.6 s for the
    /// 192 searched next.
    search_ahead: bool,
}

impl Default for Start {
    fn default() -> Self {
        Start {
            multiscale_from: MULTISCALE_FROM_ROWS,
            auction_floor: 0.0,
            search_ahead: false,
        }
    }
}

impl Start {
    /// Only the coarse start's threshold changed (the tests' small problems).
    #[cfg(test)]
    fn multiscale_from(multiscale_from: usize) -> Self {
        Start {
            multiscale_from,
            ..Start::default()
        }
    }
}

/// [`solve_nearest`], started as `start` says.
fn solve_nearest_from(
    starts: &[Point],
    targets: &[Point],
    cost_of: impl Fn(f64) -> f64 + Sync,
    k: usize,
    tolerance: f64,
    start: Start,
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
            coarse_start: false,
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
    // Each row's k nearest, then the pairs the certificate adds; large square problems whose k
    // nearest hold no complete matching restart from the prices of a coarser problem.
    // Set when the k nearest do not hold a complete matching (below).
    let mut coarse_prices: Option<Vec<f64>> = None;
    let mut coarse_tried = false;
    let mut priced = PRICED_CANDIDATES;
    // Each row's least columns under the coarse prices: more than `priced` once the first count
    // fell short (see `PRICED_LOOKAHEAD`), none once a graph holds a complete matching.
    let mut lists = PricedLists::default();
    // The candidates from the coarse prices (see `priced_candidates`), with the k nearest as
    // well, so that the graph is a superset of the plain start's; and the greedy start on it.
    let first_k = k;
    let priced_start = |priced: usize, lists: &mut PricedLists, v: &[f64]| {
        if priced > lists.stride {
            // Far short (see `PRICED_LOOKAHEAD`): several doublings' worth at once; from the
            // first search where the caller knows it will be (`Start::search_ahead`).
            let first = lists.stride == 0;
            let far_short = if first {
                start.search_ahead
            } else {
                lists.unmatched * PRICED_FAR_SHORT > rows
            };
            let ahead = if far_short { PRICED_LOOKAHEAD } else { 1 };
            let base = if first { priced } else { lists.stride };
            // (Not `clamp`: it panics where `priced` exceeds `columns`, and only the list
            // length is bounded by the columns.)
            let count = (ahead * base).max(priced).min(columns);
            let fallen_short = std::mem::take(&mut lists.matching);
            *lists = priced_lists(starts, targets, v, count, &cost_of);
            lists.matching = fallen_short;
        }
        let mut adjacency = priced_candidates(starts, targets, lists, priced, first_k, &cost_of);
        for (row, near) in adjacency.iter_mut().zip(nearest(first_k)) {
            for (c, cost) in near {
                if !row.iter().any(|e| e.0 == c) {
                    row.push((c, cost));
                }
            }
        }
        // The auction needs a complete matching to exist on the graph (else it bids until its
        // budget is spent), and so does the solve: Hopcroft-Karp decides whether the auction's
        // result is kept. It starts from the maximum matching of the graph that fell short,
        // when there was one (this graph holds it: its lists are the longer prefixes): on the
        // sphere of 100,000, 29 rows short of complete, where the greedy start left thousands
        // to augment along long paths (2.9-3.3 s with the greedy start, 1.0 s from the
        // matching of 24).
        //
        // Both are single-threaded and take long on long chains (the fill-first grid of
        // 1,000,000, at 900,000 rows: Hopcroft-Karp 80 s, the row reduction and auction 168 s),
        // so the row reduction and auction run beside the matching, on the other thread, and
        // are kept only if the matching is complete; if it is not, the auction is told to stop
        // (within `AUCTION_STOP_CHECK` bids) and gives nothing. Which one finishes first changes
        // nothing but the time: the auction is the same whenever it is kept, and with one
        // thread it runs second (and stops at once where the matching fell short).
        let greedy = greedy_tight_matching(&adjacency, v, columns);
        let initial = if lists.matching.is_empty() {
            &greedy
        } else {
            &lists.matching
        };
        let incomplete = AtomicBool::new(false);
        let ((matched, matching), auctioned) = rayon::join(
            || {
                let found = crate::matching::maximum_matching_from(
                    rows,
                    columns,
                    |r| adjacency[r].iter().map(|e| e.0),
                    Some(initial),
                );
                if found.0 < rows {
                    incomplete.store(true, AtomicOrdering::Relaxed);
                }
                found
            },
            || {
                if incomplete.load(AtomicOrdering::Relaxed) {
                    return None;
                }
                let reduced =
                    augmenting_row_reduction(&adjacency, greedy.clone(), v.to_vec(), columns);
                auction_start(
                    &adjacency,
                    reduced,
                    columns,
                    start.auction_floor,
                    &incomplete,
                )
            },
        );
        if matched == rows {
            // No other count will be asked for: the memory goes back before the solve.
            *lists = PricedLists::default();
        } else {
            lists.unmatched = rows - matched;
            lists.matching = matching;
        }
        // (When the matching is complete the flag was never set, so the auction ran to its end.)
        let warm = if matched == rows { auctioned } else { None };
        (adjacency, warm)
    };
    let (mut adjacency, mut warm) = (nearest(k), None);
    // How often each row's share of a round's pairs has doubled (see `ADDED_DOUBLINGS`).
    let mut doublings = vec![0_u8; rows];
    let mut rounds = 0;
    // Rounds since the graph was last built from coarse prices.
    let mut rounds_since_start = 0;
    let mut capped_rows = 0;
    loop {
        rounds += 1;
        // A coarse start whose graph holds no complete matching comes without a warm start.
        let solved = if coarse_prices.is_some() && rounds_since_start == 0 && warm.is_none() {
            None
        } else {
            solve_graph(rows, columns, &adjacency, warm.take())
        };
        rounds_since_start += 1;
        let Some((column_of, u, v)) = solved else {
            // Only before the first certificate (see below). The k nearest hold no complete
            // matching: the survivors must close ranks over distances (see `coarse_start`), and
            // more nearest ones would only grow the graph. So, once, the coarse start; then
            // more priced candidates, keeping the prices; and without coarse prices (a
            // non-square or small problem), or once they reach every column, more nearest ones.
            if !coarse_tried {
                coarse_tried = true;
                coarse_prices = coarse_start(starts, targets, &cost_of, tolerance, start);
                if let Some(v) = &coarse_prices {
                    (adjacency, warm) = priced_start(priced, &mut lists, v);
                    rounds_since_start = 0;
                    continue;
                }
            }
            if let Some(v) = &coarse_prices
                && priced < columns
            {
                priced = (2 * priced).min(columns);
                // The graph that fell short goes first (the new one is built anew).
                drop(std::mem::take(&mut adjacency));
                (adjacency, warm) = priced_start(priced, &mut lists, v);
                rounds_since_start = 0;
                continue;
            }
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
                let most = ADDED_PER_ROW << doublings[r];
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
                // A row capped round after round doubles its share each time (see
                // `ADDED_DOUBLINGS`).
                let capped = violating.len() > most;
                if capped {
                    violating.select_nth_unstable_by(most, |a, b| {
                        a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
                    });
                    violating.truncate(most);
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
            if capped {
                doublings[r] = (doublings[r] + 1).min(ADDED_DOUBLINGS);
            }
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
                candidates_per_row: if coarse_prices.is_some() {
                    priced + first_k
                } else {
                    k
                },
                rounds,
                worst_reduced_cost: worst,
                capped_rows,
                coarse_start: coarse_prices.is_some(),
            });
        }
    }
}

/// Square problems with at least this many rows start from a coarser problem's prices (when
/// their nearest candidates hold no complete matching), as small as the sparse solver goes
/// ([`SPARSE_FROM_ROWS`]): with 2,000 the fill-first ring and clustered grid of 2,000 slots took
/// 1.4 s and 2.0 s for capt (doubling the nearest candidates instead), with 400 0.11 s and 0.29 s;
/// grids and spheres the same within the spread.
pub const MULTISCALE_FROM_ROWS: usize = 400;

/// One in this many rows and columns makes the coarser problem.
const COARSENING: usize = 4;

/// Candidates per row taken from the coarse prices: the columns of least reduced cost.
/// Measured on the fill-first grid of 100,000 (90,000 survivors, 2 cores): 8 leave some rows
/// of the coarser levels unmatched, so those solve twice (24.7 s in all); 16 take 9.4 s, 24
/// take 8.6 s, 32 9.2 s. At 24 the first certificate round finds almost no pair missing.
const PRICED_CANDIDATES: usize = 24;

/// When [`PRICED_CANDIDATES`] leave more than one row in [`PRICED_FAR_SHORT`] unmatched, the
/// lists are searched for this many times as many columns at once, and the doubled counts taken
/// as their prefixes: the same graphs as searching each count anew, for the price of the largest
/// search. On min-total's reduced fill-first problem at 100,000 slots (9,000 rows, 902 unmatched
/// by 24) the counts 24, 48, 96 and 192 were searched and matched in turn (0.64 + 0.66 + 0.84 +
/// 1.00 s); now 24, then 192 (1.0 s).
const PRICED_LOOKAHEAD: usize = 8;

/// Below one row in this many unmatched, the priced lists are only doubled: capt on the sphere
/// of 100,000 leaves 29 of 90,000 rows unmatched by 24 and matches all with 48 (there the
/// search of 24 took 1.0 s, that of 192 2.1 s). Min-total's reduced problems there and on the
/// fill-first grid leave 3.8 % and 10 % unmatched.
const PRICED_FAR_SHORT: usize = 100;

/// The start of a large square problem from a coarser one: the problem on one in
/// [`COARSENING`] rows and columns (by index, so a stratified sample of a formation numbered
/// row by row, and a random one otherwise), solved the same way (so recursively coarser again),
/// gives row prices; every fine column's price is their c-transform (the largest price that
/// leaves no coarse row a negative reduced cost). Each row's candidates are then the columns of
/// least reduced cost under those prices ([`priced_candidates`]), found over all columns by the
/// price tree.
///
/// Why: when the survivors must close ranks (fill-first after failures), optimal moves shift
/// whole regions, and a drone's slot is far from its nearest few; with prices near the final
/// ones, the candidates are the right ones and each augmenting path is short. The prices are
/// those of the assignment's dual (Kantorovich potentials), which depend on where the points
/// are, not on how many there are, so a sample's prices approximate the whole's. Exactness does
/// not rest on them: the solve and the certificate over all pairs follow as for any start.
///
/// Returns the fine column prices, or `None` below `start.multiscale_from` rows, for non-square
/// problems, or when the coarse problem fails. The coarse problem starts as `start` says too
/// (its costs are the same function, so they jump by as much).
fn coarse_start(
    starts: &[Point],
    targets: &[Point],
    // A trait object: the coarse problem calls `solve_nearest` again, which with a generic
    // cost would instantiate itself without end.
    cost_of: &(dyn Fn(f64) -> f64 + Sync),
    tolerance: f64,
    start: Start,
) -> Option<Vec<f64>> {
    let n = starts.len();
    if n < start.multiscale_from || targets.len() != n {
        return None;
    }
    let sample =
        |points: &[Point]| -> Vec<Point> { points.iter().step_by(COARSENING).copied().collect() };
    let (coarse_starts, coarse_targets) = (sample(starts), sample(targets));
    let coarse = solve_nearest_from(
        &coarse_starts,
        &coarse_targets,
        cost_of,
        initial_candidates(coarse_starts.len()),
        tolerance,
        start,
    )
    .ok()?;
    // Each column's price is the c-transform of the coarse row prices,
    // v(y) = min over coarse rows s of cost(|x_s - y|) - u_s: the largest price every coarse
    // row can pay, so that no coarse pair's reduced cost is negative. It follows the coarse
    // duals exactly where the coarse problem has a column and interpolates them in between
    // (copying the nearest coarse column's price does not: for squared costs prices change by
    // 2 x displacement per metre, which over a coarse cell is more than the cost differences
    // among a row's candidates).
    let mut coarse_rows = PriceTree::new(&coarse_starts);
    coarse_rows.set_prices(&coarse.row_price);
    let v: Vec<f64> = targets
        .par_iter()
        .map(|t| {
            coarse_rows
                .least(*t, &cost_of)
                .map_or(0.0, |(_, price)| price)
        })
        .collect();
    Some(v)
}

/// Each row's columns of least reduced cost under some prices, least first: the rows' lists of
/// one length, end to end (4 bytes a column: at 100,000 rows and 24 columns, 9.6 MB).
#[derive(Debug, Default)]
struct PricedLists {
    /// Columns per row.
    stride: usize,
    columns: Vec<u32>,
    /// Rows left unmatched by the last graph taken from these lists.
    unmatched: usize,
    /// A maximum matching of that graph (`column_of[row]`), when it fell short; empty before.
    matching: Vec<usize>,
}

impl PricedLists {
    fn row(&self, r: usize) -> &[u32] {
        &self.columns[r * self.stride..(r + 1) * self.stride]
    }
}

/// Each row's `count` columns (at most all) of least reduced cost `cost - v` over all columns
/// (the price tree's best-first search), least first (ties by column), so that the first `m` of
/// a row are its `m` least ([`priced_candidates`] takes such a prefix).
fn priced_lists(
    starts: &[Point],
    targets: &[Point],
    v: &[f64],
    count: usize,
    cost_of: &(impl Fn(f64) -> f64 + Sync),
) -> PricedLists {
    assert!(u32::try_from(targets.len()).is_ok(), "columns beyond u32");
    let stride = count.min(targets.len()).max(1);
    let mut prices = PriceTree::new(targets);
    prices.set_prices(v);
    let mut columns = vec![0_u32; starts.len() * stride];
    columns
        .par_chunks_mut(stride)
        .zip(starts)
        .for_each(|(row, s)| {
            for (slot, (c, _)) in row.iter_mut().zip(prices.lowest(*s, stride, cost_of)) {
                *slot = c as u32;
            }
        });
    PricedLists {
        stride,
        columns,
        unmatched: 0,
        matching: Vec::new(),
    }
}

/// The first `count` of each row's [`priced_lists`] with their costs, by ascending column, each
/// row with room for `spare` more pairs (the nearest ones, added next).
fn priced_candidates(
    starts: &[Point],
    targets: &[Point],
    lists: &PricedLists,
    count: usize,
    spare: usize,
    cost_of: &(impl Fn(f64) -> f64 + Sync),
) -> Vec<Vec<(usize, f64)>> {
    starts
        .par_iter()
        .enumerate()
        .map(|(r, s)| {
            let mut row: Vec<(usize, f64)> = Vec::with_capacity(count + spare);
            row.extend(
                lists
                    .row(r)
                    .iter()
                    .take(count)
                    .map(|&c| (c as usize, cost_of((targets[c as usize] - *s).norm()))),
            );
            row.sort_unstable_by_key(|e| e.0);
            row
        })
        .collect()
}

/// A matching of tight pairs under column prices `v`: row by row, a row takes the column of its
/// least reduced cost `cost - v` (ties to the lowest column) when it is still free. With prices
/// near the final ones most rows are matched here (the first phase of Jonker and Volgenant's
/// method, on a sparse graph); the row reduction and the auction take it from there.
fn greedy_tight_matching(adjacency: &[Vec<(usize, f64)>], v: &[f64], columns: usize) -> Vec<usize> {
    let mut column_of = vec![NONE; adjacency.len()];
    let mut taken = vec![false; columns];
    for (r, row) in adjacency.iter().enumerate() {
        let mut best: Option<(f64, usize)> = None;
        for &(c, cost) in row {
            let reduced = cost - v[c];
            if best.is_none_or(|(b, bc)| reduced.total_cmp(&b).then(c.cmp(&bc)).is_lt()) {
                best = Some((reduced, c));
            }
        }
        if let Some((_, c)) = best
            && !taken[c]
        {
            taken[c] = true;
            column_of[r] = c;
        }
    }
    column_of
}

/// Jonker and Volgenant's augmenting row reduction on a sparse graph, from a matching whose
/// pairs are tight: each free row takes the column of its least reduced cost `cost - v`, and
/// lowers that column's price by the gap to its second least, so that the pair is tight and no
/// other pair of the row has a negative reduced cost; a row it displaces is served next when the
/// price fell (as in an auction with no increment), or later when it did not (a tie). Prices
/// only fall, so every matched pair stays tight and every other reduced cost non-negative: the
/// invariants [`solve_graph`] and [`auction_start`] resume from. From the coarse start's prices
/// it matches two thirds of the rows the greedy start leaves (36,000 of 54,000 on the fill-first
/// grid of 100,000), each far more cheaply than an augmenting path. Exactness does not depend
/// on it.
fn augmenting_row_reduction(
    adjacency: &[Vec<(usize, f64)>],
    mut column_of: Vec<usize>,
    mut v: Vec<f64>,
    columns: usize,
) -> Warm {
    let rows = adjacency.len();
    let mut row_of = rows_of(&column_of, columns);
    let mut free: Vec<usize> = (0..rows).filter(|&r| column_of[r] == NONE).collect();
    let mut budget = ROW_REDUCTION_MOVES_PER_ROW * rows;
    for _pass in 0..2 {
        let mut left = Vec::new();
        let mut k = 0;
        while k < free.len() {
            let row = free[k];
            k += 1;
            if budget == 0 {
                left.push(row);
                continue;
            }
            budget -= 1;
            // The least and second least reduced costs, ties to the lower column.
            let mut first: Option<(f64, usize)> = None;
            let mut second: Option<(f64, usize)> = None;
            for &(c, cost) in &adjacency[row] {
                let entry = (cost - v[c], c);
                let less = |a: (f64, usize), b: Option<(f64, usize)>| {
                    b.is_none_or(|b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).is_lt())
                };
                if less(entry, first) {
                    second = first;
                    first = Some(entry);
                } else if less(entry, second) {
                    second = Some(entry);
                }
            }
            let Some((least, mut column)) = first else {
                left.push(row);
                continue;
            };
            let next = second.map_or(f64::INFINITY, |s| s.0);
            let lowered = least < next && next.is_finite();
            if lowered {
                v[column] -= next - least;
            } else if row_of[column] != NONE {
                match second {
                    // A tie: the other column of the same reduced cost, free or not.
                    Some((_, other)) if next.is_finite() => column = other,
                    _ => {
                        left.push(row);
                        continue;
                    }
                }
            }
            let displaced = row_of[column];
            row_of[column] = row;
            column_of[row] = column;
            if displaced != NONE {
                column_of[displaced] = NONE;
                if lowered {
                    k -= 1;
                    free[k] = displaced;
                } else {
                    left.push(displaced);
                }
            }
        }
        free = left;
        if free.is_empty() || budget == 0 {
            break;
        }
    }
    // Matched rows priced tight; free rows at their least reduced cost (lowered further, if
    // rounding asks, by `solve_graph`).
    let u = (0..rows)
        .map(|r| match column_of[r] {
            NONE => adjacency[r]
                .iter()
                .map(|&(c, cost)| cost - v[c])
                .fold(f64::INFINITY, f64::min),
            c => {
                let cost = adjacency[r]
                    .iter()
                    .find(|e| e.0 == c)
                    .map_or(f64::INFINITY, |e| e.1);
                cost - v[c]
            }
        })
        .collect();
    (column_of, u, v)
}

/// The coarse start's matching, by an auction on the candidate graph from the coarse prices and
/// a matching of tight pairs (the greedy start after the augmenting row reduction, whose pairs
/// are kept in the first phase): Bertsekas' forward auction with epsilon scaling, Gauss-Seidel
/// (one free row bids at a time, in row order, so the result does not depend on threads). A free row takes the column of its
/// least reduced cost `cost - v` and lowers that column's price by the gap to its second least
/// plus epsilon, displacing the column's row, which bids in turn; each phase ends when every row
/// is matched, and the next, with epsilon a quarter as large, frees only the rows no longer
/// within epsilon of their best.
///
/// Why: where the survivors close ranks over long chains (a ring, a sphere, a failed region) the
/// coarse prices are far from the fine ones along the whole chain, and each augmenting path
/// from them runs along it: on the fill-first ring of 30,000 the paths from the row reduction's
/// matching scanned 27,000 pairs per row (19 s); the auction's price changes move along the
/// chain in cheap local steps instead (1.5 s, and the paths left are short).
///
/// An auction's matching is only within `rows x epsilon` of optimal, so it is not what is
/// returned: only pairs exactly at their row's least reduced cost are kept (complementary
/// slackness, what [`solve_graph`] needs), the rest are offered to the augmenting row
/// reduction ([`augmenting_row_reduction`]) and then augmented exactly. Bids are bounded
/// ([`AUCTION_BIDS_PER_ROW`]): a graph with no complete matching would bid for ever.
///
/// `floor` bounds the first epsilon below (see [`solve_nearest_stepped`]); where it raises it,
/// each phase divides by [`AUCTION_EPSILON_FACTOR`]'s 4.
///
/// `stop`, looked at before each phase and every [`AUCTION_STOP_CHECK`] bids, ends the bidding
/// early when another thread sets it: then `None`, at once.
fn auction_start(
    adjacency: &[Vec<(usize, f64)>],
    warm: Warm,
    columns: usize,
    floor: f64,
    stop: &AtomicBool,
) -> Option<Warm> {
    let (mut column_of, _, mut v) = warm;
    let rows = adjacency.len();
    let mut row_of = rows_of(&column_of, columns);
    let AuctionEpsilons {
        first: mut epsilon,
        last,
        factor,
    } = auction_epsilons(adjacency).with_floor(floor);
    let mut budget = rows
        * if floor > 0.0 {
            AUCTION_STEPPED_BIDS_PER_ROW
        } else {
            AUCTION_BIDS_PER_ROW
        };
    loop {
        if stop.load(AtomicOrdering::Relaxed) {
            return None;
        }
        // Rows whose pair is within epsilon of their best keep it (epsilon-complementary
        // slackness holds for them at the new epsilon); the others bid again.
        let mut free: Vec<usize> = Vec::new();
        for r in (0..rows).rev() {
            let c = column_of[r];
            if c == NONE {
                free.push(r);
                continue;
            }
            let (own, least) = own_and_least(&adjacency[r], c, &v);
            if own > least + epsilon {
                column_of[r] = NONE;
                row_of[c] = NONE;
                free.push(r);
            }
        }
        while let Some(row) = free.pop() {
            if budget == 0 {
                break;
            }
            if budget.is_multiple_of(AUCTION_STOP_CHECK) && stop.load(AtomicOrdering::Relaxed) {
                return None;
            }
            budget -= 1;
            let (mut first, mut second) = ((f64::INFINITY, NONE), f64::INFINITY);
            for &(c, cost) in &adjacency[row] {
                let w = cost - v[c];
                // Ties to the lowest column (after `<`, `<=` is equality: the reduced costs are
                // finite). Plain comparisons: with `total_cmp` capt's search at 100,000 took
                // 7.9 s instead of 7.2 s.
                if w < first.0 || (w <= first.0 && c < first.1) {
                    second = first.0;
                    first = (w, c);
                } else if w < second {
                    second = w;
                }
            }
            let (least, column) = first;
            if column == NONE {
                continue;
            }
            let gap = if second.is_finite() {
                second - least
            } else {
                0.0
            };
            v[column] -= gap + epsilon;
            let displaced = std::mem::replace(&mut row_of[column], row);
            column_of[row] = column;
            if displaced != NONE {
                column_of[displaced] = NONE;
                free.push(displaced);
            }
        }
        if budget == 0 || epsilon <= last {
            break;
        }
        epsilon = (epsilon * factor).max(last);
    }
    // Only pairs at their row's least reduced cost are kept (complementary slackness, exactly);
    // the rest are freed, offered to the augmenting row reduction, and then augmented.
    for r in 0..rows {
        let c = column_of[r];
        if c == NONE {
            continue;
        }
        let (own, least) = own_and_least(&adjacency[r], c, &v);
        if own > least {
            column_of[r] = NONE;
            row_of[c] = NONE;
        }
    }
    Some(augmenting_row_reduction(adjacency, column_of, v, columns))
}

/// [`auction_start`]'s epsilon scaling for one graph.
#[derive(Debug, Clone, Copy, PartialEq)]
struct AuctionEpsilons {
    /// The first phase's epsilon (the costs' unit).
    first: f64,
    /// The last phase's.
    last: f64,
    /// What epsilon is multiplied by from one phase to the next.
    factor: f64,
}

/// [`auction_start`]'s epsilons for the graph `adjacency`: the first a tenth of the mean least
/// cost of the rows ([`AUCTION_FIRST_EPSILON`]), but at most [`AUCTION_FIRST_GAPS`] mean gaps
/// between a row's least and second least cost; the last [`AUCTION_LAST_EPSILON`] of the mean
/// least cost (and the first never below it); the factor between phases
/// [`AUCTION_EPSILON_FACTOR`], or [`AUCTION_GAP_BOUND_FACTOR`] when the gaps bound the first.
fn auction_epsilons(adjacency: &[Vec<(usize, f64)>]) -> AuctionEpsilons {
    // The scale of the costs: the mean of each row's least cost; and the mean gap between each
    // row's least and second least cost (rows with two candidates or more).
    let (mut least_sum, mut gap_sum, mut gap_rows) = (0.0, 0.0, 0_usize);
    for row in adjacency {
        let (mut first, mut second) = (f64::INFINITY, f64::INFINITY);
        for &(_, cost) in row {
            if cost < first {
                second = first;
                first = cost;
            } else if cost < second {
                second = cost;
            }
        }
        if first.is_finite() {
            least_sum += first;
        }
        if second.is_finite() {
            gap_sum += second - first;
            gap_rows += 1;
        }
    }
    let scale = (least_sum / adjacency.len().max(1) as f64).max(f64::MIN_POSITIVE);
    let mean_gap = gap_sum / gap_rows.max(1) as f64;
    let last = AUCTION_LAST_EPSILON * scale;
    // Bounded by the gaps too: where moves are long beside the spacing (a ring of 100,000
    // closing ranks: mean least cost 1.3e7 m^2, mean gap 7.9e3 m^2) a tenth of the least cost
    // is many times what separates a row's columns, and its first phases only undo the coarse
    // prices (see `AUCTION_FIRST_GAPS`).
    let by_gap = AUCTION_FIRST_GAPS * mean_gap;
    let gap_bound = by_gap > 0.0 && by_gap < AUCTION_FIRST_EPSILON * scale;
    let (first, factor) = if gap_bound {
        (by_gap, AUCTION_GAP_BOUND_FACTOR)
    } else {
        (AUCTION_FIRST_EPSILON * scale, AUCTION_EPSILON_FACTOR)
    };
    AuctionEpsilons {
        first: first.max(last),
        last,
        factor,
    }
}

impl AuctionEpsilons {
    /// The first epsilon at least `floor`, phases a quarter apart from there.
    fn with_floor(self, floor: f64) -> Self {
        if floor > self.first {
            AuctionEpsilons {
                first: floor,
                factor: AUCTION_EPSILON_FACTOR,
                ..self
            }
        } else {
            self
        }
    }
}

/// `row_of[column]` for the matching `column_of[row]` (`NONE` where free).
fn rows_of(column_of: &[usize], columns: usize) -> Vec<usize> {
    let mut row_of = vec![NONE; columns];
    for (r, &c) in column_of.iter().enumerate() {
        if c != NONE {
            row_of[c] = r;
        }
    }
    row_of
}

/// The reduced cost `cost - v` of a row's pair with `column`, and the least of the row's.
fn own_and_least(row: &[(usize, f64)], column: usize, v: &[f64]) -> (f64, f64) {
    let mut own = f64::INFINITY;
    let mut least = f64::INFINITY;
    for &(k, cost) in row {
        let reduced = cost - v[k];
        least = least.min(reduced);
        if k == column {
            own = reduced;
        }
    }
    (own, least)
}

/// [`auction_start`]'s first epsilon, as a fraction of the mean least cost of the rows
/// (tuned on the clustered grid of 100,000: 0.01 spends 14 million bids in its first phase,
/// 0.1 2.4 million and 1 no fewer in all).
const AUCTION_FIRST_EPSILON: f64 = 0.1;

/// [`auction_start`]'s first epsilon is at most this many times the mean gap between the rows'
/// least and second least cost. Measured with capt on the fill-first ring of 100,000 (2 cores),
/// the first epsilon as a fraction of the mean least cost (the gap's 8 is 0.005 there): 0.1 took
/// 17.3 s in the sparse solver, 0.03 10.8 s, 0.01 6.7 s, 0.003 6.9 s, 0.001 17.2 s. On the
/// fill-first grid, the clustered failure and the sphere (moves of a few spacings) 0.1 of the
/// least cost is the smaller, about 1-1.5 mean gaps, and stays.
const AUCTION_FIRST_GAPS: f64 = 8.0;

/// [`auction_start`]'s last epsilon, the same way: the augmenting paths left from there are
/// short (1e-6 took 2-3 s longer on the fill-first grid of 100,000 for capt and min-max; 1e-3
/// about as long as 1e-4).
const AUCTION_LAST_EPSILON: f64 = 1e-4;

/// What [`auction_start`] multiplies epsilon by from one phase to the next.
const AUCTION_EPSILON_FACTOR: f64 = 0.25;

/// The same where the mean gaps bound the first epsilon ([`AUCTION_FIRST_GAPS`]: moves long
/// beside the spacing, the first epsilon within some 50 times the last): halving costs a few
/// more phases and saves bids where each quartering made a phase re-bid along the whole chain.
/// capt on the fill-first ring of 100,000 (2 cores, `plan --json`'s planning time, two runs
/// each): 12.5 / 12.6 s at 0.25, 9.8 / 10.7 s at 0.4, 8.0 / 8.5 s at 0.5, 10.9 s at 0.7; its fine
/// auction 23.3 million bids and 4.7 s at 0.25, 7.7 million and 1.7 s at 0.5. Where the gaps do
/// not bound it (grids, spheres, clustered failures: first epsilon a thousand times the last)
/// 0.5 made min-max on the fill-first grid slower (10.5 / 11.4 s against 8.5 / 8.5 s).
const AUCTION_GAP_BOUND_FACTOR: f64 = 0.5;

/// [`auction_start`]'s budget: bids per row, over all its phases.
const AUCTION_BIDS_PER_ROW: usize = 1_000;

/// The auction's first epsilon for a cost with a jump, as a fraction of the jump (see
/// [`solve_nearest_stepped`]). Measured on min-max's stage 2 on the ring of 100,000 slots
/// (90,000 survivors, a jump of 4 t^2 = 1.59e9 m^2 where the costs' own scale gives a first
/// epsilon of 3.5e5 m^2), each with the plain bid budget: from the auction's own epsilon the
/// finest level's bids ran out and left 81,000 rows to augment (about 150 s for that solve);
/// from 1/16 of the jump they ran out too (178 s); from 1/4, 20.5 s; from the whole jump, 29 s;
/// the same plan each time.
const AUCTION_STEP_FRACTION: f64 = 0.25;

/// [`AUCTION_BIDS_PER_ROW`] for a cost with a jump (see [`solve_nearest_stepped`]): its prices
/// climb by up to the jump along whole chains, and the bids that takes vary. On the ring above,
/// from a quarter of the jump, the finest level's auction took 83 million bids in one run and
/// more than the plain budget (90 million) in another whose first epsilon differed by 1 %; that
/// one then left 81,000 rows to augment, a 200 s solve; with this budget it took 130 million
/// bids (21 s) and the solve after it 5 s.
const AUCTION_STEPPED_BIDS_PER_ROW: usize = 4 * AUCTION_BIDS_PER_ROW;

/// How many bids [`auction_start`] makes between looks at its `stop` flag.
const AUCTION_STOP_CHECK: usize = 4_096;

/// The budget of [`augmenting_row_reduction`]: column moves per row of the problem (an auction
/// with no increment can trade columns back and forth for long on near-ties).
const ROW_REDUCTION_MOVES_PER_ROW: usize = 16;

/// Most pairs one certificate round adds to a row's candidates (the most violated ones), the
/// first time the row has more.
const ADDED_PER_ROW: usize = 8;

/// A row that had more violating pairs than its share in a round gets twice the share in the
/// next, up to this many doublings (8 to 512). Where the prices must move far, the same rows
/// stay violated round after round: on the ring of 100,000 (min-max's penalised solve at 0.01
/// t^2) the same 21 rows were capped at 8 in each of 8 rounds; a share for all rows at once
/// (32 instead of 8) cost the sphere's first rounds more than it saved.
const ADDED_DOUBLINGS: u8 = 6;

/// Problems with at least this many survivors are solved on the sparse graph; smaller ones by
/// the dense solver, which is faster there (measured on random and jittered-grid instances of
/// 50 to 5,000 drones: the two meet between 200 and 500).
pub const SPARSE_FROM_ROWS: usize = 400;

/// Candidates per row to start from, by the number of rows. On small problems more candidates
/// cost little and save certificate rounds where the layouts differ (uniform random points: 32
/// nearest take 40 % less time than 8 at 1,000 drones); on large near-regular ones (jittered
/// grids of 100,000) every extra candidate costs search time and 8 are the fastest.
pub(crate) fn initial_candidates(rows: usize) -> usize {
    if rows < 20_000 { 32 } else { 8 }
}

/// The optimal assignment of `problem` for the cost `cost_of(distance)` (a distance, or its
/// square): dense for small problems, sparse with its certificate for large ones. `metric`
/// says that the cost is the distance itself, so that survivors on their slots may stay
/// ([`solve_metric`]).
pub fn assign_by_distance(
    problem: &crate::Problem<'_>,
    cost_of: impl Fn(f64) -> f64 + Sync,
    metric: bool,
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
    let k = initial_candidates(problem.rows());
    let solved = if metric {
        solve_metric(&problem.starts, &problem.targets, k, 1e-9 * scale)
    } else {
        solve_nearest(&problem.starts, &problem.targets, cost_of, k, 1e-9 * scale)
    };
    solved.map(|a| a.column_of).map_err(|e| match e {
        SparseError::NoCompleteAssignment => crate::PlanError::Infeasible { planner },
        SparseError::KdTree(_) => crate::PlanError::Numerical {
            planner,
            reason: e.to_string(),
        },
    })
}

/// Below this many survivors to move, [`solve_metric`] solves the reduced problem dense. Its
/// displaced survivors and free slots lie far apart (a band at the end of the slot order and
/// holes everywhere), which suits the dense solver better than the nearest-neighbour graph:
/// measured on fill-first grids (2 cores), 900 of them take 0.27 s dense and 2.7 s sparse,
/// 2,700 take 2.7 s and 3.8 s, 9,000 take 39 s and 16 s.
const DENSE_REDUCED_BELOW: usize = 3_000;

/// The optimal assignment for the distance itself (min-total), solving only what must move.
///
/// With a metric cost, a survivor that already sits exactly on a target slot can stay there in
/// some optimal assignment: if an optimal one sends it to c' and another survivor r'' to its
/// slot, swapping gives r'' the move to c', at most d(r'', slot) + d(slot, c') by the triangle
/// inequality, which is what the two moves cost before. After failures most survivors sit on
/// their slots, so the problem that is left pairs the displaced survivors with the free slots:
/// a tenth of the size when a tenth failed. (Squared distances are not a metric: there, shifting
/// many drones a little beats moving few far, and nobody may stay; capt solves it whole.)
///
/// The optimality is not taken on trust: the reduced problem's prices are extended to every
/// pair (a staying survivor at p gets the price phi(p) = min over the free slots y_j of
/// |p - y_j| - v_j, and its slot -phi(p)), and the same certificate as [`solve_nearest`]'s
/// checks every pair. No reduced cost is negative: a moving survivor and a free slot by the
/// reduced problem's certificate; a staying survivor and a free slot by phi's definition; a
/// moving survivor x and a staying slot p because u(x) <= phi(x) (the reduced certificate) and
/// phi(x) <= |x - p| + phi(p) (the triangle inequality); two staying points because phi is
/// 1-Lipschitz. Should the check fail all the same (rounding), the whole problem is solved as
/// usual.
pub fn solve_metric(
    starts: &[Point],
    targets: &[Point],
    k: usize,
    tolerance: f64,
) -> Result<SparseAssignment, SparseError> {
    solve_metric_with(starts, targets, k, tolerance, DENSE_REDUCED_BELOW)
}

/// [`solve_metric`], the reduced problem dense below `dense_below` rows (a parameter so that
/// the tests reach the sparse one on small problems).
fn solve_metric_with(
    starts: &[Point],
    targets: &[Point],
    k: usize,
    tolerance: f64,
    dense_below: usize,
) -> Result<SparseAssignment, SparseError> {
    let (rows, columns) = (starts.len(), targets.len());
    assert!(rows <= columns, "more rows than columns");
    let key = |p: &Point| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
    let mut free: std::collections::HashMap<[u64; 3], Vec<usize>> =
        std::collections::HashMap::new();
    for (c, t) in targets.iter().enumerate().rev() {
        free.entry(key(t)).or_default().push(c);
    }
    // Each survivor on a slot keeps it (the lowest such column, if several coincide).
    let staying: Vec<Option<usize>> = starts
        .iter()
        .map(|s| free.get_mut(&key(s)).and_then(Vec::pop))
        .collect();
    let moving: Vec<usize> = (0..rows).filter(|&r| staying[r].is_none()).collect();
    if moving.len() == rows {
        // Nobody sits on a slot: the whole problem, as for any cost.
        return solve_nearest(starts, targets, |d| d, k, tolerance);
    }
    let mut taken = vec![false; columns];
    for c in staying.iter().flatten() {
        taken[*c] = true;
    }
    let open: Vec<usize> = (0..columns).filter(|&c| !taken[c]).collect();
    let distance = |d: f64| d;
    let moving_points: Vec<Point> = moving.iter().map(|&r| starts[r]).collect();
    let open_points: Vec<Point> = open.iter().map(|&c| targets[c]).collect();
    let reduced = if moving.len() < dense_below {
        let dense = crate::lsap::solve(moving.len(), open.len(), |r, c| {
            (open_points[c] - moving_points[r]).norm()
        })
        .map_err(|_| SparseError::NoCompleteAssignment)?;
        SparseAssignment {
            column_of: dense.column_of,
            total: dense.total,
            row_price: dense.row_price,
            column_price: dense.column_price,
            candidates_per_row: open.len(),
            rounds: 1,
            worst_reduced_cost: 0.0,
            capped_rows: 0,
            coarse_start: false,
        }
    } else {
        // Its first priced candidates fall far short (see `Start::search_ahead`).
        let start = Start {
            search_ahead: true,
            ..Start::default()
        };
        solve_nearest_from(&moving_points, &open_points, distance, k, tolerance, start)?
    };
    // The prices over the whole problem.
    let mut column_of = vec![NONE; rows];
    let mut u = vec![0.0; rows];
    let mut v = vec![0.0; columns];
    for (i, &r) in moving.iter().enumerate() {
        column_of[r] = open[reduced.column_of[i]];
        u[r] = reduced.row_price[i];
    }
    for (j, &c) in open.iter().enumerate() {
        v[c] = reduced.column_price[j];
    }
    let mut open_prices = PriceTree::new(&open_points);
    open_prices.set_prices(&reduced.column_price);
    let phi: Vec<(usize, f64)> = staying
        .par_iter()
        .enumerate()
        .filter_map(|(r, c)| c.map(|c| (r, c)))
        .map(|(r, _)| {
            // With no free slot at all nobody moves, and every price may be 0.
            let price = open_prices
                .least(starts[r], &distance)
                .map_or(0.0, |(_, price)| price);
            (r, price)
        })
        .collect();
    for &(r, price) in &phi {
        let c = staying[r].expect("a staying row");
        column_of[r] = c;
        u[r] = price;
        v[c] = -price;
    }
    // The certificate over every pair, as in `solve_nearest`.
    let mut prices = PriceTree::new(targets);
    prices.set_prices(&v);
    let worst = (0..rows)
        .into_par_iter()
        .map(|r| prices.below(starts[r], u[r], -tolerance, &distance, |_, _| {}))
        .reduce(|| f64::INFINITY, f64::min);
    if worst < -tolerance {
        return solve_nearest(starts, targets, distance, k, tolerance);
    }
    let total = column_of
        .iter()
        .enumerate()
        .map(|(r, &c)| (targets[c] - starts[r]).norm())
        .sum();
    Ok(SparseAssignment {
        column_of,
        total,
        row_price: u,
        column_price: v,
        worst_reduced_cost: worst.min(0.0),
        ..reduced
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

    /// The coarse-to-fine start (see `coarse_start`), reached on small problems by lowering
    /// its threshold to 100 rows: 700-slot formations whose survivors must close ranks
    /// (fill-first after 10 % and 30 % failed, so 630 and 490 rows; grid and ring) and uniform
    /// points, against the dense solver, for both costs.
    #[test]
    fn the_coarse_start_gives_the_dense_optimum() {
        use regroup_core::generate::{GenerateOptions, Shape, generate_scenario};
        let mut instances = Vec::new();
        for (shape, fail_fraction) in [(Shape::Grid, 0.1), (Shape::Grid, 0.3), (Shape::Ring, 0.1)] {
            let scenario = generate_scenario(&GenerateOptions {
                shape,
                drones: 700,
                spacing: 4.0,
                fail_fraction,
                seed: 3,
            })
            .unwrap();
            let problem = crate::Problem::new(&scenario, crate::FillPolicy::First);
            instances.push((problem.starts.clone(), problem.targets.clone()));
        }
        instances.push((scatter(640, 200.0, 0.0, 21), scatter(640, 200.0, 0.0, 22)));
        for (starts, targets) in &instances {
            let n = starts.len();
            for squared in [false, true] {
                let cost_of = |d: f64| if squared { d * d } else { d };
                // One nearest column per row holds no complete matching, so the solve takes
                // the coarse start.
                let coarse = solve_nearest_from(
                    starts,
                    targets,
                    cost_of,
                    1,
                    1e-9,
                    Start::multiscale_from(100),
                )
                .unwrap();
                assert!(coarse.coarse_start);
                let dense =
                    crate::lsap::solve(n, n, |r, c| cost_of((targets[c] - starts[r]).norm()))
                        .unwrap();
                assert!(
                    (coarse.total - dense.total).abs() <= 1e-9 * dense.total.max(1.0),
                    "n {n}, squared {squared}: {} vs {}",
                    coarse.total,
                    dense.total
                );
                assert!(coarse.worst_reduced_cost >= -1e-9);
                let mut used = coarse.column_of.clone();
                used.sort_unstable();
                used.dedup();
                assert_eq!(used.len(), n, "a permutation");
            }
        }
    }

    /// Distance costs where the survivors close ranks (min-total's reduced problem: a fill-first
    /// grid's displaced survivors and free slots) leave more than one row in
    /// [`PRICED_FAR_SHORT`] unmatched by the first priced candidates, so the lists are searched
    /// [`PRICED_LOOKAHEAD`] times as far; the solve from them gives the dense optimum.
    #[test]
    fn far_short_priced_lists_give_the_dense_optimum() {
        use regroup_core::generate::{GenerateOptions, Shape, generate_scenario};
        let scenario = generate_scenario(&GenerateOptions {
            shape: Shape::Grid,
            drones: 3000,
            spacing: 4.0,
            fail_fraction: 0.1,
            seed: 5,
        })
        .unwrap();
        let problem = crate::Problem::new(&scenario, crate::FillPolicy::First);
        let key = |p: &Point| [p.x.to_bits(), p.y.to_bits(), p.z.to_bits()];
        let slots: std::collections::HashSet<_> = problem.targets.iter().map(key).collect();
        let places: std::collections::HashSet<_> = problem.starts.iter().map(key).collect();
        let moving: Vec<Point> = problem
            .starts
            .iter()
            .filter(|s| !slots.contains(&key(s)))
            .copied()
            .collect();
        let open: Vec<Point> = problem
            .targets
            .iter()
            .filter(|t| !places.contains(&key(t)))
            .copied()
            .collect();
        let n = moving.len();
        assert_eq!(open.len(), n);
        let distance = |d: f64| d;
        // The premise: under the coarse prices the first priced candidates fall far short.
        let v = coarse_start(&moving, &open, &distance, 1e-9, Start::multiscale_from(100))
            .expect("coarse prices");
        let lists = priced_lists(&moving, &open, &v, PRICED_CANDIDATES, &distance);
        let graph = priced_candidates(&moving, &open, &lists, PRICED_CANDIDATES, 0, &distance);
        let (matched, _) =
            crate::matching::maximum_matching_from(n, n, |r| graph[r].iter().map(|e| e.0), None);
        assert!(
            (n - matched) * PRICED_FAR_SHORT > n,
            "{matched} of {n} matched"
        );
        let sparse = solve_nearest_from(
            &moving,
            &open,
            distance,
            1,
            1e-9,
            Start::multiscale_from(100),
        )
        .unwrap();
        assert!(sparse.coarse_start);
        let dense = crate::lsap::solve(n, n, |r, c| (open[c] - moving[r]).norm()).unwrap();
        assert!((sparse.total - dense.total).abs() <= 1e-9 * dense.total);
        assert!(sparse.worst_reduced_cost >= -1e-9);
        // Searching ahead from the first priced search (what `solve_metric` asks for) reaches
        // the same optimum.
        let ahead = Start {
            search_ahead: true,
            ..Start::multiscale_from(100)
        };
        let sparse = solve_nearest_from(&moving, &open, distance, 1, 1e-9, ahead).unwrap();
        assert!(sparse.coarse_start);
        assert!((sparse.total - dense.total).abs() <= 1e-9 * dense.total);
        assert!(sparse.worst_reduced_cost >= -1e-9);
        // The graph that falls short stops its auction (run beside Hopcroft-Karp): with one
        // thread after the matching, with two at once. The same plan and prices either way.
        let on = |threads: usize| {
            rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap()
                .install(|| {
                    solve_nearest_from(
                        &moving,
                        &open,
                        distance,
                        1,
                        1e-9,
                        Start::multiscale_from(100),
                    )
                    .unwrap()
                })
        };
        let (one, two) = (on(1), on(2));
        assert_eq!(one.column_of, two.column_of);
        assert_eq!(one.row_price, two.row_price);
        assert_eq!(one.column_price, two.column_price);
        // Told to stop, the auction gives nothing.
        let stopped = auction_start(
            &graph,
            (vec![NONE; n], Vec::new(), v.clone()),
            n,
            0.0,
            &AtomicBool::new(true),
        );
        assert!(stopped.is_none());
    }

    /// The auction's start keeps only exact complementary slackness: on its graph every matched
    /// pair is tight and no reduced cost is negative (what `solve_graph` resumes from), it
    /// matches most rows of a ring whose survivors close ranks (the long chain it is for), and the
    /// solve from it gives the dense optimum.
    #[test]
    fn the_auction_start_keeps_the_invariants_and_the_optimum() {
        use regroup_core::generate::{GenerateOptions, Shape, generate_scenario};
        let scenario = generate_scenario(&GenerateOptions {
            shape: Shape::Ring,
            drones: 600,
            spacing: 4.0,
            fail_fraction: 0.1,
            seed: 8,
        })
        .unwrap();
        let problem = crate::Problem::new(&scenario, crate::FillPolicy::First);
        let (starts, targets) = (&problem.starts, &problem.targets);
        let n = starts.len();
        let cost_of = |d: f64| d * d;
        let v = coarse_start(starts, targets, &cost_of, 1e-9, Start::multiscale_from(100))
            .expect("coarse prices");
        let lists = priced_lists(starts, targets, &v, 12, &cost_of);
        let adjacency = priced_candidates(starts, targets, &lists, 12, 0, &cost_of);
        let (column_of, u, v) = auction_start(
            &adjacency,
            (vec![NONE; n], Vec::new(), v),
            n,
            0.0,
            &AtomicBool::new(false),
        )
        .expect("never told to stop");
        let mut matched = 0;
        for (r, row) in adjacency.iter().enumerate() {
            for &(c, cost) in row {
                let reduced = cost - u[r] - v[c];
                assert!(
                    reduced >= -1e-9 * cost.max(1.0),
                    "row {r}, column {c}: {reduced}"
                );
                if column_of[r] == c {
                    assert!(reduced.abs() <= 1e-9 * cost.max(1.0));
                }
            }
            matched += usize::from(column_of[r] != NONE);
        }
        assert!(2 * matched > n, "{matched} of {n} matched");
        let solved = solve_graph(n, n, &adjacency, Some((column_of, u, v))).expect("a matching");
        let graph_total: f64 = solved
            .0
            .iter()
            .enumerate()
            .map(|(r, &c)| cost_of((targets[c] - starts[r]).norm()))
            .sum();
        let dense =
            crate::lsap::solve(n, n, |r, c| cost_of((targets[c] - starts[r]).norm())).unwrap();
        let sparse = solve_nearest_from(
            starts,
            targets,
            cost_of,
            1,
            1e-9,
            Start::multiscale_from(100),
        )
        .unwrap();
        assert!(sparse.coarse_start);
        assert!((sparse.total - dense.total).abs() <= 1e-9 * dense.total);
        // The graph's own optimum is no better than the whole problem's.
        assert!(graph_total >= dense.total - 1e-9 * dense.total);
    }

    /// The auction's epsilons by hand: a tenth of the mean least cost, unless eight mean gaps
    /// between a row's two least costs are less (long moves beside the spacing); rows with one
    /// candidate have no gap; never below the last epsilon.
    #[test]
    fn the_first_epsilon_is_bounded_by_the_gaps() {
        // Short moves: least costs 16 and 48 (mean 32), gaps 20 and 4 (mean 12): 3.2 < 96.
        let short = vec![vec![(0, 16.0), (1, 36.0)], vec![(1, 48.0), (0, 52.0)]];
        let AuctionEpsilons {
            first,
            last,
            factor,
        } = auction_epsilons(&short);
        assert!((first - 3.2).abs() < 1e-12 && (last - 32.0e-4).abs() < 1e-15);
        assert_eq!(factor.to_bits(), AUCTION_EPSILON_FACTOR.to_bits());
        // Long moves: least costs 1e6 and 3e6 (mean 2e6), gaps 1,000 and 3,000 (mean 2,000):
        // 16,000 < 200,000. A row of one candidate counts for the mean least cost only.
        let long = vec![
            vec![(0, 1.0e6), (1, 1.001e6)],
            vec![(1, 3.0e6), (0, 3.003e6)],
            vec![(2, 2.0e6)],
        ];
        let AuctionEpsilons {
            first,
            last,
            factor,
        } = auction_epsilons(&long);
        assert!((first - 16_000.0).abs() < 1e-6, "{first}");
        assert!((last - 200.0).abs() < 1e-9, "{last}");
        // Bounded by the gaps: halved from phase to phase.
        assert_eq!(factor.to_bits(), AUCTION_GAP_BOUND_FACTOR.to_bits());
        // A jump in the costs (see `solve_nearest_stepped`) raises the first epsilon, with
        // phases a quarter apart from there; one below it changes nothing.
        let raised = auction_epsilons(&long).with_floor(4.0e6);
        assert_eq!(raised.first.to_bits(), 4.0e6_f64.to_bits());
        assert_eq!(raised.last.to_bits(), last.to_bits());
        assert_eq!(raised.factor.to_bits(), AUCTION_EPSILON_FACTOR.to_bits());
        assert_eq!(
            auction_epsilons(&long).with_floor(1_000.0),
            auction_epsilons(&long)
        );
        // All ties (no gap): the tenth of the mean least cost.
        let ties = vec![vec![(0, 9.0), (1, 9.0)], vec![(0, 9.0), (1, 9.0)]];
        let ties = auction_epsilons(&ties);
        assert!(
            (ties.first - 0.9).abs() < 1e-12
                && ties.factor.to_bits() == AUCTION_EPSILON_FACTOR.to_bits()
        );
    }

    /// The coarse start (auction included) gives the same plan on one thread and on two.
    #[test]
    fn the_coarse_start_does_not_depend_on_threads() {
        use regroup_core::generate::{GenerateOptions, Shape, generate_scenario};
        for shape in [Shape::Ring, Shape::Sphere, Shape::Grid] {
            let scenario = generate_scenario(&GenerateOptions {
                shape,
                drones: 900,
                spacing: 4.0,
                fail_fraction: 0.1,
                seed: 4,
            })
            .unwrap();
            let problem = crate::Problem::new(&scenario, crate::FillPolicy::First);
            let run = |threads: usize| {
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap()
                    .install(|| {
                        solve_nearest_from(
                            &problem.starts,
                            &problem.targets,
                            |d| d * d,
                            1,
                            1e-9,
                            Start::multiscale_from(100),
                        )
                        .unwrap()
                    })
            };
            let (one, two) = (run(1), run(2));
            assert!(one.coarse_start);
            assert_eq!(one.column_of, two.column_of, "{shape:?}");
            assert_eq!(one.row_price, two.row_price, "{shape:?}");
        }
    }

    /// Survivors on their slots stay (min-total): the same optimum as the dense solver on the
    /// whole problem, square (fill-first) and rectangular (fill-best, with every seventh
    /// survivor displaced 2 m off its slot, so that some must move and some slots stay free),
    /// the reduced problem solved dense and sparse, with a certificate over every pair; and a
    /// problem where nobody sits on a slot is solved whole.
    #[test]
    fn staying_survivors_give_the_dense_optimum() {
        use regroup_core::generate::{GenerateOptions, Shape, generate};
        for (shape, drones, fail_fraction, fill, displaced) in [
            (Shape::Grid, 900, 0.1, crate::FillPolicy::First, false),
            (Shape::Grid, 700, 0.3, crate::FillPolicy::First, false),
            (Shape::Ring, 500, 0.2, crate::FillPolicy::First, false),
            (Shape::Grid, 500, 0.2, crate::FillPolicy::Best, true),
            (Shape::Grid, 600, 0.1, crate::FillPolicy::First, true),
        ] {
            let mut spec = generate(&GenerateOptions {
                shape,
                drones,
                spacing: 4.0,
                fail_fraction,
                seed: 5,
            })
            .unwrap();
            if displaced {
                let mut positions = spec.formation.slots.clone();
                for p in positions.iter_mut().step_by(7) {
                    p[0] += 2.0;
                    p[1] += 2.0;
                }
                spec.failure.positions = Some(positions);
            }
            let scenario = regroup_core::Scenario::from_spec(spec, "test", "metric").unwrap();
            let problem = crate::Problem::new(&scenario, fill);
            let (rows, columns) = (problem.rows(), problem.columns());
            let dense_below = if displaced { 40 } else { DENSE_REDUCED_BELOW };
            let metric =
                solve_metric_with(&problem.starts, &problem.targets, 8, 1e-9, dense_below).unwrap();
            let dense = crate::lsap::solve(rows, columns, |r, c| problem.distance(r, c)).unwrap();
            assert!(
                (metric.total - dense.total).abs() <= 1e-9 * dense.total,
                "{shape:?} {fill:?} displaced {displaced}: {} vs {}",
                metric.total,
                dense.total
            );
            assert!(metric.worst_reduced_cost >= -1e-9);
            // Every survivor on a target slot kept it.
            for (r, &c) in metric.column_of.iter().enumerate() {
                if problem.targets.contains(&problem.starts[r]) {
                    assert_eq!(problem.targets[c], problem.starts[r]);
                }
            }
        }
        // Nobody on a slot: the whole problem.
        let starts = scatter(450, 100.0, 0.0, 31);
        let targets = scatter(450, 100.0, 0.0, 32);
        let metric = solve_metric(&starts, &targets, 8, 1e-9).unwrap();
        let dense = crate::lsap::solve(450, 450, |r, c| (targets[c] - starts[r]).norm()).unwrap();
        assert!((metric.total - dense.total).abs() <= 1e-9 * dense.total);
    }
}
