//! `--safe`: turn a plan that fails the separation check into one that passes, or refuse.
//!
//! The repair regroup makes today is the one with a proof behind it: the capt planner's plan
//! (minimum sum of squared distances), flown with synchronized timing, keeps every pair at least
//! Delta / sqrt 2 apart (Turpin et al., Theorem 4), so it is certified whenever the starts and
//! slots are spread enough; and the independent check of [`mod@crate::certify`] confirms it. When
//! even that plan does not pass, [`make_safe`] returns an error instead of a plan: an operator
//! asking for a safe plan never gets an unsafe one. (Delaying conflicting moves or lifting them to
//! altitude layers would repair more cases; they need per-drone timing and waypoints in the
//! simulator, which it does not have yet.)

use regroup_core::{Scenario, number};

use crate::certify::SeparationCertificate;
use crate::error::PlanError;
use crate::{Capt, FillPolicy, Plan, Planner};

/// A plan that passed the separation check, and what was changed to get it.
#[derive(Debug, Clone)]
pub struct SafePlan {
    /// The certified plan.
    pub plan: Plan,
    /// What was changed, in a sentence; `None` when the plan asked for was certified as it was.
    pub change: Option<String>,
}

/// "drones 3 and 5 come within 0.8 m" for a certificate's closest pair.
pub fn describe_worst(certificate: &SeparationCertificate) -> String {
    match certificate.worst {
        Some(w) => format!(
            "drones {} and {} come within {:.4} m of each other at {:.0} % of the move",
            number(w.first),
            number(w.second),
            w.distance,
            100.0 * w.fraction
        ),
        None => "a single drone cannot collide".to_owned(),
    }
}

/// `plan` if it is certified, else the capt plan if that is, else an error saying why not.
pub fn make_safe(scenario: &Scenario, fill: FillPolicy, plan: Plan) -> Result<SafePlan, PlanError> {
    if plan.valid() && plan.separation.certified {
        return Ok(SafePlan { plan, change: None });
    }
    let why = if plan.valid() {
        format!(
            "{} (2 r_d = {} m, plus the flight margin {} m)",
            describe_worst(&plan.separation),
            plan.separation.required,
            plan.separation.margin
        )
    } else {
        plan.problems.join("; ")
    };
    // The capt plan is the repair; when capt was asked for, there is nothing else to try.
    if plan.planner == crate::PlannerKind::Capt {
        return Err(PlanError::NotCertified {
            planner: plan.planner.name(),
            reason: format!("{why}: {TOO_CLOSE}"),
        });
    }
    let capt = Capt.plan(scenario, fill)?;
    if capt.valid() && capt.separation.certified {
        return Ok(SafePlan {
            change: Some(format!(
                "the {} plan is not certified: {why}; replaced by the capt plan, which is \
                 certified for synchronized straight moves (closest pair: {})",
                plan.planner.name(),
                describe_worst(&capt.separation)
            )),
            plan: capt,
        });
    }
    Err(PlanError::NotCertified {
        planner: plan.planner.name(),
        reason: format!(
            "{why}; the capt plan is not certified either ({}): {TOO_CLOSE}",
            describe_worst(&capt.separation)
        ),
    })
}

/// Why CAPT's plan can fail the check.
const TOO_CLOSE: &str =
    "the starts or slots are too close for CAPT's guarantee (Delta / sqrt 2 > 2 r_d + margin)";

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlannerKind;

    #[test]
    fn a_certified_plan_is_kept_and_an_uncertified_one_replaced_by_capt() {
        // Drones 1 and 2 sit on each other's slots; sending each to its own numbered slot makes
        // them swap head on. capt leaves them where they are.
        let spec = regroup_core::ScenarioSpec::from_slots(
            vec![vec![0.0, 0.0], vec![10.0, 0.0], vec![5.0, 5.0]],
            vec![3],
            Some(vec![vec![10.0, 0.0], vec![0.0, 0.0], vec![5.0, 5.0]]),
        );
        let scenario = Scenario::from_spec(spec, "test", "swap").unwrap();
        let swap = Plan::from_assignment(
            &scenario,
            FillPolicy::First,
            PlannerKind::MinTotal, // by hand; recorded as min-total's, whose objective it serves
            &[
                crate::Target { drone: 0, slot: 0 },
                crate::Target { drone: 1, slot: 1 },
            ],
        );
        assert!(swap.valid() && !swap.separation.certified);
        let safe = make_safe(&scenario, FillPolicy::First, swap).unwrap();
        assert_eq!(safe.plan.planner, PlannerKind::Capt);
        assert!(safe.plan.separation.certified);
        let change = safe.change.unwrap();
        assert!(
            change.contains("drones 1 and 2 come within 0.0000 m"),
            "{change}"
        );
        // The repair is described as certified, and nothing is said about flying: `plan` only plans.
        assert!(
            change.contains("replaced by the capt plan, which is certified"),
            "{change}"
        );
        assert!(!change.contains("flown"), "{change}");

        let capt = PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        let kept = make_safe(&scenario, FillPolicy::First, capt.clone()).unwrap();
        assert!(kept.change.is_none());
        assert_eq!(kept.plan.assignment, capt.assignment);
    }

    #[test]
    fn refuses_when_no_certified_plan_is_found() {
        // Slots 1.2 m apart with r_d = 0.5: CAPT's Delta / sqrt 2 = 0.85 m < 1 m, and the
        // survivors must cross the row.
        let mut spec = regroup_core::ScenarioSpec::from_slots(
            vec![
                vec![0.0, 0.0],
                vec![1.2, 0.0],
                vec![2.4, 0.0],
                vec![1.2, 1.2],
            ],
            vec![1],
            Some(vec![
                vec![0.0, 0.0],
                vec![1.2, 0.0],
                vec![2.4, 0.0],
                vec![1.2, 1.2],
            ]),
        );
        spec.safety.drone_radius = 0.5;
        let scenario = Scenario::from_spec(spec, "test", "tight").unwrap();
        let capt = PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        if capt.separation.certified {
            // Then nothing to refuse: the test's premise would be wrong.
            panic!("premise: this capt plan should not be certified");
        }
        // Asked for capt: one sentence about capt, no "either" (issue 14).
        let err = make_safe(&scenario, FillPolicy::First, capt).unwrap_err();
        assert!(matches!(err, PlanError::NotCertified { .. }), "{err}");
        let text = err.to_string();
        assert!(!text.contains("either"), "{text}");
        assert_eq!(text.matches("capt plan").count(), 1, "{text}");
        assert!(text.contains("too close for CAPT's guarantee"), "{text}");
        // Asked for another planner: its plan, then capt's, both refused.
        let min_total = PlannerKind::MinTotal
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        assert!(!min_total.separation.certified);
        let err = make_safe(&scenario, FillPolicy::First, min_total).unwrap_err();
        let text = err.to_string();
        assert!(
            text.contains("the min-total plan is not certified")
                && text.contains("the capt plan is not certified either"),
            "{text}"
        );
    }
}
