//! The supervisor: the mission's loop, and what it records.

use std::time::Instant;

use regroup_core::geometry::{point_segment_distance, segment_segment_distance};
use regroup_core::{FailureEvent, Point, Scenario};
use regroup_plan::{FillPolicy, Plan, PlanError, Planner, PlannerChoice};
use regroup_sim::{Leg, ReferenceKind, Timing};

use std::collections::VecDeque;

use crate::error::MissionError;
use crate::world::{Advance, LostVehicle, Until, World};
use crate::{legs_of, stage_legs};

/// Why a drone was declared failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum FailureCause {
    /// A scripted failure: the scenario's `[[failure.events]]`.
    Scripted,
    /// No heartbeat for longer than the timeout (a live world).
    HeartbeatTimeout,
    /// The vehicle reported a critical, emergency or termination status (a live world).
    Status,
    /// No position for longer than the timeout (a live world).
    PositionTimeout,
}

impl FailureCause {
    /// The name used in logs.
    pub fn name(self) -> &'static str {
        match self {
            FailureCause::Scripted => "scripted",
            FailureCause::HeartbeatTimeout => "heartbeat_timeout",
            FailureCause::Status => "status",
            FailureCause::PositionTimeout => "position_timeout",
        }
    }
}

/// A drone declared failed, and why.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct Detection {
    /// The drone (0-based).
    pub drone: usize,
    /// Why.
    pub cause: FailureCause,
}

/// One decision of the supervisor: the plan made at t = 0, or a replan after failures.
#[derive(Debug, Clone)]
pub struct Decision {
    /// When, s since the mission began (0 for the first plan).
    pub time_s: f64,
    /// The drones that had just failed, by ascending drone (empty for the first plan: the
    /// scenario's own failed drones are not flying).
    pub failed: Vec<Detection>,
    /// The plan flown from then on (valid, and certified when the supervisor is `safe`).
    pub plan: Plan,
    /// With `safe`: what was changed to get a certified plan (`None` when the planner's plan
    /// was certified as it was, or without `safe`).
    pub repair: Option<String>,
    /// Wall-clock time of planning and making safe, s.
    pub planning_time_s: f64,
}

/// How a mission ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum MissionEnd {
    /// Every drone arrived and settled, at this time, s.
    Arrived(f64),
    /// The world ended first (a simulation's time limit).
    Ended,
    /// Every drone still flying failed: nothing is left to plan for.
    NoneLeft,
}

/// What a failure led to.
enum Replanned {
    /// A new plan, commanded (its first stage), and the stages still to fly.
    Decision(Box<Decision>, VecDeque<Vec<Leg>>),
    /// Nothing to do: the drones reported had already left.
    Nothing,
    /// No drone is left flying.
    NoneLeft,
    /// No acceptable plan (with [`Supervisor::hold_without_plan`]): hold, for this reason.
    Hold(String),
}

/// What a mission did: every decision in order, and how it ended.
#[derive(Debug, Clone)]
pub struct MissionLog {
    /// The first plan, then one per replan (none at t = 0 when the mission began with a hold).
    pub decisions: Vec<Decision>,
    /// How it ended.
    pub end: MissionEnd,
    /// Every time the drones were told to hold where they were instead of following a plan
    /// (with [`Supervisor::hold_at_start`] or [`Supervisor::hold_without_plan`]), in order.
    pub holds: Vec<Hold>,
    /// Scripted failures that never happened: those after the world's end, and those still to
    /// come when the mission ended (every drone lost, or the world ended early), by time.
    pub unreached_events: Vec<FailureEvent>,
}

/// A hold: every flying drone told to stay where it was, and why.
#[derive(Debug, Clone, PartialEq)]
pub struct Hold {
    /// When, s since the mission began.
    pub time_s: f64,
    /// Why, in words (for logs).
    pub reason: String,
}

/// The mission's policy: which planner and fill policy every plan and replan uses, whether
/// plans must be certified, and how the references move.
#[derive(Debug, Clone)]
pub struct Supervisor {
    /// The planner, with its parameters.
    pub planner: PlannerChoice,
    /// The slots to fill. Default: [`FillPolicy::First`] (the paper's).
    pub fill: FillPolicy,
    /// Whether every plan must pass the separation check (`--safe`,
    /// [`regroup_plan::make_safe`]). Default: false.
    pub safe: bool,
    /// How the references move between slots.
    pub reference: ReferenceKind,
    /// Whether a mission whose scenario lists no failed drones starts by holding every drone
    /// where it is, planning only after the first failure (a live mission: the swarm is flying
    /// its formation). Default: false (plan at t = 0).
    pub hold_at_start: bool,
    /// Whether a failed plan or replan that has no acceptable result (no certified plan under
    /// `safe`, the search budget exhausted: [`PlanError::is_no_acceptable_result`]) holds every
    /// drone where it is and goes on, instead of ending the mission with the error. Default:
    /// false.
    pub hold_without_plan: bool,
}

