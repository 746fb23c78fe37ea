"""Scenario, plan, simulate and generate against the CLI (its JSON, its trace CSV, its scenario
files) and against the paper's published numbers."""
from __future__ import annotations

import io
import json
import math
import os
import pickle
import struct
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest

import regroup

BUILTINS = regroup.Scenario.builtins()
EXACT = ("min-total", "min-max", "capt")


def without_time(d: dict) -> dict:
    d = dict(d)
    assert isinstance(d.pop("planning_time_s"), float)
    return d


def check_against_cli_json(plan: regroup.Plan, expected: dict):
    got = plan.to_dict()
    assert without_time(got) == without_time(expected)
    # The 0-based arrays are the JSON's 1-based assignment minus 1, in the same order.
    drones = [a["drone"] - 1 for a in expected["assignment"]]
    slots = [a["slot"] - 1 for a in expected["assignment"]]
    assert plan.drones.dtype == np.int64 and plan.slots.dtype == np.int64
    np.testing.assert_array_equal(plan.drones, drones)
    np.testing.assert_array_equal(plan.slots, slots)
    assert plan.valid == expected["valid"]
    assert plan.problems == expected["problems"]
    assert plan.certified == expected["separation"]["certified"]
    assert plan.planner == expected["planner"]
    assert plan.total_distance == expected["total_distance"]
    assert plan.max_distance == expected["max_distance"]
    assert plan.sum_squared_distance == expected["sum_squared_distance"]
    assert plan.repair == (expected.get("repair") or {}).get("description")
    assert plan.repair_kind == (expected.get("repair") or {}).get("kind")
    assert 0 < plan.planning_time_s < 60


def test_builtins_are_the_twelve_paper_cases(cli):
    assert BUILTINS == [f"paper-s{s}-c{c}" for s in range(1, 7) for c in (1, 2)]
    listed = cli.run("scenarios").stdout
    for name in BUILTINS:
        assert name in listed


def test_planners_are_the_clis(cli):
    listed = [p["name"] for p in cli.json("plan", "--list")]
    assert list(regroup.PLANNERS) == listed


# --- plan against `regroup plan --json` ----------------------------------------------------


@pytest.mark.parametrize("name", BUILTINS)
@pytest.mark.parametrize("planner", ["capt", "min-total", "min-max", "doa", "toa", "tps",
                                     "min-energy"])
def test_plan_matches_cli(cli, name, planner):
    expected = cli.json("plan", name, "--planner", planner)
    check_against_cli_json(regroup.plan(regroup.Scenario.builtin(name), planner=planner),
                           expected)


def test_default_planner_is_capt(cli):
    s = regroup.Scenario.builtin("paper-s4-c2")
    check_against_cli_json(regroup.plan(s), cli.json("plan", "paper-s4-c2"))


@pytest.mark.parametrize("name", BUILTINS)
@pytest.mark.parametrize("planner", EXACT)
def test_plan_fill_best_matches_cli(cli, name, planner):
    expected = cli.json("plan", name, "--planner", planner, "--fill", "best")
    p = regroup.plan(regroup.Scenario.builtin(name), planner=planner, fill="best")
    check_against_cli_json(p, expected)
    assert expected["fill"] == "best"


@pytest.mark.parametrize("name, planner", [("paper-s2-c1", "min-total"),
                                           ("paper-s6-c2", "min-total"),
                                           ("paper-s1-c2", "doa")])
def test_plan_safe_matches_cli(cli, name, planner):
    expected = cli.json("plan", name, "--planner", planner, "--safe")
    p = regroup.plan(regroup.Scenario.builtin(name), planner=planner, safe=True)
    check_against_cli_json(p, expected)
    assert p.certified
    unsafe = regroup.plan(regroup.Scenario.builtin(name), planner=planner)
    assert (p.repair is None) == unsafe.certified
    if p.repair is not None:
        assert p.planner == "capt" and "replaced by the capt plan" in p.repair


