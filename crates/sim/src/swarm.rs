//! The swarm simulation: every survivor's nonlinear model, tracked by the LQR-I, from hover at
//! its start to its target slot.
//!
//! Stages of [`simulate`], in order: design the controller (once), build each drone's hover
//! equilibrium and reference, then repeat until every drone is settled or the time limit:
//! advance every drone one sample interval (in parallel, one drone per task: drones do not
//! interact, so the result is the same whatever the number of threads), record a sample, test
//! settling. Each step is classical RK4 with the control held constant over the step.

use rayon::prelude::*;
use regroup_core::{Point, Scenario};
use regroup_plan::Plan;

use crate::care::CareError;
use crate::control::Controller;
use crate::lanes::{Block, LANES, StepConstants};
use crate::model::{State, idx, world_velocity};
use crate::params::{LqrWeights, QuadParams};
use crate::reference::{ReferenceKind, Timing};
use crate::trace::{DroneTrace, Trace};

/// Parameters of a swarm simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimParams {
    /// The quadcopter. Default: Table 1.
    pub quad: QuadParams,
    /// LQR weights. Default: the appendix.
    pub weights: LqrWeights,
    /// How the references move. Default: the paper's step.
    pub reference: ReferenceKind,
    /// RK4 step, s. Default 1e-3: the closed loop's fastest pole is near -471 1/s, and RK4 is
    /// stable for |lambda| dt below about 2.8, so dt must stay well under 6 ms.
    pub dt: f64,
    /// Samples kept per second. Default 100. `1 / (rate dt)` must be a whole number of steps.
    pub sample_rate_hz: f64,
    /// The run stops here if not every drone has settled, s. Default 120.
    pub time_limit_s: f64,
    /// A drone is settled within this distance of its target, m. Default 0.01.
    pub settle_distance_m: f64,
    /// ... and slower than this, m/s. Default 0.01.
    pub settle_speed_m_s: f64,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            quad: QuadParams::default(),
            weights: LqrWeights::default(),
            reference: ReferenceKind::Step,
            dt: 1e-3,
            sample_rate_hz: 100.0,
            time_limit_s: 120.0,
            settle_distance_m: 0.01,
            settle_speed_m_s: 0.01,
        }
    }
}

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A parameter is out of range.
    #[error("{parameter}: {reason}")]
    InvalidParameter {
        /// Which.
        parameter: &'static str,
        /// Why.
        reason: String,
    },
    /// The controller design failed.
    #[error("the LQR design failed: {0}")]
    Control(#[from] CareError),
    /// The plan is not valid, so it cannot be flown.
    #[error("the {planner} plan is not valid and cannot be flown: {problems}")]
    InvalidPlan {
        /// The planner.
        planner: &'static str,
        /// The plan's problems.
        problems: String,
    },
    /// The state left the finite numbers (the model diverged).
    #[error("drone {drone} diverged at t = {time_s} s")]
    Diverged {
        /// The drone, 1-based.
        drone: usize,
        /// When, s.
        time_s: f64,
    },
}

/// A block of drones and their samples.
struct BlockRun {
    block: Block,
    traces: Vec<DroneTrace>,
    /// Whether every drone of the block was settled at the last sample.
    settled: bool,
    /// Per sample of the current chunk: whether every drone of the block was settled.
    settled_in_chunk: Vec<bool>,
    /// The chunk's first sample (index within the chunk) at which a state was not finite, and
    /// the drone's lane.
    diverged: Option<(usize, usize)>,
}

impl BlockRun {
    /// Appends the block's current sample to each drone's trace and tests settling.
    fn record(&mut self, c: &StepConstants, params: &SimParams) {
        let b = &self.block;
        let thrusts = b.thrusts(c);
        let power = b.power(c);
        self.settled = true;
        for (l, trace) in self.traces.iter_mut().enumerate() {
            let state = State::from_fn(|s, _| b.x[s][l]);
            let position = Point::new(state[idx::X], state[idx::Y], state[idx::Z]);
            let velocity = world_velocity(&state);
            self.settled &= (position - trace.target).norm() <= params.settle_distance_m
                && velocity.norm() <= params.settle_speed_m_s;
            trace.position.push(position);
            trace.velocity.push(velocity);
            trace.thrusts.push(std::array::from_fn(|i| thrusts[i][l]));
            trace.power.push(power[l]);
            trace.energy.push(b.energy[l]);
        }
    }

    /// Flies `samples` sample intervals from sample number `first_sample`, recording each.
    /// Stops early when a state leaves the finite numbers.
    fn fly(
        &mut self,
        c: &StepConstants,
        params: &SimParams,
        chunk: Chunk,
        progress: impl Fn(f64) -> f64 + Copy,
    ) {
        self.settled_in_chunk.clear();
        self.diverged = None;
        for k in 0..chunk.samples {
            let first_step = (chunk.first_sample + k) * chunk.steps_per_sample;
            self.block
                .advance(c, first_step, chunk.steps_per_sample, progress);
            if !self.block.finite() {
                let b = &self.block;
                let lane = (0..b.len)
                    .find(|&l| b.x.iter().any(|s| !s[l].is_finite()))
                    .unwrap_or(0);
                self.diverged = Some((k, lane));
                return;
            }
            self.record(c, params);
            self.settled_in_chunk.push(self.settled);
        }
    }
}

/// A run of samples flown by every block between two synchronisations.
#[derive(Debug, Clone, Copy)]
struct Chunk {
    first_sample: usize,
    samples: usize,
    steps_per_sample: usize,
}

