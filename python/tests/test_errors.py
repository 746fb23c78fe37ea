"""Bad input: ValueError naming the field (TypeError where scipy raises one)."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import regroup

SQUARE = [[0, 0], [4, 0], [0, 4], [4, 4]]


def scenario():
    return regroup.Scenario(SQUARE, failed=[1])


@pytest.mark.parametrize("kwargs, match", [
    (dict(slots=np.zeros((3, 4))), r"slots must be an \(n, 2\) or \(n, 3\) array.*\(3, 4\)"),
    (dict(slots=[1.0, 2.0, 3.0]), r"slots must be an \(n, 2\) or \(n, 3\) array"),
    (dict(slots=np.zeros((0, 2))), "slots is empty"),
    (dict(slots=SQUARE, positions=[[0, 0], [4, 0]]), "failure.positions: has 2 entries"),
    (dict(slots=SQUARE, positions=np.zeros((4, 5))), "positions must be an"),
    (dict(slots=SQUARE, failed=[4]), r"failed\[0\] = 4: there is no drone 4; drones are 0 to 3"),
    (dict(slots=SQUARE, failed=[-1]), r"failed\[0\] = -1: there is no drone -1"),
    (dict(slots=SQUARE, failed=[2, 1, 2]), r"failed\[2\] = 2: drone 2 is listed twice"),
    (dict(slots=SQUARE, failed=[1.0]), r"failed\[0\] = 1.0: drone indices are integers"),
    (dict(slots=SQUARE, failed=[True]), r"failed\[0\]"),
    (dict(slots=SQUARE, failed=[0, 1, 2, 3]), "failure.failed: all 4 drones have failed"),
    (dict(slots=[[0, 0], [np.nan, 1]]), r"slots\[1\]\[0\] = nan: coordinates must be finite"),
    (dict(slots=[[0, 0], [1, np.inf]]), r"slots\[1\]\[1\] = inf"),
    (dict(slots=SQUARE, positions=[[0, 0], [4, 0], [0, np.nan], [4, 4]]),
     r"positions\[2\]\[1\] = nan"),
    (dict(slots=[[0, 0], [0.5, 0]]), r"formation.slots\[1\]: slot 2 is 0.5000 m from slot 1; "
                                     r"slots must be more than 2 r_d = 1 m apart"),
    (dict(slots=[[0, 0], [3, 0]], drone_radius=2.0), r"formation.slots\[1\].*2 r_d = 4 m"),
    (dict(slots=SQUARE, positions=[[0, 0], [0.3, 0], [0, 4], [4, 4]]),
     r"failure.positions\[1\]: surviving drone 2 is 0.3000 m from surviving drone 1"),
    (dict(slots=[[0, 0], [2e7, 0]]), r"formation.slots\[1\]\[0\]: must be a finite number of "
                                     r"metres within \+-1e7"),
    (dict(slots=SQUARE, drone_radius=-1.0), "safety.drone_radius: must be a positive number"),
    (dict(slots=SQUARE, drone_radius=np.nan), "drone_radius must be a finite number"),
    (dict(slots=SQUARE, drone_radius="big"), "drone_radius must be a number"),
    (dict(slots=SQUARE, altitude=np.inf), "altitude must be a finite number"),
    (dict(slots=SQUARE, events=[(1.0, [9])]), r"events\[0\]\[0\] = 9: there is no drone 9"),
    (dict(slots=SQUARE, events=[(-1.0, [1])]), r"failure.events\[0\].time: must be a positive"),
    (dict(slots=SQUARE, events=[(np.nan, [1])]), r"events\[0\] time must be a finite number"),
    (dict(slots=SQUARE, failed=[1], events=[(1.0, [1])]),
     r"failure.events\[0\].drones\[0\]: drone 2 has already failed"),
])
def test_scenario_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        regroup.Scenario(**kwargs)


def test_load_errors(tmp_path):
    with pytest.raises(ValueError, match="cannot read the scenario file"):
        regroup.Scenario.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "x"\n[formation]\nslots = [[0, 0], [nan, 4]]\n[failure]\n'
                   'failed = [1]\n')
    with pytest.raises(ValueError, match=r"formation.slots\[1\]\[0\]: must be a finite number"):
        regroup.Scenario.load(bad)
    bad.write_text('name = "x"\n[formation]\nslots = [[0, 0], [4, 4]]\n[failure]\n'
                   'failed = [3]\n')
    with pytest.raises(ValueError, match="failure.failed"):
        regroup.Scenario.load(bad)
    with pytest.raises(ValueError, match="no built-in scenario 'paper-s9-c1'; they are"):
        regroup.Scenario.builtin("paper-s9-c1")


@pytest.mark.parametrize("kwargs, match", [
    (dict(planner="hungarian"), r'planner: unknown planner "hungarian"; the planners are tps, '
                                r'doa, toa, min-total, min-max, capt'),
    (dict(fill="all"), r'fill: "all" is not "first"'),
    (dict(planner="doa", fill="best"), "the doa planner supports fill policy `first` only"),
    (dict(planner="tps", fill="best"), "the tps planner supports fill policy `first` only"),
    (dict(lamda=1.0), r"unknown parameter\(s\) \['lamda'\]: plan takes lambda_"),
    (dict(planner="doa", budgett=5, clearance=1), r"unknown parameter\(s\) \['budgett', "
                                                  r"'clearance'\]"),
    (dict(lambda_=1.0), 'lambda_ applies to tps only, not to planner "capt"'),
    (dict(planner="tps", lambda_=-1.0), "lambda_ must be a finite number >= 0, not -1"),
    (dict(planner="tps", lambda_=np.nan), "lambda_ must be a finite number >= 0"),
    (dict(planner="tps", lambda_="stiff"), "lambda_ must be a number"),
    (dict(planner="min-max", budget=10), "los_clearance and budget apply to doa and toa only"),
    (dict(planner="doa", los_clearance=-0.5), "los_clearance must be a finite number >= 0"),
    (dict(planner="doa", budget=0), "budget must be"),
    (dict(planner="doa", budget=-3), "budget must be a positive integer"),
    (dict(planner="toa", budget=2.5), "budget must be a positive integer"),
])
def test_plan_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        regroup.plan(scenario(), **kwargs)


def test_plan_needs_a_scenario():
    with pytest.raises(ValueError, match="scenario must be a regroup.Scenario, not str"):
        regroup.plan("paper-s1-c2")


def test_safe_without_certified_plan_raises_or_repairs():
    # tps too stiff: invalid, and --safe replaces it by capt's certified plan
    p = regroup.plan(regroup.Scenario.builtin("paper-s3-c2"), planner="tps", lambda_=1000.0,
                     safe=True)
    assert p.valid and p.certified and p.planner == "capt" and "tps plan" in p.repair
    # slots 1.04 m apart with r_d 0.5: closer than 2 r_d + the least flight margin (0.05 m),
    # so no plan, staged or not, passes the certificate
    tight = regroup.Scenario([[0, 0], [1.04, 0], [2.08, 0]], failed=[0],
                             positions=[[0, 0], [2.08, 0], [1.04, 0]])
    assert not regroup.plan(tight).certified
    with pytest.raises(ValueError):
        regroup.plan(tight, safe=True)


def test_budget_exhausted_raises():
    with pytest.raises(ValueError, match="explored more than 50 nodes"):
        regroup.plan(regroup.Scenario.builtin("paper-s6-c1"), planner="doa", budget=50)


@pytest.mark.parametrize("kwargs, match", [
    (dict(reference="ramp"), r'reference: "ramp" is not "step" or "synchronized"'),
    (dict(dt=-1.0), r"dt: must be in \(0, 0.005\] s"),
    (dict(dt=0.01), r"dt: must be in \(0, 0.005\] s"),
    (dict(sample_rate=0), "sample_rate: must be at least 1 Hz"),
    (dict(sample_rate=np.nan), "sample_rate: must be at least 1 Hz"),
    (dict(time_limit=-5.0), "time_limit: must be a positive"),
    (dict(max_speed=0.0, reference="synchronized"), "max_speed must be a positive number"),
    (dict(max_speed="fast", reference="synchronized"), "max_speed must be a number"),
    # The step reference has no speed: given one, refused rather than ignored (as the CLI).
    (dict(max_speed=2.0), "max_speed sets the speed of synchronized references"),
    (dict(planner="astar"), "planner: unknown planner"),
    (dict(fill="most"), "fill:"),
])
def test_simulate_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        regroup.simulate(scenario(), **kwargs)


def test_simulate_invalid_plan_refused():
    s = regroup.Scenario.builtin("paper-s3-c2")
    bad = regroup.plan(s, planner="tps", lambda_=1000.0)
    with pytest.raises(ValueError, match="the tps plan is not valid and cannot be flown"):
        regroup.simulate(s, plan=bad)


def test_simulate_given_plan_with_events_refused():
    s = regroup.Scenario(SQUARE, failed=[1], events=[(1.0, [2])])
    with pytest.raises(ValueError, match="failures during the flight"):
        regroup.simulate(s, plan=regroup.plan(s))


def test_simulate_plan_of_another_scenario_refused():
    p = regroup.plan(regroup.Scenario.builtin("paper-s1-c2"))  # drones 0, 2, 3, 4
    with pytest.raises(ValueError):
        regroup.simulate(regroup.Scenario.builtin("paper-s2-c1"), plan=p)  # drone 0 failed


def test_simulate_plan_of_a_moved_scenario_refused():
    # The same drones and slot numbers, the formation twice as large: the plan's moves (and so
    # its distances and certificate) are not this scenario's.
    a = regroup.Scenario(SQUARE, failed=[1])
    b = regroup.Scenario([[2 * x for x in p] for p in SQUARE], failed=[1])
    with pytest.raises(ValueError, match="the plan does not fit .*: it has drone"):
        regroup.simulate(b, plan=regroup.plan(a))
    assert regroup.simulate(b, plan=regroup.plan(b)).metrics["distance_planned"] == \
        regroup.plan(b).total_distance


def test_simulate_plan_of_a_bigger_scenario_refused():
    p = regroup.plan(regroup.Scenario.builtin("paper-s6-c1"))  # 12 drones
    small = regroup.Scenario([[0, 0], [4, 0], [8, 0]], failed=[1])
    try:
        regroup.simulate(small, plan=p)
    except ValueError:
        return
    except BaseException as e:  # pyo3_runtime.PanicException derives from BaseException
        pytest.fail(f"{type(e).__name__}: {e}")
    pytest.fail("flew a plan for drones that do not exist")


@pytest.mark.parametrize("args, match", [
    ((np.zeros((2, 2)), np.zeros((1, 2))), "starts has 2 points but targets only 1"),
    ((np.zeros((2, 2)), np.zeros((3, 3))), "starts has 2 columns but targets 3"),
    ((np.zeros((2, 4)), np.zeros((3, 4))), r"starts must be an \(n, 2\) or \(n, 3\) array"),
    ((np.zeros(3), np.zeros((3, 2))), r"starts must be an"),
    ((np.zeros((1, 2)), np.zeros((3,))), r"targets must be an"),
    (([[np.nan, 0.0]], [[0.0, 0.0]]), r"starts\[0\] has a coordinate that is not a finite"),
    (([[0.0, 0.0]], [[0.0, 0.0], [np.inf, 0.0]]), r"targets\[1\] has a coordinate"),
])
def test_assign_errors(args, match):
    with pytest.raises(ValueError, match=match):
        regroup.assign(*args)


def test_assign_unknown_cost():
    with pytest.raises(ValueError, match=r'cost: "manhattan" is not "distance", "squared" or '
                                         r'"bottleneck"'):
        regroup.assign([[0, 0]], [[1, 1]], cost="manhattan")


@pytest.mark.parametrize("kwargs, match", [
    (dict(shape="torus", n=10), 'shape: unknown shape "torus"'),
    (dict(shape="grid", n=0), "n must be a positive integer"),
    (dict(shape="grid", n=2.5), "n must be a positive integer"),
    (dict(shape="grid", n=10, fail_fraction=1.0), r"fail_fraction: must be in \[0, 1\)"),
    (dict(shape="grid", n=10, failure="everywhere"), 'failure: "everywhere" is not random or '
                                                     'cluster'),
    (dict(shape="grid", n=10, spacing="wide"), "spacing must be a number"),
    (dict(shape="grid", n=10, seed=-1), r"seed must be an integer in \[0, 2\*\*64\)"),
    (dict(shape="grid", n=10, seed=1.5), "seed must be an integer"),
])
def test_generate_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        regroup.generate(**kwargs)


def test_generate_spacing_too_small_still_refused():
    with pytest.raises(ValueError, match=r"spacing must be more than 1 m for grid: slots must "
                                         r"stay more than 2 r_d = 1 m apart, not 0.5"):
        regroup.generate("grid", 10, spacing=0.5)


def test_generate_spacing_too_small_names_spacing():
    with pytest.raises(ValueError, match="spacing must be more than 2.5 m for random"):
        regroup.generate("random", 10, spacing=2.0)


def test_sweep_unknown_planner():
    with pytest.raises(ValueError, match="planner: unknown planner"):
        regroup.sweep([scenario()], ["capt", "nope"])


@pytest.mark.parametrize("call, match", [
    (lambda: regroup.plan(scenario(), safe="no"), "safe must be True or False"),
    (lambda: regroup.simulate(scenario(), plan="capt"), "plan must be a regroup.Plan"),
    (lambda: regroup.simulate(scenario(), planner=3), "planner must be a string"),
    (lambda: regroup.assign([[0, 0]], [[1, 1]], cost=None), "cost must be a string"),
    (lambda: regroup.plan(regroup.Scenario.builtin("paper-s6-c1"), planner="doa",
                          budget=2**70), "budget must be a positive integer"),
    (lambda: regroup.Scenario([["a", "b"], [4, 0]]), r"slots must be an \(n, 2\) or"),
    (lambda: regroup.Scenario([[0, 0], [4, 0, 1]]), r"slots must be an \(n, 2\) or"),
    (lambda: regroup.Scenario([[0, 0], [4j, 0]]), "complex numbers are not coordinates"),
    (lambda: regroup.Scenario(SQUARE, failed=1), "failed must be a sequence of drone indices"),
    (lambda: regroup.Scenario(SQUARE, events=5), "events must be a sequence"),
    (lambda: regroup.sweep([scenario()], ["capt"], batch_size=0), "batch_size must be"),
    (lambda: regroup.sweep([scenario()], ["capt"], on_error="skip"), "on_error must be"),
])
def test_arguments_of_the_wrong_kind_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_events_may_be_a_numpy_array():
    events = np.array([(1.0, [2])], dtype=object)
    s = regroup.Scenario(SQUARE, failed=[1], events=events)
    assert len(s.events) == 1


def test_sweep_names_the_row_that_cannot_plan_or_records_it():
    tight = regroup.Scenario([[0, 0], [0.3, 0], [0.6, 0], [0.9, 0]], failed=[0],
                             drone_radius=0.1, name="tight-line")
    with pytest.raises(ValueError, match=r"sweep row 1 \(tight-line, doa\): "):
        regroup.sweep([tight], ["capt", "doa"], simulate=False)
    frame = regroup.sweep(tight, ["capt", "doa"], simulate=False, on_error="record")
    assert list(frame["planner"]) == ["capt", "doa"]
    assert frame.loc[0, "valid"] and pd.isna(frame.loc[0, "error"])
    assert not frame.loc[1, "valid"] and "line of sight" in frame.loc[1, "error"]
    assert np.isnan(frame.loc[1, "total_distance"])
    # One planner name is a sweep of one planner, not of its letters.
    assert list(regroup.sweep(tight, "capt", simulate=False)["planner"]) == ["capt"]


def test_a_collision_and_a_failure_that_did_not_happen_are_said():
    # min-total's plan on this lattice collides under the step reference (the CLI's test
    # `a_certified_plan_that_collides_under_the_step_reference_is_explained`); a failure set
    # after the time limit never happens.
    g = regroup.generate("lattice", 27, spacing=4.0, fail_fraction=0.15, seed=1)
    survivor = next(d for d in range(27) if d not in set(g.failed))
    lattice = regroup.Scenario(g.slots, failed=g.failed, drone_radius=g.drone_radius,
                               events=[(500.0, [survivor])])
    with pytest.warns(RuntimeWarning) as caught:
        f = regroup.simulate(lattice, planner="min-total")
    p, q, d, t = f.collision
    assert d <= 1.0 and f.metrics["min_separation"] == d
    assert {p + 1, q + 1} == set(f.metrics["min_separation_pair"])
    assert f.unreached_events == [(500.0, [survivor])]
    said = [str(w.message) for w in caught]
    assert any(m.startswith("collision: drones") for m in said), said
    assert any("at t = 500.0 s did not happen" in m for m in said), said
    # A clear flight says nothing.
    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        clear = regroup.simulate(scenario())
    assert clear.collision is None and clear.unreached_events == []


def interrupted_within(seconds, long_call):
    """Sends this process Ctrl-C (SIGINT) half a second into `long_call` and checks that it
    raises KeyboardInterrupt within `seconds`."""
    import os
    import signal
    import threading
    import time
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    started = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        long_call()
    assert time.monotonic() - started < seconds
    timer.join()


def test_ctrl_c_stops_a_long_flight_and_the_next_one_flies():
    # 1,800 drones at 0.05 m/s peak: some 1,000 s of flight, most of a minute to simulate;
    # Ctrl-C half a second in raises KeyboardInterrupt within seconds (the flight looks every
    # half second of flight), and a flight after it is not stopped.
    big = regroup.generate("grid", 2000, spacing=4.0, fail_fraction=0.1)
    interrupted_within(5.0, lambda: regroup.simulate(
        big, reference="synchronized", max_speed=0.05, time_limit=3000.0, warn=False))
    assert regroup.simulate(scenario()).settled


def test_ctrl_c_stops_a_long_search_and_the_next_plan_plans():
    # doa on 180 survivors with a budget of 10^8 nodes: about 75 s before it gives up (10^6
    # took 0.75 s); Ctrl-C half a second in raises KeyboardInterrupt within seconds (the search
    # looks every 4,096 nodes), and a plan after it is not stopped.
    grid = regroup.generate("grid", 200, spacing=4.0, fail_fraction=0.1)
    interrupted_within(5.0, lambda: regroup.plan(grid, planner="doa", budget=10**8))
    assert regroup.plan(scenario(), planner="doa").valid
