//! `--placement translate` and `--placement free`: the planner also chooses where the
//! formation goes, jointly with the assignment: a translation of all its slots (`translate`),
//! or a similarity, s -> pivot + t + λ R_z(θ) (s - pivot) with the pivot the slots' centroid,
//! a rotation θ about the vertical axis and a uniform scale λ within `--scale-range` (`free`).
//!
//! - capt (sum of squares) with `translate` and the paper's fill (slots 1..N, every one taken):
//!   **exact and global, in closed form.** For an assignment π and a translation t the objective
//!   is Σ |s_i - g_π(i) - t|^2, whose minimum over t is at t = mean(s) - mean(g_π); and when every
//!   slot is taken, mean(g_π) is the mean of all N slots whatever π is. So one translation, the
//!   one that puts the slots' centroid on the survivors', is optimal for every assignment at
//!   once, and capt on the translated formation is the joint optimum.
//! - Everything else (capt with `--fill best`, min-total, and `free` for both): **local, not
//!   global.** Alternation: the optimal assignment for the current placement, then the optimal
//!   placement for that assignment, until the objective stops falling. For a fixed assignment
//!   the placement is exact: for the sum of squares a weighted Procrustes fit in closed form
//!   (centroids; θ = atan2 of the horizontal cross and dot sums; λ the least-squares scale,
//!   clamped to its range, which is optimal because the objective is a parabola in λ and the
//!   best θ does not depend on λ); for min-total's sum of distances iteratively reweighted
//!   Procrustes fits (Weiszfeld's iteration generalised; each fit minimises a majorizer, so the
//!   sum never rises). Each alternation step can only lower the objective, so the result is
//!   never worse than the fixed formation; the joint problem is not convex in (π, placement) and
//!   the alternation can stop at a local optimum, which several starts make rarer: the formation
//!   where it is, the centroid of slots 1..N on the survivors', and for `free` that start turned
//!   by every 30 degrees, at the scale range's ends too.
//! - min-max with `translate`: **local**. For a fixed assignment the translation minimising
//!   the longest move is the centre of the smallest ball around the moves
//!   (Welzl's algorithm); the alternation with the bottleneck assignment stalls where the
//!   longest move's kinks meet, so a compass search on the translation follows it (every point
//!   planned exactly), then the alternation again.
//! - min-max with `free`: **local**. Per assignment, Lawson's iteration (reweighted Procrustes
//!   fits whose weights grow with the residuals) for the turn and scale and the smallest ball
//!   for the translation; the compass search then moves the turn and scale too.
//! - min-energy (its E under the paper's step reference) with `translate` and `free`: **local**.
//!   For a fixed assignment the placement of least table E (a sum of [`EnergyTable::energy`]
//!   lookups: continuous in the placement, piecewise linear in ln L and the heading, no closed
//!   form) by a compass search, alternated with min-energy's exact assignment. Each trial plan
//!   uses the table that reaches its own longest possible move, so on formations wider than
//!   the table's 48 m a placement that stretches that move past a length knot flies a table of
//!   its own (1-3 s, cached). Not under the synchronized reference, whose table depends on the
//!   plan's longest move (every trial placement would fly one).
//! - The paper's planners: refused with a reason.
//!
//! [`EnergyTable::energy`]: regroup_sim::energy::EnergyTable::energy
//!
//! A translation or a rotation keeps every spacing and a scale multiplies them all by λ, which
//! is bounded below so that the slots stay more than 2 r_d apart: the placed scenario satisfies
//! the scenario's separation, and the plan on it gets the same certificate as any plan.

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
    /// Moved, turned about the vertical axis and scaled (within a range) by the similarity
    /// that, with the assignment, minimises the planner's objective.
    Free,
}

impl Placement {
    /// The name used on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Placement::Fixed => "fixed",
            Placement::Translate => "translate",
            Placement::Free => "free",
        }
    }
}

/// The similarity a placement applies to every slot: s -> pivot + translation + scale R(s - pivot),
/// R the rotation by `rotation_rad` about the vertical axis (counter-clockwise seen from above,
/// x towards y).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Similarity {
    /// The point the rotation and the scale are about: the centroid of all the slots, m.
    pub pivot: Point,
    /// m.
    pub translation: Point,
    /// rad, in (-π, π].
    pub rotation_rad: f64,
    /// Dimensionless, > 0.
    pub scale: f64,
}

impl Similarity {
    /// No change, about `pivot`.
    pub fn identity(pivot: Point) -> Similarity {
        Similarity {
            pivot,
            translation: Point::zeros(),
            rotation_rad: 0.0,
            scale: 1.0,
        }
    }

    /// Where it takes the slot `s`.
    pub fn apply(&self, s: &Point) -> Point {
        self.pivot + self.translation + self.linear(&(s - self.pivot))
    }

    /// The rotation and the scale alone, applied to a vector.
    fn linear(&self, v: &Point) -> Point {
        let (sin, cos) = self.rotation_rad.sin_cos();
        self.scale * Point::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y, v.z)
    }

    /// `scenario` with its formation so moved.
    pub fn place(&self, scenario: &Scenario) -> Scenario {
        scenario.with_formation_mapped(|s| self.apply(s))
    }
}

/// A formation placed for a planner.
#[derive(Debug, Clone)]
pub struct Placed {
    /// `translate` or `free`.
    pub placement: Placement,
    /// The scenario with its formation moved (the drones where they were).
    pub scenario: Scenario,
    /// What moved it (a pure translation for `translate`).
    pub similarity: Similarity,
    /// The planner's objective with the formation where it was (sum of squares in m^2 for
    /// capt, D_T in m for min-total, D_M in m for min-max, the table's E in J for min-energy).
    pub objective_fixed: f64,
    /// ... and placed.
    pub objective_placed: f64,
    /// Whether the placement is the proven joint optimum (capt with fill `first` and
    /// `translate`), not a local one.
    pub global: bool,
}

