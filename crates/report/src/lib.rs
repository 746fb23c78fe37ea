//! The paper study and its report.
//!
//! [`study::run`] plans every built-in case with every planner, flies each plan through the
//! nonlinear model with the LQR-I (the paper's step reference), measures it, finds TPS's lambda
//! limit (Table 7), and sets everything beside the paper's published numbers
//! ([`paper_data`]). [`write::write_report`] turns that into a folder: `index.html` (one
//! self-contained page with the tables and inline SVG figures), `results.json`, one CSV per table
//! and `figures/*.svg`. [`summary`] computes the headline counts and the findings where this
//! reading differs from the paper.

#![deny(missing_docs)]
#![forbid(unsafe_code)]

pub mod figures;
pub mod paper_data;
pub mod player;
pub mod study;
pub mod summary;
pub mod write;

pub use study::{Study, StudyError, StudyOptions, run};
pub use summary::{Finding, Summary};
pub use write::{ReportError, write_report};
