#!/usr/bin/env bash
# Issue 15's layouts where the survivors close ranks, timed for one or more regroup binaries in
# turn on the same files (so a baseline and a candidate share the machine's state).
# For each layout and n: `regroup generate SHAPE --n N --spacing 4 --fail-fraction F
# [--failure cluster]`, then for each planner and binary `regroup plan FILE --planner P --json`;
# prints planning_time_s (planning and its separation certificate, not loading the file), the peak
# memory of the command and the objective. A run still going after TIMEOUT seconds (default 300)
# is stopped.
# Usage: bench/hard_layouts.sh "LAYOUT ..." "N ..." "PLANNER ..." REGROUP [REGROUP ...]
#   layouts: fill-first fill-first-30 cluster sphere ring
#   e.g. bench/hard_layouts.sh "ring sphere" "100000" "capt min-total min-max" target/release/regroup
set -uo pipefail
layouts=($1) sizes=($2) planners=($3)
shift 3
binaries=("$@")
[ ${#binaries[@]} -eq 0 ] && binaries=(target/release/regroup)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
echo "| layout | n | planner | binary | planning time (s) | peak memory (MB) | objective |"
echo "| --- | ---: | --- | --- | ---: | ---: | --- |"
for layout in "${layouts[@]}"; do
  case "$layout" in
    fill-first) args=(grid --fail-fraction 0.1) ;;
    fill-first-30) args=(grid --fail-fraction 0.3) ;;
    cluster) args=(grid --fail-fraction 0.1 --failure cluster) ;;
    sphere) args=(sphere --fail-fraction 0.1) ;;
    ring) args=(ring --fail-fraction 0.1) ;;
    *) echo "unknown layout $layout" >&2; exit 2 ;;
  esac
  for n in "${sizes[@]}"; do
    "${binaries[0]}" generate "${args[0]}" --n "$n" --spacing 4 "${args[@]:1}" -o "$work/g.toml" 2>/dev/null
    for planner in "${planners[@]}"; do
      for binary in "${binaries[@]}"; do
        if /usr/bin/time -f "%M" -o "$work/mem" timeout "${TIMEOUT:-300}" \
            "$binary" plan "$work/g.toml" --planner "$planner" --json >"$work/out.json" 2>/dev/null; then
          python3 - "$work/out.json" "$(tail -n 1 "$work/mem")" "$layout" "$n" "$planner" "$binary" <<'PY'
import json, sys
plan = json.load(open(sys.argv[1]))
objective = {"capt": ("sum of squares", "sum_squared_distance"),
             "min-total": ("D_T", "total_distance"),
             "min-max": ("D_M", "max_distance")}[sys.argv[5]]
print(f"| {sys.argv[3]} | {sys.argv[4]} | {sys.argv[5]} | {sys.argv[6]} | "
      f"{plan['planning_time_s']:.2f} | {int(sys.argv[2]) // 1024} | "
      f"{objective[0]} {plan[objective[1]]:.4f} |")
PY
        else
          echo "| $layout | $n | $planner | $binary | > ${TIMEOUT:-300} (stopped) | | |"
        fi
      done
    done
  done
done