impl Placed {
    /// The translation of every slot, m (the whole move for `translate`).
    pub fn translation(&self) -> Point {
        self.similarity.translation
    }
}

/// The scales `--placement free` may use, dimensionless: `[low, high]`, `0 < low <= high`.
/// The default, `[1, 1]`, moves and turns the formation without resizing it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScaleRange {
    /// The least scale (raised, if need be, to the least that keeps the slots more than
    /// 2 r_d apart).
    pub low: f64,
    /// The greatest scale.
    pub high: f64,
}

impl Default for ScaleRange {
    fn default() -> Self {
        ScaleRange {
            low: 1.0,
            high: 1.0,
        }
    }
}

/// The largest scale `--scale-range` may allow (a formation a hundred times its size is far
/// beyond any reconfiguration; much larger ones overflow the coordinates' range).
pub const MAX_SCALE: f64 = 100.0;

/// Alternation rounds at most (each lowers the objective or ends it).
const MAX_ROUNDS: usize = 100;

/// Places `scenario`'s formation for `planner` under `fill` by a translation (see the module's
/// documentation for what is exact).
pub fn translate(
    scenario: &Scenario,
    planner: PlannerKind,
    fill: FillPolicy,
) -> Result<Placed, PlanError> {
    place(
        scenario,
        planner,
        fill,
        Placement::Translate,
        ScaleRange::default(),
    )
}

/// Places `scenario`'s formation for `planner` under `fill` as `placement` asks (`scales` is
/// used by [`Placement::Free`] only; see the module's documentation for what is exact). For
/// [`Placement::Fixed`] the formation stays (the identity, objectives equal).
pub fn place(
    scenario: &Scenario,
    planner: PlannerKind,
    fill: FillPolicy,
    placement: Placement,
    scales: ScaleRange,
) -> Result<Placed, PlanError> {
    let objective = |plan: &crate::Plan| match planner {
        PlannerKind::Capt => plan.sum_squared_distance,
        PlannerKind::MinMax => plan.max_distance,
        PlannerKind::MinEnergy => plan.energy().map_or(f64::INFINITY, |e| e.planned_energy_j),
        _ => plan.total_distance,
    };
    let free = placement == Placement::Free;
    if placement == Placement::Fixed {
        let objective_fixed = objective(&planner.with_defaults().plan(scenario, fill)?);
        return Ok(Placed {
            placement,
            scenario: scenario.clone(),
            similarity: Similarity::identity(mean(scenario.formation().slots())),
            objective_fixed,
            objective_placed: objective_fixed,
            global: true,
        });
    }
    if !matches!(
        planner,
        PlannerKind::Capt | PlannerKind::MinTotal | PlannerKind::MinMax | PlannerKind::MinEnergy
    ) {
        return Err(PlanError::InvalidParameter {
            parameter: "--placement",
            reason: format!(
                "{} is implemented for capt, min-total, min-max and min-energy, not for \
                 {planner}",
                placement.name()
            ),
        });
    }
    if planner == PlannerKind::MinEnergy
        && !crate::min_energy::is_planar(&crate::Problem::new(scenario, fill))
    {
        return Err(PlanError::InvalidParameter {
            parameter: "--placement",
            reason: format!(
                "{} with min-energy needs a formation in one horizontal plane: out of it \
                 min-energy flies every pair's move (it has no table there), and each trial \
                 placement would fly them all again; use capt, min-total or min-max",
                placement.name()
            ),
        });
    }
    let bounds = if free {
        scale_bounds(scenario, scales)?
    } else {
        [1.0, 1.0]
    };
    let slots = scenario.formation().slots();
    let pivot = mean(slots);
    let identity = Similarity::identity(pivot);
    let chosen = planner.with_defaults();
    let fixed = chosen.plan(scenario, fill)?;
    let objective_fixed = objective(&fixed);
    let problem = Problem::new(scenario, fill);
    let unchanged = |global| Placed {
        placement,
        scenario: scenario.clone(),
        similarity: identity,
        objective_fixed,
        objective_placed: objective_fixed,
        global,
    };
    if problem.rows() == 0 {
        return Ok(unchanged(true));
    }
    if planner == PlannerKind::Capt && fill == FillPolicy::First && !free {
        let similarity = Similarity {
            translation: mean(&problem.starts) - mean(&problem.targets),
            ..identity
        };
        let placed = similarity.place(scenario);
        let plan = chosen.plan(&placed, fill)?;
        return Ok(Placed {
            placement,
            scenario: placed,
            similarity,
            objective_fixed,
            objective_placed: objective(&plan),
            global: true,
        });
    }
    // The starts: the formation where it is (after failures most survivors sit on their slots,
    // so from there the median of the moves is often no move at all), and the centroid of
    // slots 1..N on the survivors' (a heuristic under --fill best); for `free`, also that one
    // turned by every 30 degrees, at scale 1 (or the nearest allowed) and at the range's ends.
    let starts_survivors = mean(&problem.starts);
    let first_slots = &problem.targets[..problem.rows()];
    let centred = |rotation_rad: f64, scale: f64| {
        let turned = Similarity {
            // In (-π, π], as the fits give it.
            rotation_rad: rotation_rad.sin().atan2(rotation_rad.cos()),
            scale,
            ..identity
        };
        let placed_mean = mean(
            &first_slots
                .iter()
                .map(|s| turned.apply(s))
                .collect::<Vec<_>>(),
        );
        Similarity {
            translation: starts_survivors - placed_mean,
            ..turned
        }
    };
    let one = 1.0_f64.clamp(bounds[0], bounds[1]);
    let mut starts = vec![
        Similarity {
            scale: one,
            ..identity
        },
        centred(0.0, one),
    ];
    if free {
        let mut scales = vec![one];
        for end in bounds {
            if !scales.contains(&end) {
                scales.push(end);
            }
        }
        for k in 1..12 {
            starts.push(centred(std::f64::consts::PI * f64::from(k) / 6.0, one));
        }
        for &scale in &scales[1..] {
            for k in 0..12 {
                starts.push(centred(std::f64::consts::PI * f64::from(k) / 6.0, scale));
            }
        }
    }
    let mut best = (identity, objective_fixed);
    // min-energy's fits look E up in the table its fixed plan used (cached; moves beyond its
    // longest are extrapolated there, and every placement's E is then planned exactly).
    let energy = match &chosen {
        crate::PlannerChoice::MinEnergy(m) => Some(crate::min_energy::table_for(
            &m.sim,
            crate::min_energy::longest_move(&problem),
        )?),
        _ => None,
    };
    let fit = Fit {
        planner,
        free,
        bounds,
        energy,
    };
    let mut ends: Vec<(Similarity, f64)> = Vec::new();
    for start in starts {
        // A start the planner cannot plan (a formation so far out that a solver fails) is
        // skipped; the formation where it is always can be.
        match alternate(scenario, &chosen, fill, start, &fit, &objective) {
            Ok(found) => ends.push(found),
            Err(e) if !e.is_input_error() => continue,
            Err(e) => return Err(e),
        }
    }
    if planner == PlannerKind::MinMax {
        // The longest move is not smooth in the placement, and the alternation can stall where
        // the best assignment at the placement has its ball's centre there too while another
        // assignment is better a little way off: a compass search on the placement (every
        // point planned exactly) from the ends of the three best starts (from the best one's
        // alone was not enough on the tests' cases), then the alternation again.
        ends.sort_by(|a, b| a.1.total_cmp(&b.1));
        ends.truncate(COMPASS_STARTS);
        for end in ends.iter_mut() {
            if end.1 == 0.0 {
                continue;
            }
            let rim = scenario
                .formation()
                .slots()
                .iter()
                .map(|s| (s - end.0.pivot).norm())
                .fold(0.0, f64::max);
            let points = scenario
                .positions()
                .iter()
                .chain(scenario.formation().slots())
                .copied();
            let searched = compass(
                *end,
                &directions(points, rim, end.0.scale, &fit),
                &|value| value,
                fit.bounds,
                MAX_COMPASS_PLANS,
                &mut |s| Ok(objective(&chosen.plan(&s.place(scenario), fill)?)),
            )?;
            if searched.1 < end.1 * (1.0 - 1e-12) {
                let again = alternate(scenario, &chosen, fill, searched.0, &fit, &objective)?;
                *end = if again.1 < searched.1 {
                    again
                } else {
                    searched
                };
            }
        }
    }
    for found in ends {
        if found.1 < best.1 * (1.0 - 1e-12) {
            best = found;
        }
    }
    let placed = best.0.place(scenario);
    let beyond = |p: &Point| p.iter().any(|v| v.abs() > regroup_core::MAX_COORDINATE_M);
    if placed.formation().slots().iter().any(beyond) {
        return Err(PlanError::InvalidParameter {
            parameter: "--placement",
            reason: format!(
                "the placed formation reaches beyond +-{} m",
                regroup_core::MAX_COORDINATE_M
            ),
        });
    }
    Ok(Placed {
        placement,
        scenario: placed,
        similarity: best.0,
        objective_fixed,
        objective_placed: best.1,
        global: false,
    })
}

