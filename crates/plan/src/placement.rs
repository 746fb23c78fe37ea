//! `--placement translate`: the planner also chooses where the formation goes, a translation
//! of all its slots minimising the planner's objective jointly with the assignment.
//!
//! - capt (sum of squares) with the paper's fill (slots 1..N, every one taken): **exact and
//!   global, in closed form.** For an assignment π and a translation t the objective is
//!   Σ |s_i - g_π(i) - t|^2, whose minimum over t is at t = mean(s) - mean(g_π); and when every
//!   slot is taken, mean(g_π) is the mean of all N slots whatever π is. So one translation, the
//!   one that puts the slots' centroid on the survivors', is optimal for every assignment at
//!   once, and capt on the translated formation is the joint optimum.
//! - capt with `--fill best`, and min-total (Σ |s_i - g_π(i) - t|): **local, not global.**
//!   Alternation, from the formation where it is and from the translation that puts the
//!   centroid of slots 1..N on the survivors' (the better kept): the optimal assignment for the current translation, then the optimal translation for that assignment (the centroid rule for
//!   capt; for min-total the geometric median of the moves s_i - g_π(i), by Weiszfeld's
//!   iteration), until the objective stops falling. Each step can only lower the objective, so
//!   the result is never worse than the fixed formation, but the joint problem is not convex in
//!   (π, t) and the alternation can stop at a local optimum.
//! - min-max, min-energy and the paper's planners: not yet; refused with a reason.
//!
//! A translation keeps every spacing, so the placed scenario satisfies the scenario's
//! separation, and the plan on it gets the same certificate as any plan.

use regroup_core::{Point, Scenario};

use crate::error::PlanError;
use crate::problem::{FillPolicy, Problem};
use crate::{Planner, PlannerKind};

/// Where the formation goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Placement {
    /// Where the scenario puts it (the paper).
    #[default]
    Fixed,
    /// Moved by the translation that, with the assignment, minimises the planner's objective.
    Translate,
}

impl Placement {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Fixed => "fixed",
            Placement::Translate => "translate",
        }
    }
}

/// A formation placed for a planner.
#[derive(Debug, Clone)]
pub struct Placed {
    /// The scenario with its formation moved (the drones where they were).
    pub scenario: Scenario,
    /// The translation of every slot, m.
    pub translation: Point,
    /// The planner's objective with the formation where it was (sum of squares in m^2 for
    /// capt, D_T in m for min-total).
    pub objective_fixed: f64,
    /// ... and placed.
    pub objective_placed: f64,
    /// Whether the placement is the proven joint optimum (capt with fill `first`), not a local
    /// one.
    pub global: bool,
}

/// Alternation rounds at most (each lowers the objective or ends it).
const MAX_ROUNDS: usize = 100;

/// Places `scenario`'s formation for `planner` under `fill` (see the module's documentation
/// for what is exact).
pub fn translate(
    scenario: &Scenario,
    planner: PlannerKind,
    fill: FillPolicy,
) -> Result<Placed, PlanError> {
    let objective = |plan: &crate::Plan| match planner {
        PlannerKind::Capt => plan.sum_squared_distance,
        _ => plan.total_distance,
    };
    if !matches!(planner, PlannerKind::Capt | PlannerKind::MinTotal) {
        return Err(PlanError::InvalidParameter {
            parameter: "--placement",
            reason: format!(
                "translate is implemented for capt and min-total, not yet for {planner}"
            ),
        });
    }
    let chosen = planner.with_defaults();
    let fixed = chosen.plan(scenario, fill)?;
    let objective_fixed = objective(&fixed);
    let problem = Problem::new(scenario, fill);
    if problem.rows() == 0 {
        return Ok(Placed {
            scenario: scenario.clone(),
            translation: Point::zeros(),
            objective_fixed,
            objective_placed: objective_fixed,
            global: true,
        });
    }
    if planner == PlannerKind::Capt && fill == FillPolicy::First {
        let translation = mean(&problem.starts) - mean(&problem.targets);
        let placed = scenario.with_formation_translated(translation);
        let plan = chosen.plan(&placed, fill)?;
        return Ok(Placed {
            scenario: placed,
            translation,
            objective_fixed,
            objective_placed: objective(&plan),
            global: true,
        });
    }
    // Alternation from two starts, the better kept: the formation where it is, and the centroid
    // of slots 1..N on the survivors' (a heuristic start under --fill best) (after failures most survivors sit on their slots, so from where
    // the formation is the median of the moves is often no move at all).
    let centroid = mean(&problem.starts) - mean(&problem.targets[..problem.rows()]);
    let mut best = (Point::zeros(), objective_fixed);
    for start in [Point::zeros(), centroid] {
        let found = alternate(scenario, &chosen, fill, start, &objective)?;
        if found.1 < best.1 * (1.0 - 1e-12) {
            best = found;
        }
    }
    Ok(Placed {
        scenario: scenario.with_formation_translated(best.0),
        translation: best.0,
        objective_fixed,
        objective_placed: best.1,
        global: false,
    })
}

