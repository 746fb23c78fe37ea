//! The smallest ball enclosing a set of points: for min-max's `--placement translate`, where the
//! translation that minimises the longest move of a fixed assignment is the centre of the
//! smallest ball around the moves (each survivor's position minus its slot's).
//!
//! Welzl's algorithm in Gärtner's move-to-front form: the ball of a prefix of the points with a
//! support set of at most 4 on its boundary; a point outside joins the support, the prefix before
//! it is solved again with it, and it moves to the front of the list. The recursion is at most
//! 4 deep (the support's size), whatever the number of points; the points are taken in their
//! given order, so the answer is deterministic.

use nalgebra::{Matrix3, Vector3};
use regroup_core::Point;

/// A ball: its centre and radius, m (radius < 0: the empty ball).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Ball {
    pub(crate) centre: Point,
    pub(crate) radius: f64,
}

impl Ball {
    const EMPTY: Ball = Ball {
        centre: Point::new(0.0, 0.0, 0.0),
        radius: -1.0,
    };

    /// Whether `p` is inside, up to a relative 1e-12 of the radius (rounding).
    fn contains(&self, p: &Point) -> bool {
        self.radius >= 0.0 && (p - self.centre).norm() <= self.radius * (1.0 + 1e-12) + 1e-15
    }
}

/// The smallest ball holding every point of `points` (the empty ball for none).
pub(crate) fn enclosing_ball(points: &[Point]) -> Ball {
    let mut list = points.to_vec();
    let mut support = Vec::with_capacity(4);
    move_to_front(&mut list, points.len(), &mut support)
}

/// The smallest ball holding `list[..end]` with every point of `support` on its boundary.
fn move_to_front(list: &mut [Point], end: usize, support: &mut Vec<Point>) -> Ball {
    let mut ball = through(support);
    if support.len() == 4 {
        return ball;
    }
    for i in 0..end {
        if !ball.contains(&list[i]) {
            support.push(list[i]);
            ball = move_to_front(list, i, support);
            support.pop();
            list[..=i].rotate_right(1);
        }
    }
    ball
}

