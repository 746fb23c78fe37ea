//! TPS: the paper's thin-plate-spline reconfiguration (Section IV.A, Eq. 1).
//!
//! Point-set registration of the survivors' positions (the model, v_i) onto the target slots
//! (the scene, x_j) by the robust point matching of the paper's references 23-25 (Chui and
//! Rangarajan, "A new point matching algorithm for non-rigid registration", CVIU 89, 2003,
//! TPS-RPM), read as their published demonstration code (`cMIX.m`) runs it: deterministic
//! annealing alternates
//!
//! 1. a soft correspondence `m_ij = exp(-|x_j - f(v_i)|^2 / T)` with an outlier row and column
//!    of constant weight `0.1 / n` (n survivors), normalised by rows then by columns (outliers
//!    included) for at most 10 sweeps, stopping early once the rows' and columns' sums are
//!    within 0.05 of one in mean square (in the log domain, so that small temperatures cannot
//!    underflow to 0/0), and
//! 2. a thin-plate-spline fit of f to the virtual correspondences
//!    `y_i = sum_j m_ij x_j / sum_j m_ij`, minimising Eq. 1,
//!    `sum_i |y_i - f(v_i)|^2 + lambda * bending energy`,
//!
//! five times per temperature, while T falls by 0.93 per step from its start until it is below a
//! hundredth of that. The demonstration starts from an absolute T; regroup scales it with the
//! problem: `0.075 d_free^2`, d_free the largest distance from a survivor to the nearest target
//! slot that no survivor occupies (the farthest any drone must look for a hole; at least the
//! lattice's own scale, 5 m^2 x (s / 4 m)^2 for slots a median s apart), so that
//! formations of any scale start alike (the absolute 5 m^2 of the demonstration also gives the
//! paper's twelve, but collapses many generated formations: 29 of 84 valid against 60). lambda is the paper's, fixed through the annealing (Eq. 1 has one lambda,
//! default 0, at which the spline interpolates the correspondences).
//!
//! Each drone's slot is then read off the result: the slot nearest its warped position f(v_i)
//! (ties to the lower slot number). The result is **not** forced into a permutation: with a
//! large lambda the spline is too stiff to reach every slot and several drones can map to one,
//! which the shared check reports as an invalid plan (the paper's Fig. 9 and Table 7).
//!
//! This reading reproduces the paper's TPS assignment in all twelve of its cases (recovered from
//! Table 6's D_T and Tables 3-5's pair distances; each is one of the assignments of least sum of
//! squared distances, and which of the tied ones the paper took is what the annealing decides:
//! `crates/report/tests/paper.rs`). What carries it: the outlier weight (without it swarm 4
//! case 2 takes another of its five tied optima), the start temperature (4-6 m^2 all give the
//! twelve, and so does any scale of d_free^2 in 0.05-0.10; 3 m^2 collapses swarm 2 case 2,
//! 7 m^2 changes swarm 4 case 2), and no random perturbation of m (the demonstration adds
//! 1e-3 / n noise, which makes the choice among tied optima random). With that start TPS gives
//! valid plans on small grids and rings at any spacing; on fill-first grids of 100 and more it
//! often maps two drones to one slot (the paper's TPS is "sometimes unpredictable"; the
//! normalisation's early stop, averaged over all rows and columns, lets a few slots take two).
//!
//! Planar problems (all starts and targets at one altitude, as in the paper) use the 2D kernel
//! `U(r) = r^2 log r`; others the 3D kernel `U(r) = -r`. The spline system is singular for too
//! few or collinear points: it is then solved in the least-squares sense by SVD, which falls back
//! to the best affine (or lower) part, and a result that is still not finite is an error.

use nalgebra::DMatrix;

use crate::Planner;
use crate::error::PlanError;
use crate::plan::Solution;
use crate::problem::{FillPolicy, Problem};