/// `scales` checked and raised to the least scale that keeps the formation's slots more than
/// 2 r_d apart.
fn scale_bounds(scenario: &Scenario, scales: ScaleRange) -> Result<[f64; 2], PlanError> {
    let bad = |reason: String| PlanError::InvalidParameter {
        parameter: "--scale-range",
        reason,
    };
    let ScaleRange { low, high } = scales;
    if !(low.is_finite() && high.is_finite() && low > 0.0 && low <= high) {
        return Err(bad(format!(
            "must be two positive numbers LOW,HIGH with LOW <= HIGH, not {},{}",
            regroup_core::shown(low),
            regroup_core::shown(high)
        )));
    }
    if high > MAX_SCALE {
        return Err(bad(format!(
            "its upper end {} is above {MAX_SCALE}, the largest scale a placement may take",
            regroup_core::shown(high)
        )));
    }
    let slots = scenario.formation().slots();
    let closest = closest_pair_distance(slots);
    // At `touching` the closest two slots would be exactly 2 r_d apart, which is refused.
    let touching = scenario.min_separation() / closest;
    if high <= touching {
        return Err(bad(format!(
            "its upper end {} must exceed {touching:.6}: at that scale the closest two slots \
             ({closest:.4} m apart) would be 2 r_d = {} m apart, and slots must be more than that",
            regroup_core::shown(high),
            scenario.min_separation()
        )));
    }
    Ok([low.max(touching * (1.0 + 1e-9)).min(high), high])
}

/// The least distance between two of `points` (infinity for fewer than two).
fn closest_pair_distance(points: &[Point]) -> f64 {
    let Ok(tree) = regroup_core::spatial::NearestTree::new(points) else {
        return f64::INFINITY;
    };
    let two = std::num::NonZero::new(2).expect("2 is not 0");
    points
        .iter()
        .filter_map(|p| {
            tree.nearest_n(p, two)
                .into_iter()
                .map(|j| (points[j] - p).norm())
                .find(|&d| d > 0.0)
        })
        .fold(f64::INFINITY, f64::min)
}

/// How a placement is fitted to a fixed assignment.
struct Fit {
    planner: PlannerKind,
    /// Rotation and scale too (else a translation only).
    free: bool,
    /// The scale's range.
    bounds: [f64; 2],
    /// min-energy's table.
    energy: Option<std::sync::Arc<regroup_sim::energy::EnergyTable>>,
}

