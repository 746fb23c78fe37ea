//! The simulator's inner loop: drones in blocks of [`LANES`], structure of arrays.
//!
//! Each quantity of a block is an array over its drones (`x[state][lane]`), and every operation
//! of a step (control law, rotor mixing and power, the four RK4 stages of Eqs. 4-7) is a loop
//! over lanes with no branches, no allocation and no library calls ([`crate::fast_trig`] for
//! the attitude's sines and cosines), so that the compiler turns it into SIMD code. Blocks are
//! independent, so threads take whole blocks and the result does not depend on their number.
//!
//! [`crate::model::derivative`] is the same model one drone at a time; a test keeps the two in
//! agreement.

// Loops index lanes and states explicitly: the same index walks several arrays at once, which is
// the shape the vectoriser wants.
#![allow(clippy::needless_range_loop)]

use crate::control::Controller;
use crate::fast_trig::sin_cos;
use crate::model::idx;
use crate::params::QuadParams;

/// Drones per block: two AVX2 registers of doubles, four SSE2 ones.
pub const LANES: usize = 8;

/// One value per drone of a block.
pub type Lane = [f64; LANES];

const ZERO: Lane = [0.0; LANES];

/// Constants of the step, gathered once.
#[derive(Debug, Clone, Copy)]
pub struct StepConstants {
    kp: [[f64; 12]; 4],
    ki: [[f64; 3]; 4],
    gravity: f64,
    /// 1 / m, and below 1 / J: multiplications in the step instead of divisions.
    inverse_mass: f64,
    hover_thrust: f64,
    inertia: [f64; 3],
    inverse_inertia: [f64; 3],
    arm_length: f64,
    moment_ratio: f64,
    power_constant: f64,
    hover_power: f64,
    dt: f64,
    /// The largest thrust a rotor gives, N.
    max_rotor_thrust: f64,
    /// The largest position error the integrators see, m (see [`StepConstants::with_max_error`]).
    max_error: f64,
}

impl StepConstants {
    /// The constants for `quad` under `controller`, integration step `dt` (s).
    pub fn new(quad: &QuadParams, controller: &Controller, dt: f64) -> Self {
        StepConstants {
            kp: std::array::from_fn(|i| std::array::from_fn(|j| controller.kp[(i, j)])),
            ki: std::array::from_fn(|i| std::array::from_fn(|j| controller.ki[(i, j)])),
            gravity: quad.gravity,
            inverse_mass: 1.0 / quad.mass,
            hover_thrust: quad.hover_thrust(),
            inertia: [quad.inertia_x, quad.inertia_y, quad.inertia_z],
            inverse_inertia: [
                1.0 / quad.inertia_x,
                1.0 / quad.inertia_y,
                1.0 / quad.inertia_z,
            ],
            arm_length: quad.arm_length,
            moment_ratio: quad.moment_ratio,
            power_constant: quad.power_constant,
            hover_power: quad.hover_power(),
            dt,
            max_rotor_thrust: quad.max_rotor_thrust(),
            max_error: f64::INFINITY,
        }
    }

    /// The same, with the position error the integrators see clamped to `max_error` metres (in
    /// norm): see [`crate::SimParams::max_tracking_error_m`].
    pub fn with_max_error(mut self, max_error: f64) -> Self {
        self.max_error = max_error;
        self
    }
}

/// Everything a block holds about one drone, to move drones between blocks (after a failure,
/// the survivors are regrouped into full blocks).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LaneState {
    /// The 12 states.
    pub x: [f64; 12],
    /// The position-error integrators.
    pub integral: [f64; 3],
    /// The controller's equilibrium position, m.
    pub hover: [f64; 3],
    /// Where the reference starts, m.
    pub from: [f64; 3],
    /// Where it ends, m.
    pub to: [f64; 3],
    /// The control held over the next step.
    pub u: [f64; 4],
    /// Energy above hover so far, J.
    pub energy: f64,
    /// Whether the control held over the next step had a rotor at its limit.
    pub saturated: bool,
}

