//! `regroup view`'s page in a real browser (headless Chromium, Debian's package; `.ci/run`
//! installs it): driven through `window.regroupPlayer` by the page's `#seek=T` hook, its
//! positions must match the trace that `regroup simulate --trace` writes for the same flight (an
//! independent path: the CSV writer, not the player's encoder), failed drones must be null after
//! they fail, and replans must be marked. And the same page driven by Playwright for Python
//! (tests/view/test_view.py: seek and compare with the trace within 1 cm, play, pause, no
//! network request, a screenshot that is not blank), with the Python of `REGROUP_TEST_PYTHON`
//! (scripts/test's venv); skipped locally without it, failed under CI.

use std::path::Path;

mod common;
use common::{
    chromium, dump_dom, python_with, refused, regroup, regroup_with_stdin, run_python_test, stderr,
    write_scenario,
};

/// The page's self-test output after seeking to `t`.
fn seek(browser: &Path, page: &Path, profile: &Path, t: f64) -> serde_json::Value {
    let (dom, _) = dump_dom(
        browser,
        &format!("file://{}#seek={t}", page.display()),
        profile,
    );
    let start = dom
        .find("id=\"regroup-selftest\"")
        .expect("the self-test element");
    let start = start + dom[start..].find('>').unwrap() + 1;
    let end = start + dom[start..].find("</pre>").unwrap();
    let text = dom[start..end].replace("&quot;", "\"");
    assert!(
        dom.contains("class=\"mark\""),
        "a replan is marked on the timeline"
    );
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{e}: {text}"))
}

const SCENARIO: &str = "name = \"view-test\"\n[formation]\n\
    slots = [[0, 0], [4, 0], [8, 0], [0, 4], [4, 4], [8, 4]]\n\
    [failure]\nfailed = [2]\n\
    [[failure.events]]\ntime = 2.0\ndrones = [5]\n";

