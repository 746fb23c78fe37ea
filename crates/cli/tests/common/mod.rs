//! Helpers shared by the command-line tests: run the real binary, read what it printed, write
//! a scenario file. (Each test binary uses some of them.)
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Runs the `regroup` binary with `args`.
pub fn regroup(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_regroup"))
        .args(args)
        .output()
        .expect("the regroup binary runs")
}

/// What a run printed on stdout.
pub fn stdout(output: &Output) -> String {
    String::from_utf8_lossy(&output.stdout).into_owned()
}

/// What a run printed on stderr.
pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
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
