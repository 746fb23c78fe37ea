//! The spatial indexes regroup's searches share: a grid of cubic cells (for "every pair within a
//! distance": scenario validation, min-max's pairs within the bottleneck, the separation
//! certificate's slices) and a k-d tree (for "the nearest few": min-max's bound, the sparse
//! solver's candidate slots).
//!
//! Each was written three or two times before, once per caller; one implementation of each now
//! serves them all. The grid hashes points into cells, each cell's points in a linked list (no
//! allocation per cell), with a dense table when the occupied box has few cells and a hash map
//! otherwise. The k-d tree is kiddo's, wrapped so that its callers share one build and one error.

use rustc_hash::FxHashMap;

use crate::Point;

/// Points hashed into cubic cells of one side.
///
/// Cell coordinates saturate for points very far out; such points share a cell, which costs
/// speed but never correctness.
#[derive(Debug, Clone)]
pub struct CellGrid {
    cell: f64,
    cells: Vec<[i64; 3]>,
    heads: Heads,
    /// The next point in the same cell, `u32::MAX` at the end.
    next: Vec<u32>,
}

#[derive(Debug, Clone)]
enum Heads {
    Dense {
        origin: [i64; 3],
        extent: [i64; 3],
        first: Vec<u32>,
    },
    Sparse(FxHashMap<[i64; 3], u32>),
}

const END: u32 = u32::MAX;

impl CellGrid {
    /// `points` in cells of side `cell` metres (positive and finite).
    ///
    /// # Panics
    /// With `u32::MAX` points or more (the cells' lists are `u32` indices: some 100 GB of
    /// points, far beyond any swarm).
    pub fn new(points: &[Point], cell: f64) -> CellGrid {
        debug_assert!(cell > 0.0 && cell.is_finite());
        assert!(
            points.len() < END as usize,
            "a cell grid holds fewer than 2^32 - 1 points"
        );
        let cells: Vec<[i64; 3]> = points.iter().map(|p| cell_of(p, cell)).collect();
        let (lo, hi) = cells
            .iter()
            .fold(([i64::MAX; 3], [i64::MIN; 3]), |(lo, hi), c| {
                (
                    std::array::from_fn(|d| lo[d].min(c[d])),
                    std::array::from_fn(|d| hi[d].max(c[d])),
                )
            });
        let extent: [i64; 3] =
            std::array::from_fn(|d| hi[d].saturating_sub(lo[d]).saturating_add(1));
        let volume = extent
            .iter()
            .try_fold(1_i64, |v, &e| v.checked_mul(e))
            .unwrap_or(i64::MAX);
        let mut next = vec![END; points.len()];
        let heads = if !points.is_empty() && volume <= 4 * points.len() as i64 + 64 {
            let mut first = vec![END; volume as usize];
            for (k, c) in cells.iter().enumerate() {
                let i = dense_index(lo, extent, c);
                next[k] = first[i];
                first[i] = k as u32;
            }
            Heads::Dense {
                origin: lo,
                extent,
                first,
            }
        } else {
            let mut first =
                FxHashMap::with_capacity_and_hasher(points.len(), rustc_hash::FxBuildHasher);
            for (k, c) in cells.iter().enumerate() {
                next[k] = first.insert(*c, k as u32).unwrap_or(END);
            }
            Heads::Sparse(first)
        };
        CellGrid {
            cell,
            cells,
            heads,
            next,
        }
    }

    /// The first point of cell `key` (`END` when empty).
    #[inline]
    fn head(&self, key: [i64; 3]) -> u32 {
        match &self.heads {
            Heads::Dense {
                origin,
                extent,
                first,
            } => {
                if (0..3).any(|d| {
                    key[d] < origin[d]
                        || i128::from(key[d]) - i128::from(origin[d]) >= i128::from(extent[d])
                }) {
                    END
                } else {
                    first[dense_index(*origin, *extent, &key)]
                }
            }
            Heads::Sparse(first) => first.get(&key).copied().unwrap_or(END),
        }
    }

    /// Calls `f(k)` for every point `k` of the cells within `reach` cells of `centre`'s cell
    /// (all 3 x 3 x 3 neighbours for `reach` 1), in no particular order.
    fn for_each_around(&self, centre: [i64; 3], reach: i64, mut f: impl FnMut(usize)) {
        for dz in -reach..=reach {
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    // Past the saturated edge there is no cell (and no cell is visited twice).
                    let (Some(x), Some(y), Some(z)) = (
                        centre[0].checked_add(dx),
                        centre[1].checked_add(dy),
                        centre[2].checked_add(dz),
                    ) else {
                        continue;
                    };
                    let mut k = self.head([x, y, z]);
                    while k != END {
                        f(k as usize);
                        k = self.next[k as usize];
                    }
                }
            }
        }
    }

    /// Calls `f(a)` for every point `a < b` in point `b`'s cell or a neighbouring one: every
    /// earlier point within one cell side of `b` (and some farther).
    pub fn for_each_earlier_neighbour(&self, b: usize, mut f: impl FnMut(usize)) {
        self.for_each_around(self.cells[b], 1, |a| {
            if a < b {
                f(a);
            }
        });
    }

    /// Calls `f(k)` for every point within `radius` metres of `p` (and some farther): those of
    /// the cells that a ball of that radius about `p` can reach.
    pub fn for_each_near(&self, p: &Point, radius: f64, mut f: impl FnMut(usize)) {
        let reach = (radius / self.cell).ceil().max(1.0);
        // A ball wider than the grid has points: every point, rather than empty cells.
        let cells = (2.0 * reach + 1.0).powi(3);
        if cells.is_nan() || cells > self.cells.len() as f64 {
            (0..self.cells.len()).for_each(f);
            return;
        }
        self.for_each_around(cell_of(p, self.cell), reach as i64, &mut f);
    }
}