/// Parameters of the TPS planner.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tps {
    /// lambda, the regularisation weight of Eq. 1 (units: the bending energy is in m^2 times the
    /// kernel's units; lambda = 0 interpolates). Default 0, which the paper recommends.
    pub lambda: f64,
    /// Factor by which the temperature falls per annealing step, in (0, 1). Default 0.93 (as in
    /// TPS-RPM).
    pub annealing_rate: f64,
    /// Correspondence/fit alternations per temperature. Default 5.
    pub inner_iterations: usize,
    /// Most row/column normalisation sweeps per correspondence. Default 10.
    pub sinkhorn_iterations: usize,
    /// The starting temperature T as a multiple of d_free^2, m^2 (d_free: the largest distance
    /// from a survivor to the nearest target slot no survivor occupies; when every target slot is
    /// occupied, or when that is smaller, d_free^2 is taken as (s / 4 m)^2 x 5 m^2 / 0.075, s the
    /// median distance from a target slot to its nearest neighbour: a replan in mid-flight has
    /// drones a little off every slot). Default 0.075.
    pub initial_temperature_scale: f64,
    /// The annealing stops once T is below its start / `final_temperature_factor`.
    /// Default 100.
    pub final_temperature_factor: f64,
    /// The weight of the outlier row and column, times the number of survivors. Default 0.1.
    pub outlier_weight: f64,
}

impl Default for Tps {
    fn default() -> Self {
        Tps {
            lambda: 0.0,
            annealing_rate: 0.93,
            inner_iterations: 5,
            sinkhorn_iterations: 10,
            initial_temperature_scale: 0.075,
            final_temperature_factor: 100.0,
            outlier_weight: 0.1,
        }
    }
}

impl Tps {
    /// TPS with regularisation `lambda` and the other parameters at their defaults.
    pub fn with_lambda(lambda: f64) -> Self {
        Tps {
            lambda,
            ..Tps::default()
        }
    }
}

/// A fitted spline: f(v) = a_0 + A v + sum_k w_k U(|v - c_k|), in `dims` dimensions.
struct Spline {
    /// n x dims kernel weights.
    w: DMatrix<f64>,
    /// (dims + 1) x dims affine part.
    a: DMatrix<f64>,
}

fn kernel(r: f64, dims: usize) -> f64 {
    if dims == 2 {
        if r > 0.0 { r * r * r.ln() } else { 0.0 }
    } else {
        -r
    }
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// Row i of P: [1, v_i].
fn affine_row(v: &[f64]) -> impl Iterator<Item = f64> + '_ {
    std::iter::once(1.0).chain(v.iter().copied())
}

/// Fits the smoothing spline that maps `model[i]` towards `goal[i]` (Wahba's system
/// `[K + lambda I, P; P^T, 0] [w; a] = [Y; 0]`).
fn fit(model: &[Vec<f64>], goal: &[Vec<f64>], lambda: f64, dims: usize) -> Option<Spline> {
    let n = model.len();
    let size = n + dims + 1;
    let mut system = DMatrix::<f64>::zeros(size, size);
    for i in 0..n {
        for k in 0..n {
            system[(i, k)] = kernel(squared_distance(&model[i], &model[k]).sqrt(), dims);
        }
        system[(i, i)] += lambda;
        for (c, value) in affine_row(&model[i]).enumerate() {
            system[(i, n + c)] = value;
            system[(n + c, i)] = value;
        }
    }
    let mut rhs = DMatrix::<f64>::zeros(size, dims);
    for i in 0..n {
        for d in 0..dims {
            rhs[(i, d)] = goal[i][d];
        }
    }
    let finite = |m: &DMatrix<f64>| m.iter().all(|x| x.is_finite());
    let solution = system
        .clone()
        .lu()
        .solve(&rhs)
        .filter(finite)
        // Singular (too few or collinear points): the least-squares, minimum-norm solution.
        .or_else(|| {
            system
                .svd(true, true)
                .solve(&rhs, 1e-10)
                .ok()
                .filter(finite)
        })?;
    Some(Spline {
        w: solution.rows(0, n).into_owned(),
        a: solution.rows(n, dims + 1).into_owned(),
    })
}

impl Spline {
    fn apply(&self, centres: &[Vec<f64>], v: &[f64], dims: usize) -> Vec<f64> {
        let mut out = vec![0.0; dims];
        for (c, p) in affine_row(v).enumerate() {
            for (d, o) in out.iter_mut().enumerate() {
                *o += p * self.a[(c, d)];
            }
        }
        for (k, centre) in centres.iter().enumerate() {
            let u = kernel(squared_distance(v, centre).sqrt(), dims);
            for (d, o) in out.iter_mut().enumerate() {
                *o += u * self.w[(k, d)];
            }
        }
        out
    }
}

/// The log of `sum_k exp(values_k)`, stable for any magnitudes.
fn log_sum_exp(values: impl Iterator<Item = f64> + Clone) -> f64 {
    let peak = values.clone().fold(f64::NEG_INFINITY, f64::max);
    if peak == f64::NEG_INFINITY {
        return peak;
    }
    peak + values.map(|v| (v - peak).exp()).sum::<f64>().ln()
}