impl Supervisor {
    /// `planner` filling slots 1..N, plans not made safe, references of `reference`.
    pub fn new(planner: PlannerChoice, reference: ReferenceKind) -> Self {
        Supervisor {
            planner,
            fill: FillPolicy::First,
            safe: false,
            reference,
            hold_at_start: false,
            hold_without_plan: false,
        }
    }

    /// Plans `scenario` (as it is now) and, when `safe`, makes the plan pass the separation
    /// check. Returns the plan and what was changed.
    pub fn plan(&self, scenario: &Scenario) -> Result<(Plan, Option<String>), PlanError> {
        // min-energy minimises the E of the reference the drones will fly: this supervisor's,
        // whatever its planner was built with.
        let plan = match &self.planner {
            PlannerChoice::MinEnergy(m) if m.sim.reference != self.reference => {
                let mut m = m.clone();
                m.sim.reference = self.reference;
                PlannerChoice::MinEnergy(m).plan(scenario, self.fill)?
            }
            planner => planner.plan(scenario, self.fill)?,
        };
        if !self.safe {
            return Ok((plan, None));
        }
        let safe = regroup_plan::make_safe(scenario, self.fill, plan)?;
        Ok((safe.plan, safe.change))
    }

    /// Runs the mission for `scenario` in `world`: the first plan at t = 0, then until every
    /// drone has arrived or the world ends, a replan from the survivors' current state after
    /// every failure (the scenario's scripted events, and whatever the world detects).
    pub fn run<W: World>(
        &self,
        scenario: &Scenario,
        world: &mut W,
    ) -> Result<MissionLog, MissionError> {
        let (events, unreached_events): (Vec<FailureEvent>, Vec<FailureEvent>) = scenario
            .events()
            .iter()
            .cloned()
            .partition(|e| world.reaches(e.time_s));
        let mut log = MissionLog {
            decisions: Vec::new(),
            end: MissionEnd::Ended,
            unreached_events,
            holds: Vec::new(),
        };
        // Each flying drone's slot under the plan it flies (before any plan: drone k's own
        // slot, where it hovers before failures), for holds.
        let mut slots: Vec<usize> = (0..scenario.drone_count()).collect();
        // The stages of a staged plan (`--safe`'s delays and layers) still to fly, each begun
        // once the drones are at rest after the one before.
        let mut pending: VecDeque<Vec<Leg>> = VecDeque::new();
        if self.hold_at_start && scenario.failed().is_empty() {
            self.hold(world, &slots, "start", &mut log)?;
        } else {
            match self.decide(scenario, 0.0, Vec::new(), &world.lost()) {
                Ok(first) => {
                    // The world hears of the decision before it acts on it (a log in order).
                    world.decided(&first);
                    pending = self.command_plan(world, scenario, &first.plan)?;
                    note_slots(&mut slots, &first.plan);
                    log.decisions.push(first);
                }
                Err(error) if self.holds_on(&error) => {
                    self.hold(world, &slots, &with_causes(&error), &mut log)?;
                }
                Err(error) => return Err(error),
            }
        }
        let mut failed_so_far: Vec<usize> = scenario.failed().to_vec();
        let mut next_event = 0;
        loop {
            let next_time = events.get(next_event).map(|e| e.time_s);
            let until = match (pending.is_empty(), next_time) {
                (false, deadline) => Until::AtRest { deadline },
                (true, Some(t)) => Until::Time(t),
                (true, None) => Until::Arrived,
            };
            let detected = match world.advance(until).map_err(Into::into)? {
                Advance::Reached => {
                    let Some(event) = events.get(next_event) else {
                        return Err(MissionError::Protocol(
                            "reached a time when none was asked for",
                        ));
                    };
                    next_event += 1;
                    event
                        .drones
                        .iter()
                        .map(|&drone| Detection {
                            drone,
                            cause: FailureCause::Scripted,
                        })
                        .collect()
                }
                Advance::Detected(detected) => detected,
                Advance::Arrived(t) => {
                    if let Some(legs) = pending.pop_front() {
                        let timing = Timing::for_legs(self.reference, &legs);
                        world.command(legs, timing).map_err(Into::into)?;
                        continue;
                    }
                    log.end = MissionEnd::Arrived(t);
                    break;
                }
                Advance::Ended => break,
            };
            // (Scripted failures still to come when the mission ends are reported below.)
            match self.replan(scenario, world, &mut failed_so_far, detected)? {
                Replanned::Decision(decision, stages) => {
                    note_slots(&mut slots, &decision.plan);
                    log.decisions.push(*decision);
                    pending = stages;
                }
                Replanned::Hold(reason) => {
                    pending.clear();
                    self.hold(world, &slots, &reason, &mut log)?;
                }
                Replanned::Nothing => {}
                Replanned::NoneLeft => {
                    log.end = MissionEnd::NoneLeft;
                    break;
                }
            }
        }
        log.unreached_events
            .splice(0..0, events.into_iter().skip(next_event));
        Ok(log)
    }

