//! LQR with integral action, the paper's Eq. 9.
//!
//! The design model is Eq. 8 augmented with three integrators `xi' = r - [X, Y, Z]` (for the
//! design, `r = 0`: `xi' = -[X, Y, Z]`), weighted by the appendix's Q and R. The Riccati
//! solution gives `K` (4 x 15), and the control is
//!
//! `u = Ki xi - Kp (x - x_s)`, with `Kp = K[:, :12]`, `Ki = -K[:, 12:]`,
//!
//! where `x_s` is the hover equilibrium at the position the drone hovered at before the
//! reconfiguration. Only the integral term drives the move to a new slot: this is the reading
//! under which the paper's kinetic energies come out (one drone stepping 2 sqrt 2 m: 0.44 J).

use nalgebra::{DMatrix, SMatrix, SVector};

use crate::care::{CareError, CareSolution, solve_care};
use crate::model::{Input, State, linearisation};
use crate::params::{LqrWeights, QuadParams};

/// The augmented design model: (A, B) with 15 states and 4 inputs.
pub fn augmented_model(params: &QuadParams) -> (DMatrix<f64>, DMatrix<f64>) {
    let (a12, b12) = linearisation(params);
    let mut a = DMatrix::<f64>::zeros(15, 15);
    let mut b = DMatrix::<f64>::zeros(15, 4);
    a.view_mut((0, 0), (12, 12)).copy_from(&a12);
    b.view_mut((0, 0), (12, 4)).copy_from(&b12);
    for axis in 0..3 {
        a[(12 + axis, 9 + axis)] = -1.0;
    }
    (a, b)
}

/// The designed controller: its gains, and the Riccati solution they came from.
#[derive(Debug, Clone)]
pub struct Controller {
    /// Kp, the state-feedback gain on `x - x_s`.
    pub kp: SMatrix<f64, 4, 12>,
    /// Ki, the gain on the integrators.
    pub ki: SMatrix<f64, 4, 3>,
    /// The Riccati solution (P, K, residual, closed-loop stability margin).
    pub care: CareSolution,
}

impl Controller {
    /// Designs the LQR-I for the quadcopter `params` with weights `weights`.
    pub fn design(params: &QuadParams, weights: &LqrWeights) -> Result<Controller, CareError> {
        let (a, b) = augmented_model(params);
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&weights.q_diagonal));
        let r = DMatrix::from_diagonal(&nalgebra::DVector::from_row_slice(&weights.r_diagonal));
        let care = solve_care(&a, &b, &q, &r)?;
        let kp = SMatrix::<f64, 4, 12>::from_fn(|i, j| care.k[(i, j)]);
        let ki = SMatrix::<f64, 4, 3>::from_fn(|i, j| -care.k[(i, 12 + j)]);
        Ok(Controller { kp, ki, care })
    }

    /// Eq. 9: `u = Ki xi - Kp (x - x_s)`.
    pub fn control(&self, x: &State, integral: &SVector<f64, 3>, hover: &State) -> Input {
        self.ki * integral - self.kp * (x - hover)
    }
}
