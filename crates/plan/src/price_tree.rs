//! The search behind the sparse solver's certificate: for one row, every column whose reduced
//! cost `cost(d(row, column)) - u_row - v_column` is below a threshold, over *all* columns.
//!
//! A k-d tree over the columns whose nodes keep their bounding box and the largest column price
//! inside. A node cannot hold a pair below the threshold when `cost(box distance) - max price`
//! is not below it (the cost grows with the distance), so whole regions are skipped. This is the
//! per-region bound: a row is compared with the prices near it, not with the largest price
//! anywhere, which for distance costs is hundreds of metres too loose (the prices of a
//! kilometre-wide problem span that much).

use regroup_core::Point;

/// Columns per leaf.
const LEAF: usize = 8;

#[derive(Debug, Clone)]
struct Node {
    low: [f64; 3],
    high: [f64; 3],
    /// The columns of this node are `order[start..end]`.
    start: usize,
    end: usize,
    /// Children (both or neither).
    children: Option<(usize, usize)>,
}

/// A k-d tree over column positions with the largest price per node.
#[derive(Debug, Clone)]
pub(crate) struct PriceTree {
    nodes: Vec<Node>,
    /// Column indices in tree order.
    order: Vec<usize>,
    /// Positions in tree order.
    points: Vec<[f64; 3]>,
    /// Prices in tree order (set by [`PriceTree::set_prices`]).
    prices: Vec<f64>,
    /// The largest price of each node.
    max_price: Vec<f64>,
}

impl PriceTree {
    /// The tree over `columns` (prices all zero until [`PriceTree::set_prices`]).
    pub(crate) fn new(columns: &[Point]) -> Self {
        let mut order: Vec<usize> = (0..columns.len()).collect();
        let mut nodes = Vec::with_capacity(2 * columns.len() / LEAF + 1);
        let position = |c: usize| [columns[c].x, columns[c].y, columns[c].z];
        build(&mut nodes, &mut order, 0, columns.len(), &position);
        let points = order.iter().map(|&c| position(c)).collect();
        let max_price = vec![0.0; nodes.len()];
        PriceTree {
            nodes,
            prices: vec![0.0; order.len()],
            order,
            points,
            max_price,
        }
    }

    /// Takes the column prices `price[column]` and updates every node's maximum.
    pub(crate) fn set_prices(&mut self, price: &[f64]) {
        for (slot, &c) in self.prices.iter_mut().zip(&self.order) {
            *slot = price[c];
        }
        // Children come after their parent in `nodes`, so a reverse pass sees them first.
        for i in (0..self.nodes.len()).rev() {
            self.max_price[i] = match self.nodes[i].children {
                Some((a, b)) => self.max_price[a].max(self.max_price[b]),
                None => self.prices[self.nodes[i].start..self.nodes[i].end]
                    .iter()
                    .copied()
                    .fold(f64::NEG_INFINITY, f64::max),
            };
        }
    }

    /// Calls `found(column, reduced cost)` for every column whose reduced cost
    /// `cost_of(|column - from|) - row_price - price(column)` is below `threshold`, and returns
    /// the smallest reduced cost among the pairs it examined (`+inf` if none). Every pair it did
    /// not examine has a reduced cost of at least `threshold`. `cost_of` must not decrease with
    /// the distance.
    pub(crate) fn below(
        &self,
        from: Point,
        row_price: f64,
        threshold: f64,
        cost_of: &impl Fn(f64) -> f64,
        mut found: impl FnMut(usize, f64),
    ) -> f64 {
        let p = [from.x, from.y, from.z];
        let mut smallest = f64::INFINITY;
        let mut stack = vec![0usize];
        while let Some(i) = stack.pop() {
            let node = &self.nodes[i];
            // The box distance is at most every member's distance (the same rounded operations
            // on smaller magnitudes), so this bound is sound.
            if cost_of(self.box_distance(i, &p)) - row_price - self.max_price[i] >= threshold {
                continue;
            }
            match node.children {
                Some((a, b)) => {
                    stack.push(a);
                    stack.push(b);
                }
                None => {
                    for t in node.start..node.end {
                        let q = self.points[t];
                        let d = Point::new(q[0] - p[0], q[1] - p[1], q[2] - p[2]).norm();
                        let reduced = cost_of(d) - row_price - self.prices[t];
                        smallest = smallest.min(reduced);
                        if reduced < threshold {
                            found(self.order[t], reduced);
                        }
                    }
                }
            }
        }
        smallest
    }
}

