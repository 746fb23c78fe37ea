//! Parameters: the quadcopter of the paper's Table 1, the power model, and the LQR weights of
//! its appendix.

/// The quadcopter's physical parameters. Defaults: the paper's Table 1 (from its reference 30),
/// with the motor-propeller inertia J_mp taken as 0 as the table says (≈ 0), and the power
/// constant of [`QuadParams::power_constant`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuadParams {
    /// g, gravitational acceleration, m/s^2. Table 1: 9.81.
    pub gravity: f64,
    /// m, mass, kg. Table 1: 0.8.
    pub mass: f64,
    /// ℓ, arm length from the centre to each rotor, m. Table 1: 0.2.
    pub arm_length: f64,
    /// J_x, moment of inertia about body x, kg m^2. Table 1: 1.8e-3.
    pub inertia_x: f64,
    /// J_y, moment of inertia about body y, kg m^2. Table 1: 1.8e-3.
    pub inertia_y: f64,
    /// J_z, moment of inertia about body z, kg m^2. Table 1: 1.5e-3.
    pub inertia_z: f64,
    /// k_MT, ratio of a rotor's reactive moment to its thrust, m. Table 1: 0.1.
    pub moment_ratio: f64,
    /// k_P, rotor power per thrust^(3/2), W / N^(3/2): P_i = k_P |T_i|^(3/2) (the paper: P^2 ∝
    /// T^3; it does not give the constant). Default 1.949, calibrated on ONE published entry:
    /// with it, swarm 1 case 1 flown by DOA with the step reference gives the paper's E =
    /// 0.4301 J (Table 6); E is proportional to k_P, so every other E is a prediction. (Momentum
    /// theory's 1/sqrt(2 rho A) gives this for a rotor disc of 0.107 m^2 in air of 1.225 kg/m^3.)
    /// Recompute with `cargo run --release -p regroup-metrics --example paper_energies`.
    pub power_constant: f64,
    /// Thrust-to-weight ratio: the four rotors at full thrust lift this many times the drone's
    /// weight, so each rotor gives at most `thrust_to_weight m g / 4`, N (and at least 0: a
    /// rotor does not push). Table 1 gives no limit; default 2, the usual design rule for
    /// multirotors (hover at about half of full thrust). The paper's flights use at most 1.41
    /// times a rotor's hover thrust, so the limit never acts on them
    /// (`cargo run --release -p regroup-mission --example peak_thrust`). Must exceed 1.
    pub thrust_to_weight: f64,
}

impl Default for QuadParams {
    fn default() -> Self {
        QuadParams {
            gravity: 9.81,
            mass: 0.8,
            arm_length: 0.2,
            inertia_x: 1.8e-3,
            inertia_y: 1.8e-3,
            inertia_z: 1.5e-3,
            moment_ratio: 0.1,
            power_constant: 1.949,
            thrust_to_weight: 2.0,
        }
    }
}

impl QuadParams {
    /// Thrust at hover, m g, N.
    pub fn hover_thrust(&self) -> f64 {
        self.mass * self.gravity
    }

    /// The largest thrust one rotor gives, `thrust_to_weight m g / 4`, N.
    pub fn max_rotor_thrust(&self) -> f64 {
        self.thrust_to_weight * self.hover_thrust() / 4.0
    }

    /// Total rotor power at hover, 4 k_P (m g / 4)^(3/2), W.
    pub fn hover_power(&self) -> f64 {
        4.0 * self.power_constant * (self.hover_thrust() / 4.0).powf(1.5)
    }
}

/// The LQR weights: `Q` on the 15 augmented states (the 12 of [`crate::model::State`], then the
/// three position integrators), `R` on the 4 inputs. Defaults: the paper's appendix, R = I_4.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqrWeights {
    /// Diagonal of Q, in the order vx, vy, vz, wx, wy, wz, theta, phi, psi, X, Y, Z, xi_X, xi_Y,
    /// xi_Z. Appendix: 0.5, 0.8, 1000, 0.5, 0.5, 0.5, 1, 1, 1, 1, 1.5, 2000, 0.5, 0.8, 1000.
    pub q_diagonal: [f64; 15],
    /// Diagonal of R, in the order dT, Mx, My, Mz. Appendix: R = I_4.
    pub r_diagonal: [f64; 4],
}

impl Default for LqrWeights {
    fn default() -> Self {
        LqrWeights {
            q_diagonal: [
                0.5, 0.8, 1000.0, 0.5, 0.5, 0.5, 1.0, 1.0, 1.0, 1.0, 1.5, 2000.0, 0.5, 0.8, 1000.0,
            ],
            r_diagonal: [1.0; 4],
        }
    }
}