impl Fit {
    /// The placement minimising the planner's objective for the pairs (drone position, slot as
    /// the scenario has it), from `current`.
    fn best_for(&self, pairs: &[(Point, Point)], current: Similarity) -> Similarity {
        match self.planner {
            PlannerKind::Capt => return self.procrustes(pairs, None, current),
            PlannerKind::MinEnergy => {
                let Some(table) = &self.energy else {
                    return current;
                };
                let energy = |s: &Similarity| -> f64 {
                    pairs
                        .iter()
                        .map(|(p, q)| table.energy(s.apply(q) - p))
                        .sum()
                };
                // Steps in metres from a quarter of the longest move down to 1e-5 of it.
                let longest = pairs
                    .iter()
                    .map(|(p, q)| (current.apply(q) - p).norm())
                    .fold(0.0, f64::max);
                if longest == 0.0 {
                    return current;
                }
                let points = pairs.iter().flat_map(|(p, q)| [*p, *q]);
                let rim = pairs
                    .iter()
                    .map(|(_, q)| (q - current.pivot).norm())
                    .fold(0.0, f64::max);
                let searched = compass(
                    (current, energy(&current)),
                    &directions(points, rim, current.scale, self),
                    &|_| longest,
                    self.bounds,
                    MAX_FIT_EVALUATIONS,
                    &mut |s| Ok(energy(s)),
                );
                return searched.map_or(current, |(s, _)| s);
            }
            PlannerKind::MinMax => {
                let linear = if self.free {
                    self.lawson(pairs, current)
                } else {
                    current
                };
                // For the rotation and scale as they are, the longest of |p - pivot - t -
                // λR(q - pivot)| is least with t the centre of the smallest ball around the
                // moves p - pivot - λR(q - pivot).
                let moves: Vec<Point> = pairs
                    .iter()
                    .map(|(p, q)| p - linear.pivot - linear.linear(&(q - linear.pivot)))
                    .collect();
                let ball = crate::enclosing::enclosing_ball(&moves);
                let placed = Similarity {
                    translation: ball.centre,
                    ..linear
                };
                let longest = |s: &Similarity| {
                    pairs
                        .iter()
                        .map(|(p, q)| (p - s.apply(q)).norm())
                        .fold(0.0, f64::max)
                };
                return if longest(&placed) <= longest(&current) {
                    placed
                } else {
                    current
                };
            }
            _ => {}
        }
        // Sum of distances: iteratively reweighted fits (weights 1 / residual), each minimising
        // Σ r_i^2 / (2 r_i_old) + r_i_old / 2 >= Σ r_i, so the sum never rises.
        let total =
            |s: &Similarity| -> f64 { pairs.iter().map(|(p, q)| (p - s.apply(q)).norm()).sum() };
        let mut at = current;
        let mut value = total(&at);
        for _ in 0..1_000 {
            let weights: Vec<f64> = pairs
                .iter()
                .map(|(p, q)| 1.0 / (p - at.apply(q)).norm().max(1e-9))
                .collect();
            let next = self.procrustes(pairs, Some(&weights), at);
            let next_value = total(&next);
            if next_value.is_nan() || next_value >= value {
                break;
            }
            let step = (next.translation - at.translation).norm()
                + (next.rotation_rad - at.rotation_rad).abs()
                + (next.scale - at.scale).abs();
            (at, value) = (next, next_value);
            if step < 1e-10 {
                break;
            }
        }
        at
    }

    /// The rotation and scale of least longest residual for the pairs, approached by Lawson's
    /// iteration (weighted least squares whose weights grow with each pair's residual, which
    /// for a linear model converges to the minimax fit; here the model is linear in the
    /// translation and in λ e^{iθ} horizontally): the iterate of least longest residual, from
    /// `current`.
    fn lawson(&self, pairs: &[(Point, Point)], current: Similarity) -> Similarity {
        let longest = |s: &Similarity| {
            pairs
                .iter()
                .map(|(p, q)| (p - s.apply(q)).norm())
                .fold(0.0, f64::max)
        };
        let mut best = (current, longest(&current));
        let mut weights = vec![1.0 / pairs.len() as f64; pairs.len()];
        let mut at = current;
        for _ in 0..LAWSON_ROUNDS {
            at = self.procrustes(pairs, Some(&weights), at);
            let value = longest(&at);
            if value < best.1 {
                best = (at, value);
            }
            let mut total = 0.0;
            for (w, (p, q)) in weights.iter_mut().zip(pairs) {
                *w *= (p - at.apply(q)).norm();
                total += *w;
            }
            if !(total > 0.0 && total.is_finite()) {
                break;
            }
            for w in &mut weights {
                *w /= total;
            }
        }
        best.0
    }

    /// The weighted least-squares placement: min Σ w_i |p_i - c - λ R b_i|^2 over the
    /// translation c (and, when free, θ and λ in range), b_i = q_i - pivot.
    fn procrustes(
        &self,
        pairs: &[(Point, Point)],
        weights: Option<&[f64]>,
        current: Similarity,
    ) -> Similarity {
        let w = |i: usize| weights.map_or(1.0, |w| w[i]);
        let total: f64 = (0..pairs.len()).map(w).sum();
        let b = |q: &Point| q - current.pivot;
        let (mut p_mean, mut b_mean) = (Point::zeros(), Point::zeros());
        for (i, (p, q)) in pairs.iter().enumerate() {
            p_mean += w(i) * p;
            b_mean += w(i) * b(q);
        }
        p_mean /= total;
        b_mean /= total;
        let mut next = current;
        if self.free {
            let (mut dot, mut cross, mut vertical, mut spread) = (0.0, 0.0, 0.0, 0.0);
            for (i, (p, q)) in pairs.iter().enumerate() {
                let (a, v) = (p - p_mean, b(q) - b_mean);
                dot += w(i) * (a.x * v.x + a.y * v.y);
                cross += w(i) * (a.y * v.x - a.x * v.y);
                vertical += w(i) * a.z * v.z;
                spread += w(i) * v.norm_squared();
            }
            if dot.hypot(cross) > 0.0 {
                next.rotation_rad = cross.atan2(dot);
            }
            if spread > 0.0 {
                let (sin, cos) = next.rotation_rad.sin_cos();
                next.scale = ((cos * dot + sin * cross + vertical) / spread)
                    .clamp(self.bounds[0], self.bounds[1]);
            }
        }
        // c = p_mean - λ R b_mean is where the pivot goes; the translation is c - pivot.
        next.translation = p_mean - next.linear(&b_mean) - current.pivot;
        next
    }
}