impl PriceTree {
    /// The distance from `p` to node `i`'s bounding box (0 inside it), metres.
    fn box_distance(&self, i: usize, p: &[f64; 3]) -> f64 {
        let node = &self.nodes[i];
        let mut gap2 = 0.0;
        for ((&x, &low), &high) in p.iter().zip(&node.low).zip(&node.high) {
            let gap = (low - x).max(x - high);
            if gap > 0.0 {
                gap2 += gap * gap;
            }
        }
        gap2.sqrt()
    }

    /// The `count` columns of least `cost_of(|column - from|) - price(column)`, least first
    /// (ties by column), found by best-first search: a node is opened only while its bound
    /// `cost(box distance) - max price` is below the `count`-th best so far. Gives the sparse
    /// solver's candidates when prices are known (a coarser problem's, see `sparse`).
    pub(crate) fn lowest(
        &self,
        from: Point,
        count: usize,
        cost_of: &impl Fn(f64) -> f64,
    ) -> Vec<(usize, f64)> {
        use std::cmp::Reverse;
        use std::collections::BinaryHeap;
        let p = [from.x, from.y, from.z];
        let bound = |i: usize| cost_of(self.box_distance(i, &p)) - self.max_price[i];
        // The best `count` so far, worst on top; and the nodes to open, best bound first.
        let mut best: BinaryHeap<(Key, usize)> = BinaryHeap::new();
        let mut open: BinaryHeap<Reverse<(Key, usize)>> = BinaryHeap::new();
        if count == 0 || self.nodes.is_empty() {
            return Vec::new();
        }
        open.push(Reverse((Key(bound(0)), 0)));
        while let Some(Reverse((Key(b), i))) = open.pop() {
            // Strictly above: a node whose bound ties the worst may hold a tie of lower column.
            if best.len() == count && best.peek().is_some_and(|&(Key(w), _)| b > w) {
                break;
            }
            match self.nodes[i].children {
                Some((l, r)) => {
                    open.push(Reverse((Key(bound(l)), l)));
                    open.push(Reverse((Key(bound(r)), r)));
                }
                None => {
                    for t in self.nodes[i].start..self.nodes[i].end {
                        let q = self.points[t];
                        let d = Point::new(q[0] - p[0], q[1] - p[1], q[2] - p[2]).norm();
                        let entry = (Key(cost_of(d) - self.prices[t]), self.order[t]);
                        if best.len() < count {
                            best.push(entry);
                        } else if best.peek().is_some_and(|top| entry < *top) {
                            best.pop();
                            best.push(entry);
                        }
                    }
                }
            }
        }
        let mut out: Vec<(usize, f64)> = best.into_iter().map(|(Key(v), c)| (c, v)).collect();
        out.sort_unstable_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
        out
    }
}

