"""Sweeps: every scenario x planner, planned (and flown), as one DataFrame; in this process or on a
Dask cluster."""
from __future__ import annotations

import math
from typing import Iterable, Optional

import numpy as np

COLUMNS = ["scenario", "planner", "valid", "certified", "min_separation", "total_distance",
           "max_distance", "energy", "settle_time_s", "planning_time_s", "error"]


def _row(index: int, scenario, planner: str, simulate: bool, reference: str,
         on_error: str = "raise") -> dict:
    import regroup

    # For the reference flown: min-energy's plan depends on it (as the CLI's `simulate` has it).
    try:
        p = regroup.plan(scenario, planner=planner, reference=reference)
    except ValueError as e:
        if on_error == "raise":
            raise ValueError(f"sweep row {index} ({scenario.name}, {planner}): {e}") from None
        # on_error="record": the row says why, with no plan and no flight.
        return {"index": index, "scenario": scenario.name, "planner": planner, "valid": False,
                "certified": False, "min_separation": math.nan, "total_distance": math.nan,
                "max_distance": math.nan, "energy": math.nan, "settle_time_s": math.nan,
                "planning_time_s": math.nan, "error": str(e)}
    row = {
        "index": index,
        "scenario": scenario.name,
        "planner": planner,
        "valid": p.valid,
        "certified": p.certified,
        "min_separation": math.nan,
        "total_distance": p.total_distance,
        "max_distance": p.max_distance,
        "energy": math.nan,
        "settle_time_s": math.nan,
        "planning_time_s": p.planning_time_s,
        "error": None,
    }
    if simulate and p.valid:
        if len(scenario.events):
            # Failures during the flight: the supervisor flies p and replans after each event
            # (a given plan cannot be flown through them).
            m = regroup.simulate(scenario, planner=planner, reference=reference,
                                 warn=False).metrics
        else:
            m = regroup.simulate(scenario, plan=p, reference=reference, warn=False).metrics
        row["min_separation"] = m["min_separation"] if m["min_separation"] is not None else math.nan
        row["energy"] = m["energy"]
        row["settle_time_s"] = m["settle_time_s"] if m["settle_time_s"] is not None else math.nan
    return row


#: The most rows a Dask task of ``sweep`` takes by default.
MAX_BATCH = 1000

#: A serial sweep reports progress after this many rows.
SERIAL_CHUNK = 50


class _Progress:
    """'sweep: 1,200 / 10,000 rows (12 %), 31 s' on stderr, at most once a second and at the end."""

    def __init__(self, total: int):
        import time
        self.total, self.clock = total, time.monotonic
        self.start = self.last = self.clock()

    def done(self, rows: int) -> None:
        import sys
        now = self.clock()
        if rows < self.total and now - self.last < 1.0:
            return
        self.last = now
        share = 100 * rows // max(1, self.total)
        print(f"sweep: {rows:,} / {self.total:,} rows ({share} %), {now - self.start:.0f} s",
              file=sys.stderr, flush=True)


def _rows(batch):
    return [_row(*task) for task in batch]


def sweep(scenarios: Iterable, planners: Iterable[str], simulate: bool = True, client=None,
          reference: str = "step", batch_size: Optional[int] = None, progress: bool = False,
          on_error: str = "raise"):
    """One row per scenario x planner: scenario (name), planner, valid, certified,
    min_separation (D_C of the flight, m), total_distance (D_T, m), max_distance (D_M, m),
    energy (E, J), settle_time_s, planning_time_s.

    simulate: fly each valid plan (``reference``: "step" or "synchronized") for min_separation,
    energy and settle_time_s (NaN otherwise). client: a ``dask.distributed.Client`` to run the
    rows on its workers; None runs them here. The rows come sorted in input order (scenario,
    then planner), the same whoever runs them; planning_time_s is a measurement and varies.
    batch_size: rows per Dask task (default: about 4 tasks per worker thread, and at most
    1,000 rows a task, so that a long sweep spreads evenly and a lost worker loses little).
    progress: report progress on stderr (rows done of all, and the elapsed time; with a
    client, each finished task), as the CLI does on long work. on_error: ``"raise"`` (the
    default) stops at a planner that cannot plan a scenario (a search out of budget, a refused
    formation), naming the row; ``"record"`` keeps going and gives that row ``valid`` False,
    NaN numbers and the reason in ``error`` (missing in the other rows: ``pd.isna``).
    """
    import pandas as pd
    import regroup

    if on_error not in ("raise", "record"):
        raise ValueError(f'on_error must be "raise" or "record", not {on_error!r}')
    # One scenario or one planner name is a sweep of one (a name is not a list of letters).
    if isinstance(scenarios, regroup.Scenario):
        scenarios = [scenarios]
    if isinstance(planners, str):
        planners = [planners]
    scenarios = list(scenarios)
    planners = [str(p) for p in planners]
    if batch_size is not None and (isinstance(batch_size, bool)
                                   or not isinstance(batch_size, (int, np.integer))
                                   or batch_size < 1):
        raise ValueError(f"batch_size must be a positive integer (rows per task), not "
                         f"{batch_size!r}")
    tasks = [(i * len(planners) + j, s, p, bool(simulate), reference, on_error)
             for i, s in enumerate(scenarios) for j, p in enumerate(planners)]
    report = _Progress(len(tasks)) if progress else None
    if client is None:
        rows = []
        for start in range(0, len(tasks), SERIAL_CHUNK):
            rows.extend(_rows(tasks[start:start + SERIAL_CHUNK]))
            if report:
                report.done(len(rows))
    else:
        if batch_size is None:
            threads = max(1, sum(client.nthreads().values()))
            batch_size = max(1, min(MAX_BATCH, math.ceil(len(tasks) / (4 * threads))))
        batches = [tasks[k:k + batch_size] for k in range(0, len(tasks), batch_size)]
        # The scenarios go to the workers as data (scattered), not inside the task graph: a
        # 100,000-scenario graph is some 180 MB, which the scheduler warns of and digests
        # slowly.
        futures = client.map(_rows, client.scatter(batches), pure=False)
        if report:
            from dask.distributed import as_completed
            size = {future.key: len(batch) for future, batch in zip(futures, batches)}
            finished = 0
            for future in as_completed(futures):
                finished += size[future.key]
                report.done(finished)
        rows = [row for batch in client.gather(futures) for row in batch]
    frame = pd.DataFrame(rows, columns=["index"] + COLUMNS)
    return frame.sort_values("index").drop(columns="index").reset_index(drop=True)
