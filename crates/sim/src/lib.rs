//! Simulation for regroup: the paper's quadcopter (Eqs. 4-8, Table 1), its LQR with integral
//! action (Eq. 9, the appendix's weights) designed by regroup's own Riccati solver, and the
//! swarm run that flies every drone along its [`Leg`] (from where it hovers to a slot) and
//! leaves a [`Trace`]. It knows nothing of planners or failures: [`simulate`] flies one set of
//! legs until the swarm settles, and [`Flight`] is the stage a mission steps (run to a time,
//! look, remove drones, retarget the rest).
//!
//! ```
//! use regroup_core::Point;
//! use regroup_sim::{Leg, SimParams, simulate};
//!
//! // One drone, 2 m east, the paper's step reference.
//! let leg = Leg {
//!     drone: 0,
//!     slot: 0,
//!     from: Point::new(0.0, 0.0, 10.0),
//!     to: Point::new(2.0, 0.0, 10.0),
//! };
//! let trace = simulate(&[leg], &SimParams::default())?;
//! assert!(trace.settled);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod care;
pub mod control;
pub mod energy;
pub mod fast_trig;
pub mod lanes;
pub mod model;
pub mod params;
pub mod reference;
pub mod swarm;
pub mod trace;

pub use care::{CareError, CareSolution, solve_care};
pub use control::Controller;
pub use params::{LqrWeights, QuadParams};
pub use reference::{ReferenceKind, Timing};
pub use swarm::{
    DroneSnapshot, Flight, FlightStatus, SimError, SimParams, request_stop, simulate, simulate_with,
};
pub use trace::{DroneTrace, Leg, Phase, Trace};
