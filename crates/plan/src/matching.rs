//! Maximum bipartite matching (Hopcroft-Karp) on a graph given by a predicate (min-max's
//! bottleneck search, `crate::min_max`, is built on it).

const NONE: usize = usize::MAX;

/// The size of a maximum matching of `rows` rows to `columns` columns, where
/// `neighbours(row)` lists the columns a row may take.
///
/// Hopcroft and Karp, SIAM J. Computing 2(4), 1973: breadth-first layering from the free rows,
/// then vertex-disjoint augmenting paths along the layers, O(E sqrt(V)). The depth-first part
/// keeps its own stack, so long paths cannot overflow the thread's.
pub fn maximum_matching<N, I>(rows: usize, columns: usize, neighbours: N) -> usize
where
    N: Fn(usize) -> I,
    I: Iterator<Item = usize>,
{
    maximum_matching_from(rows, columns, neighbours, None).0
}

/// [`maximum_matching`] started from `initial` (`column_of[row]`, `usize::MAX` for a free row):
/// its pairs that are still neighbours are kept, so only the rows that lost theirs are augmented.
/// Returns the size and the matching.
pub fn maximum_matching_from<N, I>(
    rows: usize,
    columns: usize,
    neighbours: N,
    initial: Option<&[usize]>,
) -> (usize, Vec<usize>)
where
    N: Fn(usize) -> I,
    I: Iterator<Item = usize>,
{
    let mut column_of = vec![NONE; rows];
    let mut row_of = vec![NONE; columns];
    let mut size = 0;

    if let Some(initial) = initial {
        for (r, &c) in initial.iter().enumerate().take(rows) {
            if c != NONE && c < columns && row_of[c] == NONE && neighbours(r).any(|n| n == c) {
                column_of[r] = c;
                row_of[c] = r;
                size += 1;
            }
        }
    }
    // A greedy start: most rows are matched before the first phase.
    for (r, column) in column_of.iter_mut().enumerate() {
        if *column != NONE {
            continue;
        }
        if let Some(c) = neighbours(r).find(|&c| row_of[c] == NONE) {
            *column = c;
            row_of[c] = r;
            size += 1;
        }
    }

    let mut layer = vec![usize::MAX; rows];
    // How many of each row's neighbours this phase's depth-first search has used up.
    let mut tried = vec![0usize; rows];
    let mut queue = Vec::with_capacity(rows);
    let mut stack: Vec<usize> = Vec::new();
    let mut path_columns: Vec<usize> = Vec::new();
    loop {
        // Layering.
        queue.clear();
        for r in 0..rows {
            if column_of[r] == NONE {
                layer[r] = 0;
                queue.push(r);
            } else {
                layer[r] = usize::MAX;
            }
        }
        let mut reaches_free_column = false;
        let mut head = 0;
        while head < queue.len() {
            let r = queue[head];
            head += 1;
            for c in neighbours(r) {
                let owner = row_of[c];
                if owner == NONE {
                    reaches_free_column = true;
                } else if layer[owner] == usize::MAX {
                    layer[owner] = layer[r] + 1;
                    queue.push(owner);
                }
            }
        }
        if !reaches_free_column {
            return (size, column_of);
        }

        // Augmentation along the layers.
        tried.fill(0);
        for root in 0..rows {
            if column_of[root] != NONE {
                continue;
            }
            stack.clear();
            path_columns.clear();
            stack.push(root);
            'search: while let Some(&r) = stack.last() {
                for c in neighbours(r).skip(tried[r]) {
                    tried[r] += 1;
                    let owner = row_of[c];
                    if owner == NONE {
                        path_columns.push(c);
                        for (&row, &column) in stack.iter().zip(&path_columns) {
                            column_of[row] = column;
                            row_of[column] = row;
                        }
                        size += 1;
                        break 'search;
                    }
                    if layer[owner] == layer[r] + 1 {
                        path_columns.push(c);
                        stack.push(owner);
                        continue 'search;
                    }
                }
                // Dead end: no augmenting path goes through r in this phase.
                layer[r] = usize::MAX;
                stack.pop();
                path_columns.pop();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn brute_force_matching(rows: usize, columns: usize, allowed: &[bool]) -> usize {
        fn go(
            row: usize,
            rows: usize,
            columns: usize,
            used: &mut [bool],
            allowed: &[bool],
        ) -> usize {
            if row == rows {
                return 0;
            }
            let mut best = go(row + 1, rows, columns, used, allowed);
            for c in 0..columns {
                if !used[c] && allowed[row * columns + c] {
                    used[c] = true;
                    best = best.max(1 + go(row + 1, rows, columns, used, allowed));
                    used[c] = false;
                }
            }
            best
        }
        go(0, rows, columns, &mut vec![false; columns], allowed)
    }

    #[test]
    fn matching_size_against_brute_force() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(99);
        let mut coin = |p: u64| rng.random_range(0..100u64) < p;
        for rows in 1..=7 {
            for columns in 1..=7 {
                for p in [15, 30, 60] {
                    let allowed: Vec<bool> = (0..rows * columns).map(|_| coin(p)).collect();
                    let allowed = &allowed;
                    let neighbours = |r| (0..columns).filter(move |&c| allowed[r * columns + c]);
                    let expected = brute_force_matching(rows, columns, allowed);
                    assert_eq!(
                        maximum_matching(rows, columns, neighbours),
                        expected,
                        "{rows}x{columns} p={p}"
                    );
                    // Warm starts: an arbitrary assignment (pairs not allowed, repeated columns
                    // and free rows among them) must be repaired to a maximum matching.
                    let initial: Vec<usize> = (0..rows)
                        .map(|r| {
                            if coin(20) {
                                NONE
                            } else {
                                (r * 3 + p as usize) % columns
                            }
                        })
                        .collect();
                    let (size, matching) =
                        maximum_matching_from(rows, columns, neighbours, Some(&initial));
                    assert_eq!(size, expected, "warm {rows}x{columns} p={p}");
                    let used: Vec<usize> =
                        matching.iter().copied().filter(|&c| c != NONE).collect();
                    assert_eq!(used.len(), size);
                    let mut distinct = used.clone();
                    distinct.sort_unstable();
                    distinct.dedup();
                    assert_eq!(distinct.len(), size, "a column used twice");
                    for (r, &c) in matching.iter().enumerate() {
                        assert!(c == NONE || allowed[r * columns + c], "a pair not allowed");
                    }
                }
            }
        }
    }

    /// Kuhn's method (one augmenting path per row, by depth-first search): the textbook
    /// reference for larger graphs than the brute force reaches.
    fn kuhn_matching(rows: usize, columns: usize, adjacency: &[Vec<usize>]) -> usize {
        fn augment(
            r: usize,
            adjacency: &[Vec<usize>],
            seen: &mut [bool],
            row_of: &mut [usize],
        ) -> bool {
            for &c in &adjacency[r] {
                if !seen[c] {
                    seen[c] = true;
                    if row_of[c] == NONE || augment(row_of[c], adjacency, seen, row_of) {
                        row_of[c] = r;
                        return true;
                    }
                }
            }
            false
        }
        let mut row_of = vec![NONE; columns];
        (0..rows)
            .filter(|&r| augment(r, adjacency, &mut vec![false; columns], &mut row_of))
            .count()
    }

    #[test]
    fn matching_size_against_kuhn_on_larger_graphs() {
        // Sparse random graphs, and banded ones whose augmenting paths are long and of many
        // lengths (a row may take its own column or the next few, some rows a far one too, each
        // row's list in random order so that the greedy start takes conflicting columns).
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        for case in 0..40 {
            let rows = 50 + 10 * case;
            let columns = rows + case % 3;
            let adjacency: Vec<Vec<usize>> = (0..rows)
                .map(|r| {
                    let mut list: Vec<usize> = if case % 2 == 0 {
                        (0..1 + case % 4)
                            .map(|_| rng.random_range(0..columns))
                            .collect()
                    } else {
                        let width = 1 + case % 3;
                        (r..(r + width).min(columns)).collect()
                    };
                    if rng.random_range(0..10u32) == 0 {
                        list.push(rng.random_range(0..columns));
                    }
                    list.sort_unstable();
                    list.dedup();
                    for i in (1..list.len()).rev() {
                        list.swap(i, rng.random_range(0..=i));
                    }
                    list
                })
                .collect();
            let expected = kuhn_matching(rows, columns, &adjacency);
            let (size, matching) =
                maximum_matching_from(rows, columns, |r| adjacency[r].iter().copied(), None);
            assert_eq!(size, expected, "case {case}");
            let mut used: Vec<usize> = matching.iter().copied().filter(|&c| c != NONE).collect();
            assert_eq!(used.len(), size);
            used.sort_unstable();
            used.dedup();
            assert_eq!(used.len(), size, "case {case}: a column used twice");
            for (r, &c) in matching.iter().enumerate() {
                assert!(
                    c == NONE || adjacency[r].contains(&c),
                    "case {case}: not allowed"
                );
            }
        }
    }

    #[test]
    fn long_augmenting_paths_do_not_overflow() {
        // A staircase: row r < n-1 may take columns r and r+1, the last row only column 0. The
        // greedy start gives row r column r, so the last row needs one augmenting path through
        // every other row, n deep.
        let n = 3_000;
        let size = maximum_matching(n, n, |r| {
            if r == n - 1 { vec![0] } else { vec![r, r + 1] }.into_iter()
        });
        assert_eq!(size, n);
    }
}
