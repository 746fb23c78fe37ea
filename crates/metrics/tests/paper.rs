//! The paper's planners flown through the nonlinear model with the LQR-I (step reference), against
//! the KE and E of the paper's Table 6 (`data/paper_tables.json`). k_P is calibrated on swarm 1
//! case 1 DOA alone, so the other 23 DOA/TOA energies are predictions.

use regroup_mission::simulate;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::SimParams;

#[test]
fn doa_and_toa_kinetic_energy_and_energy_within_5_percent_of_table_6() {
    let tables: serde_json::Value =
        serde_json::from_str(include_str!("../../../data/paper_tables.json")).unwrap();
    let mut checked = 0;
    for row in tables["table6"].as_array().unwrap() {
        let kind = match row["method"].as_str().unwrap() {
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
        let trace = simulate(&scenario, &plan, &SimParams::default()).unwrap();
        assert!(trace.settled, "{name}");
        let m = regroup_metrics::evaluate(&plan, &trace, None);
        let (ke, e) = (row["KE_J"].as_f64().unwrap(), row["E_J"].as_f64().unwrap());
        assert!(
            (m.kinetic_energy / ke - 1.0).abs() < 0.05,
            "{name} {kind}: KE {} vs {ke}",
            m.kinetic_energy
        );
        assert!(
            (m.energy / e - 1.0).abs() < 0.05,
            "{name} {kind}: E {} vs {e}",
            m.energy
        );
        if name == "paper-s1-c1" && kind == PlannerKind::Doa {
            // The calibration entry itself.
            assert!(
                (m.energy - e).abs() < 1e-3,
                "calibration: E {} vs {e}",
                m.energy
            );
        }
        checked += 1;
    }
    assert_eq!(checked, 24);
}
