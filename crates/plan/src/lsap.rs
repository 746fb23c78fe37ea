//! The rectangular linear sum assignment problem, by shortest augmenting paths.
//!
//! Rows (drones) are assigned to distinct columns (slots), `rows <= columns`, minimising the sum
//! of `cost(row, column)`. This is the Jonker-Volgenant family as described by Crouse, "On
//! implementing 2D rectangular assignment algorithms", IEEE Trans. Aerospace and Electronic
//! Systems 52(4), 2016: one Dijkstra-like shortest augmenting path per row over reduced costs
//! `cost - u[row] - v[column]`, with the dual prices `u`, `v` updated after each so that reduced
//! costs stay non-negative. O(rows^2 columns) time, O(columns) memory besides the costs, which
//! are asked for on the fly (no matrix is stored).
//!
//! A cost of `f64::INFINITY` forbids the pair; when no complete assignment avoids forbidden pairs
//! the solver says so.

/// An optimal assignment and the dual prices that certify it.
#[derive(Debug, Clone)]
pub struct Assignment {
    /// `column_of[row]`: the column assigned to each row.
    pub column_of: Vec<usize>,
    /// The sum of the assigned costs.
    pub total: f64,
    /// Row prices `u`.
    pub row_price: Vec<f64>,
    /// Column prices `v`; `cost(r, c) - u[r] - v[c] >= 0` for all pairs, with equality on the
    /// assigned ones (up to rounding).
    pub column_price: Vec<f64>,
}

/// No assignment of every row avoids the forbidden (infinite-cost) pairs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Infeasible;

const NONE: usize = usize::MAX;

/// Above this many columns left to scan, a Dijkstra step scans them on two threads.
const PARALLEL_SCAN: usize = 8192;

/// What one scan of remaining columns found: the smallest tentative distance, its position, and
/// whether that column is free.
#[derive(Clone, Copy)]
struct Best {
    lowest: f64,
    position: usize,
    free: bool,
}

impl Best {
    const NONE: Best = Best {
        lowest: f64::INFINITY,
        position: NONE,
        free: false,
    };

    /// The result of scanning `self`'s positions and then `later`'s, as one sequential scan
    /// would have it: the smallest value; among equal values the last free column, or if none is
    /// free the first column. So the answer does not depend on how the scan was split.
    #[allow(clippy::float_cmp)] // Exact ties are meant: see `scan`.
    fn then(self, later: Best) -> Best {
        if later.lowest < self.lowest || (later.lowest == self.lowest && later.free) {
            later
        } else {
            self
        }
    }
}

/// One Dijkstra step over positions `offset..offset + distance.len()`: relaxes every remaining
/// column through `row` and returns the closest.
#[allow(clippy::too_many_arguments)]
fn scan<F: Fn(usize, usize) -> f64>(
    cost: &F,
    row: usize,
    base: f64,
    offset: usize,
    columns: &[usize],
    prices: &[f64],
    free: &[bool],
    distance: &mut [f64],
    path: &mut [usize],
) -> Best {
    let mut best = Best::NONE;
    for (k, (d, p)) in distance.iter_mut().zip(path.iter_mut()).enumerate() {
        let reduced = base + cost(row, columns[k]) - prices[k];
        if reduced < *d {
            *d = reduced;
            *p = row;
        }
        // Exact equality is meant: among equally short columns prefer a free one, which ends
        // the search early. Any choice among ties is correct.
        #[allow(clippy::float_cmp)]
        let tie_to_free = *d == best.lowest && free[k];
        if *d < best.lowest || tie_to_free {
            best = Best {
                lowest: *d,
                position: offset + k,
                free: free[k],
            };
        }
    }
    best
}

/// Solves the assignment of `rows` rows to `columns >= rows` columns with costs from `cost`.
///
/// Deterministic: ties between equally short paths are broken by preferring an unassigned column,
/// then by scan order, and the two-thread scan of large problems gives exactly the sequential
/// result, so the answer does not depend on the number of threads.
pub fn solve<F>(rows: usize, columns: usize, cost: F) -> Result<Assignment, Infeasible>
where
    F: Fn(usize, usize) -> f64 + Sync,
{
    solve_splitting_from(rows, columns, cost, PARALLEL_SCAN)
}

