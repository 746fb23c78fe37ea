//! The core of regroup: geometry, formations, scenarios and their files.
//!
//! A [`Formation`] is an ordered set of slots; a [`Scenario`] is a formation, the drones that
//! failed in it, where the survivors are and the safety radius r_d. Scenarios are read from TOML
//! or JSON files ([`spec`]) or taken from the paper's twelve built-in cases ([`builtin`]), and
//! validated once, so that the planners and the simulator downstream can rely on them. Errors
//! ([`ScenarioError`]) name the file, the key and the reason.
//!
//! [`geometry`] has the distances the planners and metrics share: point to segment, segment to
//! segment, and the exact closest approach of two linear motions (D_C for synchronized straight
//! moves).
//!
//! ```
//! use regroup_core::{Format, Scenario, ScenarioSpec};
//!
//! let text = r#"
//! [formation]
//! slots = [[0, 0], [2, -2], [2, 2], [4, -4], [4, 4]]
//! [failure]
//! failed = [1, 5]
//! "#;
//! let spec = ScenarioSpec::parse(text, Format::Toml, "example.toml")?;
//! let scenario = Scenario::from_spec(spec, "example.toml", "example")?;
//! assert_eq!(scenario.survivors(), vec![1, 2, 3]); // drones 2, 3 and 4, 0-based
//! assert_eq!(scenario.slots_to_fill(), 3);
//!
//! let paper = regroup_core::load("paper-s5-c2")?;
//! assert_eq!(paper.survivor_count(), 4);
//! # Ok::<(), regroup_core::ScenarioError>(())
//! ```

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod builtin;
pub mod error;
pub mod finite;
pub mod generate;
pub mod geometry;
mod load;
pub mod pending;
pub mod scenario;
pub mod spatial;
pub mod spec;

pub use builtin::{BUILTINS, Builtin, builtins, find_builtin};
pub use error::{Location, ScenarioError};
pub use finite::{NonFinite, check_finite};
pub use geometry::Point;
pub use load::{STDIN, load, load_file, load_text};
pub use scenario::{FailureEvent, Formation, MAX_COORDINATE_M, Scenario, number, shown};
pub use spec::{Format, ScenarioSpec};
