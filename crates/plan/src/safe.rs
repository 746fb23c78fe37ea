//! `--safe`: turn a plan that fails the separation check into one that passes, or refuse.
//!
//! The repairs, in order, the first certified one kept ([`make_safe`]):
//! 1. keep: the plan asked for, when it is certified;
//! 2. capt: the capt planner's plan (least sum of squared distances). Flown with synchronized
//!    timing it keeps every pair at least Delta / sqrt 2 apart (Turpin et al., Theorem 4), so it
//!    is certified whenever starts and slots are spread enough;
//! 3. delays: the plan's own moves (then capt's) flown in waves, a delayed drone hovering at its
//!    start until the wave before it has arrived ([`crate::stages::delay`]: the fewest waves,
//!    then the fewest drones delayed);
//! 4. layers: the drones in conflict (of the plan, then of capt's) climb to altitude layers
//!    above everything, cross, and descend ([`crate::stages::lift`]), the layers
//!    [`layer_spacing`] apart;
//! 5. refuse, with each repair's reason, saying where it is a proof that none exists.
//!
//! Every repair is checked by the independent certificate of [`mod@crate::certify`] (for staged
//! plans, every stage): an operator asking for a safe plan never gets an unsafe one.

use regroup_core::{Point, Scenario, number};

use crate::certify::SeparationCertificate;
use crate::error::PlanError;
use crate::stages::{self, Moves, NoRepair, Staging, StagingKind};
use crate::{Capt, FillPolicy, Plan, Planner};

/// Which repair made a plan safe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RepairKind {
    /// The capt plan replaced the plan asked for.
    Capt,
    /// The moves flown in waves.
    Delays,
    /// The conflicting drones sent through altitude layers.
    Layers,
}

impl RepairKind {
    /// The name used in JSON: `capt`, `delays` or `layers`.
    pub fn name(self) -> &'static str {
        match self {
            RepairKind::Capt => "capt",
            RepairKind::Delays => "delays",
            RepairKind::Layers => "layers",
        }
    }

    /// The repair of `plan`, as [`make_safe`] returned it with `change` (`None` when nothing
    /// was changed).
    pub fn of(plan: &Plan, change: Option<&str>) -> Option<RepairKind> {
        match (&plan.staging, change) {
            (Some(s), _) => Some(match s.kind {
                StagingKind::Delays => RepairKind::Delays,
                StagingKind::Layers => RepairKind::Layers,
            }),
            (None, Some(_)) => Some(RepairKind::Capt),
            (None, None) => None,
        }
    }
}

/// A plan that passed the separation check, and what was changed to get it.
#[derive(Debug, Clone)]
pub struct SafePlan {
    /// The certified plan (staged for delays and layers: [`Plan::staging`]).
    pub plan: Plan,
    /// What was changed, in a sentence; `None` when the plan asked for was certified as it was.
    pub change: Option<String>,
    /// Which repair, `None` when the plan asked for was kept.
    pub kind: Option<RepairKind>,
}

/// The vertical distance between altitude layers, and from the highest start or slot to the
/// first, metres: twice the separation a certified plan keeps (2 r_d + the largest flight
/// margin), so
/// that drones of neighbouring layers crossing over each other clear it with as much again to
/// spare. 2.5 m at r_d = 0.5 m.
pub fn layer_spacing(required: f64, margin: f64) -> f64 {
    2.0 * (required + margin)
}

/// "drones 3 and 5 come within 0.8 m" for a certificate's worst pair (of least clearance: its
/// distance minus its flight margin).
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

/// [`describe_worst`] for `plan`, naming the stage of a staged plan's closest pair.
pub fn describe_plan_worst(plan: &Plan) -> String {
    let worst = describe_worst(&plan.separation);
    match &plan.staging {
        Some(s) => match s.worst_stage {
            Some(k) => format!("{worst} in stage {} of {}", k + 1, s.stages.len()),
            None => worst,
        },
        None => worst,
    }
}

