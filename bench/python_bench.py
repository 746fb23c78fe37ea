"""The Python package against scipy, and its overheads, in one Python process.

1. regroup.linear_sum_assignment vs scipy.optimize.linear_sum_assignment on random dense n x n
   matrices (uniform [0, 1)): median of --repeat runs each, the optima checked equal (1e-9
   relative), and the ratio scipy / regroup.
2. regroup.assign (cost "distance" and "squared") vs scipy on n uniform random points of a 1 km
   square to n others: regroup takes the coordinates; scipy is timed on the cost matrix alone,
   WITHOUT building it (cdist's time is reported in its own column); the optima checked equal.
3. Per-call overhead of regroup.plan on paper-s1-c2: the median wall time of --plan-calls calls
   against the median of plan.planning_time_s (measured inside, around the Rust planner).
4. A flight-margin-style sweep: regroup.sweep over N generated random trials (shapes grid, ring,
   random, sphere; 4-40 slots; 10-40 % failed; spacing 1.3-5 m, random 2.6-6 m; seeded), planners
   capt and min-total, simulate=True, reference="synchronized"; serially, and on a Dask
   LocalCluster(n_workers=2, threads_per_worker=1); the rows compared (all columns but
   planning_time_s) on the first --check trials; and the tally of docs/SAFETY.md: certified plans,
   and how many of them came within 2 r_d (1 m) in flight.

regroup's solver (scans of large problems split over two threads) and its flights (drones flown in
parallel) use rayon's thread pool, one thread per core unless RAYON_NUM_THREADS says otherwise;
scipy's solver is single-threaded. The tables give regroup's CPU / wall time for that reason; run
with RAYON_NUM_THREADS=1 for one thread everywhere (the Dask workers inherit it).

Run (from the repository root, with the package installed):

    python bench/python_bench.py                                   # everything, default sizes
    python bench/python_bench.py --n 1000 --trials 200 --plan-calls 1000   # a quick look
    python bench/python_bench.py --skip lsa,assign,plan --trials 5000 --serial-trials 1000
    python bench/python_bench.py --skip lsa,assign,plan --trial-set flight-margin \
        --planners capt --trials 100000 --serial-trials 1000      # the flight-margin study

--json FILE writes every number measured.
"""
from __future__ import annotations

import argparse
import importlib.metadata
import json
import os
import platform
import statistics
import sys
import time

import numpy as np
from scipy.optimize import linear_sum_assignment as scipy_lsa
from scipy.spatial.distance import cdist

import regroup


def timed(f, *args, **kwargs):
    t = time.perf_counter()
    out = f(*args, **kwargs)
    return time.perf_counter() - t, out


def median_time(repeat, f, *args, **kwargs):
    """The median wall time of ``repeat`` calls, and the result; ``median_time.cpu`` is the
    median CPU time of this process over the same calls (all its threads: regroup's solver and
    flights use rayon's pool, scipy's solver one thread)."""
    times, cpus, out = [], [], None
    for _ in range(repeat):
        c = time.process_time()
        t, out = timed(f, *args, **kwargs)
        cpus.append(time.process_time() - c)
        times.append(t)
    median_time.cpu = statistics.median(cpus)
    return statistics.median(times), out


def same(a, b, rtol=1e-9):
    return abs(a - b) <= rtol * max(abs(a), abs(b), 1e-300)