/// The working arrays of one RK4 step ([`Block::rk4`]), aligned to a cache line.
#[repr(C, align(64))]
struct Rk4Scratch {
    /// The current stage's derivative.
    k: [Lane; 12],
    /// The current stage's position errors (the integrators' derivative).
    e: [Lane; 3],
    /// The state at which the current stage is evaluated.
    stage_x: [Lane; 12],
    /// k1 + 2 k2 + 2 k3 + k4.
    sum_x: [Lane; 12],
    /// The same for the integrators.
    sum_e: [Lane; 3],
}

/// Up to [`LANES`] drones. Lanes past `len` repeat lane 0 (they are integrated and ignored).
#[derive(Debug, Clone)]
pub struct Block {
    /// Number of real drones, 1..=LANES.
    pub len: usize,
    /// The 12 states of Eqs. 4-7 ([`idx`] order).
    pub x: [Lane; 12],
    /// The three position-error integrators of the LQR-I.
    pub integral: [Lane; 3],
    /// The equilibrium the controller was linearised about (the hover position), m.
    pub hover: [Lane; 3],
    /// Where each reference starts, m.
    pub from: [Lane; 3],
    /// Where each reference ends, m.
    pub to: [Lane; 3],
    /// The control held over the next step (thrust deviation and three moments).
    pub u: [Lane; 4],
    /// Energy above hover so far, J.
    pub energy: Lane,
    /// Per lane: whether the control held over the next step had a rotor at its limit (its
    /// integrators then hold).
    pub saturated: [bool; LANES],
    /// Whether any lane's error may reach the tracking-error clamp (a leg, or a distance from
    /// its start, of 90 % of it or more); only such blocks look for it in each step.
    pub long: bool,
}

impl Block {
    /// A block of drones hovering at `hover[k]` and flying from `from[k]` to `to[k]`.
    ///
    /// # Panics
    /// If the three slices differ in length or hold no drone or more than [`LANES`].
    pub fn new(hover: &[[f64; 3]], from: &[[f64; 3]], to: &[[f64; 3]], c: &StepConstants) -> Self {
        let len = hover.len();
        assert!((1..=LANES).contains(&len) && from.len() == len && to.len() == len);
        let lane = |v: &[[f64; 3]], d: usize| -> Lane {
            std::array::from_fn(|l| v[if l < len { l } else { 0 }][d])
        };
        let hover_lanes: [Lane; 3] = std::array::from_fn(|d| lane(hover, d));
        let mut x = [ZERO; 12];
        x[idx::X] = hover_lanes[0];
        x[idx::Y] = hover_lanes[1];
        x[idx::Z] = hover_lanes[2];
        let mut block = Block {
            len,
            x,
            integral: [ZERO; 3],
            hover: hover_lanes,
            from: std::array::from_fn(|d| lane(from, d)),
            to: std::array::from_fn(|d| lane(to, d)),
            u: [ZERO; 4],
            energy: ZERO,
            saturated: [false; LANES],
            long: false,
        };
        block.long = block.may_reach_the_clamp(c);
        (block.u, block.saturated) =
            saturate(c, control(c, &block.x, &block.integral, &block.hover));
        block
    }

    /// A block of the drones `states` (1 to [`LANES`] of them), exactly as they were.
    ///
    /// # Panics
    /// If `states` is empty or longer than [`LANES`].
    pub fn from_states(states: &[LaneState]) -> Self {
        let len = states.len();
        assert!((1..=LANES).contains(&len));
        let pick = |l: usize| &states[if l < len { l } else { 0 }];
        Block {
            len,
            x: std::array::from_fn(|s| std::array::from_fn(|l| pick(l).x[s])),
            integral: std::array::from_fn(|d| std::array::from_fn(|l| pick(l).integral[d])),
            hover: std::array::from_fn(|d| std::array::from_fn(|l| pick(l).hover[d])),
            from: std::array::from_fn(|d| std::array::from_fn(|l| pick(l).from[d])),
            to: std::array::from_fn(|d| std::array::from_fn(|l| pick(l).to[d])),
            u: std::array::from_fn(|i| std::array::from_fn(|l| pick(l).u[i])),
            energy: std::array::from_fn(|l| pick(l).energy),
            saturated: std::array::from_fn(|l| pick(l).saturated),
            long: false,
        }
    }

