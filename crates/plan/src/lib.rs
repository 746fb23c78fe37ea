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
//! | `min-energy` | least E (Eq. 12) of the model's energy table | the paper's objective, exact for the table | O(n^3), dense |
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
#![forbid(unsafe_code)]

pub mod capt;
pub mod certify;
pub mod chain;
mod enclosing;
pub mod error;
pub mod json;
pub mod lsap;
pub mod matching;
pub mod min_energy;
pub mod min_max;
pub mod min_total;
pub mod placement;
pub mod plan;
mod price_tree;
pub mod problem;
pub mod safe;
pub mod sparse;
pub mod stages;
pub mod table_cache;
#[cfg(test)]
mod test_points;
pub mod tps;

use regroup_core::Scenario;

pub use capt::{Capt, CaptCertificate};
pub use certify::{FLIGHT_MARGIN, FlightMargin, SeparationCertificate, WorstPair, certify};
pub use chain::{ChainSearch, Objective};
pub use error::PlanError;
pub use min_energy::{EnergyDiagnostics, MinEnergy};
pub use min_max::MinMax;
pub use min_total::MinTotal;
pub use placement::{Placed, Placement, ScaleRange, Similarity};
pub use plan::{Diagnostics, Move, Plan, Solution, Target};
pub use problem::{FillPolicy, Problem};
pub use safe::{RepairKind, SafePlan, make_safe};
pub use stages::{Lift, StageLeg, Staging, StagingKind};
pub use tps::Tps;

static STOP_REQUESTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Asks every long search in progress in this process to stop soon (the paper's chain searches
/// every 4,096 nodes, TPS at each temperature): it returns [`PlanError::Interrupted`]; `false`
/// withdraws the request. For interactive front ends whose user pressed Ctrl-C while a plan
/// runs without the interpreter (Python's `plan`). The exact planners take seconds and are not
/// stopped; min-energy's flights stop on `regroup_sim::request_stop`.
pub fn request_stop(stop: bool) {
    STOP_REQUESTED.store(stop, std::sync::atomic::Ordering::Relaxed);
}

/// Whether [`request_stop`] asked the searches to stop.
pub(crate) fn stop_requested() -> bool {
    STOP_REQUESTED.load(std::sync::atomic::Ordering::Relaxed)
}

/// A way of assigning survivors to slots.
///
/// Implementors write [`Planner::solve`]; the shared [`Planner::plan`] does the rest, so every
/// planner's output is measured and checked the same way.
pub trait Planner {
    /// Which planner this is (its name, as on the command line, is `kind().name()`).
    fn kind(&self) -> PlannerKind;

    /// The planner's name, as on the command line.
    fn name(&self) -> &'static str {
        self.kind().name()
    }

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
            self.kind(),
            self.parameters(),
            solution,
        ))
    }
}

