//! The messages the bridge reads and sends, and the frame they are in.
//!
//! Frame: scenario coordinates map as north = x, east = y, down = -z. Without a scenario
//! origin, every vehicle reports `LOCAL_POSITION_NED` in one shared local frame (north, east,
//! down, metres) and gets `SET_POSITION_TARGET_LOCAL_NED`. With `[vehicles] origin = [lat, lon,
//! alt]`, vehicles report `GLOBAL_POSITION_INT` (each may have a local frame of its own) and get
//! `SET_POSITION_TARGET_GLOBAL_INT`; the scenario's frame is then the local tangent plane at the
//! origin, by the equirectangular approximation on the WGS-84 equatorial radius ([`Geodetic`]:
//! within 0.1 m of the exact local frame up to 1 km from the origin).

use mavlink::dialects::common::{
    HEARTBEAT_DATA, MavAutopilot, MavFrame, MavMessage, MavModeFlag, MavState, MavType,
    PositionTargetTypemask, SET_POSITION_TARGET_GLOBAL_INT_DATA,
    SET_POSITION_TARGET_LOCAL_NED_DATA,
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

/// WGS-84's equatorial radius, m.
const EARTH_RADIUS_M: f64 = 6_378_137.0;

/// The scenario's frame on the Earth: a local tangent plane at `origin` (x north, y east, z up,
/// metres), by the equirectangular approximation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geodetic {
    /// Latitude, degrees.
    pub latitude: f64,
    /// Longitude, degrees.
    pub longitude: f64,
    /// Altitude above mean sea level, m.
    pub altitude: f64,
}

impl Geodetic {
    /// The frame at `[latitude, longitude, altitude]`.
    pub fn at(origin: [f64; 3]) -> Geodetic {
        Geodetic {
            latitude: origin[0],
            longitude: origin[1],
            altitude: origin[2],
        }
    }

    /// Metres per degree of latitude and of longitude here.
    fn metres_per_degree(&self) -> (f64, f64) {
        let north = EARTH_RADIUS_M * std::f64::consts::PI / 180.0;
        (north, north * self.latitude.to_radians().cos())
    }

    /// `GLOBAL_POSITION_INT`'s latitude and longitude (degrees x 1e7) and altitude (mm above
    /// mean sea level) as a scenario point.
    pub fn to_local(&self, lat_e7: i32, lon_e7: i32, alt_mm: i32) -> Point {
        let (north, east) = self.metres_per_degree();
        let mut dlon = f64::from(lon_e7) * 1e-7 - self.longitude;
        // Across the antimeridian, the short way round.
        if dlon > 180.0 {
            dlon -= 360.0;
        } else if dlon < -180.0 {
            dlon += 360.0;
        }
        Point::new(
            (f64::from(lat_e7) * 1e-7 - self.latitude) * north,
            dlon * east,
            f64::from(alt_mm) * 1e-3 - self.altitude,
        )
    }

    /// A scenario point as latitude and longitude (degrees x 1e7, rounded) and altitude (m above
    /// mean sea level).
    pub fn to_global(&self, p: &Point) -> (i32, i32, f32) {
        let (north, east) = self.metres_per_degree();
        let mut lon = self.longitude + p.y / east;
        if lon > 180.0 {
            lon -= 360.0;
        } else if lon < -180.0 {
            lon += 360.0;
        }
        (
            ((self.latitude + p.x / north) * 1e7).round() as i32,
            (lon * 1e7).round() as i32,
            (self.altitude + p.z) as f32,
        )
    }
}

