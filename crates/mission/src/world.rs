//! What a mission needs from the world it flies in, and the simulated world.

use regroup_core::{Point, Scenario};
use regroup_sim::{Controller, DroneSnapshot, Flight, FlightStatus, Leg, SimParams, Timing, Trace};

use crate::error::MissionError;
use crate::supervisor::{Decision, Detection};

/// How long [`World::advance`] is to go on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Until {
    /// Until this time, s (a simulated world: the first sample at or after it), or sooner if
    /// the world detects a failure.
    Time(f64),
    /// Until every drone has arrived at its slot and settled, or the world's end, or sooner if
    /// the world detects a failure.
    Arrived,
    /// Until every drone has come to rest at the end of its leg (a stage of a staged plan has
    /// been flown; the world goes on), or until `deadline` (s) if given, or the world's end, or
    /// a detected failure. [`Advance::Arrived`] when at rest.
    AtRest {
        /// A time to return by, s (the next scripted failure).
        deadline: Option<f64>,
    },
}

/// Why [`World::advance`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum Advance {
    /// The time asked for has come.
    Reached,
    /// Every drone has arrived and settled, at this time, s (with [`Until::AtRest`]: come to
    /// rest at the end of its leg).
    Arrived(f64),
    /// The world has ended (a simulation's time limit, a live mission's duration) before.
    Ended,
    /// The world detected failed drones (a live world: lost heartbeats); they are still in the
    /// world until the mission removes them.
    Detected(Vec<Detection>),
}

/// The world a mission flies in: the simulator, or live vehicles.
///
/// Drones are numbered as in the scenario (0-based). The mission calls [`World::command`] once
/// at t = 0 with every survivor's first leg, then [`World::advance`] in a loop, and after
/// failures [`World::remove`], [`World::drones`] and [`World::command`] again.
pub trait World {
    /// The world's own errors, which the mission passes on.
    type Error: Into<MissionError>;

    /// The time since the mission began, s.
    fn now_s(&self) -> f64;

    /// Whether the world will still be running at time `t_s` (a simulation stops at its time
    /// limit): scripted failures after its end cannot happen in it.
    fn reaches(&self, t_s: f64) -> bool;

    /// Every flying drone's current position and velocity, by ascending drone.
    fn drones(&self) -> Vec<DroneSnapshot>;

    /// Drones `drones` have failed: they leave the swarm (no more references; their records
    /// end now).
    fn remove(&mut self, drones: &[usize]) -> Result<(), Self::Error>;

    /// From now on every flying drone follows its leg of `legs` (one per flying drone) on
    /// `timing`, with time measured from now.
    fn command(&mut self, legs: Vec<Leg>, timing: Timing) -> Result<(), Self::Error>;

    /// Lets time pass (a simulation flies; a live world waits and listens) until `until`, the
    /// world's end, or a failure it detects.
    fn advance(&mut self, until: Until) -> Result<Advance, Self::Error>;

    /// Vehicles that are no longer commanded (declared failed, or failed in the scenario) but
    /// may still be in the air, each with where it may be: the supervisor flies no plan that
    /// passes within 2 r_d and the flight margin of one, and holds instead. Default: none (a
    /// simulated drone that fails leaves the sky, the paper's assumption). A live bridge
    /// reports the vehicles it has heard from.
    fn lost(&self) -> Vec<LostVehicle> {
        Vec::new()
    }

    /// The supervisor has just commanded `decision`'s plan (for a world that records as it
    /// goes, such as a live bridge's log). Default: nothing.
    fn decided(&mut self, _decision: &Decision) {}

    /// The supervisor has just commanded every flying drone to hold where it is, for `reason`
    /// (a live mission's start, or no certified plan). Default: nothing.
    fn held(&mut self, _reason: &str) {}
}