/// The smallest ball with all of `support` (0 to 4 points) on its boundary: its centre lies in
/// their affine hull, equidistant from them. Points in a degenerate position (three on a line,
/// four on a circle) leave the system singular; the ball of all but the last is then widened to
/// reach it, which still holds them all.
fn through(support: &[Point]) -> Ball {
    match support {
        [] => Ball::EMPTY,
        [p] => Ball {
            centre: *p,
            radius: 0.0,
        },
        [first, rest @ ..] => {
            // centre = first + Σ a_j (q_j - first), with (q_j - first)·(centre - first) =
            // |q_j - first|^2 / 2 for every j: a k x k Gram system.
            let k = rest.len();
            let edges: Vec<Vector3<f64>> = rest.iter().map(|q| q - first).collect();
            let mut gram = Matrix3::zeros();
            let mut rhs = Vector3::zeros();
            for a in 0..k {
                for b in 0..k {
                    gram[(a, b)] = edges[a].dot(&edges[b]);
                }
                rhs[a] = 0.5 * edges[a].norm_squared();
            }
            for a in k..3 {
                gram[(a, a)] = 1.0;
            }
            let scale = edges.iter().map(|e| e.norm_squared()).fold(0.0, f64::max);
            let solved = gram
                .lu()
                .solve(&rhs)
                .filter(|x| x.iter().all(|v| v.is_finite()));
            let centre =
                solved.map(|x| first + (0..k).map(|a| edges[a] * x[a]).sum::<Vector3<f64>>());
            match centre {
                Some(c)
                    if support.iter().all(|p| {
                        ((p - c).norm() - (first - c).norm()).abs() <= 1e-9 * scale.sqrt()
                    }) =>
                {
                    Ball {
                        centre: c,
                        radius: support.iter().map(|p| (p - c).norm()).fold(0.0, f64::max),
                    }
                }
                _ => {
                    let inner = through(&support[..support.len() - 1]);
                    let last = support[support.len() - 1];
                    Ball {
                        radius: inner.radius.max((last - inner.centre).norm()),
                        ..inner
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    /// Against brute force in the plane: the smallest enclosing circle is the smallest of the
    /// circles on two points as a diameter and through three points that hold every point.
    #[test]
    fn the_ball_is_the_brute_force_smallest_in_the_plane() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for case in 0..200 {
            let n = 1 + case % 9;
            let points: Vec<Point> = (0..n)
                .map(|_| {
                    Point::new(
                        rng.random_range(-5.0..5.0),
                        rng.random_range(-5.0..5.0),
                        2.0,
                    )
                })
                .collect();
            let ball = enclosing_ball(&points);
            let holds = |b: &Ball| {
                points
                    .iter()
                    .all(|p| (p - b.centre).norm() <= b.radius * (1.0 + 1e-9) + 1e-12)
            };
            assert!(holds(&ball), "case {case}");
            let mut best = if n == 1 { 0.0 } else { f64::INFINITY };
            for i in 0..n {
                for j in i + 1..n {
                    let c = Ball {
                        centre: (points[i] + points[j]) / 2.0,
                        radius: (points[i] - points[j]).norm() / 2.0,
                    };
                    if holds(&c) {
                        best = f64::min(best, c.radius);
                    }
                    for l in j + 1..n {
                        let c = through(&[points[i], points[j], points[l]]);
                        if holds(&c) {
                            best = f64::min(best, c.radius);
                        }
                    }
                }
            }
            assert!(
                (ball.radius - best).abs() <= 1e-9 * best.max(1.0),
                "case {case}: {} against {best}",
                ball.radius
            );
        }
    }

    /// In 3D: no point of a fine grid of centres around the answer gives a smaller ball, and
    /// the ball holds every point.
    #[test]
    fn no_nearby_centre_gives_a_smaller_ball_in_space() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        for case in 0..30 {
            let n = 2 + case % 12;
            let points: Vec<Point> = (0..n)
                .map(|_| {
                    Point::new(
                        rng.random_range(-5.0..5.0),
                        rng.random_range(-5.0..5.0),
                        rng.random_range(-5.0..5.0),
                    )
                })
                .collect();
            let ball = enclosing_ball(&points);
            let radius_at = |c: &Point| points.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
            assert!(
                (radius_at(&ball.centre) - ball.radius).abs() < 1e-9,
                "case {case}"
            );
            for i in -5..=5 {
                for j in -5..=5 {
                    for k in -5..=5 {
                        let c = ball.centre
                            + Point::new(f64::from(i), f64::from(j), f64::from(k)) * 0.01;
                        assert!(radius_at(&c) >= ball.radius - 1e-9, "case {case}: {c:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn degenerate_sets_still_get_a_ball_that_holds_them() {
        // On a line, repeated points, a square (four on a circle), one point, none.
        let line: Vec<Point> = (0..7).map(|k| Point::new(f64::from(k), 0.0, 0.0)).collect();
        let b = enclosing_ball(&line);
        assert!(
            (b.radius - 3.0).abs() < 1e-12 && (b.centre - Point::new(3.0, 0.0, 0.0)).norm() < 1e-12
        );
        let same = vec![Point::new(1.0, 2.0, 3.0); 5];
        assert!(enclosing_ball(&same).radius.abs() < 1e-15);
        let square = [
            Point::new(0.0, 0.0, 0.0),
            Point::new(2.0, 0.0, 0.0),
            Point::new(2.0, 2.0, 0.0),
            Point::new(0.0, 2.0, 0.0),
        ];
        let b = enclosing_ball(&square);
        assert!((b.radius - 2.0_f64.sqrt()).abs() < 1e-12, "{b:?}");
        assert!(enclosing_ball(&[]).radius < 0.0);
    }
}
