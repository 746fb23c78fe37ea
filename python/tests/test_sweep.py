"""regroup.sweep: serial rows against plan()/simulate() one by one, and a Dask cluster of two
worker processes against the serial sweep."""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

import regroup
from regroup._sweep import COLUMNS

PLANNERS = ["capt", "min-total", "min-max"]
SHAPES = ["grid", "ring", "random", "sphere"]


def scenarios(count=20):
    return [regroup.generate(SHAPES[i % 4], 4 + (i * 7) % 21, spacing=3.0 + i % 3,
                             fail_fraction=0.1 + 0.3 * (i % 4) / 3, seed=i,
                             failure="cluster" if i % 5 == 0 else "random")
            for i in range(count)]


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster, \
            distributed.Client(cluster) as c:
        yield c
    # both closed here, by their context managers
    assert c.status == "closed"


@pytest.fixture(scope="module")
def serial():
    return regroup.sweep(scenarios(), PLANNERS, simulate=True)


def test_serial_rows_are_plan_and_simulate(serial):
    assert list(serial.columns) == COLUMNS
    assert len(serial) == 20 * 3
    for k, s in enumerate(scenarios()):
        for j, planner in enumerate(PLANNERS):
            row = serial.iloc[k * len(PLANNERS) + j]
            assert row["scenario"] == s.name and row["planner"] == planner
            p = regroup.plan(s, planner=planner)
            assert row["valid"] == p.valid and row["certified"] == p.certified
            assert row["total_distance"] == p.total_distance
            assert row["max_distance"] == p.max_distance
            m = regroup.simulate(s, plan=p).metrics
            assert row["energy"] == m["energy"]
            expected = m["min_separation"] if m["min_separation"] is not None else math.nan
            assert row["min_separation"] == expected or (math.isnan(expected)
                                                         and math.isnan(row["min_separation"]))
            assert row["settle_time_s"] == m["settle_time_s"]
            assert row["planning_time_s"] > 0


@pytest.mark.slow
def test_dask_equals_serial(client, serial):
    assert len(client.nthreads()) == 2
    distributed = regroup.sweep(scenarios(), PLANNERS, simulate=True, client=client)
    assert list(distributed.columns) == COLUMNS
    pd.testing.assert_frame_equal(distributed.drop(columns="planning_time_s"),
                                  serial.drop(columns="planning_time_s"), check_exact=True)
    assert (distributed["planning_time_s"] > 0).all()


@pytest.mark.slow
def test_dask_batch_sizes_and_synchronized(client):
    cases = scenarios(8)
    expected = regroup.sweep(cases, ["capt"], reference="synchronized")
    for batch_size in (1, 3, 100):
        got = regroup.sweep(cases, ["capt"], reference="synchronized", client=client,
                            batch_size=batch_size)
        pd.testing.assert_frame_equal(got.drop(columns="planning_time_s"),
                                      expected.drop(columns="planning_time_s"), check_exact=True)
    s = cases[3]
    flight = regroup.simulate(s, plan=regroup.plan(s), reference="synchronized")
    assert expected.loc[3, "energy"] == flight.metrics["energy"]


def test_sweep_without_simulation():
    frame = regroup.sweep(scenarios(4), ["capt", "tps"], simulate=False)
    assert len(frame) == 8
    for column in ("min_separation", "energy", "settle_time_s"):
        assert frame[column].isna().all()
    assert frame["total_distance"].notna().all()
    assert frame["planner"].tolist() == ["capt", "tps"] * 4


def test_sweep_paper_cases_all_planners():
    cases = [regroup.Scenario.builtin(n) for n in regroup.Scenario.builtins()]
    frame = regroup.sweep(cases, regroup.PLANNERS)
    assert len(frame) == 12 * len(regroup.PLANNERS) == 84
    assert frame["scenario"].tolist() == [n for n in regroup.Scenario.builtins()
                                          for _ in regroup.PLANNERS]
    doa = frame[(frame.scenario == "paper-s1-c2") & (frame.planner == "doa")].iloc[0]
    assert round(doa["total_distance"], 4) == 6.3246
    assert frame["valid"].all()
    assert frame.loc[frame.valid, "energy"].notna().all()