def machine():
    info = {
        "nproc": os.cpu_count(),
        "affinity": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "loadavg": os.getloadavg() if hasattr(os, "getloadavg") else None,
        "RAYON_NUM_THREADS": os.environ.get("RAYON_NUM_THREADS", "(unset: one per core)"),
    }
    try:
        with open("/proc/cpuinfo") as f:
            info["cpu"] = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        info["cpu"] = platform.processor()
    for package in ("regroup", "numpy", "scipy", "pandas", "dask", "distributed"):
        try:
            info[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            info[package] = None
    return info


def bench_lsa(sizes, repeat, seed):
    print("\n## linear_sum_assignment, random dense n x n (uniform [0, 1)), median of "
          f"{repeat}\n")
    print("| n | scipy | regroup | scipy / regroup | regroup CPU / wall | optima equal |")
    print("| ---: | ---: | ---: | ---: | ---: | --- |")
    rows = []
    for n in sizes:
        cost = np.random.default_rng(seed + n).random((n, n))
        ts, a = median_time(repeat, scipy_lsa, cost)
        tr, b = median_time(repeat, regroup.linear_sum_assignment, cost)
        cpu = median_time.cpu
        sa, sb = cost[a].sum(), cost[b].sum()
        ok = same(sa, sb)
        rows.append(dict(n=n, scipy_s=ts, regroup_s=tr, regroup_cpu_s=cpu, ratio=ts / tr,
                         scipy_opt=sa, regroup_opt=sb, equal=ok))
        print(f"| {n:,} | {ts:.3f} s | {tr:.3f} s | {ts / tr:.2f} | {cpu / tr:.2f} | "
              f"{ok} ({sb:.6f}) |", flush=True)
    return rows


def bench_assign(sizes, repeat, seed):
    print(f"\n## assign vs scipy on uniform random points of a 1 km square, median of {repeat}")
    print("(scipy timed on the cost matrix only; building it with cdist is the cdist column)\n")
    print("| n | cost | cdist | scipy (matrix given) | regroup.assign (points) | "
          "scipy / regroup | (scipy + cdist) / regroup | regroup CPU / wall | optima equal |")
    print("| ---: | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- |")
    rows = []
    for n in sizes:
        rng = np.random.default_rng(seed + 7 * n)
        starts = rng.uniform(0, 1000, (n, 2))
        targets = rng.uniform(0, 1000, (n, 2))
        for cost, metric in (("distance", "euclidean"), ("squared", "sqeuclidean")):
            tc, matrix = median_time(repeat, cdist, starts, targets, metric)
            ts, a = median_time(repeat, scipy_lsa, matrix)
            tr, (r, c) = median_time(repeat, regroup.assign, starts, targets, cost)
            cpu = median_time.cpu
            sa, sb = matrix[a].sum(), matrix[r, c].sum()
            ok = same(sa, sb)
            rows.append(dict(n=n, cost=cost, cdist_s=tc, scipy_s=ts, regroup_s=tr,
                             regroup_cpu_s=cpu, ratio=ts / tr, ratio_with_cdist=(ts + tc) / tr,
                             scipy_opt=sa, regroup_opt=sb, equal=ok))
            print(f"| {n:,} | {cost} | {tc:.3f} s | {ts:.3f} s | {tr:.3f} s | {ts / tr:.2f} | "
                  f"{(ts + tc) / tr:.2f} | {cpu / tr:.2f} | {ok} |", flush=True)
            del matrix
    return rows


def bench_plan(calls):
    print(f"\n## regroup.plan overhead on paper-s1-c2, {calls:,} calls\n")
    s = regroup.Scenario.builtin("paper-s1-c2")
    for _ in range(min(calls, 1000)):  # warm-up
        regroup.plan(s)
    walls, inside = [], []
    for _ in range(calls):
        t = time.perf_counter()
        p = regroup.plan(s)
        walls.append(time.perf_counter() - t)
        inside.append(p.planning_time_s)
    w, i = statistics.median(walls), statistics.median(inside)
    dict_times = [timed(p.to_dict)[0] for _ in range(min(calls, 1000))]
    d = statistics.median(dict_times)
    print("| | median | p10 | p90 |")
    print("| --- | ---: | ---: | ---: |")
    for label, xs in (("plan() wall time, per call", walls),
                      ("plan.planning_time_s (inside Rust)", inside)):
        q = np.percentile(xs, [10, 90])
        print(f"| {label} | {statistics.median(xs) * 1e6:.1f} us | {q[0] * 1e6:.1f} us | "
              f"{q[1] * 1e6:.1f} us |")
    print(f"\noverhead outside the planner (median wall - median inside): {(w - i) * 1e6:.1f} us"
          f" per call; Plan.to_dict(): {d * 1e6:.1f} us")
    return dict(calls=calls, wall_median_s=w, inside_median_s=i, overhead_s=w - i,
                to_dict_median_s=d)


def trial(k):
    """Trial k: a seeded random formation, as docs/SAFETY.md's trials (no 3D lifting)."""
    rng = np.random.default_rng([20260, k])
    shape = ("grid", "ring", "random", "sphere")[int(rng.integers(4))]
    spacing = rng.uniform(2.6, 6.0) if shape == "random" else rng.uniform(1.3, 5.0)
    return regroup.generate(shape, int(rng.integers(4, 41)), spacing=float(spacing),
                            fail_fraction=float(rng.uniform(0.1, 0.4)),
                            seed=int(rng.integers(2**63)))


def tally(frame):
    certified = frame[frame.certified]
    return dict(valid=int(frame.valid.sum()), certified=len(certified),
                certified_within_2rd=int((certified.min_separation <= 1.0).sum()),
                min_separation_certified=float(certified.min_separation.min()),
                min_separation_all=float(frame.min_separation.min()))


def flight_margin_trial(k):
    """Trial k of the Rust flight-margin study (crates/metrics/examples/flight_margin.rs)."""
    return regroup.random_trial(k)


TRIAL_SETS = {"generated": trial, "flight-margin": flight_margin_trial}


def worker_cpu(client):
    """The CPU seconds the Dask workers' processes have used so far, summed."""
    return sum(client.run(time.process_time).values())


def bench_sweep(counts, serial_trials, check, planners, make=trial):
    import pandas as pd
    from dask.distributed import Client, LocalCluster

    print(f"\n## sweep: {make.__doc__.split(':')[0].split(',')[0]} x (" + ", ".join(planners) +
          "), simulate=True, reference=synchronized\n")
    t, cluster = timed(LocalCluster, n_workers=2, threads_per_worker=1, processes=True,
                       dashboard_address=None)
    client = Client(cluster)
    print(f"LocalCluster(n_workers=2, threads_per_worker=1) up in {t:.1f} s\n")
    print("| trials | rows | make scenarios | serial (trials) | serial per row | "
          "serial CPU / wall | Dask, 2 workers | Dask per row | workers' CPU per row | "
          "serial / Dask (per row) | rows identical | certified | "
          "of those within 2 r_d in flight | load avg before |")
    print("| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | "
          "---: | --- |")
    results = []
    try:
        for n in counts:
            load = os.getloadavg()
            tm, scenarios = timed(lambda: [make(k) for k in range(n)])
            k = n if serial_trials is None else min(n, serial_trials)
            ts, serial = median_time(1, regroup.sweep, scenarios[:k], planners, simulate=True,
                                     reference="synchronized")
            cpu = median_time.cpu
            client.run(lambda: None)  # workers alive
            cpu_before = worker_cpu(client)
            td, dasked = timed(regroup.sweep, scenarios, planners, simulate=True,
                               client=client, reference="synchronized")
            dask_cpu = worker_cpu(client) - cpu_before
            m = min(check, k) * len(planners)
            try:
                pd.testing.assert_frame_equal(
                    serial.iloc[:m].drop(columns="planning_time_s"),
                    dasked.iloc[:m].drop(columns="planning_time_s"), check_exact=True)
                identical = f"yes (first {m // len(planners):,} trials)"
            except AssertionError as e:
                identical = f"NO: {str(e).splitlines()[0]}"
            per_s, per_d = ts / len(serial), td / len(dasked)
            tl = tally(dasked)
            results.append(dict(trials=n, rows=len(dasked), serial_trials=k,
                                make_scenarios_s=tm, serial_s=ts, dask_s=td,
                                serial_per_row_s=per_s, dask_per_row_s=per_d,
                                serial_cpu_s=cpu, dask_worker_cpu_s=dask_cpu,
                                speedup=per_s / per_d, identical=identical, loadavg=load,
                                **tl))
            print(f"| {n:,} | {len(dasked):,} | {tm:.1f} s | {ts:.1f} s ({k:,}) | "
                  f"{per_s * 1e3:.1f} ms | {cpu / ts:.2f} | {td:.1f} s | {per_d * 1e3:.1f} ms | "
                  f"{dask_cpu / len(dasked) * 1e3:.1f} ms | {per_s / per_d:.2f} | {identical} | "
                  f"{tl['certified']:,} | "
                  f"{tl['certified_within_2rd']} | {load[0]:.2f} |", flush=True)
    finally:
        client.close()
        cluster.close()
    return results


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", default="1000,3000,5000", help="matrix/point-set sizes")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--plan-calls", type=int, default=10_000)
    ap.add_argument("--trials", default="1000", help="sweep sizes, e.g. 1000,5000")
    ap.add_argument("--serial-trials", type=int, default=None,
                    help="run the serial sweep on the first K trials only (default: all)")
    ap.add_argument("--check", type=int, default=1000,
                    help="compare serial and Dask rows on the first CHECK trials")
    ap.add_argument("--planners", default="capt,min-total")
    ap.add_argument("--trial-set", choices=sorted(TRIAL_SETS), default="generated",
                    help="generated: the shapes above (no 3D lifting); flight-margin: "
                    "regroup.random_trial(k), the Rust flight-margin study's trials (run it "
                    "with --planners capt for that study)")
    ap.add_argument("--skip", default="", help="comma list of lsa, assign, plan, sweep")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", help="write the results here")
    args = ap.parse_args()
    sizes = [int(x) for x in args.n.split(",") if x]
    skip = set(args.skip.split(",")) - {""}

    info = machine()
    print("# regroup Python benchmark\n")
    for k, v in info.items():
        print(f"- {k}: {v}")
    out = {"machine": info, "args": vars(args)}
    if "lsa" not in skip:
        out["lsa"] = bench_lsa(sizes, args.repeat, args.seed)
    if "assign" not in skip:
        out["assign"] = bench_assign(sizes, args.repeat, args.seed)
    if "plan" not in skip:
        out["plan"] = bench_plan(args.plan_calls)
    if "sweep" not in skip:
        out["sweep"] = bench_sweep([int(x) for x in args.trials.split(",") if x],
                                   args.serial_trials, args.check,
                                   [p for p in args.planners.split(",") if p],
                                   TRIAL_SETS[args.trial_set])
    out["loadavg_end"] = os.getloadavg()
    print(f"\nload average at the end: {out['loadavg_end']}")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=1, default=str)


if __name__ == "__main__":
    main()
