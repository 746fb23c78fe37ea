//! What a simulation leaves behind: samples of every drone over time.

use regroup_core::Point;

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
    pub thrusts: Vec<[f64; 4]>,
    /// Total rotor power at each sample, W.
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
}

impl Trace {
    /// The number of samples per drone.
    pub fn samples(&self) -> usize {
        self.times.len()
    }

    /// The time of the last sample, s.
    pub fn end_time(&self) -> f64 {
        self.times.last().copied().unwrap_or(0.0)
    }
}