@pytest.mark.parametrize("args, kwargs", [
    (["--planner", "tps", "--lambda", "1000"], dict(planner="tps", lambda_=1000.0)),
    (["--planner", "tps", "--lambda", "0.05"], dict(planner="tps", lambda_=0.05)),
    (["--planner", "doa", "--los-clearance", "0"], dict(planner="doa", los_clearance=0.0)),
    (["--planner", "toa", "--los-clearance", "1.5"], dict(planner="toa", los_clearance=1.5)),
    (["--planner", "doa", "--budget", "50"], dict(planner="doa", budget=50)),
])
@pytest.mark.parametrize("name", ["paper-s3-c2", "paper-s6-c1"])
def test_plan_parameters_match_cli(cli, name, args, kwargs):
    done = cli.run("plan", name, *args, "--json", "--quiet")
    if done.returncode == 3 and not done.stdout.strip():
        # no plan (the budget ran out): the CLI's exit 3 is a ValueError with its message
        with pytest.raises(ValueError) as e:
            regroup.plan(regroup.Scenario.builtin(name), **kwargs)
        message = done.stderr.strip().splitlines()[-1].removeprefix("regroup: error: ")
        assert message in str(e.value)
        return
    check_against_cli_json(regroup.plan(regroup.Scenario.builtin(name), **kwargs),
                           json.loads(done.stdout))


def test_invalid_tps_plan_is_reported_not_repaired():
    p = regroup.plan(regroup.Scenario.builtin("paper-s3-c2"), planner="tps", lambda_=1000.0)
    assert not p.valid and not p.certified
    assert any("taken by 2 drones" in problem for problem in p.problems)
    assert len(set(p.slots.tolist())) < len(p.slots)


# --- the paper's published numbers ---------------------------------------------------------


def test_docstring_example():
    p = regroup.plan(regroup.Scenario.builtin("paper-s1-c2"), planner="doa")
    assert round(p.total_distance, 4) == 6.3246  # 2 sqrt(10), Table 6
    assert p.total_distance == pytest.approx(2 * np.sqrt(10), rel=1e-15)


def test_table6_doa_toa_distances(paper_tables):
    # README: all 24 DOA/TOA D_T values of Table 6 are reproduced exactly (to its 4 decimals).
    rows = [r for r in paper_tables["table6"] if r["method"] in ("DOA", "TOA")]
    assert len(rows) == 24
    for r in rows:
        s = regroup.Scenario.builtin(f"paper-s{r['swarm']}-c{r['case']}")
        p = regroup.plan(s, planner=r["method"].lower())
        assert p.valid
        assert round(p.total_distance, 4) == pytest.approx(r["D_T_m"], abs=1e-9), r


def test_table2_failure_sets(paper_tables):
    for row in paper_tables["table2_failed"]:
        for case in (1, 2):
            s = regroup.Scenario.builtin(f"paper-s{row['swarm']}-c{case}")
            assert len(s) == row["drones"]
            expected = row[f"case{case}"]
            if (row["swarm"], case) == (5, 2):
                # crates/core/src/builtin.rs: the paper's typo corrected (drone 9 survives)
                expected = [d for d in expected if d != 9]
            assert (s.failed + 1).tolist() == expected  # 0-based here, 1-based in the paper
            assert sorted(s.failed.tolist() + s.survivors.tolist()) == list(range(len(s)))


def test_energy_calibration_point(paper_tables):
    # k_P is calibrated on swarm 1 case 1 DOA: E = 0.4301 J (README); KE within 4 % there.
    row = next(r for r in paper_tables["table6"]
               if (r["swarm"], r["case"], r["method"]) == (1, 1, "DOA"))
    f = regroup.simulate(regroup.Scenario.builtin("paper-s1-c1"), planner="doa")
    assert round(f.metrics["energy"], 4) == row["E_J"]
    assert f.metrics["kinetic_energy"] == pytest.approx(row["KE_J"], rel=0.04)


# --- simulate against `regroup simulate --json` and its trace ------------------------------

FLIGHT_KEYS = {"min_separation", "min_separation_pair", "min_separation_time_s",
               "distance_flown", "distance_planned", "distance_planned_by_phase",
               "max_distance", "kinetic_energy", "energy", "settled", "settle_time_s",
               "pairs_within", "pair_min_distance"}


