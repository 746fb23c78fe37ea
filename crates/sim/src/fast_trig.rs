//! A branch-free sine and cosine that the compiler can vectorise across drones.
//!
//! The simulator evaluates sin and cos of three attitude angles at every RK4 stage, 24 calls per
//! drone-step, and the platform's `sin`/`cos` are opaque library calls that run one value at a
//! time. This is the classical construction instead (Cody and Waite's reduction by pi/2 in three
//! parts, then the minimax polynomials of fdlibm's `__kernel_sin` / `__kernel_cos` on
//! [-pi/4, pi/4]), written without branches or library calls so that a loop over drones becomes
//! SIMD code. Accurate to about one unit in the last place for |x| up to 10^6 rad (the attitude
//! angles of a flying drone stay within a few radians); the tests compare it with the platform's
//! functions. Beyond 2^50 rad the reduction does not work and the result can be infinite or NaN,
//! which the simulator's divergence check then reports: such an angle means the model diverged.

// The constants are written as fdlibm prints them (more digits than a double holds), so that
// they can be checked against its source.
#![allow(clippy::excessive_precision)]

/// 1.5 x 2^52: adding and subtracting it rounds a double of magnitude below 2^51 to the nearest
/// integer, and leaves that integer in the low bits of the sum's representation.
const ROUNDING_MAGIC: f64 = 6_755_399_441_055_744.0;

// pi/2 in three parts of 33 bits each, so that n * PIO2_1 and n * PIO2_2 are exact for
// |n| < 2^20 (fdlibm's `__ieee754_rem_pio2`).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;

// fdlibm k_sin.c: sin(r) = r + r^3 (S1 + r^2 S2 + ...) on [-pi/4, pi/4].
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

// fdlibm k_cos.c: cos(r) = 1 - r^2/2 + r^4 (C1 + r^2 C2 + ...) on [-pi/4, pi/4].
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin x, cos x) for finite `x`; see the module documentation for the accuracy.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    let shifted = x * std::f64::consts::FRAC_2_PI + ROUNDING_MAGIC;
    let quadrant = shifted.to_bits() & 3;
    let n = shifted - ROUNDING_MAGIC;
    let r = ((x - n * PIO2_1) - n * PIO2_2) - n * PIO2_3;

    let z = r * r;
    let sin_tail = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    let sin_r = r + z * r * (S1 + z * sin_tail);
    let cos_tail = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let half_z = 0.5 * z;
    let w = 1.0 - half_z;
    // fdlibm's compensated sum: w carries the leading bits, the bracket what rounding lost.
    let cos_r = w + (((1.0 - w) - half_z) + z * cos_tail);

    // Quadrant q: sin x = (sin r, cos r, -sin r, -cos r)[q], cos x = (cos r, -sin r, -cos r, sin r)[q].
    let odd = quadrant & 1 == 1;
    let (s, c) = if odd { (cos_r, sin_r) } else { (sin_r, cos_r) };
    let sin_sign = if quadrant & 2 == 2 { -1.0 } else { 1.0 };
    let cos_sign = if (quadrant + 1) & 2 == 2 { -1.0 } else { 1.0 };
    (s * sin_sign, c * cos_sign)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn worst_error(values: impl Iterator<Item = f64>) -> f64 {
        values
            .map(|x| {
                let (s, c) = sin_cos(x);
                (s - x.sin()).abs().max((c - x.cos()).abs())
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn agrees_with_the_platform_on_attitude_angles() {
        // A dense sweep over +-4 pi, through every quadrant boundary.
        let sweep = (-400_000..=400_000).map(|k| k as f64 * 4.0 * std::f64::consts::PI / 4e5);
        assert!(worst_error(sweep) <= 2.3e-16);
        let mut rng = rand::rngs::StdRng::seed_from_u64(7);
        let small = (0..100_000).map(|_| rng.random_range(-1e-3..1e-3));
        assert!(worst_error(small) <= 1e-19 + 1e-16 * 1e-3);
    }

    #[test]
    fn agrees_with_the_platform_far_out() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(8);
        let far = (0..100_000).map(|_| rng.random_range(-1e5..1e5));
        assert!(worst_error(far) <= 3e-16);
    }

    #[test]
    fn exact_at_zero_and_odd_and_even() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        for x in [0.3, 1.2, 2.9, 7.5] {
            let (s, c) = sin_cos(x);
            let (sn, cn) = sin_cos(-x);
            assert_eq!((sn, cn), (-s, c));
        }
    }
}
