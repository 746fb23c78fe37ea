//! The paper's planners on the paper's twelve cases, against the paper's published numbers
//! (`data/paper_tables.json`, transcribed from Tables 6 and 3-5).

use regroup_plan::{FillPolicy, Planner, PlannerKind};

fn table6() -> Vec<serde_json::Value> {
    let text = include_str!("../../../data/paper_tables.json");
    let json: serde_json::Value = serde_json::from_str(text).unwrap();
    json["table6"].as_array().unwrap().clone()
}

#[test]
fn doa_and_toa_reproduce_all_24_distances_of_table_6() {
    let mut checked = 0;
    for row in table6() {
        let method = row["method"].as_str().unwrap();
        let kind = match method {
            "DOA" => PlannerKind::Doa,
            "TOA" => PlannerKind::Toa,
            _ => continue,
        };
        let name = format!("paper-s{}-c{}", row["swarm"], row["case"]);
        let scenario = regroup_core::load(&name).unwrap();
        let plan = kind
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        assert!(plan.valid(), "{name} {method}: {:?}", plan.problems);
        let published = row["D_T_m"].as_f64().unwrap();
        // Table 6 prints four decimals.
        assert!(
            (plan.total_distance - published).abs() < 0.5e-4,
            "{name} {method}: D_T {:.4} vs the paper's {published:.4}",
            plan.total_distance
        );
        checked += 1;
    }
    assert_eq!(checked, 24);
}

#[test]
fn tps_reproduces_all_12_distances_of_table_6_with_assignments_of_least_sum_of_squares() {
    // The paper's TPS assignments (recovered from Table 6's D_T and Tables 3-5's pair distances)
    // are each of least sum of squared distances, chosen among ties; the annealing must pick
    // the paper's one: its D_T is Table 6's, and its sum of squares capt's exact optimum.
    let mut checked = 0;
    for row in table6() {
        if row["method"] != "TPS" {
            continue;
        }
        let name = format!("paper-s{}-c{}", row["swarm"], row["case"]);
        let scenario = regroup_core::load(&name).unwrap();
        let plan = PlannerKind::Tps
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        assert!(plan.valid(), "{name}: {:?}", plan.problems);
        let published = row["D_T_m"].as_f64().unwrap();
        assert!(
            (plan.total_distance - published).abs() < 0.5e-4,
            "{name} TPS: D_T {:.4} vs the paper's {published:.4}",
            plan.total_distance
        );
        let capt = PlannerKind::Capt
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        assert!(
            (plan.sum_squared_distance - capt.sum_squared_distance).abs() < 1e-9,
            "{name}: TPS sum of squares {} vs the least {}",
            plan.sum_squared_distance,
            capt.sum_squared_distance
        );
        checked += 1;
    }
    assert_eq!(checked, 12);
}

#[test]
fn tps_at_lambda_zero_is_valid_on_all_twelve_cases() {
    for scenario in regroup_core::builtins().unwrap() {
        let plan = PlannerKind::Tps
            .with_defaults()
            .plan(&scenario, FillPolicy::First)
            .unwrap();
        assert!(plan.valid(), "{}: {:?}", scenario.name(), plan.problems);
    }
}

#[test]
fn paper_planners_refuse_fill_best() {
    let scenario = regroup_core::load("paper-s1-c1").unwrap();
    for kind in [PlannerKind::Tps, PlannerKind::Doa, PlannerKind::Toa] {
        let error = kind
            .with_defaults()
            .plan(&scenario, FillPolicy::Best)
            .unwrap_err();
        assert!(
            matches!(error, regroup_plan::PlanError::FillNotSupported { planner } if planner == kind.name()),
            "{error}"
        );
        assert!(error.to_string().contains("`first` only"), "{error}");
    }
}

#[test]
fn tps_with_a_large_lambda_maps_two_drones_onto_one_slot() {
    // Swarm 3 case 2: at lambda = 0 drone 7 goes to slot 4 (vacated by the failure); at
    // lambda = 1000 the spline is nearly affine and sends drones 5 and 7 both to slot 5.
    let scenario = regroup_core::load("paper-s3-c2").unwrap();
    let stiff = regroup_plan::Tps::with_lambda(1000.0)
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    assert!(!stiff.valid());
    assert!(
        stiff
            .problems
            .iter()
            .any(|p| p.contains("is taken by 2 drones")),
        "{:?}",
        stiff.problems
    );
    let supple = regroup_plan::Tps::with_lambda(0.0)
        .plan(&scenario, FillPolicy::First)
        .unwrap();
    assert!(supple.valid());
}

#[test]
fn every_planner_on_every_paper_case() {
    for scenario in regroup_core::builtins().unwrap() {
        let plans: Vec<_> = PlannerKind::ALL
            .iter()
            .map(|k| {
                k.with_defaults()
                    .plan(&scenario, FillPolicy::First)
                    .unwrap()
            })
            .collect();
        let by = |kind: PlannerKind| plans.iter().find(|p| p.planner == kind).unwrap();
        for p in &plans {
            assert!(
                p.valid(),
                "{} {}: {:?}",
                scenario.name(),
                p.planner,
                p.problems
            );
            assert_eq!(p.assignment.len(), scenario.survivor_count());
        }
        // The exact planners are optimal for their objective over all assignments, so they are
        // at least as good as the paper's searches, which look at chains only.
        assert!(
            by(PlannerKind::MinTotal).total_distance <= by(PlannerKind::Doa).total_distance + 1e-9
        );
        assert!(by(PlannerKind::MinMax).max_distance <= by(PlannerKind::Toa).max_distance + 1e-9);
        for kind in [
            PlannerKind::MinTotal,
            PlannerKind::MinMax,
            PlannerKind::Capt,
        ] {
            let best = kind
                .with_defaults()
                .plan(&scenario, FillPolicy::Best)
                .unwrap();
            assert!(best.valid(), "{} {kind} best", scenario.name());
        }
    }
}
