//! The mission layer of regroup: the loop a real swarm runs after drones fail.
//!
//! observe the world -> detect failures -> replan from the current state (same planner and fill
//! policy) -> make the plan safe where asked (`--safe`) -> give each drone its reference -> record.
//!
//! The loop ([`Supervisor::run`]) works over a small trait, [`World`]: what a mission needs from
//! the world it flies in (the time, each flying drone's state, removing failed drones, new
//! references, advancing or waiting). [`SimWorld`] is the simulated world over `regroup-sim`'s
//! stepped [`Flight`](regroup_sim::Flight); a live bridge over MAVLink is another `World`, in
//! which time passes on its own and failures are detected (a lost heartbeat) and reported by
//! [`World::advance`]. The scenario's scripted `[[failure.events]]` are one more source of
//! failures, handled by the supervisor for any world.
//!
//! ```
//! use regroup_mission::{SimWorld, Supervisor};
//! use regroup_plan::PlannerKind;
//! use regroup_sim::{Controller, SimParams};
//!
//! let scenario = regroup_core::load("paper-s1-c2")?;
//! let params = SimParams::default();
//! let controller = Controller::design(&params.quad, &params.weights)?;
//! let supervisor = Supervisor::new(PlannerKind::Doa.with_defaults(), params.reference);
//! let mut world = SimWorld::new(&scenario, &params, &controller);
//! let log = supervisor.run(&scenario, &mut world)?;
//! let trace = world.finish()?;
//! assert!(trace.settled);
//! assert!((log.decisions[0].plan.total_distance - 6.3246).abs() < 1e-4); // Table 6
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod error;
pub mod supervisor;
pub mod world;

pub use error::MissionError;
pub use supervisor::{Decision, Detection, FailureCause, Hold, MissionEnd, MissionLog, Supervisor};
pub use world::{Advance, LostVehicle, SimWorld, Until, World};

use regroup_core::{Point, Scenario};
use regroup_plan::Plan;
use regroup_sim::{Leg, SimParams, Trace};

/// The legs of `plan` for `scenario`: every assigned drone from where it is to its slot.
pub fn legs_of(scenario: &Scenario, plan: &Plan) -> Vec<Leg> {
    plan.assignment
        .iter()
        .map(|t| Leg {
            drone: t.drone,
            slot: t.slot,
            from: scenario.positions()[t.drone],
            to: scenario.formation().slots()[t.slot],
        })
        .collect()
}

/// The legs of each stage of a staged plan (`--safe`'s delays and layers: [`Plan::staging`]),
/// each drone's slot its assigned one; `None` for a plan flown as one move.
pub fn stage_legs(plan: &Plan) -> Option<Vec<Vec<Leg>>> {
    let staging = plan.staging.as_ref()?;
    Some(
        staging
            .stages
            .iter()
            .map(|legs| {
                legs.iter()
                    .map(|l| Leg {
                        drone: l.drone,
                        slot: plan.slot_of(l.drone).unwrap_or(l.drone),
                        from: l.from,
                        to: l.to,
                    })
                    .collect()
            })
            .collect(),
    )
}

/// Flies `plan` for `scenario` (no failures during the flight: the fast path), after checking
/// that the plan is valid and that the scenario has no `[[failure.events]]` (which need a
/// [`Supervisor`] to replan).
pub fn simulate(
    scenario: &Scenario,
    plan: &Plan,
    params: &SimParams,
) -> Result<Trace, MissionError> {
    let controller = regroup_sim::Controller::design(&params.quad, &params.weights)
        .map_err(regroup_sim::SimError::from)?;
    simulate_with(scenario, plan, params, &controller)
}

