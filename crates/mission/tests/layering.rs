//! The layering of ARCHITECTURE.md holds: the simulator does not depend on the planners (the
//! mission layer, above both, connects them), and only the simulator may use `unsafe`.

use std::path::Path;

fn manifest(krate: &str) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("..")
        .join(krate)
        .join("Cargo.toml");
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

#[test]
fn every_crate_but_the_simulator_forbids_unsafe_code() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    for (krate, file) in [
        ("core", "src/lib.rs"),
        ("plan", "src/lib.rs"),
        ("mission", "src/lib.rs"),
        ("metrics", "src/lib.rs"),
        ("report", "src/lib.rs"),
        ("cli", "src/main.rs"),
    ] {
        let source = std::fs::read_to_string(root.join(krate).join(file)).unwrap();
        assert!(
            source.contains("#![forbid(unsafe_code)]"),
            "crates/{krate}/{file} does not forbid unsafe code"
        );
    }
}
