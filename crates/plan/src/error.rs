//! The planners' error type.

/// Why a planner produced no plan. (A plan that it produced but that breaks the rules is not an
/// error: it comes back with [`Plan::valid`](crate::Plan::valid) false.)
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum PlanError {
    /// The planner supports only some fill policies.
    #[error(
        "the {planner} planner supports fill policy `first` only (the paper's); use min-total, min-max or capt for `best`"
    )]
    FillNotSupported {
        /// The planner's name.
        planner: &'static str,
    },
    /// The combinatorial search explored more nodes than its budget allows.
    #[error(
        "the {planner} search explored more than {budget} nodes without finishing; it grows \
         exponentially with the swarm: use an exact polynomial planner (min-total, min-max, or \
         capt, whose plans also come with a separation certificate), or raise the search budget \
         (`--budget` of plan and simulate)"
    )]
    SearchBudgetExceeded {
        /// The planner's name.
        planner: &'static str,
        /// The budget, in explored nodes.
        budget: u64,
    },
    /// Every branch of the paper's chain search was blocked (no line of sight).
    #[error(
        "the {planner} search found no reconfiguration: every chain of moves is blocked by line \
         of sight (clearance {los_clearance} m); try a smaller --los-clearance or an exact planner"
    )]
    NoReconfiguration {
        /// The planner's name.
        planner: &'static str,
        /// The line-of-sight clearance used, in metres.
        los_clearance: f64,
    },
    /// A parameter is out of its range.
    #[error("{parameter}: {reason}")]
    InvalidParameter {
        /// The parameter's name.
        parameter: &'static str,
        /// Why it is not acceptable.
        reason: String,
    },
    /// No assignment avoids the forbidden pairs (an internal inconsistency).
    #[error("the {planner} planner found no feasible assignment")]
    Infeasible {
        /// The planner's name.
        planner: &'static str,
    },
    /// `--safe` found no plan that passes the separation check.
    #[error("no certified plan: the {planner} plan is not certified: {reason}")]
    NotCertified {
        /// The planner asked for.
        planner: &'static str,
        /// Why neither it nor the fallback passed.
        reason: String,
    },
    /// Stopped on request ([`crate::request_stop`]) before it finished.
    #[error("the {planner} planner was stopped before it finished (interrupted)")]
    Interrupted {
        /// The planner's name.
        planner: &'static str,
    },
    /// The numerics failed (for TPS: a singular system that the fallbacks did not rescue).
    #[error("the {planner} planner failed numerically: {reason}")]
    Numerical {
        /// The planner's name.
        planner: &'static str,
        /// What went wrong.
        reason: String,
    },
}

impl PlanError {
    /// Whether the request itself was wrong (a parameter out of range, a fill policy the
    /// planner does not support): the user must change what they asked for.
    pub fn is_input_error(&self) -> bool {
        matches!(
            self,
            PlanError::FillNotSupported { .. } | PlanError::InvalidParameter { .. }
        )
    }

    /// Whether the planner ran as asked but found no acceptable plan: its search ran out of
    /// budget, every chain of moves was blocked, or (`--safe`) no plan passed the separation
    /// check. Neither bad input nor a fault: the command-line tool exits 3 for these.
    pub fn is_no_acceptable_result(&self) -> bool {
        matches!(
            self,
            PlanError::SearchBudgetExceeded { .. }
                | PlanError::NoReconfiguration { .. }
                | PlanError::NotCertified { .. }
        )
    }
}