/// Lawson iterations per fit of min-max's `free` placement.
const LAWSON_ROUNDS: usize = 300;

/// The starts a compass search follows (the best after their alternation).
const COMPASS_STARTS: usize = 3;

/// Compass-search plans at most, per start.
const MAX_COMPASS_PLANS: usize = 400;

/// Most evaluations of the fixed-assignment E per fit of min-energy's placement (each a sum of
/// table lookups over the survivors).
const MAX_FIT_EVALUATIONS: usize = 2_000;

/// A compass search's unit steps, (translation, rotation, scale): the translation along the
/// horizontal axes and diagonals (and vertically when `points` are not in one plane), and with
/// `free` the rotation and the scale by as much at the formation's rim (`rim` m from the pivot,
/// at the current `scale`).
fn directions(
    points: impl Iterator<Item = Point>,
    rim: f64,
    scale: f64,
    fit: &Fit,
) -> Vec<(Point, f64, f64)> {
    let (low, high) = points.fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), p| {
        (l.min(p.z), h.max(p.z))
    });
    let d = std::f64::consts::FRAC_1_SQRT_2;
    let mut directions: Vec<(Point, f64, f64)> = [
        (1.0, 0.0),
        (-1.0, 0.0),
        (0.0, 1.0),
        (0.0, -1.0),
        (d, d),
        (-d, d),
        (d, -d),
        (-d, -d),
    ]
    .into_iter()
    .map(|(x, y)| (Point::new(x, y, 0.0), 0.0, 0.0))
    .collect();
    if high - low > 1e-9 {
        directions.extend([
            (Point::new(0.0, 0.0, 1.0), 0.0, 0.0),
            (Point::new(0.0, 0.0, -1.0), 0.0, 0.0),
        ]);
    }
    if fit.free && rim > 0.0 {
        // A turn or a rescale that moves the formation's farthest slot by one step.
        for sign in [1.0, -1.0] {
            directions.push((Point::zeros(), sign / rim, 0.0));
            if fit.bounds[0] < fit.bounds[1] {
                directions.push((Point::zeros(), 0.0, sign / (rim * scale)));
            }
        }
    }
    directions
}