#[test]
fn the_page_plays_the_flight_that_simulate_writes() {
    let (dir, path) = write_scenario("view.toml", SCENARIO);
    let path = path.to_str().unwrap();
    let page = dir.path().join("flight.html");
    let csv = dir.path().join("flight.csv");
    let out = regroup(&[
        "view",
        path,
        "--planner",
        "capt",
        "-o",
        page.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let out = regroup(&[
        "simulate",
        path,
        "--planner",
        "capt",
        "--trace",
        csv.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(
        !html.contains("http://") && !html.contains("https://"),
        "nothing fetched"
    );
    assert!(html.contains("window.regroupPlayer"));

    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have a browser: .ci/run installs Debian's chromium"
        );
        eprintln!("SKIPPED the browser check: no chromium on PATH (apt-get install chromium)");
        return;
    };
    // The trace's rows: t, drone (1-based), slot, x, y, z, ...
    let rows: Vec<Vec<f64>> = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    for t in [0.0, 1.5, 3.0] {
        let state = seek(&browser, &page, &dir.path().join("profile"), t);
        assert!((state["time"].as_f64().unwrap() - t).abs() < 1e-9);
        let positions = state["positions"].as_array().unwrap();
        assert_eq!(positions.len(), 6, "every drone of the scenario, in order");
        assert!(positions[1].is_null(), "drone 2 failed before the flight");
        for drone in 1..=6usize {
            let row = rows
                .iter()
                .find(|r| (r[0] - t).abs() < 1e-9 && r[1] as usize == drone);
            match row {
                None => assert!(
                    positions[drone - 1].is_null(),
                    "drone {drone} at t = {t}: not flying, so null"
                ),
                Some(r) => {
                    let p = positions[drone - 1].as_array().unwrap();
                    for k in 0..3 {
                        let got = p[k].as_f64().unwrap();
                        assert!(
                            (got - r[3 + k]).abs() <= 0.0051,
                            "drone {drone} at t = {t}, coordinate {k}: page {got}, trace {}",
                            r[3 + k]
                        );
                    }
                }
            }
        }
        if t >= 3.0 {
            assert!(positions[4].is_null(), "drone 5 failed at 2 s");
        }
        assert!(state["dc"].as_f64().unwrap() > 1.0, "D_C so far is shown");
    }
}

/// `--trace -` reads the trace from standard input (`simulate --trace - | view --trace -`): the
/// same page, byte for byte, as from the file; a bad trace there is named as such, and the
/// scenario and the trace cannot both be `-`.
#[test]
fn a_trace_on_standard_input_gives_the_page_of_the_file() {
    let (dir, path) = write_scenario("view.toml", SCENARIO);
    let path = path.to_str().unwrap();
    let piped = regroup(&["simulate", path, "--planner", "capt", "--trace", "-"]);
    assert!(piped.status.success(), "{}", stderr(&piped));
    let csv = dir.path().join("flight.csv");
    std::fs::write(&csv, &piped.stdout).unwrap();
    let (from_file, from_stdin) = (dir.path().join("file.html"), dir.path().join("stdin.html"));
    let out = regroup(&[
        "view",
        path,
        "--trace",
        csv.to_str().unwrap(),
        "-o",
        from_file.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", stderr(&out));
    let trace = String::from_utf8(piped.stdout).unwrap();
    let view = |to: &std::path::Path, input: &str| {
        regroup_with_stdin(
            &["view", path, "--trace", "-", "-o", to.to_str().unwrap()],
            input,
        )
    };
    let out = view(&from_stdin, &trace);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        std::fs::read(&from_file).unwrap(),
        std::fs::read(&from_stdin).unwrap()
    );
    let bad = dir.path().join("bad.html");
    let out = view(&bad, "a,b,c\n1,2,3\n");
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("the trace on standard input, line 1"),
        "{}",
        stderr(&out)
    );
    assert!(!bad.exists());
    let both = regroup_with_stdin(&["view", "-", "--trace", "-", "-o", "x.html"], &trace);
    assert_eq!(both.status.code(), Some(2));
    assert!(stderr(&both).contains("cannot both"), "{}", stderr(&both));
}

#[test]
fn view_refuses_bad_input_with_its_name() {
    let (dir, path) = write_scenario("view.toml", SCENARIO);
    let path = path.to_str().unwrap();
    let page = dir.path().join("f.html");
    refused(
        &[
            "view",
            path,
            "--frame-rate",
            "0",
            "-o",
            page.to_str().unwrap(),
        ],
        &["--frame-rate must be"],
    );
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "a,b,c\n1,2,3\n").unwrap();
    refused(
        &[
            "view",
            path,
            "--trace",
            bad.to_str().unwrap(),
            "-o",
            page.to_str().unwrap(),
        ],
        &["bad.csv, line 1"],
    );
    assert!(!page.exists(), "no partial file");
    // A speed for the step reference, which has none, is refused as `simulate` refuses it.
    let report = dir.path().join("report");
    for command in [
        vec!["view", path, "-o", page.to_str().unwrap()],
        vec!["report", path, "--out", report.to_str().unwrap()],
    ] {
        let mut args = command.clone();
        args.extend(["--max-speed", "2", "--reference", "step"]);
        refused(
            &args,
            &["--max-speed sets the speed of synchronized references"],
        );
    }
    assert!(!page.exists() && !report.exists());
    // With --safe at a speed the flight margin was not measured at, both say so, as simulate.
    for command in [
        vec!["view", path, "-o", page.to_str().unwrap()],
        vec![
            "report",
            path,
            "--planners",
            "capt",
            "--out",
            report.to_str().unwrap(),
        ],
    ] {
        let mut args = command.clone();
        args.extend(["--safe", "--max-speed", "2"]);
        let run = regroup(&args);
        assert!(
            stderr(&run).contains("at --max-speed 2 it is not validated"),
            "{}",
            stderr(&run)
        );
    }
    refused(
        &[
            "view",
            path,
            "--safe",
            "--max-speed",
            "-1",
            "-o",
            page.to_str().unwrap(),
        ],
        &["--max-speed must be positive"],
    );
}

/// A trace cut short or edited is refused, naming the line or the drone: a row with a field
/// more or less than the header, a row missing in the middle, a survivor left out, the last
/// rows of the flight cut off at a line's end; the whole trace plays.
#[test]
fn view_refuses_a_trace_cut_short_or_edited() {
    let (dir, path) = write_scenario("view.toml", SCENARIO);
    let path = path.to_str().unwrap();
    let flown = regroup(&["simulate", path, "--planner", "capt", "--trace", "-"]);
    assert!(flown.status.success(), "{}", stderr(&flown));
    let whole = String::from_utf8(flown.stdout).unwrap();
    let lines: Vec<&str> = whole.lines().collect();
    let page = dir.path().join("page.html");
    let view = |name: &str, text: String| {
        let csv = dir.path().join(name);
        std::fs::write(&csv, text).unwrap();
        regroup(&[
            "view",
            path,
            "--trace",
            csv.to_str().unwrap(),
            "-o",
            page.to_str().unwrap(),
        ])
    };
    let played = view("whole.csv", whole.clone());
    assert!(played.status.success(), "{}", stderr(&played));
    std::fs::remove_file(&page).unwrap();
    let joined = |rows: Vec<String>| rows.join("\n") + "\n";
    let mut extra: Vec<String> = lines.iter().map(|l| (*l).to_owned()).collect();
    extra[5].push_str(",0");
    let mut gap: Vec<String> = extra.clone();
    gap[5] = lines[5].to_owned();
    gap.remove(40);
    let drone = lines[1].split(',').nth(1).unwrap().to_owned();
    let without: Vec<String> = lines
        .iter()
        .filter(|l| l.split(',').nth(1) != Some(drone.as_str()))
        .map(|l| (*l).to_owned())
        .collect();
    let cut: Vec<String> = lines[..lines.len() - 1]
        .iter()
        .map(|l| (*l).to_owned())
        .collect();
    // The last row torn in its middle (a copy stopped mid-line).
    let torn = &whole[..whole.len() - lines[lines.len() - 1].len() / 2 - 1];
    for (name, text, expected) in [
        (
            "extra.csv",
            joined(extra),
            "line 6: 11 fields, expected 10".to_owned(),
        ),
        (
            "gap.csv",
            joined(gap),
            "rows are missing or out of order".to_owned(),
        ),
        (
            "without.csv",
            joined(without),
            format!("drone {drone} is not in the trace"),
        ),
        ("cut.csv", joined(cut), "is the trace cut short".to_owned()),
        (
            "torn.csv",
            torn.to_owned(),
            "is the trace cut short".to_owned(),
        ),
    ] {
        let out = view(name, text);
        assert_eq!(out.status.code(), Some(2), "{name}: {}", stderr(&out));
        assert!(stderr(&out).contains(&expected), "{name}: {}", stderr(&out));
        assert!(!page.exists(), "{name}: no page");
    }
    // Another scenario's trace is named as such, not as one cut short.
    let other = regroup(&["simulate", "paper-s1-c1", "--trace", "-"]);
    let out = view("other.csv", String::from_utf8(other.stdout).unwrap());
    assert_eq!(out.status.code(), Some(2), "{}", stderr(&out));
    assert!(
        stderr(&out).contains("is this trace of view-test?"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn playwright_drives_the_page_seeks_plays_and_sees_no_network() {
    let python = python_with("playwright.sync_api");
    let (Some(python), Some(_)) = (python, chromium()) else {
        assert!(
            std::env::var_os("CI").is_none(),
            "CI must have Playwright and chromium: scripts/test and .ci/run install them"
        );
        eprintln!(
            "SKIPPED the Playwright check: no Python with playwright (scripts/test sets one up) \
             or no chromium"
        );
        return;
    };
    let text = run_python_test(&python, "view/test_view.py", &["check"]);
    assert!(text.contains("no network request"), "{text}");
}
