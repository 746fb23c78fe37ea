//! The swarm simulation: every drone's nonlinear model, tracked by the LQR-I, from hover at
//! its start to its target slot.
//!
//! [`simulate`] flies legs (from, to) until the swarm settles. [`Flight`] is the same flight as
//! a stage that a caller steps: run to a time, look at every drone, remove drones, give the rest
//! new legs on a new timing, finish. Deciding when and how (failures, replanning) is the mission
//! layer's (`regroup-mission`); the simulator knows nothing of plans.

use rayon::prelude::*;
use regroup_core::Point;

use crate::care::CareError;
use crate::control::Controller;
use crate::lanes::{Block, LANES, LaneState, StepConstants};
use crate::model::{State, idx, world_velocity};
use crate::params::{LqrWeights, QuadParams};
use crate::reference::{ReferenceKind, Timing};
use crate::trace::{DroneTrace, Leg, Phase, Trace};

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
    /// The largest position error the controller acts on, m: the error that feeds the LQR-I's
    /// integrators (Eq. 9) is clamped to this length. The LQR-I is a linear design about
    /// hover: a step of 25 m asks it for tilts and thrusts no quadcopter has, and it diverged;
    /// with the clamp, a step of any length is flown as if it were one of this length repeated,
    /// at a bounded speed. Default 12 m: above the longest move of the paper's cases (11.31 m,
    /// swarm 6 case 2, TPS), so that the clamp never acts on them, and short enough that the
    /// rotors stay within a thrust-to-weight ratio of 2 (docs/FLIGHT.md). `f64::INFINITY`
    /// turns it off.
    pub max_tracking_error_m: f64,
    /// Whether each sample keeps the rotors' thrusts and power ([`DroneTrace::thrusts`] and
    /// [`DroneTrace::power`], 40 of a sample's 96 bytes). Default `true`; `false` leaves both
    /// empty and the flight otherwise the same to the bit: for callers that measure a flight
    /// (D_C, D_T, KE and E need positions, velocities and energies) and do not plot its rotors,
    /// such as `regroup report`, whose flights of thousands of drones hold gigabytes of samples.
    pub record_rotors: bool,
}

impl SimParams {
    /// The sample at which something due at `t_s` takes effect: the first at or after it (and
    /// after the first sample), samples being `1 / sample_rate_hz` apart.
    pub fn sample_at_or_after(&self, t_s: f64) -> usize {
        (t_s * self.sample_rate_hz - 1e-9).ceil().max(1.0) as usize
    }

    /// Whether a flight with these parameters still runs at time `t_s`: its sample comes before
    /// the time limit.
    pub fn reaches(&self, t_s: f64) -> bool {
        self.sample_at_or_after(t_s) < (self.time_limit_s * self.sample_rate_hz).ceil() as usize
    }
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
            max_tracking_error_m: 12.0,
            record_rotors: true,
        }
    }
}

