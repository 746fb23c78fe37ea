//! Issue 7: no NaN or infinity reaches a report. A study whose numbers were corrupted must be
//! refused with an error naming the value, and leave no report folder behind.

use regroup_report::study::{self, Study, StudyOptions};
use regroup_report::write::{ReportError, write_report};

fn one_case() -> Study {
    let options = StudyOptions {
        cases: vec!["paper-s1-c1".to_owned()],
        ..StudyOptions::default()
    };
    study::run(&options, &|_| {}).expect("study")
}

#[test]
fn a_non_finite_csv_value_is_refused_and_nothing_is_written() {
    let mut study = one_case();
    study.cases[0].methods[1].energy = f64::NAN;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let err = write_report(&study, 1.0, &out).unwrap_err();
    assert!(matches!(err, ReportError::NotFinite(_)), "{err}");
    assert!(err.to_string().contains("paper-s1-c1 doa E"), "{err}");
    assert!(!out.exists());
    // Nor a staging folder.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

#[test]
fn a_non_finite_json_only_value_is_refused_by_path() {
    let mut study = one_case();
    // Not in any CSV: only results.json carries it.
    study.cases[0].methods[2].sum_squared_distance = f64::INFINITY;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    let err = write_report(&study, 1.0, &out).unwrap_err();
    assert!(matches!(err, ReportError::NotFinite(_)), "{err}");
    let err = err.to_string();
    assert!(
        err.contains("results.json: study.cases[0].methods[2].sum_squared_distance (inf)"),
        "{err}"
    );
    assert!(!out.exists());
}

#[test]
fn the_uncorrupted_study_is_written() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report");
    write_report(&one_case(), 1.0, &out).unwrap();
    assert!(out.join("results.json").exists());
}
