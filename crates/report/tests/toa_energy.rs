//! Issue 21: the report checks the paper's claim that TOA is the most energy-efficient against
//! min-energy, each plan flown with the model.

use regroup_plan::PlannerKind;
use regroup_report::study::{self, Study, StudyOptions};
use regroup_report::summary::findings;

fn study_of(cases: &[&str]) -> Study {
    let options = StudyOptions {
        cases: cases.iter().map(|c| (*c).to_owned()).collect(),
        ..StudyOptions::default()
    };
    study::run(&options, &|_| {}).expect("study")
}

fn energy(study: &Study, case: &str, kind: PlannerKind) -> f64 {
    let c = study.cases.iter().find(|c| c.name == case).unwrap();
    c.methods.iter().find(|m| m.planner == kind).unwrap().energy
}

#[test]
fn the_finding_names_the_cases_where_min_energy_beats_toa() {
    // Swarm 1 case 1: every planner flies the same plan, so there is nothing to report.
    let tie = study_of(&["paper-s1-c1"]);
    let toa = energy(&tie, "paper-s1-c1", PlannerKind::Toa);
    assert!((energy(&tie, "paper-s1-c1", PlannerKind::MinEnergy) - toa).abs() < 1e-9);
    let found = findings(&tie).unwrap();
    assert!(!found.iter().any(|f| f.title.contains("least-energy")));

    // Swarm 4 case 2: min-energy's plan (slots 2, 3, 1, 4, 5) flies on less E than TOA's.
    let study = study_of(&["paper-s1-c1", "paper-s4-c2"]);
    let toa = energy(&study, "paper-s4-c2", PlannerKind::Toa);
    let least = energy(&study, "paper-s4-c2", PlannerKind::MinEnergy);
    assert!(least < toa, "{least} J vs TOA {toa} J");
    let found = findings(&study).unwrap();
    let finding = found
        .iter()
        .find(|f| f.title == "TOA is not the least-energy plan")
        .expect("the finding");
    let saving = format!("{:.1} %", 100.0 * (1.0 - least / toa));
    assert!(
        finding.text.contains(&format!(
            "less than TOA in 1 of the 2, by up to {saving} (paper-s4-c2), and the same"
        )),
        "{}",
        finding.text
    );
    assert!(finding.text.contains("in 2 of 2 cases"), "{}", finding.text);
}