/// Set by [`request_stop`]: every flight in progress stops at its next chunk.
static STOP_REQUESTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Asks every flight in progress in this process to stop at its next chunk (half a second of
/// flight): it returns [`SimError::Interrupted`]; `false` withdraws the
/// request (flights started after it fly). For interactive front ends, whose user pressed
/// Ctrl-C while the flight runs without the interpreter (Python's `simulate`).
pub fn request_stop(stop: bool) {
    STOP_REQUESTED.store(stop, std::sync::atomic::Ordering::Relaxed);
}

/// Why a simulation could not run.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// Stopped on request ([`request_stop`]) before it ended.
    #[error("the flight was stopped before it ended (interrupted)")]
    Interrupted,
    /// A parameter is out of range.
    #[error("{parameter}: {reason}")]
    InvalidParameter {
        /// Which.
        parameter: &'static str,
        /// Why.
        reason: String,
    },
    /// The controller design failed.
    #[error("the LQR design failed")]
    Control(#[from] CareError),
    /// A drone to remove is not flying.
    #[error("drone {drone} is not flying")]
    NotFlying {
        /// The drone, 1-based.
        drone: usize,
    },
    /// The flight has ended (settled, at its time limit, or diverged): it cannot fly on.
    #[error("the flight is over")]
    Over,
    /// The state left the finite numbers (the model diverged).
    #[error("drone {drone} diverged at t = {time_s} s")]
    Diverged {
        /// The drone, 1-based.
        drone: usize,
        /// When, s.
        time_s: f64,
    },
}

impl SimError {
    /// Whether the error is about what the caller asked for (a parameter out of range).
    pub fn is_input_error(&self) -> bool {
        matches!(self, SimError::InvalidParameter { .. })
    }
}

/// A block of drones and their samples.
struct BlockRun {
    block: Block,
    traces: Vec<DroneTrace>,
    /// Per sample of the current chunk: whether every drone of the block was settled.
    settled_in_chunk: Vec<bool>,
    /// The chunk's first sample (index within the chunk) at which a state was not finite, and
    /// the drone's lane.
    diverged: Option<(usize, usize)>,
}

impl BlockRun {
    /// Appends the block's current sample to each drone's trace; returns whether every drone
    /// of the block is settled.
    fn record(&mut self, c: &StepConstants, params: &SimParams) -> bool {
        let b = &self.block;
        let rotors = params.record_rotors.then(|| (b.thrusts(c), b.power(c)));
        let mut settled = true;
        for (l, trace) in self.traces.iter_mut().enumerate() {
            let state = State::from_fn(|s, _| b.x[s][l]);
            let position = Point::new(state[idx::X], state[idx::Y], state[idx::Z]);
            let velocity = world_velocity(&state);
            settled &= (position - trace.target).norm() <= params.settle_distance_m
                && velocity.norm() <= params.settle_speed_m_s;
            trace.position.push(position);
            trace.velocity.push(velocity);
            if let Some((thrusts, power)) = &rotors {
                trace.thrusts.push(std::array::from_fn(|i| thrusts[i][l]));
                trace.power.push(power[l]);
            }
            trace.energy.push(b.energy[l]);
        }
        settled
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
        // Room for the chunk's samples at once: pushed one by one, each drone's five vectors
        // grew by reallocation every few samples, and with every block doing so on both
        // threads the allocator's lock took a tenth of the flight (`perf record` of the
        // throughput benchmark: malloc, realloc and free 9 %, waiting on their lock 5 %).
        let rotors = params.record_rotors;
        for trace in &mut self.traces {
            trace.position.reserve(chunk.samples);
            trace.velocity.reserve(chunk.samples);
            trace.energy.reserve(chunk.samples);
            if rotors {
                trace.thrusts.reserve(chunk.samples);
                trace.power.reserve(chunk.samples);
            }
        }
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
            let settled = self.record(c, params);
            self.settled_in_chunk.push(settled);
        }
    }
}