/// A vehicle no longer commanded that may still be in the air ([`World::lost`]).
#[derive(Debug, Clone, PartialEq)]
pub struct LostVehicle {
    /// The drone (0-based).
    pub drone: usize,
    /// Where it may be: anywhere on the segment from its last reported position to `to`.
    pub from: Point,
    /// The end of the leg it was last sent (a vehicle whose reports stopped may have flown
    /// on along it, its last setpoint carrying the reference's velocity), or `from`.
    pub to: Point,
    /// Why it is not commanded, in words (`declared failed`, `failed in the scenario`).
    pub why: &'static str,
}

/// The simulated world: the scenario's survivors in `regroup-sim`'s nonlinear model, each
/// hovering where the scenario puts it until the first command.
pub struct SimWorld<'a> {
    params: SimParams,
    controller: &'a Controller,
    /// Before the first command: the survivors where they hover.
    waiting: Vec<DroneSnapshot>,
    flight: Option<Flight>,
    progress: Box<dyn Fn(f64) + 'a>,
}

impl<'a> SimWorld<'a> {
    /// The survivors of `scenario` hovering at its positions, to be flown with `params` and
    /// `controller` (designed for `params.quad` and `params.weights`).
    pub fn new(scenario: &Scenario, params: &SimParams, controller: &'a Controller) -> Self {
        let waiting = scenario
            .survivors()
            .iter()
            .map(|&drone| DroneSnapshot {
                drone,
                position: scenario.positions()[drone],
                velocity: regroup_core::Point::zeros(),
            })
            .collect();
        SimWorld {
            params: *params,
            controller,
            waiting,
            flight: None,
            progress: Box::new(|_| {}),
        }
    }

    /// Calls `progress(t)` with the simulated time, s, every half second of flight and where
    /// the flight stops (for a progress display on long runs).
    pub fn with_progress(mut self, progress: impl Fn(f64) + 'a) -> Self {
        self.progress = Box::new(progress);
        self
    }

    /// The trace of the flight. An error if nothing was ever commanded.
    pub fn finish(self) -> Result<Trace, MissionError> {
        self.flight
            .map(Flight::finish)
            .ok_or(MissionError::NotCommanded)
    }
}

impl World for SimWorld<'_> {
    type Error = MissionError;

    fn now_s(&self) -> f64 {
        self.flight.as_ref().map_or(0.0, Flight::time_s)
    }

    fn reaches(&self, t_s: f64) -> bool {
        self.params.reaches(t_s)
    }

    fn drones(&self) -> Vec<DroneSnapshot> {
        match &self.flight {
            Some(flight) => flight.snapshot(),
            None => self.waiting.clone(),
        }
    }

    fn remove(&mut self, drones: &[usize]) -> Result<(), MissionError> {
        match &mut self.flight {
            Some(flight) => Ok(flight.remove(drones)?),
            None => {
                self.waiting.retain(|d| !drones.contains(&d.drone));
                Ok(())
            }
        }
    }

    fn command(&mut self, legs: Vec<Leg>, timing: Timing) -> Result<(), MissionError> {
        match &mut self.flight {
            Some(flight) => Ok(flight.retarget(legs, timing)?),
            None => {
                self.flight = Some(Flight::new(legs, timing, &self.params, self.controller)?);
                Ok(())
            }
        }
    }

    fn advance(&mut self, until: Until) -> Result<Advance, MissionError> {
        let Some(flight) = &mut self.flight else {
            return Err(MissionError::NotCommanded);
        };
        let status = match until {
            Until::Time(t) => flight.run_until(t, &*self.progress)?,
            Until::Arrived => flight.run_until_settled(&*self.progress)?,
            Until::AtRest { deadline } => flight.run_until_at_rest(deadline, &*self.progress)?,
        };
        Ok(match status {
            FlightStatus::Reached => Advance::Reached,
            FlightStatus::Settled(t) | FlightStatus::AtRest(t) => Advance::Arrived(t),
            FlightStatus::TimeLimit => Advance::Ended,
        })
    }
}
