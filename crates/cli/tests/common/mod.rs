//! Helpers shared by the command-line tests: run the real binary, read what it printed, write
//! a scenario file. (Each test binary uses some of them.)
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Every planner, in `regroup plan --list`'s order.
pub const PLANNERS: [&str; 7] = [
    "tps",
    "doa",
    "toa",
    "min-total",
    "min-max",
    "capt",
    "min-energy",
];

/// The `regroup` binary, keeping min-energy's energy tables in the build folder (unless
/// `REGROUP_CACHE_DIR` says where: scripts/test does) rather than the user's cache.
pub fn regroup_command() -> Command {
    let mut command = Command::new(env!("CARGO_BIN_EXE_regroup"));
    if std::env::var_os("REGROUP_CACHE_DIR").is_none() {
        command.env(
            "REGROUP_CACHE_DIR",
            PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("energy-tables"),
        );
    }
    command
}

/// Runs the `regroup` binary with `args`.
pub fn regroup(args: &[&str]) -> Output {
    regroup_command()
        .args(args)
        .output()
        .expect("the regroup binary runs")
}

/// A fill-first grid of 40 slots, 12 failed, on which tps's plan sends two drones to one slot
/// (the known collapse of the paper's method): `generate`'s arguments.
pub const GRID_40_TPS_COLLAPSES: [&str; 9] = [
    "grid",
    "--n",
    "40",
    "--spacing",
    "3",
    "--fail-fraction",
    "0.3",
    "--seed",
    "1",
];

/// `regroup generate ARGS -o DIR/NAME` (asserted to succeed): the file's path, as a string.
pub fn generated(dir: &std::path::Path, name: &str, args: &[&str]) -> String {
    let path = dir.join(name).to_str().expect("a UTF-8 path").to_owned();
    let mut all = vec!["generate"];
    all.extend_from_slice(args);
    all.extend(["-o", path.as_str()]);
    let made = regroup(&all);
    assert!(made.status.success(), "{}", stderr(&made));
    path
}

/// What a run printed on stdout.
pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// What a run printed on stderr.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// Runs regroup with `args` and `input` on its stdin.
pub fn regroup_with_stdin(args: &[&str], input: &str) -> Output {
    use std::io::Write;
    let mut child = regroup_command()
        .args(args)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // A command that refuses its arguments exits without reading its input: the pipe breaks.
    if let Err(e) = child.stdin.take().unwrap().write_all(input.as_bytes()) {
        assert_eq!(e.kind(), std::io::ErrorKind::BrokenPipe, "{e}");
    }
    child.wait_with_output().unwrap()
}

/// Runs `regroup` with `args`, which must refuse them as bad input: exit code 2, nothing on
/// stdout, and a message on stderr containing each of `says`. Returns the message.
pub fn refused(args: &[&str], says: &[&str]) -> String {
    let output = regroup(args);
    let message = stderr(&output);
    assert_eq!(
        output.status.code(),
        Some(2),
        "{args:?} was not refused as bad input; stderr:\n{message}"
    );
    assert!(
        output.stdout.is_empty(),
        "{args:?} was refused but printed on stdout:\n{}\nstderr:\n{message}",
        stdout(&output)
    );
    for needle in says {
        assert!(
            message.contains(needle),
            "{args:?}: {needle:?} is not in stderr:\n{message}"
        );
    }
    message
}

/// A scenario file with `contents` in a fresh temporary folder; the folder lives as long as the
/// returned guard.
pub fn write_scenario(file_name: &str, contents: &str) -> (tempfile::TempDir, PathBuf) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join(file_name);
    std::fs::write(&path, contents).expect("the scenario file is written");
    (dir, path)
}

/// Chromium (or Chrome) on PATH, for the tests that render pages in a real browser.
pub fn chromium() -> Option<PathBuf> {
    ["chromium", "chromium-browser", "google-chrome"]
        .iter()
        .find_map(|name| {
            std::env::var_os("PATH").and_then(|paths| {
                std::env::split_paths(&paths)
                    .map(|dir| dir.join(name))
                    .find(|p| p.is_file())
            })
        })
}

/// The page at `url` (a `file://` address) as headless Chromium leaves its DOM after loading
/// (`--dump-dom`), and what the browser logged on stderr. `profile`: a scratch folder.
pub fn dump_dom(
    browser: &std::path::Path,
    url: &str,
    profile: &std::path::Path,
) -> (String, String) {
    let output = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg("--dump-dom")
        .arg(url)
        .output()
        .expect("the browser runs");
    assert!(output.status.success(), "the browser failed");
    (
        String::from_utf8_lossy(&output.stdout).into_owned(),
        String::from_utf8_lossy(&output.stderr).into_owned(),
    )
}

/// The Python of `REGROUP_TEST_PYTHON` (scripts/test's venv), else `python3`, if it can import
/// `module`.
pub fn python_with(module: &str) -> Option<String> {
    let python = std::env::var("REGROUP_TEST_PYTHON").unwrap_or_else(|_| "python3".into());
    let ok = std::process::Command::new(&python)
        .args(["-c", &format!("import {module}")])
        .output()
        .is_ok_and(|o| o.status.success());
    ok.then_some(python)
}

/// Runs the test script `tests/SCRIPT` with `python` against this build's `regroup`, with
/// `args` after `--regroup BIN`; panics with its whole output unless it exits 0.
pub fn run_python_test(python: &str, script: &str, args: &[&str]) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests")
        .join(script);
    let output = std::process::Command::new(python)
        .arg(path)
        .args(["--regroup", env!("CARGO_BIN_EXE_regroup")])
        .args(args)
        .output()
        .expect("python runs");
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(output.status.success(), "{script} {args:?}:\n{text}");
    text
}
