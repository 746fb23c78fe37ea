//! The mission's error type: the cause is kept (`#[source]`), so a caller can tell bad input
//! from a failure in the same way at t = 0 and at a replan.

use regroup_plan::PlanError;
use regroup_sim::SimError;

/// Why a mission stopped.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum MissionError {
    /// The first plan, at t = 0, could not be made.
    #[error(transparent)]
    Plan(PlanError),
    /// A replan after failures during the flight could not be made.
    #[error("replanning after the failure at t = {time_s} s failed")]
    Replan {
        /// When, s.
        time_s: f64,
        /// The planner's error.
        #[source]
        source: PlanError,
    },
    /// The planner's plan is not valid, so it cannot be flown.
    #[error(
        "the {planner} plan is not valid and cannot be flown: {}{problems}",
        .time_s.map(|t| format!("after the failure at t = {t} s: ")).unwrap_or_default()
    )]
    InvalidPlan {
        /// The planner.
        planner: regroup_plan::PlannerKind,
        /// When the plan was made, s: `None` for the first plan.
        time_s: Option<f64>,
        /// The plan's problems, joined.
        problems: String,
    },
    /// The world (the simulator) failed.
    #[error(transparent)]
    Sim(#[from] SimError),
    /// The world reported a drone the scenario does not have.
    #[error("the world reported drone {drone}, but the scenario has {drones} drones")]
    UnknownDrone {
        /// The drone, 1-based.
        drone: usize,
        /// How many drones the scenario has.
        drones: usize,
    },
    /// The world was asked to fly (or for its record) before the first command.
    #[error("the world was asked to fly before any drone was commanded")]
    NotCommanded,
    /// The world answered out of turn (e.g. that a time was reached when none was asked for).
    #[error("the world answered out of turn: {0}")]
    Protocol(&'static str),
    /// The world reported a position that is not a finite number.
    #[error("the world reported a non-finite position for drone {drone}")]
    NotFinite {
        /// The drone, 1-based.
        drone: usize,
    },
    /// A plan flown for a scenario it was not made for.
    #[error("the plan does not fit {scenario}: {reason}")]
    PlanForAnotherScenario {
        /// The scenario.
        scenario: String,
        /// What does not fit.
        reason: String,
    },
    /// The world (a live bridge: its sockets, its log) failed.
    #[error(transparent)]
    World(Box<dyn std::error::Error + Send + Sync>),
    /// A scenario with failures during the flight was flown without a supervisor.
    #[error(
        "{scenario} has failures during the flight ([[failure.events]]); flying it needs a \
         planner to replan with"
    )]
    EventsNeedASupervisor {
        /// The scenario's name.
        scenario: String,
    },
    /// The plan flies a drone too near a vehicle that is no longer commanded (declared failed,
    /// or failed in the scenario) but may still be in the air ([`crate::World::lost`]).
    #[error(
        "the {planner} plan flies drone {drone} within {distance:.3} m of where drone {lost} \
         may still be in the air (not commanded: {why}; last reported at {position}, or on along \
         the leg it was last sent); plans keep more than {clearance:.3} m from it (2 r_d + the \
         flight margin), or do not come nearer than they start (if it has landed or fallen \
         clear, `regroup live --lost-vehicles gone` plans without it)"
    )]
    NearLostVehicle {
        /// The planner.
        planner: &'static str,
        /// The drone flown near it, 1-based.
        drone: usize,
        /// The lost vehicle's drone, 1-based.
        lost: usize,
        /// Its last reported position, in words (m).
        position: String,
        /// Why it is not commanded.
        why: &'static str,
        /// The closest the move comes to it, m.
        distance: f64,
        /// The clearance plans keep, m.
        clearance: f64,
    },
    /// A staged plan (`--safe`'s delays or layers) flown with the step reference: its stages
    /// are certified for synchronized straight moves only.
    #[error(
        "the plan is flown in stages ({kind}), certified for the synchronized reference; it \
         cannot be flown with the step reference"
    )]
    StagedNeedsSynchronized {
        /// `delays` or `layers`.
        kind: &'static str,
    },
}

impl MissionError {
    /// Whether the error is about what the user asked for (a parameter, a planner's input
    /// error) rather than a failure inside regroup: the same answer for the same cause at t = 0
    /// and at a replan.
    pub fn is_input_error(&self) -> bool {
        match self {
            MissionError::Plan(e) | MissionError::Replan { source: e, .. } => e.is_input_error(),
            MissionError::EventsNeedASupervisor { .. }
            | MissionError::PlanForAnotherScenario { .. }
            | MissionError::StagedNeedsSynchronized { .. } => true,
            MissionError::Sim(e) => e.is_input_error(),
            MissionError::InvalidPlan { .. }
            | MissionError::NearLostVehicle { .. }
            | MissionError::UnknownDrone { .. }
            | MissionError::NotCommanded
            | MissionError::Protocol(_)
            | MissionError::World(_)
            | MissionError::NotFinite { .. } => false,
        }
    }

    /// Whether the mission ran but got no plan it may fly: the planner found none acceptable
    /// ([`PlanError::is_no_acceptable_result`]) or returned one that breaks the rules. The
    /// command-line tool exits 3 for these.
    pub fn is_no_acceptable_result(&self) -> bool {
        match self {
            MissionError::Plan(e) | MissionError::Replan { source: e, .. } => {
                e.is_no_acceptable_result()
            }
            MissionError::InvalidPlan { .. } | MissionError::NearLostVehicle { .. } => true,
            _ => false,
        }
    }

    /// The planner's error, wherever in the mission it happened.
    pub fn plan_error(&self) -> Option<&PlanError> {
        match self {
            MissionError::Plan(e) | MissionError::Replan { source: e, .. } => Some(e),
            _ => None,
        }
    }
}
