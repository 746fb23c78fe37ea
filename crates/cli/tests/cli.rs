//! Runs the real `regroup` binary: the built-in scenarios, and every kind of bad input, which
//! must exit with code 2 and a message naming the file, the key and the reason.

use std::path::{Path, PathBuf};
use std::process::Command;

mod common;
use common::{GRID_40_TPS_COLLAPSES, generated, refused, regroup, stderr, stdout, write_scenario};

/// Runs `regroup show FILE` on `contents` and checks it is rejected as bad input: exit code 2,
/// nothing on stdout, and a message on stderr naming the file and each of `needles`.
fn assert_rejected(file_name: &str, contents: &str, needles: &[&str]) {
    let (_dir, path) = write_scenario(file_name, contents);
    let message = refused(&["show", path.to_str().unwrap()], needles);
    assert!(
        message.contains(path.to_str().unwrap()),
        "the message names the file: {message}"
    );
    assert!(!message.contains("panicked"), "{message}");
}

const FIVE_SLOTS: &str = "[formation]\nslots = [[0, 0], [2, -2], [2, 2], [4, -4], [4, 4]]\n";

fn with_five(rest: &str) -> String {
    format!("{FIVE_SLOTS}{rest}")
}

#[test]
fn scenarios_lists_the_twelve_paper_cases() {
    let output = regroup(&["scenarios"]);
    assert!(output.status.success());
    let text = stdout(&output);
    let names: Vec<&str> = text
        .lines()
        .skip(1)
        .filter_map(|l| l.split_whitespace().next())
        .collect();
    let expected: Vec<String> = (1..=6)
        .flat_map(|s| (1..=2).map(move |c| format!("paper-s{s}-c{c}")))
        .collect();
    assert_eq!(names, expected);

    let output = regroup(&["scenarios", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json.as_array().unwrap().len(), 12);
    assert_eq!(json[11]["drones"], 12);
}

#[test]
fn show_paper_s5_c2_json_has_the_corrected_failure_set() {
    let output = regroup(&["show", "paper-s5-c2", "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["failed"], serde_json::json!([1, 2, 3, 7, 8]));
    assert_eq!(json["survivors"], serde_json::json!([4, 5, 6, 9]));
    assert_eq!(json["slots_to_fill"], serde_json::json!([1, 2, 3, 4]));
    assert_eq!(json["slots"].as_array().unwrap().len(), 9);
    assert_eq!(
        json["slots"][8]["position"],
        serde_json::json!([8.0, 0.0, 10.0])
    );
}

#[test]
fn show_text_names_failed_and_surviving_drones() {
    let output = regroup(&["show", "paper-s1-c1"]);
    assert!(output.status.success());
    let text = stdout(&output);
    assert!(text.contains("failed drones:    1, 5"), "{text}");
    assert!(text.contains("surviving drones: 2, 3, 4"), "{text}");
    assert!(text.contains("slots to fill:    1-3"), "{text}");
}

#[test]
fn a_file_of_ones_own_in_toml_and_json() {
    let (_d, toml) = write_scenario(
        "mine.toml",
        "[formation]\nslots = [[0, 0], [3, 0, 12]]\n[failure]\nfailed = [2]\n",
    );
    let output = regroup(&["show", toml.to_str().unwrap(), "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["name"], "mine", "the name defaults to the file stem");
    assert_eq!(
        json["slots"][1]["position"],
        serde_json::json!([3.0, 0.0, 12.0])
    );

    let (_d, json_path) = write_scenario(
        "mine.json",
        r#"{"formation": {"slots": [[0, 0], [3, 0]]}, "failure": {"failed": []}}"#,
    );
    let output = regroup(&["show", json_path.to_str().unwrap(), "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["survivors"], serde_json::json!([1, 2]));
}

#[test]
fn one_survivor_is_valid() {
    let (_d, path) = write_scenario("one.toml", &with_five("[failure]\nfailed = [1, 2, 3, 5]\n"));
    let output = regroup(&["show", path.to_str().unwrap(), "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["survivors"], serde_json::json!([4]));
    assert_eq!(json["slots_to_fill"], serde_json::json!([1]));
}

#[test]
fn zero_failures_is_valid() {
    let (_d, path) = write_scenario("none.toml", FIVE_SLOTS);
    let output = regroup(&["show", path.to_str().unwrap(), "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["failed"], serde_json::json!([]));
    assert_eq!(json["slots_to_fill"].as_array().unwrap().len(), 5);
}

#[test]
fn missing_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("absent.toml");
    let message = refused(&["show", path.to_str().unwrap()], &["cannot read"]);
    assert!(message.contains(path.to_str().unwrap()), "{message}");
}

#[test]
fn unknown_name() {
    refused(&["show", "paper-s9-c9"], &["paper-s9-c9", "paper-s1-c1"]);
}

#[test]
fn unknown_extension() {
    assert_rejected(
        "swarm.yaml",
        FIVE_SLOTS,
        &["unknown file extension", ".toml or .json"],
    );
}

#[test]
fn toml_syntax_error_gives_the_line() {
    assert_rejected(
        "broken.toml",
        "name = \"x\"\n[formation]\nslots = [[0, 0], [1, 1]\n",
        &[":3:"],
    );
}

#[test]
fn json_syntax_error_gives_the_line() {
    assert_rejected(
        "broken.json",
        "{\n  \"formation\": {\n    \"slots\": [[0, 0]\n",
        &[":4:"],
    );
}

#[test]
fn unknown_key() {
    assert_rejected(
        "extra.toml",
        &with_five("[safety]\ndrone_radius = 0.5\nmargin = 2\n"),
        &["safety.margin", "unknown field", ":5:1:"],
    );
}

#[test]
fn wrong_type() {
    assert_rejected(
        "typed.toml",
        "[formation]\nslots = [[0, \"north\"]]\n",
        &["formation.slots[0][1]", "invalid type"],
    );
}

#[test]
fn slots_empty() {
    assert_rejected(
        "empty.toml",
        "[formation]\nslots = []\n",
        &["formation.slots", "empty"],
    );
}

#[test]
fn slot_with_one_coordinate() {
    assert_rejected(
        "one.toml",
        "[formation]\nslots = [[0, 0], [2, 2], [4, 4], [7]]\n",
        &["formation.slots[3]", "1 coordinate"],
    );
}

#[test]
fn slot_with_four_coordinates() {
    assert_rejected(
        "four.toml",
        "[formation]\nslots = [[0, 0], [2, 2, 10, 1]]\n",
        &["formation.slots[1]", "4 coordinates"],
    );
}

#[test]
fn nan_coordinate() {
    assert_rejected(
        "nan.toml",
        "[formation]\nslots = [[0, 0], [nan, 2]]\n",
        &["formation.slots[1][0]", "finite"],
    );
}

#[test]
fn infinite_coordinate() {
    assert_rejected(
        "inf.toml",
        "[formation]\nslots = [[0, 0], [2, -inf]]\n",
        &["formation.slots[1][1]", "finite"],
    );
}

#[test]
fn out_of_range_json_number() {
    assert_rejected(
        "huge.json",
        r#"{"formation": {"slots": [[0, 0], [1e999, 0]]}}"#,
        &["formation.slots[1][0]", "out of range"],
    );
}

#[test]
fn infinite_position() {
    assert_rejected(
        "pos.toml",
        "[formation]\nslots = [[0, 0], [4, 0]]\n[failure]\npositions = [[0, 0], [inf, 0]]\n",
        &["failure.positions[1][0]", "finite"],
    );
}

#[test]
fn slots_closer_than_twice_the_radius() {
    assert_rejected(
        "close.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [0.6, 0.6]]\n[safety]\ndrone_radius = 0.5\n",
        &[
            "formation.slots[2]",
            "slot 3 is 0.8485 m from slot 1",
            "2 r_d = 1 m",
        ],
    );
}

#[test]
fn failed_number_zero() {
    assert_rejected(
        "zero.toml",
        &with_five("[failure]\nfailed = [0]\n"),
        &["failure.failed[0]", "no drone 0", "1 to 5"],
    );
}

#[test]
fn failed_number_beyond_the_slots() {
    assert_rejected(
        "six.toml",
        &with_five("[failure]\nfailed = [1, 6]\n"),
        &["failure.failed[1]", "no drone 6", "1 to 5"],
    );
}

#[test]
fn failed_number_repeated() {
    assert_rejected(
        "twice.toml",
        &with_five("[failure]\nfailed = [2, 4, 2]\n"),
        &["failure.failed[2]", "drone 2 is listed twice"],
    );
}

#[test]
fn every_drone_failed() {
    assert_rejected(
        "all.toml",
        &with_five("[failure]\nfailed = [5, 4, 3, 2, 1]\n"),
        &["failure.failed", "all 5 drones have failed"],
    );
}

#[test]
fn positions_of_the_wrong_length() {
    assert_rejected(
        "short.toml",
        &with_five("[failure]\nfailed = [1]\npositions = [[2, -2], [2, 2], [4, -4], [4, 4]]\n"),
        &["failure.positions", "has 4 entries", "all 5"],
    );
}

#[test]
fn negative_drone_radius() {
    assert_rejected(
        "negative.toml",
        &with_five("[safety]\ndrone_radius = -0.5\n"),
        &["safety.drone_radius", "positive", "-0.5"],
    );
}

#[test]
fn zero_drone_radius() {
    assert_rejected(
        "zero-radius.json",
        r#"{"formation": {"slots": [[0, 0]]}, "safety": {"drone_radius": 0}}"#,
        &["safety.drone_radius", "positive"],
    );
}

#[test]
fn bad_arguments_exit_2() {
    refused(&["show"], &[]);
    refused(&["no-such-command"], &[]);
}

#[test]
fn help_and_version() {
    let output = regroup(&["--version"]);
    assert!(output.status.success());
    assert!(stdout(&output).starts_with("regroup "));
    for command in ["scenarios", "show"] {
        let output = regroup(&[command, "--help"]);
        assert!(output.status.success());
        assert!(
            stdout(&output).contains("Example"),
            "{command} --help has an example"
        );
    }
}

#[test]
fn builtins_work_from_any_directory() {
    let dir = tempfile::tempdir().unwrap();
    let output = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(["show", "paper-s6-c2", "--json"])
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(Path::new(env!("CARGO_BIN_EXE_regroup")).is_absolute());
}

#[test]
fn plan_json_has_the_documented_fields() {
    let output = regroup(&["plan", "paper-s1-c2", "--planner", "doa", "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    for key in [
        "planner",
        "scenario",
        "valid",
        "assignment",
        "moves",
        "total_distance",
        "max_distance",
        "sum_squared_distance",
        "planning_time_s",
    ] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    assert_eq!(json["planner"], "doa");
    assert_eq!(json["valid"], true);
    // Every survivor (1, 3, 4, 5) is in the assignment, 1-based; the paper's DOA moves drone 5
    // to slot 2, D_T = 2 sqrt 10 = 6.3246 m (Table 6).
    assert_eq!(json["assignment"].as_array().unwrap().len(), 4);
    assert_eq!(json["moves"][0]["drone"], 5);
    assert_eq!(json["moves"][0]["slot"], 2);
    let d_t = json["total_distance"].as_f64().unwrap();
    assert!((d_t - 2.0 * 10.0_f64.sqrt()).abs() < 1e-12);
}

#[test]
fn plan_list_names_all_seven_planners() {
    let output = regroup(&["plan", "--list"]);
    assert!(output.status.success());
    let text = stdout(&output);
    for name in common::PLANNERS {
        assert!(text.lines().any(|l| l.starts_with(name)), "{name}");
    }
}

#[test]
fn plan_refusals_exit_2() {
    for args in [
        &["plan", "paper-s1-c1", "--planner", "doa", "--fill", "best"][..],
        &["plan", "paper-s1-c1", "--planner", "capt", "--lambda", "1"],
        &["plan", "paper-s1-c1", "--planner", "nope"],
        &["plan", "paper-s1-c1", "--planner", "tps", "--lambda", "-1"],
        &["plan", "--list", "paper-s1-c1"],
    ] {
        let message = refused(args, &[]);
        assert!(!message.contains("panicked"));
    }
}

#[test]
fn an_invalid_tps_plan_is_reported_not_repaired() {
    let output = regroup(&[
        "plan",
        "paper-s3-c2",
        "--planner",
        "tps",
        "--lambda",
        "1000",
        "--json",
    ]);
    // Issue 14: printed in full, but exit 3 (it exited 0, so scripts could not tell).
    assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(json["valid"], false);
    assert!(stderr(&output).contains("not valid"));
}

#[test]
fn simulate_json_has_the_documented_metrics_and_a_csv_trace() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("trace.csv");
    let output = regroup(&[
        "simulate",
        "paper-s1-c1",
        "--planner",
        "doa",
        "--json",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    for key in ["planner", "scenario", "assignment", "metrics"] {
        assert!(json.get(key).is_some(), "missing {key}");
    }
    let m = &json["metrics"];
    for key in [
        "min_separation",
        "min_separation_pair",
        "pair_min_distance",
        "distance_flown",
        "distance_planned",
        "max_distance",
        "kinetic_energy",
        "energy",
        "settle_time_s",
    ] {
        assert!(m.get(key).is_some(), "missing metrics.{key}");
    }
    // Three survivors, three pairs; the paper's D_T for swarm 1 case 1.
    assert_eq!(m["pair_min_distance"].as_array().unwrap().len(), 3);
    assert!((m["distance_planned"].as_f64().unwrap() - 5.6569).abs() < 1e-4);

    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("t,drone,slot,x,y,z,vx,vy,vz,power"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert!(
        rows.iter()
            .all(|r| r.len() == 10 && r.iter().all(|v| v.is_finite()))
    );
    // Three drones per sample, 100 Hz, up to the settling time.
    let settle = m["settle_time_s"].as_f64().unwrap();
    assert_eq!(rows.len(), 3 * ((settle * 100.0).round() as usize + 1));
}

#[test]
fn simulate_is_byte_identical_with_one_and_two_threads() {
    let run = |threads: &str| {
        Command::new(env!("CARGO_BIN_EXE_regroup"))
            .args(["simulate", "paper-s6-c1", "--planner", "toa", "--json"])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap()
    };
    let (one, two) = (run("1"), run("2"));
    assert!(one.status.success() && two.status.success());
    assert_eq!(one.stdout, two.stdout);
}

/// The sparse solver (from 400 survivors) and its certificate run their rows in parallel: the
/// plan must not depend on the thread count.
#[test]
fn large_plans_are_identical_with_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("random.toml");
    let file = file.to_str().unwrap();
    let output = regroup(&[
        "generate",
        "random",
        "--n",
        "700",
        "--spacing",
        "3",
        "--fail-fraction",
        "0.1",
        "--seed",
        "5",
        "-o",
        file,
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    for planner in ["min-total", "capt", "min-max"] {
        let one = plan_with_threads(file, planner, "1");
        assert_eq!(one["assignment"].as_array().unwrap().len(), 630);
        assert_eq!(one, plan_with_threads(file, planner, "2"), "{planner}");
    }
}

/// `regroup plan FILE --planner P --json` with `threads` rayon threads, without its timing.
fn plan_with_threads(file: &str, planner: &str, threads: &str) -> serde_json::Value {
    let output = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(["plan", file, "--planner", planner, "--json"])
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", stderr(&output));
    let mut json: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    json.as_object_mut().unwrap().remove("planning_time_s");
    json
}

#[test]
fn simulate_refusals_exit_2_and_leave_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("never.csv");
    refused(
        &[
            "simulate",
            "paper-s1-c1",
            "--dt",
            "0.1",
            "--trace",
            csv.to_str().unwrap(),
        ],
        &["dt"],
    );
    assert!(!csv.exists());
    let output = regroup(&[
        "simulate",
        "paper-s3-c2",
        "--planner",
        "tps",
        "--lambda",
        "1000",
    ]);
    // An invalid plan is not flown; the run found no acceptable result: exit 3.
    assert_eq!(output.status.code(), Some(3));
    assert!(stderr(&output).contains("not valid"));
}

#[test]
fn generate_writes_a_valid_scenario_that_show_reads() {
    let dir = tempfile::tempdir().unwrap();
    for (shape, file) in [
        ("grid", "g.toml"),
        ("ring", "r.json"),
        ("random", "x.toml"),
        ("sphere", "s.json"),
    ] {
        let path = dir.path().join(file);
        let output = regroup(&[
            "generate",
            shape,
            "--n",
            "200",
            "--fail-fraction",
            "0.25",
            "-o",
            path.to_str().unwrap(),
        ]);
        assert!(output.status.success(), "{shape}: {}", stderr(&output));
        let shown = regroup(&["show", path.to_str().unwrap(), "--json"]);
        assert!(shown.status.success(), "{}", stderr(&shown));
        let json: serde_json::Value = serde_json::from_slice(&shown.stdout).unwrap();
        assert_eq!(json["drones"], 200);
        assert_eq!(json["failed"].as_array().unwrap().len(), 50);
    }
    // Too tight for 2 r_d: refused, nothing written.
    let path = dir.path().join("tight.toml");
    // Said in terms of the flag, not of the keys of a file the user never wrote.
    refused(
        &[
            "generate",
            "grid",
            "--n",
            "10",
            "--spacing",
            "0.5",
            "-o",
            path.to_str().unwrap(),
        ],
        &["--spacing must be more than 1 m"],
    );
    assert!(!path.exists());
}

#[test]
fn bench_reports_every_planner_and_size() {
    let output = regroup(&[
        "bench",
        "--n",
        "20,50",
        "--planner",
        "min-total,capt",
        "--repeat",
        "1",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(rows.len(), 4);
    // capt minimises the sum of squares, min-total the sum: each is best at its own objective.
    for pair in rows.chunks(2) {
        assert!(pair[0]["total_distance"].as_f64() <= pair[1]["total_distance"].as_f64());
        assert!(
            pair[1]["sum_squared_distance"].as_f64() <= pair[0]["sum_squared_distance"].as_f64()
        );
    }
    refused(&["bench", "--n", "0"], &[]);
}

/// `bench --scenario` times given scenarios: min-total's D_T on paper-s1-c1 against brute force
/// over every assignment of its survivors to the first slots, and the search timed apart.
#[test]
fn bench_times_given_scenarios() {
    let output = regroup(&[
        "bench",
        "--scenario",
        "paper-s1-c1",
        "--planner",
        "min-total",
        "--repeat",
        "1",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(rows.len(), 1);
    assert_eq!(rows[0]["scenario"], "paper-s1-c1");
    let scenario = regroup_core::load("paper-s1-c1").unwrap();
    let survivors = scenario.survivors();
    let slots = &scenario.formation().slots()[..survivors.len()];
    fn best(drones: &[regroup_core::Point], slots: &[regroup_core::Point], used: u32) -> f64 {
        let Some((first, rest)) = drones.split_first() else {
            return 0.0;
        };
        (0..slots.len())
            .filter(|s| used & (1 << s) == 0)
            .map(|s| (slots[s] - first).norm() + best(rest, slots, used | 1 << s))
            .fold(f64::INFINITY, f64::min)
    }
    let starts: Vec<regroup_core::Point> =
        survivors.iter().map(|&d| scenario.positions()[d]).collect();
    let brute = best(&starts, slots, 0);
    let reported = rows[0]["total_distance"].as_f64().unwrap();
    assert!(
        (reported - brute).abs() <= 1e-9 * brute,
        "{reported} vs {brute}"
    );
    let search = rows[0]["median_solve_time_s"].as_f64().unwrap();
    let whole = rows[0]["median_time_s"].as_f64().unwrap();
    assert!(search > 0.0 && whole > 0.0);
    refused(
        &["bench", "--scenario", "no-such-scenario"],
        &["no-such-scenario"],
    );
}

/// tps's plan on a fill-first grid of 40 slots, 12 failed, sends two drones to one slot (`plan
/// -p tps` refuses it, exit 3): `bench` marks it not valid, in the table and the JSON, and warns
/// that its totals (a sum of squares below capt's proven least) are not comparable. A planner
/// that cannot plan a scenario names the scenario.
#[test]
fn bench_marks_a_plan_that_is_not_valid() {
    let dir = tempfile::tempdir().unwrap();
    let path = &generated(dir.path(), "grid.toml", &GRID_40_TPS_COLLAPSES);
    let tps = regroup(&["plan", path, "--planner", "tps"]);
    assert_eq!(tps.status.code(), Some(3), "{}", stderr(&tps));
    let run = |json: bool| {
        let mut args = vec![
            "bench",
            "--scenario",
            path,
            "--planner",
            "capt,tps",
            "--repeat",
            "1",
        ];
        if json {
            args.push("--json");
        }
        let output = regroup(&args);
        assert!(output.status.success(), "{}", stderr(&output));
        output
    };
    let output = run(true);
    let rows: Vec<serde_json::Value> = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(
        (rows[0]["planner"].as_str(), rows[0]["valid"].as_bool()),
        (Some("capt"), Some(true))
    );
    assert_eq!(
        (rows[1]["planner"].as_str(), rows[1]["valid"].as_bool()),
        (Some("tps"), Some(false))
    );
    assert!(
        stderr(&output).contains("grid-40, tps: the plan is not valid (slot"),
        "{}",
        stderr(&output)
    );
    let table = stdout(&run(false));
    let tps_line = table.lines().find(|l| l.contains(" tps ")).unwrap();
    assert!(tps_line.contains(" NO "), "{table}");

    // min-energy refuses a formation out of the plane beyond 40,000 distinct moves (a sphere's
    // pairs are nearly all moves of their own): named.
    let cube = dir.path().join("cube.toml");
    let cube = cube.to_str().unwrap();
    let made = regroup(&[
        "generate",
        "sphere",
        "--n",
        "400",
        "--spacing",
        "4",
        "-o",
        cube,
    ]);
    assert!(made.status.success(), "{}", stderr(&made));
    refused(
        &["bench", "--scenario", cube, "--planner", "min-energy"],
        &["scenario sphere-400, min-energy:"],
    );
}

/// On a 27-slot lattice min-total's plan is certified (for synchronized straight moves) yet
/// collides when flown with the default step reference: `simulate` says why both hold and what
/// to fly; with `--reference synchronized` the same plan flies clear.
#[test]
fn a_certified_plan_that_collides_under_the_step_reference_is_explained() {
    let dir = tempfile::tempdir().unwrap();
    let path = &generated(
        dir.path(),
        "lattice.toml",
        &[
            "lattice",
            "--n",
            "27",
            "--spacing",
            "4",
            "--fail-fraction",
            "0.15",
            "--seed",
            "1",
        ],
    );
    let plan = regroup(&["plan", path, "--planner", "min-total", "--json"]);
    let plan: serde_json::Value = serde_json::from_slice(&plan.stdout).unwrap();
    assert_eq!(plan["separation"]["certified"], true, "{plan}");
    let step = regroup(&["simulate", path, "--planner", "min-total"]);
    assert_eq!(step.status.code(), Some(3), "{}", stderr(&step));
    let said = stderr(&step);
    assert!(said.contains("warning: collision"), "{said}");
    assert!(
        said.contains("certified for synchronized straight moves; this flight used the step"),
        "{said}"
    );
    let synchronized = regroup(&[
        "simulate",
        path,
        "--planner",
        "min-total",
        "--reference",
        "synchronized",
    ]);
    assert!(synchronized.status.success(), "{}", stderr(&synchronized));
    assert!(!stderr(&synchronized).contains("certified for"));
}

/// Stopped by Ctrl-C (SIGINT) or SIGTERM while it writes `--trace`, `simulate` leaves neither
/// the trace nor the hidden file it was writing it into, and ends by that signal. (The signal is sent once
/// the hidden file is seen: writing 800 drones' trace takes a second or more.)
#[cfg(unix)]
#[test]
fn a_run_stopped_while_writing_leaves_no_partial_file() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = generated(
        dir.path(),
        "random.toml",
        &["random", "--n", "800", "--failure", "cluster"],
    );
    for signal in ["-INT", "-TERM"] {
        let out = tempfile::tempdir().unwrap();
        let mut child = common::regroup_command()
            .args(["simulate", &scenario, "--trace", "trace.csv", "-q"])
            .current_dir(out.path())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let writing = || {
            std::fs::read_dir(out.path()).unwrap().any(|e| {
                e.unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with(".regroup-")
            })
        };
        let started = std::time::Instant::now();
        while !writing() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "finished before it was seen writing"
            );
            assert!(started.elapsed().as_secs() < 120, "never seen writing");
            std::thread::sleep(std::time::Duration::from_millis(1));
        }
        let killed = Command::new("kill")
            .args([signal, &child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        // Ended by the signal itself (after the clean-up), as a shell expects: a loop of runs
        // stops at Ctrl-C.
        use std::os::unix::process::ExitStatusExt as _;
        let number = if signal == "-INT" { 2 } else { 15 };
        assert_eq!(status.signal(), Some(number), "{signal}: {status:?}");
        let left: Vec<_> = std::fs::read_dir(out.path()).unwrap().collect();
        assert!(left.is_empty(), "{signal}: {left:?}");
    }
}

/// A swarm with more than 50 pairs: the text lists the 20 closest, least first (those of the
/// JSON's full list), and says how many there are; a paper case lists every pair.
#[test]
fn simulate_text_lists_the_closest_pairs_of_a_large_swarm() {
    let dir = tempfile::tempdir().unwrap();
    let path = &generated(dir.path(), "grid.toml", &["grid", "--n", "30"]);
    let json = regroup(&["simulate", path, "--json", "-q"]);
    let json: serde_json::Value = serde_json::from_slice(&json.stdout).unwrap();
    let mut all: Vec<(f64, u64, u64)> = json["metrics"]["pair_min_distance"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            (
                p["distance"].as_f64().unwrap(),
                p["p"].as_u64().unwrap(),
                p["q"].as_u64().unwrap(),
            )
        })
        .collect();
    assert!(all.len() > 50, "{}", all.len());
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then((a.1, a.2).cmp(&(b.1, b.2))));
    let text = stdout(&regroup(&["simulate", path, "-q"]));
    let rows: Vec<(u64, u64)> = text
        .lines()
        .skip(3)
        .take_while(|l| !l.starts_with('('))
        .map(|l| {
            let f: Vec<&str> = l.split_whitespace().collect();
            (f[0].parse().unwrap(), f[1].parse().unwrap())
        })
        .collect();
    let closest: Vec<(u64, u64)> = all.iter().take(20).map(|p| (p.1, p.2)).collect();
    assert_eq!(rows, closest, "{text}");
    assert!(
        text.contains(&format!("(the 20 closest of {} pairs", all.len())),
        "{text}"
    );
    let paper = stdout(&regroup(&["simulate", "paper-s6-c2", "-q"]));
    assert!(!paper.contains("closest of"), "{paper}");
}

/// A built-in case with a failure during the flight appended.
fn with_event(builtin: &str, time: f64, drone: usize) -> (tempfile::TempDir, PathBuf) {
    let text = regroup_core::find_builtin(builtin).unwrap().toml;
    write_scenario(
        "event.toml",
        &format!("{text}\n[[failure.events]]\ntime = {time}\ndrones = [{drone}]\n"),
    )
}

#[test]
fn simulate_replans_after_a_failure_during_the_flight() {
    let (_dir, path) = with_event("paper-s3-c1", 2.0, 2);
    let run = |threads: &str| {
        Command::new(env!("CARGO_BIN_EXE_regroup"))
            .args(["simulate", path.to_str().unwrap(), "--planner", "capt"])
            .args(["--reference", "synchronized", "--json"])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap()
    };
    let (one, two) = (run("1"), run("2"));
    assert!(one.status.success(), "{}", stderr(&one));
    assert_eq!(one.stdout, two.stdout, "same bytes with 1 and 2 threads");

    // The trace: drone 2's rows stop at 2 s; the slots flown to change there.
    let csv = path.with_file_name("event.csv");
    let traced = regroup(&[
        "simulate",
        path.to_str().unwrap(),
        "--reference",
        "synchronized",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(traced.status.success(), "{}", stderr(&traced));
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    // Drone and slot numbers are whole numbers in the CSV.
    let whole = |v: f64| v.round() as u64;
    let last_of_2 = rows
        .iter()
        .filter(|r| whole(r[1]) == 2)
        .map(|r| r[0])
        .fold(0.0, f64::max);
    assert!(
        (last_of_2 - 2.0).abs() < 1e-9,
        "drone 2 last at {last_of_2} s"
    );
    let slot_at = |drone: u64, t: f64| {
        rows.iter()
            .find(|r| whole(r[1]) == drone && (r[0] - t).abs() < 1e-9)
            .map(|r| whole(r[2]))
            .unwrap()
    };
    // Before the failure four survivors fill slots 1-4; after it three fill 1-3, so someone
    // headed for slot 4 is sent elsewhere.
    let before: Vec<u64> = [2, 4, 5, 7].iter().map(|&d| slot_at(d, 1.0)).collect();
    let after: Vec<u64> = [4, 5, 7].iter().map(|&d| slot_at(d, 3.0)).collect();
    assert!(
        before.contains(&4) && !after.contains(&4),
        "{before:?} {after:?}"
    );
    assert!(stderr(&one).contains("t = 2 s: drone(s) 2 failed; replanned with capt"));
    let json: serde_json::Value = serde_json::from_slice(&one.stdout).unwrap();
    let replans = json["replans"].as_array().unwrap();
    assert_eq!(replans.len(), 1);
    assert_eq!(replans[0]["failed"], serde_json::json!([2]));
    // Swarm 3 case 1 loses drones 1, 3 and 6 at t = 0 and drone 2 at 2 s: three remain, for
    // slots 1 to 3.
    let slots: Vec<u64> = replans[0]["assignment"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["slot"].as_u64().unwrap())
        .collect();
    assert_eq!(slots.len(), 3);
    assert!(slots.iter().all(|s| (1..=3).contains(s)));
    assert!(json["metrics"]["settled"].as_bool().unwrap());
    assert!(json["metrics"]["min_separation"].as_f64().unwrap() > 1.0);
}

#[test]
fn safe_replaces_an_uncertified_plan_or_refuses_the_step_reference() {
    // min-total's tie on swarm 2 case 1 sends two drones head on: not certified.
    let plain = regroup(&["plan", "paper-s2-c1", "--planner", "min-total", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert_eq!(json["separation"]["certified"], false);
    assert_eq!(
        json["separation"]["worst"]["drones"],
        serde_json::json!([5, 6])
    );
    // The margin rule is the documented one, and the worst pair's margin follows it: drone 6
    // flies through hovering drone 5, so their relative move is drone 6's move, the longest.
    let rule = &json["separation"]["margin_rule"];
    assert_eq!(
        (rule["base"].as_f64(), rule["per_speed"].as_f64()),
        (Some(0.05), Some(0.3))
    );
    assert_eq!(
        (rule["cap"].as_f64(), rule["peak_speed"].as_f64()),
        (Some(0.25), Some(1.0))
    );
    // A drone that keeps its place is not among the moves: its displacement is zero.
    let displacement = |drone: u64| -> [f64; 3] {
        json["moves"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["drone"].as_u64() == Some(drone))
            .map_or([0.0; 3], |m| {
                let at = |key: &str, k: usize| m[key][k].as_f64().unwrap();
                [0, 1, 2].map(|k| at("to", k) - at("from", k))
            })
    };
    let (d5, d6) = (displacement(5), displacement(6));
    let relative = (0..3).map(|k| (d5[k] - d6[k]).powi(2)).sum::<f64>().sqrt();
    let longest = json["max_distance"].as_f64().unwrap();
    let expected = (0.05 + 0.3 * relative / longest).min(0.25);
    let margin = json["separation"]["worst"]["margin"].as_f64().unwrap();
    assert!((margin - expected).abs() < 1e-9, "{margin} vs {expected}");
    assert_eq!(json["separation"]["margin"].as_f64(), Some(margin));

    let safe = regroup(&["plan", "paper-s2-c1", "-p", "min-total", "--safe", "--json"]);
    assert!(safe.status.success(), "{}", stderr(&safe));
    let json: serde_json::Value = serde_json::from_slice(&safe.stdout).unwrap();
    assert_eq!(json["planner"], "capt");
    assert_eq!(json["separation"]["certified"], true);
    assert_eq!(json["repair"]["kind"], "capt");
    assert!(
        json["repair"]["description"]
            .as_str()
            .unwrap()
            .contains("replaced by the capt plan")
    );
    assert!(stderr(&safe).contains("--safe: the min-total plan is not certified"));

    refused(
        &["simulate", "paper-s2-c1", "--safe", "--reference", "step"],
        &["--safe certifies synchronized"],
    );
}

/// Regression (issue 13): a search budget too small for the replan after a failure during the
/// flight exited 1, "internal error", although the same cause at t = 0 exited 2. Issue 14: the
/// search ran as asked and found nothing within its budget, which is not bad input either: both
/// exit 3, "ran, but no acceptable result".
#[test]
fn search_budget_exhaustion_exits_3_at_t0_and_at_a_replan() {
    let (_dir, path) = write_scenario(
        "s1c2-events.toml",
        "[formation]\nslots = [[0, 0], [-2, 2], [2, 2], [-4, 4], [4, 4]]\n\
         [failure]\nfailed = [2]\n\
         [[failure.events]]\ntime = 2.0\ndrones = [1]\n",
    );
    let file = path.to_str().unwrap();
    // Swarm 1 case 2's doa search needs a handful of nodes at t = 0 (budget 6 is enough) and
    // more at the replan from mid-flight positions.
    let at_start = regroup(&["simulate", file, "--planner", "doa", "--budget", "2"]);
    assert_eq!(at_start.status.code(), Some(3), "{}", stderr(&at_start));
    assert!(
        !stderr(&at_start).contains("replanning"),
        "{}",
        stderr(&at_start)
    );
    assert!(stderr(&at_start).contains("explored more than 2 nodes"));
    // The message points to the exact planners, capt among them.
    assert!(stderr(&at_start).contains("capt"), "{}", stderr(&at_start));
    let plan = regroup(&["plan", "paper-s6-c2", "--planner", "doa", "--budget", "2"]);
    assert_eq!(plan.status.code(), Some(3), "{}", stderr(&plan));

    let planned = regroup(&["plan", file, "--planner", "doa", "--budget", "6"]);
    assert!(planned.status.success(), "{}", stderr(&planned));
    let at_replan = regroup(&["simulate", file, "--planner", "doa", "--budget", "6"]);
    assert_eq!(at_replan.status.code(), Some(3), "{}", stderr(&at_replan));
    let message = stderr(&at_replan);
    assert!(
        message.contains("replanning after the failure at t = 2 s failed")
            && message.contains("explored more than 6 nodes"),
        "{message}"
    );
    assert!(stdout(&at_replan).is_empty());
}

/// Issue 14: a move that cannot be flown is refused up front, with exit 2 and the reason (it used
/// to fly and report "diverged", exit 1); a long one that can is flown and settles.
#[test]
fn rotors_that_cannot_lift_the_drone_exit_2_and_a_long_step_settles() {
    let (_dir, path) = write_scenario(
        "far.toml",
        "[formation]\nslots = [[0, 0], [25, 0]]\n[failure]\nfailed = [1]\n",
    );
    let file = path.to_str().unwrap();
    refused(
        &["simulate", file, "--thrust-to-weight", "0.9"],
        &["--thrust-to-weight", "lift"],
    );
    let flown = regroup(&["simulate", file, "--json", "--sample-rate", "10"]);
    assert!(flown.status.success(), "{}", stderr(&flown));
    let json: serde_json::Value = serde_json::from_slice(&flown.stdout).unwrap();
    assert_eq!(json["metrics"]["settled"], true);
}

/// Issue 14: `--lambda -1` and `--dt -0.001` got clap's "unexpected argument '-1'; use '-- -1'",
/// wrong advice; a negative value is now taken as a value and refused by the option's own rule.
#[test]
fn negative_values_are_refused_by_their_own_rule() {
    for (args, rule) in [
        (
            &["plan", "paper-s1-c1", "--planner", "tps", "--lambda", "-1"][..],
            "--lambda must be a finite number >= 0, not -1",
        ),
        (
            &["simulate", "paper-s1-c1", "--dt", "-0.001"][..],
            "--dt must be in (0, 0.005]",
        ),
    ] {
        let message = refused(args, &[rule]);
        assert!(!message.contains("unexpected argument"));
    }
}

/// Issue 14: a failure event after `--time-limit` was dropped silently; `simulate --safe --json`
/// had no `repair` key although `plan --safe --json` has one.
#[test]
fn late_events_are_reported_and_safe_json_says_what_was_repaired() {
    let (_dir, path) = write_scenario(
        "late.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [0, 4], [4, 4]]\n[failure]\nfailed = [1]\n\
         [[failure.events]]\ntime = 50.0\ndrones = [2]\n",
    );
    let file = path.to_str().unwrap();
    let output = regroup(&["simulate", file, "--time-limit", "20"]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("drone(s) 2 at t = 50 s did not happen"),
        "{}",
        stderr(&output)
    );
    // Paper swarm 2 case 1's min-total plan is not certified (a head-on swap): --safe replaces it.
    let safe = regroup(&[
        "simulate",
        "paper-s2-c1",
        "--planner",
        "min-total",
        "--safe",
        "--json",
    ]);
    assert!(safe.status.success(), "{}", stderr(&safe));
    let json: serde_json::Value = serde_json::from_slice(&safe.stdout).unwrap();
    let repair = json["repair"]["description"].as_str().unwrap_or_default();
    assert!(repair.contains("replaced by the capt plan"), "{json}");
    assert_eq!(json["repair"]["kind"], "capt", "{json}");
    let plain = regroup(&["simulate", "paper-s2-c1", "--planner", "capt", "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&plain.stdout).unwrap();
    assert!(json.get("repair").is_none(), "no --safe, no repair key");
}

/// Issue 15: the coarse-to-fine start (capt) and the staying survivors (min-total) on a
/// formation that must close ranks give the same plan with 1 and 2 threads.
#[test]
fn fill_first_plans_are_identical_with_one_and_two_threads() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("grid.toml");
    let file = file.to_str().unwrap();
    let output = regroup(&["generate", "grid", "--n", "3000", "-o", file]);
    assert!(output.status.success(), "{}", stderr(&output));
    for planner in ["capt", "min-total"] {
        let one = plan_with_threads(file, planner, "1");
        assert_eq!(one["assignment"].as_array().unwrap().len(), 2700);
        assert_eq!(one, plan_with_threads(file, planner, "2"), "{planner}");
    }
}

/// Issue 15: `generate --failure cluster` fails one contiguous region (the core's test checks
/// the region against brute force); the file says so and reads back.
#[test]
fn generate_can_fail_one_cluster() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("cluster.toml");
    let file = file.to_str().unwrap();
    let output = regroup(&[
        "generate",
        "grid",
        "--n",
        "100",
        "--failure",
        "cluster",
        "-o",
        file,
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let shown = regroup(&["show", file, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&shown.stdout).unwrap();
    assert_eq!(json["failed"].as_array().unwrap().len(), 10);
    assert!(
        std::fs::read_to_string(file)
            .unwrap()
            .contains("in one cluster")
    );
    refused(
        &[
            "generate",
            "grid",
            "--n",
            "9",
            "--failure",
            "everywhere",
            "-o",
            file,
        ],
        &[],
    );
}

/// Issue 15: `bench --layout` times formations whose survivors must close ranks.
#[test]
fn bench_times_the_closing_ranks_layouts() {
    for (layout, name, survivors) in [
        ("fill-first", "fill-first-500", 450),
        ("cluster", "cluster-500", 450),
        ("fill-first-30", "fill-first-30-500", 350),
        ("sphere", "sphere-500", 450),
        ("ring", "ring-500", 450),
    ] {
        let output = regroup(&[
            "bench",
            "--layout",
            layout,
            "--n",
            "500",
            "--planner",
            "capt",
            "--repeat",
            "1",
            "--json",
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        let rows: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
        assert_eq!(rows[0]["scenario"], name);
        // 10 % (30 %) of 500 failed: 450 (350) survivors fill slots 1..450 (1..350).
        assert_eq!(rows[0]["n"], survivors);
    }
    refused(
        &["bench", "--layout", "cluster", "--scenario", "paper-s1-c1"],
        &[],
    );
}

/// Issue 19: where neither the plan asked for nor capt's is certified, `--safe` repairs with
/// start delays or altitude layers, says so in text and JSON, and `simulate --safe` flies the
/// stages and keeps the pair apart.
#[test]
fn safe_repairs_with_delays_or_layers_and_simulate_flies_the_stages() {
    // A ring of four slots 1.3 m apart, drones 2 and 3 failed, drone 4 pushed 3 cm out: the
    // survivors rotate a quarter turn and would meet in the middle (0.93 m); one waits instead.
    let (_dir, ring) = write_scenario(
        "ring4.toml",
        "[formation]\nslots = [[0.92, 0], [0, 0.92], [-0.92, 0], [0, -0.92]]\n\
         [failure]\nfailed = [2, 3]\npositions = [[0.92, 0], [0, 0.92], [-0.92, 0], [0, -0.95]]\n\
         [safety]\ndrone_radius = 0.5\n",
    );
    // Two survivors 0.9 m either side of the midpoint of slots 1.3 m apart: no order of waves
    // helps (each passes within 1.11 m of the other's start or slot), a layer does.
    let (_dir2, pinch) = write_scenario(
        "pinch.toml",
        "[formation]\nslots = [[0, 0], [1.3, 0], [10, 10]]\n\
         [failure]\nfailed = [3]\npositions = [[0.65, 0.9], [0.65, -0.9], [10, 10]]\n\
         [safety]\ndrone_radius = 0.5\n",
    );
    let ring = ring.to_str().unwrap();
    let pinch = pinch.to_str().unwrap();
    let unsafe_plan = regroup(&["plan", ring, "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&unsafe_plan.stdout).unwrap();
    assert_eq!(json["separation"]["certified"], false);

    let safe = regroup(&["plan", ring, "--safe", "--json"]);
    assert!(safe.status.success(), "{}", stderr(&safe));
    let json: serde_json::Value = serde_json::from_slice(&safe.stdout).unwrap();
    assert_eq!(json["separation"]["certified"], true, "{json}");
    let repair = &json["repair"];
    assert_eq!(repair["kind"], "delays", "{json}");
    assert_eq!(
        repair["delays"],
        serde_json::json!([{"drone": 4, "wave": 2}])
    );
    assert_eq!(repair["stages"].as_array().unwrap().len(), 2);
    assert_eq!(repair["stages"][0][0]["drone"], 1);
    assert_eq!(repair["stages"][1][0]["drone"], 4);
    // The second wave's reference: 1.875 x 1.3225 m at 1 m/s.
    let added = repair["added_time_s"].as_f64().unwrap();
    assert!((added - 1.875 * 1.3011).abs() < 1e-3, "{added}");
    let text = regroup(&["plan", ring, "--safe"]);
    assert!(stdout(&text).contains("flown in 2 stages (start delays: drone 4 in wave 2)"));
    assert!(stderr(&text).contains("repaired with delays on the capt plan"));

    let safe = regroup(&["plan", pinch, "--safe", "--json"]);
    assert!(safe.status.success(), "{}", stderr(&safe));
    let json: serde_json::Value = serde_json::from_slice(&safe.stdout).unwrap();
    let repair = &json["repair"];
    assert_eq!(repair["kind"], "layers", "{json}");
    assert_eq!(repair["layer_spacing"], 2.5);
    assert_eq!(repair["layers"][0]["altitude"], 12.5);
    assert!(stderr(&safe).contains("delays") || stderr(&safe).contains("layers"));

    for (file, min) in [(ring, 1.25), (pinch, 1.25)] {
        let flown = regroup(&["simulate", file, "--safe", "--json"]);
        assert!(flown.status.success(), "{}", stderr(&flown));
        let json: serde_json::Value = serde_json::from_slice(&flown.stdout).unwrap();
        assert!(json["metrics"]["settled"].as_bool().unwrap(), "{json}");
        let d = json["metrics"]["min_separation"].as_f64().unwrap();
        // The certificate's 1.25 m less the flight's loss, well clear of 2 r_d = 1 m.
        assert!(d > min - 0.1, "{file}: {d}");
    }
}

/// `--placement translate` with capt and the paper's fill: the slots' centroid moves onto the
/// survivors' (closed form: worked out here by hand from a file's coordinates), the drones stay,
/// and the plan's moves go to the moved slots. Refused, exit 2, for a planner without it.
#[test]
fn placement_translate_moves_the_slots_centroid_onto_the_survivors() {
    // Slots 1-3 at (0, 0), (4, 0), (0, 4); drone 4 failed; the three survivors hover 6 m east
    // of slots 1-3 (so their centroid is the slots' plus (6, 0)).
    let (_dir, file) = write_scenario(
        "east.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [0, 4], [4, 4]]\n[failure]\nfailed = [4]\n\
         positions = [[6, 0], [10, 0], [6, 4], [20, 20]]\n",
    );
    let file = file.to_str().unwrap();
    let output = regroup(&[
        "plan",
        file,
        "--placement",
        "translate",
        "--json",
        "--quiet",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let plan: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    let t = &plan["placement"]["translation"];
    for (k, want) in [6.0, 0.0, 0.0].into_iter().enumerate() {
        assert!((t[k].as_f64().unwrap() - want).abs() < 1e-12, "{t}");
    }
    assert_eq!(plan["placement"]["global"], true);
    assert!((plan["placement"]["objective_fixed"].as_f64().unwrap() - 108.0).abs() < 1e-9);
    assert!(
        plan["placement"]["objective_placed"]
            .as_f64()
            .unwrap()
            .abs()
            < 1e-9
    );
    assert!(plan["sum_squared_distance"].as_f64().unwrap().abs() < 1e-9);
    // `simulate --json` says where the formation went too, as `plan --json` does.
    let flown = regroup(&[
        "simulate",
        file,
        "--placement",
        "translate",
        "--json",
        "--quiet",
    ]);
    assert!(flown.status.success(), "{}", stderr(&flown));
    let flown: serde_json::Value = serde_json::from_str(&stdout(&flown)).unwrap();
    assert_eq!(flown["placement"], plan["placement"]);

    // The plan of `planner` with `--placement translate`, and what it said on stderr.
    let translated = |planner: &str| {
        let output = regroup(&[
            "plan",
            file,
            "--placement",
            "translate",
            "--planner",
            planner,
            "--json",
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        let plan: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
        (plan, stderr(&output))
    };
    // min-max's translation finds the same shift: nobody's move is longer than 0.
    let (plan, said) = translated("min-max");
    assert!(plan["max_distance"].as_f64().unwrap() < 1e-6, "{plan}");
    assert!(said.contains("D_M 6.0000 -> 0.0000 m"), "{said}");

    // min-energy's too (E 0: nobody moves), under the step reference; with the synchronized
    // reference it is refused, as are the paper's planners.
    let (plan, _) = translated("min-energy");
    assert!(plan["max_distance"].as_f64().unwrap() < 1e-3, "{plan}");
    assert!(plan["placement"]["objective_placed"].as_f64().unwrap() < 1e-9);
    assert!(
        plan["placement"]["objective_fixed"].as_f64().unwrap() > 1.0,
        "{plan}"
    );
    refused(
        &[
            "simulate",
            file,
            "--placement",
            "translate",
            "--planner",
            "min-energy",
            "--reference",
            "synchronized",
        ],
        &["--reference step"],
    );
    // `--safe` flies the synchronized reference by default, and `view` refuses it as well.
    let page = std::path::Path::new(file).with_extension("html");
    for command in [
        vec!["simulate", file, "--safe"],
        vec!["view", file, "-o", page.to_str().unwrap()],
    ] {
        let mut args = command.clone();
        args.extend(["--placement", "free", "--planner", "min-energy"]);
        if command[0] == "view" {
            args.extend(["--reference", "synchronized"]);
        }
        refused(&args, &["--reference step"]);
    }
    assert!(!page.exists(), "no page written");
    refused(
        &["plan", file, "--placement", "translate", "--planner", "tps"],
        &["capt, min-total, min-max and min-energy"],
    );
}

/// `--placement free`: survivors hovering as slots 1..3 turned a quarter turn about the slots'
/// centroid and doubled in size; with `--scale-range 1,2` the plan places the formation so that
/// nobody moves, and says how in --json. Bad ranges are refused with exit 2 and a reason.
#[test]
fn placement_free_turns_and_scales_the_formation_onto_the_survivors() {
    // Slots (0,0), (4,0), (0,4), (4,4): centroid (2,2). Turned +90 degrees and scaled 2 about
    // it, slot 1 (0,0) goes to (6,-2), slot 2 (4,0) to (6,6), slot 3 (0,4) to (-2,-2).
    let (_dir, file) = write_scenario(
        "turned.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [0, 4], [4, 4]]\n[failure]\nfailed = [4]\n\
         positions = [[6, -2], [6, 6], [-2, -2], [30, 30]]\n",
    );
    let file = file.to_str().unwrap();
    let output = regroup(&[
        "plan",
        file,
        "--placement",
        "free",
        "--scale-range",
        "1,2",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("turned 90.0000 deg and scaled 2.000000"),
        "{}",
        stderr(&output)
    );
    let plan: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    let placement = &plan["placement"];
    assert_eq!(placement["kind"], "free");
    assert!(
        (placement["rotation_deg"].as_f64().unwrap() - 90.0).abs() < 1e-6,
        "{placement}"
    );
    assert!(
        (placement["scale"].as_f64().unwrap() - 2.0).abs() < 1e-9,
        "{placement}"
    );
    assert!(
        plan["sum_squared_distance"].as_f64().unwrap() < 1e-9,
        "{plan}"
    );
    // Without scaling (the default range 1,1) it cannot do as well.
    let output = regroup(&["plan", file, "--placement", "free", "--json", "--quiet"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let plan: serde_json::Value = serde_json::from_str(&stdout(&output)).unwrap();
    assert_eq!(plan["placement"]["scale"], 1.0);
    assert!(
        plan["sum_squared_distance"].as_f64().unwrap() > 1.0,
        "{plan}"
    );

    for (args, says) in [
        (
            vec!["--placement", "free", "--scale-range", "2,1"],
            "LOW <= HIGH",
        ),
        (
            vec!["--placement", "free", "--scale-range", "1,2,3"],
            "two numbers",
        ),
        (
            vec!["--placement", "translate", "--scale-range", "1,2"],
            "free only",
        ),
        (
            vec!["--placement", "free", "--scale-range", "0.01,0.05"],
            "2 r_d",
        ),
    ] {
        let mut all = vec!["plan", file];
        all.extend(args.iter().copied());
        refused(&all, &[says]);
    }
}

/// min-energy's energy table is flown once and kept in `$REGROUP_CACHE_DIR`: the second run
/// reads it (shown by editing the kept table: every ln E raised by 1 multiplies every move's
/// E by e, so the same plan's planned E is e times the first; the plan itself is the same),
/// a kept table of another model is flown again, and `off` keeps nothing.
#[test]
fn min_energy_keeps_its_table_in_the_cache_directory_and_reads_it_back() {
    let dir = tempfile::tempdir().unwrap();
    let cache = dir.path().join("tables");
    let plan = |cache: &std::path::Path| {
        let run = Command::new(env!("CARGO_BIN_EXE_regroup"))
            .args(["plan", "paper-s1-c1", "--planner", "min-energy", "--json"])
            .env("REGROUP_CACHE_DIR", cache)
            .output()
            .unwrap();
        assert!(run.status.success(), "{}", stderr(&run));
        serde_json::from_slice::<serde_json::Value>(&run.stdout).unwrap()
    };
    let planned = |p: &serde_json::Value| p["energy"]["planned_energy_j"].as_f64().unwrap();
    let first = plan(&cache);
    let files: Vec<_> = std::fs::read_dir(&cache)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(files.len(), 1, "{files:?}");
    let kept = std::fs::read_to_string(&files[0]).unwrap();
    let again = plan(&cache);
    assert!(!first["moves"].as_array().unwrap().is_empty());
    assert_eq!(planned(&again).to_bits(), planned(&first).to_bits());
    assert_eq!(again["moves"], first["moves"]);

    let mut record: serde_json::Value = serde_json::from_str(&kept).unwrap();
    for e in record["log_energy"].as_array_mut().unwrap() {
        *e = (f64::from_bits(e.as_u64().unwrap()) + 1.0).to_bits().into();
    }
    std::fs::write(&files[0], record.to_string()).unwrap();
    let edited = plan(&cache);
    let ratio = planned(&edited) / planned(&first);
    assert!(
        (ratio - std::f64::consts::E).abs() < 1e-9,
        "planned E {} J, first {} J",
        planned(&edited),
        planned(&first)
    );
    assert_eq!(edited["moves"], first["moves"]);

    // The same file under another model's key (as after a change to the model): flown again.
    let key = record["key"]
        .as_str()
        .unwrap()
        .replace("regroup ", "regroup 0.0.0-other ");
    record["key"] = key.into();
    std::fs::write(&files[0], record.to_string()).unwrap();
    assert_eq!(planned(&plan(&cache)).to_bits(), planned(&first).to_bits());
    assert_eq!(
        std::fs::read_to_string(&files[0]).unwrap(),
        kept,
        "rewritten as flown"
    );

    // `off`: nothing written, here or in the user's cache directory (HOME and XDG_CACHE_HOME
    // pointed at an empty folder, where the default would go).
    let nowhere = dir.path().join("off");
    std::fs::create_dir(&nowhere).unwrap();
    let off = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(["plan", "paper-s1-c1", "--planner", "min-energy", "--json"])
        .env("REGROUP_CACHE_DIR", "off")
        .env("HOME", &nowhere)
        .env("XDG_CACHE_HOME", nowhere.join(".cache"))
        .current_dir(&nowhere)
        .output()
        .unwrap();
    assert!(off.status.success(), "{}", stderr(&off));
    assert_eq!(std::fs::read_dir(&nowhere).unwrap().count(), 0);
    // And with the variable unset the default is that cache directory's regroup folder.
    let default = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(["plan", "paper-s1-c1", "--planner", "min-energy", "--json"])
        .env_remove("REGROUP_CACHE_DIR")
        .env("HOME", &nowhere)
        .env("XDG_CACHE_HOME", nowhere.join(".cache"))
        .output()
        .unwrap();
    assert!(default.status.success(), "{}", stderr(&default));
    let tables = nowhere.join(".cache/regroup/energy-tables");
    assert_eq!(std::fs::read_dir(&tables).unwrap().count(), 1, "{tables:?}");

    // A cache "directory" that is a file cannot be written: the plan still comes out, and the
    // user is told why every run will fly the table again (a silent 1-3 s otherwise); a run that
    // wrote its table says nothing.
    let file = dir.path().join("a-file");
    std::fs::write(&file, "not a folder").unwrap();
    let unwritable = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(["plan", "paper-s1-c1", "--planner", "min-energy", "--json"])
        .env("REGROUP_CACHE_DIR", &file)
        .output()
        .unwrap();
    assert!(unwritable.status.success(), "{}", stderr(&unwritable));
    assert_eq!(
        serde_json::from_slice::<serde_json::Value>(&unwritable.stdout).unwrap()["moves"],
        first["moves"]
    );
    let said = stderr(&unwritable);
    assert!(
        said.contains("warning: min-energy's energy table could not be kept")
            && said.contains(file.to_str().unwrap()),
        "{said}"
    );
    let fresh = Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(["plan", "paper-s1-c1", "--planner", "min-energy", "--json"])
        .env("REGROUP_CACHE_DIR", dir.path().join("fresh"))
        .output()
        .unwrap();
    assert!(
        !stderr(&fresh).contains("could not be kept"),
        "{}",
        stderr(&fresh)
    );
}

/// The CAPT line says what its bound is and, where the bound is not above 2 r_d, that it proves
/// nothing (it once read "does NOT hold: no two drones come closer than ...", like a guarantee).
/// Slots 4 m apart (paper-s1-c1): Delta / sqrt 2 = 2 m > 1 m. A generated grid 1.2 m apart:
/// Delta / sqrt 2 = 1.2 / sqrt 2 = 0.8485 m, below 2 r_d = 1 m.
#[test]
fn the_capt_line_holds_or_says_it_proves_nothing() {
    let capt_line = |args: &[&str]| {
        let run = regroup(args);
        stdout(&run)
            .lines()
            .find(|l| l.starts_with("CAPT certificate"))
            .unwrap_or_else(|| panic!("no CAPT line: {}", stdout(&run)))
            .to_owned()
    };
    let holds = capt_line(&["plan", "paper-s1-c1", "--planner", "capt"]);
    assert!(
        holds.contains("holds") && holds.contains("Delta / sqrt 2 = 2.0000 m > 2 r_d = 1 m"),
        "{holds}"
    );
    let dir = tempfile::tempdir().unwrap();
    let tight = dir.path().join("tight.toml");
    let generated = regroup(&[
        "generate",
        "grid",
        "--n",
        "25",
        "--spacing",
        "1.2",
        "-o",
        tight.to_str().unwrap(),
    ]);
    assert!(generated.status.success(), "{}", stderr(&generated));
    let nothing = capt_line(&["plan", tight.to_str().unwrap(), "--planner", "capt"]);
    assert!(
        nothing.contains("proves nothing here")
            && nothing.contains(&format!("{:.4} m", 1.2 / 2f64.sqrt()))
            && !nothing.contains("holds"),
        "{nothing}"
    );
}
