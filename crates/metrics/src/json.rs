//! The metrics as JSON: the form `regroup simulate --json` prints and the Python package's
//! `Flight.metrics` returns (one definition for both). Drones 1-based; metres, seconds, joules.

use regroup_core::number;
use serde::Serialize;

use crate::Metrics;

/// One pair's D_C, drones 1-based, m.
#[derive(Serialize)]
pub struct PairJson {
    p: usize,
    q: usize,
    distance: f64,
}

/// The metrics as `regroup simulate --json` prints them (drones 1-based).
#[derive(Serialize)]
pub struct MetricsJson {
    /// `null`: `pair_min_distance` lists every pair; a number: only those that came that close.
    pairs_within: Option<f64>,
    min_separation: Option<f64>,
    min_separation_pair: Option<[usize; 2]>,
    /// When the closest pair was closest, s.
    min_separation_time_s: Option<f64>,
    pair_min_distance: Vec<PairJson>,
    distance_flown: f64,
    /// Summed over the plans of every phase (the first, then one per replan).
    distance_planned: f64,
    distance_planned_by_phase: Vec<f64>,
    max_distance: f64,
    kinetic_energy: f64,
    energy: f64,
    settled: bool,
    settle_time_s: Option<f64>,
}

impl MetricsJson {
    /// The JSON form of `m`.
    pub fn new(m: &Metrics) -> Self {
        MetricsJson {
            pairs_within: m.pairs_within,
            min_separation: m.min_separation.map(|p| p.distance),
            min_separation_pair: m.min_separation.map(|p| [number(p.p), number(p.q)]),
            min_separation_time_s: m.min_separation.map(|p| p.time_s),
            pair_min_distance: m
                .pairs
                .iter()
                .map(|p| PairJson {
                    p: number(p.p),
                    q: number(p.q),
                    distance: p.distance,
                })
                .collect(),
            distance_flown: m.distance_flown,
            distance_planned: m.distance_planned,
            distance_planned_by_phase: m.distance_planned_by_phase.clone(),
            max_distance: m.max_distance,
            kinetic_energy: m.kinetic_energy,
            energy: m.energy,
            settled: m.settle_time_s.is_some(),
            settle_time_s: m.settle_time_s,
        }
    }
}
