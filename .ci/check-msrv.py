#!/usr/bin/env python3
"""The workspace's rust-version is honest: at least what regroup's own code needs, and at least
every dependency's declared rust-version. (CI cannot fetch an older toolchain, so this checks the
declarations; clippy's `incompatible_msrv` lint, on by default and run with -D warnings, checks
the standard-library APIs our code calls against the same number.)

What regroup's own code needs:
- 1.85: edition 2024;
- 1.86: `#[target_feature]` on safe functions (crates/sim/src/lanes.rs);
- 1.89: the AVX-512 target features (`avx512f`, same file).
"""
import json
import subprocess
import sys

OWN_CODE_NEEDS = (1, 89)


def version(text):
    parts = [int(p) for p in text.split(".")]
    return tuple(parts + [0] * (3 - len(parts)))[:2]


meta = json.loads(
    subprocess.run(
        ["cargo", "metadata", "--format-version", "1", "--locked"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout
)
members = set(meta["workspace_members"])
ours = {version(p["rust_version"]) for p in meta["packages"] if p["id"] in members}
if len(ours) != 1:
    sys.exit(f"check-msrv: the workspace's crates declare different rust-versions: {ours}")
declared = ours.pop()
problems = []
if declared < OWN_CODE_NEEDS:
    problems.append(f"regroup's own code needs {OWN_CODE_NEEDS}, the workspace says {declared}")
for p in meta["packages"]:
    if p["id"] in members or not p.get("rust_version"):
        continue
    if version(p["rust_version"]) > declared:
        problems.append(f"{p['name']} {p['version']} needs Rust {p['rust_version']}")
if problems:
    sys.exit("check-msrv: rust-version " + ".".join(map(str, declared)) + " is too low:\n  "
             + "\n  ".join(problems))
print("check-msrv: rust-version", ".".join(map(str, declared)), "covers our code and every dependency")