impl BlockRun {
    /// Keeps the first `samples` samples of every drone's trace.
    fn truncate(&mut self, samples: usize) {
        for trace in &mut self.traces {
            trace.position.truncate(samples);
            trace.velocity.truncate(samples);
            trace.thrusts.truncate(samples);
            trace.power.truncate(samples);
            trace.energy.truncate(samples);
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

/// Flies every drone of `legs` from where it hovers (`from`) to its slot (`to`) under
/// `params.reference`, until the swarm has settled or the time limit: the fast path, with no
/// failures during the flight (those are the mission layer's: `regroup-mission` drives a
/// [`Flight`] step by step).
///
/// Drones that keep their slot (`from == to`) hover and are simulated too, as they count in
/// every pair distance.
pub fn simulate(legs: &[Leg], params: &SimParams) -> Result<Trace, SimError> {
    let controller = Controller::design(&params.quad, &params.weights)?;
    simulate_with(legs, params, &controller)
}

/// [`simulate`] with a controller designed beforehand (for `params.quad` and `params.weights`),
/// for callers that fly many plans and design once.
pub fn simulate_with(
    legs: &[Leg],
    params: &SimParams,
    controller: &Controller,
) -> Result<Trace, SimError> {
    let timing = Timing::for_legs(params.reference, legs);
    let mut flight = Flight::new(legs.to_vec(), timing, params, controller)?;
    flight.run_until_settled(&|_| {})?;
    Ok(flight.finish())
}

/// How far a call to [`Flight::run_until`] or [`Flight::run_until_settled`] got.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FlightStatus {
    /// The time asked for was reached (the first sample at or after it).
    Reached,
    /// Every drone settled at its target, at this time, s; the flight is over.
    Settled(f64),
    /// Every drone came to rest at the end of its leg, at this time, s
    /// ([`Flight::run_until_at_rest`]); the flight goes on.
    AtRest(f64),
    /// The time limit ([`SimParams::time_limit_s`]) came first; the flight is over.
    TimeLimit,
}

/// One flying drone as it is now.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DroneSnapshot {
    /// The drone (0-based).
    pub drone: usize,
    /// World position, m.
    pub position: Point,
    /// World velocity, m/s.
    pub velocity: Point,
}

/// A swarm flight that the caller steps: the physics stage under a mission.
///
/// Stages, in order: [`Flight::new`] puts the drones into blocks of [`LANES`] hovering at their
/// legs' starts, each with its reference from `from` to `to` on one [`Timing`]; then any
/// sequence of [`Flight::run_until`] (fly to a time), [`Flight::snapshot`] (every flying drone's
/// state), [`Flight::remove`] (drones leave: their traces end) and [`Flight::retarget`] (new
/// legs from where the drones are, on a new timing: a new [`Phase`]); then
/// [`Flight::run_until_settled`] and [`Flight::finish`], which returns the [`Trace`].
///
/// Flying is done in chunks of half a second of samples, every block in parallel (one block per
/// task: drones do not interact, so the result is the same whatever the number of threads),
/// then the samples are looked at in order for divergence and settling. Each step is classical
/// RK4 with the control held constant over the step. A drone keeps its state, integrators and
/// energy across [`Flight::remove`] and [`Flight::retarget`].
pub struct Flight {
    params: SimParams,
    constants: StepConstants,
    steps_per_sample: usize,
    max_samples: usize,
    chunk_samples: usize,
    runs: Vec<BlockRun>,
    /// Traces of the drones that left.
    finished: Vec<DroneTrace>,
    phases: Vec<Phase>,
    /// Drones removed since the last phase began: they are recorded in the next one.
    removed: Vec<usize>,
    times: Vec<f64>,
    /// Sample intervals flown.
    done: usize,
    settle_time: Option<f64>,
    /// Set by [`Flight::run_until_at_rest`] when the drones came to rest.
    at_rest: Option<f64>,
    over: bool,
}

/// When [`Flight::fly`] stops before the sample it was asked to reach.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Stop {
    /// Never.
    Never,
    /// At the first sample at which every drone has settled (the flight's end).
    Settled,
    /// At the end of the first chunk at which every drone is at rest (a stage's end).
    AtRest,
}

impl Flight {
    /// A flight of the drones of `legs` (any order, each drone once), each hovering at its
    /// leg's start, with references from `from` to `to` on `timing`; sample 0 is recorded.
    pub fn new(
        mut legs: Vec<Leg>,
        timing: Timing,
        params: &SimParams,
        controller: &Controller,
    ) -> Result<Flight, SimError> {
        check(params)?;
        check_timing(&timing)?;
        check_legs(&mut legs)?;
        let steps_per_sample = (1.0 / (params.sample_rate_hz * params.dt)).round() as usize;
        let constants = StepConstants::new(&params.quad, controller, params.dt)
            .with_max_error(params.max_tracking_error_m);
        let mut runs = blocks_of(legs.iter().map(lane_of).collect(), &constants);
        for run in &mut runs {
            run.block.refresh_control(&constants);
            run.record(&constants, params);
        }
        Ok(Flight {
            params: *params,
            constants,
            steps_per_sample,
            max_samples: (params.time_limit_s * params.sample_rate_hz).ceil() as usize,
            chunk_samples: ((CHUNK_SECONDS * params.sample_rate_hz).ceil() as usize).max(1),
            runs,
            finished: Vec::new(),
            phases: vec![Phase {
                start_s: 0.0,
                failed: Vec::new(),
                timing,
                legs,
            }],
            removed: Vec::new(),
            times: vec![0.0],
            done: 0,
            settle_time: None,
            at_rest: None,
            over: false,
        })
    }

