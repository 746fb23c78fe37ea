//! regroup's Riccati solver against scipy's solutions: the paper's augmented hover model with the
//! appendix's weights (`fixtures/lqr_paper.json`, from the team's reference data) and two systems
//! of our own (`fixtures/care_systems.json`, made once by `fixtures/generate_care_fixtures.py`).

use nalgebra::DMatrix;
use regroup_sim::{Controller, LqrWeights, QuadParams, solve_care};

fn matrix(value: &serde_json::Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(value.clone()).unwrap();
    DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j])
}

fn relative_error(ours: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    (ours - reference).norm() / reference.norm()
}

#[test]
fn paper_lqr_matches_scipy() {
    let json: serde_json::Value =
        serde_json::from_str(include_str!("fixtures/lqr_paper.json")).unwrap();
    let controller = Controller::design(&QuadParams::default(), &LqrWeights::default()).unwrap();
    let (a, b) = regroup_sim::control::augmented_model(&QuadParams::default());
    // Our design model is the reference's.
    assert!(relative_error(&a, &matrix(&json["A"])) < 1e-15);
    assert!(relative_error(&b, &matrix(&json["B"])) < 1e-15);
    let p_error = relative_error(&controller.care.p, &matrix(&json["P"]));
    let k_error = relative_error(&controller.care.k, &matrix(&json["K"]));
    assert!(p_error <= 1e-9, "P relative error {p_error:e}");
    assert!(k_error <= 1e-9, "K relative error {k_error:e}");
    // Closed loop stable, fastest pole as scipy's (-471.40 1/s).
    assert!(controller.care.max_closed_loop_real < 0.0);
    let closed = &a - &b * &controller.care.k;
    let fastest = closed
        .complex_eigenvalues()
        .iter()
        .map(|e| e.re)
        .fold(f64::INFINITY, f64::min);
    let scipy_fastest = json["closed_loop_eigenvalues_real_sorted"][0]
        .as_f64()
        .unwrap();
    assert!((fastest - scipy_fastest).abs() < 1e-6 * scipy_fastest.abs());
}

#[test]
fn other_systems_match_scipy() {
    let json: serde_json::Value =
        serde_json::from_str(include_str!("fixtures/care_systems.json")).unwrap();
    let systems = json["systems"].as_array().unwrap();
    assert_eq!(systems.len(), 2);
    for system in systems {
        let s = solve_care(
            &matrix(&system["A"]),
            &matrix(&system["B"]),
            &matrix(&system["Q"]),
            &matrix(&system["R"]),
        )
        .unwrap();
        let p_error = relative_error(&s.p, &matrix(&system["P"]));
        let k_error = relative_error(&s.k, &matrix(&system["K"]));
        assert!(p_error <= 1e-9, "{}: P {p_error:e}", system["name"]);
        assert!(k_error <= 1e-9, "{}: K {k_error:e}", system["name"]);
    }
}
