//! The planners of regroup: given a [`Scenario`], decide which surviving drone takes which slot.
//!
//! Every planner implements one small trait, [`Planner`]: it sees a [`Problem`] (survivors and
//! candidate slots) and returns a [`Solution`] (a slot per survivor). The shared
//! [`Planner::plan`] turns that into a [`Plan`] with its totals (D_T, D_M, sum of squares) and a
//! validity verdict from one check that every planner's output goes through. [`PlannerKind`]
//! names them and [`PlannerChoice`] picks one with its parameters at run time.
//!
//! | planner | objective | source | cost |
//! | --- | --- | --- | --- |
//! | `tps` | thin-plate-spline registration, lambda | the paper, Section IV.A | O(n^3) per annealing step |
//! | `doa` | least D_T by chain search | the paper, Algorithm 1 | exponential (budgeted) |
//! | `toa` | least D_M by chain search | the paper, Algorithm 2 | exponential (budgeted) |
//! | `min-total` | least D_T, exact | linear sum assignment | O(n^3) |
//! | `min-max` | least D_M, then least sum of squares | lexicographic bottleneck | O(n^3) and matchings |
//! | `capt` | least sum of squares, with a no-collision certificate | Turpin et al. 2014 | O(n^3) |
//!
//! ```
//! use regroup_plan::{FillPolicy, Planner, PlannerKind};
//!
//! let scenario = regroup_core::load("paper-s1-c2")?;
//! let plan = PlannerKind::Doa.with_defaults().plan(&scenario, FillPolicy::First)?;
//! assert!(plan.valid());
//! assert!((plan.total_distance - 6.3246).abs() < 1e-4); // the paper's Table 6
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

#![deny(missing_docs)]

pub mod capt;
pub mod certify;
pub mod chain;
pub mod error;
pub mod lsap;
pub mod matching;
pub mod min_max;
pub mod min_total;
pub mod plan;
mod price_tree;
pub mod problem;
pub mod safe;
pub mod sparse;
#[cfg(test)]
mod test_points;
pub mod tps;

use regroup_core::Scenario;

pub use capt::{Capt, CaptCertificate};
pub use certify::{FLIGHT_MARGIN, SeparationCertificate, WorstPair, certify};
pub use chain::{ChainSearch, Objective};
pub use error::PlanError;
pub use min_max::MinMax;
pub use min_total::MinTotal;
pub use plan::{Move, Plan, Solution, Target};
pub use problem::{FillPolicy, Problem};
pub use safe::{SafePlan, make_safe};
pub use tps::Tps;

/// A way of assigning survivors to slots.
///
/// Implementors write [`Planner::solve`]; the shared [`Planner::plan`] does the rest, so every
/// planner's output is measured and checked the same way.
pub trait Planner {
    /// The planner's name, as on the command line.
    fn name(&self) -> &'static str;

    /// The planner's parameters and their values, to record in the plan.
    fn parameters(&self) -> Vec<(&'static str, f64)> {
        Vec::new()
    }

    /// Whether the planner can plan for `fill`.
    fn supports(&self, fill: FillPolicy) -> bool {
        let _ = fill;
        true
    }

    /// A slot (column of `problem`) for every survivor (row).
    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError>;

    /// Plans `scenario` under `fill`. An invalid result comes back as a plan with
    /// [`Plan::valid`] false, never repaired.
    fn plan(&self, scenario: &Scenario, fill: FillPolicy) -> Result<Plan, PlanError> {
        if !self.supports(fill) {
            return Err(PlanError::FillNotSupported {
                planner: self.name(),
            });
        }
        let problem = Problem::new(scenario, fill);
        let solution = self.solve(&problem)?;
        Ok(plan::build(
            &problem,
            self.name(),
            self.parameters(),
            solution,
        ))
    }
}

/// The planners regroup has, by name.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum PlannerKind {
    /// The paper's thin-plate spline.
    Tps,
    /// The paper's distance-optimal search (Algorithm 1).
    Doa,
    /// The paper's time-optimal search (Algorithm 2).
    Toa,
    /// Exact minimum total distance.
    MinTotal,
    /// Exact lexicographic bottleneck.
    MinMax,
    /// Exact minimum sum of squares with CAPT's certificate.
    Capt,
}

