//! TPS: the paper's thin-plate-spline reconfiguration (Section IV.A, Eq. 1).
//!
//! Point-set registration of the survivors' positions (the model, v_i) onto the target slots
//! (the scene, x_j) in the robust-point-matching style of the paper's references 23-25
//! (Chui and Rangarajan, "A new point matching algorithm for non-rigid registration", CVIU 89,
//! 2003, TPS-RPM): deterministic annealing alternates
//!
//! 1. a soft correspondence `m_ij ~ exp(-|x_j - f(v_i)|^2 / (2T))`, normalised by Sinkhorn
//!    iterations (in the log domain, so that small temperatures cannot underflow to 0/0) until
//!    rows and columns sum to one, and
//! 2. a thin-plate-spline fit of f to the virtual correspondences `y_i = sum_j m_ij x_j`,
//!    minimising Eq. 1, `sum_i |y_i - f(v_i)|^2 + lambda_T * bending energy`,
//!
//! while the temperature T falls geometrically from a local start (each drone weighs only the
//! slots near it) to where the correspondence is all but hard. lambda is the paper's, fixed
//! through the annealing (TPS-RPM anneals its own regulariser; the paper's Eq. 1 has one lambda,
//! default 0, at which the spline interpolates the correspondences).
//!
//! Each drone's slot is then read off the result: the slot nearest its warped position f(v_i).
//! The result is **not** forced into a permutation: with a large lambda the spline is too stiff
//! to reach every slot and several drones can map to one, which the shared check reports as an
//! invalid plan (the paper's Fig. 9 and Table 7).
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
    /// Sinkhorn normalisation sweeps per correspondence. Default 60.
    pub sinkhorn_iterations: usize,
    /// The starting temperature, as a multiple of the larger of (a) the largest squared distance
    /// from a survivor to its nearest target slot and (b) the smallest slot spacing squared.
    /// Default 0.25. Starting local matters: from a global start (every correspondence equally
    /// likely) the lambda = 0 spline follows the virtual correspondences to the centroid and
    /// drones collapse onto one another. 0.25 gives a valid plan on all twelve paper cases and
    /// the paper's TPS D_T on nine of them; 0.35 and above leave swarm 3 case 1 invalid.
    pub initial_temperature_scale: f64,
}

impl Default for Tps {
    fn default() -> Self {
        Tps {
            lambda: 0.0,
            annealing_rate: 0.93,
            inner_iterations: 5,
            sinkhorn_iterations: 60,
            initial_temperature_scale: 0.25,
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

/// Doubly stochastic soft correspondence between `warped` (rows) and `scene` (columns) at
/// temperature `t`, by Sinkhorn's alternating normalisation in the log domain.
fn soft_correspondence(
    warped: &[Vec<f64>],
    scene: &[Vec<f64>],
    t: f64,
    sweeps: usize,
) -> DMatrix<f64> {
    let (n, k) = (warped.len(), scene.len());
    let mut log_m = DMatrix::from_fn(n, k, |i, j| {
        -squared_distance(&warped[i], &scene[j]) / (2.0 * t)
    });
    let log_sum_exp = |values: &mut dyn Iterator<Item = f64>| {
        let values: Vec<f64> = values.collect();
        let peak = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        peak + values.iter().map(|v| (v - peak).exp()).sum::<f64>().ln()
    };
    for _ in 0..sweeps {
        for i in 0..n {
            let norm = log_sum_exp(&mut (0..k).map(|j| log_m[(i, j)]));
            for j in 0..k {
                log_m[(i, j)] -= norm;
            }
        }
        for j in 0..k {
            let norm = log_sum_exp(&mut (0..n).map(|i| log_m[(i, j)]));
            for i in 0..n {
                log_m[(i, j)] -= norm;
            }
        }
    }
    // End on rows, so each drone's weights sum to one.
    for i in 0..n {
        let norm = log_sum_exp(&mut (0..k).map(|j| log_m[(i, j)]));
        for j in 0..k {
            log_m[(i, j)] -= norm;
        }
    }
    log_m.map(f64::exp)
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

        // Temperatures: from a local start (see `initial_temperature_scale`) down to where
        // neighbouring slots are e^-20 apart in weight.
        let spacing = regroup_core::geometry::min_pair_distance(&problem.targets)
            .unwrap_or(1.0)
            .max(1e-6);
        let farthest_nearest = model
            .iter()
            .map(|v| {
                scene
                    .iter()
                    .map(|x| squared_distance(v, x))
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(0.0, f64::max);
        let t_final = spacing * spacing / 40.0;
        let mut t =
            (self.initial_temperature_scale * farthest_nearest.max(spacing * spacing)).max(t_final);

        let mut warped = model.clone();
        let virtual_goals = |m: &DMatrix<f64>| -> Vec<Vec<f64>> {
            (0..model.len())
                .map(|i| {
                    (0..dims)
                        .map(|d| (0..scene.len()).map(|j| m[(i, j)] * scene[j][d]).sum())
                        .collect()
                })
                .collect()
        };
        // One alternation: correspondence at temperature t, then the spline fit to it.
        let alternate = |warped: &[Vec<f64>], t: f64| -> Result<Vec<Vec<f64>>, PlanError> {
            let correspondence = soft_correspondence(warped, &scene, t, self.sinkhorn_iterations);
            let goals = virtual_goals(&correspondence);
            let spline = fit(&model, &goals, self.lambda, dims)
                .ok_or_else(|| numerical("the spline system could not be solved"))?;
            Ok(model
                .iter()
                .map(|v| spline.apply(&model, v, dims))
                .collect())
        };
        loop {
            for _ in 0..self.inner_iterations.max(1) {
                warped = alternate(&warped, t)?;
            }
            if t <= t_final {
                break;
            }
            t = (t * self.annealing_rate).max(t_final);
        }
        // One more alternation at the final temperature.
        warped = alternate(&warped, t_final)?;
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