    /// After `detected` failed: removes them, replans the rest from where they are, and
    /// commands the new legs. Detections of drones that are no longer flying (a world may
    /// report a lost vehicle more than once) are dropped; if nothing is left to act on, nothing
    /// is replanned.
    fn replan<W: World>(
        &self,
        scenario: &Scenario,
        world: &mut W,
        failed_so_far: &mut Vec<usize>,
        mut detected: Vec<Detection>,
    ) -> Result<Replanned, MissionError> {
        detected.sort_unstable();
        detected.dedup_by_key(|d| d.drone);
        let count = scenario.drone_count();
        if let Some(d) = detected.iter().find(|d| d.drone >= count) {
            return Err(MissionError::UnknownDrone {
                drone: d.drone.saturating_add(1),
                drones: count,
            });
        }
        let flying: Vec<usize> = world.drones().iter().map(|d| d.drone).collect();
        detected.retain(|d| flying.contains(&d.drone));
        if detected.is_empty() {
            return Ok(Replanned::Nothing);
        }
        let drones: Vec<usize> = detected.iter().map(|d| d.drone).collect();
        world.remove(&drones).map_err(Into::into)?;
        if drones.len() == flying.len() {
            failed_so_far.extend(&drones);
            return Ok(Replanned::NoneLeft);
        }
        failed_so_far.extend(&drones);
        let time_s = world.now_s();
        let mut positions: Vec<Point> = scenario.positions().to_vec();
        for d in world.drones() {
            let Some(p) = positions.get_mut(d.drone) else {
                return Err(MissionError::UnknownDrone {
                    drone: d.drone.saturating_add(1),
                    drones: count,
                });
            };
            if !d.position.iter().all(|v| v.is_finite()) {
                return Err(MissionError::NotFinite { drone: d.drone + 1 });
            }
            *p = d.position;
        }
        let now = scenario.mid_flight(failed_so_far, positions);
        let decision = match self.decide(&now, time_s, detected, &world.lost()) {
            Ok(decision) => decision,
            Err(error) if self.holds_on(&error) => return Ok(Replanned::Hold(with_causes(&error))),
            Err(error) => return Err(error),
        };
        world.decided(&decision);
        let stages = self.command_plan(world, &now, &decision.plan)?;
        Ok(Replanned::Decision(Box::new(decision), stages))
    }

    /// Commands `plan` for `scenario` (as it is now): its one move, or the first stage of a
    /// staged plan, returning the stages still to fly.
    fn command_plan<W: World>(
        &self,
        world: &mut W,
        scenario: &Scenario,
        plan: &Plan,
    ) -> Result<VecDeque<Vec<Leg>>, MissionError> {
        match stage_legs(plan) {
            None => {
                world
                    .command(legs_of(scenario, plan), self.timing(plan))
                    .map_err(Into::into)?;
                Ok(VecDeque::new())
            }
            Some(stages) => {
                let mut stages: VecDeque<Vec<Leg>> = stages.into();
                let first = stages.pop_front().unwrap_or_default();
                let timing = Timing::for_legs(self.reference, &first);
                world.command(first, timing).map_err(Into::into)?;
                Ok(stages)
            }
        }
    }

    /// Whether `error` is one to hold on rather than end the mission with.
    fn holds_on(&self, error: &MissionError) -> bool {
        self.hold_without_plan && error.is_no_acceptable_result()
    }

    /// Tells every flying drone to hold where it is now (its leg's slot: its slot under the
    /// last plan), and records why.
    fn hold<W: World>(
        &self,
        world: &mut W,
        slots: &[usize],
        reason: &str,
        log: &mut MissionLog,
    ) -> Result<(), MissionError> {
        let legs = world
            .drones()
            .iter()
            .map(|d| Leg {
                drone: d.drone,
                slot: slots.get(d.drone).copied().unwrap_or(d.drone),
                from: d.position,
                to: d.position,
            })
            .collect();
        world
            .command(legs, Timing::new(self.reference, 0.0))
            .map_err(Into::into)?;
        world.held(reason);
        log.holds.push(Hold {
            time_s: world.now_s(),
            reason: reason.to_owned(),
        });
        Ok(())
    }

