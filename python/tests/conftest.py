"""Shared fixtures: the CLI binary (the reference the package is checked against), its JSON, and
memory measurements.

The CLI is `target/release/regroup` of this checkout (else `target/debug/regroup`, which `cargo
test --workspace` builds), copied once per session into a temporary directory (it may be rebuilt
while the tests run). Set REGROUP_TEST_CLI to use another binary. Tests that need it are skipped,
with a message, when there is none.
"""
from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
PAPER_TABLES = REPO / "data" / "paper_tables.json"


def pytest_configure(config):
    config.addinivalue_line("markers", "slow: takes seconds (a Dask cluster, 10,000-call loops); "
                                       "deselect with -m 'not slow'")


class Cli:
    """Runs the regroup binary; ``json(...)`` parses its --json output."""

    def __init__(self, path: pathlib.Path):
        self.path = path

    def run(self, *args, check=True) -> subprocess.CompletedProcess:
        done = subprocess.run([str(self.path), *map(str, args)], capture_output=True, text=True,
                              timeout=120)
        if check and done.returncode not in (0, 3):
            raise AssertionError(f"regroup {' '.join(map(str, args))} exited "
                                 f"{done.returncode}: {done.stderr}")
        return done

    def json(self, *args) -> dict:
        return json.loads(self.run(*args, "--json", "--quiet").stdout)


@pytest.fixture(scope="session")
def cli(tmp_path_factory) -> Cli:
    if "REGROUP_TEST_CLI" in os.environ:
        candidates = [pathlib.Path(os.environ["REGROUP_TEST_CLI"])]
    else:
        candidates = [REPO / "target" / profile / "regroup" for profile in ("release", "debug")]
    source = next((c for c in candidates if c.is_file()), None)
    if source is None:
        pytest.skip(f"no regroup binary at {' or '.join(map(str, candidates))} (cargo build "
                    "--release, or set REGROUP_TEST_CLI)")
    copy = tmp_path_factory.mktemp("cli") / "regroup"
    shutil.copy2(source, copy)
    return Cli(copy)


@pytest.fixture(scope="session")
def paper_tables() -> dict:
    return json.loads(PAPER_TABLES.read_text())


def rss_mb() -> float:
    """This process's resident set size, MB (Linux /proc; else ru_maxrss, a peak)."""
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    import resource

    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
