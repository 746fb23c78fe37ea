"""regroup's certified sparse planners against scipy's sparse matcher, same instance, same run.

For n drones (default 100,000) at random points of a 1 km square and n slots at other random
points (jittered grids as in compare_scipy.py, or --layout uniform), written as one regroup
scenario file: regroup times min-total and capt (`regroup bench --scenario FILE`, the planner's
search alone; optimal over all n^2 pairs, certified by its dual prices), and scipy solves the
same problems with `scipy.sparse.csgraph.min_weight_full_bipartite_matching` on each drone's k
nearest slots (cKDTree; k = --k, default 8; scipy's matcher needs a sparse graph). scipy's answer
is optimal on that graph only, so its total can only be at or above regroup's; the script
prints both and the ratio of times.

    bench/run_compare.sh --sparse                      # sets up bench/.venv, builds regroup
    bench/.venv/bin/python bench/compare_scipy_sparse.py --n 100000 --k 8
"""
import argparse
import os
import sys
import time

import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import min_weight_full_bipartite_matching
from scipy.spatial import cKDTree

from compare_scipy import instance, regroup_bench


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=100_000)
    parser.add_argument("--k", type=int, default=8)
    parser.add_argument("--seed", type=int, default=42)
    parser.add_argument("--layout", choices=["jittered", "uniform"], default="jittered")
    parser.add_argument("--regroup", default=os.path.join("target", "release", "regroup"))
    args = parser.parse_args()
    n = args.n
    slots, starts = instance(n, args.seed, args.layout)
    print(f"n {n}, layout {args.layout}, scipy k = {args.k}", flush=True)
    # Uniform points of 100,000 come within millimetres of each other: a tiny radius keeps the
    # scenario valid.
    ours = regroup_bench(args.regroup, slots, starts, 1, planners="min-total,capt",
                         drone_radius=0.001)

    started = time.perf_counter()
    distance, column = cKDTree(slots).query(starts, k=args.k)
    graph_s = time.perf_counter() - started
    rows = np.repeat(np.arange(n), args.k)
    ok = True
    print("objective | regroup s | regroup total | scipy s | scipy total | ratio", flush=True)
    for name, planner, values in [("sum of distances", "min-total", distance.ravel()),
                                  ("sum of squares", "capt", (distance ** 2).ravel())]:
        # Zero-cost pairs would vanish from a sparse matrix; the instances have none.
        graph = csr_matrix((values, (rows, column.ravel())), shape=(n, n))
        started = time.perf_counter()
        try:
            r, c = min_weight_full_bipartite_matching(graph)
            scipy_total = float(graph[r, c].sum())
        except ValueError:
            scipy_total = float("nan")  # no full matching within k nearest
        scipy_s = time.perf_counter() - started
        our_total = (ours[planner]["total_distance"] if planner == "min-total"
                     else ours[planner]["sum_squared_distance"])
        ok &= not scipy_total < our_total * (1 - 1e-9)
        our_s = ours[planner]["median_solve_time_s"]
        print(f"{name} | {our_s:.3f} | {our_total:.3f} | {scipy_s:.3f} | {scipy_total:.3f} | "
              f"{our_s / scipy_s:.4f}", flush=True)
    print(f"(scipy's k-nearest graph took {graph_s:.3f} s more)")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
