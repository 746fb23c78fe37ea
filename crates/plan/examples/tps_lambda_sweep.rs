//! The TPS planner over a sweep of lambda on each of the paper's twelve cases: which slot each
//! survivor gets, D_T, and whether the plan is valid. Large lambdas stiffen the spline until
//! several drones map onto one slot (the paper's Fig. 9 and Table 7).
//!
//! Run: `cargo run --release -p regroup-plan --example tps_lambda_sweep`

use regroup_core::number;
use regroup_plan::{FillPolicy, Planner, Tps};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let lambdas = [
        0.0, 0.01, 0.1, 0.5, 1.0, 2.0, 5.0, 10.0, 100.0, 1e3, 1e4, 1e5,
    ];
    for scenario in regroup_core::builtins()? {
        println!("{}", scenario.name());
        for &lambda in &lambdas {
            let plan = Tps::with_lambda(lambda).plan(&scenario, FillPolicy::First)?;
            let slots: Vec<String> = plan
                .assignment
                .iter()
                .map(|t| format!("{}->{}", number(t.drone), number(t.slot)))
                .collect();
            println!(
                "  lambda {lambda:>7}: D_T {:>8.4}  {}  {}",
                plan.total_distance,
                if plan.valid() { "valid  " } else { "INVALID" },
                slots.join(" ")
            );
        }
    }
    Ok(())
}