    /// The time of sample `k`, s.
    /// The time of sample `k`, s: `k / rate`, one correctly rounded division, so that times on
    /// the sample grid print as the decimals they are (3.01, not `k x steps x dt` =
    /// 3.0100000000000002). The rate is checked to be a whole number of steps per sample.
    fn sample_time(&self, k: usize) -> f64 {
        k as f64 / self.params.sample_rate_hz
    }

    /// The first sample at or after `t_s` (and after the first).
    fn sample_at_or_after(&self, t_s: f64) -> usize {
        self.params.sample_at_or_after(t_s)
    }

    /// The time flown so far, s (the time of the latest sample).
    pub fn time_s(&self) -> f64 {
        self.sample_time(self.done)
    }

    /// Whether time `t_s` comes before the time limit, so that [`Flight::run_until`] can
    /// reach it (at the first sample at or after it).
    pub fn reaches(&self, t_s: f64) -> bool {
        self.params.reaches(t_s)
    }

    /// The phase in force: its start, s, and timing.
    fn phase(&self) -> &Phase {
        self.phases.last().expect("a flight has its first phase")
    }

    /// Flies until the first sample at or after `t_s`, without stopping when the swarm
    /// settles; `progress(t)` is called with the time flown after each chunk.
    pub fn run_until(
        &mut self,
        t_s: f64,
        progress: &dyn Fn(f64),
    ) -> Result<FlightStatus, SimError> {
        let target = self.sample_at_or_after(t_s);
        self.fly(target.min(self.max_samples), Stop::Never, progress)?;
        Ok(if self.done >= self.max_samples {
            self.over = true;
            FlightStatus::TimeLimit
        } else {
            FlightStatus::Reached
        })
    }

    /// Flies until every drone has settled at its target, after the reference has arrived, or
    /// until the time limit. Either ends the flight: only [`Flight::finish`] is left.
    pub fn run_until_settled(&mut self, progress: &dyn Fn(f64)) -> Result<FlightStatus, SimError> {
        self.fly(self.max_samples, Stop::Settled, progress)?;
        self.over = true;
        Ok(match self.settle_time {
            Some(t) => FlightStatus::Settled(t),
            None => FlightStatus::TimeLimit,
        })
    }

    /// Flies until every drone has come to rest at the end of its leg (settled as for
    /// [`Flight::run_until_settled`], after the reference has arrived), checked at the end of
    /// each half second of flight, or until `deadline` (s), or the time limit. Unlike
    /// [`Flight::run_until_settled`] the flight goes on: a staged plan's next stage begins from
    /// rest ([`Flight::retarget`]).
    pub fn run_until_at_rest(
        &mut self,
        deadline: Option<f64>,
        progress: &dyn Fn(f64),
    ) -> Result<FlightStatus, SimError> {
        let until = deadline.map_or(self.max_samples, |t| {
            self.sample_at_or_after(t).min(self.max_samples)
        });
        self.at_rest = None;
        self.fly(until, Stop::AtRest, progress)?;
        Ok(if let Some(t) = self.at_rest.take() {
            FlightStatus::AtRest(t)
        } else if self.done >= self.max_samples {
            self.over = true;
            FlightStatus::TimeLimit
        } else {
            FlightStatus::Reached
        })
    }

