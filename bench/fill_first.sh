#!/usr/bin/env bash
# Issue 15's table: plans for formations whose survivors must close ranks. For each n, a grid
# (`regroup generate grid --n N --spacing 4 --fail-fraction 0.1`: 10 % failed, the survivors fill
# slots 1..N), then `regroup plan FILE --planner P --json`; prints the planning time of each
# (planning_time_s from the JSON, so not the file's loading) and peak memory, and the optimum.
# A run still going after TIMEOUT seconds (default 300) is stopped.
# Usage: bench/fill_first.sh [REGROUP] [N ...]   (default target/release/regroup, 10000 30000 100000)
set -uo pipefail
regroup=$(realpath "${1:-target/release/regroup}")
shift || true
sizes=("$@")
[ ${#sizes[@]} -eq 0 ] && sizes=(10000 30000 100000)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| n | planner | planning time (s) | peak memory (MB) | objective |"
echo "| ---: | --- | ---: | ---: | --- |"
for n in "${sizes[@]}"; do
  "$regroup" generate grid --n "$n" --spacing 4 --fail-fraction 0.1 -o "$work/g.toml" 2>/dev/null
  for planner in capt min-total min-max; do
    if /usr/bin/time -f "%M" -o "$work/mem" timeout "${TIMEOUT:-300}" \
        "$regroup" plan "$work/g.toml" --planner "$planner" --json >"$work/out.json" 2>/dev/null; then
      python3 - "$work/out.json" "$(tail -n 1 "$work/mem")" "$n" "$planner" <<'PY'
import json, sys
plan = json.load(open(sys.argv[1]))
objective = {"capt": ("sum of squares", "sum_squared_distance"),
             "min-total": ("D_T", "total_distance"),
             "min-max": ("D_M", "max_distance")}[sys.argv[4]]
print(f"| {sys.argv[3]} | {sys.argv[4]} | {plan['planning_time_s']:.2f} | "
      f"{int(sys.argv[2]) // 1024} | {objective[0]} {plan[objective[1]]:.4f} |")
PY
    else
      echo "| $n | $planner | > ${TIMEOUT:-300} (stopped) | | |"
    fi
  done
done