@pytest.mark.parametrize("name", BUILTINS)
def test_simulate_matches_cli(cli, name):
    expected = cli.json("simulate", name, "--planner", "capt")
    assert set(expected) >= {"planner", "scenario", "reference", "assignment", "metrics"}
    s = regroup.Scenario.builtin(name)
    f = regroup.simulate(s, planner="capt")
    assert set(f.metrics) == FLIGHT_KEYS
    assert set(f.metrics) <= set(expected["metrics"])
    for key in f.metrics:
        assert f.metrics[key] == expected["metrics"][key], key
    # the flight is the plan's
    p = regroup.plan(s, planner="capt")
    np.testing.assert_array_equal(np.sort(f.drones), np.sort(p.drones))
    assert f.metrics["distance_planned"] == p.total_distance
    t = len(f.times)
    assert f.positions.shape == (t, len(s.survivors), 3)
    assert f.positions.dtype == np.float64
    assert f.times[0] == 0.0 and np.all(np.diff(f.times) > 0)
    np.testing.assert_array_equal(f.positions[0], s.positions[f.drones])
    goal = dict(zip(p.drones.tolist(), s.slots[p.slots]))
    final = np.array([goal[d] for d in f.drones.tolist()])
    assert f.settled and np.abs(f.positions[-1] - final).max() < 0.1
    # metrics are the CLI's, 1-based pair
    i, j = f.metrics["min_separation_pair"]
    assert 1 <= i < j <= len(s)


def test_simulate_metrics_have_every_cli_key(cli):
    expected = cli.json("simulate", "paper-s1-c2", "--planner", "capt")
    assert set(regroup.simulate(regroup.Scenario.builtin("paper-s1-c2")).metrics) == \
        set(expected["metrics"])


@pytest.mark.parametrize("name, planner", [("paper-s1-c2", "doa"), ("paper-s6-c2", "capt"),
                                           ("paper-s4-c1", "toa"), ("paper-s3-c2", "min-max")])
def test_simulate_synchronized_matches_cli(cli, name, planner):
    expected = cli.json("simulate", name, "--planner", planner, "--reference", "synchronized")
    f = regroup.simulate(regroup.Scenario.builtin(name), planner=planner,
                         reference="synchronized")
    for key in f.metrics:
        assert f.metrics[key] == expected["metrics"][key], key


def test_simulate_given_plan_equals_planner(cli):
    for name in ("paper-s2-c2", "paper-s5-c1"):
        s = regroup.Scenario.builtin(name)
        for planner in regroup.PLANNERS:
            p = regroup.plan(s, planner=planner)
            assert regroup.simulate(s, plan=p).metrics == \
                regroup.simulate(s, planner=planner).metrics


@pytest.mark.parametrize("name, planner", [("paper-s1-c2", "capt"), ("paper-s6-c1", "doa")])
def test_to_pandas_matches_cli_trace(cli, tmp_path, name, planner):
    csv = tmp_path / "trace.csv"
    cli.run("simulate", name, "--planner", planner, "--trace", csv, "--quiet")
    trace = pd.read_csv(csv)
    f = regroup.simulate(regroup.Scenario.builtin(name), planner=planner)
    frame = f.to_pandas()
    assert list(frame.columns) == ["time_s", "drone", "x", "y", "z", "vx", "vy", "vz"]
    assert len(frame) == len(f.times) * len(f.drones) == len(trace)
    assert frame["drone"].dtype == np.int64
    key = ["time_s", "drone"]
    ours = frame.sort_values(key).reset_index(drop=True)
    theirs = trace.assign(drone=trace["drone"] - 1).rename(columns={"t": "time_s"})
    theirs = theirs.sort_values(key).reset_index(drop=True)
    np.testing.assert_array_equal(ours["drone"], theirs["drone"])
    for column in ("time_s", "x", "y", "z", "vx", "vy", "vz"):
        np.testing.assert_allclose(ours[column], theirs[column], rtol=1e-12, atol=1e-12)
    # long format of positions
    np.testing.assert_array_equal(frame[["x", "y", "z"]].to_numpy(),
                                  f.positions.reshape(-1, 3))
    np.testing.assert_array_equal(frame[["vx", "vy", "vz"]].to_numpy(),
                                  f.velocities.reshape(-1, 3))