impl PlannerKind {
    /// Every planner, the paper's first.
    pub const ALL: [PlannerKind; 6] = [
        PlannerKind::Tps,
        PlannerKind::Doa,
        PlannerKind::Toa,
        PlannerKind::MinTotal,
        PlannerKind::MinMax,
        PlannerKind::Capt,
    ];

    /// The name used on the command line and in output.
    pub fn name(self) -> &'static str {
        match self {
            PlannerKind::Tps => "tps",
            PlannerKind::Doa => "doa",
            PlannerKind::Toa => "toa",
            PlannerKind::MinTotal => "min-total",
            PlannerKind::MinMax => "min-max",
            PlannerKind::Capt => "capt",
        }
    }

    /// The planner called `name`, if any.
    pub fn from_name(name: &str) -> Option<PlannerKind> {
        PlannerKind::ALL.into_iter().find(|k| k.name() == name)
    }

    /// One line on what it does.
    pub fn summary(self) -> &'static str {
        match self {
            PlannerKind::Tps => {
                "the paper's thin-plate-spline registration (Sec. IV.A), regularised by lambda"
            }
            PlannerKind::Doa => {
                "the paper's distance-optimal chain search (Algorithm 1): least D_T, exponential"
            }
            PlannerKind::Toa => {
                "the paper's time-optimal chain search (Algorithm 2): least D_M, exponential"
            }
            PlannerKind::MinTotal => {
                "exact least total distance D_T (linear sum assignment), polynomial"
            }
            PlannerKind::MinMax => {
                "exact least longest move D_M, then least sum of squares (bottleneck), polynomial"
            }
            PlannerKind::Capt => {
                "exact least sum of squared distances, with CAPT's no-collision certificate"
            }
        }
    }

    /// Whether it is one of the paper's three.
    pub fn is_from_paper(self) -> bool {
        matches!(self, PlannerKind::Tps | PlannerKind::Doa | PlannerKind::Toa)
    }

    /// This planner with its default parameters.
    pub fn with_defaults(self) -> PlannerChoice {
        match self {
            PlannerKind::Tps => PlannerChoice::Tps(Tps::default()),
            PlannerKind::Doa => PlannerChoice::Doa(ChainSearch::doa()),
            PlannerKind::Toa => PlannerChoice::Toa(ChainSearch::toa()),
            PlannerKind::MinTotal => PlannerChoice::MinTotal(MinTotal),
            PlannerKind::MinMax => PlannerChoice::MinMax(MinMax),
            PlannerKind::Capt => PlannerChoice::Capt(Capt),
        }
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A planner with its parameters, chosen at run time.
#[derive(Debug, Clone, PartialEq)]
pub enum PlannerChoice {
    /// See [`Tps`].
    Tps(Tps),
    /// See [`ChainSearch`] with [`Objective::Distance`].
    Doa(ChainSearch),
    /// See [`ChainSearch`] with [`Objective::Time`].
    Toa(ChainSearch),
    /// See [`MinTotal`].
    MinTotal(MinTotal),
    /// See [`MinMax`].
    MinMax(MinMax),
    /// See [`Capt`].
    Capt(Capt),
}

impl PlannerChoice {
    /// Which planner this is.
    pub fn kind(&self) -> PlannerKind {
        match self {
            PlannerChoice::Tps(_) => PlannerKind::Tps,
            PlannerChoice::Doa(_) => PlannerKind::Doa,
            PlannerChoice::Toa(_) => PlannerKind::Toa,
            PlannerChoice::MinTotal(_) => PlannerKind::MinTotal,
            PlannerChoice::MinMax(_) => PlannerKind::MinMax,
            PlannerChoice::Capt(_) => PlannerKind::Capt,
        }
    }

    fn inner(&self) -> &dyn Planner {
        match self {
            PlannerChoice::Tps(p) => p,
            PlannerChoice::Doa(p) | PlannerChoice::Toa(p) => p,
            PlannerChoice::MinTotal(p) => p,
            PlannerChoice::MinMax(p) => p,
            PlannerChoice::Capt(p) => p,
        }
    }
}

impl Planner for PlannerChoice {
    fn name(&self) -> &'static str {
        self.inner().name()
    }

    fn parameters(&self) -> Vec<(&'static str, f64)> {
        self.inner().parameters()
    }

    fn supports(&self, fill: FillPolicy) -> bool {
        self.inner().supports(fill)
    }

    fn solve(&self, problem: &Problem<'_>) -> Result<Solution, PlanError> {
        self.inner().solve(problem)
    }
}