fn cell_of(p: &Point, cell: f64) -> [i64; 3] {
    [
        (p.x / cell).floor() as i64,
        (p.y / cell).floor() as i64,
        (p.z / cell).floor() as i64,
    ]
}

fn dense_index(origin: [i64; 3], extent: [i64; 3], c: &[i64; 3]) -> usize {
    (((c[2] - origin[2]) * extent[1] + (c[1] - origin[1])) * extent[0] + (c[0] - origin[0]))
        as usize
}

/// Why a k-d tree could not be built (kiddo's reason, e.g. too many points in one place).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("the k-d tree of points could not be built: {0}")]
pub struct TreeError(String);

/// A k-d tree of points for nearest-neighbour queries (kiddo's immutable tree).
pub struct NearestTree {
    tree: kiddo::ImmutableKdTree<f64, 3>,
}

impl NearestTree {
    /// The tree of `points`.
    pub fn new(points: &[Point]) -> Result<NearestTree, TreeError> {
        let entries: Vec<[f64; 3]> = points.iter().map(|p| [p.x, p.y, p.z]).collect();
        kiddo::ImmutableKdTree::<f64, 3>::new_from_slice(&entries)
            .map(|tree| NearestTree { tree })
            .map_err(|e| TreeError(format!("{e:?}")))
    }

    /// The distance from `p` to the nearest point, metres.
    #[inline]
    pub fn nearest_distance(&self, p: &Point) -> f64 {
        self.tree
            .query(&[p.x, p.y, p.z])
            .nearest_one::<kiddo::SquaredEuclidean<f64>>()
            .execute()
            .distance
            .sqrt()
    }

    /// The indices of the `k` points nearest to `p` (all of them if there are fewer), ascending
    /// by index.
    #[inline]
    pub fn nearest_n(&self, p: &Point, k: std::num::NonZero<usize>) -> Vec<usize> {
        let mut list: Vec<usize> = self
            .tree
            .query(&[p.x, p.y, p.z])
            .nearest_n::<kiddo::SquaredEuclidean<f64>>(k)
            .execute()
            .into_iter()
            .map(|item| item.item as usize)
            .collect();
        list.sort_unstable();
        list
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{RngExt, SeedableRng};

    fn points(n: usize, side: f64, seed: u64) -> Vec<Point> {
        let mut rng = StdRng::seed_from_u64(seed);
        (0..n)
            .map(|_| {
                Point::new(
                    rng.random_range(-side..side),
                    rng.random_range(-side..side),
                    rng.random_range(-side / 4.0..side / 4.0),
                )
            })
            .collect()
    }

    /// Every pair within the cell side is visited by `for_each_earlier_neighbour`, and every
    /// point within a radius by `for_each_near`, against brute force, for dense and sparse
    /// tables (a tight cloud and one with far outliers).
    #[test]
    fn grids_find_every_close_point_as_brute_force_does() {
        for (seed, side, outlier) in [(1, 5.0, false), (2, 50.0, false), (3, 5.0, true)] {
            let mut pts = points(300, side, seed);
            if outlier {
                pts.push(Point::new(1e9, -1e9, 3.0));
                pts.push(Point::new(-1e12, 0.0, 0.0));
            }
            for cell in [0.7, 2.5] {
                let grid = CellGrid::new(&pts, cell);
                for b in 0..pts.len() {
                    let mut seen = Vec::new();
                    grid.for_each_earlier_neighbour(b, |a| seen.push(a));
                    for a in 0..b {
                        if (pts[a] - pts[b]).norm() <= cell {
                            assert!(seen.contains(&a), "seed {seed} cell {cell}: {a} {b}");
                        }
                    }
                    assert!(seen.iter().all(|&a| a < b));
                }
                let query = Point::new(0.3, -0.2, 0.1);
                for radius in [0.5, 3.0, 7.5] {
                    let mut seen = Vec::new();
                    grid.for_each_near(&query, radius, |k| seen.push(k));
                    for (k, p) in pts.iter().enumerate() {
                        if (p - query).norm() <= radius {
                            assert!(seen.contains(&k), "radius {radius}: point {k}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn the_tree_finds_the_nearest_as_brute_force_does() {
        let pts = points(500, 20.0, 7);
        let tree = NearestTree::new(&pts).unwrap();
        for q in points(50, 25.0, 8) {
            let mut by_distance: Vec<(f64, usize)> = pts
                .iter()
                .enumerate()
                .map(|(k, p)| ((p - q).norm(), k))
                .collect();
            by_distance.sort_by(|a, b| a.partial_cmp(b).unwrap());
            assert!((tree.nearest_distance(&q) - by_distance[0].0).abs() < 1e-9);
            let mut five: Vec<usize> = by_distance[..5].iter().map(|e| e.1).collect();
            five.sort_unstable();
            assert_eq!(tree.nearest_n(&q, std::num::NonZero::new(5).unwrap()), five);
        }
    }
}