impl PriceTree {
    /// The column of least `cost_of(|column - from|) - price(column)` and that value (ties to
    /// the lowest column): [`PriceTree::lowest`] with a count of one, by depth-first branch and
    /// bound with the nearer child first and a stack on the stack instead of two heaps. The
    /// sparse solver asks this of every column (the coarse start's c-transform) and of every
    /// staying survivor (min-total's extended prices), 10^5 times per plan.
    pub(crate) fn least(&self, from: Point, cost_of: &impl Fn(f64) -> f64) -> Option<(usize, f64)> {
        if self.nodes.is_empty() {
            return None;
        }
        let p = [from.x, from.y, from.z];
        let bound = |i: usize| cost_of(self.box_distance(i, &p)) - self.max_price[i];
        // Depth-first with two pushes per level: never more than twice the depth (a balanced
        // tree of 2^64 leaves is 64 deep).
        let mut stack = [(0.0_f64, 0_usize); 130];
        let mut depth = 1;
        stack[0] = (bound(0), 0);
        let mut best: Option<(f64, usize)> = None;
        // Whether `(value, column)` comes before the best so far (values by `total_cmp`).
        let better = |best: Option<(f64, usize)>, value: f64, column: usize| {
            best.is_none_or(|(b, bc)| value.total_cmp(&b).then(column.cmp(&bc)).is_lt())
        };
        while depth > 0 {
            depth -= 1;
            let (b, i) = stack[depth];
            // Strictly above: a node whose bound ties the best may hold a tie of lower column.
            if best.is_some_and(|(w, _)| b.total_cmp(&w).is_gt()) {
                continue;
            }
            match self.nodes[i].children {
                Some((l, r)) => {
                    let (bl, br) = (bound(l), bound(r));
                    // The nearer child goes on top, to be opened first.
                    let (first, second) = if br.total_cmp(&bl).is_lt() {
                        ((br, r), (bl, l))
                    } else {
                        ((bl, l), (br, r))
                    };
                    stack[depth] = second;
                    stack[depth + 1] = first;
                    depth += 2;
                }
                None => {
                    for t in self.nodes[i].start..self.nodes[i].end {
                        let q = self.points[t];
                        let d = Point::new(q[0] - p[0], q[1] - p[1], q[2] - p[2]).norm();
                        let value = cost_of(d) - self.prices[t];
                        if better(best, value, self.order[t]) {
                            best = Some((value, self.order[t]));
                        }
                    }
                }
            }
        }
        best.map(|(value, column)| (column, value))
    }
}

/// An `f64` ordered by `total_cmp`, for the heaps of [`PriceTree::lowest`].
#[derive(Debug, Clone, Copy, PartialEq)]
struct Key(f64);

impl Eq for Key {}

impl PartialOrd for Key {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Key {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

/// Builds the subtree of `order[start..end]`, pushing its nodes (parent before children).
fn build(
    nodes: &mut Vec<Node>,
    order: &mut [usize],
    start: usize,
    end: usize,
    position: &impl Fn(usize) -> [f64; 3],
) -> usize {
    let mut low = [f64::INFINITY; 3];
    let mut high = [f64::NEG_INFINITY; 3];
    for &c in &order[start..end] {
        let q = position(c);
        for axis in 0..3 {
            low[axis] = low[axis].min(q[axis]);
            high[axis] = high[axis].max(q[axis]);
        }
    }
    let index = nodes.len();
    nodes.push(Node {
        low,
        high,
        start,
        end,
        children: None,
    });
    if end - start > LEAF {
        let axis = (0..3)
            .max_by(|&a, &b| (high[a] - low[a]).total_cmp(&(high[b] - low[b])))
            .unwrap_or(0);
        let middle = start + (end - start) / 2;
        order[start..end].select_nth_unstable_by(middle - start, |&a, &b| {
            position(a)[axis]
                .total_cmp(&position(b)[axis])
                .then(a.cmp(&b))
        });
        let left = build(nodes, order, start, middle, position);
        let right = build(nodes, order, middle, end, position);
        nodes[index].children = Some((left, right));
    }
    index
}

#[cfg(test)]
mod tests {
    use super::*;

    use rand::{RngExt, SeedableRng};

    use crate::test_points::scatter;

    /// `n` random columns with random prices in [-spread, 0], and the tree over them.
    fn priced(n: usize, seed: u64, spread: f64) -> (Vec<Point>, Vec<f64>, PriceTree) {
        let columns = scatter(n, 100.0, 10.0, seed);
        let mut tree = PriceTree::new(&columns);
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed + 100);
        let prices: Vec<f64> = (0..n).map(|_| -rng.random_range(0.0..spread)).collect();
        tree.set_prices(&prices);
        (columns, prices, tree)
    }

