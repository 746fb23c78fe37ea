//! `regroup report` on a formation of the user's own: every planner's D_T in plans.csv equals
//! what `regroup plan --json` says for the same planner (an independent path to the same plan),
//! the files are there and parse, each flight has a player, and the page renders in a browser.

use std::process::Command;

mod common;
use common::{
    GRID_40_TPS_COLLAPSES, chromium, generated, refused, regroup, stderr, stdout, write_scenario,
};

/// The results.json of the report written to `out`.
fn results_json(out: &std::path::Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("results.json")).unwrap()).unwrap()
}

const HEXAGON: &str = "name = \"my-hexagon\"\n[formation]\n\
    slots = [[0, 0], [3, 0], [6, 0], [1.5, 2.6], [4.5, 2.6], [7.5, 2.6], [0, 5.2], [3, 5.2], [6, 5.2]]\n\
    [failure]\nfailed = [2, 6]\n";

#[test]
fn a_report_for_any_scenario_matches_the_plans_and_renders() {
    let (dir, path) = write_scenario("hexagon.toml", HEXAGON);
    let path = path.to_str().unwrap();
    let out = dir.path().join("report");
    let run = regroup(&[
        "report",
        path,
        "--planners",
        "capt,min-total,doa",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(stdout(&run).contains("capt"), "a summary line per planner");
    let plans = std::fs::read_to_string(out.join("plans.csv")).unwrap();
    let rows: Vec<Vec<&str>> = plans
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 3, "{plans}");
    for row in &rows {
        let planner = row[0];
        let json = regroup(&["plan", path, "--planner", planner, "--json"]);
        let plan: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
        // planner, valid, certified, repair (empty without --safe), D_T, ...
        let d_t: f64 = row[4].parse().unwrap();
        assert!(
            (d_t - plan["total_distance"].as_f64().unwrap()).abs() < 1e-9,
            "{planner}: report {d_t}, plan {}",
            plan["total_distance"]
        );
        assert_eq!(
            row[2],
            plan["separation"]["certified"].to_string(),
            "{planner}"
        );
        let player = std::fs::read_to_string(out.join(format!("players/{planner}.html"))).unwrap();
        assert!(player.contains("window.regroupPlayer"));
    }
    let results = results_json(&out);
    assert_eq!(results["methods"].as_array().unwrap().len(), 3);
    assert_eq!(results["failed"], serde_json::json!([2, 6]));
    let svg = std::fs::read_to_string(out.join("figures/formation.svg")).unwrap();
    assert!(svg.trim_start().starts_with("<svg"));

    // A second run over the report replaces it; a folder that is not a report is refused.
    let again = regroup(&[
        "report",
        path,
        "--planners",
        "capt",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(again.status.success(), "{}", stderr(&again));
    let other = dir.path().join("other");
    std::fs::create_dir(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    refused(&["report", path, "--out", other.to_str().unwrap()], &[]);
    assert!(other.join("notes.txt").exists());

    let Some(browser) = chromium() else {
        assert!(std::env::var_os("CI").is_none(), "CI must have a browser");
        eprintln!("SKIPPED the browser check: no chromium on PATH");
        return;
    };
    let dom = Command::new(browser)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--dump-dom"])
        .arg(format!(
            "--user-data-dir={}",
            dir.path().join("profile").display()
        ))
        .arg(format!("file://{}", out.join("index.html").display()))
        .output()
        .unwrap();
    let dom = String::from_utf8_lossy(&dom.stdout);
    assert!(
        dom.contains("The plans side by side") && dom.contains("<svg"),
        "renders"
    );
}

#[test]
fn paper_points_a_scenario_of_ones_own_to_report() {
    let (_dir, path) = write_scenario("hexagon.toml", HEXAGON);
    refused(
        &["paper", "--cases", path.to_str().unwrap()],
        &["regroup report"],
    );
}

#[test]
fn report_safe_repairs_each_plan_flies_the_stages_and_says_which_or_refuses() {
    // The ring of SAFETY.md: every planner's single move brings drones 1 and 4 within 0.93 m;
    // `plan --safe` delays one of them, and so must the report, per planner.
    let ring = "[formation]\nslots = [[0.92, 0], [0, 0.92], [-0.92, 0], [0, -0.92]]\n\
        [failure]\nfailed = [2, 3]\npositions = [[0.92, 0], [0, 0.92], [-0.92, 0], [0, -0.95]]\n\
        [safety]\ndrone_radius = 0.5\n";
    let (dir, path) = write_scenario("ring.toml", ring);
    let path = path.to_str().unwrap();
    let out = dir.path().join("report");
    let run = regroup(&[
        "report",
        path,
        "--planners",
        "capt,min-total",
        "--safe",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let results = results_json(&out);
    assert_eq!(results["safe"], true);
    assert_eq!(results["reference"], "synchronized");
    for (m, planner) in results["methods"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["capt", "min-total"])
    {
        // The row keeps the planner asked for; the repair says what was flown instead.
        assert_eq!(m["planner"], planner);
        let repair = m["repair"].as_str().unwrap();
        let safe = regroup(&["plan", path, "--planner", planner, "--safe", "--json"]);
        let plan: serde_json::Value = serde_json::from_slice(&safe.stdout).unwrap();
        assert_eq!(plan["repair"]["kind"], "delays");
        assert!(repair.starts_with("delays: "), "{repair}");
        assert!(
            repair.contains(plan["repair"]["description"].as_str().unwrap()),
            "{repair}"
        );
        assert!(stderr(&run).contains(&format!("--safe ({planner}): delays")));
        // Flown stage by stage, the two keep more than 2 r_d apart.
        assert!(m["min_separation"].as_f64().unwrap() > 1.0, "{m}");
        assert!(m["certified"].as_bool().unwrap());
    }
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.contains("--safe repair"));

    // With a failure during the flight the supervisor makes each plan safe; the row describes
    // the plan it flew first (the delayed one, as `plan --safe` has it), not the planner's own.
    let (_event_dir, with_event) = write_scenario(
        "ring-event.toml",
        &format!("{ring}[[failure.events]]\ntime = 1.0\ndrones = [4]\n"),
    );
    let with_event = with_event.to_str().unwrap();
    let out = dir.path().join("report-event");
    let run = regroup(&[
        "report",
        with_event,
        "--planners",
        "capt,min-total",
        "--safe",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let results = results_json(&out);
    for (m, planner) in results["methods"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["capt", "min-total"])
    {
        let safe = regroup(&["plan", path, "--planner", planner, "--safe", "--json"]);
        let plan: serde_json::Value = serde_json::from_slice(&safe.stdout).unwrap();
        let repair = m["repair"]
            .as_str()
            .unwrap_or_else(|| panic!("no repair: {m}"));
        assert!(repair.starts_with("delays: "), "{repair}");
        assert!(m["certified"].as_bool().unwrap(), "{m}");
        assert_eq!(m["total_distance"], plan["total_distance"], "{planner}");
    }

    // The step reference cannot be certified: a usage error, nothing written.
    let step = dir.path().join("step");
    refused(
        &[
            "report",
            path,
            "--safe",
            "--reference",
            "step",
            "--out",
            step.to_str().unwrap(),
        ],
        &[],
    );
    assert!(!step.exists());

    // Slots 1.04 m apart at r_d = 0.5 m: no repair can be certified, the report still shows the
    // plan flown, marked refused, and exits 3; the same with a failure during the flight (the
    // supervisor finds no certified plan either, and the planner's own plans are flown).
    let tight = "[formation]\nslots = [[0, 0], [1.04, 0], [2.08, 0], [1.04, 1.04]]\n\
        [failure]\nfailed = [1]\n[safety]\ndrone_radius = 0.5\n";
    let with_event = format!("{tight}[[failure.events]]\ntime = 1.0\ndrones = [4]\n");
    for (name, text) in [
        ("tight.toml", tight),
        ("tight-event.toml", with_event.as_str()),
    ] {
        let (dir, path) = write_scenario(name, text);
        let out = dir.path().join("report");
        let run = regroup(&[
            "report",
            path.to_str().unwrap(),
            "--planners",
            "capt",
            "--safe",
            "--out",
            out.to_str().unwrap(),
        ]);
        assert_eq!(run.status.code(), Some(3), "{name}: {}", stderr(&run));
        let results = results_json(&out);
        let repair = results["methods"][0]["repair"].as_str().unwrap();
        assert!(
            repair.starts_with("refused: no certified plan"),
            "{name}: {repair}"
        );
        assert!(
            !results["methods"][0]["certified"].as_bool().unwrap(),
            "{name}"
        );
    }
}

/// Under `--reference synchronized` the report's min-energy plans for the reference it is
/// flown with, as `simulate` has it: the least E of the quickest plans, so its D_M is min-max's
/// and its E no more than min-max's (within the table's 2 % and the settling's 1 %). On this
/// ring the step reference's min-energy plan moves one drone much farther (D_M 3x min-max's).
#[test]
fn report_min_energy_follows_the_synchronized_reference() {
    let dir = tempfile::tempdir().unwrap();
    let ring = dir.path().join("ring40.toml");
    let generated = regroup(&[
        "generate",
        "ring",
        "--n",
        "40",
        "--spacing",
        "3",
        "--fail-fraction",
        "0.2",
        "-o",
        ring.to_str().unwrap(),
    ]);
    assert!(generated.status.success(), "{}", stderr(&generated));
    let step = regroup(&[
        "plan",
        ring.to_str().unwrap(),
        "--planner",
        "min-energy",
        "--json",
    ]);
    let step: serde_json::Value = serde_json::from_slice(&step.stdout).unwrap();
    let out = dir.path().join("report");
    let run = regroup(&[
        "report",
        ring.to_str().unwrap(),
        "--planners",
        "min-energy,min-max",
        "--reference",
        "synchronized",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let results = results_json(&out);
    let methods = results["methods"].as_array().unwrap();
    let (energy, quickest) = (&methods[0], &methods[1]);
    assert_eq!(energy["planner"], "min-energy");
    let d_m = |m: &serde_json::Value| m["max_distance"].as_f64().unwrap();
    let (mine, least) = (d_m(energy), d_m(quickest));
    assert!(
        (mine - least).abs() <= 1e-9,
        "D_M {mine} m vs min-max's {least} m"
    );
    let stepped = step["max_distance"].as_f64().unwrap();
    assert!(stepped > 2.0 * least, "step D_M {stepped} m vs {least} m");
    let e = |m: &serde_json::Value| m["energy"].as_f64().unwrap();
    assert!(
        e(energy) <= e(quickest) * 1.03,
        "{} J vs {} J",
        e(energy),
        e(quickest)
    );
}

/// A slot line 0.3 m apart: every chain of moves passes within doa's and toa's 0.5 m
/// line-of-sight clearance of another drone, so both searches find nothing (at once). The
/// default comparison leaves them out and says why (stderr, results.json, the page) instead of
/// failing the report; named with `--planners` their failure fails it, the reason said once.
#[test]
fn the_default_report_leaves_out_a_planner_that_cannot_plan_and_says_why() {
    const LINE: &str = "name = \"tight-line\"\n[formation]\n\
        slots = [[0, 0], [0.3, 0], [0.6, 0], [0.9, 0], [1.2, 0], [1.5, 0]]\n\
        [failure]\nfailed = [1]\n[safety]\ndrone_radius = 0.1\n";
    let (dir, path) = write_scenario("line.toml", LINE);
    let path = path.to_str().unwrap();
    let out = dir.path().join("report");
    let run = regroup(&["report", path, "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    let results = results_json(&out);
    let planned: Vec<&str> = results["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["planner"].as_str().unwrap())
        .collect();
    assert_eq!(
        planned,
        ["tps", "min-total", "min-max", "capt", "min-energy"]
    );
    let left: Vec<(&str, &str)> = results["not_planned"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| {
            (
                m["planner"].as_str().unwrap(),
                m["reason"].as_str().unwrap(),
            )
        })
        .collect();
    assert_eq!(left.len(), 2, "{left:?}");
    for ((planner, reason), expected) in left.iter().zip(["doa", "toa"]) {
        assert_eq!(*planner, expected);
        assert!(reason.contains("blocked by line of sight"), "{reason}");
        assert!(
            stderr(&run).contains(&format!("{expected} left out of the report: {reason}")),
            "{}",
            stderr(&run)
        );
    }
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert_eq!(page.matches("is left out of the comparison").count(), 2);

    let named = regroup(&[
        "report",
        path,
        "--planners",
        "capt,doa",
        "--out",
        dir.path().join("named").to_str().unwrap(),
    ]);
    assert!(!named.status.success());
    assert!(!dir.path().join("named").exists(), "no partial report");
    let said = stderr(&named);
    assert_eq!(
        said.matches("blocked by line of sight").count(),
        1,
        "{said}"
    );
}

/// tps's plan on a fill-first grid of 40 slots, 12 failed, sends two drones to one slot (the
/// known collapse of the paper's method: `plan -p tps` exits 3 and says so). The default
/// comparison leaves tps out with that reason, as it does a planner that cannot plan, and writes
/// the rest; named with `--planners` it fails the report, with nothing written.
#[test]
fn the_default_report_leaves_out_a_plan_that_is_not_valid() {
    let dir = tempfile::tempdir().unwrap();
    let path = &generated(dir.path(), "grid.toml", &GRID_40_TPS_COLLAPSES);
    let tps = regroup(&["plan", path, "--planner", "tps"]);
    assert_eq!(tps.status.code(), Some(3), "{}", stderr(&tps));
    assert!(
        stderr(&tps).contains("is taken by 2 drones"),
        "{}",
        stderr(&tps)
    );

    let out = dir.path().join("report");
    let run = regroup(&["report", path, "--out", out.to_str().unwrap()]);
    assert!(run.status.success(), "{}", stderr(&run));
    let results = results_json(&out);
    let planned: Vec<&str> = results["methods"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["planner"].as_str().unwrap())
        .collect();
    assert!(
        !planned.contains(&"tps") && planned.contains(&"capt"),
        "{planned:?}"
    );
    let left = results["not_planned"].as_array().unwrap();
    let reason = left
        .iter()
        .find(|m| m["planner"] == "tps")
        .and_then(|m| m["reason"].as_str())
        .unwrap_or_else(|| panic!("tps not left out: {left:?}"));
    assert!(reason.contains("is taken by 2 drones"), "{reason}");
    assert!(
        stderr(&run).contains(&format!("tps left out of the report: {reason}")),
        "{}",
        stderr(&run)
    );

    let named_out = dir.path().join("named");
    let named = regroup(&[
        "report",
        path,
        "--planners",
        "tps,capt",
        "--out",
        named_out.to_str().unwrap(),
    ]);
    assert_eq!(named.status.code(), Some(3), "{}", stderr(&named));
    assert!(!named_out.exists(), "no partial report");
}

/// A flight cut off by `--time-limit` is warned of (its E covers only that long), and a limit
/// the flights fit in gives settled flights and no warning; a bad limit names the flag.
#[test]
fn a_report_warns_of_flights_cut_off_by_its_time_limit() {
    let (dir, path) = write_scenario("hexagon.toml", HEXAGON);
    let path = path.to_str().unwrap();
    let report = |limit: &str, name: &str| {
        let out = dir.path().join(name);
        let run = regroup(&[
            "report",
            path,
            "--planners",
            "capt",
            "--reference",
            "synchronized",
            "--time-limit",
            limit,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(run.status.success(), "{}", stderr(&run));
        (results_json(&out), stderr(&run))
    };
    let (cut, said) = report("2", "cut");
    assert!(cut["methods"][0]["settle_time_s"].is_null());
    assert!(
        said.contains("capt's flight did not settle within the 2 s time limit"),
        "{said}"
    );
    let (whole, said) = report("120", "whole");
    let settled = whole["methods"][0]["settle_time_s"].as_f64().unwrap();
    assert!(settled > 2.0, "{settled}");
    assert!(!said.contains("did not settle"), "{said}");
    // The cut flight's E is part of the whole one's.
    let energy = |r: &serde_json::Value| r["methods"][0]["energy"].as_f64().unwrap();
    assert!(energy(&cut) < energy(&whole));
    refused(&["report", path, "--time-limit", "0"], &["--time-limit"]);
}

/// A report folder under a file is the user's path to mend: refused as bad input (exit 2)
/// before anything is planned, not an internal error once the work is done; missing folders on
/// the way are made.
#[test]
fn a_report_under_a_file_is_refused_and_missing_folders_are_made() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let under_file = file.join("sub").join("report");
    refused(
        &[
            "report",
            "paper-s1-c1",
            "--planners",
            "capt",
            "--out",
            under_file.to_str().unwrap(),
        ],
        &["--out", "a-file is a file, not a folder"],
    );
    let nested = dir.path().join("new").join("sub").join("report");
    let run = regroup(&[
        "report",
        "paper-s1-c1",
        "--planners",
        "capt",
        "--out",
        nested.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    assert!(nested.join("index.html").is_file());
}

/// min-energy left out of a default report is said like any planner that could not plan: on
/// stderr, in results.json's `not_planned` and on the page, with the reason that applies (here:
/// a 3D formation under the synchronized reference, where min-energy refuses to plan).
#[test]
fn min_energy_left_out_of_a_default_report_is_recorded_with_its_reason() {
    const STACKED: &str = "name = \"two-levels\"\n[formation]\n\
        slots = [[0, 0, 0], [4, 0, 0], [0, 4, 0], [4, 4, 3], [0, 0, 3], [8, 0, 0]]\n\
        [failure]\nfailed = [2]\n";
    let (dir, path) = write_scenario("stacked.toml", STACKED);
    let out = dir.path().join("report");
    let run = regroup(&[
        "report",
        path.to_str().unwrap(),
        "--reference",
        "synchronized",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(run.status.success(), "{}", stderr(&run));
    let results = results_json(&out);
    assert!(
        results["methods"]
            .as_array()
            .unwrap()
            .iter()
            .all(|m| m["planner"] != "min-energy")
    );
    let left = results["not_planned"].as_array().unwrap();
    let energy = left
        .iter()
        .find(|m| m["planner"] == "min-energy")
        .unwrap_or_else(|| panic!("{left:?}"));
    let reason = energy["reason"].as_str().unwrap();
    assert!(
        reason.contains("synchronized reference") && reason.contains("horizontal plane"),
        "{reason}"
    );
    assert!(
        stderr(&run).contains(&format!("min-energy left out of the report: {reason}")),
        "{}",
        stderr(&run)
    );
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.contains("min-energy"));
    assert_eq!(
        page.matches("is left out of the comparison").count(),
        left.len()
    );
}
