//! The largest and smallest rotor thrust, as a multiple of the hover thrust per rotor (m g / 4),
//! over every paper case flown by every planner with the paper's step reference: how much of a
//! rotor's range the paper's flights use.
//!
//! Run: `cargo run --release -p regroup-mission --example peak_thrust`

use regroup_plan::{FillPolicy, Planner, PlannerKind};
use regroup_sim::SimParams;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let params = SimParams::default();
    let per_rotor = params.quad.hover_thrust() / 4.0;
    let (mut high, mut low) = ((0.0_f64, String::new()), (f64::INFINITY, String::new()));
    for builtin in regroup_core::BUILTINS {
        let scenario = builtin.load()?;
        for &kind in PlannerKind::ALL {
            let plan = kind.with_defaults().plan(&scenario, FillPolicy::First)?;
            let trace = regroup_mission::simulate(&scenario, &plan, &params)?;
            for d in &trace.drones {
                for t in d.thrusts.iter().flatten() {
                    let what = format!("{} {kind} drone {}", builtin.name, d.drone + 1);
                    if t / per_rotor > high.0 {
                        high = (t / per_rotor, what.clone());
                    }
                    if t / per_rotor < low.0 {
                        low = (t / per_rotor, what);
                    }
                }
            }
        }
    }
    println!("largest rotor thrust  {:.3} x hover ({})", high.0, high.1);
    println!("smallest rotor thrust {:.3} x hover ({})", low.0, low.1);
    Ok(())
}