/// The planner registry: the one table a new planner is added to. Each row gives the
/// variant, the planner's type and default value, its command-line name, whether it is one of
/// the paper's three, and a one-line summary; [`PlannerKind`], [`PlannerChoice`] and everything
/// that lists planners (the CLI's `--planner` and `plan --list`, the report's panels) derive
/// from it.
macro_rules! planners {
    ($($(#[$doc:meta])* $kind:ident($ty:ty) = $default:expr, $name:literal, paper: $paper:literal,
       $summary:literal;)+) => {
        /// The planners regroup has, by name.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum PlannerKind {
            $($(#[$doc])* $kind,)+
        }

        impl PlannerKind {
            /// Every planner, in the registry's order (the paper's first).
            pub const ALL: &'static [PlannerKind] = &[$(PlannerKind::$kind),+];

            /// The name used on the command line and in output.
            pub fn name(self) -> &'static str {
                match self {
                    $(PlannerKind::$kind => $name,)+
                }
            }

            /// One line on what it does.
            pub fn summary(self) -> &'static str {
                match self {
                    $(PlannerKind::$kind => $summary,)+
                }
            }

            /// Whether it is one of the paper's three.
            pub fn is_from_paper(self) -> bool {
                match self {
                    $(PlannerKind::$kind => $paper,)+
                }
            }

            /// This planner with its default parameters.
            pub fn with_defaults(self) -> PlannerChoice {
                match self {
                    $(PlannerKind::$kind => PlannerChoice::$kind($default),)+
                }
            }
        }

        /// A planner with its parameters, chosen at run time.
        #[derive(Debug, Clone, PartialEq)]
        pub enum PlannerChoice {
            $($(#[$doc])* $kind($ty),)+
        }

        impl PlannerChoice {
            /// Which planner this is: the inner planner's own answer (a
            /// `PlannerChoice::Doa(ChainSearch::toa())` is toa, whatever the variant says).
            pub fn kind(&self) -> PlannerKind {
                self.inner().kind()
            }

            fn inner(&self) -> &dyn Planner {
                match self {
                    $(PlannerChoice::$kind(p) => p,)+
                }
            }
        }
    };
}

planners! {
    /// The paper's thin-plate spline ([`Tps`]).
    Tps(Tps) = Tps::default(), "tps", paper: true,
        "the paper's thin-plate-spline registration (Sec. IV.A), regularised by lambda";
    /// The paper's distance-optimal search, Algorithm 1 ([`ChainSearch`], [`Objective::Distance`]).
    Doa(ChainSearch) = ChainSearch::doa(), "doa", paper: true,
        "the paper's distance-optimal chain search (Algorithm 1): least D_T, exponential";
    /// The paper's time-optimal search, Algorithm 2 ([`ChainSearch`], [`Objective::Time`]).
    Toa(ChainSearch) = ChainSearch::toa(), "toa", paper: true,
        "the paper's time-optimal chain search (Algorithm 2): least D_M, exponential";
    /// Exact minimum total distance ([`MinTotal`]).
    MinTotal(MinTotal) = MinTotal, "min-total", paper: false,
        "exact least total distance D_T (linear sum assignment), polynomial";
    /// Exact lexicographic bottleneck ([`MinMax`]).
    MinMax(MinMax) = MinMax, "min-max", paper: false,
        "exact least longest move D_M, then least sum of squares (bottleneck), polynomial";
    /// Exact minimum sum of squares with CAPT's certificate ([`Capt`]).
    Capt(Capt) = Capt, "capt", paper: false,
        "exact least sum of squared distances, with CAPT's no-collision certificate";
    /// Exact least energy of the model's energy table ([`MinEnergy`]).
    MinEnergy(MinEnergy) = MinEnergy::default(), "min-energy", paper: false,
        "exact least energy E (Eq. 12) from moves flown with the model (synchronized: of the quickest plans)";
}

impl PlannerKind {
    /// The planner called `name`, if any.
    pub fn from_name(name: &str) -> Option<PlannerKind> {
        PlannerKind::ALL.iter().copied().find(|k| k.name() == name)
    }
}

impl std::fmt::Display for PlannerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl Planner for PlannerChoice {
    fn kind(&self) -> PlannerKind {
        PlannerChoice::kind(self)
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

#[cfg(test)]
mod registry_tests {
    use super::*;

    /// Every planner of the registry has its own name, found again by `from_name`, and its
    /// defaults are that planner.
    #[test]
    fn names_round_trip_and_defaults_are_the_planner() {
        let mut names: Vec<&str> = PlannerKind::ALL.iter().map(|k| k.name()).collect();
        for &kind in PlannerKind::ALL {
            assert_eq!(PlannerKind::from_name(kind.name()), Some(kind));
            assert_eq!(kind.with_defaults().kind(), kind);
            assert_eq!(kind.with_defaults().name(), kind.name());
            assert!(!kind.summary().is_empty());
        }
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), PlannerKind::ALL.len());
        assert_eq!(PlannerKind::from_name("no-such-planner"), None);
        assert_eq!(
            PlannerKind::ALL
                .iter()
                .filter(|k| k.is_from_paper())
                .count(),
            3
        );
    }
}