    /// Plans `scenario` at `time_s`, makes the plan safe if asked, and checks that it can be
    /// flown.
    fn decide(
        &self,
        scenario: &Scenario,
        time_s: f64,
        failed: Vec<Detection>,
        lost: &[LostVehicle],
    ) -> Result<Decision, MissionError> {
        let started = Instant::now();
        let first = failed.is_empty() && time_s <= 0.0;
        let (plan, repair) = self.plan(scenario).map_err(|source| {
            if first {
                MissionError::Plan(source)
            } else {
                MissionError::Replan { time_s, source }
            }
        })?;
        check_valid(&plan, (!first).then_some(time_s))?;
        check_clear_of_lost(&plan, scenario, lost)?;
        if let Some(staging) = &plan.staging
            && self.reference == ReferenceKind::Step
        {
            return Err(MissionError::StagedNeedsSynchronized {
                kind: staging.kind.name(),
            });
        }
        Ok(Decision {
            time_s,
            failed,
            plan,
            repair,
            planning_time_s: started.elapsed().as_secs_f64(),
        })
    }

    /// The timing of the references for `plan`: one shared profile set by its longest move.
    fn timing(&self, plan: &Plan) -> Timing {
        Timing::new(self.reference, plan.max_distance)
    }
}

/// An error unless every move of `plan` (each stage's, for a staged plan) keeps more than
/// 2 r_d plus the flight margin's cap from each vehicle of `lost` (no longer commanded, but
/// perhaps still in the air anywhere along its segment: from its last report to the end of the
/// leg it was last sent). A move that starts nearer than that must not come nearer than it
/// starts (it may move away); drones that do not move are not looked at: the plan does not
/// bring them nearer.
pub(crate) fn check_clear_of_lost(
    plan: &Plan,
    scenario: &Scenario,
    lost: &[LostVehicle],
) -> Result<(), MissionError> {
    if lost.is_empty() {
        return Ok(());
    }
    let clearance = scenario.min_separation() + regroup_plan::FLIGHT_MARGIN.cap;
    let segments: Vec<(usize, Point, Point)> = match stage_legs(plan) {
        Some(stages) => stages
            .into_iter()
            .flatten()
            .map(|l| (l.drone, l.from, l.to))
            .collect(),
        None => plan.moves.iter().map(|m| (m.drone, m.from, m.to)).collect(),
    };
    for (drone, from, to) in segments {
        if (to - from).norm() == 0.0 {
            continue;
        }
        for vehicle in lost {
            let distance = segment_segment_distance(&from, &to, &vehicle.from, &vehicle.to);
            let at_start = point_segment_distance(&from, &vehicle.from, &vehicle.to);
            // A move that starts clear must stay clear; one that starts nearer must not come
            // nearer (moving away, it keeps its start's distance at its first instant).
            let too_near = if at_start > clearance {
                distance <= clearance
            } else {
                distance < at_start
            };
            if too_near {
                let p = vehicle.from;
                return Err(MissionError::NearLostVehicle {
                    planner: plan.planner.name(),
                    drone: drone + 1,
                    lost: vehicle.drone + 1,
                    position: format!("({:.2}, {:.2}, {:.2}) m", p.x, p.y, p.z),
                    why: vehicle.why,
                    distance,
                    clearance,
                });
            }
        }
    }
    Ok(())
}

/// An error unless `plan` passed the shared validity check (`time_s`: when a replan was made).
pub(crate) fn check_valid(plan: &Plan, time_s: Option<f64>) -> Result<(), MissionError> {
    if plan.valid() {
        Ok(())
    } else {
        Err(MissionError::InvalidPlan {
            planner: plan.planner,
            time_s,
            problems: plan.problems.join("; "),
        })
    }
}

/// Records each drone's slot under `plan`.
fn note_slots(slots: &mut [usize], plan: &Plan) {
    for t in &plan.assignment {
        if let Some(s) = slots.get_mut(t.drone) {
            *s = t.slot;
        }
    }
}

