//! The swarm simulation: every survivor's nonlinear model, tracked by the LQR-I, from hover at
//! its start to its target slot.
//!
//! Stages of [`simulate`], in order: design the controller (once), build each drone's hover
//! equilibrium and reference, then repeat until every drone is settled or the time limit:
//! advance every drone one sample interval (in parallel, one drone per task: drones do not
//! interact, so the result is the same whatever the number of threads), record a sample, test
//! settling. Each step is classical RK4 with the control held constant over the step.

use nalgebra::SVector;
use rayon::prelude::*;
use regroup_core::{Point, Scenario};
use regroup_plan::Plan;

use crate::care::CareError;
use crate::control::Controller;
use crate::model::{self, Input, State, hover_state, idx, world_velocity};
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

/// One drone's integration state.
struct Drone {
    x: State,
    integral: SVector<f64, 3>,
    hover: State,
    start: Point,
    target: Point,
    energy: f64,
    trace: DroneTrace,
}

/// One RK4 step of the closed loop with `u` held constant; returns the new state and integral.
fn rk4_step(
    quad: &QuadParams,
    x: &State,
    integral: &SVector<f64, 3>,
    u: &Input,
    reference: impl Fn(f64) -> Point,
    t: f64,
    dt: f64,
) -> (State, SVector<f64, 3>) {
    let f = |x: &State, tau: f64| -> (State, SVector<f64, 3>) {
        let r = reference(tau);
        let e = SVector::<f64, 3>::new(r.x - x[idx::X], r.y - x[idx::Y], r.z - x[idx::Z]);
        (model::derivative(quad, x, u), e)
    };
    let (k1x, k1i) = f(x, t);
    let (k2x, k2i) = f(&(x + k1x * (dt / 2.0)), t + dt / 2.0);
    let (k3x, k3i) = f(&(x + k2x * (dt / 2.0)), t + dt / 2.0);
    let (k4x, k4i) = f(&(x + k3x * dt), t + dt);
    (
        x + (k1x + k2x * 2.0 + k3x * 2.0 + k4x) * (dt / 6.0),
        integral + (k1i + k2i * 2.0 + k3i * 2.0 + k4i) * (dt / 6.0),
    )
}

fn record(quad: &QuadParams, drone: &mut Drone, u: &Input) {
    let thrusts = model::rotor_thrusts(quad, quad.hover_thrust() + u[0], [u[1], u[2], u[3]]);
    let t = &mut drone.trace;
    t.position.push(Point::new(
        drone.x[idx::X],
        drone.x[idx::Y],
        drone.x[idx::Z],
    ));
    t.velocity.push(world_velocity(&drone.x));
    t.thrusts.push(thrusts);
    t.power.push(model::power(quad, &thrusts));
    t.energy.push(drone.energy);
}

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
    let hover_power = quad.hover_power();
    let dt = params.dt;

    let mut drones: Vec<Drone> = plan
        .assignment
        .iter()
        .map(|t| {
            let start = scenario.positions()[t.drone];
            let target = scenario.formation().slots()[t.slot];
            let hover = hover_state(&start);
            Drone {
                x: hover,
                integral: SVector::zeros(),
                hover,
                start,
                target,
                energy: 0.0,
                trace: DroneTrace {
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
            }
        })
        .collect();

    let control = |d: &Drone| controller.control(&d.x, &d.integral, &d.hover);
    for d in &mut drones {
        let u = control(d);
        record(&quad, d, &u);
    }
    let mut times = vec![0.0];
    let max_samples = (params.time_limit_s * params.sample_rate_hz).ceil() as usize;
    let settled = |d: &Drone| {
        let p = Point::new(d.x[idx::X], d.x[idx::Y], d.x[idx::Z]);
        (p - d.target).norm() <= params.settle_distance_m
            && world_velocity(&d.x).norm() <= params.settle_speed_m_s
    };
    let mut settle_time = None;
    for sample in 1..=max_samples {
        let first_step = (sample - 1) * steps_per_sample;
        drones.par_iter_mut().for_each(|d| {
            for step in first_step..first_step + steps_per_sample {
                // Time from the step count, not by accumulation, so that it has no drift.
                let t = step as f64 * dt;
                let u = control(d);
                let thrusts =
                    model::rotor_thrusts(&quad, quad.hover_thrust() + u[0], [u[1], u[2], u[3]]);
                d.energy += (model::power(&quad, &thrusts) - hover_power) * dt;
                let (start, target) = (d.start, d.target);
                let (x, integral) = rk4_step(
                    &quad,
                    &d.x,
                    &d.integral,
                    &u,
                    |tau| timing.position(&start, &target, tau),
                    t,
                    dt,
                );
                d.x = x;
                d.integral = integral;
            }
            let u = control(d);
            record(&quad, d, &u);
        });
        let t = (sample * steps_per_sample) as f64 * dt;
        times.push(t);
        if let Some(d) = drones.iter().find(|d| !d.x.iter().all(|v| v.is_finite())) {
            return Err(SimError::Diverged {
                drone: d.trace.drone + 1,
                time_s: t,
            });
        }
        if t >= timing.duration && drones.iter().all(settled) {
            settle_time = Some(t);
            break;
        }
    }

    Ok(Trace {
        times,
        drones: drones.into_iter().map(|d| d.trace).collect(),
        dt,
        mass: quad.mass,
        settled: settle_time.is_some(),
        settle_time_s: settle_time,
    })
}
