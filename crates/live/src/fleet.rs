//! The vehicles as the bridge knows them, and the failure detector.
//!
//! Pure bookkeeping, with time passed in (seconds since the bridge started), so that every
//! rule is tested without sockets or clocks.
//!
//! Rules:
//! - Drone k (0-based) is the vehicle with system id `system_ids[k]` (k + 1 unless the
//!   scenario's `[vehicles]` table says otherwise). Frames from other system ids are counted
//!   and ignored, and their senders get nothing.
//! - A vehicle's address is the first address its autopilot's heartbeat or position came from;
//!   every message to it goes there. Other frames of its system id (a companion computer's or a
//!   camera's heartbeat, which say `MAV_AUTOPILOT_INVALID`, other messages) are not looked at.
//! - A second address sending its autopilot's frames of a known system id is a rival claim: its frames are
//!   ignored, and the vehicle is not commanded while the rival has been heard within the
//!   heartbeat timeout. The claim is resolved when the rival has been silent that long; the
//!   first address keeps the id (if it is the first address that falls silent, the vehicle is
//!   declared failed as any silent vehicle is, and the rival never inherits it).
//! - A flying vehicle has failed when nothing of it (heartbeat or position) has been heard for
//!   longer than the timeout (its link is lost), when its heartbeat's status is CRITICAL,
//!   EMERGENCY or FLIGHT_TERMINATION, or when it has sent no (finite) position for longer than
//!   the timeout. A lost heartbeat alone is not a failure while its positions keep coming
//!   (at the usual 1 Hz one lost heartbeat leaves a 2 s gap), up to [`HEARTBEAT_LIMIT_FACTOR`]
//!   times the timeout (and at least [`HEARTBEAT_LIMIT_MIN_S`]): past that its status, which
//!   only the heartbeat carries, is no longer known, and it has failed.

use std::net::SocketAddr;

use regroup_core::Point;
use regroup_mission::{Detection, FailureCause};

use crate::messages::Report;

/// Without a heartbeat for this many times the timeout a vehicle has failed, whatever its
/// positions say (see the module's rules).
pub const HEARTBEAT_LIMIT_FACTOR: f64 = 3.0;

/// ... and for at least this long, s.
pub const HEARTBEAT_LIMIT_MIN_S: f64 = 5.0;

/// Where a vehicle's frames come from: which of the bridge's sockets, and the sender's address.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Endpoint {
    /// The index of the bridge's socket (in `--connect` order).
    pub link: usize,
    /// The sender's address.
    pub address: SocketAddr,
}

/// One vehicle of the scenario.
#[derive(Debug, Clone)]
pub struct Vehicle {
    /// Its MAVLink system id.
    pub system_id: u8,
    /// Whether it is flying: not failed in the scenario, not removed by the mission.
    pub flying: bool,
    /// Whether the detector has declared it failed (it stays flying, as far as the mission is
    /// concerned, until the mission removes it; it is not commanded from then on).
    pub declared: bool,
    /// Where its frames come from, once seen.
    pub endpoint: Option<Endpoint>,
    /// When its autopilot's heartbeat was last heard, s.
    pub last_heartbeat_s: Option<f64>,
    /// When it last sent a finite position, s.
    pub last_position_s: Option<f64>,
    /// Its last position and velocity (scenario coordinates).
    pub state: Option<(Point, Point)>,
    /// Its last heartbeat declared it failed.
    pub status_failed: bool,
    /// A rival address claiming its system id, and when it was last heard, s.
    pub rival: Option<(Endpoint, f64)>,
    /// Whether it has reported a position since it stopped being commanded (declared failed,
    /// or failed in the scenario): noted once.
    pub heard_while_lost: bool,
    /// Whether its last heartbeat said it is armed.
    pub armed: Option<bool>,
    /// How many of its positions were not finite (NaN or infinite: ignored).
    pub not_finite_positions: u64,
}

impl Vehicle {
    /// Why it is not commanded, if it is not: `declared failed` or `failed in the scenario`.
    pub fn lost_because(&self) -> Option<&'static str> {
        if self.declared {
            Some("declared failed")
        } else if !self.flying {
            Some("failed in the scenario")
        } else {
            None
        }
    }
}