    /// Whether a lane's error may reach 90 % of the tracking-error clamp: its leg plus how far
    /// it is from the leg's start bound the error for as long as it follows the leg.
    fn may_reach_the_clamp(&self, c: &StepConstants) -> bool {
        (0..self.len).any(|l| {
            let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            let leg = norm(std::array::from_fn(|d| self.to[d][l] - self.from[d][l]));
            let off = norm(std::array::from_fn(|d| {
                self.x[idx::X + d][l] - self.from[d][l]
            }));
            leg + off >= 0.9 * c.max_error
        })
    }

    /// After the block was built from states ([`Block::from_states`]), for `c`: whether it
    /// must look for the tracking-error clamp.
    pub fn prepare(&mut self, c: &StepConstants) {
        self.long = self.may_reach_the_clamp(c);
    }

    /// Recomputes the control held over the next step from the current state (after the block
    /// was built from states whose control is not known).
    pub fn refresh_control(&mut self, c: &StepConstants) {
        self.long = self.may_reach_the_clamp(c);
        (self.u, self.saturated) = saturate(c, control(c, &self.x, &self.integral, &self.hover));
    }

    /// Lane `l`'s drone.
    pub fn state(&self, l: usize) -> LaneState {
        LaneState {
            x: std::array::from_fn(|s| self.x[s][l]),
            integral: std::array::from_fn(|d| self.integral[d][l]),
            hover: std::array::from_fn(|d| self.hover[d][l]),
            from: std::array::from_fn(|d| self.from[d][l]),
            to: std::array::from_fn(|d| self.to[d][l]),
            u: std::array::from_fn(|i| self.u[i][l]),
            energy: self.energy[l],
            saturated: self.saturated[l],
        }
    }

