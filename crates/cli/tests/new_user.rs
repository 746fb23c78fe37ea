//! Issue 14, part 2: what a new user hit on formations of their own, one test per bug, each of
//! which failed before its fix (the issue quotes the old behaviour).

mod common;

use std::process::{Command, Output};

use common::{refused, regroup, regroup_with_stdin, stderr, stdout, write_scenario};

/// Runs regroup through `sh` with a umask, the way a user's shell would.
fn regroup_with_umask(umask: &str, args: &[&str]) -> Output {
    Command::new("sh")
        .arg("-c")
        .arg(format!("umask {umask} && exec \"$0\" \"$@\""))
        .arg(env!("CARGO_BIN_EXE_regroup"))
        .args(args)
        .output()
        .unwrap()
}

fn json(output: &Output) -> serde_json::Value {
    serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("{e}: {}{}", stdout(output), stderr(output)))
}

/// `--planner tps` never returned on slots at 1e154, and a slot at 1e300 printed `inf`
/// distances; now such files are refused at load, exit 2, naming the key.
#[test]
fn coordinates_beyond_ten_thousand_km_are_refused_naming_the_key() {
    for far in ["1e154", "1e300", "-2e7"] {
        let (_dir, path) = write_scenario(
            "far.toml",
            &format!("[formation]\nslots = [[0, 0], [{far}, 0]]\n[failure]\nfailed = [1]\n"),
        );
        refused(
            &["plan", path.to_str().unwrap(), "--planner", "tps"],
            &["formation.slots[1][0]", "within +-1e7"],
        );
    }
}

/// Written files were mode 0600 (tempfile's default) whatever the umask.
#[test]
fn written_files_get_the_mode_of_the_users_umask() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    for (umask, mode) in [("022", 0o644), ("077", 0o600), ("002", 0o664)] {
        let scenario = dir.path().join(format!("g{umask}.toml"));
        let trace = dir.path().join(format!("t{umask}.csv"));
        let generated = regroup_with_umask(
            umask,
            &[
                "generate",
                "grid",
                "--n",
                "4",
                "-o",
                scenario.to_str().unwrap(),
            ],
        );
        assert!(generated.status.success(), "{}", stderr(&generated));
        let flown = regroup_with_umask(
            umask,
            &[
                "simulate",
                scenario.to_str().unwrap(),
                "--trace",
                trace.to_str().unwrap(),
            ],
        );
        assert!(flown.status.success(), "{}", stderr(&flown));
        for file in [&scenario, &trace] {
            let got = std::fs::metadata(file).unwrap().permissions().mode() & 0o777;
            assert_eq!(got, mode, "umask {umask}: {} is {got:o}", file.display());
        }
    }
}

/// `generate sphere --spacing 3` put nearest neighbours 1.70-2.91 m apart, and `--spacing 1.7`
/// failed validation: the closest two slots are now `spacing` apart, as the help says.
#[test]
fn sphere_spacing_is_the_distance_between_the_closest_slots() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("sphere.json");
    let output = regroup(&[
        "generate",
        "sphere",
        "--n",
        "300",
        "--spacing",
        "1.7",
        "-o",
        file.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let spec: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&file).unwrap()).unwrap();
    let slots: Vec<[f64; 3]> = spec["formation"]["slots"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let v: Vec<f64> = s
                .as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect();
    // Brute force over all pairs.
    let mut closest = f64::INFINITY;
    for (i, a) in slots.iter().enumerate() {
        for b in &slots[i + 1..] {
            let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt();
            closest = closest.min(d);
        }
    }
    assert!((closest - 1.7).abs() < 1e-9, "closest pair {closest} m");
}