/// Something the log should say about the fleet.
#[derive(Debug, Clone, PartialEq)]
pub enum FleetNote {
    /// A scenario vehicle's first good frame.
    Seen {
        /// The drone.
        drone: usize,
        /// Its address.
        endpoint: Endpoint,
    },
    /// A second address claims a known system id.
    IdConflict {
        /// The drone.
        drone: usize,
        /// The address that keeps the id.
        kept: Endpoint,
        /// The rival.
        rival: Endpoint,
    },
    /// The rival has been silent for the timeout: the vehicle is commanded again.
    IdConflictResolved {
        /// The drone.
        drone: usize,
    },
    /// A vehicle that is not commanded (declared failed, or failed in the scenario) reports a
    /// position: it is in the air, or was when it sent it.
    HeardWhileLost {
        /// The drone.
        drone: usize,
        /// Why it is not commanded.
        why: &'static str,
        /// The position it reported.
        position: Point,
    },
}

/// Counts of traffic the bridge ignored.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Ignored {
    /// Good frames from system ids that are no scenario vehicle's.
    pub other_system_ids: u64,
    /// Frames from a rival address of a known system id.
    pub rival_frames: u64,
    /// Positions with NaN or infinite coordinates.
    pub not_finite_positions: u64,
}

/// Every vehicle of a scenario, by drone.
#[derive(Debug, Clone)]
pub struct Fleet {
    timeout_s: f64,
    vehicles: Vec<Vehicle>,
    /// Drone of each system id.
    drone_of: [Option<usize>; 256],
    /// What was ignored.
    pub ignored: Ignored,
    /// The system ids heard that are no scenario vehicle's (for the error when vehicles are
    /// missing: often the scenario's ids are not the fleet's).
    other_ids: [bool; 256],
}

impl Fleet {
    /// The fleet of drones with `system_ids` (by drone, distinct), of which those with
    /// `flying[k]` false are not expected; `timeout_s`: the heartbeat and position timeout.
    pub fn new(system_ids: &[u8], flying: &[bool], timeout_s: f64) -> Fleet {
        let mut drone_of = [None; 256];
        for (drone, &id) in system_ids.iter().enumerate() {
            drone_of[usize::from(id)] = Some(drone);
        }
        let vehicles = system_ids
            .iter()
            .zip(flying)
            .map(|(&system_id, &flying)| Vehicle {
                system_id,
                flying,
                declared: false,
                endpoint: None,
                last_heartbeat_s: None,
                last_position_s: None,
                state: None,
                status_failed: false,
                rival: None,
                heard_while_lost: false,
                armed: None,
                not_finite_positions: 0,
            })
            .collect();
        Fleet {
            timeout_s,
            vehicles,
            drone_of,
            ignored: Ignored::default(),
            other_ids: [false; 256],
        }
    }

    /// The vehicles, by drone.
    pub fn vehicles(&self) -> &[Vehicle] {
        &self.vehicles
    }

    /// The system ids heard that are no scenario vehicle's, ascending.
    pub fn other_system_ids(&self) -> Vec<u8> {
        (0..=255u8)
            .filter(|&id| self.other_ids[usize::from(id)])
            .collect()
    }

    /// The drone with `system_id`, if any.
    pub fn drone_of(&self, system_id: u8) -> Option<usize> {
        self.drone_of[usize::from(system_id)]
    }

    /// A good frame from `system_id` at `endpoint`, at time `t_s`, reporting `report`.
    pub fn observe(
        &mut self,
        t_s: f64,
        endpoint: Endpoint,
        system_id: u8,
        report: Report,
        notes: &mut Vec<FleetNote>,
    ) {
        let Some(drone) = self.drone_of(system_id) else {
            self.ignored.other_system_ids += 1;
            self.other_ids[usize::from(system_id)] = true;
            return;
        };
        if report == Report::Other {
            // Not the autopilot's heartbeat or position: a companion computer or camera of the
            // same system (on a socket of its own, often), or a message the bridge does not
            // read. It neither claims the vehicle's address nor rivals it.
            return;
        }
        let vehicle = &mut self.vehicles[drone];
        match vehicle.endpoint {
            None => {
                vehicle.endpoint = Some(endpoint);
                notes.push(FleetNote::Seen { drone, endpoint });
            }
            Some(kept) if kept != endpoint => {
                if vehicle.rival.is_none() {
                    notes.push(FleetNote::IdConflict {
                        drone,
                        kept,
                        rival: endpoint,
                    });
                }
                vehicle.rival = Some((endpoint, t_s));
                self.ignored.rival_frames += 1;
                return;
            }
            Some(_) => {}
        }
        match report {
            Report::Heartbeat { failed, armed } => {
                vehicle.last_heartbeat_s = Some(t_s);
                vehicle.status_failed |= failed;
                vehicle.armed = Some(armed);
            }
            Report::Position { position, velocity } => {
                vehicle.last_position_s = Some(t_s);
                vehicle.state = Some((position, velocity));
                if let Some(why) = vehicle.lost_because()
                    && !std::mem::replace(&mut vehicle.heard_while_lost, true)
                {
                    notes.push(FleetNote::HeardWhileLost {
                        drone,
                        why,
                        position,
                    });
                }
            }
            Report::NotFinite => {
                self.ignored.not_finite_positions += 1;
                vehicle.not_finite_positions += 1;
            }
            Report::Other => {}
        }
    }

