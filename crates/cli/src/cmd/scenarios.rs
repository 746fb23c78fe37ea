//! `regroup scenarios`: the built-in scenarios.

use std::process::ExitCode;

use serde::Serialize;

use super::{number_list, print_json, print_text};
use crate::table::Table;

/// Arguments of `regroup scenarios`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print JSON on stdout instead of a table.
    #[arg(long)]
    json: bool,
}

#[derive(Serialize)]
struct Entry {
    name: String,
    drones: usize,
    failed: Vec<usize>,
    survivors: usize,
    description: Option<String>,
}

/// Lists the built-in scenarios.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let scenarios = regroup_core::builtins()?;
    if args.json {
        let entries: Vec<Entry> = scenarios
            .iter()
            .map(|s| Entry {
                name: s.name().to_owned(),
                drones: s.drone_count(),
                failed: s
                    .failed()
                    .iter()
                    .map(|&d| regroup_core::number(d))
                    .collect(),
                survivors: s.survivor_count(),
                description: s.description().map(str::to_owned),
            })
            .collect();
        print_json(&entries)?;
    } else {
        let mut table = Table::new(&["name", "drones", "failed", "survivors"]);
        for s in &scenarios {
            table.row(vec![
                s.name().to_owned(),
                s.drone_count().to_string(),
                number_list(s.failed()),
                s.survivor_count().to_string(),
            ]);
        }
        print_text(&table.render())?;
        crate::note!(
            "{} built-in scenarios (Tahir et al., Table 2); `regroup show NAME` prints one.",
            scenarios.len()
        );
    }
    Ok(ExitCode::SUCCESS)
}