/// A compass search on the placement from `(at, value)` along `directions`: steps from a
/// quarter of `length(value)` metres down to 1e-5 of it, halving when no step improves, the
/// scale kept within `bounds`; `evaluate` gives each point's objective, at most
/// `max_evaluations` times. Returns the best placement found and its objective.
fn compass(
    (mut at, mut value): (Similarity, f64),
    directions: &[(Point, f64, f64)],
    length: &dyn Fn(f64) -> f64,
    bounds: [f64; 2],
    max_evaluations: usize,
    evaluate: &mut dyn FnMut(&Similarity) -> Result<f64, PlanError>,
) -> Result<(Similarity, f64), PlanError> {
    let mut step = 0.25 * length(value);
    let mut evaluations = 0;
    while step > 1e-5 * length(value) && evaluations < max_evaluations {
        let mut improved = false;
        for (translation, rotation, scale) in directions {
            let candidate = Similarity {
                translation: at.translation + translation * step,
                rotation_rad: at.rotation_rad + rotation * step,
                scale: (at.scale + scale * step * at.scale).clamp(bounds[0], bounds[1]),
                ..at
            };
            if candidate == at {
                continue;
            }
            let v = evaluate(&candidate)?;
            evaluations += 1;
            if v < value * (1.0 - 1e-12) {
                (at, value, improved) = (candidate, v, true);
                break;
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    at.rotation_rad = at.rotation_rad.sin().atan2(at.rotation_rad.cos());
    Ok((at, value))
}

/// The alternation from the placement `start`: the optimal assignment for the placement,
/// then the optimal placement for the assignment, until the objective stops falling. Returns
/// the placement and its objective.
fn alternate(
    scenario: &Scenario,
    chosen: &crate::PlannerChoice,
    fill: FillPolicy,
    start: Similarity,
    fit: &Fit,
    objective: &dyn Fn(&crate::Plan) -> f64,
) -> Result<(Similarity, f64), PlanError> {
    let mut at = start;
    let mut plan = chosen.plan(&at.place(scenario), fill)?;
    let mut best = objective(&plan);
    let slots = scenario.formation().slots();
    for _ in 0..MAX_ROUNDS {
        let pairs: Vec<(Point, Point)> = plan
            .assignment
            .iter()
            .map(|t| (scenario.positions()[t.drone], slots[t.slot]))
            .collect();
        let candidate = fit.best_for(&pairs, at);
        let next = chosen.plan(&candidate.place(scenario), fill)?;
        let value = objective(&next);
        if value >= best * (1.0 - 1e-12) || value.is_nan() {
            break;
        }
        (at, best, plan) = (candidate, value, next);
    }
    Ok((at, best))
}

fn mean(points: &[Point]) -> Point {
    points.iter().fold(Point::zeros(), |a, p| a + p) / points.len() as f64
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_points::{apart, brute_force, planar_scenario as scenario};
    use rand::SeedableRng;

    /// A small random case for the translation tests: 4 to 6 slots in a 12 m square, as many
    /// drones in one shifted 5 m, the last of them failed.
    fn shifted_case(rng: &mut rand::rngs::StdRng, case: usize) -> Scenario {
        let n = 4 + case % 3;
        let slots = apart(rng, n, 12.0, 0.0);
        let positions = apart(rng, n, 12.0, 5.0);
        scenario(&slots, &positions, vec![n as i64])
    }

    /// Every assignment (brute force) at every translation of a grid, for the least sum of
    /// squares: no grid point beats the closed form, and the closed form is what it says.
    #[test]
    fn capt_translation_is_the_brute_force_optimum_over_a_grid() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(11);
        for case in 0..12 {
            let s = shifted_case(&mut rng, case);
            let placed = translate(&s, PlannerKind::Capt, FillPolicy::First).unwrap();
            assert!(placed.global);
            let problem = Problem::new(&s, FillPolicy::First);
            let at = |t: Point| -> f64 {
                brute_force(problem.rows(), problem.columns(), &|r, c| {
                    (problem.starts[r] - problem.targets[c] - t).norm_squared()
                })
            };
            assert!((at(placed.translation()) - placed.objective_placed).abs() < 1e-9);
            assert!(placed.objective_placed <= placed.objective_fixed + 1e-9);
            no_grid_translation_beats(&at, &placed, case);
        }
    }

    /// No point of a 0.1 m grid 3 m around `placed`'s translation, or around the origin, gives
    /// a lower objective (`at`, by brute force) than `placed`'s.
    fn no_grid_translation_beats(at: &dyn Fn(Point) -> f64, placed: &Placed, case: usize) {
        for centre in [placed.translation(), Point::zeros()] {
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
        assert!((placed.translation() - Point::new(3.0, 0.0, 0.0)).norm() < 1e-6);
        let plan = PlannerKind::MinTotal
            .with_defaults()
            .plan(&placed.scenario, FillPolicy::First)
            .unwrap();
        assert!(plan.total_distance < 1e-6);
    }

    /// Every ordering of `0..n` (Heap's algorithm).
    fn permutations(n: usize) -> Vec<Vec<usize>> {
        fn go(k: usize, a: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
            if k <= 1 {
                out.push(a.clone());
                return;
            }
            for i in 0..k {
                go(k - 1, a, out);
                let j = if k.is_multiple_of(2) { i } else { 0 };
                a.swap(j, k - 1);
            }
        }
        let mut out = Vec::new();
        go(n, &mut (0..n).collect(), &mut out);
        out
    }

    /// The least total distance from `points` to one point (Weiszfeld, written out again here
    /// so that the test does not lean on the code it checks), to 1e-10 m.
    fn least_total_distance(points: &[Point]) -> f64 {
        let total = |y: &Point| points.iter().map(|p| (p - y).norm()).sum::<f64>();
        let mut y = points.iter().fold(Point::zeros(), |a, p| a + p) / points.len() as f64;
        let mut best = total(&y);
        for _ in 0..5_000 {
            let (mut num, mut den) = (Point::zeros(), 0.0);
            for p in points {
                let d = (p - y).norm().max(1e-12);
                num += p / d;
                den += 1.0 / d;
            }
            let next = num / den;
            let value = total(&next);
            if (next - y).norm() < 1e-10 || value >= best {
                break;
            }
            (y, best) = (next, value);
        }
        // A data point itself may be the median (Weiszfeld stalls next to it).
        points.iter().map(total).fold(best, f64::min)
    }

    /// The similarity turning by `degrees` and scaling by `scale` about the slots' centroid.
    fn turned(s: &Scenario, degrees: f64, scale: f64) -> Similarity {
        Similarity {
            rotation_rad: degrees.to_radians(),
            scale,
            ..Similarity::identity(mean(s.formation().slots()))
        }
    }

    /// `--placement free` against brute force: at every rotation of a 2-degree grid and every
    /// scale of a 9-step grid over the range, every assignment with its best translation
    /// (closed form for capt, Weiszfeld for min-total, the smallest ball's centre for min-max);
    /// the alternation's answer (with min-max's compass search) must be no
    /// worse than the best grid point, be what it says, and keep the slots apart.
    #[test]
    fn free_placement_is_no_worse_than_brute_force_over_a_grid_of_rotations_and_scales() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(21);
        let scales = ScaleRange {
            low: 0.7,
            high: 1.3,
        };
        for case in 0..8 {
            let n = 4 + case % 2;
            let slots = apart(&mut rng, n, 10.0, 0.0);
            let positions = apart(&mut rng, n, 10.0, 4.0);
            let s = scenario(&slots, &positions, vec![n as i64]);
            let problem = Problem::new(&s, FillPolicy::First);
            let rows = problem.rows();
            let orders = permutations(rows);
            for planner in [
                PlannerKind::Capt,
                PlannerKind::MinTotal,
                PlannerKind::MinMax,
            ] {
                let placed =
                    place(&s, planner, FillPolicy::First, Placement::Free, scales).unwrap();
                assert!(!placed.global);
                let sim = placed.similarity;
                assert!((scales.low..=scales.high).contains(&sim.scale), "{sim:?}");
                let pi = std::f64::consts::PI;
                assert!(sim.rotation_rad > -pi && sim.rotation_rad <= pi, "{sim:?}");
                assert!(
                    regroup_core::geometry::find_close_pair(
                        placed.scenario.formation().slots(),
                        s.min_separation()
                    )
                    .is_none()
                );
                // The brute-force objective at (rotation, scale): best assignment, best
                // translation for it.
                let at = |similarity: &Similarity, translate_too: bool| -> f64 {
                    let targets: Vec<Point> = problem
                        .targets
                        .iter()
                        .map(|q| similarity.apply(q))
                        .collect();
                    orders
                        .iter()
                        .map(|order| {
                            let moves: Vec<Point> = (0..rows)
                                .map(|r| problem.starts[r] - targets[order[r]])
                                .collect();
                            match (planner, translate_too) {
                                (PlannerKind::Capt, true) => {
                                    let m = mean(&moves);
                                    moves.iter().map(|d| (d - m).norm_squared()).sum::<f64>()
                                }
                                (PlannerKind::Capt, false) => {
                                    moves.iter().map(|d| d.norm_squared()).sum()
                                }
                                // The smallest ball's radius (its own brute-force test is
                                // in `enclosing`).
                                (PlannerKind::MinMax, true) => {
                                    crate::enclosing::enclosing_ball(&moves).radius
                                }
                                (PlannerKind::MinMax, false) => {
                                    moves.iter().map(|d| d.norm()).fold(0.0, f64::max)
                                }
                                (_, true) => least_total_distance(&moves),
                                (_, false) => moves.iter().map(|d| d.norm()).sum(),
                            }
                        })
                        .fold(f64::INFINITY, f64::min)
                };
                // What it says it is.
                let claimed = at(&sim, false);
                assert!(
                    (claimed - placed.objective_placed).abs() <= 1e-9 * (1.0 + claimed),
                    "case {case} {planner}: {claimed} vs {}",
                    placed.objective_placed
                );
                let mut grid_best = f64::INFINITY;
                for step in 0..180 {
                    for k in 0..9 {
                        let scale = scales.low + (scales.high - scales.low) * f64::from(k) / 8.0;
                        grid_best =
                            grid_best.min(at(&turned(&s, 2.0 * f64::from(step), scale), true));
                    }
                }
                assert!(
                    placed.objective_placed <= grid_best * (1.0 + 1e-6) + 1e-9,
                    "case {case} {planner}: free found {} but the grid has {grid_best}",
                    placed.objective_placed
                );
            }
        }
    }

    /// Survivors that are slots 1..4 turned 40 degrees, scaled 1.25 and shifted: `free` finds
    /// that similarity (objective 0); `translate` cannot.
    #[test]
    fn free_placement_finds_a_turned_scaled_and_shifted_formation() {
        let slots = [[0.0, 0.0], [6.0, 0.0], [0.0, 4.0], [6.0, 5.0], [12.0, 0.0]];
        let s0 = scenario(&slots, &slots, vec![5]);
        let truth = Similarity {
            translation: Point::new(2.0, -1.0, 0.0),
            ..turned(&s0, 40.0, 1.25)
        };
        let positions: Vec<[f64; 2]> = slots
            .iter()
            .map(|q| {
                let p = truth.apply(&Point::new(q[0], q[1], 10.0));
                [p.x, p.y]
            })
            .collect();
        let s = scenario(&slots, &positions, vec![5]);
        let scales = ScaleRange {
            low: 0.5,
            high: 2.0,
        };
        for planner in [PlannerKind::Capt, PlannerKind::MinTotal] {
            let placed = place(&s, planner, FillPolicy::First, Placement::Free, scales).unwrap();
            assert!(placed.objective_placed < 1e-6, "{planner}: {placed:?}");
            let sim = placed.similarity;
            assert!(
                (sim.rotation_rad.to_degrees() - 40.0).abs() < 1e-4,
                "{sim:?}"
            );
            assert!((sim.scale - 1.25).abs() < 1e-6, "{sim:?}");
            assert!(
                (sim.translation - truth.translation).norm() < 1e-4,
                "{sim:?}"
            );
            let only_moved = translate(&s, planner, FillPolicy::First).unwrap();
            assert!(only_moved.objective_placed > 1.0, "{only_moved:?}");
        }
    }

    /// The scale never goes below the one that keeps the slots more than 2 r_d apart, even when
    /// the range allows less and the survivors are bunched; a range wholly below it is refused.
    #[test]
    fn the_scale_is_bounded_below_by_the_separation() {
        // Slots 3 m apart (closest pair), survivors bunched 1.2 m apart: 2 r_d / 3 m is the
        // least scale.
        let slots = [[0.0, 0.0], [3.0, 0.0], [0.0, 3.0], [3.0, 3.0], [6.0, 0.0]];
        let positions = [
            [20.0, 20.0],
            [21.2, 20.0],
            [20.0, 21.2],
            [21.2, 21.2],
            [40.0, 0.0],
        ];
        let s = scenario(&slots, &positions, vec![5]);
        let least = s.min_separation() / 3.0;
        let wide = ScaleRange {
            low: 0.01,
            high: 1.0,
        };
        for planner in [PlannerKind::Capt, PlannerKind::MinTotal] {
            let placed = place(&s, planner, FillPolicy::First, Placement::Free, wide).unwrap();
            let scale = placed.similarity.scale;
            assert!(
                scale >= least && scale < 0.5,
                "{planner}: scale {scale}, least {least}"
            );
            assert!(
                regroup_core::geometry::find_close_pair(
                    placed.scenario.formation().slots(),
                    s.min_separation()
                )
                .is_none()
            );
        }
        let below = ScaleRange {
            low: 0.01,
            high: least * 0.9,
        };
        let err = place(
            &s,
            PlannerKind::Capt,
            FillPolicy::First,
            Placement::Free,
            below,
        )
        .unwrap_err();
        assert!(err.is_input_error());
        assert!(err.to_string().contains("2 r_d"), "{err}");
        for bad in [
            [0.0, 1.0],
            [1.2, 1.1],
            [f64::NAN, 1.0],
            [1.0, f64::INFINITY],
        ] {
            let range = ScaleRange {
                low: bad[0],
                high: bad[1],
            };
            let err = place(
                &s,
                PlannerKind::Capt,
                FillPolicy::First,
                Placement::Free,
                range,
            )
            .unwrap_err();
            assert!(err.to_string().contains("LOW,HIGH"), "{err}");
        }
        let huge = ScaleRange {
            low: 1.0,
            high: 1e160,
        };
        let err = place(
            &s,
            PlannerKind::Capt,
            FillPolicy::First,
            Placement::Free,
            huge,
        )
        .unwrap_err();
        assert!(
            err.is_input_error() && err.to_string().contains("above 100"),
            "{err}"
        );
    }

    /// min-max with `translate`: the alternation (bottleneck assignment, then the centre of the
    /// smallest ball around the moves) against brute force over every assignment at every
    /// point of two 0.1 m grids (around the answer and the origin): no grid point has a
    /// shorter longest move, and the answer is what it says.
    #[test]
    fn min_max_translation_is_no_worse_than_brute_force_over_a_grid() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(31);
        for case in 0..10 {
            let s = shifted_case(&mut rng, case);
            let placed = translate(&s, PlannerKind::MinMax, FillPolicy::First).unwrap();
            assert!(!placed.global);
            assert!(placed.objective_placed <= placed.objective_fixed + 1e-12);
            let problem = Problem::new(&s, FillPolicy::First);
            let orders = permutations(problem.rows());
            let at = |t: Point| -> f64 {
                orders
                    .iter()
                    .map(|order| {
                        (0..problem.rows())
                            .map(|r| (problem.starts[r] - problem.targets[order[r]] - t).norm())
                            .fold(0.0, f64::max)
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let t = placed.translation();
            assert!(
                (at(t) - placed.objective_placed).abs() < 1e-9,
                "case {case}"
            );
            no_grid_translation_beats(&at, &placed, case);
        }
    }

    /// min-energy's placement against brute force over every assignment at every point of a
    /// grid of placements, by the same table: `translate` on a 0.25 m grid of translations,
    /// `free` on a grid of turns, scales and translations. No grid point has less E, and the
    /// E it reports is the least over the assignments at its placement.
    #[test]
    fn min_energy_placement_is_no_worse_than_brute_force_over_a_grid() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(33);
        let scales = ScaleRange {
            low: 0.8,
            high: 1.2,
        };
        for case in 0..4 {
            let n = 4;
            let slots = apart(&mut rng, n + 1, 10.0, 0.0);
            let positions = apart(&mut rng, n + 1, 10.0, 3.0);
            let s = scenario(&slots, &positions, vec![n as i64 + 1]);
            let problem = Problem::new(&s, FillPolicy::First);
            let rows = problem.rows();
            let orders = permutations(rows);
            let table = crate::min_energy::table_for(
                &regroup_sim::SimParams::default(),
                crate::min_energy::longest_move(&problem),
            )
            .unwrap();
            // The least table E over every assignment with the slots placed by `similarity`.
            let least = |similarity: &Similarity| -> f64 {
                let targets: Vec<Point> = problem
                    .targets
                    .iter()
                    .map(|q| similarity.apply(q))
                    .collect();
                orders
                    .iter()
                    .map(|order| {
                        (0..rows)
                            .map(|r| table.energy(targets[order[r]] - problem.starts[r]))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let fixed = least(&Similarity::identity(mean(&problem.targets)));
            for placement in [Placement::Translate, Placement::Free] {
                let range = if placement == Placement::Free {
                    scales
                } else {
                    ScaleRange::default()
                };
                let placed = place(
                    &s,
                    PlannerKind::MinEnergy,
                    FillPolicy::First,
                    placement,
                    range,
                )
                .unwrap();
                let found = placed.objective_placed;
                let claimed = least(&placed.similarity);
                assert!(
                    (claimed - found).abs() <= 1e-9 * claimed,
                    "case {case} {placement:?}: {claimed} vs {found}"
                );
                assert!(found <= fixed * (1.0 + 1e-12), "case {case} {placement:?}");
                let centred = mean(&problem.starts) - mean(&problem.targets[..rows]);
                let mut grid_best = f64::INFINITY;
                let turns: Vec<f64> = if placement == Placement::Free {
                    (0..36).map(|k| f64::from(k * 10).to_radians()).collect()
                } else {
                    vec![0.0]
                };
                let sizes: Vec<f64> = if placement == Placement::Free {
                    vec![0.8, 1.0, 1.2]
                } else {
                    vec![1.0]
                };
                let (half, step) = if placement == Placement::Free {
                    (5, 1.0)
                } else {
                    (20, 0.25)
                };
                for &rotation_rad in &turns {
                    for &scale in &sizes {
                        for i in -half..=half {
                            for j in -half..=half {
                                let offset = Point::new(f64::from(i), f64::from(j), 0.0) * step;
                                let at = Similarity {
                                    translation: centred + offset,
                                    rotation_rad,
                                    scale,
                                    ..Similarity::identity(mean(&problem.targets))
                                };
                                grid_best = grid_best.min(least(&at));
                            }
                        }
                    }
                }
                assert!(
                    found <= grid_best * (1.0 + 1e-6),
                    "case {case} {placement:?}: placed E {found} J, the grid has {grid_best} J"
                );
            }
        }
    }

    #[test]
    fn other_planners_are_refused_with_a_reason() {
        let s = regroup_core::load("paper-s1-c1").unwrap();
        for planner in [PlannerKind::Tps, PlannerKind::Doa, PlannerKind::Toa] {
            for placement in [Placement::Translate, Placement::Free] {
                let err = place(
                    &s,
                    planner,
                    FillPolicy::First,
                    placement,
                    ScaleRange::default(),
                )
                .unwrap_err();
                assert!(err.is_input_error());
                assert!(
                    err.to_string()
                        .contains("capt, min-total, min-max and min-energy"),
                    "{err}"
                );
            }
        }
    }
}
