//! The messages the bridge reads and sends, and the frame they are in.
//!
//! Frame: every vehicle reports `LOCAL_POSITION_NED` in one shared local frame (north, east,
//! down, metres), and scenario coordinates map as north = x, east = y, down = -z, so a
//! scenario's altitude z is height above the frame's origin.

use mavlink::dialects::common::{
    HEARTBEAT_DATA, MavAutopilot, MavFrame, MavMessage, MavModeFlag, MavState, MavType,
    PositionTargetTypemask, SET_POSITION_TARGET_LOCAL_NED_DATA,
};
use regroup_core::Point;

/// The bridge's own MAVLink system id (255: a ground station's, by convention).
pub const BRIDGE_SYSTEM_ID: u8 = 255;
/// The bridge's component id (MAV_COMP_ID_MISSIONPLANNER).
pub const BRIDGE_COMPONENT_ID: u8 = 190;
/// The component setpoints are addressed to: the autopilot (MAV_COMP_ID_AUTOPILOT1).
pub const AUTOPILOT_COMPONENT_ID: u8 = 1;

/// A scenario point (x, y, z up) in the shared local NED frame.
pub fn to_ned(p: &Point) -> [f32; 3] {
    [p.x as f32, p.y as f32, (-p.z) as f32]
}

/// A local NED point in scenario coordinates.
pub fn from_ned(north: f32, east: f32, down: f32) -> Point {
    Point::new(f64::from(north), f64::from(east), -f64::from(down))
}

/// What a vehicle's message tells the bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Report {
    /// The autopilot's heartbeat; `failed`: its status is CRITICAL, EMERGENCY or
    /// FLIGHT_TERMINATION.
    Heartbeat {
        /// Whether the status declares the vehicle failed.
        failed: bool,
    },
    /// Where the vehicle is, scenario coordinates, m and m/s.
    Position {
        /// Position, m.
        position: Point,
        /// Velocity, m/s.
        velocity: Point,
    },
    /// A position with a NaN or infinite coordinate (ignored, counted).
    NotFinite,
    /// Anything else (ignored): other messages, and heartbeats of components that are not an
    /// autopilot (cameras and companion computers send `MAV_AUTOPILOT_INVALID`).
    Other,
}

/// What `message` reports.
pub fn report_of(message: &MavMessage) -> Report {
    match message {
        MavMessage::HEARTBEAT(h) if h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID => {
            Report::Heartbeat {
                failed: matches!(
                    h.system_status,
                    MavState::MAV_STATE_CRITICAL
                        | MavState::MAV_STATE_EMERGENCY
                        | MavState::MAV_STATE_FLIGHT_TERMINATION
                ),
            }
        }
        MavMessage::LOCAL_POSITION_NED(p) => {
            let all = [p.x, p.y, p.z, p.vx, p.vy, p.vz];
            if all.iter().all(|v| v.is_finite()) {
                Report::Position {
                    position: from_ned(p.x, p.y, p.z),
                    velocity: from_ned(p.vx, p.vy, p.vz),
                }
            } else {
                Report::NotFinite
            }
        }
        _ => Report::Other,
    }
}

/// The bridge's heartbeat (a ground station's: MAV_TYPE_GCS, no autopilot).
pub fn bridge_heartbeat() -> MavMessage {
    MavMessage::HEARTBEAT(HEARTBEAT_DATA {
        custom_mode: 0,
        mavtype: MavType::MAV_TYPE_GCS,
        autopilot: MavAutopilot::MAV_AUTOPILOT_INVALID,
        base_mode: MavModeFlag::empty(),
        system_status: MavState::MAV_STATE_ACTIVE,
        mavlink_version: 3,
    })
}

/// The setpoint type mask: position and velocity used; acceleration, yaw and yaw rate ignored.
pub fn setpoint_type_mask() -> PositionTargetTypemask {
    PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AX_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AY_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_AZ_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_IGNORE
        | PositionTargetTypemask::POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
}

