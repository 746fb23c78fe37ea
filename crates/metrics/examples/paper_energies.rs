//! KE and E of the paper's three planners on its twelve cases, flown with the paper's step
//! reference, beside Table 6's values; prints the k_P that would make swarm 1 case 1 DOA match.
//!
//! Run: `cargo run --release -p regroup-metrics --example paper_energies`

use regroup_mission::simulate;
use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::SimParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let tables: serde_json::Value =
        serde_json::from_str(include_str!("../../../data/paper_tables.json"))?;
    let params = SimParams::default();
    println!("k_P = {} W/N^1.5", params.quad.power_constant);
    for row in tables["table6"].as_array().unwrap() {
        let name = format!("paper-s{}-c{}", row["swarm"], row["case"]);
        let kind = match row["method"].as_str().unwrap() {
            "TPS" => PlannerKind::Tps,
            "DOA" => PlannerKind::Doa,
            _ => PlannerKind::Toa,
        };
        let scenario = regroup_core::load(&name)?;
        let plan = kind.with_defaults().plan(&scenario, FillPolicy::First)?;
        let trace = simulate(&scenario, &plan, &params)?;
        let m = regroup_metrics::evaluate(&plan, &trace, None);
        let (ke, e) = (row["KE_J"].as_f64().unwrap(), row["E_J"].as_f64().unwrap());
        println!(
            "{name} {:>4}  D_T {:>8.4} ({:>8.4})  KE {:>7.4} ({ke:>7.4}) {:>+6.1}%  E {:>9.6} ({e:>7.4}) {:>+6.1}%  E/KE {:.4}",
            kind.name(),
            plan.total_distance,
            row["D_T_m"].as_f64().unwrap(),
            m.kinetic_energy,
            100.0 * (m.kinetic_energy / ke - 1.0),
            m.energy,
            100.0 * (m.energy / e - 1.0),
            m.energy / m.kinetic_energy
        );
    }
    Ok(())
}