/// [`solve_splitting_from`] run on a thread of rayon's pool: the many small `join`s of the
/// split scans are then cheap work-stealing forks rather than hand-offs from an outside thread.
fn solve_splitting_from<F>(
    rows: usize,
    columns: usize,
    cost: F,
    parallel_scan: usize,
) -> Result<Assignment, Infeasible>
where
    F: Fn(usize, usize) -> f64 + Sync,
{
    if columns >= parallel_scan {
        let cost = &cost;
        let mut result = Err(Infeasible);
        rayon::scope(|_| result = solve_on_this_thread(rows, columns, cost, parallel_scan));
        result
    } else {
        solve_on_this_thread(rows, columns, cost, parallel_scan)
    }
}

/// [`solve`], with scans of at least `parallel_scan` columns split between two threads.
fn solve_on_this_thread<F>(
    rows: usize,
    columns: usize,
    cost: F,
    parallel_scan: usize,
) -> Result<Assignment, Infeasible>
where
    F: Fn(usize, usize) -> f64 + Sync,
{
    assert!(
        rows <= columns,
        "lsap::solve needs rows <= columns, got {rows} > {columns}"
    );
    let mut u = vec![0.0; rows];
    let mut column_of = vec![NONE; rows];
    let mut row_of = vec![NONE; columns];

    // Per position, not per column: the columns still to scan in a search are kept at positions
    // 0..remaining, so a scan reads contiguous arrays (and can be split between threads).
    let mut column_at: Vec<usize> = (0..columns).collect();
    let mut position_of: Vec<usize> = (0..columns).collect();
    let mut price_at = vec![0.0; columns];
    let mut free_at = vec![true; columns];
    let mut distance_at = vec![f64::INFINITY; columns];
    let mut path_at = vec![NONE; columns];
    let mut scanned_rows: Vec<usize> = Vec::with_capacity(rows);

    // Column reduction (Jonker and Volgenant, Computing 38, 1987), for square problems: each
    // column's price is its cheapest cost, and a column's cheapest row takes it if still free.
    // Reduced costs are then non-negative and zero on the partial matching, so the shortest
    // augmenting paths below start from a dual-feasible partial solution and need only run for
    // the rows left over. (Rectangular problems need v <= 0 on the columns left unassigned, which
    // this would break, so they start from zero prices.)
    if rows == columns {
        for c in 0..columns {
            let (mut best_row, mut best) = (NONE, f64::INFINITY);
            for r in 0..rows {
                let value = cost(r, c);
                if value < best {
                    best = value;
                    best_row = r;
                }
            }
            if best_row == NONE {
                // A column no row may take: no complete assignment exists.
                return Err(Infeasible);
            }
            price_at[c] = best;
            if column_of[best_row] == NONE {
                column_of[best_row] = c;
                row_of[c] = best_row;
                free_at[c] = false;
            }
        }
    }

    for start in 0..rows {
        if column_of[start] != NONE {
            continue;
        }
        distance_at.fill(f64::INFINITY);
        path_at.fill(NONE);
        scanned_rows.clear();
        let mut remaining = columns;

        let mut shortest = 0.0_f64;
        let mut row = start;
        let sink = loop {
            scanned_rows.push(row);
            let base = shortest - u[row];
            let best = if remaining >= parallel_scan.max(2) {
                let half = remaining / 2;
                let (d_low, d_high) = distance_at[..remaining].split_at_mut(half);
                let (p_low, p_high) = path_at[..remaining].split_at_mut(half);
                let (c_low, c_high) = column_at[..remaining].split_at(half);
                let (v_low, v_high) = price_at[..remaining].split_at(half);
                let (f_low, f_high) = free_at[..remaining].split_at(half);
                let cost = &cost;
                let (a, b) = rayon::join(
                    || scan(cost, row, base, 0, c_low, v_low, f_low, d_low, p_low),
                    || {
                        scan(
                            cost, row, base, half, c_high, v_high, f_high, d_high, p_high,
                        )
                    },
                );
                a.then(b)
            } else {
                scan(
                    &cost,
                    row,
                    base,
                    0,
                    &column_at[..remaining],
                    &price_at[..remaining],
                    &free_at[..remaining],
                    &mut distance_at[..remaining],
                    &mut path_at[..remaining],
                )
            };
            if !best.lowest.is_finite() {
                return Err(Infeasible);
            }
            shortest = best.lowest;
            // Move the chosen column out of the remaining ones, to the front of the scanned.
            remaining -= 1;
            let (p, last) = (best.position, remaining);
            column_at.swap(p, last);
            price_at.swap(p, last);
            free_at.swap(p, last);
            distance_at.swap(p, last);
            path_at.swap(p, last);
            position_of[column_at[p]] = p;
            position_of[column_at[last]] = last;
            let column = column_at[last];
            if free_at[last] {
                break column;
            }
            row = row_of[column];
        };

        // Dual update: keeps reduced costs non-negative and zero along the new matching.
        u[start] += shortest;
        for &r in &scanned_rows[1..] {
            u[r] += shortest - distance_at[position_of[column_of[r]]];
        }
        for p in remaining..columns {
            price_at[p] -= shortest - distance_at[p];
        }

        // Augment along the path back to `start`.
        let mut column = sink;
        loop {
            let r = path_at[position_of[column]];
            row_of[column] = r;
            free_at[position_of[column]] = false;
            let previous = std::mem::replace(&mut column_of[r], column);
            if r == start {
                break;
            }
            column = previous;
        }
    }

    let mut column_price = vec![0.0; columns];
    for (p, &c) in column_at.iter().enumerate() {
        column_price[c] = price_at[p];
    }
    let total = column_of.iter().enumerate().map(|(r, &c)| cost(r, c)).sum();
    Ok(Assignment {
        column_of,
        total,
        row_price: u,
        column_price,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute_force(rows: usize, columns: usize, cost: &[f64]) -> f64 {
        fn go(
            row: usize,
            rows: usize,
            columns: usize,
            used: &mut Vec<bool>,
            cost: &[f64],
            acc: f64,
            best: &mut f64,
        ) {
            if row == rows {
                *best = best.min(acc);
                return;
            }
            for c in 0..columns {
                if !used[c] {
                    used[c] = true;
                    go(
                        row + 1,
                        rows,
                        columns,
                        used,
                        cost,
                        acc + cost[row * columns + c],
                        best,
                    );
                    used[c] = false;
                }
            }
        }
        let mut best = f64::INFINITY;
        go(
            0,
            rows,
            columns,
            &mut vec![false; columns],
            cost,
            0.0,
            &mut best,
        );
        best
    }

    #[test]
    fn small_matrices_against_brute_force() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(12345);
        // Few distinct values, so ties are common.
        let mut next = || f64::from(rng.random_range(0..7u8));
        for rows in 1..=6 {
            for columns in rows..=7 {
                for _ in 0..20 {
                    let cost: Vec<f64> = (0..rows * columns).map(|_| next()).collect();
                    let a = solve(rows, columns, |r, c| cost[r * columns + c]).unwrap();
                    let expected = brute_force(rows, columns, &cost);
                    assert!((a.total - expected).abs() < 1e-9, "{rows}x{columns}");
                    let mut used = a.column_of.clone();
                    used.sort_unstable();
                    used.dedup();
                    assert_eq!(used.len(), rows, "distinct columns");
                    // Dual feasibility and complementary slackness.
                    for r in 0..rows {
                        for c in 0..columns {
                            let reduced =
                                cost[r * columns + c] - a.row_price[r] - a.column_price[c];
                            assert!(reduced > -1e-9);
                            if a.column_of[r] == c {
                                assert!(reduced.abs() < 1e-9);
                            }
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_two_thread_scan_gives_the_sequential_answer_exactly() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        // Coarse values: many exact ties, the hard case for a split scan.
        let mut next = || f64::from(rng.random_range(0..50u8));
        for (rows, columns) in [(200, 200), (150, 260)] {
            let cost: Vec<f64> = (0..rows * columns).map(|_| next()).collect();
            let f = |r: usize, c: usize| cost[r * columns + c];
            let sequential = solve_splitting_from(rows, columns, f, usize::MAX).unwrap();
            let split = solve_splitting_from(rows, columns, f, 2).unwrap();
            assert_eq!(sequential.column_of, split.column_of);
            assert_eq!(sequential.total.to_bits(), split.total.to_bits());
            assert_eq!(sequential.row_price, split.row_price);
        }
    }

    #[test]
    fn forbidden_pairs() {
        let inf = f64::INFINITY;
        // Row 0 may only take column 1; then row 1 must take column 0.
        let cost = [inf, 5.0, 1.0, 1.0];
        let a = solve(2, 2, |r, c| cost[r * 2 + c]).unwrap();
        assert_eq!(a.column_of, vec![1, 0]);
        // Both rows may only take column 0.
        let cost = [1.0, inf, 2.0, inf];
        assert_eq!(solve(2, 2, |r, c| cost[r * 2 + c]).unwrap_err(), Infeasible);
    }

    #[test]
    fn empty() {
        let a = solve(0, 3, |_, _| 1.0).unwrap();
        assert!(a.column_of.is_empty());
        assert!(a.total.abs() < 1e-15);
    }
}