def test_simulate_sample_rate():
    s = regroup.Scenario.builtin("paper-s1-c2")
    fine, coarse = regroup.simulate(s), regroup.simulate(s, sample_rate=10)
    np.testing.assert_allclose(np.diff(coarse.times)[:-1], 0.1, rtol=1e-9)
    assert len(coarse.times) < len(fine.times)
    assert coarse.metrics["energy"] == pytest.approx(fine.metrics["energy"], rel=1e-9)


EVENT_SLOTS = [[0, 0], [4, 0], [0, 4], [4, 4], [8, 0], [8, 4]]


def test_simulate_with_events_matches_cli(cli, tmp_path):
    s = regroup.Scenario(EVENT_SLOTS, failed=[1], events=[(2.0, [2])], name="events")
    path = tmp_path / "events.toml"
    path.write_text(s.to_toml())
    expected = cli.json("simulate", path, "--planner", "capt")
    f = regroup.simulate(s, planner="capt")
    for key in f.metrics:
        assert f.metrics[key] == expected["metrics"][key], key
    assert len(f.metrics["distance_planned_by_phase"]) == 2  # replanned once
    # the plans flown, with the CLI's first assignment and its replan (drones 1-based there)
    assert len(f.plans) == len(f.plan_times) == 2
    cli_plans = [expected["assignment"]] + [r["assignment"] for r in expected["replans"]]
    for p, assignment in zip(f.plans, cli_plans):
        pairs = sorted(zip((p.drones + 1).tolist(), (p.slots + 1).tolist()))
        assert pairs == sorted((t["drone"], t["slot"]) for t in assignment)
    assert f.plan_times.tolist() == [0.0, expected["replans"][0]["time_s"]]
    assert 2 not in f.plans[1].drones.tolist()  # drone 2 (0-based) failed at 2 s
    flown = dict(zip(f.drones.tolist(), f.samples_flown.tolist()))
    assert flown[2] < len(f.times) and all(v == len(f.times) for d, v in flown.items() if d != 2)
    frame = f.to_pandas()
    assert len(frame) == f.samples_flown.sum()
    assert frame[frame.drone == 2].time_s.max() == pytest.approx(2.0, abs=0.011)
    # the failed drone keeps its last position in `positions`
    k = flown[2]
    j = f.drones.tolist().index(2)
    assert (f.positions[k:, j] == f.positions[k - 1, j]).all()


# --- Scenario: files, round trips, the 0-based convention ---------------------------------


def assert_same_scenario(a: regroup.Scenario, b: regroup.Scenario):
    np.testing.assert_array_equal(a.slots, b.slots)
    np.testing.assert_array_equal(a.positions, b.positions)
    np.testing.assert_array_equal(a.failed, b.failed)
    np.testing.assert_array_equal(a.survivors, b.survivors)
    assert a.drone_radius == b.drone_radius
    assert a.name == b.name
    assert a.events == b.events


def constructed_scenarios():
    yield regroup.Scenario(EVENT_SLOTS, failed=[1, 4])
    yield regroup.Scenario([[0, 0, 1], [3, 0, 2], [0, 3, 3.5]], failed=[0], drone_radius=0.25,
                           name="three-d")
    yield regroup.Scenario(EVENT_SLOTS, failed=[5],
                           positions=[[1, 1], [5, 1], [1, 5], [5, 5], [9, 1], [9, 5]],
                           altitude=7.5, name="moved")
    yield regroup.Scenario(EVENT_SLOTS, failed=[0], events=[(1.5, [3]), (4.0, [2, 5])])
    yield regroup.Scenario(np.random.default_rng(1).uniform(0, 1000, (50, 3)),
                           failed=np.arange(0, 50, 7), name="random")
    yield regroup.generate("sphere", 30, fail_fraction=0.2, seed=4)


@pytest.mark.parametrize("index", range(6))
def test_constructed_round_trip(tmp_path, index):
    s = list(constructed_scenarios())[index]
    path = tmp_path / "s.toml"
    path.write_text(s.to_toml())
    assert_same_scenario(s, regroup.Scenario.load(path))
    assert_same_scenario(s, pickle.loads(pickle.dumps(s)))


