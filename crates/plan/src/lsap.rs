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

/// Solves the assignment of `rows` rows to `columns >= rows` columns with costs from `cost`.
///
/// Deterministic: ties between equally short paths are broken by preferring an unassigned column,
/// then by scan order.
pub fn solve<F>(rows: usize, columns: usize, cost: F) -> Result<Assignment, Infeasible>
where
    F: Fn(usize, usize) -> f64,
{
    assert!(
        rows <= columns,
        "lsap::solve needs rows <= columns, got {rows} > {columns}"
    );
    const NONE: usize = usize::MAX;
    let mut u = vec![0.0; rows];
    let mut v = vec![0.0; columns];
    let mut column_of = vec![NONE; rows];
    let mut row_of = vec![NONE; columns];

    let mut path_row = vec![NONE; columns];
    let mut distance = vec![f64::INFINITY; columns];
    let mut remaining: Vec<usize> = Vec::with_capacity(columns);
    let mut scanned_rows: Vec<usize> = Vec::with_capacity(rows);
    let mut scanned_columns: Vec<usize> = Vec::with_capacity(columns);

    for start in 0..rows {
        distance.fill(f64::INFINITY);
        path_row.fill(NONE);
        remaining.clear();
        remaining.extend(0..columns);
        scanned_rows.clear();
        scanned_columns.clear();

        let mut shortest = 0.0_f64;
        let mut row = start;
        let sink = loop {
            scanned_rows.push(row);
            let mut best_index = NONE;
            let mut lowest = f64::INFINITY;
            let base = shortest - u[row];
            for (index, &column) in remaining.iter().enumerate() {
                let reduced = base + cost(row, column) - v[column];
                if reduced < distance[column] {
                    path_row[column] = row;
                    distance[column] = reduced;
                }
                // Exact equality is meant: among equally short columns prefer a free one, which
                // ends the search early. Any choice among ties is correct.
                #[allow(clippy::float_cmp)]
                let tie_to_free = distance[column] == lowest && row_of[column] == NONE;
                if distance[column] < lowest || tie_to_free {
                    lowest = distance[column];
                    best_index = index;
                }
            }
            if !lowest.is_finite() {
                return Err(Infeasible);
            }
            shortest = lowest;
            let column = remaining.swap_remove(best_index);
            scanned_columns.push(column);
            if row_of[column] == NONE {
                break column;
            }
            row = row_of[column];
        };

        // Dual update: keeps reduced costs non-negative and zero along the new matching.
        u[start] += shortest;
        for &r in &scanned_rows[1..] {
            u[r] += shortest - distance[column_of[r]];
        }
        for &c in &scanned_columns {
            v[c] -= shortest - distance[c];
        }

        // Augment along the path back to `start`.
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

    let total = column_of.iter().enumerate().map(|(r, &c)| cost(r, c)).sum();
    Ok(Assignment {
        column_of,
        total,
        row_price: u,
        column_price: v,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let mut state = 12345_u64;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            // Few distinct values, so ties are common.
            ((state >> 33) % 7) as f64
        };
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
