#!/usr/bin/env bash
# Sets up bench/.venv with bench/requirements.txt, builds regroup in release, and runs
# compare_scipy.py with any arguments given (default n = 1000, 5000, 10000); with --sparse as the
# first argument, compare_scipy_sparse.py instead (default n = 100,000). Not part of the tests.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ ! -x bench/.venv/bin/python ]; then
  python3 -m venv bench/.venv
  bench/.venv/bin/pip install --quiet -r bench/requirements.txt
fi
cargo build --release --quiet
script=bench/compare_scipy.py
if [ "${1:-}" = "--sparse" ]; then
  shift
  script=bench/compare_scipy_sparse.py
fi
bench/.venv/bin/python "$script" "$@"