    /// Advances `steps` RK4 steps from step number `first_step` (t = step x dt), the references
    /// at `progress(t)` of the way from `from` to `to`.
    ///
    /// On x86-64 CPUs with AVX-512 or AVX2 the same code runs compiled for those vector units
    /// (chosen at run time, so the binary still runs on any x86-64). The results are identical
    /// bit for bit: the wider code performs the same IEEE operations in the same order (Rust
    /// does not contract a * b + c into fused multiply-adds).
    pub fn advance(
        &mut self,
        c: &StepConstants,
        first_step: usize,
        steps: usize,
        progress: impl Fn(f64) -> f64,
    ) {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                // SAFETY: `advance_avx512` only requires AVX-512F, which the CPU has (checked
                // on the line above); it is otherwise the safe `advance_portable`.
                #[allow(unsafe_code)]
                unsafe {
                    self.advance_avx512(c, first_step, steps, progress)
                };
                return;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: as above, for AVX2.
                #[allow(unsafe_code)]
                unsafe {
                    self.advance_avx2(c, first_step, steps, progress)
                };
                return;
            }
        }
        self.advance_portable(c, first_step, steps, progress);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn advance_avx512(
        &mut self,
        c: &StepConstants,
        first_step: usize,
        steps: usize,
        progress: impl Fn(f64) -> f64,
    ) {
        self.advance_portable(c, first_step, steps, progress);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn advance_avx2(
        &mut self,
        c: &StepConstants,
        first_step: usize,
        steps: usize,
        progress: impl Fn(f64) -> f64,
    ) {
        self.advance_portable(c, first_step, steps, progress);
    }

    /// [`Block::advance`] for whatever instruction set the caller is compiled for.
    #[inline(always)]
    fn advance_portable(
        &mut self,
        c: &StepConstants,
        first_step: usize,
        steps: usize,
        progress: impl Fn(f64) -> f64,
    ) {
        let dt = c.dt;
        for step in first_step..first_step + steps {
            // Time from the step count, not by accumulation, so that it has no drift.
            let t = step as f64 * dt;
            let thrusts = rotor_thrusts(c, &self.u);
            let power = power(c, &thrusts);
            for l in 0..LANES {
                self.energy[l] += (power[l] - c.hover_power) * dt;
            }
            // Anti-windup by conditional integration: while a rotor is at its limit, the drone's
            // integrators hold (integrating on would only wind up what the rotors cannot give).
            let holding = self.saturated.contains(&true).then_some(self.saturated);
            let (p0, p_half, p1) = (progress(t), progress(t + dt / 2.0), progress(t + dt));
            // Whether the error clamp may act in this step: only in a block with a long leg,
            // from the error at the step's start with room for what one step of motion can add
            // (0.1 %: 12 mm at 12 m, a speed of 12 m/s).
            let may_clamp = self.long && {
                let mut far = ZERO;
                for d in 0..3 {
                    for l in 0..LANES {
                        let reference = self.from[d][l] + (self.to[d][l] - self.from[d][l]) * p0;
                        let e = reference - self.x[idx::X + d][l];
                        far[l] += e * e;
                    }
                }
                extremes(&[far]).1 > 0.998 * c.max_error * c.max_error
            };
            self.rk4(c, p0, p_half, p1, holding, may_clamp);
            (self.u, self.saturated) =
                saturate(c, control(c, &self.x, &self.integral, &self.hover));
        }
    }

    /// One classical RK4 step of Eqs. 4-7 and the integrators, `u` held constant.
    ///
    /// Its working arrays live in one 64-byte-aligned [`Rk4Scratch`], which makes the compiler
    /// align the stack frame of the step: each lane of the arrays (and each vector it spills)
    /// then sits on one cache line. Without it, whether the frame happened to be aligned
    /// depended on the callers' frame sizes, and the same step ran faster or slower from one
    /// build to the next (BENCHMARKS.md, "The simulator under the mission layer").
    #[inline(always)]
    fn rk4(
        &mut self,
        c: &StepConstants,
        p0: f64,
        p_half: f64,
        p1: f64,
        holding: Option<[bool; LANES]>,
        may_clamp: bool,
    ) {
        let dt = c.dt;
        let sixth = dt / 6.0;
        let mut scratch = Rk4Scratch {
            k: [ZERO; 12],
            e: [ZERO; 3],
            stage_x: self.x,
            sum_x: [ZERO; 12],
            sum_e: [ZERO; 3],
        };
        let Rk4Scratch {
            k,
            e,
            stage_x,
            sum_x,
            sum_e,
        } = &mut scratch;
        for (stage, (progress, weight, next_offset)) in [
            (p0, 1.0, dt / 2.0),
            (p_half, 2.0, dt / 2.0),
            (p_half, 2.0, dt),
            (p1, 1.0, 0.0),
        ]
        .into_iter()
        .enumerate()
        {
            derivative_into(c, stage_x, &self.u, k);
            for d in 0..3 {
                for l in 0..LANES {
                    let reference = self.from[d][l] + (self.to[d][l] - self.from[d][l]) * progress;
                    e[d][l] = reference - stage_x[idx::X + d][l];
                    sum_e[d][l] += weight * e[d][l];
                }
            }
            for s in 0..12 {
                for l in 0..LANES {
                    sum_x[s][l] += weight * k[s][l];
                }
            }
            if stage < 3 {
                for s in 0..12 {
                    for l in 0..LANES {
                        stage_x[s][l] = self.x[s][l] + k[s][l] * next_offset;
                    }
                }
            }
        }
        for s in 0..12 {
            for l in 0..LANES {
                self.x[s][l] += sum_x[s][l] * sixth;
            }
        }
        // The error the integrators see over the step (its RK4 mean, sum_e / 6) is bounded (a
        // long step asks for no more than a `max_error` step does), and zero while a rotor
        // saturates. Rare, so the lanes one by one; when neither acts the step is unchanged, bit
        // for bit.
        if holding.is_some() || may_clamp {
            let limit = 6.0 * c.max_error;
            for l in 0..LANES {
                let squared = sum_e[0][l] * sum_e[0][l]
                    + sum_e[1][l] * sum_e[1][l]
                    + sum_e[2][l] * sum_e[2][l];
                if holding.is_some_and(|h| h[l]) {
                    for row in sum_e.iter_mut() {
                        row[l] = 0.0;
                    }
                } else if squared > limit * limit {
                    let scale = limit / squared.sqrt();
                    for row in sum_e.iter_mut() {
                        row[l] *= scale;
                    }
                }
            }
        }
        for d in 0..3 {
            for l in 0..LANES {
                self.integral[d][l] += sum_e[d][l] * sixth;
            }
        }
    }

    /// Whether every real drone's state is finite.
    pub fn finite(&self) -> bool {
        self.x
            .iter()
            .all(|s| s[..self.len].iter().all(|v| v.is_finite()))
    }

    /// The rotor thrusts of the control held now, N, per rotor.
    pub fn thrusts(&self, c: &StepConstants) -> [Lane; 4] {
        rotor_thrusts(c, &self.u)
    }

    /// Total rotor power of the control held now, W.
    pub fn power(&self, c: &StepConstants) -> Lane {
        power(c, &rotor_thrusts(c, &self.u))
    }
}

