//! `regroup show`: one scenario, for people or as JSON.

use std::process::ExitCode;

use regroup_core::{Scenario, number};
use regroup_plan::json::xyz;
use serde::Serialize;

use super::{number_list, print_json, print_text};
use crate::table::{Table, fixed, wrap};

/// Arguments of `regroup show`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A built-in scenario name (`regroup scenarios` lists them), a .toml or .json file, or `-`
    /// for standard input.
    #[arg(value_name = "SCENARIO")]
    scenario: String,
    /// Print JSON on stdout instead of text.
    #[arg(long)]
    json: bool,
}

/// The JSON form of a scenario: numbers 1-based, coordinates in metres.
#[derive(Serialize)]
struct ScenarioJson<'a> {
    name: &'a str,
    description: Option<&'a str>,
    drones: usize,
    drone_radius: f64,
    min_separation: f64,
    slots: Vec<SlotJson>,
    failed: Vec<usize>,
    survivors: Vec<usize>,
    slots_to_fill: Vec<usize>,
    /// Failures during the flight, 1-based.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    events: Vec<EventJson>,
}

#[derive(Serialize)]
struct EventJson {
    time_s: f64,
    drones: Vec<usize>,
}

#[derive(Serialize)]
struct SlotJson {
    slot: usize,
    position: [f64; 3],
    /// Where drone `slot` is now (its slot unless the file gives positions).
    drone_position: [f64; 3],
    failed: bool,
}

/// Prints one scenario.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let scenario = regroup_core::load(&args.scenario)?;
    if args.json {
        print_json(&to_json(&scenario))?;
    } else {
        print_text(&to_text(&scenario))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn to_json(s: &Scenario) -> ScenarioJson<'_> {
    ScenarioJson {
        name: s.name(),
        description: s.description(),
        drones: s.drone_count(),
        drone_radius: s.drone_radius(),
        min_separation: s.min_separation(),
        slots: s
            .formation()
            .slots()
            .iter()
            .zip(s.positions())
            .enumerate()
            .map(|(k, (slot, at))| SlotJson {
                slot: number(k),
                position: xyz(slot),
                drone_position: xyz(at),
                failed: s.is_failed(k),
            })
            .collect(),
        failed: s.failed().iter().map(|&d| number(d)).collect(),
        survivors: s.survivors().into_iter().map(number).collect(),
        slots_to_fill: (0..s.slots_to_fill()).map(number).collect(),
        events: s
            .events()
            .iter()
            .map(|e| EventJson {
                time_s: e.time_s,
                drones: e.drones.iter().map(|&d| number(d)).collect(),
            })
            .collect(),
    }
}

fn to_text(s: &Scenario) -> String {
    let mut out = format!("{}\n", s.name());
    if let Some(description) = s.description() {
        out.push_str(&wrap(description, 96, "  "));
    }
    out.push_str(&format!(
        "\n{} drones, {} failed, {} surviving; drone radius r_d = {} m, so drones must stay more \
         than {} m apart\n\n",
        s.drone_count(),
        s.failed().len(),
        s.survivor_count(),
        s.drone_radius(),
        s.min_separation()
    ));
    let moved = s.positions() != s.formation().slots();
    let mut header = vec!["slot", "x (m)", "y (m)", "z (m)", "drone"];
    if moved {
        header.extend(["now x (m)", "now y (m)", "now z (m)"]);
    }
    let mut table = Table::new(&header);
    for (k, (slot, at)) in s.formation().slots().iter().zip(s.positions()).enumerate() {
        let status = if s.is_failed(k) { "failed" } else { "survives" };
        let mut row = vec![
            number(k).to_string(),
            fixed(slot.x, 3),
            fixed(slot.y, 3),
            fixed(slot.z, 3),
            format!("{} {status}", number(k)),
        ];
        if moved {
            row.extend([fixed(at.x, 3), fixed(at.y, 3), fixed(at.z, 3)]);
        }
        table.row(row);
    }
    out.push_str(&table.render());
    let n = s.slots_to_fill();
    out.push_str(&format!(
        "\nfailed drones:    {}\nsurviving drones: {}\nslots to fill:    {} (the paper's policy: \
         the {n} survivors take slots 1 to {n})\n",
        number_list(s.failed()),
        number_list(&s.survivors()),
        if n == 1 {
            "1".to_owned()
        } else {
            format!("1-{n}")
        },
    ));
    for e in s.events() {
        out.push_str(&format!(
            "then at t = {} s:   drone(s) {} fail; the rest replan\n",
            e.time_s,
            number_list(&e.drones)
        ));
    }
    out
}