/// What a vehicle's message tells the bridge.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Report {
    /// The autopilot's heartbeat; `failed`: its status is CRITICAL, EMERGENCY or
    /// FLIGHT_TERMINATION.
    Heartbeat {
        /// Whether the status declares the vehicle failed.
        failed: bool,
        /// Whether its base mode says it is armed (`MAV_MODE_FLAG_SAFETY_ARMED`).
        armed: bool,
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

/// What `message` reports: positions from `LOCAL_POSITION_NED` without a `geodetic` frame, from
/// `GLOBAL_POSITION_INT` with one (the other kind is then ignored, so that two frames never mix).
pub fn report_of(message: &MavMessage, geodetic: Option<&Geodetic>) -> Report {
    match message {
        MavMessage::GLOBAL_POSITION_INT(p) => match geodetic {
            Some(g) => Report::Position {
                position: g.to_local(p.lat, p.lon, p.alt),
                // cm/s, north, east, down.
                velocity: Point::new(
                    f64::from(p.vx) * 0.01,
                    f64::from(p.vy) * 0.01,
                    -f64::from(p.vz) * 0.01,
                ),
            },
            None => Report::Other,
        },
        MavMessage::LOCAL_POSITION_NED(_) if geodetic.is_some() => Report::Other,
        MavMessage::HEARTBEAT(h) if h.autopilot != MavAutopilot::MAV_AUTOPILOT_INVALID => {
            Report::Heartbeat {
                failed: matches!(
                    h.system_status,
                    MavState::MAV_STATE_CRITICAL
                        | MavState::MAV_STATE_EMERGENCY
                        | MavState::MAV_STATE_FLIGHT_TERMINATION
                ),
                armed: h
                    .base_mode
                    .contains(mavlink::dialects::common::MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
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
/// A `SET_POSITION_TARGET_GLOBAL_INT` (`MAV_FRAME_GLOBAL_INT`: altitude above mean sea level)
/// for vehicle `target_system`: be at `position` moving at `velocity` (scenario coordinates in
/// the frame of `geodetic`, m and m/s).
pub fn global_setpoint(
    geodetic: &Geodetic,
    target_system: u8,
    time_boot_ms: u32,
    position: &Point,
    velocity: &Point,
) -> MavMessage {
    let (lat_int, lon_int, alt) = geodetic.to_global(position);
    let [vx, vy, vz] = to_ned(velocity);
    MavMessage::SET_POSITION_TARGET_GLOBAL_INT(SET_POSITION_TARGET_GLOBAL_INT_DATA {
        time_boot_ms,
        lat_int,
        lon_int,
        alt,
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
        // MAVLink superseded GLOBAL_INT by GLOBAL (same meaning: altitude above mean sea level)
        // in 2024; the old value is the one every PX4 and ArduPilot release accepts here.
        #[allow(deprecated)]
        coordinate_frame: MavFrame::MAV_FRAME_GLOBAL_INT,
    })
}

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
            report_of(&hb(px4, MavState::MAV_STATE_ACTIVE), None),
            Report::Heartbeat {
                failed: false,
                armed: false
            }
        );
        // Armed: the base mode's safety-armed bit, whatever else it says.
        let armed = MavMessage::HEARTBEAT(HEARTBEAT_DATA {
            custom_mode: 6 << 16,
            mavtype: MavType::MAV_TYPE_QUADROTOR,
            autopilot: px4,
            base_mode: MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED
                | MavModeFlag::MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            system_status: MavState::MAV_STATE_ACTIVE,
            mavlink_version: 3,
        });
        assert_eq!(
            report_of(&armed, None),
            Report::Heartbeat {
                failed: false,
                armed: true
            }
        );
        for status in [
            MavState::MAV_STATE_CRITICAL,
            MavState::MAV_STATE_EMERGENCY,
            MavState::MAV_STATE_FLIGHT_TERMINATION,
        ] {
            assert_eq!(
                report_of(&hb(px4, status), None),
                Report::Heartbeat {
                    failed: true,
                    armed: false
                }
            );
        }
        assert_eq!(
            report_of(
                &hb(
                    MavAutopilot::MAV_AUTOPILOT_INVALID,
                    MavState::MAV_STATE_ACTIVE
                ),
                None
            ),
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
            report_of(&position(-10.0), None),
            Report::Position {
                position: Point::new(1.0, 2.0, 10.0),
                velocity: Point::new(0.0, 0.0, 1.0)
            }
        );
        assert_eq!(report_of(&position(f32::NAN), None), Report::NotFinite);
        assert_eq!(report_of(&bridge_heartbeat(), None), Report::Other);
    }

    #[test]
    fn global_positions_map_to_the_origin_s_tangent_plane_and_back() {
        let g = Geodetic::at([47.397742, 8.545594, 488.0]);
        // 1e-5 degree of latitude is 1.1132 m on the equatorial radius.
        let p = g.to_local(473_977_420 + 100, 85_455_940, 498_000);
        assert!((p.x - 1.113_195).abs() < 1e-5, "{p:?}");
        assert!(p.y.abs() < 1e-9 && (p.z - 10.0).abs() < 1e-9);
        // East shrinks with the cosine of the latitude.
        let q = g.to_local(473_977_420, 85_455_940 + 100, 488_000);
        assert!((q.y - 1.113_195 * 47.397742f64.to_radians().cos()).abs() < 1e-5);
        // Round trip to a centimetre over 1 km (1e-7 degree is 1.1 cm).
        for target in [Point::new(1000.0, -700.0, 25.0), Point::new(-3.0, 4.0, 0.5)] {
            let (lat, lon, alt) = g.to_global(&target);
            let back = g.to_local(lat, lon, (f64::from(alt) * 1000.0).round() as i32);
            assert!((back - target).norm() < 0.015, "{target:?} -> {back:?}");
        }
        // Across the antimeridian the short way round.
        let w = Geodetic::at([0.0, 179.99999, 0.0]);
        let east = w.to_local(0, -1_799_999_990, 0);
        // 179.99999 to 180 is 1e-5 degree, on to -179.999999 another 1e-6: 11e-6 degree east.
        assert!((east.y - 11.0 * 0.111_319_5).abs() < 1e-4, "{east:?}");
    }

    #[test]
    fn with_an_origin_only_global_positions_count_and_setpoints_are_global() {
        use mavlink::dialects::common::GLOBAL_POSITION_INT_DATA;
        let g = Geodetic::at([10.0, 20.0, 100.0]);
        let global = MavMessage::GLOBAL_POSITION_INT(GLOBAL_POSITION_INT_DATA {
            time_boot_ms: 0,
            lat: 100_000_000,
            lon: 200_000_000,
            alt: 112_000,
            relative_alt: 0,
            vx: 100,
            vy: -50,
            vz: -20,
            hdg: 0,
        });
        let Report::Position { position, velocity } = report_of(&global, Some(&g)) else {
            panic!("a position")
        };
        assert!((position - Point::new(0.0, 0.0, 12.0)).norm() < 1e-9);
        assert!((velocity - Point::new(1.0, -0.5, 0.2)).norm() < 1e-9);
        assert_eq!(report_of(&global, None), Report::Other);
        let local =
            MavMessage::LOCAL_POSITION_NED(mavlink::dialects::common::LOCAL_POSITION_NED_DATA {
                time_boot_ms: 0,
                x: 1.0,
                y: 2.0,
                z: -3.0,
                vx: 0.0,
                vy: 0.0,
                vz: 0.0,
            });
        assert_eq!(
            report_of(&local, Some(&g)),
            Report::Other,
            "frames never mix"
        );
        let MavMessage::SET_POSITION_TARGET_GLOBAL_INT(d) =
            global_setpoint(&g, 4, 0, &Point::new(0.0, 0.0, 12.0), &Point::zeros())
        else {
            panic!("a global setpoint")
        };
        assert_eq!((d.lat_int, d.lon_int), (100_000_000, 200_000_000));
        assert_eq!(d.alt, 112.0);
        #[allow(deprecated)]
        let frame = MavFrame::MAV_FRAME_GLOBAL_INT;
        assert_eq!(d.coordinate_frame, frame);
        assert_eq!((d.target_system, d.target_component), (4, 1));
    }
}