    /// Flies from sample `self.done` to `until` (exclusive of nothing: `done` becomes `until`),
    /// stopping early as `stop` says.
    fn fly(&mut self, until: usize, stop: Stop, on_progress: &dyn Fn(f64)) -> Result<(), SimError> {
        if self.over {
            return Err(SimError::Over);
        }
        let phase = self.phase();
        let (timing, phase_start) = (phase.timing, phase.start_s);
        while self.done < until && self.settle_time.is_none() {
            if STOP_REQUESTED.load(std::sync::atomic::Ordering::Relaxed) {
                self.over = true;
                return Err(SimError::Interrupted);
            }
            let chunk = Chunk {
                first_sample: self.done,
                samples: self.chunk_samples.min(until - self.done),
                steps_per_sample: self.steps_per_sample,
            };
            let progress = |t: f64| timing.progress(t - phase_start);
            let (constants, params) = (&self.constants, &self.params);
            self.runs
                .par_iter_mut()
                .for_each(|run| run.fly(constants, params, chunk, progress));
            // The earliest divergence, and among those at one sample the lowest drone.
            if let Some((k, drone)) = self
                .runs
                .iter()
                .filter_map(|run| run.diverged.map(|(k, lane)| (k, run.traces[lane].drone)))
                .min()
            {
                // The trace keeps the samples before this chunk, the same for every drone.
                for run in &mut self.runs {
                    run.truncate(self.done + 1);
                }
                self.over = true;
                return Err(SimError::Diverged {
                    drone: drone.saturating_add(1),
                    time_s: self.sample_time(self.done + k + 1),
                });
            }
            for k in 0..chunk.samples {
                let t = self.sample_time(self.done + k + 1);
                self.times.push(t);
                if stop == Stop::Settled
                    && t >= phase_start + timing.duration
                    && self.runs.iter().all(|run| run.settled_in_chunk[k])
                {
                    self.settle_time = Some(t);
                    // Samples flown past the moment of settling are dropped.
                    for run in &mut self.runs {
                        run.truncate(self.done + k + 2);
                    }
                    break;
                }
            }
            self.done += match self.settle_time {
                Some(_) => self.times.len() - 1 - self.done,
                None => chunk.samples,
            };
            on_progress(self.sample_time(self.done));
            // At rest: checked on the chunk's last sample only, so that the drones' states
            // and their traces stay at the same sample (the next stage starts from there).
            let t = self.sample_time(self.done);
            if stop == Stop::AtRest
                && self.settle_time.is_none()
                && t >= phase_start + timing.duration
                && self
                    .runs
                    .iter()
                    .all(|run| run.settled_in_chunk.last().copied().unwrap_or(true))
            {
                self.at_rest = Some(t);
                break;
            }
        }
        Ok(())
    }

    /// Every flying drone's position and velocity now, by ascending drone.
    pub fn snapshot(&self) -> Vec<DroneSnapshot> {
        let mut drones: Vec<DroneSnapshot> = self
            .runs
            .iter()
            .flat_map(|run| {
                run.traces.iter().enumerate().map(|(l, trace)| {
                    let state = run.block.state(l);
                    let x = State::from_fn(|s, _| state.x[s]);
                    DroneSnapshot {
                        drone: trace.drone,
                        position: Point::new(x[idx::X], x[idx::Y], x[idx::Z]),
                        velocity: world_velocity(&x),
                    }
                })
            })
            .collect();
        drones.sort_by_key(|d| d.drone);
        drones
    }

    /// Every flying drone with its state, by ascending drone (the blocks are taken apart).
    fn take_lanes(&mut self) -> Vec<(DroneTrace, LaneState)> {
        let mut flying: Vec<(DroneTrace, LaneState)> = Vec::new();
        for run in self.runs.drain(..) {
            for (l, trace) in run.traces.into_iter().enumerate() {
                flying.push((trace, run.block.state(l)));
            }
        }
        flying.sort_by_key(|(trace, _)| trace.drone);
        flying
    }

    /// Drones `drones` (0-based) leave the flight now: their traces end at the current sample
    /// and they are recorded as failed in the next phase. A drone that is not flying is an
    /// error, and nothing is removed.
    pub fn remove(&mut self, drones: &[usize]) -> Result<(), SimError> {
        let flying = self.snapshot();
        if let Some(&drone) = drones
            .iter()
            .find(|&&d| flying.binary_search_by_key(&d, |s| s.drone).is_err())
        {
            return Err(SimError::NotFlying {
                drone: drone.saturating_add(1),
            });
        }
        let mut kept = Vec::new();
        for (trace, state) in self.take_lanes() {
            if drones.contains(&trace.drone) {
                self.finished.push(trace);
            } else {
                kept.push((trace, state));
            }
        }
        self.removed.extend(drones);
        self.runs = blocks_of(kept, &self.constants);
        Ok(())
    }