/// The soft correspondence between `warped` (rows) and `scene` (columns) at temperature `t`, with
/// an outlier column and row of weight `outlier` each: the log of `m_ij = exp(-d_ij^2 / t)`,
/// normalised by rows (outlier column included) then by columns (outlier row included), for at
/// most `sweeps` sweeps, stopping once the sums before a sweep were within 0.05 of one in mean
/// square (cMIX.m's `cMIX_normalize_m`). Returns the log weights of the real entries.
fn soft_correspondence(
    warped: &[Vec<f64>],
    scene: &[Vec<f64>],
    t: f64,
    sweeps: usize,
    outlier: f64,
) -> DMatrix<f64> {
    let (n, k) = (warped.len(), scene.len());
    let mut log_m = DMatrix::from_fn(n, k, |i, j| -squared_distance(&warped[i], &scene[j]) / t);
    let mut log_row_outlier = vec![outlier.ln(); n];
    let mut log_column_outlier = vec![outlier.ln(); k];
    for _ in 0..sweeps.max(1) {
        let mut error = 0.0;
        for i in 0..n {
            let norm = log_sum_exp(
                (0..k)
                    .map(|j| log_m[(i, j)])
                    .chain(std::iter::once(log_row_outlier[i])),
            );
            error += (norm.exp() - 1.0).powi(2);
            for j in 0..k {
                log_m[(i, j)] -= norm;
            }
            log_row_outlier[i] -= norm;
        }
        for j in 0..k {
            let norm = log_sum_exp(
                (0..n)
                    .map(|i| log_m[(i, j)])
                    .chain(std::iter::once(log_column_outlier[j])),
            );
            error += (norm.exp() - 1.0).powi(2);
            for i in 0..n {
                log_m[(i, j)] -= norm;
            }
            log_column_outlier[j] -= norm;
        }
        if error / ((n + k) as f64) < 0.05 * 0.05 {
            break;
        }
    }
    log_m
}

