#!/usr/bin/env bash
# The README's short tour, run on formations of one's own instead of the paper's: a generated
# 3,000-drone grid and a 1,000-drone cubic lattice (3D), every command with its default flags.
# Prints a Markdown table (command, exit code, wall time, peak memory, what it said) for
# docs/TOUR.md. Usage: scripts/tour.sh [REGROUP_BINARY] (default target/release/regroup).
# Exit codes: 0 ok, 3 ran but no acceptable result (docs: `regroup --help`); a command still
# running after TOUR_TIMEOUT seconds (default 300) is stopped and shown as "stopped".
set -uo pipefail
regroup=$(realpath "${1:-target/release/regroup}")
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
"$regroup" -q generate grid --n 3000 -o grid.toml
"$regroup" -q generate lattice --n 1000 -o lattice.toml

echo "| command | exit | time (s) | peak memory (MB) | last line of output |"
echo "| --- | --- | --- | --- | --- |"
run() {
  local code seconds kb
  /usr/bin/time -f "%e %M" -o time.txt timeout "${TOUR_TIMEOUT:-300}" "$regroup" "$@" \
    >out.txt 2>err.txt
  code=$?
  if [ "$code" = 124 ]; then
    echo "| \`regroup $*\` | stopped | > ${TOUR_TIMEOUT:-300} | | |"
    return
  fi
  # GNU time puts "Command exited with non-zero status N" first when the command fails.
  read -r seconds kb < <(tail -n 1 time.txt)
  # The result's last line (stdout), or the message (stderr) when stdout is empty.
  local said
  said=$(grep -v '^\s*$' out.txt | tail -n 1 | cut -c1-110)
  if [ -z "$said" ] || [ "$code" != 0 ]; then
    said=$(grep -v '^\s*$' err.txt | tail -n 1 | cut -c1-110)
  fi
  said=${said//|/\\|}
  echo "| \`regroup $*\` | $code | $seconds | $((kb / 1024)) | ${said} |"
}
for f in grid.toml lattice.toml; do
  run show "$f"
  run show "$f" --json
  run plan --list
  run plan "$f" --planner doa
  run plan "$f" --planner toa --json
  run plan "$f" --planner capt --fill best
  run plan "$f" --planner tps --lambda 1000
  run simulate "$f"
  run simulate "$f" --planner capt --reference synchronized --json
  run simulate "$f" --trace trace.csv
  echo "|  (trace.csv: $(du -m trace.csv 2>/dev/null | cut -f1) MB) | | | | |"
  rm -f trace.csv
  run plan "$f" --planner min-total --safe
  run simulate "$f" --thrust-to-weight 1.2
  run simulate "$f" --safe
  run bench --scenario "$f"
  run report "$f" --out report
  run view "$f" --planner capt -o flight.html
  rm -rf report flight.html
done