    /// From now on, every flying drone follows its leg of `legs` (one per flying drone, each
    /// leg starting where its drone's reference is to start, normally its position now) on
    /// `timing`, with time measured from now: a new phase. The drones keep their state,
    /// integrators and energy; the controller stays linearised about each drone's first hover.
    pub fn retarget(&mut self, mut legs: Vec<Leg>, timing: Timing) -> Result<(), SimError> {
        if self.over {
            return Err(SimError::Over);
        }
        check_timing(&timing)?;
        check_legs(&mut legs)?;
        let flying = self.snapshot();
        if !legs
            .iter()
            .map(|l| l.drone)
            .eq(flying.iter().map(|d| d.drone))
        {
            return Err(SimError::InvalidParameter {
                parameter: "legs",
                reason: format!(
                    "need one leg for each flying drone ({} of them) and no other, got legs for \
                     drones {:?}",
                    flying.len(),
                    legs.iter()
                        .map(|l| l.drone.saturating_add(1))
                        .collect::<Vec<_>>()
                ),
            });
        }
        let mut lanes = self.take_lanes();
        for ((trace, state), leg) in lanes.iter_mut().zip(&legs) {
            trace.slot = leg.slot;
            trace.target = leg.to;
            state.from = [leg.from.x, leg.from.y, leg.from.z];
            state.to = [leg.to.x, leg.to.y, leg.to.z];
        }
        self.runs = blocks_of(lanes, &self.constants);
        let mut failed = std::mem::take(&mut self.removed);
        failed.sort_unstable();
        self.phases.push(Phase {
            start_s: self.time_s(),
            failed,
            timing,
            legs,
        });
        Ok(())
    }

    /// The trace of the whole flight: every drone that flew, by ascending drone. Drones removed
    /// after the last [`Flight::retarget`] are recorded in a last phase without legs.
    pub fn finish(mut self) -> Trace {
        if !self.removed.is_empty() {
            let mut failed = std::mem::take(&mut self.removed);
            failed.sort_unstable();
            let timing = self.phase().timing;
            self.phases.push(Phase {
                start_s: self.time_s(),
                failed,
                timing,
                legs: Vec::new(),
            });
        }
        let mut drones: Vec<DroneTrace> = self
            .runs
            .into_iter()
            .flat_map(|run| run.traces)
            .chain(self.finished)
            .collect();
        drones.sort_by_key(|d| d.drone);
        Trace {
            times: self.times,
            drones,
            dt: self.params.dt,
            mass: self.params.quad.mass,
            settled: self.settle_time.is_some(),
            settle_time_s: self.settle_time,
            phases: self.phases,
        }
    }
}

impl SimParams {
    /// Checks the parameters as a flight does before anything is flown: for callers that want
    /// to refuse bad ones before other long work (planning a large swarm).
    pub fn validate(&self) -> Result<(), SimError> {
        check(self)
    }
}

