//! The swarm simulation: every survivor's nonlinear model, tracked by the LQR-I, from hover at
//! its start to its target slot.
//!
//! Stages of [`simulate`] and [`fly`], in order: design the controller (once), put the drones
//! into blocks of [`LANES`] ([`crate::lanes`]), then repeat until every drone is settled or the
//! time limit: fly every block half a second of samples (in parallel, one block per task: drones
//! do not interact, so the result is the same whatever the number of threads), then look at the
//! samples in order for divergence and settling. At a failure event the failed drones leave,
//! the rest are replanned and regrouped into blocks, and the next phase begins. Each step is
//! classical RK4 with the control held constant over the step.

use rayon::prelude::*;
use regroup_core::{Point, Scenario};
use regroup_plan::Plan;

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
    /// Replanning after a failure during the flight failed.
    #[error("replanning after the failure at t = {time_s} s failed: {reason}")]
    Replan {
        /// When, s.
        time_s: f64,
        /// The planner's error.
        reason: String,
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
        let thrusts = b.thrusts(c);
        let power = b.power(c);
        let mut settled = true;
        for (l, trace) in self.traces.iter_mut().enumerate() {
            let state = State::from_fn(|s, _| b.x[s][l]);
            let position = Point::new(state[idx::X], state[idx::Y], state[idx::Z]);
            let velocity = world_velocity(&state);
            settled &= (position - trace.target).norm() <= params.settle_distance_m
                && velocity.norm() <= params.settle_speed_m_s;
            trace.position.push(position);
            trace.velocity.push(velocity);
            trace.thrusts.push(std::array::from_fn(|i| thrusts[i][l]));
            trace.power.push(power[l]);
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
/// keep their slot hover and are simulated too, as they count in every pair distance. A scenario
/// with failures during the flight needs a planner to replan with: use [`fly`]; here it is an
/// error ([`SimError::InvalidParameter`]).
pub fn simulate(scenario: &Scenario, plan: &Plan, params: &SimParams) -> Result<Trace, SimError> {
    let controller = Controller::design(&params.quad, &params.weights)?;
    simulate_with(scenario, plan, params, &controller)
}

/// [`simulate`] with a controller designed beforehand (for `params.quad` and `params.weights`),
/// for callers that fly many plans and design once.
pub fn simulate_with(
    scenario: &Scenario,
    plan: &Plan,
    params: &SimParams,
    controller: &Controller,
) -> Result<Trace, SimError> {
    let (trace, _) = fly_plans(scenario, plan.clone(), None, params, controller, &|_| {})?;
    Ok(trace)
}

/// A function that plans a scenario, for replanning after failures during the flight.
pub type Replanner<'a> = &'a (dyn Fn(&Scenario) -> Result<Plan, regroup_plan::PlanError> + Sync);

/// Flies `scenario` from its first plan `plan`, and after each of the scenario's failure events
/// ([`Scenario::events`]) removes the failed drones and replans the rest with `replan`, from where
/// they are and as they are moving (state, integrators and energy carry over; each reference
/// starts again at the drone's current position, on a timing for the new plan's longest move).
///
/// An event takes effect at the first sample at or after its time (samples are
/// `1 / sample_rate_hz` apart): the failed drones' traces end there, they are gone from the
/// swarm (the paper's "disappear"), and the remaining drones fill the slots the fill policy
/// asks for. The swarm is not declared settled while an event is still to come. Returns the
/// trace and every plan flown, the first included.
pub fn fly(
    scenario: &Scenario,
    plan: Plan,
    replan: Replanner<'_>,
    params: &SimParams,
    controller: &Controller,
) -> Result<(Trace, Vec<Plan>), SimError> {
    fly_plans(scenario, plan, Some(replan), params, controller, &|_| {})
}

/// [`fly`], calling `progress(t)` with the simulated time (s) every half second of flight, for
/// a progress display on long runs.
pub fn fly_with_progress(
    scenario: &Scenario,
    plan: Plan,
    replan: Replanner<'_>,
    params: &SimParams,
    controller: &Controller,
    progress: &dyn Fn(f64),
) -> Result<(Trace, Vec<Plan>), SimError> {
    fly_plans(scenario, plan, Some(replan), params, controller, progress)
}

/// Checks the parameters and the plan before anything is flown.
fn check(params: &SimParams, plan: &Plan) -> Result<(), SimError> {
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

    Ok(())
}

fn lanes_from_plan(scenario: &Scenario, plan: &Plan) -> Vec<(DroneTrace, LaneState)> {
    let xyz = |p: &Point| [p.x, p.y, p.z];
    plan.assignment
        .iter()
        .map(|t| {
            let start = scenario.positions()[t.drone];
            let target = scenario.formation().slots()[t.slot];
            let mut x = [0.0; 12];
            x[idx::X] = start.x;
            x[idx::Y] = start.y;
            x[idx::Z] = start.z;
            (
                DroneTrace {
                    drone: t.drone,
                    slot: t.slot,
                    start,
                    target,
                    position: Vec::new(),
                    velocity: Vec::new(),
                    thrusts: Vec::new(),
                    power: Vec::new(),
                    energy: Vec::new(),
                },
                LaneState {
                    x,
                    integral: [0.0; 3],
                    hover: xyz(&start),
                    from: xyz(&start),
                    to: xyz(&target),
                    u: [0.0; 4],
                    energy: 0.0,
                },
            )
        })
        .collect()
}

/// Blocks of up to [`LANES`] drones, in the order given.
fn blocks_of(drones: Vec<(DroneTrace, LaneState)>) -> Vec<BlockRun> {
    let mut runs = Vec::new();
    let mut drones = drones.into_iter().peekable();
    while drones.peek().is_some() {
        let (traces, states): (Vec<DroneTrace>, Vec<LaneState>) =
            drones.by_ref().take(LANES).unzip();
        runs.push(BlockRun {
            block: Block::from_states(&states),
            traces,
            settled_in_chunk: Vec::new(),
            diverged: None,
        });
    }
    runs
}

fn phase_of(
    scenario: &Scenario,
    plan: &Plan,
    start_s: f64,
    failed: Vec<usize>,
    timing: Timing,
) -> Phase {
    Phase {
        start_s,
        failed,
        timing,
        legs: plan
            .assignment
            .iter()
            .map(|t| Leg {
                drone: t.drone,
                slot: t.slot,
                from: scenario.positions()[t.drone],
                to: scenario.formation().slots()[t.slot],
            })
            .collect(),
    }
}

fn fly_plans(
    scenario: &Scenario,
    plan: Plan,
    replan: Option<Replanner<'_>>,
    params: &SimParams,
    controller: &Controller,
    on_progress: &dyn Fn(f64),
) -> Result<(Trace, Vec<Plan>), SimError> {
    if replan.is_none() && !scenario.events().is_empty() {
        return Err(SimError::InvalidParameter {
            parameter: "scenario",
            reason: format!(
                "{} has failures during the flight ([[failure.events]]); flying it needs a \
                 planner to replan with",
                scenario.name()
            ),
        });
    }
    check(params, &plan)?;
    let steps_per_sample = (1.0 / (params.sample_rate_hz * params.dt)).round() as usize;
    let quad = params.quad;
    let dt = params.dt;
    let sample_time = |k: usize| (k * steps_per_sample) as f64 * dt;
    let constants = StepConstants::new(&quad, controller, dt);
    let max_samples = (params.time_limit_s * params.sample_rate_hz).ceil() as usize;
    let chunk_samples = ((CHUNK_SECONDS * params.sample_rate_hz).ceil() as usize).max(1);

    let mut timing = Timing::new(params.reference, plan.max_distance);
    let mut phase_start = 0.0;
    let mut phases = vec![phase_of(
        scenario,
        &plan,
        0.0,
        scenario.failed().to_vec(),
        timing,
    )];
    let mut runs = blocks_of(lanes_from_plan(scenario, &plan));
    for run in &mut runs {
        run.block.refresh_control(&constants);
        run.record(&constants, params);
    }
    let mut plans = vec![plan];
    let mut finished: Vec<DroneTrace> = Vec::new();
    let mut failed_so_far: Vec<usize> = scenario.failed().to_vec();
    // Each event at the first sample at or after its time. Events after the time limit cannot
    // happen in this run, and must not keep it from settling.
    let events: Vec<(usize, &regroup_core::FailureEvent)> = scenario
        .events()
        .iter()
        .map(|e| {
            (
                (e.time_s * params.sample_rate_hz - 1e-9).ceil().max(1.0) as usize,
                e,
            )
        })
        .filter(|&(at, _)| at < max_samples)
        .collect();
    let mut next_event = 0;

    let mut times = vec![0.0];
    let mut settle_time = None;
    let mut done = 0;
    while done < max_samples && settle_time.is_none() {
        if let Some(&(at, event)) = events.get(next_event).filter(|(at, _)| *at == done) {
            next_event += 1;
            let t = sample_time(at);
            // Everyone, as they are now; the failed leave.
            let mut flying: Vec<(DroneTrace, LaneState)> = Vec::new();
            for run in runs.drain(..) {
                for (l, trace) in run.traces.into_iter().enumerate() {
                    if event.drones.binary_search(&trace.drone).is_ok() {
                        finished.push(trace);
                    } else {
                        flying.push((trace, run.block.state(l)));
                    }
                }
            }
            failed_so_far.extend(&event.drones);
            let mut positions = scenario.positions().to_vec();
            for (trace, state) in &flying {
                positions[trace.drone] =
                    Point::new(state.x[idx::X], state.x[idx::Y], state.x[idx::Z]);
            }
            let now = scenario.mid_flight(&failed_so_far, positions);
            let replan = replan.expect("checked above: events need a replanner");
            let new_plan = replan(&now).map_err(|e| SimError::Replan {
                time_s: t,
                reason: e.to_string(),
            })?;
            if !new_plan.valid() {
                return Err(SimError::InvalidPlan {
                    planner: new_plan.planner,
                    problems: format!(
                        "after the failure at t = {t} s: {}",
                        new_plan.problems.join("; ")
                    ),
                });
            }
            flying.sort_by_key(|(trace, _)| trace.drone);
            for (trace, state) in &mut flying {
                let slot = new_plan
                    .slot_of(trace.drone)
                    .expect("the valid new plan assigns every flying drone");
                let target = scenario.formation().slots()[slot];
                trace.slot = slot;
                trace.target = target;
                state.from = [state.x[idx::X], state.x[idx::Y], state.x[idx::Z]];
                state.to = [target.x, target.y, target.z];
            }
            timing = Timing::new(params.reference, new_plan.max_distance);
            phase_start = t;
            let mut failed_now = event.drones.clone();
            failed_now.sort_unstable();
            phases.push(phase_of(&now, &new_plan, t, failed_now, timing));
            plans.push(new_plan);
            runs = blocks_of(flying);
        }
        let until = events
            .get(next_event)
            .map_or(max_samples, |(at, _)| (*at).min(max_samples));
        let chunk = Chunk {
            first_sample: done,
            samples: chunk_samples.min(until - done),
            steps_per_sample,
        };
        let progress = |t: f64| timing.progress(t - phase_start);
        runs.par_iter_mut()
            .for_each(|run| run.fly(&constants, params, chunk, progress));
        // The earliest divergence, and among those at one sample the lowest drone.
        if let Some((k, drone)) = runs
            .iter()
            .filter_map(|run| run.diverged.map(|(k, lane)| (k, run.traces[lane].drone)))
            .min()
        {
            return Err(SimError::Diverged {
                drone: drone + 1,
                time_s: sample_time(done + k + 1),
            });
        }
        let may_settle = next_event == events.len();
        for k in 0..chunk.samples {
            let t = sample_time(done + k + 1);
            times.push(t);
            if may_settle
                && t >= phase_start + timing.duration
                && runs.iter().all(|run| run.settled_in_chunk[k])
            {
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
        on_progress(sample_time(done));
    }

    let mut drones: Vec<DroneTrace> = runs
        .into_iter()
        .flat_map(|run| run.traces)
        .chain(finished)
        .collect();
    drones.sort_by_key(|d| d.drone);
    Ok((
        Trace {
            times,
            drones,
            dt,
            mass: quad.mass,
            settled: settle_time.is_some(),
            settle_time_s: settle_time,
            phases,
        },
        plans,
    ))
}