    /// The flying drones not yet heard from with both a heartbeat and a position.
    pub fn not_ready(&self) -> Vec<usize> {
        self.vehicles
            .iter()
            .enumerate()
            .filter(|(_, v)| v.flying && (v.last_heartbeat_s.is_none() || v.state.is_none()))
            .map(|(drone, _)| drone)
            .collect()
    }

    /// Flying vehicles that have failed by time `t_s` (each reported once), and resolved id
    /// conflicts.
    pub fn detect(&mut self, t_s: f64, notes: &mut Vec<FleetNote>) -> Vec<Detection> {
        let timeout = self.timeout_s;
        let stale = |last: Option<f64>| last.is_some_and(|s| t_s - s > timeout);
        let mut detected = Vec::new();
        for (drone, v) in self.vehicles.iter_mut().enumerate() {
            if let Some((_, heard)) = v.rival
                && t_s - heard > timeout
            {
                v.rival = None;
                notes.push(FleetNote::IdConflictResolved { drone });
            }
            if !v.flying || v.declared {
                continue;
            }
            // Anything of it heard: its heartbeat or its position (both from the autopilot).
            let heard = match (v.last_heartbeat_s, v.last_position_s) {
                (Some(a), Some(b)) => Some(a.max(b)),
                (a, b) => a.or(b),
            };
            let heartbeat_limit = (HEARTBEAT_LIMIT_FACTOR * timeout).max(HEARTBEAT_LIMIT_MIN_S);
            let cause = if v.status_failed {
                FailureCause::Status
            } else if stale(heard)
                || v.last_heartbeat_s
                    .is_some_and(|s| t_s - s > heartbeat_limit)
            {
                FailureCause::HeartbeatTimeout
            } else if stale(v.last_position_s) {
                FailureCause::PositionTimeout
            } else {
                continue;
            };
            v.declared = true;
            detected.push(Detection { drone, cause });
        }
        detected
    }

    /// Drones `drones` leave the swarm (the mission removed them).
    pub fn remove(&mut self, drones: &[usize]) {
        for &d in drones {
            if let Some(v) = self.vehicles.get_mut(d) {
                v.flying = false;
            }
        }
    }

    /// Where to send `drone`'s setpoints: its address, if it is flying, not declared failed and
    /// not under a rival claim.
    pub fn command_endpoint(&self, drone: usize) -> Option<Endpoint> {
        let v = self.vehicles.get(drone)?;
        (v.flying && !v.declared && v.rival.is_none())
            .then_some(v.endpoint)
            .flatten()
    }