/// `plan` if it is certified, else the first certified repair (capt's plan, delays, layers:
/// see the module docs), else an error giving each repair's reason.
pub fn make_safe(scenario: &Scenario, fill: FillPolicy, plan: Plan) -> Result<SafePlan, PlanError> {
    if plan.valid() && plan.separation.certified {
        return Ok(SafePlan {
            plan,
            change: None,
            kind: None,
        });
    }
    let why = if plan.valid() {
        format!(
            "{} (2 r_d = {} m, plus their flight margin {:.3} m)",
            describe_worst(&plan.separation),
            plan.separation.required,
            plan.separation.worst_margin()
        )
    } else {
        plan.problems.join("; ")
    };
    let asked = plan.planner.name();
    let capt = if plan.planner == crate::PlannerKind::Capt {
        None
    } else {
        let capt = Capt.plan(scenario, fill)?;
        if capt.valid() && capt.separation.certified {
            return Ok(SafePlan {
                change: Some(format!(
                    "the {asked} plan is not certified: {why}; replaced by the capt plan, which \
                     is certified for synchronized straight moves (tightest pair: {}, margin \
                     {:.3} m)",
                    describe_worst(&capt.separation),
                    capt.separation.worst_margin()
                )),
                plan: capt,
                kind: Some(RepairKind::Capt),
            });
        }
        Some(capt)
    };
    let mut bases: Vec<&Plan> = Vec::new();
    if plan.valid() {
        bases.push(&plan);
    }
    if let Some(capt) = &capt
        && capt.valid()
        && (!plan.valid() || capt.assignment != plan.assignment)
    {
        bases.push(capt);
    }
    let mut failures: Vec<String> = Vec::new();
    for kind in [StagingKind::Delays, StagingKind::Layers] {
        for base in &bases {
            match stage(scenario, base, kind) {
                Ok(staged) if staged.separation.certified => {
                    let s = staged.staging.as_ref().expect("staged");
                    let what = match kind {
                        StagingKind::Delays => format!(
                            "{} of {} drones delayed, in {} waves",
                            s.delays.len(),
                            staged.assignment.len(),
                            s.stages.len()
                        ),
                        StagingKind::Layers => format!(
                            "{} of {} drones sent through {} altitude layer{} {} m apart",
                            s.lifts.len(),
                            staged.assignment.len(),
                            s.lifts.iter().map(|l| l.layer).max().unwrap_or(0),
                            if s.lifts.iter().map(|l| l.layer).max() == Some(1) {
                                ""
                            } else {
                                "s"
                            },
                            s.layer_spacing
                        ),
                    };
                    let mut change = format!("the {asked} plan is not certified: {why}");
                    if let Some(capt) = &capt {
                        change += &format!(
                            "; nor is the capt plan ({})",
                            describe_worst(&capt.separation)
                        );
                    }
                    change += &format!(
                        "; repaired with {} on the {} plan: {what}, certified in every stage \
                         (tightest pair: {}, margin {:.3} m)",
                        kind.name(),
                        base.planner.name(),
                        describe_plan_worst(&staged),
                        staged.separation.worst_margin()
                    );
                    return Ok(SafePlan {
                        kind: RepairKind::of(&staged, Some("")),
                        plan: staged,
                        change: Some(change),
                    });
                }
                Ok(staged) => failures.push(format!(
                    "{} on the {} plan: not certified ({})",
                    kind.name(),
                    base.planner.name(),
                    describe_plan_worst(&staged)
                )),
                Err(no) => failures.push(format!(
                    "{} on the {} plan: {}{}",
                    kind.name(),
                    base.planner.name(),
                    no.reason,
                    if no.proven {
                        " (so none exists)"
                    } else {
                        " (none found)"
                    }
                )),
            }
        }
    }
    let mut reason = why;
    if let Some(capt) = &capt {
        reason += &format!(
            "; the capt plan is not certified either ({})",
            describe_worst(&capt.separation)
        );
    }
    if bases.is_empty() {
        reason += "; no valid plan to repair";
    } else {
        reason += &format!("; no repair is certified: {}", failures.join("; "));
    }
    Err(PlanError::NotCertified {
        planner: asked,
        reason,
    })
}

