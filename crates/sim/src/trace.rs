//! What a simulation leaves behind: samples of every drone over time.

use regroup_core::Point;

use crate::reference::Timing;

/// One drone's reference over a phase: from where to which slot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leg {
    /// The drone (0-based).
    pub drone: usize,
    /// Its target slot (0-based).
    pub slot: usize,
    /// Where its reference starts, m.
    pub from: Point,
    /// Where it ends (the slot), m.
    pub to: Point,
}

/// A stretch of the flight under one set of legs: from the start, from a replan after failures,
/// or the next stage of a staged plan (`--safe`'s delays and layers: `failed` is empty).
#[derive(Debug, Clone, PartialEq)]
pub struct Phase {
    /// When the phase began, s (0 for the first).
    pub start_s: f64,
    /// The drones (0-based) that failed at `start_s` and left the swarm. Empty for the first
    /// phase: the drones that had failed before the flight never flew in it.
    pub failed: Vec<usize>,
    /// How the references move during the phase, with time measured from `start_s`.
    pub timing: Timing,
    /// Every flying drone's leg, by ascending drone (none in a last phase that only records
    /// drones removed after the last retarget).
    pub legs: Vec<Leg>,
}

impl Phase {
    /// Drone `drone`'s reference position at time `t` (s, absolute), if it flies this phase.
    pub fn reference(&self, drone: usize, t: f64) -> Option<Point> {
        let k = self.legs.binary_search_by_key(&drone, |l| l.drone).ok()?;
        let leg = &self.legs[k];
        Some(self.timing.position(&leg.from, &leg.to, t - self.start_s))
    }
}

/// The samples of one drone.
#[derive(Debug, Clone, PartialEq)]
pub struct DroneTrace {
    /// The drone (0-based).
    pub drone: usize,
    /// The slot it flew to (0-based).
    pub slot: usize,
    /// Where it hovered before the reconfiguration, m.
    pub start: Point,
    /// Its target slot's position, m.
    pub target: Point,
    /// World position at each sample, m.
    pub position: Vec<Point>,
    /// World velocity at each sample, m/s.
    pub velocity: Vec<Point>,
    /// Rotor thrusts T1..T4 at each sample, N (those applied over the step that starts there).
    /// Empty when the flight was flown with `SimParams::record_rotors` off.
    pub thrusts: Vec<[f64; 4]>,
    /// Total rotor power at each sample, W. Empty when the flight was flown with
    /// `SimParams::record_rotors` off.
    pub power: Vec<f64>,
    /// Energy above hover, the integral of (P - P_hover) from t = 0 to each sample, J (the
    /// paper's Eq. 12 for this drone when taken at the end). Exact for the simulation: the
    /// thrusts, and so the power, are constant over each integration step.
    pub energy: Vec<f64>,
}

/// A swarm simulation's samples, and how it ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Trace {
    /// Sample times, s, from 0.
    pub times: Vec<f64>,
    /// One entry per simulated (surviving) drone, by ascending drone.
    pub drones: Vec<DroneTrace>,
    /// The integration step, s.
    pub dt: f64,
    /// Mass of each drone, kg (for kinetic energy).
    pub mass: f64,
    /// Whether every drone settled before the time limit.
    pub settled: bool,
    /// The time at which every drone was settled, s (`None` if the time limit came first).
    pub settle_time_s: Option<f64>,
    /// The plans flown, in order: the first from t = 0, then one per replan.
    pub phases: Vec<Phase>,
}

impl Trace {
    /// The number of samples per drone.
    pub fn samples(&self) -> usize {
        self.times.len()
    }

    /// The phase in force at time `t` (s): the last one that began at or before it.
    pub fn phase_at(&self, t: f64) -> Option<&Phase> {
        self.phases.iter().rev().find(|p| p.start_s <= t)
    }

    /// The time of the last sample, s.
    pub fn end_time(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}