    /// The addresses of every scenario vehicle that has sent a good frame (the bridge's
    /// heartbeat goes to these, and to nothing else).
    pub fn known_endpoints(&self) -> Vec<Endpoint> {
        let mut endpoints: Vec<Endpoint> =
            self.vehicles.iter().filter_map(|v| v.endpoint).collect();
        endpoints.sort_by_key(|e| (e.link, e.address));
        endpoints.dedup();
        endpoints
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn at(port: u16) -> Endpoint {
        Endpoint {
            link: 0,
            address: SocketAddr::from(([127, 0, 0, 1], port)),
        }
    }

    const HB: Report = Report::Heartbeat {
        failed: false,
        armed: true,
    };

    fn position() -> Report {
        Report::Position {
            position: Point::new(1.0, 2.0, 10.0),
            velocity: Point::zeros(),
        }
    }

    /// Three drones, system ids 1, 2, 3, all flying, each heard at t = 0.
    fn three() -> Fleet {
        let mut fleet = Fleet::new(&[1, 2, 3], &[true; 3], 1.5);
        let mut notes = Vec::new();
        for id in 1..=3u8 {
            fleet.observe(0.0, at(9000 + u16::from(id)), id, HB, &mut notes);
            fleet.observe(0.0, at(9000 + u16::from(id)), id, position(), &mut notes);
        }
        assert_eq!(notes.len(), 3, "each seen once");
        assert!(fleet.not_ready().is_empty());
        fleet
    }

    #[test]
    fn silence_longer_than_the_timeout_is_a_failure_reported_once() {
        let mut fleet = three();
        let mut notes = Vec::new();
        for k in 1..=14 {
            let t = f64::from(k) * 0.1;
            for id in [1, 3] {
                fleet.observe(t, at(9000 + u16::from(id)), id, HB, &mut notes);
                fleet.observe(t, at(9000 + u16::from(id)), id, position(), &mut notes);
            }
        }
        assert!(
            fleet.detect(1.5, &mut notes).is_empty(),
            "1.5 s is not > 1.5 s"
        );
        let detected = fleet.detect(1.51, &mut notes);
        assert_eq!(
            detected,
            vec![Detection {
                drone: 1,
                cause: FailureCause::HeartbeatTimeout
            }]
        );
        assert!(
            fleet.detect(5.0, &mut notes).len() == 2,
            "the others, now silent"
        );
        assert!(
            fleet.detect(6.0, &mut notes).is_empty(),
            "each reported once"
        );
        assert_eq!(fleet.command_endpoint(1), None);
    }

    /// Heartbeats lost while positions keep coming are not a failure (1 Hz heartbeats with one
    /// lost leave a 2 s gap: with a 1.5 s timeout every lost packet failed a vehicle).
    #[test]
    fn lost_heartbeats_are_no_failure_while_positions_come() {
        let mut fleet = three();
        let mut notes = Vec::new();
        // Drone 2: positions at 10 Hz, no heartbeat after t = 0; drones 1 and 3: nothing.
        for k in 1..=40 {
            fleet.observe(f64::from(k) * 0.1, at(9002), 2, position(), &mut notes);
        }
        let detected = fleet.detect(4.0, &mut notes);
        assert_eq!(
            detected.iter().map(|d| d.drone).collect::<Vec<_>>(),
            vec![0, 2],
            "the silent ones only"
        );
        assert!(
            detected
                .iter()
                .all(|d| d.cause == FailureCause::HeartbeatTimeout)
        );
        assert!(fleet.command_endpoint(1).is_some());
        // But not for ever: 5 s without a heartbeat (3 x 1.5 s, at least 5 s) is a failure.
        for k in 41..=51 {
            fleet.observe(f64::from(k) * 0.1, at(9002), 2, position(), &mut notes);
        }
        assert!(fleet.detect(5.0, &mut notes).is_empty());
        assert_eq!(
            fleet.detect(5.1, &mut notes),
            vec![Detection {
                drone: 1,
                cause: FailureCause::HeartbeatTimeout
            }]
        );
    }

    /// A companion computer of drone 2 on its own address (its heartbeat says
    /// `MAV_AUTOPILOT_INVALID`, read as `Other`) is no rival: drone 2 stays commanded.
    #[test]
    fn a_companion_computer_on_its_own_address_is_no_rival() {
        let mut fleet = three();
        let mut notes = Vec::new();
        for k in 1..=10 {
            let t = f64::from(k) * 0.1;
            fleet.observe(t, at(9100), 2, Report::Other, &mut notes);
            fleet.observe(t, at(9002), 2, HB, &mut notes);
        }
        assert!(notes.is_empty(), "{notes:?}");
        assert_eq!(fleet.command_endpoint(1), Some(at(9002)));
        assert_eq!(fleet.ignored.rival_frames, 0);
        // Its autopilot's frames from that address would be a claim.
        fleet.observe(1.1, at(9100), 2, HB, &mut notes);
        assert!(matches!(
            notes[..],
            [FleetNote::IdConflict { drone: 1, .. }]
        ));
    }

    #[test]
    fn a_critical_status_or_a_missing_position_is_a_failure() {
        let mut fleet = three();
        let mut notes = Vec::new();
        fleet.observe(
            0.5,
            at(9001),
            1,
            Report::Heartbeat {
                failed: true,
                armed: true,
            },
            &mut notes,
        );
        // Drone 3 keeps its heartbeat but sends only NaN positions.
        for k in 1..=20 {
            let t = f64::from(k) * 0.1;
            fleet.observe(t, at(9003), 3, HB, &mut notes);
            fleet.observe(t, at(9003), 3, Report::NotFinite, &mut notes);
            fleet.observe(t, at(9002), 2, HB, &mut notes);
            fleet.observe(t, at(9002), 2, position(), &mut notes);
        }
        let detected = fleet.detect(2.0, &mut notes);
        assert_eq!(
            detected,
            vec![
                Detection {
                    drone: 0,
                    cause: FailureCause::Status
                },
                Detection {
                    drone: 2,
                    cause: FailureCause::PositionTimeout
                }
            ]
        );
        assert_eq!(fleet.ignored.not_finite_positions, 20);
    }

    #[test]
    fn other_system_ids_are_ignored_and_never_addressed() {
        let mut fleet = three();
        let mut notes = Vec::new();
        fleet.observe(0.1, at(7000), 200, HB, &mut notes);
        assert!(notes.is_empty());
        assert_eq!(fleet.ignored.other_system_ids, 1);
        assert!(!fleet.known_endpoints().contains(&at(7000)));
        assert_eq!(fleet.known_endpoints().len(), 3);
        // Named for the error when vehicles are missing, each once, ascending.
        fleet.observe(0.2, at(7001), 12, HB, &mut notes);
        fleet.observe(0.3, at(7000), 200, position(), &mut notes);
        assert_eq!(fleet.other_system_ids(), vec![12, 200]);
    }

    #[test]
    fn a_rival_claim_stops_commands_until_the_rival_is_silent() {
        let mut fleet = three();
        let mut notes = Vec::new();
        assert_eq!(fleet.command_endpoint(1), Some(at(9002)));
        fleet.observe(0.2, at(7777), 2, HB, &mut notes);
        assert_eq!(
            notes,
            vec![FleetNote::IdConflict {
                drone: 1,
                kept: at(9002),
                rival: at(7777)
            }]
        );
        assert_eq!(fleet.command_endpoint(1), None, "neither is commanded");
        // The rival's frames do not count as the vehicle's: no position from it is used.
        fleet.observe(
            0.3,
            at(7777),
            2,
            Report::Position {
                position: Point::new(50.0, 50.0, 10.0),
                velocity: Point::zeros(),
            },
            &mut notes,
        );
        assert_eq!(
            fleet.vehicles()[1].state.unwrap().0,
            Point::new(1.0, 2.0, 10.0)
        );
        for k in 1..=20 {
            let t = f64::from(k) * 0.1;
            fleet.observe(t, at(9002), 2, HB, &mut notes);
            fleet.observe(t, at(9002), 2, position(), &mut notes);
        }
        notes.clear();
        fleet.detect(1.7, &mut notes);
        assert!(notes.is_empty(), "rival heard 1.4 s ago: still in conflict");
        fleet.detect(1.81, &mut notes);
        assert_eq!(notes, vec![FleetNote::IdConflictResolved { drone: 1 }]);
        assert_eq!(fleet.command_endpoint(1), Some(at(9002)));
        assert_eq!(fleet.ignored.rival_frames, 2);
    }

    #[test]
    fn vehicles_failed_in_the_scenario_are_not_waited_for_nor_detected() {
        let mut fleet = Fleet::new(&[10, 11], &[true, false], 1.0);
        let mut notes = Vec::new();
        assert_eq!(fleet.not_ready(), vec![0]);
        fleet.observe(0.0, at(1), 10, HB, &mut notes);
        assert_eq!(fleet.not_ready(), vec![0], "still no position");
        fleet.observe(0.0, at(1), 10, position(), &mut notes);
        assert!(fleet.not_ready().is_empty());
        assert_eq!(fleet.drone_of(11), Some(1));
        assert!(fleet.detect(10.0, &mut notes).len() == 1);
    }
}
