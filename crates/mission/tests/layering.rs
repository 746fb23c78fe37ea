//! The layering of ARCHITECTURE.md holds: the simulator does not depend on the planners (the
//! mission layer, above both, connects them), and only the simulator may use `unsafe`.

use std::path::{Path, PathBuf};

fn crates_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn manifest(krate: &str) -> String {
    let path = crates_dir().join(krate).join("Cargo.toml");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn the_simulator_does_not_depend_on_the_planners() {
    let sim = manifest("sim");
    assert!(
        !sim.contains("regroup-plan") && !sim.contains("regroup-mission"),
        "crates/sim/Cargo.toml names a crate above it:\n{sim}"
    );
    let mission = manifest("mission");
    assert!(
        mission.contains("regroup-plan.workspace") && mission.contains("regroup-sim.workspace")
    );
}

/// Every crate of the workspace (each folder of `crates/`, so a new one is checked too) but the
/// simulator starts its crate root with `#![forbid(unsafe_code)]`, as an attribute line, not in
/// a comment.
#[test]
fn every_crate_but_the_simulator_forbids_unsafe_code() {
    let mut checked = 0;
    for entry in std::fs::read_dir(crates_dir()).unwrap() {
        let dir = entry.unwrap().path();
        if !dir.join("Cargo.toml").exists() || dir.ends_with("sim") {
            continue;
        }
        let root = ["src/lib.rs", "src/main.rs"]
            .iter()
            .map(|f| dir.join(f))
            .find(|p| p.exists())
            .unwrap_or_else(|| panic!("{}: no crate root", dir.display()));
        let source = std::fs::read_to_string(&root).unwrap();
        assert!(
            source
                .lines()
                .any(|line| line.trim() == "#![forbid(unsafe_code)]"),
            "{} does not forbid unsafe code",
            root.display()
        );
        checked += 1;
    }
    assert!(checked >= 6, "only {checked} crates found");
}