/// A `SET_POSITION_TARGET_LOCAL_NED` for vehicle `target_system`: be at `position` moving at
/// `velocity` (scenario coordinates, m and m/s); `time_boot_ms`: ms since the bridge started.
pub fn setpoint(
    target_system: u8,
    time_boot_ms: u32,
    position: &Point,
    velocity: &Point,
) -> MavMessage {
    let [x, y, z] = to_ned(position);
    let [vx, vy, vz] = to_ned(velocity);
    MavMessage::SET_POSITION_TARGET_LOCAL_NED(SET_POSITION_TARGET_LOCAL_NED_DATA {
        time_boot_ms,
        x,
        y,
        z,
        vx,
        vy,
        vz,
        afx: 0.0,
        afy: 0.0,
        afz: 0.0,
        yaw: 0.0,
        yaw_rate: 0.0,
        type_mask: setpoint_type_mask(),
        target_system,
        target_component: AUTOPILOT_COMPONENT_ID,
        coordinate_frame: MavFrame::MAV_FRAME_LOCAL_NED,
    })
}

// Exact comparisons: the values are small binary fractions, which the mapping (a cast and a
// negation) carries without rounding.
#[cfg(test)]
#[allow(clippy::float_cmp)]
mod tests {
    use super::*;
    use mavlink::dialects::common::LOCAL_POSITION_NED_DATA;

    #[test]
    fn scenario_coordinates_map_to_ned_and_back() {
        let p = Point::new(3.0, -4.0, 12.5);
        assert_eq!(to_ned(&p), [3.0, -4.0, -12.5]);
        assert_eq!(from_ned(3.0, -4.0, -12.5), p);
    }

    #[test]
    fn a_setpoint_is_in_the_local_ned_frame_addressed_to_the_autopilot() {
        let sp = setpoint(
            7,
            1500,
            &Point::new(1.0, 2.0, 10.0),
            &Point::new(0.5, 0.0, 1.0),
        );
        let MavMessage::SET_POSITION_TARGET_LOCAL_NED(d) = sp else {
            panic!("not a setpoint")
        };
        assert_eq!((d.target_system, d.target_component), (7, 1));
        assert_eq!(d.coordinate_frame, MavFrame::MAV_FRAME_LOCAL_NED);
        assert_eq!((d.x, d.y, d.z), (1.0, 2.0, -10.0));
        assert_eq!((d.vx, d.vy, d.vz), (0.5, 0.0, -1.0));
        assert_eq!(d.time_boot_ms, 1500);
        // 64 + 128 + 256 (acceleration) + 1024 + 2048 (yaw, yaw rate): the bits MAVLink defines.
        assert_eq!(d.type_mask.bits(), 3520);
    }

    #[test]
    fn reports_read_status_autopilot_and_finite_positions() {
        let hb = |autopilot, status| {
            MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 0,
                mavtype: MavType::MAV_TYPE_QUADROTOR,
                autopilot,
                base_mode: MavModeFlag::empty(),
                system_status: status,
                mavlink_version: 3,
            })
        };
        let px4 = MavAutopilot::MAV_AUTOPILOT_PX4;
        assert_eq!(
            report_of(&hb(px4, MavState::MAV_STATE_ACTIVE)),
            Report::Heartbeat { failed: false }
        );
        for status in [
            MavState::MAV_STATE_CRITICAL,
            MavState::MAV_STATE_EMERGENCY,
            MavState::MAV_STATE_FLIGHT_TERMINATION,
        ] {
            assert_eq!(
                report_of(&hb(px4, status)),
                Report::Heartbeat { failed: true }
            );
        }
        assert_eq!(
            report_of(&hb(
                MavAutopilot::MAV_AUTOPILOT_INVALID,
                MavState::MAV_STATE_ACTIVE
            )),
            Report::Other
        );
        let position = |z: f32| {
            MavMessage::LOCAL_POSITION_NED(LOCAL_POSITION_NED_DATA {
                time_boot_ms: 0,
                x: 1.0,
                y: 2.0,
                z,
                vx: 0.0,
                vy: 0.0,
                vz: -1.0,
            })
        };
        assert_eq!(
            report_of(&position(-10.0)),
            Report::Position {
                position: Point::new(1.0, 2.0, 10.0),
                velocity: Point::new(0.0, 0.0, 1.0)
            }
        );
        assert_eq!(report_of(&position(f32::NAN)), Report::NotFinite);
        assert_eq!(report_of(&bridge_heartbeat()), Report::Other);
    }
}