/// An error's message with its causes' (`replanning after the failure at t = 2 s failed: no plan
/// passed ...`): a hold's reason says why, not only what failed.
fn with_causes(error: &MissionError) -> String {
    let mut text = error.to_string();
    let mut source = std::error::Error::source(error);
    while let Some(cause) = source {
        text.push_str(": ");
        text.push_str(&cause.to_string());
        source = cause.source();
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A line of four slots 3 m apart at 10 m, drone 2 failed:
    /// capt sends drone 3 from (6, 0) to slot 2 at (3, 0) and drone 4 from (9, 0) to (6, 0).
    fn line_plan() -> (Scenario, Plan) {
        let slots = (0..4).map(|k| vec![3.0 * k as f64, 0.0, 10.0]).collect();
        let spec = regroup_core::ScenarioSpec::from_slots(slots, vec![2], None);
        let scenario = Scenario::from_spec(spec, "test", "line").unwrap();
        let plan = regroup_plan::PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        let moved: Vec<(usize, f64)> = plan.moves.iter().map(|m| (m.drone, m.to.x)).collect();
        assert_eq!(
            moved,
            vec![(2, 3.0), (3, 6.0)],
            "the plan the cases below assume"
        );
        (scenario, plan)
    }

    fn at(x: f64, y: f64) -> LostVehicle {
        LostVehicle {
            drone: 1,
            from: Point::new(x, y, 10.0),
            to: Point::new(x, y, 10.0),
            why: "declared failed",
        }
    }

    /// The clearance is 2 r_d + 0.25 m = 1.25 m (r_d 0.5 m); each case's distance by hand.
    #[test]
    fn plans_keep_clear_of_lost_vehicles_and_may_move_away_from_them() {
        let (scenario, plan) = line_plan();
        let check = |lost: &[LostVehicle]| check_clear_of_lost(&plan, &scenario, lost);
        assert!(check(&[]).is_ok());
        // Hovering on slot 2, where drone 3 goes: 0 m.
        let Err(MissionError::NearLostVehicle {
            drone,
            lost,
            distance,
            ..
        }) = check(&[at(3.0, 0.0)])
        else {
            panic!("not refused")
        };
        assert_eq!((drone, lost), (3, 2));
        assert!(distance.abs() < 1e-12);
        // 1.3 m beside drone 4's path (x from 9 to 6 at y = 0): clear; 1.2 m: not.
        assert!(check(&[at(7.5, 1.3)]).is_ok());
        assert!(check(&[at(7.5, 1.2)]).is_err());
        // Nearer than 1.25 m at drone 4's start (1.0 m behind it at x = 10), moving away: allowed;
        // 1.03 m from its start at (8.5, 0.9) but 0.9 m from its path: refused.
        assert!(check(&[at(10.0, 0.0)]).is_ok());
        assert!(check(&[at(8.5, 0.9)]).is_err());
        // A vehicle whose reports stopped far away, but sent along a leg that ends 1 m beside
        // drone 3's path (x from 6 to 3): the segment counts, not only its last report.
        let flown_on = LostVehicle {
            to: Point::new(4.5, 1.0, 10.0),
            ..at(4.5, 40.0)
        };
        assert!(check(&[at(4.5, 40.0)]).is_ok());
        assert!(check(&[flown_on]).is_err());
    }

    /// A min-energy planner built for the step plans for the supervisor's reference: under the
    /// synchronized one its plan says the duration it was made for (the least longest move's,
    /// 1.875 D_M / max_speed), and its D_M is min-max's; a struct literal that changes the
    /// reference after `new` is followed too.
    #[test]
    fn min_energy_plans_for_the_supervisors_reference() {
        let scenario = regroup_core::load("paper-s5-c1").unwrap();
        let reference = ReferenceKind::Synchronized { max_speed: 2.0 };
        let min_energy = regroup_plan::PlannerKind::MinEnergy.with_defaults();
        let duration_of = |supervisor: &Supervisor| {
            let (plan, _) = supervisor.plan(&scenario).unwrap();
            (plan.energy().unwrap().duration_s, plan.max_distance)
        };
        let min_max = regroup_plan::PlannerKind::MinMax
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        let (duration, longest) = duration_of(&Supervisor::new(min_energy.clone(), reference));
        assert!((longest - min_max.max_distance).abs() < 1e-12);
        let expected = regroup_sim::reference::MIN_JERK_PEAK_RATE * min_max.max_distance / 2.0;
        assert!((duration.unwrap() - expected).abs() < 1e-12, "{duration:?}");
        let step = Supervisor::new(min_energy.clone(), ReferenceKind::Step);
        assert_eq!(duration_of(&step).0, None);
        let changed = Supervisor {
            reference,
            ..Supervisor::new(min_energy, ReferenceKind::Step)
        };
        assert!(duration_of(&changed).0.is_some());
    }
}