/// [`simulate`] with a controller designed beforehand.
pub fn simulate_with(
    scenario: &Scenario,
    plan: &Plan,
    params: &SimParams,
    controller: &regroup_sim::Controller,
) -> Result<Trace, MissionError> {
    if !scenario.events().is_empty() {
        return Err(MissionError::EventsNeedASupervisor {
            scenario: scenario.name().to_owned(),
        });
    }
    supervisor::check_valid(plan, None)?;
    check_plan_fits(scenario, plan)?;
    if let Some(staging) = &plan.staging
        && params.reference == regroup_sim::ReferenceKind::Step
    {
        return Err(MissionError::StagedNeedsSynchronized {
            kind: staging.kind.name(),
        });
    }
    let Some(stages) = stage_legs(plan) else {
        return Ok(regroup_sim::simulate_with(
            &legs_of(scenario, plan),
            params,
            controller,
        )?);
    };
    // A staged plan: each stage on its own synchronized timing, the next one once every drone
    // has come to rest (regroup-plan's `stages` module: what its certificate assumes).
    let mut stages = stages.into_iter();
    let first = stages.next().unwrap_or_default();
    let timing = regroup_sim::Timing::for_legs(params.reference, &first);
    let mut flight = regroup_sim::Flight::new(first, timing, params, controller)?;
    for legs in stages {
        match flight.run_until_at_rest(None, &|_| {})? {
            regroup_sim::FlightStatus::AtRest(_) => {}
            _ => return Ok(flight.finish()),
        }
        let timing = regroup_sim::Timing::for_legs(params.reference, &legs);
        flight.retarget(legs, timing)?;
    }
    flight.run_until_settled(&|_| {})?;
    Ok(flight.finish())
}

/// An error unless `plan` assigns exactly `scenario`'s survivors to slots it has (a plan made
/// for another scenario would fly failed drones, or index past the formation).
fn check_plan_fits(scenario: &Scenario, plan: &Plan) -> Result<(), MissionError> {
    let survivors = scenario.survivors();
    let mut drones: Vec<usize> = plan.assignment.iter().map(|t| t.drone).collect();
    drones.sort_unstable();
    let slots = scenario.drone_count();
    let slot_out = plan.assignment.iter().find(|t| t.slot >= slots);
    if drones != survivors || slot_out.is_some() {
        return Err(MissionError::PlanForAnotherScenario {
            scenario: scenario.name().to_owned(),
            reason: match slot_out {
                Some(t) => format!(
                    "it sends drone {} to slot {}, and the formation has {slots} slots",
                    t.drone + 1,
                    t.slot + 1
                ),
                None => format!(
                    "it assigns {} drones, not the scenario's {} survivors",
                    drones.len(),
                    survivors.len()
                ),
            },
        });
    }
    // The same drones and slot numbers are not enough: a plan made for another scenario (the
    // formation moved or scaled, the drones elsewhere) would fly this one's legs while its
    // distances and certificate describe the other's.
    let far = |a: Point, b: Point| (a - b).norm() > PLAN_FIT_TOLERANCE_M * (1.0 + a.norm());
    let misplaced = plan.moves.iter().find_map(|m| {
        let (drone, slot) = (
            scenario.positions()[m.drone],
            scenario.formation().slots()[m.slot],
        );
        if far(m.from, drone) {
            Some(("drone", m.drone, m.from, drone))
        } else if far(m.to, slot) {
            Some(("slot", m.slot, m.to, slot))
        } else {
            None
        }
    });
    if let Some((what, index, planned, here)) = misplaced {
        return Err(MissionError::PlanForAnotherScenario {
            scenario: scenario.name().to_owned(),
            reason: format!(
                "it has {what} {} at ({}, {}, {}), and the scenario at ({}, {}, {})",
                index + 1,
                planned.x,
                planned.y,
                planned.z,
                here.x,
                here.y,
                here.z
            ),
        });
    }
    Ok(())
}

/// How far, relative to the coordinates' size, a plan's start or slot may be from the
/// scenario's and still count as the same point, m per m (rounding only).
const PLAN_FIT_TOLERANCE_M: f64 = 1e-9;
