//! `regroup live` end to end: against simulated vehicles written with pymavlink (the reference
//! Python MAVLink implementation, an independent peer: tests/live/test_live.py says what each
//! case checks), and its refusals of bad input.
//!
//! The Python cases need a Python with pymavlink: `REGROUP_TEST_PYTHON` (set by `.ci/run` to
//! its venv, built from tests/live/requirements.txt), else `python3`. Without one they are
//! skipped locally, with a message, and fail under CI.

use std::sync::Mutex;

mod common;
use common::{python_with, refused, run_python_test, write_scenario};

/// The Python cases run one at a time: each times a bridge and its vehicles in real time.
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

fn run_case(case: &str) {
    let _turn = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let Some(python) = python_with("pymavlink") else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have pymavlink: .ci/run installs tests/live/requirements.txt"
        );
        eprintln!(
            "SKIPPED the pymavlink case {case}: no Python with pymavlink (pip install -r \
             crates/cli/tests/live/requirements.txt, or set REGROUP_TEST_PYTHON)"
        );
        return;
    };
    let text = run_python_test(&python, "live/test_live.py", &[case]);
    assert!(text.contains("ok "), "case {case} checked nothing:\n{text}");
}

#[test]
fn twelve_vehicles_two_silenced_mid_flight_ten_take_slots_1_to_10_safely() {
    run_case("flight");
}

#[test]
fn a_hundred_vehicles_get_setpoints_at_20_hz() {
    run_case("rate");
}

#[test]
fn a_flood_of_garbage_on_the_port_neither_starves_the_setpoints_nor_fails_anyone() {
    run_case("flood");
}

#[test]
fn dry_run_sends_no_setpoints_and_ctrl_c_stops_commanding_with_exit_0() {
    run_case("modes");
}

#[test]
fn with_a_scenario_origin_the_bridge_flies_global_positions_and_ignores_local_frames() {
    run_case("global");
}

#[test]
fn a_second_vehicle_claiming_a_known_id_stops_its_commands_until_it_is_silent() {
    run_case("rival");
}

#[test]
fn a_replan_only_a_staged_repair_makes_safe_is_flown_stage_by_stage() {
    run_case("staged");
}

#[test]
fn no_plan_flies_near_a_failed_vehicle_that_may_still_be_in_the_air() {
    run_case("lost");
}

#[test]
fn sigterm_mid_move_ends_the_run_with_every_vehicle_held_at_rest() {
    run_case("stop");
}

const THREE: &str = "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n";

#[test]
fn only_udpin_is_accepted_and_the_error_says_how_to_write_it() {
    let (_dir, path) = write_scenario("three.toml", THREE);
    let path = path.to_str().unwrap();
    refused(
        &["live", path, "--connect", "tcp:127.0.0.1:5760"],
        &["only udpin:HOST:PORT"],
    );
    refused(
        &["live", path, "--connect", "udpin:14606"],
        &["give the host and the port", "udpin:0.0.0.0:14606"],
    );
    refused(
        &[
            "live",
            path,
            "--connect",
            "udpin:127.0.0.1:14550,udpin:127.0.0.1:14551",
        ],
        &["one address per --connect"],
    );
}

#[test]
fn nobody_answering_within_wait_is_an_error_naming_the_missing_vehicles() {
    let (dir, path) = write_scenario("three.toml", THREE);
    let log = dir.path().join("run.jsonl");
    refused(
        &[
            "live",
            path.to_str().unwrap(),
            "--connect",
            "udpin:127.0.0.1:0",
            "--wait",
            "0.3",
            "--log",
            log.to_str().unwrap(),
        ],
        &["no heartbeat from drone 1 (system id 1), drone 2 (system id 2), drone 3"],
    );
    let first = std::fs::read_to_string(&log).unwrap();
    assert!(
        first.starts_with("{\"t\":0"),
        "the log has its start line: {first}"
    );
}

#[test]
fn bad_flags_and_vehicle_tables_are_refused_with_their_names() {
    let (_dir, path) = write_scenario("three.toml", THREE);
    let path = path.to_str().unwrap();
    for (flag, value, says) in [
        ("--rate", "0", "--rate must be 1 to 1000"),
        (
            "--heartbeat-timeout",
            "-1",
            "--heartbeat-timeout must be a positive",
        ),
        ("--max-speed", "nan", "--max-speed must be a positive"),
    ] {
        refused(
            &["live", path, "--connect", "udpin:127.0.0.1:0", flag, value],
            &[says],
        );
    }
    let tables = [
        ("[vehicles]\nsystem_ids = [1, 2]\n", "has 2 entries"),
        (
            "[vehicles]\nsystem_ids = [1, 2, 2]\n",
            "system id 2 is given to two drones",
        ),
        (
            "[vehicles]\nsystem_ids = [1, 2, 256]\n",
            "256 is not a MAVLink system id",
        ),
        ("[vehicles]\nsystem_ids = [1, 2, 255]\n", "the bridge's own"),
    ];
    for (table, says) in tables {
        let (_dir, path) = write_scenario("v.toml", &format!("{THREE}{table}"));
        let path = path.to_str().unwrap();
        refused(
            &[
                "live",
                path,
                "--connect",
                "udpin:127.0.0.1:0",
                "--wait",
                "0.2",
            ],
            &[says],
        );
    }
}
