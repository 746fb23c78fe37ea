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

`--layout fill-first` (issue 15): survivors closing ranks. The instance is made by regroup itself,
`regroup generate grid --n N --spacing 4 --fail-fraction 0.1 --seed SEED` (a grid 4 m apart, 10 %
of the drones failed anywhere), and timed with `regroup bench --scenario FILE` (whose fill is
`first`, as `regroup plan`'s default: the M survivors take slots 1..M). The script reads the
same file: survivors are the drones not in `failure.failed` (1-based drone numbers), each at its
`failure.positions` entry or else at its own slot; the targets are the first M slots; 2D slots
and positions are lifted to the formation's altitude. It checks that reading against
`regroup show FILE --json` (its `survivors` and `slots_to_fill`), and the optima against
regroup's own: scipy's linear_sum_assignment on the M x M distances (against min-total) and
squared distances (against capt), and beside it POT's network simplex, `ot.emd` with uniform
weights 1/M on the same matrices (its cost times M is the assignment's optimum; median of
--pot-repeat runs). Here n is the formation's size and M = n - failed the problem's. min-max is
left out of this layout (scipy has no bottleneck solver to compare it with, and at 30,000 and
beyond regroup's min-max is not yet fast: BENCHMARKS.md).

    bench/run_compare.sh                      # sets up bench/.venv, builds regroup, runs this
    bench/.venv/bin/python bench/compare_scipy.py --n 1000,5000,10000 --repeat 3
    bench/run_compare.sh --layout fill-first --n 10000 --repeat 3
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

try:
    import ot  # POT, for --layout fill-first
except ImportError:
    ot = None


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


def regroup_bench_file(binary, path, repeat, planners):
    """Times a scenario file with `regroup bench --scenario`. Per planner: the bench row (median
    search time, median whole-plan time, the plan's totals)."""
    out = subprocess.run(
        [binary, "bench", "--scenario", path, "--planner", planners,
         "--repeat", str(repeat), "--json"],
        check=True, capture_output=True, text=True,
    )
    return {row["planner"]: row for row in json.loads(out.stdout)}


def regroup_bench(binary, slots, starts, repeat, planners="min-total,capt,min-max",
                  drone_radius=0.01):
    """Writes the instance as a scenario file and times it with `regroup bench --scenario`."""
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
        return regroup_bench_file(binary, path, repeat, planners)


def fill_first_file(binary, n, seed, path):
    """regroup's own fill-first grid: n slots 4 m apart, 10 % of the drones failed."""
    subprocess.run(
        [binary, "--quiet", "generate", "grid", "--n", str(n), "--spacing", "4",
         "--fail-fraction", "0.1", "--seed", str(seed), "-o", path],
        check=True, capture_output=True, text=True,
    )


def fill_first_problem(binary, path):
    """The survivors' positions and the slots they must fill (the first M), read from the
    scenario file and checked against `regroup show FILE --json`."""
    with open(path) as f:
        spec = json.load(f)
    altitude = float(spec["formation"].get("altitude", 0.0))

    def lift(points):
        return np.array([p if len(p) == 3 else [p[0], p[1], altitude] for p in points],
                        dtype=float)

    slots = lift(spec["formation"]["slots"])
    failure = spec.get("failure", {})
    failed = set(failure.get("failed", []))  # drone numbers, 1-based
    positions = lift(failure["positions"]) if failure.get("positions") else slots
    survivors = [i for i in range(len(slots)) if i + 1 not in failed]
    shown = json.loads(subprocess.run(
        [binary, "--quiet", "show", path, "--json"], check=True, capture_output=True, text=True,
    ).stdout)
    if (shown["survivors"] != [i + 1 for i in survivors]
            or shown["slots_to_fill"] != list(range(1, len(survivors) + 1))):
        sys.exit(f"{path}: this script's reading of the survivors or the slots to fill is not "
                 "regroup's (`regroup show --json`)")
    return positions[survivors], slots[:len(survivors)]


def pot_solve(cost, repeat):
    """POT's network simplex with uniform weights 1/M; returns the median time and the optimum of
    the assignment (the transport cost times M)."""
    m = cost.shape[0]
    weights = np.full(m, 1.0 / m)
    times, total = [], None
    for _ in range(repeat):
        started = time.perf_counter()
        plan, log = ot.emd(weights, weights, cost, numItermax=10**9, log=True)
        times.append(time.perf_counter() - started)
        if log["warning"] is not None:
            sys.exit(f"ot.emd did not reach the optimum: {log['warning']}")
        total = float(np.vdot(plan, cost)) * m
        del plan
    return statistics.median(times), total


def agrees(ours, theirs):
    return abs(ours - theirs) <= 1e-9 * abs(theirs)


def fill_first_rows(args):
    print(f"POT {ot.__version__}; grid 4 m apart, 10 % failed, seed {args.seed}; "
          f"POT runs: {args.pot_repeat}", flush=True)
    header = ("n", "M", "regroup min-total s", "scipy lsa s", "ratio", "POT emd s", "ratio",
              "cdist s", "regroup capt s", "scipy lsa (squared) s", "ratio",
              "POT emd (squared) s", "ratio", "optima agree",
              "regroup whole plan s (min-total, capt)", "D_T", "sum of squares")
    print(" | ".join(header), flush=True)
    ok = True
    for n in [int(v) for v in args.n.split(",")]:
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "fill-first.json")
            fill_first_file(args.regroup, n, args.seed, path)
            starts, targets = fill_first_problem(args.regroup, path)
            ours = regroup_bench_file(args.regroup, path, args.repeat, "min-total,capt")
        ours_total_s = ours["min-total"]["median_solve_time_s"]
        ours_capt_s = ours["capt"]["median_solve_time_s"]

        started = time.perf_counter()
        cost = cdist(starts, targets)
        cdist_s = time.perf_counter() - started
        scipy_total_s, scipy_total = scipy_solve(cost, args.repeat)
        pot_total_s, pot_total = pot_solve(cost, args.pot_repeat)
        del cost
        squared = cdist(starts, targets, "sqeuclidean")
        scipy_capt_s, scipy_capt = scipy_solve(squared, args.repeat)
        pot_capt_s, pot_capt = pot_solve(squared, args.pot_repeat)
        del squared

        ours_total = ours["min-total"]["total_distance"]
        ours_capt = ours["capt"]["sum_squared_distance"]
        agree = (agrees(ours_total, scipy_total) and agrees(pot_total, scipy_total)
                 and agrees(ours_capt, scipy_capt) and agrees(pot_capt, scipy_capt))
        ok &= agree
        print(" | ".join([
            str(n), str(len(starts)), f"{ours_total_s:.4f}", f"{scipy_total_s:.4f}",
            f"{ours_total_s / scipy_total_s:.4f}", f"{pot_total_s:.4f}",
            f"{ours_total_s / pot_total_s:.4f}", f"{cdist_s:.4f}",
            f"{ours_capt_s:.4f}", f"{scipy_capt_s:.4f}", f"{ours_capt_s / scipy_capt_s:.4f}",
            f"{pot_capt_s:.4f}", f"{ours_capt_s / pot_capt_s:.4f}",
            "yes" if agree else
            f"NO (D_T regroup {ours_total!r} scipy {scipy_total!r} POT {pot_total!r}; "
            f"squares regroup {ours_capt!r} scipy {scipy_capt!r} POT {pot_capt!r})",
            f'{ours["min-total"]["median_time_s"]:.4f}, {ours["capt"]["median_time_s"]:.4f}',
            f"{scipy_total:.4f}", f"{scipy_capt:.1f}",
        ]), flush=True)
    return ok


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
    parser.add_argument("--layout", choices=["jittered", "uniform", "fill-first"],
                        default="jittered")
    parser.add_argument("--pot-repeat", type=int, default=None,
                        help="fill-first: timed ot.emd runs per matrix (default: --repeat)")
    parser.add_argument("--regroup", default=os.path.join("target", "release", "regroup"))
    args = parser.parse_args()

    print(f"numpy {np.__version__}, scipy {__import__('scipy').__version__}, "
          f"{os.cpu_count()} cores, layout {args.layout}", flush=True)
    if args.layout == "fill-first":
        if ot is None:
            sys.exit("--layout fill-first needs POT (`pip install -r bench/requirements.txt`)")
        if args.pot_repeat is None:
            args.pot_repeat = args.repeat
        sys.exit(0 if fill_first_rows(args) else 1)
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