/// Sample intervals flown between synchronisations of the threads: long enough that waking the
/// threads costs little, short enough that little is flown past the moment of settling (the
/// extra samples are dropped; the result is the same for any chunk length).
const CHUNK_SECONDS: f64 = 0.5;

/// Flies `plan` for `scenario`: every survivor from where it is (hovering) to its slot.
///
/// Failed drones are removed at t = 0 (the paper: they disappear from the swarm). Survivors that
/// keep their slot hover and are simulated too, as they count in every pair distance.
pub fn simulate(scenario: &Scenario, plan: &Plan, params: &SimParams) -> Result<Trace, SimError> {
    let invalid = |parameter, reason: String| SimError::InvalidParameter { parameter, reason };
    if !(params.dt > 0.0 && params.dt <= 0.005) {
        return Err(invalid(
            "dt",
            format!(
                "must be in (0, 0.005] s for RK4 to be stable on this loop, not {}",
                params.dt
            ),
        ));
    }
    let steps_per_sample_real = 1.0 / (params.sample_rate_hz * params.dt);
    let steps_per_sample = steps_per_sample_real.round();
    if !(steps_per_sample >= 1.0 && (steps_per_sample - steps_per_sample_real).abs() < 1e-9) {
        return Err(invalid(
            "sample_rate_hz",
            format!(
                "1 / (sample rate x dt) must be a whole number of steps; got {steps_per_sample_real}"
            ),
        ));
    }
    let steps_per_sample = steps_per_sample as usize;
    if !(params.time_limit_s > 0.0 && params.time_limit_s.is_finite()) {
        return Err(invalid("time_limit_s", "must be positive".into()));
    }
    if let ReferenceKind::Synchronized { max_speed } = params.reference {
        if !(max_speed > 0.0 && max_speed.is_finite()) {
            return Err(invalid(
                "max_speed",
                format!("must be positive, not {max_speed}"),
            ));
        }
    }
    if !plan.valid() {
        return Err(SimError::InvalidPlan {
            planner: plan.planner,
            problems: plan.problems.join("; "),
        });
    }

    let quad = params.quad;
    let controller = Controller::design(&quad, &params.weights)?;
    let timing = Timing::new(params.reference, plan.max_distance);
    let dt = params.dt;
    let constants = StepConstants::new(&quad, &controller, dt);

    let mut runs: Vec<BlockRun> = plan
        .assignment
        .chunks(LANES)
        .map(|chunk| {
            let starts: Vec<Point> = chunk
                .iter()
                .map(|t| scenario.positions()[t.drone])
                .collect();
            let targets: Vec<Point> = chunk
                .iter()
                .map(|t| scenario.formation().slots()[t.slot])
                .collect();
            let xyz = |p: &Point| [p.x, p.y, p.z];
            let hover: Vec<[f64; 3]> = starts.iter().map(xyz).collect();
            let to: Vec<[f64; 3]> = targets.iter().map(xyz).collect();
            let traces = chunk
                .iter()
                .zip(starts.iter().zip(&targets))
                .map(|(t, (&start, &target))| DroneTrace {
                    drone: t.drone,
                    slot: t.slot,
                    start,
                    target,
                    position: Vec::new(),
                    velocity: Vec::new(),
                    thrusts: Vec::new(),
                    power: Vec::new(),
                    energy: Vec::new(),
                })
                .collect();
            BlockRun {
                block: Block::new(&hover, &hover, &to, &constants),
                traces,
                settled: false,
                settled_in_chunk: Vec::new(),
                diverged: None,
            }
        })
        .collect();

    for run in &mut runs {
        run.record(&constants, params);
    }
    let mut times = vec![0.0];
    let max_samples = (params.time_limit_s * params.sample_rate_hz).ceil() as usize;
    let progress = |t: f64| timing.progress(t);
    let chunk_samples = ((CHUNK_SECONDS * params.sample_rate_hz).ceil() as usize).max(1);
    let mut settle_time = None;
    let mut done = 0;
    while done < max_samples && settle_time.is_none() {
        let chunk = Chunk {
            first_sample: done,
            samples: chunk_samples.min(max_samples - done),
            steps_per_sample,
        };
        runs.par_iter_mut()
            .for_each(|run| run.fly(&constants, params, chunk, progress));
        let sample_time = |k: usize| ((done + k + 1) * steps_per_sample) as f64 * dt;
        // The earliest divergence, and among those at one sample the lowest drone.
        if let Some((k, drone)) = runs
            .iter()
            .filter_map(|run| run.diverged.map(|(k, lane)| (k, run.traces[lane].drone)))
            .min()
        {
            return Err(SimError::Diverged {
                drone: drone + 1,
                time_s: sample_time(k),
            });
        }
        for k in 0..chunk.samples {
            let t = sample_time(k);
            times.push(t);
            if t >= timing.duration && runs.iter().all(|run| run.settled_in_chunk[k]) {
                settle_time = Some(t);
                // Samples flown past the moment of settling are dropped.
                let keep = done + k + 2;
                for trace in runs.iter_mut().flat_map(|run| &mut run.traces) {
                    trace.position.truncate(keep);
                    trace.velocity.truncate(keep);
                    trace.thrusts.truncate(keep);
                    trace.power.truncate(keep);
                    trace.energy.truncate(keep);
                }
                break;
            }
        }
        done += chunk.samples;
    }

    Ok(Trace {
        times,
        drones: runs.into_iter().flat_map(|run| run.traces).collect(),
        dt,
        mass: quad.mass,
        settled: settle_time.is_some(),
        settle_time_s: settle_time,
    })
}