/// Checks the parameters before anything is flown.
fn check(params: &SimParams) -> Result<(), SimError> {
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
    // At least one sample a second: settling is judged and D_C interpolated between samples,
    // which a coarser grid would make meaningless (and 1e-300 Hz would never end).
    let rate = params.sample_rate_hz;
    if !(rate.is_finite() && rate >= 1.0) {
        return Err(invalid(
            "sample_rate_hz",
            format!("must be at least 1 Hz, not {rate}"),
        ));
    }
    let steps_per_sample_real = 1.0 / (rate * params.dt);
    let steps_per_sample = steps_per_sample_real.round();
    if !(steps_per_sample >= 1.0 && (steps_per_sample - steps_per_sample_real).abs() < 1e-9) {
        return Err(invalid(
            "sample_rate_hz",
            format!(
                "1 / (sample rate x dt) must be a whole number of steps, not \
                 {steps_per_sample_real} (sample rate {rate} Hz, dt {} s)",
                params.dt
            ),
        ));
    }
    if !(params.time_limit_s > 0.0 && params.time_limit_s.is_finite()) {
        return Err(invalid(
            "time_limit_s",
            format!(
                "must be a positive, finite number of seconds, not {}",
                params.time_limit_s
            ),
        ));
    }
    let ttw = params.quad.thrust_to_weight;
    if !(ttw > 1.0 && ttw.is_finite()) {
        return Err(invalid(
            "thrust_to_weight",
            format!(
                "must be a finite number above 1, not {ttw}: at full thrust the rotors must lift \
                 more than the drone's weight, or no move can be flown"
            ),
        ));
    }
    if params.max_tracking_error_m.is_nan() || params.max_tracking_error_m <= 0.0 {
        return Err(invalid(
            "max_tracking_error_m",
            format!(
                "must be positive (or infinite), not {}",
                params.max_tracking_error_m
            ),
        ));
    }
    if let ReferenceKind::Synchronized { max_speed } = params.reference
        && !(max_speed > 0.0 && max_speed.is_finite())
    {
        return Err(invalid(
            "max_speed",
            format!("must be positive, not {max_speed}"),
        ));
    }
    Ok(())
}

/// Checks a timing given from outside (a synchronized profile needs a positive finite speed).
fn check_timing(timing: &Timing) -> Result<(), SimError> {
    if let ReferenceKind::Synchronized { max_speed } = timing.kind()
        && !(max_speed > 0.0 && max_speed.is_finite() && timing.duration.is_finite())
    {
        return Err(SimError::InvalidParameter {
            parameter: "max_speed",
            reason: format!("must be positive, not {max_speed}"),
        });
    }
    Ok(())
}

/// Sorts `legs` by drone and checks that no drone has two and that every point is finite.
fn check_legs(legs: &mut [Leg]) -> Result<(), SimError> {
    legs.sort_by_key(|l| l.drone);
    let invalid = |reason: String| SimError::InvalidParameter {
        parameter: "legs",
        reason,
    };
    if let Some(pair) = legs.windows(2).find(|w| w[0].drone == w[1].drone) {
        return Err(invalid(format!(
            "drone {} has more than one leg",
            pair[0].drone + 1
        )));
    }
    if let Some(leg) = legs
        .iter()
        .find(|l| !(l.from.iter().chain(l.to.iter()).all(|v| v.is_finite())))
    {
        return Err(invalid(format!(
            "drone {}'s leg has a non-finite point",
            leg.drone + 1
        )));
    }
    Ok(())
}

/// A drone hovering at its leg's start, with its reference from there to the leg's end.
fn lane_of(leg: &Leg) -> (DroneTrace, LaneState) {
    let xyz = |p: &Point| [p.x, p.y, p.z];
    let mut x = [0.0; 12];
    x[idx::X] = leg.from.x;
    x[idx::Y] = leg.from.y;
    x[idx::Z] = leg.from.z;
    (
        DroneTrace {
            drone: leg.drone,
            slot: leg.slot,
            start: leg.from,
            target: leg.to,
            position: Vec::new(),
            velocity: Vec::new(),
            thrusts: Vec::new(),
            power: Vec::new(),
            energy: Vec::new(),
        },
        LaneState {
            x,
            integral: [0.0; 3],
            hover: xyz(&leg.from),
            from: xyz(&leg.from),
            to: xyz(&leg.to),
            u: [0.0; 4],
            energy: 0.0,
            saturated: false,
        },
    )
}

/// Blocks of up to [`LANES`] drones, in the order given.
fn blocks_of(drones: Vec<(DroneTrace, LaneState)>, c: &StepConstants) -> Vec<BlockRun> {
    let mut runs = Vec::new();
    let mut drones = drones.into_iter().peekable();
    while drones.peek().is_some() {
        let (traces, states): (Vec<DroneTrace>, Vec<LaneState>) =
            drones.by_ref().take(LANES).unzip();
        let mut block = Block::from_states(&states);
        block.prepare(c);
        runs.push(BlockRun {
            block,
            traces,
            settled_in_chunk: Vec::new(),
            diverged: None,
        });
    }
    runs
}