/// The LQR-I law, u = Ki xi - Kp (x - x_hover) (Eq. 9); only positions differ from hover.
#[inline(always)]
fn control(
    c: &StepConstants,
    x: &[Lane; 12],
    integral: &[Lane; 3],
    hover: &[Lane; 3],
) -> [Lane; 4] {
    let mut deviation = *x;
    for d in 0..3 {
        for l in 0..LANES {
            deviation[idx::X + d][l] -= hover[d][l];
        }
    }
    let mut u = [ZERO; 4];
    for i in 0..4 {
        for (j, row) in deviation.iter().enumerate() {
            for l in 0..LANES {
                u[i][l] -= c.kp[i][j] * row[l];
            }
        }
        for (j, xi) in integral.iter().enumerate() {
            for l in 0..LANES {
                u[i][l] += c.ki[i][j] * xi[l];
            }
        }
    }
    u
}

/// The smallest and largest value of `lanes`, by comparisons that vectorise. (A NaN is passed
/// over; a state that is not finite is caught after the step, as before.)
#[inline(always)]
fn extremes<const N: usize>(lanes: &[Lane; N]) -> (f64, f64) {
    let mut low = lanes[0];
    let mut high = lanes[0];
    for lane in &lanes[1..] {
        for l in 0..LANES {
            low[l] = if lane[l] < low[l] { lane[l] } else { low[l] };
            high[l] = if lane[l] > high[l] { lane[l] } else { high[l] };
        }
    }
    let (mut lo, mut hi) = (low[0], high[0]);
    for l in 1..LANES {
        lo = if low[l] < lo { low[l] } else { lo };
        hi = if high[l] > hi { high[l] } else { hi };
    }
    (lo, hi)
}

