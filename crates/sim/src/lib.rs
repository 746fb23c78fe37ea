//! Simulation for regroup: the paper's quadcopter (Eqs. 4-8, Table 1), its LQR with integral
//! action (Eq. 9, the appendix's weights) designed by regroup's own Riccati solver, and the
//! swarm run that flies a [`Plan`](regroup_plan::Plan) and leaves a [`Trace`].
//!
//! ```
//! use regroup_plan::{FillPolicy, Planner, PlannerKind};
//! use regroup_sim::{SimParams, simulate};
//!
//! let scenario = regroup_core::load("paper-s1-c1")?;
//! let plan = PlannerKind::Doa.with_defaults().plan(&scenario, FillPolicy::First)?;
//! let trace = simulate(&scenario, &plan, &SimParams::default())?;
//! assert!(trace.settled);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod care;
pub mod control;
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
pub use swarm::{Replanner, SimError, SimParams, fly, fly_with_progress, simulate, simulate_with};
pub use trace::{DroneTrace, Leg, Phase, Trace};