@pytest.mark.parametrize("name", BUILTINS)
def test_builtin_round_trip_and_cli_reads_it(cli, tmp_path, name):
    s = regroup.Scenario.builtin(name)
    path = tmp_path / f"{name}.toml"
    path.write_text(s.to_toml())
    loaded = regroup.Scenario.load(path)
    assert_same_scenario(s, loaded)
    # the CLI reads the file as the same scenario: its view of it, and its plan
    shown = cli.json("show", path)
    assert shown["drones"] == len(s)
    np.testing.assert_array_equal([e["position"] for e in shown["slots"]], s.slots)
    np.testing.assert_array_equal([e["drone_position"] for e in shown["slots"]], s.positions)
    assert [e["slot"] - 1 for e in shown["slots"] if e["failed"]] == s.failed.tolist()
    assert shown["drone_radius"] == s.drone_radius
    check_against_cli_json(regroup.plan(loaded, planner="min-max"),
                           cli.json("plan", path, "--planner", "min-max"))


def test_two_d_slots_get_the_altitude():
    s = regroup.Scenario([[0, 0], [3, 0]], altitude=12.5)
    np.testing.assert_array_equal(s.slots, [[0, 0, 12.5], [3, 0, 12.5]])
    np.testing.assert_array_equal(s.positions, s.slots)  # default: drone k at slot k
    s3 = regroup.Scenario([[0, 0, 1], [3, 0, 2]], altitude=12.5)
    assert s3.slots[:, 2].tolist() == [1, 2]


def test_failed_is_zero_based_and_files_one_based(cli, tmp_path):
    s = regroup.Scenario(EVENT_SLOTS, failed=[0, 5], events=[(3.0, [2])])
    assert s.failed.tolist() == [0, 5] and s.survivors.tolist() == [1, 2, 3, 4]
    assert s.failed.dtype == np.int64
    assert s.events == [(3.0, [2])]
    text = s.to_toml()
    assert "failed = [1, 6]" in text and "drones = [3]" in text
    path = tmp_path / "s.toml"
    path.write_text(text)
    shown = cli.json("show", path)
    assert [e["slot"] for e in shown["slots"] if e["failed"]] == [1, 6]
    p = regroup.plan(s)
    assert 0 not in p.drones and 5 not in p.drones
    assert {a["drone"] for a in p.to_dict()["assignment"]} == set((p.drones + 1).tolist())


def test_scenario_from_json_file(cli, tmp_path):
    path = tmp_path / "s.json"
    cli.run("generate", "grid", "--n", "12", "--fail-fraction", "0.25", "--seed", "2", "-o",
            path, "--quiet")
    assert_same_scenario(regroup.Scenario.load(path),
                         regroup.generate("grid", 12, fail_fraction=0.25, seed=2))


@pytest.mark.parametrize("shape", ["grid", "ring", "random", "sphere", "lattice"])
@pytest.mark.parametrize("failure", ["random", "cluster"])
def test_generate_matches_cli(cli, tmp_path, shape, failure):
    path = tmp_path / "g.toml"
    cli.run("generate", shape, "--n", "27", "--spacing", "3", "--fail-fraction", "0.3",
            "--seed", "9", "--failure", failure, "-o", path, "--quiet")
    ours = regroup.generate(shape, 27, spacing=3.0, fail_fraction=0.3, seed=9, failure=failure)
    assert_same_scenario(ours, regroup.Scenario.load(path))
    assert len(ours.failed) == round(0.3 * 27)
    check_against_cli_json(regroup.plan(ours, fill="best"),
                           cli.json("plan", path, "--fill", "best"))


def test_generate_is_seeded():
    a = regroup.generate("random", 40, fail_fraction=0.2, seed=1)
    b = regroup.generate("random", 40, fail_fraction=0.2, seed=1)
    c = regroup.generate("random", 40, fail_fraction=0.2, seed=2)
    assert_same_scenario(a, b)
    assert not np.array_equal(a.slots, c.slots) or not np.array_equal(a.failed, c.failed)


