//! The nonlinear quadcopter of the paper's Eqs. 4-7, its linearisation (Eq. 8), and the rotor
//! mixer and power model.
//!
//! State x = [vx, vy, vz, wx, wy, wz, theta, phi, psi, X, Y, Z]: body-frame velocities (m/s; body
//! z points down, so hovering thrust acts along -z), body rates (rad/s), pitch, roll, yaw (rad),
//! and the world position (m; Z up). Input u = [dT, Mx, My, Mz]: thrust above hover (N), so the
//! total thrust is T = m g + dT, and the body moments (N m).

use nalgebra::{SMatrix, SVector};

use crate::params::QuadParams;

/// The 12 states of one quadcopter (see the module docs for the order and units).
pub type State = SVector<f64, 12>;
/// The 4 inputs: [dT, Mx, My, Mz].
pub type Input = SVector<f64, 4>;
/// Rotor thrusts T1..T4, N.
pub type RotorThrusts = [f64; 4];

/// Index of each state in [`State`].
pub mod idx {
    /// Body velocity x.
    pub const VX: usize = 0;
    /// Body velocity y.
    pub const VY: usize = 1;
    /// Body velocity z (down).
    pub const VZ: usize = 2;
    /// Body rate about x.
    pub const WX: usize = 3;
    /// Body rate about y.
    pub const WY: usize = 4;
    /// Body rate about z.
    pub const WZ: usize = 5;
    /// Pitch.
    pub const THETA: usize = 6;
    /// Roll.
    pub const PHI: usize = 7;
    /// Yaw.
    pub const PSI: usize = 8;
    /// World X.
    pub const X: usize = 9;
    /// World Y.
    pub const Y: usize = 10;
    /// World Z (up).
    pub const Z: usize = 11;
}

/// The hover equilibrium at world position `p` (everything else zero).
pub fn hover_state(p: &regroup_core::Point) -> State {
    let mut x = State::zeros();
    x[idx::X] = p.x;
    x[idx::Y] = p.y;
    x[idx::Z] = p.z;
    x
}

/// Sines and cosines of pitch, roll and yaw, computed once per model evaluation.
struct Trig {
    st: f64,
    ct: f64,
    sp: f64,
    cp: f64,
    ss: f64,
    cs: f64,
}

impl Trig {
    fn of(x: &State) -> Trig {
        let (st, ct) = x[idx::THETA].sin_cos();
        let (sp, cp) = x[idx::PHI].sin_cos();
        let (ss, cs) = x[idx::PSI].sin_cos();
        Trig {
            st,
            ct,
            sp,
            cp,
            ss,
            cs,
        }
    }

    /// Eq. 6: the body velocities rotated into the world frame.
    fn world(&self, x: &State) -> regroup_core::Point {
        let (vx, vy, vz) = (x[idx::VX], x[idx::VY], x[idx::VZ]);
        let Trig {
            st,
            ct,
            sp,
            cp,
            ss,
            cs,
        } = *self;
        regroup_core::Point::new(
            vx * cs * ct + vy * (-ss * cp + cs * st * sp) + vz * (ss * sp + cs * st * cp),
            vx * ss * ct + vy * (cs * cp + ss * st * sp) + vz * (-cs * sp + ss * st * cp),
            vx * st - vy * ct * sp - vz * ct * cp,
        )
    }
}

/// dx/dt of the nonlinear model, Eqs. 4-7 with J_mp = 0 (so the gyroscopic terms of Eq. 5
/// vanish), written as the paper prints them.
pub fn derivative(params: &QuadParams, x: &State, u: &Input) -> State {
    let (vx, vy, vz) = (x[idx::VX], x[idx::VY], x[idx::VZ]);
    let (wx, wy, wz) = (x[idx::WX], x[idx::WY], x[idx::WZ]);
    let trig = Trig::of(x);
    let world = trig.world(x);
    let Trig { st, ct, sp, cp, .. } = trig;
    let g = params.gravity;
    let thrust = params.hover_thrust() + u[0];
    let (jx, jy, jz) = (params.inertia_x, params.inertia_y, params.inertia_z);
    State::from([
        // Eq. 4
        -vz * wy + vy * wz - g * st,
        -vx * wz + vz * wx + g * ct * sp,
        -vy * wx + vx * wy + g * ct * cp - thrust / params.mass,
        // Eq. 5, J_mp = 0
        (-wy * wz * (jz - jy) + u[1]) / jx,
        (-wx * wz * (jx - jz) + u[2]) / jy,
        u[3] / jz,
        // Eq. 7
        wy * cp - wz * sp,
        wx + wy * sp * st / ct + wz * cp * st / ct,
        wy * sp / ct + wz * cp / ct,
        // Eq. 6
        world.x,
        world.y,
        world.z,
    ])
}

/// The world-frame velocity (Ẋ, Ẏ, Ż) of Eq. 6, m/s: the body velocities rotated by yaw, pitch
/// and roll.
pub fn world_velocity(x: &State) -> regroup_core::Point {
    Trig::of(x).world(x)
}

