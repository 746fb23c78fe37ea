"""Memory: 10,000 calls of each entry point leave the resident set size where a warm-up left it
(within BOUND_MB), errors included."""
from __future__ import annotations

import gc

import numpy as np
import pytest

import regroup
from conftest import rss_mb

BOUND_MB = 20.0
WARM_UP = 1_000
REPETITIONS = 10_000

FIVE = regroup.Scenario([[0, 0], [4, 0], [0, 4], [4, 4], [8, 0], [8, 4]], failed=[1])
COST = np.random.default_rng(0).random((10, 10))
POINTS = np.random.default_rng(1).uniform(0, 100, (10, 3))
SLOTS = np.array([[0, 0], [4, 0], [0, 4], [4, 4], [8, 0]], dtype=float)


def growth_mb(call, repetitions=REPETITIONS, warm_up=WARM_UP) -> float:
    for _ in range(warm_up):
        call()
    gc.collect()
    before = rss_mb()
    for _ in range(repetitions):
        call()
    gc.collect()
    return rss_mb() - before


def _plan():
    p = regroup.plan(FIVE)
    assert len(p.drones) == 5
    p.to_dict()
    p.slots
    p.problems


def _lsa():
    rows, cols = regroup.linear_sum_assignment(COST)
    assert len(cols) == 10


def _assign():
    regroup.assign(POINTS, POINTS[::-1], "bottleneck")


def _scenario():
    s = regroup.Scenario(SLOTS, failed=[1], events=[(2.0, [3])])
    s.slots, s.positions, s.failed, s.events, s.to_toml()


def _errors():
    for bad in (lambda: regroup.Scenario([[0, 0], [0.1, 0]]),
                lambda: regroup.plan(FIVE, planner="nope"),
                lambda: regroup.linear_sum_assignment(np.full((3, 3), np.inf))):
        try:
            bad()
        except ValueError:
            pass
        else:  # pragma: no cover
            raise AssertionError("no error")


@pytest.mark.slow
@pytest.mark.parametrize("call", [_plan, _lsa, _assign, _scenario, _errors],
                         ids=["plan", "linear_sum_assignment", "assign", "Scenario", "errors"])
def test_no_leak(call):
    assert growth_mb(call) < BOUND_MB


@pytest.mark.slow
def test_no_leak_simulate():
    # A flight keeps its whole trace (~800 samples here): fewer repetitions, same bound.
    s = regroup.Scenario.builtin("paper-s1-c2")

    def fly():
        f = regroup.simulate(s)
        f.positions, f.times, f.to_pandas()

    assert growth_mb(fly, repetitions=300, warm_up=50) < BOUND_MB


def test_rss_is_measured():
    before = rss_mb()
    block = np.ones(50 * 2**20 // 8)  # 50 MB, touched
    assert rss_mb() - before > 40
    del block