/// d_free^2 for the starting temperature: the largest squared distance from a survivor to the
/// nearest target slot no survivor occupies; when every one is occupied, (the median distance
/// from a target slot to its nearest neighbour / 4 m)^2 x 5 m^2 / 0.075 (so that a 4 m lattice
/// starts at 5 m^2, as the demonstration does).
fn start_scale_squared(model: &[Vec<f64>], scene: &[Vec<f64>]) -> f64 {
    let occupied = |x: &Vec<f64>| model.iter().any(|v| squared_distance(v, x) <= 1e-12);
    let free: Vec<&Vec<f64>> = scene.iter().filter(|x| !occupied(x)).collect();
    let lattice = lattice_scale_squared(scene);
    if !free.is_empty() {
        // Never more local than the lattice's own scale: drones displaced a little from their
        // slots (a replan in mid-flight) are near every slot, and a d_free of centimetres would
        // start the annealing all but hard.
        return model
            .iter()
            .map(|v| {
                free.iter()
                    .map(|x| squared_distance(v, x))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max)
            .max(lattice);
    }
    lattice
}

/// (s / 4 m)^2 x 5 m^2 / 0.075, s the median distance from a target slot to its nearest
/// neighbour: a 4 m lattice starts at the demonstration's 5 m^2.
fn lattice_scale_squared(scene: &[Vec<f64>]) -> f64 {
    let mut nearest: Vec<f64> = scene
        .iter()
        .enumerate()
        .map(|(i, x)| {
            scene
                .iter()
                .enumerate()
                .filter(|&(j, _)| j != i)
                .map(|(_, y)| squared_distance(x, y))
                .fold(f64::INFINITY, f64::min)
                .sqrt()
        })
        .filter(|d| d.is_finite())
        .collect();
    nearest.sort_by(f64::total_cmp);
    let median = nearest.get(nearest.len() / 2).copied().unwrap_or(1.0);
    (median / 4.0).powi(2) * 5.0 / 0.075
}

impl Planner for Tps {
    fn kind(&self) -> crate::PlannerKind {
        crate::PlannerKind::Tps
    }

    fn parameters(&self) -> Vec<(&'static str, f64)> {
        vec![("lambda", self.lambda)]
    }

    fn supports(&self, fill: FillPolicy) -> bool {
        fill == FillPolicy::First
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        let invalid = |parameter, reason: String| PlanError::InvalidParameter { parameter, reason };
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return Err(invalid(
                "lambda",
                format!("must be a non-negative number, not {}", self.lambda),
            ));
        }
        if !(self.annealing_rate > 0.0 && self.annealing_rate < 1.0) {
            return Err(invalid(
                "annealing_rate",
                format!(
                    "must lie strictly between 0 and 1, not {}",
                    self.annealing_rate
                ),
            ));
        }
        let positive = |value: f64| value.is_finite() && value > 0.0;
        if !positive(self.initial_temperature_scale) {
            return Err(invalid(
                "initial_temperature_scale",
                format!(
                    "must be a positive number of m^2, not {}",
                    self.initial_temperature_scale
                ),
            ));
        }
        if !(self.final_temperature_factor.is_finite() && self.final_temperature_factor > 1.0) {
            return Err(invalid(
                "final_temperature_factor",
                format!(
                    "must be a number above 1, not {}",
                    self.final_temperature_factor
                ),
            ));
        }
        if !positive(self.outlier_weight) {
            return Err(invalid(
                "outlier_weight",
                format!("must be a positive number, not {}", self.outlier_weight),
            ));
        }
        let numerical = |reason: &str| PlanError::Numerical {
            planner: "tps",
            reason: reason.to_owned(),
        };

        let z0 = problem.starts[0].z;
        let planar = problem
            .starts
            .iter()
            .chain(&problem.targets)
            .all(|p| (p.z - z0).abs() <= 1e-9);
        let dims = if planar { 2 } else { 3 };
        let coordinates = |p: &regroup_core::Point| p.as_slice()[..dims].to_vec();
        let model: Vec<Vec<f64>> = problem.starts.iter().map(coordinates).collect();
        let scene: Vec<Vec<f64>> = problem.targets.iter().map(coordinates).collect();

        let t_start = self.initial_temperature_scale * start_scale_squared(&model, &scene);
        if !positive(t_start) {
            return Err(numerical(
                "the starting temperature is not a positive number",
            ));
        }
        let mut t = t_start;
        let t_final = t_start / self.final_temperature_factor;
        let outlier = self.outlier_weight / model.len() as f64;

        let mut warped = model.clone();
        // Virtual correspondences: each row's weighted mean of the slots (its outlier weight
        // left out), from log weights shifted by the row's largest so that none underflows.
        let virtual_goals = |log_m: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..model.len())
                .map(|i| {
                    let peak = (0..scene.len())
                        .map(|j| log_m[(i, j)])
                        .fold(f64::NEG_INFINITY, f64::max);
                    let weights: Vec<f64> = (0..scene.len())
                        .map(|j| (log_m[(i, j)] - peak).exp())
                        .collect();
                    let total: f64 = weights.iter().sum();
                    (0..dims)
                        .map(|d| {
                            weights
                                .iter()
                                .zip(&scene)
                                .map(|(w, x)| w * x[d])
                                .sum::<f64>()
                                / total
                        })
                        .collect()
                })
                .collect()
        };
        // One alternation: correspondence at temperature t, then the spline fit to it.
        let alternate = |warped: &[Vec<f64>], t: f64| -> Result<Vec<Vec<f64>>, PlanError> {
            let correspondence =
                soft_correspondence(warped, &scene, t, self.sinkhorn_iterations, outlier);
            let goals = virtual_goals(&correspondence);
            let spline = fit(&model, &goals, self.lambda, dims)
                .ok_or_else(|| numerical("the spline system could not be solved"))?;
            Ok(model
                .iter()
                .map(|v| spline.apply(&model, v, dims))
                .collect())
        };
        // As cMIX.m: the alternations at each temperature, then the temperature falls, until it
        // is below the final one.
        loop {
            if crate::stop_requested() {
                return Err(PlanError::Interrupted { planner: "tps" });
            }
            for _ in 0..self.inner_iterations.max(1) {
                warped = alternate(&warped, t)?;
            }
            t *= self.annealing_rate;
            if t < t_final {
                break;
            }
        }
        if warped.iter().flatten().any(|x| !x.is_finite()) {
            return Err(numerical("the warped positions are not finite"));
        }

        let column_of = warped
            .iter()
            .map(|w| {
                (0..scene.len())
                    .min_by(|&a, &b| {
                        squared_distance(w, &scene[a]).total_cmp(&squared_distance(w, &scene[b]))
                    })
                    .unwrap_or(0)
            })
            .collect();
        Ok(Solution {
            column_of,
            ..Solution::default()
        })
    }
}