def test_plan_fill_best_beats_first():
    s = regroup.generate("grid", 64, fail_fraction=0.2, seed=3, failure="cluster")
    first = regroup.plan(s, planner="capt")
    best = regroup.plan(s, planner="capt", fill="best")
    assert first.valid and best.valid
    assert best.sum_squared_distance <= first.sum_squared_distance + 1e-9
    assert sorted(first.slots.tolist()) == list(range(len(s.survivors)))
    assert len(set(best.slots.tolist())) == len(s.survivors)


def test_reprs():
    s = regroup.Scenario.builtin("paper-s1-c2")
    assert "paper-s1-c2" in repr(s) and len(s) == 5
    assert "capt" in repr(regroup.plan(s))
    assert "settled" in repr(regroup.simulate(s, sample_rate=10))
    assert io.StringIO(s.to_toml()).read().startswith("name = ")


def test_safe_repairs_with_delays_and_simulate_flies_the_waves():
    # A ring of four slots 1.3 m apart (r_d = 0.5 m), drones 2 and 3 failed, drone 4 pushed
    # 3 cm out: capt's quarter turn brings the two survivors within 0.93 m; one waits instead.
    ring = regroup.Scenario(
        [[0.92, 0], [0, 0.92], [-0.92, 0], [0, -0.92]],
        failed=[1, 2],
        positions=[[0.92, 0, 10], [0, 0.92, 10], [-0.92, 0, 10], [0, -0.95, 10]],
        drone_radius=0.5,
    )
    assert not regroup.plan(ring, "capt").certified
    p = regroup.plan(ring, "capt", safe=True)
    assert p.certified and p.repair_kind == "delays"
    repair = p.to_dict()["repair"]
    assert repair["kind"] == "delays" and repair["delays"] == [{"drone": 4, "wave": 2}]
    flight = regroup.simulate(ring, plan=p, reference="synchronized")
    assert flight.metrics["settled"]
    assert flight.metrics["min_separation"] > 1.0
    # Flown in two waves: drone 4 (index 1 of the flying drones) still at its start when drone
    # 1 has gone half way.
    half = np.searchsorted(flight.times, 3.0)
    assert np.linalg.norm(flight.positions[half, 1] - [0, -0.95, 10]) < 0.05
    # Its stages are certified for the synchronized reference only: the step one is refused.
    with pytest.raises(ValueError, match="synchronized"):
        regroup.simulate(ring, plan=p)


# --- place against `regroup plan --placement` ----------------------------------------------


@pytest.mark.parametrize("planner", ["capt", "min-total", "min-energy"])
@pytest.mark.parametrize("name", ["paper-s4-c2", "paper-s5-c2"])
def test_place_is_the_clis_placement(cli, planner, name):
    s = regroup.Scenario.builtin(name)
    placed, how = regroup.place(s, planner, "free", scale_range=(0.8, 1.25))
    expected = cli.json("plan", name, "--planner", planner, "--placement", "free",
                        "--scale-range", "0.8,1.25")
    want = expected["placement"]
    assert how["kind"] == "free"
    for key in ("translation", "pivot"):
        assert isinstance(how[key], np.ndarray)
        np.testing.assert_array_equal(how[key], want[key])
    for key in ("rotation_deg", "scale", "objective_fixed", "objective_placed", "global"):
        assert how[key] == want[key], key
    # The placed scenario plans as the CLI planned it: the same assignment, to the same slots.
    got = regroup.plan(placed, planner=planner).to_dict()
    assert got["assignment"] == expected["assignment"]
    assert got["total_distance"] == expected["total_distance"]
    np.testing.assert_array_equal(placed.positions, s.positions)
    assert not np.array_equal(placed.slots, s.slots)
    # Free is no worse than where the formation stood.
    assert how["objective_placed"] <= how["objective_fixed"]


def test_place_translate_keeps_the_shape_and_says_it_is_the_joint_optimum():
    s = regroup.Scenario.builtin("paper-s1-c1")
    placed, how = regroup.place(s, "capt", "translate")
    assert how["global"] is True and how["scale"] == 1.0 and how["rotation_deg"] == 0.0
    np.testing.assert_allclose(placed.slots - s.slots, np.tile(how["translation"], (len(s), 1)),
                               atol=1e-12)