/// The input the rotors can give, with each rotor's thrust in [0, T_max]. Where `u` asks for
/// more (or less) than a rotor can give, the mixer desaturates as flight stacks do, keeping the
/// attitude authority first: it shifts the collective thrust (all four rotors alike, which leaves
/// the moments as they are) until every rotor is in range, and only when the moments alone need
/// more than the range does it scale them down to fit. A drone whose rotors are all within range
/// keeps `u` exactly, bit for bit.
#[inline(always)]
fn saturate(c: &StepConstants, mut u: [Lane; 4]) -> ([Lane; 4], [bool; LANES]) {
    let thrusts = rotor_thrusts(c, &u);
    let top = c.max_rotor_thrust;
    let mut saturated = [false; LANES];
    let (low, high) = extremes(&thrusts);
    if low >= 0.0 && high <= top {
        return (u, saturated);
    }
    // Rare: the lanes one by one.
    for l in 0..LANES {
        if !thrusts.iter().any(|t| t[l] < 0.0 || t[l] > top) {
            continue;
        }
        saturated[l] = true;
        let collective = (c.hover_thrust + u[0][l]) / 4.0;
        // Each rotor's share of the moments.
        let mut moment: [f64; 4] = std::array::from_fn(|i| thrusts[i][l] - collective);
        let (low, high) = moment
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| {
                (lo.min(*m), hi.max(*m))
            });
        if high - low > top {
            let scale = top / (high - low);
            moment = moment.map(|m| m * scale);
        }
        let (low, high) = moment
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), m| {
                (lo.min(*m), hi.max(*m))
            });
        // The collective nearest to the one asked for that keeps every rotor in range.
        let collective = collective.max(-low).min(top - high);
        let [t1, t2, t3, t4] = moment.map(|m| (collective + m).clamp(0.0, top));
        u[0][l] = (t1 + t2 + t3 + t4) - c.hover_thrust;
        u[1][l] = c.arm_length * (t4 - t2);
        u[2][l] = c.arm_length * (t1 - t3);
        u[3][l] = c.moment_ratio * (t1 - t2 + t3 - t4);
    }
    (u, saturated)
}

/// The rotor thrusts of a plus configuration; see [`crate::model::rotor_thrusts`].
#[inline(always)]
fn rotor_thrusts(c: &StepConstants, u: &[Lane; 4]) -> [Lane; 4] {
    let mut out = [ZERO; 4];
    for l in 0..LANES {
        let quarter = (c.hover_thrust + u[0][l]) / 4.0;
        let roll = u[1][l] / (2.0 * c.arm_length);
        let pitch = u[2][l] / (2.0 * c.arm_length);
        let yaw = u[3][l] / (4.0 * c.moment_ratio);
        out[0][l] = quarter + pitch + yaw;
        out[1][l] = quarter - roll - yaw;
        out[2][l] = quarter - pitch + yaw;
        out[3][l] = quarter + roll - yaw;
    }
    out
}

/// Total rotor power, k_P sum |T_i|^(3/2); see [`crate::model::power`].
#[inline(always)]
fn power(c: &StepConstants, thrusts: &[Lane; 4]) -> Lane {
    let mut p = ZERO;
    for t in thrusts {
        for l in 0..LANES {
            p[l] += c.power_constant * t[l].abs() * t[l].abs().sqrt();
        }
    }
    p
}