/// `base` (a valid plan) flown with `kind`'s staging, its separation that of the stages; an
/// error when the staging search finds none.
pub fn stage(scenario: &Scenario, base: &Plan, kind: StagingKind) -> Result<Plan, NoRepair> {
    let drones: Vec<usize> = base.assignment.iter().map(|t| t.drone).collect();
    let from: Vec<Point> = drones.iter().map(|&d| scenario.positions()[d]).collect();
    let to: Vec<Point> = base
        .assignment
        .iter()
        .map(|t| scenario.formation().slots()[t.slot])
        .collect();
    let moves = Moves {
        drones: &drones,
        from: &from,
        to: &to,
    };
    let required = base.separation.required;
    let margin = base.separation.margin;
    let (stages, delays, lifts, spacing) = match kind {
        StagingKind::Delays => {
            // Safe bounds first; where they find none but do not prove it, the optimistic
            // bounds' waves, which the exact certificate below may still accept.
            let waves = match stages::delay(&moves, required, &margin, false) {
                Err(e) if !e.proven => stages::delay(&moves, required, &margin, true)
                    .map_err(|o| if o.proven { o } else { e })?,
                found => found?,
            };
            let delays = drones
                .iter()
                .zip(&waves)
                .filter(|(_, w)| **w > 0)
                .map(|(&d, &w)| (d, w))
                .collect();
            (stages::wave_stages(&moves, &waves), delays, Vec::new(), 0.0)
        }
        StagingKind::Layers => {
            let spacing = layer_spacing(required, margin.largest());
            let layers = stages::lift(&moves, required, &margin)?;
            let (stages, lifts) = stages::layer_stages(&moves, &layers, spacing);
            (stages, Vec::new(), lifts, spacing)
        }
    };
    if stages.len() <= 1 && lifts.is_empty() {
        return Err(NoRepair {
            reason: "every pair already keeps apart in one wave".to_owned(),
            proven: false,
        });
    }
    let (separation, worst_stage) = stages::certify_stages(&stages, required, margin);
    let mut plan = base.clone();
    plan.separation = separation;
    plan.staging = Some(Staging {
        kind,
        stages,
        delays,
        lifts,
        layer_spacing: spacing,
        worst_stage,
    });
    Ok(plan)
}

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
        // Slots 1.04 m apart with r_d = 0.5: CAPT's Delta / sqrt 2 = 0.74 m < 1 m, the survivors
        // must cross the row, and neighbouring slots are closer than 2 r_d + the least margin.
        let mut spec = regroup_core::ScenarioSpec::from_slots(
            vec![
                vec![0.0, 0.0],
                vec![1.04, 0.0],
                vec![2.08, 0.0],
                vec![1.04, 1.04],
            ],
            vec![1],
            Some(vec![
                vec![0.0, 0.0],
                vec![1.04, 0.0],
                vec![2.08, 0.0],
                vec![1.04, 1.04],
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
        // Asked for capt: no "either" (issue 14); each repair's reason, proven impossible (two
        // slots are within 2 r_d + the least margin of each other, so no staging can help).
        let err = make_safe(&scenario, FillPolicy::First, capt).unwrap_err();
        assert!(matches!(err, PlanError::NotCertified { .. }), "{err}");
        let text = err.to_string();
        assert!(!text.contains("either"), "{text}");
        assert!(
            text.contains("delays on the capt plan") && text.contains("layers on the capt plan"),
            "{text}"
        );
        assert_eq!(text.matches("(so none exists)").count(), 2, "{text}");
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

    #[test]
    fn two_drones_whose_slots_cross_their_paths_are_sent_through_a_layer() {
        // Slots 1 and 2 are 1.3 m apart (above 2 r_d + margin = 1.25 m); the survivors start
        // 0.9 m above and below their midpoint. Either assignment brings them within 1.06 m in
        // one synchronized move, and either order of two waves passes a drone within 1.11 m of
        // the other's start or slot: only a layer separates them.
        let mut spec = regroup_core::ScenarioSpec::from_slots(
            vec![vec![0.0, 0.0], vec![1.3, 0.0], vec![10.0, 10.0]],
            vec![3],
            Some(vec![vec![0.65, 0.9], vec![0.65, -0.9], vec![10.0, 10.0]]),
        );
        spec.safety.drone_radius = 0.5;
        let scenario = Scenario::from_spec(spec, "test", "layer").unwrap();
        let capt = PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        assert!(!capt.separation.certified);
        let worst = capt.separation.worst.unwrap().distance;
        assert!((worst - 2.34 / (1.3_f64.powi(2) + 1.8_f64.powi(2)).sqrt()).abs() < 1e-9);
        let safe = make_safe(&scenario, FillPolicy::First, capt).unwrap();
        assert_eq!(safe.kind, Some(RepairKind::Layers));
        let staging = safe.plan.staging.as_ref().unwrap();
        assert_eq!(staging.stages.len(), 3);
        assert_eq!(staging.lifts.len(), 1);
        assert!((staging.lifts[0].altitude - 12.5).abs() < 1e-12);
        assert!(safe.plan.separation.certified);
        // The closest pair: the lifted drone descending onto its slot beside the other's, 1.3 m.
        assert!((safe.plan.separation.worst.unwrap().distance - 1.3).abs() < 1e-9);
        let change = safe.change.unwrap();
        assert!(
            change.contains("delays") || change.contains("layers on the capt plan"),
            "{change}"
        );
        assert!(change.contains("1 of 2 drones sent through 1 altitude layer 2.5 m apart"));
    }

    #[test]
    fn delays_are_found_where_the_safe_bounds_of_the_margins_see_none() {
        // The ring that needs one drone delayed, beside a drone creeping 1 m past a hovering one
        // and a drone flying 10 m. Bounding the creeping pair's margin by its own move (0.25 m)
        // makes it unsafe in every order; in the one wave it shares with the 10 m move its
        // margin is 0.08 m and it passes: the optimistic bounds' waves are certified exactly.
        let mut spec = regroup_core::ScenarioSpec::from_slots(
            vec![
                vec![0.92, 0.0],
                vec![0.0, 0.92],
                vec![31.0, 0.0],
                vec![30.5, 1.1],
                vec![60.0, 0.0],
                vec![-0.92, 0.0],
                vec![0.0, -0.92],
            ],
            vec![2, 3],
            Some(vec![
                vec![0.92, 0.0],
                vec![0.0, 0.92],
                vec![-0.92, 0.0],
                vec![0.0, -0.95],
                vec![30.0, 0.0],
                vec![30.5, 1.1],
                vec![50.0, 0.0],
            ]),
        );
        spec.safety.drone_radius = 0.5;
        let scenario = Scenario::from_spec(spec, "test", "ring-plus").unwrap();
        let capt = Capt.plan(&scenario, FillPolicy::First).unwrap();
        assert!(!capt.separation.certified);
        let safe = make_safe(&scenario, FillPolicy::First, capt).unwrap();
        assert_eq!(safe.kind, Some(RepairKind::Delays));
        assert!(safe.plan.separation.certified);
        let staging = safe.plan.staging.as_ref().unwrap();
        assert_eq!(staging.stages.len(), 2);
    }
}