def test_place_min_max_translate_and_fixed_for_any_planner(cli):
    s = regroup.Scenario.builtin("paper-s6-c2")
    placed, how = regroup.place(s, "min-max", "translate")
    expected = cli.json("plan", "paper-s6-c2", "--planner", "min-max", "--placement", "translate")
    assert how["objective_placed"] == expected["placement"]["objective_placed"]
    assert regroup.plan(placed, planner="min-max").max_distance == expected["max_distance"]
    assert how["objective_placed"] < how["objective_fixed"]
    # "fixed" leaves the formation where it is, whatever the planner (as the CLI's default).
    same, how = regroup.place(s, "min-energy", "fixed")
    np.testing.assert_array_equal(same.slots, s.slots)
    assert how["kind"] == "fixed" and how["objective_placed"] == how["objective_fixed"]


@pytest.mark.parametrize("kwargs, says", [
    ({"placement": "sideways"}, "placement"),
    ({"placement": "translate", "scale_range": (0.8, 1.2)}, "scale_range applies"),
    ({"scale_range": (1.2, 0.8)}, "scale_range"),
    ({"scale_range": (0.8,)}, "two numbers"),
    ({"scale_range": (float("nan"), 1.0)}, "scale_range low"),
    ({"planner": "tps"}, "capt, min-total, min-max and min-energy"),
    ({"planner": "warp"}, "unknown planner"),
    ({"fill": "some"}, "fill"),
])
def test_place_refuses_bad_arguments_with_their_names(kwargs, says):
    s = regroup.Scenario.builtin("paper-s1-c1")
    with pytest.raises(ValueError, match=says):
        regroup.place(s, **kwargs)


def test_docstring_examples_run():
    import doctest
    failures, tried = doctest.testmod(regroup, verbose=False)
    assert tried >= 2 and failures == 0


def test_min_energy_keeps_its_tables_where_set_cache_dir_says(tmp_path):
    # A grid 13.7 m apart (its longest move, 58 m, gets a table no other test flies: a table
    # already in this process's memory would not be written again).
    s = regroup.generate("grid", 16, spacing=13.7, fail_fraction=0.25)
    before = regroup.cache_dir()
    tables = tmp_path / "tables"
    try:
        regroup.set_cache_dir(tables)
        assert regroup.cache_dir() == str(tables)
        first = regroup.plan(s, planner="min-energy")
        kept = list(tables.iterdir())
        assert len(kept) == 1 and kept[0].name.startswith("energy-table-"), kept
        regroup.set_cache_dir(None)
        assert regroup.cache_dir() is None
        with pytest.raises(ValueError, match="directory's path or None"):
            regroup.set_cache_dir(3)
    finally:
        regroup.set_cache_dir(before)
    # Another process reads it back (REGROUP_CACHE_DIR, read at import): shown by editing the
    # kept table, every ln E raised by 1, which multiplies the same plan's E by e.
    record = json.loads(kept[0].read_text())
    record["log_energy"] = [struct.unpack("<Q", struct.pack("<d", struct.unpack(
        "<d", struct.pack("<Q", bits))[0] + 1.0))[0] for bits in record["log_energy"]]
    kept[0].write_text(json.dumps(record))
    script = ("import json, regroup\n"
              "s = regroup.generate('grid', 16, spacing=13.7, fail_fraction=0.25)\n"
              "p = regroup.plan(s, planner='min-energy')\n"
              "print(json.dumps([regroup.cache_dir(), p.to_dict()['energy'], p.slots.tolist()]))")
    env = dict(os.environ, REGROUP_CACHE_DIR=str(tables))
    out = subprocess.run([sys.executable, "-c", script], env=env, check=True,
                         capture_output=True, text=True).stdout
    where, energy, slots = json.loads(out)
    assert where == str(tables)
    assert slots == [int(k) for k in first.slots]
    planned = first.to_dict()["energy"]["planned_energy_j"]
    assert energy["planned_energy_j"] == pytest.approx(math.e * planned, rel=1e-12)