def test_sweep_scenario_with_failures_during_the_flight():
    # Scenarios with [[failure.events]] are flown by the supervisor, replanning after each.
    s = regroup.Scenario([[0, 0], [4, 0], [0, 4], [4, 4], [8, 0], [8, 4]], failed=[1],
                         events=[(2.0, [2])], name="events")
    frame = regroup.sweep([s], ["capt", "min-max"])
    for k, planner in enumerate(["capt", "min-max"]):
        m = regroup.simulate(s, planner=planner).metrics
        assert frame.loc[k, "energy"] == m["energy"]
        assert frame.loc[k, "total_distance"] == regroup.plan(s, planner=planner).total_distance


def test_sweep_plans_min_energy_for_the_reference_it_flies():
    # Under the synchronized reference min-energy's plan is the least E of the quickest plans,
    # another plan than the step reference's: the sweep's row is the flight `simulate` (and the
    # CLI's `simulate --reference synchronized`) makes, not the step plan flown synchronized.
    s = regroup.generate("random", 20, fail_fraction=0.2, seed=7)
    frame = regroup.sweep([s], ["min-energy"], reference="synchronized")
    flown = regroup.simulate(s, planner="min-energy", reference="synchronized").metrics
    p = regroup.plan(s, planner="min-energy", reference="synchronized")
    assert frame.loc[0, "energy"] == flown["energy"]
    assert frame.loc[0, "total_distance"] == p.total_distance
    step = regroup.plan(s, planner="min-energy")
    assert step.max_distance > p.max_distance  # the two plans differ here


def test_sweep_empty():
    frame = regroup.sweep([], PLANNERS)
    assert list(frame.columns) == COLUMNS and len(frame) == 0


def test_random_trials_are_the_safety_studies_trials():
    a, b = regroup.random_trial(7), regroup.random_trial(7)
    assert a.to_toml() == b.to_toml()
    sizes = set()
    for seed in range(200):
        trial = regroup.random_trial(seed)
        assert 2 <= len(trial) <= 60
        assert trial.name == f"trial-{seed}"
        sizes.add(len(trial))
    assert len(sizes) > 20  # sizes vary
    with pytest.raises(ValueError, match="seed must be an integer"):
        regroup.random_trial(-1)


def test_certified_random_trials_stay_apart_in_flight():
    # docs/SAFETY.md's property on the Rust study's own trials: a certified capt plan, flown
    # through the nonlinear model, keeps every pair more than 2 r_d = 1 m apart.
    frame = regroup.sweep([regroup.random_trial(seed) for seed in range(40)], ["capt"],
                          simulate=True, reference="synchronized")
    certified = frame[frame.certified]
    assert len(certified) >= 20
    assert (certified.min_separation > 1.0).all()


def test_large_sweep_sends_scenarios_as_data(client):
    # 6,000 scenarios are about 15 MB pickled: inside the task graph, Dask warns ("Sending
    # large graph") and the scheduler digests it slowly; scattered, they travel as data.
    import warnings
    scenarios = [regroup.random_trial(seed) for seed in range(6000)]
    with warnings.catch_warnings():
        warnings.filterwarnings("error", message=".*large graph.*")
        dasked = regroup.sweep(scenarios, ["capt"], simulate=False, client=client)
    serial = regroup.sweep(scenarios, ["capt"], simulate=False)
    pd.testing.assert_frame_equal(dasked.drop(columns="planning_time_s"),
                                  serial.drop(columns="planning_time_s"))


def test_progress_reports_on_stderr_and_changes_no_row(client, capsys):
    scenarios = [regroup.random_trial(seed) for seed in range(120)]
    quiet = regroup.sweep(scenarios, ["capt"], simulate=False)
    capsys.readouterr()
    for run_on in (None, client):
        loud = regroup.sweep(scenarios, ["capt"], simulate=False, client=run_on, progress=True)
        err = capsys.readouterr().err
        assert "sweep: 120 / 120 rows (100 %)" in err, err
        pd.testing.assert_frame_equal(loud.drop(columns="planning_time_s"),
                                      quiet.drop(columns="planning_time_s"))