/// The linearisation at hover, Eq. 8: dx/dt = A x + B u.
pub fn linearisation(params: &QuadParams) -> (SMatrix<f64, 12, 12>, SMatrix<f64, 12, 4>) {
    let mut a = SMatrix::<f64, 12, 12>::zeros();
    let mut b = SMatrix::<f64, 12, 4>::zeros();
    a[(idx::VX, idx::THETA)] = -params.gravity;
    a[(idx::VY, idx::PHI)] = params.gravity;
    a[(idx::THETA, idx::WY)] = 1.0;
    a[(idx::PHI, idx::WX)] = 1.0;
    a[(idx::PSI, idx::WZ)] = 1.0;
    a[(idx::X, idx::VX)] = 1.0;
    a[(idx::Y, idx::VY)] = 1.0;
    a[(idx::Z, idx::VZ)] = -1.0;
    b[(idx::VZ, 0)] = -1.0 / params.mass;
    b[(idx::WX, 1)] = 1.0 / params.inertia_x;
    b[(idx::WY, 2)] = 1.0 / params.inertia_y;
    b[(idx::WZ, 3)] = 1.0 / params.inertia_z;
    (a, b)
}

/// Rotor thrusts from the total thrust and moments, for a plus configuration.
///
/// Convention (body x forward, y right, z down): rotor 1 on the +x arm, 2 on +y, 3 on -x, 4 on
/// -y, each at distance ℓ. A rotor's thrust acts along -z, so rotor 4 (at -y) rolls positive
/// and rotor 2 negative, rotor 1 (at +x) pitches positive: Mx = ℓ (T4 - T2), My = ℓ (T1 - T3).
/// Rotors 1 and 3 turn one way and 2 and 4 the other, with reactive moment k_MT T_i each:
/// Mz = k_MT (T1 - T2 + T3 - T4). T = T1 + T2 + T3 + T4. This inverts those four relations.
pub fn rotor_thrusts(params: &QuadParams, thrust: f64, moments: [f64; 3]) -> RotorThrusts {
    let [mx, my, mz] = moments;
    let quarter = thrust / 4.0;
    let roll = mx / (2.0 * params.arm_length);
    let pitch = my / (2.0 * params.arm_length);
    let yaw = mz / (4.0 * params.moment_ratio);
    [
        quarter + pitch + yaw,
        quarter - roll - yaw,
        quarter - pitch + yaw,
        quarter + roll - yaw,
    ]
}

/// Total rotor power, W: sum of k_P |T_i|^(3/2) (momentum theory's P^2 ∝ T^3, the paper's
/// Section VI). A rotor asked for negative thrust still draws power, hence |T_i|.
pub fn power(params: &QuadParams, thrusts: &RotorThrusts) -> f64 {
    thrusts
        .iter()
        // |T|^(3/2) as |T| sqrt|T|: the same number, several times faster than powf.
        .map(|t| params.power_constant * t.abs() * t.abs().sqrt())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hover_is_an_equilibrium_of_the_model() {
        let x = hover_state(&regroup_core::Point::new(3.0, -2.0, 10.0));
        let d = derivative(&QuadParams::default(), &x, &Input::zeros());
        assert!(d.norm() < 1e-15, "{d}");
    }

    #[test]
    fn linearisation_equals_the_numerical_jacobian_at_hover() {
        let params = QuadParams::default();
        let x0 = hover_state(&regroup_core::Point::new(1.0, 2.0, 10.0));
        let u0 = Input::zeros();
        let (a, b) = linearisation(&params);
        let h = 1e-6;
        for j in 0..12 {
            let mut plus = x0;
            let mut minus = x0;
            plus[j] += h;
            minus[j] -= h;
            let column =
                (derivative(&params, &plus, &u0) - derivative(&params, &minus, &u0)) / (2.0 * h);
            for i in 0..12 {
                assert!(
                    (column[i] - a[(i, j)]).abs() < 1e-6,
                    "A[{i},{j}]: numerical {} vs Eq. 8 {}",
                    column[i],
                    a[(i, j)]
                );
            }
        }
        for j in 0..4 {
            let mut plus = u0;
            let mut minus = u0;
            plus[j] += h;
            minus[j] -= h;
            let column =
                (derivative(&params, &x0, &plus) - derivative(&params, &x0, &minus)) / (2.0 * h);
            for i in 0..12 {
                assert!(
                    (column[i] - b[(i, j)]).abs() < 1e-6 * b[(i, j)].abs().max(1.0),
                    "B[{i},{j}]"
                );
            }
        }
    }

    #[test]
    fn mixer_inverts_its_conventions() {
        let params = QuadParams::default();
        let t = rotor_thrusts(&params, 8.0, [0.1, -0.2, 0.05]);
        let l = params.arm_length;
        let k = params.moment_ratio;
        assert!((t.iter().sum::<f64>() - 8.0).abs() < 1e-12);
        assert!((l * (t[3] - t[1]) - 0.1).abs() < 1e-12);
        assert!((l * (t[0] - t[2]) + 0.2).abs() < 1e-12);
        assert!((k * (t[0] - t[1] + t[2] - t[3]) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn hover_power_is_four_equal_rotors() {
        let params = QuadParams {
            power_constant: 2.0,
            ..QuadParams::default()
        };
        let t = rotor_thrusts(&params, params.hover_thrust(), [0.0; 3]);
        assert!(t.iter().all(|ti| (ti - 0.8 * 9.81 / 4.0).abs() < 1e-12));
        assert!((power(&params, &t) - params.hover_power()).abs() < 1e-12);
        // 4 * 2 * (1.962)^1.5
        assert!((params.hover_power() - 8.0 * 1.962_f64.powf(1.5)).abs() < 1e-12);
    }
}