/// The alternation from the translation `start`: the optimal assignment for the translation,
/// then the optimal translation for the assignment, until the objective stops falling. Returns
/// the translation and its objective.
fn alternate(
    scenario: &Scenario,
    chosen: &crate::PlannerChoice,
    fill: FillPolicy,
    start: Point,
    objective: &dyn Fn(&crate::Plan) -> f64,
) -> Result<(Point, f64), PlanError> {
    let mut translation = start;
    let mut plan = chosen.plan(&scenario.with_formation_translated(start), fill)?;
    let mut best = objective(&plan);
    let slots = scenario.formation().slots();
    for _ in 0..MAX_ROUNDS {
        // Every survivor's move to its slot of the formation as it is now placed (zero for
        // those on their slot).
        let moves: Vec<Point> = plan
            .assignment
            .iter()
            .map(|t| scenario.positions()[t.drone] - (slots[t.slot] + translation))
            .collect();
        // The optimal translation for this assignment, on top of the current one.
        let step = match chosen.kind() {
            PlannerKind::Capt => mean(&moves),
            _ => geometric_median(&moves),
        };
        let candidate = translation + step;
        let next = chosen.plan(&scenario.with_formation_translated(candidate), fill)?;
        let value = objective(&next);
        if value >= best * (1.0 - 1e-12) || value.is_nan() {
            break;
        }
        (translation, best, plan) = (candidate, value, next);
    }
    Ok((translation, best))
}

fn mean(points: &[Point]) -> Point {
    points.iter().fold(Point::zeros(), |a, p| a + p) / points.len() as f64
}

/// The point of least total distance to `points` (Weiszfeld's iteration from their mean, with
/// the usual guard at a data point), to 1e-9 m or 1,000 iterations.
fn geometric_median(points: &[Point]) -> Point {
    let total = |y: &Point| points.iter().map(|p| (p - y).norm()).sum::<f64>();
    let mut y = mean(points);
    for _ in 0..1_000 {
        let (mut weighted, mut weights) = (Point::zeros(), 0.0);
        for p in points {
            let d = (p - y).norm();
            if d > 1e-12 {
                weighted += p / d;
                weights += 1.0 / d;
            }
        }
        if weights == 0.0 {
            break;
        }
        let next = weighted / weights;
        // A step onto a data point can stall Weiszfeld's iteration: keep the better of the two.
        let next = if total(&next) <= total(&y) { next } else { y };
        if (next - y).norm() < 1e-9 {
            y = next;
            break;
        }
        y = next;
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_points::{apart, brute_force, planar_scenario as scenario};
    use rand::SeedableRng;

    /// Every assignment (brute force) at every translation of a grid, for the least sum of
    /// squares: no grid point beats the closed form, and the closed form is what it says.
    #[test]
    fn capt_translation_is_the_brute_force_optimum_over_a_grid() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..12 {
            let n = 4 + case % 3;
            let slots = apart(&mut rng, n, 12.0, 0.0);
            let positions = apart(&mut rng, n, 12.0, 5.0);
            let s = scenario(&slots, &positions, vec![n as i64]);
            let placed = translate(&s, PlannerKind::Capt, FillPolicy::First).unwrap();
            assert!(placed.global);
            let problem = Problem::new(&s, FillPolicy::First);
            let at = |t: Point| -> f64 {
                brute_force(problem.rows(), problem.columns(), &|r, c| {
                    (problem.starts[r] - problem.targets[c] - t).norm_squared()
                })
            };
            assert!((at(placed.translation) - placed.objective_placed).abs() < 1e-9);
            assert!(placed.objective_placed <= placed.objective_fixed + 1e-9);
            // A 0.1 m grid 3 m around the answer, and around the origin.
            for centre in [placed.translation, Point::zeros()] {
                for i in -30..=30 {
                    for j in -30..=30 {
                        let t = centre + Point::new(0.1 * f64::from(i), 0.1 * f64::from(j), 0.0);
                        assert!(
                            at(t) >= placed.objective_placed - 1e-9,
                            "case {case}: {t:?} gives {} < {}",
                            at(t),
                            placed.objective_placed
                        );
                    }
                }
            }
        }
    }

    /// min-total's alternation on a case whose optimum is known in closed form: survivors that
    /// are the formation shifted 3 m east (D_T 12 m where it is, 0 moved by the shift).
    #[test]
    fn min_total_translation_finds_the_shifted_square() {
        // Survivors 3 m east of a square of slots, one failed: moving the square east is best.
        let slots = [[0.0, 0.0], [4.0, 0.0], [0.0, 4.0], [4.0, 4.0], [8.0, 0.0]];
        let positions = [[3.0, 0.0], [7.0, 0.0], [3.0, 4.0], [7.0, 4.0], [11.0, 0.0]];
        let s = scenario(&slots, &positions, vec![5]);
        let placed = translate(&s, PlannerKind::MinTotal, FillPolicy::First).unwrap();
        assert!(!placed.global);
        assert!(placed.objective_fixed > 11.9, "{}", placed.objective_fixed);
        // The four survivors can sit exactly on the moved square: D_T 0.
        assert!(
            placed.objective_placed < 1e-6,
            "{}",
            placed.objective_placed
        );
        assert!((placed.translation - Point::new(3.0, 0.0, 0.0)).norm() < 1e-6);
        let plan = PlannerKind::MinTotal
            .with_defaults()
            .plan(&placed.scenario, FillPolicy::First)
            .unwrap();
        assert!(plan.total_distance < 1e-6);
    }

    #[test]
    fn other_planners_are_refused_with_a_reason() {
        let s = regroup_core::load("paper-s1-c1").unwrap();
        let err = translate(&s, PlannerKind::MinMax, FillPolicy::First).unwrap_err();
        assert!(err.is_input_error());
        assert!(err.to_string().contains("capt and min-total"), "{err}");
    }
}
