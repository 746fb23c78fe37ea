//! Position references: where each drone is told to be at time t.

use regroup_core::Point;

/// How the reference moves from a drone's start to its target slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReferenceKind {
    /// The paper's: the reference jumps to the target slot at t = 0.
    Step,
    /// Every moving drone's reference slides along its straight segment on one shared
    /// minimum-jerk profile `s(τ) = 10τ^3 - 15τ^4 + 6τ^5`, `τ = t / duration`, so all drones start
    /// and arrive together (CAPT's synchronized motion). The duration makes the longest move's
    /// peak reference speed (1.875 D_M / duration) equal `max_speed`.
    Synchronized {
        /// Peak reference speed of the longest move, m/s. Default 1.
        max_speed: f64,
    },
}

impl ReferenceKind {
    /// The synchronized reference with the default peak speed of 1 m/s.
    pub fn synchronized() -> Self {
        ReferenceKind::Synchronized { max_speed: 1.0 }
    }

    /// The name used on the command line.
    pub fn name(&self) -> &'static str {
        match self {
            ReferenceKind::Step => "step",
            ReferenceKind::Synchronized { .. } => "synchronized",
        }
    }
}

/// Peak of the minimum-jerk profile's derivative ds/dτ, at τ = 1/2.
pub const MIN_JERK_PEAK_RATE: f64 = 1.875;

/// The reference timing shared by the whole swarm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    kind: ReferenceKind,
    /// Duration of the synchronized profile, s (0 for a step).
    pub duration: f64,
}

impl Timing {
    /// The timing of `kind` for a plan whose longest move is `longest_move` metres.
    pub fn new(kind: ReferenceKind, longest_move: f64) -> Self {
        let duration = match kind {
            ReferenceKind::Step => 0.0,
            ReferenceKind::Synchronized { max_speed } => {
                MIN_JERK_PEAK_RATE * longest_move / max_speed
            }
        };
        Timing { kind, duration }
    }

    /// The timing of `kind` for the moves of `legs` (its duration set by the longest).
    pub fn for_legs(kind: ReferenceKind, legs: &[crate::Leg]) -> Self {
        let longest = legs
            .iter()
            .map(|l| (l.to - l.from).norm())
            .fold(0.0_f64, f64::max);
        Timing::new(kind, longest)
    }

    /// The kind of reference.
    pub fn kind(&self) -> ReferenceKind {
        self.kind
    }

    /// The fraction of the way along its segment that every reference is at time `t`, in [0, 1].
    pub fn progress(&self, t: f64) -> f64 {
        match self.kind {
            ReferenceKind::Step => 1.0,
            ReferenceKind::Synchronized { .. } => {
                if self.duration <= 0.0 || t >= self.duration {
                    1.0
                } else if t <= 0.0 {
                    0.0
                } else {
                    let tau = t / self.duration;
                    tau * tau * tau * (10.0 + tau * (-15.0 + 6.0 * tau))
                }
            }
        }
    }

    /// The rate of [`Timing::progress`] at time `t`, 1/s: `ds/dτ / duration` with
    /// `ds/dτ = 30τ²(1 - τ)²`; 0 before and after the move, and for a step.
    pub fn progress_rate(&self, t: f64) -> f64 {
        match self.kind {
            ReferenceKind::Step => 0.0,
            ReferenceKind::Synchronized { .. } => {
                if self.duration <= 0.0 || t <= 0.0 || t >= self.duration {
                    0.0
                } else {
                    let tau = t / self.duration;
                    30.0 * tau * tau * (1.0 - tau) * (1.0 - tau) / self.duration
                }
            }
        }
    }

    /// The reference's velocity at time `t` for a drone moving from `start` to `target`, m/s.
    pub fn velocity(&self, start: &Point, target: &Point, t: f64) -> Point {
        (target - start) * self.progress_rate(t)
    }

    /// The reference at time `t` for a drone moving from `start` to `target`.
    pub fn position(&self, start: &Point, target: &Point, t: f64) -> Point {
        start + (target - start) * self.progress(t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minimum_jerk_profile() {
        let timing = Timing::new(ReferenceKind::Synchronized { max_speed: 2.0 }, 4.0);
        assert!((timing.duration - 3.75).abs() < 1e-12);
        assert!(timing.progress(0.0).abs() < 1e-15);
        assert!((timing.progress(timing.duration / 2.0) - 0.5).abs() < 1e-12);
        assert!((timing.progress(timing.duration) - 1.0).abs() < 1e-15);
        // Peak speed of the 4 m move: 1.875 * 4 / 3.75 = 2 m/s, at the middle.
        let h = 1e-6;
        let mid = timing.duration / 2.0;
        let speed = 4.0 * (timing.progress(mid + h) - timing.progress(mid - h)) / (2.0 * h);
        assert!((speed - 2.0).abs() < 1e-6);
        // The closed-form rate against a central difference along the whole move.
        for k in 1..40 {
            let t = timing.duration * f64::from(k) / 40.0;
            let numeric = (timing.progress(t + h) - timing.progress(t - h)) / (2.0 * h);
            assert!((timing.progress_rate(t) - numeric).abs() < 1e-6, "t = {t}");
        }
        assert!(timing.progress_rate(timing.duration + 1.0).abs() < 1e-15);
    }

    #[test]
    fn step_is_at_the_target_from_the_start() {
        let timing = Timing::new(ReferenceKind::Step, 4.0);
        let p = timing.position(&Point::zeros(), &Point::new(1.0, 2.0, 3.0), 0.0);
        assert_eq!(p, Point::new(1.0, 2.0, 3.0));
    }
}
