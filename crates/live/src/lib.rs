//! The live world of regroup: vehicles flown over MAVLink.
//!
//! `regroup live` runs the mission's loop ([`regroup_mission::Supervisor`]) in a
//! [`LiveWorld`]: the scenario's vehicles, heard and commanded over MAVLink 2 on UDP (MAVLink 1
//! accepted on input). The bridge listens on one or more `udpin` addresses, learns each
//! vehicle's address from its first good frame, detects failures ([`fleet`]: a lost heartbeat,
//! a critical status, lost positions), and streams `SET_POSITION_TARGET_LOCAL_NED` setpoints to
//! the survivors along the supervisor's certified plan. Every event goes to a JSON-lines log.
//!
//! What it never does: send anything to an address that has sent no good frame of a scenario
//! vehicle, command a system id two addresses claim, or arm, take off, land or change modes.
//! Setting the vehicles up for offboard/guided position control is the operator's (docs/LIVE.md).

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod bridge;
pub mod fleet;
pub mod frame;
pub mod messages;

pub use bridge::{
    LiveError, LiveParams, LiveWorld, LostVehicles, Status, Traffic, observed_positions,
    parse_connect,
};
