"""regroup's exact planners against scipy's linear_sum_assignment, same instances, same moment.

For each n: n drones at random points of a 1 km square and n slots at other random points,
written as one regroup scenario file. `--layout jittered` (the default): both are jittered grids
(a random cell of a sqrt(n) x sqrt(n) grid each, a random point in its middle 60 %), as
`regroup bench` makes them; when n is a perfect square every cell is taken in both, so the optimum
is close to the identity and easy. `--layout uniform`: independent uniform points, the harder
reading of "random drones" (an optimum with long chains of shifts). regroup times it (`regroup
bench --scenario FILE`: the median of --repeat runs of the planner's search alone, which computes
every cost from coordinates, and beside it the whole plan with its checks and separation
certificate); scipy solves the same problem from the cost matrix (median of --repeat runs;
building the matrix with cdist is timed separately and reported beside it). The optima must
agree to 1e-9 relative.

    bench/run_compare.sh                      # sets up bench/.venv, builds regroup, runs this
    bench/.venv/bin/python bench/compare_scipy.py --n 1000,5000,10000 --repeat 3
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from scipy.optimize import linear_sum_assignment
from scipy.spatial.distance import cdist


def jittered(n, rng):
    side = int(np.ceil(np.sqrt(n)))
    cell = 1000.0 / side
    cells = rng.permutation(side * side)[:n]
    x = (cells % side + rng.uniform(0.2, 0.8, n)) * cell
    y = (cells // side + rng.uniform(0.2, 0.8, n)) * cell
    return np.column_stack([x, y])


def instance(n, seed, layout):
    """n slots and n drone positions (metres), seeded by seed + n."""
    rng = np.random.default_rng(seed + n)
    if layout == "jittered":
        return jittered(n, rng), jittered(n, rng)
    return rng.uniform(0.0, 1000.0, (n, 2)), rng.uniform(0.0, 1000.0, (n, 2))


def regroup_bench(binary, slots, starts, repeat, planners="min-total,capt,min-max",
                  drone_radius=0.01):
    """Writes the instance as a scenario file and times it with `regroup bench --scenario`.
    Per planner: the bench row (median search time, median whole-plan time, the plan's totals)."""
    spec = {
        "name": f"scipy-compare-{len(starts)}",
        "formation": {"slots": slots.tolist(), "altitude": 10.0},
        "failure": {"failed": [], "positions": starts.tolist()},
        "safety": {"drone_radius": drone_radius},
    }
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "instance.json")
        with open(path, "w") as f:
            json.dump(spec, f)
        out = subprocess.run(
            [binary, "bench", "--scenario", path, "--planner", planners,
             "--repeat", str(repeat), "--json"],
            check=True, capture_output=True, text=True,
        )
    return {row["planner"]: row for row in json.loads(out.stdout)}


def scipy_solve(cost, repeat):
    times, total = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        rows, cols = linear_sum_assignment(cost)
        times.append(time.perf_counter() - started)
        total = cost[rows, cols].sum()
    return statistics.median(times), total


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", default="1000,5000,10000")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--layout", choices=["jittered", "uniform"], default="jittered")
    parser.add_argument("--regroup", default=os.path.join("target", "release", "regroup"))
    args = parser.parse_args()

    print(f"numpy {np.__version__}, scipy {__import__('scipy').__version__}, "
          f"{os.cpu_count()} cores, layout {args.layout}", flush=True)
    header = ("n", "regroup min-total s", "scipy lsa s", "ratio", "cdist s",
              "regroup capt s", "scipy lsa (squared) s", "ratio", "regroup min-max s",
              "min-max / min-total", "optima agree", "regroup whole plan s (min-total, capt)")
    print(" | ".join(header), flush=True)
    ok = True
    for n in [int(v) for v in args.n.split(",")]:
        slots, starts = instance(n, args.seed, args.layout)
        ours = regroup_bench(args.regroup, slots, starts, args.repeat)
        ours_total_s = ours["min-total"]["median_solve_time_s"]
        ours_capt_s = ours["capt"]["median_solve_time_s"]
        ours_max_s = ours["min-max"]["median_solve_time_s"]

        started = time.perf_counter()
        cost = cdist(starts, slots)
        cdist_s = time.perf_counter() - started
        scipy_total_s, scipy_total = scipy_solve(cost, args.repeat)
        squared = cost * cost
        scipy_capt_s, scipy_capt = scipy_solve(squared, args.repeat)
        del cost, squared

        agree = (abs(ours["min-total"]["total_distance"] - scipy_total) <= 1e-9 * scipy_total
                 and abs(ours["capt"]["sum_squared_distance"] - scipy_capt)
                 <= 1e-9 * scipy_capt)
        ok &= agree
        print(" | ".join([
            str(n), f"{ours_total_s:.4f}", f"{scipy_total_s:.4f}",
            f"{ours_total_s / scipy_total_s:.3f}", f"{cdist_s:.4f}",
            f"{ours_capt_s:.4f}", f"{scipy_capt_s:.4f}", f"{ours_capt_s / scipy_capt_s:.3f}",
            f"{ours_max_s:.4f}", f"{ours_max_s / ours_total_s:.2f}", "yes" if agree else "NO",
            f'{ours["min-total"]["median_time_s"]:.4f}, {ours["capt"]["median_time_s"]:.4f}',
        ]), flush=True)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