/// `--trace /nonexistent/dir/x.csv` exited 1 naming a temporary file; `--trace /tmp` said "Is a
/// directory: Is a directory". Both exit 2 and name the user's path once, leaving nothing.
#[test]
fn unwritable_output_paths_exit_2_naming_the_path_once() {
    // A folder whose name has no ".tmp" in it, so that the check below sees regroup's.
    let dir = tempfile::Builder::new().prefix("user").tempdir().unwrap();
    let missing = dir.path().join("no/such/dir/x.csv");
    let folder = dir.path().to_str().unwrap().to_owned();
    for (flag, path) in [
        ("--trace", missing.to_str().unwrap()),
        ("--trace", folder.as_str()),
    ] {
        let message = refused(&["simulate", "paper-s1-c1", flag, path], &[]);
        assert_eq!(message.matches(path).count(), 1, "{message}");
        assert!(
            !message.contains(".tmp") && !message.contains(".regroup-"),
            "{message}"
        );
    }
    refused(&["generate", "grid", "--n", "4", "-o", &folder], &[]);
    // Nothing was left behind in the folder.
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
}

/// `bench` showed "search alone" longer than the whole plan: the two came from separate runs.
/// Timed as parts of one run, the search is never longer.
#[test]
fn bench_search_time_is_part_of_the_whole() {
    let output = regroup(&[
        "bench",
        "--n",
        "300",
        "--planner",
        "min-total,capt",
        "--repeat",
        "5",
        "--json",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    for row in json(&output).as_array().unwrap() {
        let (whole, search) = (
            row["median_time_s"].as_f64().unwrap(),
            row["median_solve_time_s"].as_f64().unwrap(),
        );
        assert!(search <= whole, "{row}");
    }
}

/// A swarm that does not move printed `-0.0000 J` and `energy: -9.18e-13`; trace times printed
/// as `3.0100000000000002`.
#[test]
fn zero_prints_as_zero_and_sample_times_as_their_decimals() {
    let (dir, path) = write_scenario(
        "still.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n[failure]\nfailed = [3]\n",
    );
    let file = path.to_str().unwrap();
    let output = regroup(&["simulate", file, "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let metrics = &json(&output)["metrics"];
    for key in ["energy", "kinetic_energy", "distance_flown"] {
        assert_eq!(metrics[key].as_f64(), Some(0.0), "{key}: {metrics}");
        assert!(!metrics[key].to_string().starts_with('-'), "{key}");
    }
    let text = stdout(&regroup(&["simulate", file]));
    assert!(!text.contains("-0.0"), "{text}");

    // A move, flown for 4 s and sampled at 100 Hz: every time is k / 100 exactly.
    let (_d, moving) = write_scenario(
        "move.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n[failure]\nfailed = [1]\n",
    );
    let csv = dir.path().join("t.csv");
    let output = regroup(&[
        "simulate",
        moving.to_str().unwrap(),
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    let trace = std::fs::read_to_string(&csv).unwrap();
    let mut times = 0;
    for line in trace.lines().skip(1) {
        let t = line.split(',').next().unwrap();
        let k: f64 = t.parse::<f64>().unwrap() * 100.0;
        assert_eq!(t, (k.round() / 100.0).to_string(), "{line}");
        assert!(t.len() <= 6, "{t}");
        // Tiny values in exponent form, not as dozens of zeros (-3.009e-35 printed 35).
        assert!(line.split(',').all(|field| field.len() <= 24), "{line}");
        times += 1;
    }
    assert!(times > 400, "{times} rows");
}

/// "D_T planned" and `max_distance` counted only the first plan when failures caused replans.
#[test]
fn planned_distance_counts_every_phase_and_the_replan_line_names_slots() {
    // Swarm 1 case 2 (drone 2 failed), and drone 1 fails at 2 s, on its way.
    let text = regroup_core::find_builtin("paper-s1-c2").unwrap().toml;
    let (_dir, path) = write_scenario(
        "event.toml",
        &format!("{text}\n[[failure.events]]\ntime = 2.0\ndrones = [1]\n"),
    );
    let file = path.to_str().unwrap();
    let output = regroup(&["simulate", file, "--json"]);
    assert!(output.status.success(), "{}", stderr(&output));
    let result = json(&output);
    let metrics = &result["metrics"];
    let phases: Vec<f64> = metrics["distance_planned_by_phase"]
        .as_array()
        .unwrap()
        .iter()
        .map(|d| d.as_f64().unwrap())
        .collect();
    assert_eq!(phases.len(), 2, "{metrics}");
    let first_plan = json(&regroup(&["plan", "paper-s1-c2", "--json"]));
    // The same JSON number for the same plan: the first phase's D_T is the plan's.
    assert!((phases[0] - first_plan["total_distance"].as_f64().unwrap()).abs() < 1e-12);
    assert!(phases[1] > 0.0);
    let total = metrics["distance_planned"].as_f64().unwrap();
    assert!((total - (phases[0] + phases[1])).abs() < 1e-12, "{metrics}");
    // The closest approach comes with its time.
    assert!(metrics["min_separation_time_s"].as_f64().unwrap() >= 0.0);
    // The replan line on stderr says which drone takes which slot, as the JSON does.
    let pairs: Vec<String> = result["replans"][0]["assignment"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| format!("{}->{}", t["drone"], t["slot"]))
        .collect();
    let line = stderr(&output);
    assert!(
        line.contains(&format!("drone->slot {}", pairs.join(", "))),
        "{line}"
    );
    // The text says the phases too.
    let text = stdout(&regroup(&["simulate", file]));
    assert!(text.contains("(2 phases: "), "{text}");
}

/// An invalid plan and a flight with a collision both exited 0; `--safe`'s refusal exited 1
/// ("internal error"). Exit 3 is "ran, but the result is invalid or unsafe".
#[test]
fn unacceptable_results_exit_3() {
    // r_d = 1.9 m on a 4 m grid: the slots are 4 m > 2 r_d apart, but when the survivors
    // close the gap of drone 4, two of them pass each other 2.9 m apart (< 3.8 m). CAPT's
    // guarantee, Delta / sqrt 2 = 2.83 m, is too small to certify any plan.
    let (_dir, path) = write_scenario(
        "tight.toml",
        "[formation]\nslots = [[0, 0], [4, 0], [8, 0], [0, 4], [4, 4], [8, 4], [0, 8], [4, 8], \
         [8, 8]]\n[failure]\nfailed = [4]\n[safety]\ndrone_radius = 1.9\n",
    );
    let file = path.to_str().unwrap();
    let output = regroup(&["simulate", file]);
    assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
    assert!(stdout(&output).contains("COLLISION"));
    assert!(stderr(&output).contains("warning: collision: drones"));

    // --safe finds no certified plan for it: exit 3, not 1.
    let output = regroup(&["plan", file, "--safe"]);
    assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
    assert!(
        stderr(&output).contains("no certified plan"),
        "{}",
        stderr(&output)
    );

    // The help documents the code.
    let help = stdout(&regroup(&["--help"]));
    assert!(
        help.contains("3  ran, but the result is invalid or unsafe"),
        "{help}"
    );
}

/// `--max-speed` was ignored under `--reference step`; `plan --list --json` printed text.
#[test]
fn options_are_honoured_or_refused_never_ignored() {
    refused(
        &["simulate", "paper-s1-c1", "--max-speed", "2"],
        &["--max-speed"],
    );
    let output = regroup(&[
        "simulate",
        "paper-s1-c1",
        "--max-speed",
        "2",
        "--reference",
        "synchronized",
    ]);
    assert!(output.status.success(), "{}", stderr(&output));

    let output = regroup(&["plan", "--list", "--json"]);
    assert!(output.status.success());
    let names: Vec<String> = json(&output)
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap().to_owned())
        .collect();
    assert_eq!(names, common::PLANNERS);
}

/// `-` reads the scenario from stdin (TOML or JSON) and `--trace -` writes the CSV to stdout,
/// the summary then going to stderr; `--quiet` silences notes.
#[test]
fn dash_is_stdin_and_stdout() {
    let toml = "[formation]\nslots = [[0, 0], [4, 0], [8, 0]]\n[failure]\nfailed = [1]\n";
    let json_text =
        r#"{"formation": {"slots": [[0, 0], [4, 0], [8, 0]]}, "failure": {"failed": [1]}}"#;
    for input in [toml, json_text] {
        let output = regroup_with_stdin(&["plan", "-", "--json"], input);
        assert!(output.status.success(), "{}", stderr(&output));
        let plan = json(&output);
        assert_eq!(plan["scenario"], "stdin");
        assert_eq!(plan["assignment"].as_array().unwrap().len(), 2);
    }
    let bad = regroup_with_stdin(&["show", "-"], "[formation]\nslots = []\n");
    assert_eq!(bad.status.code(), Some(2));
    assert!(
        stderr(&bad).contains("<stdin>: formation.slots"),
        "{}",
        stderr(&bad)
    );

    let output = regroup_with_stdin(&["simulate", "-", "--trace", "-"], toml);
    assert!(output.status.success(), "{}", stderr(&output));
    let csv = stdout(&output);
    assert!(
        csv.starts_with("t,drone,slot,x,y,z,vx,vy,vz,power\n"),
        "{csv}"
    );
    assert!(csv.lines().count() > 100);
    assert!(stderr(&output).contains("D_T flown"), "{}", stderr(&output));
    refused(&["simulate", "paper-s1-c1", "--trace", "-", "--json"], &[]);

    let generated = regroup(&["generate", "ring", "--n", "6", "-o", "-"]);
    assert!(generated.status.success());
    assert!(stdout(&generated).contains("[formation]"));

    let dir = tempfile::tempdir().unwrap();
    let trace = dir.path().join("t.csv");
    let noisy = regroup(&[
        "simulate",
        "paper-s1-c1",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(stderr(&noisy).contains("wrote the trace"));
    let quiet = regroup(&[
        "simulate",
        "paper-s1-c1",
        "--quiet",
        "--trace",
        trace.to_str().unwrap(),
    ]);
    assert!(quiet.status.success());
    assert!(stderr(&quiet).is_empty(), "{}", stderr(&quiet));
}

/// From a review of the fixes above, with fresh eyes: each of these was found still broken.
mod second_look {
    use super::*;

    /// `common::refused` with one needle, and no panic.
    fn refused(args: &[&str], needle: &str) {
        let message = common::refused(args, &[needle]);
        assert!(!message.contains("panicked"), "{message}");
    }

    /// A collision was hidden, and the run exited 0, when `--pairs-within` listed fewer pairs.
    #[test]
    fn the_collision_check_sees_every_pair_whatever_is_listed() {
        let output = regroup(&[
            "simulate",
            "paper-s2-c1",
            "--planner",
            "min-total",
            "--pairs-within",
            "0.1",
        ]);
        assert_eq!(output.status.code(), Some(3), "{}", stderr(&output));
        assert!(stderr(&output).contains("collision: drones 5 and 6"));
    }

    /// Out-of-range flags are refused by name, before any planning or flying; negative values
    /// in every form reach the option's own rule; huge counts do not panic.
    #[test]
    fn flags_are_refused_by_their_own_names_and_rules() {
        refused(
            &["simulate", "paper-s1-c1", "--sample-rate", "0.01"],
            "--sample-rate must be at least 1 Hz",
        );
        refused(
            &["simulate", "paper-s1-c1", "--sample-rate", "1e-300"],
            "--sample-rate",
        );
        refused(
            &["simulate", "paper-s1-c1", "--time-limit", "inf"],
            "--time-limit must be a positive",
        );
        refused(
            &["simulate", "paper-s1-c1", "--dt", "-1e-3"],
            "--dt must be in (0, 0.005]",
        );
        refused(
            &["plan", "paper-s1-c1", "-p", "tps", "--lambda", "-.5"],
            "--lambda must be",
        );
        refused(
            &["plan", "paper-s1-c1", "-p", "tps", "--lambda", "inf"],
            "--lambda must be",
        );
        refused(
            &["plan", "paper-s6-c1", "-p", "doa", "--budget", "0"],
            "--budget must be at least 1",
        );
        refused(&["bench", "--n", "-5"], "'-5'");
        refused(
            &[
                "generate",
                "grid",
                "--n",
                "18446744073709551615",
                "-o",
                "q.toml",
            ],
            "--n must be at most",
        );
        refused(
            &["bench", "--n", "18446744073709551615"],
            "--n must be at most",
        );
        refused(
            &[
                "generate",
                "random",
                "--n",
                "400",
                "--spacing",
                "1.7",
                "-o",
                "r.toml",
            ],
            "--spacing must be more than 2.5 m",
        );
        refused(
            &[
                "generate",
                "sphere",
                "--n",
                "10",
                "--spacing",
                "1e300",
                "-o",
                "r.toml",
            ],
            "1e300 m puts",
        );
        // Options that would be ignored are refused.
        refused(
            &["plan", "--list", "--planner", "tps"],
            "cannot be used with",
        );
        refused(
            &["bench", "--scenario", "paper-s1-c1", "--seed", "7"],
            "cannot be used with",
        );
        // A bad trace path is refused before the flight, and a file is not a folder.
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("afile");
        std::fs::write(&file, "").unwrap();
        let inside = file.join("x.csv");
        refused(
            &[
                "simulate",
                "paper-s1-c1",
                "--trace",
                inside.to_str().unwrap(),
            ],
            "is a file, not a directory",
        );
    }

    /// `paper --out` replaced whatever folder it was given: a user's folder lost its files.
    #[test]
    fn the_report_never_replaces_a_file_or_a_folder_of_the_users() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("afile");
        std::fs::write(&file, "mine").unwrap();
        let folder = dir.path().join("mydata");
        std::fs::create_dir(&folder).unwrap();
        std::fs::write(folder.join("important.txt"), "mine").unwrap();
        for out in [file.to_str().unwrap(), folder.to_str().unwrap(), "-"] {
            refused(&["paper", "--cases", "paper-s1-c1", "--out", out], "--out");
        }
        assert_eq!(
            std::fs::read_to_string(folder.join("important.txt")).unwrap(),
            "mine"
        );
        assert_eq!(std::fs::read_to_string(&file).unwrap(), "mine");
    }

    /// `--lambda -0` printed `lambda = -0`; a slot typed -0.0 showed as -0.000; huge numbers in
    /// messages printed with hundreds of digits.
    #[test]
    fn no_negative_zero_and_no_three_hundred_digits() {
        let output = regroup(&[
            "plan",
            "paper-s1-c1",
            "-p",
            "tps",
            "--lambda",
            "-0",
            "--json",
        ]);
        assert!(output.status.success(), "{}", stderr(&output));
        assert!(!stdout(&output).contains("-0"), "{}", stdout(&output));
        let (_dir, path) = write_scenario(
            "nz.toml",
            "[formation]\nslots = [[-0.0, 0], [3, -0.0]]\n[failure]\nfailed = []\n",
        );
        for args in [vec!["show"], vec!["show", "--json"]] {
            let mut args = args;
            args.insert(1, path.to_str().unwrap());
            let shown = stdout(&regroup(&args));
            assert!(!shown.contains("-0"), "{shown}");
        }
        let (_dir, big) = write_scenario(
            "big.toml",
            "[formation]\nslots = [[0, 0], [3, 0]]\naltitude = 1e12\n",
        );
        let message = stderr(&regroup(&["show", big.to_str().unwrap()]));
        assert!(message.contains("not 1e12"), "{message}");
    }

    /// Every subcommand's `--help` names the exit codes.
    #[test]
    fn every_help_page_lists_the_exit_codes() {
        for sub in [
            "paper",
            "scenarios",
            "show",
            "plan",
            "simulate",
            "generate",
            "bench",
        ] {
            let help = stdout(&regroup(&[sub, "--help"]));
            assert!(
                help.contains("3  ran, but the result is invalid or unsafe"),
                "{sub}"
            );
        }
    }
}

/// `--safe` certifies synchronized moves, so `simulate`, `view` and `report` each refuse it with
/// `--reference step` in the same words, exit 2, and write nothing.
#[test]
fn safe_with_the_step_reference_is_refused_alike_everywhere() {
    let dir = tempfile::tempdir().unwrap();
    let page = dir.path().join("flight.html");
    let folder = dir.path().join("report");
    for command in [
        vec!["simulate", "paper-s1-c1"],
        vec!["view", "paper-s1-c1", "-o", page.to_str().unwrap()],
        vec!["report", "paper-s1-c1", "--out", folder.to_str().unwrap()],
    ] {
        let mut args = command.clone();
        args.extend(["--safe", "--reference", "step"]);
        refused(&args, &["cannot be combined with --reference step"]);
    }
    assert!(!page.exists() && !folder.exists());
}