/// dx/dt of Eqs. 4-7 (J_mp = 0) for a block; the same expressions as
/// [`crate::model::derivative`].
#[inline(always)]
fn derivative_into(c: &StepConstants, x: &[Lane; 12], u: &[Lane; 4], out: &mut [Lane; 12]) {
    let [jx, jy, jz] = c.inertia;
    let [inv_jx, inv_jy, inv_jz] = c.inverse_inertia;
    let g = c.gravity;
    for l in 0..LANES {
        let (vx, vy, vz) = (x[idx::VX][l], x[idx::VY][l], x[idx::VZ][l]);
        let (wx, wy, wz) = (x[idx::WX][l], x[idx::WY][l], x[idx::WZ][l]);
        let (st, ct) = sin_cos(x[idx::THETA][l]);
        let (sp, cp) = sin_cos(x[idx::PHI][l]);
        let (ss, cs) = sin_cos(x[idx::PSI][l]);
        let thrust = c.hover_thrust + u[0][l];
        let inv_ct = 1.0 / ct;
        // Eq. 4
        out[idx::VX][l] = -vz * wy + vy * wz - g * st;
        out[idx::VY][l] = -vx * wz + vz * wx + g * ct * sp;
        out[idx::VZ][l] = -vy * wx + vx * wy + g * ct * cp - thrust * c.inverse_mass;
        // Eq. 5, J_mp = 0
        out[idx::WX][l] = (-wy * wz * (jz - jy) + u[1][l]) * inv_jx;
        out[idx::WY][l] = (-wx * wz * (jx - jz) + u[2][l]) * inv_jy;
        out[idx::WZ][l] = u[3][l] * inv_jz;
        // Eq. 7
        out[idx::THETA][l] = wy * cp - wz * sp;
        out[idx::PHI][l] = wx + (wy * sp + wz * cp) * st * inv_ct;
        out[idx::PSI][l] = (wy * sp + wz * cp) * inv_ct;
        // Eq. 6
        out[idx::X][l] =
            vx * cs * ct + vy * (-ss * cp + cs * st * sp) + vz * (ss * sp + cs * st * cp);
        out[idx::Y][l] =
            vx * ss * ct + vy * (cs * cp + ss * st * sp) + vz * (-cs * sp + ss * st * cp);
        out[idx::Z][l] = vx * st - vy * ct * sp - vz * ct * cp;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::{self, State};
    use crate::params::LqrWeights;
    use rand::{RngExt, SeedableRng};

    /// The block's derivative equals the one-drone model on random states and inputs.
    #[test]
    fn block_derivative_equals_the_model() {
        let quad = QuadParams::default();
        let controller = Controller::design(&quad, &LqrWeights::default()).unwrap();
        let c = StepConstants::new(&quad, &controller, 1e-3);
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        for _ in 0..200 {
            let states: Vec<State> = (0..LANES)
                .map(|_| State::from_fn(|_, _| rng.random_range(-1.2..1.2)))
                .collect();
            let inputs: Vec<[f64; 4]> = (0..LANES)
                .map(|_| std::array::from_fn(|_| rng.random_range(-2.0..2.0)))
                .collect();
            let x: [Lane; 12] = std::array::from_fn(|s| std::array::from_fn(|l| states[l][s]));
            let u: [Lane; 4] = std::array::from_fn(|i| std::array::from_fn(|l| inputs[l][i]));
            let mut d = [ZERO; 12];
            derivative_into(&c, &x, &u, &mut d);
            for l in 0..LANES {
                let expected = model::derivative(&quad, &states[l], &inputs[l].into());
                for s in 0..12 {
                    let scale = 1.0 + expected[s].abs();
                    assert!(
                        (d[s][l] - expected[s]).abs() <= 1e-13 * scale,
                        "state {s}: {} vs {}",
                        d[s][l],
                        expected[s]
                    );
                }
            }
        }
    }

    /// The mixer's saturation leaves an input the rotors can give unchanged, bit for bit, and
    /// brings one they cannot into range: by shifting the collective when that suffices (the
    /// moments kept exactly), by scaling the moments when they alone need more than the range.
    #[test]
    fn saturation_keeps_what_the_rotors_can_give_and_the_moments_first() {
        let quad = QuadParams::default();
        let controller = Controller::design(&quad, &LqrWeights::default()).unwrap();
        let c = StepConstants::new(&quad, &controller, 1e-3);
        let top = quad.max_rotor_thrust();
        let lane = |v: [f64; LANES]| v;
        // Lane 0 within range; lane 1 too much collective with a pitch moment; lane 2 a roll
        // moment wider than the range; lane 3 negative collective.
        let mut u = [ZERO; 4];
        u[0] = lane([
            0.5,
            3.0 * quad.hover_thrust(),
            0.0,
            -2.0 * quad.hover_thrust(),
            0.0,
            0.0,
            0.0,
            0.0,
        ]);
        u[1] = lane([
            0.01,
            0.0,
            4.0 * top * quad.arm_length,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ]);
        u[2] = lane([-0.02, 0.1, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0]);
        let (out, saturated) = saturate(&c, u);
        assert_eq!(&saturated[..4], &[false, true, true, true]);
        for i in 0..4 {
            assert_eq!(out[i][0].to_bits(), u[i][0].to_bits(), "lane 0 input {i}");
        }
        let thrusts = rotor_thrusts(&c, &out);
        for l in 0..4 {
            for t in &thrusts {
                assert!(t[l] >= -1e-12 && t[l] <= top + 1e-12, "lane {l}: {}", t[l]);
            }
        }
        // Lane 1: the pitch moment is kept, the collective given up.
        assert!((out[2][1] - u[2][1]).abs() < 1e-12 && out[0][1] < u[0][1]);
        // Lane 2: the roll moment needs 2 T_max of spread: scaled to the range.
        assert!(out[1][2].abs() < u[1][2].abs());
        // Lane 3: no rotor pushes.
        assert!(thrusts.iter().all(|t| t[3] >= 0.0));
    }

    /// Every instruction-set variant of the step gives the same bits as the portable one.
    #[test]
    fn vector_variants_are_bit_identical() {
        let quad = QuadParams::default();
        let controller = Controller::design(&quad, &LqrWeights::default()).unwrap();
        let c = StepConstants::new(&quad, &controller, 1e-3);
        let hover: Vec<[f64; 3]> = (0..LANES).map(|l| [4.0 * l as f64, 1.0, 10.0]).collect();
        let to: Vec<[f64; 3]> = (0..LANES)
            .map(|l| [4.0 * l as f64 + 3.0 - l as f64, -2.0, 10.5])
            .collect();
        let progress = |t: f64| (t / 2.0).min(1.0);
        let fresh = || Block::new(&hover, &hover, &to, &c);
        let mut portable = fresh();
        portable.advance_portable(&c, 0, 3000, progress);
        let bits = |b: &Block| -> Vec<u64> {
            b.x.iter()
                .chain(&b.integral)
                .chain(&b.u)
                .chain(std::iter::once(&b.energy))
                .flatten()
                .map(|v| v.to_bits())
                .collect()
        };
        let mut dispatched = fresh();
        dispatched.advance(&c, 0, 3000, progress);
        assert_eq!(bits(&dispatched), bits(&portable));
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") {
            let mut avx2 = fresh();
            // SAFETY: AVX2 is present (checked above).
            #[allow(unsafe_code)]
            unsafe {
                avx2.advance_avx2(&c, 0, 3000, progress)
            };
            assert_eq!(bits(&avx2), bits(&portable));
        }
    }

    /// Control, mixing and power equal the one-drone functions.
    #[test]
    fn block_control_and_power_equal_the_scalar_ones() {
        let quad = QuadParams::default();
        let controller = Controller::design(&quad, &LqrWeights::default()).unwrap();
        let c = StepConstants::new(&quad, &controller, 1e-3);
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let states: Vec<State> = (0..LANES)
            .map(|_| State::from_fn(|_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let integrals: Vec<nalgebra::SVector<f64, 3>> = (0..LANES)
            .map(|_| nalgebra::SVector::from_fn(|_, _| rng.random_range(-1.0..1.0)))
            .collect();
        let hovers: Vec<State> = (0..LANES)
            .map(|_| {
                model::hover_state(&regroup_core::Point::new(rng.random(), rng.random(), 10.0))
            })
            .collect();
        let x: [Lane; 12] = std::array::from_fn(|s| std::array::from_fn(|l| states[l][s]));
        let xi: [Lane; 3] = std::array::from_fn(|d| std::array::from_fn(|l| integrals[l][d]));
        let h: [Lane; 3] = std::array::from_fn(|d| std::array::from_fn(|l| hovers[l][idx::X + d]));
        let u = control(&c, &x, &xi, &h);
        let thrusts = rotor_thrusts(&c, &u);
        let p = power(&c, &thrusts);
        for l in 0..LANES {
            let expected = controller.control(&states[l], &integrals[l], &hovers[l]);
            let expected_thrusts = model::rotor_thrusts(
                &quad,
                quad.hover_thrust() + expected[0],
                [expected[1], expected[2], expected[3]],
            );
            for i in 0..4 {
                assert!((u[i][l] - expected[i]).abs() <= 1e-12 * (1.0 + expected[i].abs()));
                assert!((thrusts[i][l] - expected_thrusts[i]).abs() <= 1e-12);
            }
            assert!((p[l] - model::power(&quad, &expected_thrusts)).abs() <= 1e-12);
        }
    }
}