    /// Against brute force: the same columns below the threshold, for random prices, rows and
    /// both cost functions.
    #[test]
    fn finds_exactly_the_pairs_brute_force_finds() {
        let (columns, prices, tree) = priced(500, 3, 60.0);
        let rows = scatter(60, 100.0, 10.0, 4);
        let (mut some, mut all) = (0, 0);
        for squared in [false, true] {
            let cost_of = |d: f64| if squared { d * d } else { d };
            for (r, &p) in rows.iter().enumerate() {
                let row_price = (r as f64) - 30.0;
                let threshold = if r % 2 == 0 { 0.0 } else { 5.0 };
                let mut got = Vec::new();
                tree.below(p, row_price, threshold, &cost_of, |c, _| got.push(c));
                got.sort_unstable();
                let expected: Vec<usize> = (0..columns.len())
                    .filter(|&c| {
                        cost_of((columns[c] - p).norm()) - row_price - prices[c] < threshold
                    })
                    .collect();
                assert_eq!(got, expected, "row {r}, squared {squared}");
                some += got.len();
                all += columns.len();
            }
        }
        // Neither nothing nor everything below the thresholds: the pruning was put to work.
        assert!(some > 0 && some < all / 4, "{some} of {all}");
    }

    /// By brute force: the least reduced cost and its column (ties to the lowest column).
    fn all_least(
        columns: &[Point],
        prices: &[f64],
        p: Point,
        cost_of: &impl Fn(f64) -> f64,
    ) -> (usize, f64) {
        (0..columns.len())
            .map(|c| (c, cost_of((columns[c] - p).norm()) - prices[c]))
            .min_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)))
            .expect("columns")
    }

    /// Against brute force: the `count` least reduced costs, in order.
    #[test]
    fn lowest_are_the_least_reduced_costs() {
        let (columns, prices, tree) = priced(700, 5, 500.0);
        let rows = scatter(40, 100.0, 10.0, 6);
        for squared in [false, true] {
            let cost_of = |d: f64| if squared { d * d } else { d };
            for (r, &p) in rows.iter().enumerate() {
                let count = 1 + r % 17;
                let got = tree.lowest(p, count, &cost_of);
                assert_eq!(
                    tree.least(p, &cost_of),
                    Some(all_least(&columns, &prices, p, &cost_of))
                );
                let mut all: Vec<(usize, f64)> = (0..columns.len())
                    .map(|c| (c, cost_of((columns[c] - p).norm()) - prices[c]))
                    .collect();
                all.sort_unstable_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
                all.truncate(count);
                assert_eq!(got, all, "row {r}, squared {squared}");
            }
        }
        assert!(tree.lowest(rows[0], 0, &|d| d).is_empty());
        assert!(PriceTree::new(&[]).least(rows[0], &|d| d).is_none());
        assert_eq!(tree.lowest(rows[0], 5000, &|d| d).len(), columns.len());
    }

    /// Ties: on a unit grid with equal prices a point at a cell's centre is equally far from
    /// four columns (and a point on the grid from one); both searches take the lowest column.
    #[test]
    fn least_takes_the_lowest_column_of_a_tie() {
        let columns: Vec<Point> = (0..400)
            .map(|c| Point::new((c % 20) as f64, (c / 20) as f64, 0.0))
            .collect();
        let prices = vec![-3.0; columns.len()];
        let mut tree = PriceTree::new(&columns);
        tree.set_prices(&prices);
        for (x, y) in [
            (4.5, 7.5),
            (0.5, 0.5),
            (19.0, 3.0),
            (10.5, 19.5),
            (-2.0, 30.0),
        ] {
            let p = Point::new(x, y, 0.0);
            let expected = all_least(&columns, &prices, p, &|d| d);
            assert_eq!(tree.least(p, &|d| d), Some(expected));
            assert_eq!(tree.lowest(p, 1, &|d| d), vec![expected]);
        }
    }
}
