"""regroup: restore a drone swarm's formation after some of its drones fail.

The Python face of the regroup Rust libraries: numpy in and out, the GIL released while planning
and flying, errors as ``ValueError`` naming the field.

Indices are 0-based (numpy's convention): failed drones, ``Plan.drones``/``Plan.slots``,
``assign``'s rows and columns. Scenario files, the CLI and the dicts that mirror the CLI's JSON
(``Plan.to_dict()``, ``Flight.metrics``) number drones and slots from 1, as the paper does.
Units: metres, seconds, joules.

>>> import regroup
>>> s = regroup.Scenario.builtin("paper-s1-c2")
>>> p = regroup.plan(s, planner="doa")
>>> round(p.total_distance, 4)  # the paper's Table 6
6.3246
"""
from __future__ import annotations

import json
import os
from typing import Any, Iterable, List, Optional, Sequence, Tuple

import numpy as np

from . import _regroup

__all__ = [
    "Scenario",
    "Plan",
    "Flight",
    "plan",
    "place",
    "assign",
    "linear_sum_assignment",
    "simulate",
    "sweep",
    "generate",
    "random_trial",
    "set_cache_dir",
    "cache_dir",
    "PLANNERS",
]

#: The planners, by name (``regroup plan --list`` describes each).
PLANNERS = ("tps", "doa", "toa", "min-total", "min-max", "capt", "min-energy")


def _points(value: Any, name: str, allow_empty: bool = False) -> np.ndarray:
    try:
        given = np.asarray(value)
        if np.iscomplexobj(given):
            raise ValueError("complex numbers are not coordinates")
        array = np.ascontiguousarray(given, dtype=np.float64)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{name} must be an (n, 2) or (n, 3) array of numbers (metres): "
                         f"{e}") from None
    if array.ndim != 2 or array.shape[1] not in (2, 3):
        raise ValueError(f"{name} must be an (n, 2) or (n, 3) array of metres, "
                         f"not shape {array.shape}")
    if array.shape[0] == 0 and not allow_empty:
        raise ValueError(f"{name} is empty")
    return array


def _finite_points(array: np.ndarray, name: str) -> np.ndarray:
    """``array`` if every coordinate is finite; else a ValueError naming the first bad one (the
    scenario is passed on as JSON, which cannot carry NaN or infinity)."""
    bad = np.argwhere(~np.isfinite(array))
    if bad.size:
        i, j = (int(k) for k in bad[0])
        raise ValueError(f"{name}[{i}][{j}] = {float(array[i, j])}: coordinates must be finite "
                         "numbers of metres")
    return array


def _number(value: Any, name: str, finite: bool = True) -> float:
    """``value`` as a float, or a ValueError naming ``name``."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a number, not {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, not {value!r}") from None
    if finite and not np.isfinite(x):
        raise ValueError(f"{name} must be a finite number, not {x!r}")
    return x


def _flag(value: Any, name: str) -> bool:
    """``value`` as a bool, or a ValueError naming ``name``: ``safe="no"`` is not True."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name} must be True or False, not {value!r}")


def _text(value: Any, name: str) -> str:
    """``value`` as a str, or a ValueError naming ``name``."""
    if isinstance(value, str):
        return value
    raise ValueError(f"{name} must be a string, not {value!r}")


def _indices(value: Iterable[Any], name: str, n: int) -> list:
    if isinstance(value, (str, bytes)) or not hasattr(value, "__iter__"):
        raise ValueError(f"{name} must be a sequence of drone indices, not {value!r}")
    out = []
    seen = set()
    for i, v in enumerate(value):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)):
            raise ValueError(f"{name}[{i}] = {v!r}: drone indices are integers")
        v = int(v)
        if not 0 <= v < n:
            raise ValueError(f"{name}[{i}] = {v}: there is no drone {v}; drones are 0 to {n - 1} "
                             "(0-based)")
        if v in seen:
            raise ValueError(f"{name}[{i}] = {v}: drone {v} is listed twice")
        seen.add(v)
        out.append(v)
    return out


class Scenario:
    """A formation (numbered slots), the drones that failed, where the drones are now, and the
    safety radius.

    Parameters
    ----------
    slots : array (m, 2) or (m, 3), metres
        Slot k is where drone k hovered before the failure; 2D slots get ``altitude`` as z.
    failed : sequence of int
        The failed drones, 0-based.
    positions : array (m, 2) or (m, 3), optional
        Every drone's current position (failed ones included); default: drone k at slot k.
    drone_radius : float
        r_d, metres; drones must stay more than 2 r_d apart. Default 0.5.
    altitude : float
        z given to 2D slots and positions, metres. Default 10.
    events : sequence of (time_s, drones)
        Failures during the flight: at ``time_s`` seconds, the 0-based ``drones`` fail.
    name : str
        A name for results.
    """

    def __init__(self, slots, failed: Sequence[int] = (), positions=None,
                 drone_radius: float = 0.5, altitude: float = 10.0,
                 events: Sequence[Tuple[float, Sequence[int]]] = (), name: str = "scenario"):
        slots = _finite_points(_points(slots, "slots"), "slots")
        n = slots.shape[0]
        failed = _indices(failed, "failed", n)
        spec: dict = {
            "name": str(name),
            "formation": {"slots": slots.tolist(), "altitude": _number(altitude, "altitude")},
            "failure": {"failed": [d + 1 for d in failed]},
            "safety": {"drone_radius": _number(drone_radius, "drone_radius")},
        }
        if positions is not None:
            spec["failure"]["positions"] = _finite_points(_points(positions, "positions"),
                                                          "positions").tolist()
        if not hasattr(events, "__len__"):
            raise ValueError(f"events must be a sequence of (time_s, drones), not {events!r}")
        if len(events):
            spec["failure"]["events"] = [
                {"time": _number(t, f"events[{i}] time"),
                 "drones": [d + 1 for d in _indices(ds, f"events[{i}]", n)]}
                for i, (t, ds) in enumerate(events)
            ]
        # Every number is finite by now: JSON (which has no NaN) carries the spec to the parser.
        text = json.dumps(spec, allow_nan=False)
        self._inner = _regroup.scenario_from_text(text, "json", "Scenario(...)")

    @classmethod
    def _wrap(cls, inner) -> "Scenario":
        self = cls.__new__(cls)
        self._inner = inner
        return self

    @classmethod
    def load(cls, path) -> "Scenario":
        """A scenario file (``.toml`` or ``.json``), as ``regroup`` reads it."""
        return cls._wrap(_regroup.load(str(path)))

    @classmethod
    def builtin(cls, name: str) -> "Scenario":
        """One of the paper's built-in scenarios, e.g. ``"paper-s1-c2"`` (see ``builtins()``)."""
        if name not in _regroup.builtin_names():
            raise ValueError(f"no built-in scenario {name!r}; they are "
                             + ", ".join(_regroup.builtin_names()))
        return cls._wrap(_regroup.load(name))

    @staticmethod
    def builtins() -> list:
        """The names of the built-in scenarios (the paper's six swarms, two cases each)."""
        return list(_regroup.builtin_names())

    def to_toml(self) -> str:
        """The scenario as a TOML file that ``regroup`` (and ``Scenario.load``) read back."""
        return self._inner.to_toml()

    name = property(lambda self: self._inner.name, doc="The scenario's name.")
    slots = property(lambda self: self._inner.slots, doc="Slot coordinates, (m, 3), metres.")
    positions = property(lambda self: self._inner.positions,
                         doc="Every drone's current position, (m, 3), metres.")
    failed = property(lambda self: self._inner.failed, doc="Failed drones, 0-based.")
    survivors = property(lambda self: self._inner.survivors, doc="Surviving drones, 0-based.")
    drone_radius = property(lambda self: self._inner.drone_radius, doc="r_d, metres.")
    events = property(lambda self: self._inner.events,
                      doc="Failures during the flight: (time_s, 0-based drones) pairs.")

    def __len__(self) -> int:
        return int(self.slots.shape[0])

    def __repr__(self) -> str:
        return (f"Scenario({self.name!r}: {len(self)} slots, {len(self.failed)} failed, "
                f"r_d = {self.drone_radius} m)")

    def __reduce__(self):
        # Picklable (for Dask and multiprocessing) through its TOML form.
        return (_from_toml, (self.to_toml(),))


def _from_toml(text: str) -> Scenario:
    return Scenario._wrap(_regroup.scenario_from_text(text, "toml", "pickled scenario"))


class Plan:
    """Which surviving drone takes which slot: drone ``drones[i]`` takes slot ``slots[i]``
    (0-based int64 arrays), with the plan's totals (metres) and its checks."""

    def __init__(self, inner):
        self._inner = inner

    drones = property(lambda self: self._inner.drones, doc="Assigned drones, 0-based (int64).")
    slots = property(lambda self: self._inner.slots, doc="Their slots, 0-based (int64).")
    planner = property(lambda self: self._inner.planner, doc="The planner's name.")
    valid = property(lambda self: self._inner.valid,
                     doc="Whether the plan passed the validity check.")
    problems = property(lambda self: self._inner.problems,
                        doc="What the validity check found wrong.")
    certified = property(lambda self: self._inner.certified,
                         doc="Whether the separation certificate holds (docs/SAFETY.md).")
    total_distance = property(lambda self: self._inner.total_distance, doc="D_T, metres.")
    max_distance = property(lambda self: self._inner.max_distance,
                            doc="D_M, the longest move, metres.")
    sum_squared_distance = property(lambda self: self._inner.sum_squared_distance,
                                    doc="Sum of squared move lengths, square metres.")
    planning_time_s = property(lambda self: self._inner.planning_time_s,
                               doc="Wall-clock planning time, seconds.")
    repair = property(lambda self: self._inner.repair,
                      doc="With safe=True: what was changed to get a certified plan, or None.")
    repair_kind = property(lambda self: self._inner.repair_kind,
                           doc="With safe=True: the repair that made the plan certified, "
                               "'capt', 'delays' (moves flown in waves) or 'layers' (through "
                               "altitude layers), or None; the stages are in "
                               "to_dict()['repair']['stages'] and simulate() flies them.")

    def to_dict(self) -> dict:
        """The plan as ``regroup plan --json`` prints it (drones and slots 1-based there)."""
        return json.loads(self._inner.to_json())

    def __repr__(self) -> str:
        return (f"Plan({self.planner}: {len(self.drones)} drones, D_T = {self.total_distance:.4f} m,"
                f" valid = {self.valid}, certified = {self.certified})")


class Flight:
    """A flight through the nonlinear quadcopter model with the LQR-I: ``times`` (T,),
    ``positions`` (T, n, 3) for the drones ``drones`` (0-based), and ``metrics``."""

    def __init__(self, inner):
        self._inner = inner
        self._metrics: Optional[dict] = None

    @property
    def metrics(self) -> dict:
        """The paper's metrics, with ``regroup simulate --json``'s keys: min_separation (D_C,
        m), min_separation_pair (1-based), distance_flown, distance_planned (D_T), max_distance,
        kinetic_energy (KE, J), energy (E, J; can be below 0 for descents: the rotors draw less
        than hover power), settled, settle_time_s, pair_min_distance."""
        if self._metrics is None:
            self._metrics = json.loads(self._inner.metrics_json())
        return self._metrics

    @property
    def plans(self) -> List["Plan"]:
        """The plans flown, in order: the first, then one per replan after failures during the
        flight (``scenario.events``); ``plan_times`` says when each was made."""
        return [Plan(p) for p in self._inner.plans()]

    plan_times = property(lambda self: self._inner.plan_times,
                          doc="When each plan of ``plans`` was made, seconds since the flight "
                              "began (0 for the first), (len(plans),).")

    times = property(lambda self: self._inner.times, doc="Sample times, seconds, (T,).")
    drones = property(lambda self: self._inner.drones, doc="The drones that flew, 0-based.")
    positions = property(lambda self: self._inner.positions,
                         doc="Positions, metres, (T, n, 3); a drone that failed during the "
                             "flight keeps its last position (see samples_flown).")
    velocities = property(lambda self: self._inner.velocities,
                          doc="Velocities, m/s, world frame, (T, n, 3); a drone that failed "
                              "during the flight keeps its last velocity.")
    samples_flown = property(lambda self: self._inner.samples_flown,
                             doc="Samples each drone flew (T unless it failed in flight).")
    settled = property(lambda self: self._inner.settled,
                       doc="Whether every drone settled within the time limit.")
    collision = property(lambda self: self._inner.collision,
                         doc="The closest pair if it came within 2 r_d (a collision): "
                             "(drone, drone, distance m, time s), drones 0-based; else None. "
                             "``simulate`` also warns of it (RuntimeWarning), as the CLI "
                             "exits 3.")
    unreached_events = property(lambda self: self._inner.unreached_events,
                                doc="The scenario's failures in flight that did not happen "
                                    "(the flight ended first: its time limit, or no drone "
                                    "left): [(time_s, [drones])], 0-based.")

    def to_pandas(self):
        """The trace in long format: one row per sample and drone flown (time_s, drone, x, y, z
        in m, vx, vy, vz in m/s), as the CLI's ``--trace`` CSV without its slot and power
        columns. Needs pandas."""
        import pandas as pd

        positions, velocities = self.positions, self.velocities
        t, n, _ = positions.shape
        flown = self.samples_flown
        keep = (np.arange(t)[:, None] < flown[None, :]).ravel()
        frame = pd.DataFrame({
            "time_s": np.repeat(self.times, n),
            "drone": np.tile(self.drones, t),
            "x": positions[:, :, 0].ravel(),
            "y": positions[:, :, 1].ravel(),
            "z": positions[:, :, 2].ravel(),
            "vx": velocities[:, :, 0].ravel(),
            "vy": velocities[:, :, 1].ravel(),
            "vz": velocities[:, :, 2].ravel(),
        })
        return frame[keep].reset_index(drop=True)

    def __repr__(self) -> str:
        return (f"Flight({len(self.drones)} drones, {len(self.times)} samples, "
                f"settled = {self.settled})")


def plan(scenario: Scenario, planner: str = "capt", fill: str = "first", safe: bool = False,
         reference: str = "step", max_speed: Optional[float] = None, **params) -> Plan:
    """Plans ``scenario`` with ``planner`` (one of ``PLANNERS``).

    fill: ``"first"`` (the N survivors take slots 0..N-1, the paper's) or ``"best"``.
    safe: never return a plan that fails the separation certificate (replace it by capt's, or
    raise ``ValueError``); the certificate is for synchronized straight moves, so fly a safe
    plan with ``simulate(..., reference="synchronized")``. reference, max_speed: the reference
    the plan will be flown with (as ``simulate``'s); only min-energy depends on it (under
    ``"synchronized"`` the least E of the quickest plans), so give it the one you will fly.
    params: ``lambda_`` (tps, default 0), ``los_clearance`` (m, default 0.5) and ``budget``
    (explored nodes, default 10,000,000) for doa and toa.
    """
    unknown = set(params) - {"lambda_", "los_clearance", "budget"}
    if unknown:
        raise ValueError(f"unknown parameter(s) {sorted(unknown)}: plan takes lambda_ (tps), "
                         "los_clearance and budget (doa, toa)")
    lambda_, los_clearance, budget = (params.get(k) for k in ("lambda_", "los_clearance",
                                                                "budget"))
    if lambda_ is not None:
        lambda_ = _number(lambda_, "lambda_", finite=False)  # the range check is the planner's
    if los_clearance is not None:
        los_clearance = _number(los_clearance, "los_clearance", finite=False)
    if budget is not None:
        if (isinstance(budget, (bool, np.bool_)) or not isinstance(budget, (int, np.integer))
                or not 1 <= budget < 2**64):
            raise ValueError(f"budget must be a positive integer (explored nodes), not {budget!r}")
        budget = int(budget)
    return Plan(_regroup.plan(_scenario(scenario), _text(planner, "planner"),
                              _text(fill, "fill"), _flag(safe, "safe"),
                              lambda_, los_clearance, budget, str(reference),
                              _speed(reference, max_speed)))


def _speed(reference, max_speed) -> float:
    """``max_speed`` as a number (default 1 m/s); refused with the step reference, which has
    no speed (as the CLI refuses ``--max-speed`` there)."""
    if max_speed is None:
        return 1.0
    if str(reference) == "step":
        raise ValueError("max_speed sets the speed of synchronized references; under "
                         "reference=\"step\" every reference jumps to its slot at t = 0, so it "
                         "would be ignored")
    return _number(max_speed, "max_speed", finite=False)


def place(scenario: Scenario, planner: str = "capt", placement: str = "free",
          fill: str = "first", scale_range: Optional[Tuple[float, float]] = None
          ) -> Tuple[Scenario, dict]:
    """Lets ``planner`` (``"capt"``, ``"min-total"``, ``"min-max"`` or ``"min-energy"``, its E
    under the step reference) also choose where the formation goes, as
    ``regroup plan --placement`` does (docs/PLACEMENT.md).

    placement: ``"translate"`` (every slot moved by one translation) or ``"free"`` (moved,
    turned about the vertical axis through the slots' centroid and scaled within
    ``scale_range``, default ``(1, 1)``: no resizing; the scale is raised if need be to keep the
    slots more than 2 r_d apart). Returns the scenario with its formation placed (the drones
    where they were; plan or simulate it as any scenario) and what the placement did, as
    ``regroup plan --json``'s ``placement``: ``kind``, ``translation`` (m), ``rotation_deg``,
    ``scale``, ``pivot`` (m), ``objective_fixed`` and ``objective_placed`` (capt: sum of squares,
    m^2; min-total: D_T, m; min-max: D_M, m; min-energy: E from its table, J) and ``global``
    (whether it is the proven joint optimum). min-energy's placement is the least E under the
    step reference: fly it with ``simulate(..., reference="step")`` (the CLI refuses it under
    the synchronized one).

    >>> import regroup
    >>> s = regroup.Scenario.builtin("paper-s6-c2")
    >>> placed, how = regroup.place(s, "capt", "free")
    >>> round(how["rotation_deg"]), round(regroup.plan(placed).total_distance, 6)
    (-90, 0.0)
    """
    if scale_range is None:
        low, high = 1.0, 1.0
    else:
        try:
            low, high = scale_range
        except (TypeError, ValueError):
            raise ValueError(f"scale_range must be two numbers (low, high), not {scale_range!r}")
        if placement != "free":
            raise ValueError(f"scale_range applies to placement=\"free\" only, not {placement!r}")
        low, high = _number(low, "scale_range low"), _number(high, "scale_range high")
    inner, text = _regroup.place(_scenario(scenario), str(planner), str(fill), str(placement),
                                 low, high)
    how = json.loads(text)
    for key in ("translation", "pivot"):
        how[key] = np.array(how[key])
    return Scenario._wrap(inner), how


def _scenario(scenario) -> Any:
    if not isinstance(scenario, Scenario):
        raise ValueError(f"scenario must be a regroup.Scenario, not {type(scenario).__name__}")
    return scenario._inner


def assign(starts, targets, cost: str = "distance") -> Tuple[np.ndarray, np.ndarray]:
    """The optimal assignment of the points ``starts`` (n x d) to distinct points of
    ``targets`` (m x d, n <= m, d = 2 or 3), without building a cost matrix.

    cost: ``"distance"`` (minimum total distance), ``"squared"`` (minimum sum of squares, CAPT's)
    or ``"bottleneck"`` (minimum longest move, then minimum sum of squares). Returns
    ``(rows, cols)`` as scipy's ``linear_sum_assignment`` does: start ``rows[i]`` goes to target
    ``cols[i]``, rows ascending.
    """
    s = _points(starts, "starts", allow_empty=True)
    t = _points(targets, "targets", allow_empty=True)
    if s.shape[1] != t.shape[1]:
        raise ValueError(f"starts has {s.shape[1]} columns but targets {t.shape[1]}")
    return _regroup.assign(s, t, _text(cost, "cost"))


def linear_sum_assignment(cost_matrix, maximize: bool = False) -> Tuple[np.ndarray, np.ndarray]:
    """A drop-in for ``scipy.optimize.linear_sum_assignment`` on a dense (rectangular) cost
    matrix: the same optimum, the same ``(row_ind, col_ind)`` shape (rows ascending), the same
    ``ValueError`` for NaN or -inf entries and for infeasible matrices (+inf forbids a pair).
    Among several optimal assignments it may return a different one than scipy."""
    cost = np.asarray(cost_matrix)
    if cost.ndim != 2:
        raise ValueError(f"expected a matrix (2-D array), got a {cost.ndim}-D array")
    if not np.can_cast(cost.dtype, np.float64, casting="safe"):
        # scipy's exception, word for word (complex, strings, objects, long double).
        raise TypeError(f"Cannot cast array data from {cost.dtype!r} to dtype('float64') "
                        "according to the rule 'safe'")
    return _regroup.linear_sum_assignment(np.ascontiguousarray(cost, dtype=np.float64),
                                          bool(maximize))  # scipy's truthiness, as a drop-in


def simulate(scenario: Scenario, plan: Optional[Plan] = None, planner: str = "capt",
             fill: str = "first", safe: bool = False, reference: str = "step",
             max_speed: Optional[float] = None, sample_rate: float = 100.0, dt: float = 1e-3,
             time_limit: float = 120.0, pairs_within: Optional[float] = None,
             warn: bool = True) -> Flight:
    """Flies ``scenario`` through the nonlinear quadcopter model (Eqs. 4-7, Table 1) with the
    LQR-I (Eq. 9): ``plan`` if given, else the plan of ``planner`` (replanning after the
    scenario's failure events).

    reference: ``"step"`` (the paper's) or ``"synchronized"`` (one minimum-jerk profile whose
    longest move peaks at ``max_speed`` m/s, default 1; refused with "step"). sample_rate: samples kept per second (Hz);
    dt: RK4 step (s); time_limit: stop if not settled (s). pairs_within: list D_C in
    ``metrics["pair_min_distance"]`` only for the pairs that came within this many metres
    (default: every pair, or within 10 m above 200 survivors, as the CLI does). warn: say a
    collision (``Flight.collision``) and failures in flight that did not happen
    (``Flight.unreached_events``) as ``RuntimeWarning``, as the CLI warns of them (``sweep``
    turns it off: its rows hold D_C).
    """
    import warnings

    if plan is not None and not isinstance(plan, Plan):
        raise ValueError(f"plan must be a regroup.Plan (from regroup.plan), not {plan!r}; to "
                         "choose a planner, give planner=")
    flight = Flight(_regroup.simulate(_scenario(scenario),
                                    plan._inner if plan is not None else None,
                                    _text(planner, "planner"), _text(fill, "fill"),
                                    _flag(safe, "safe"), _text(reference, "reference"),
                                    _speed(reference, max_speed),
                                    _number(sample_rate, "sample_rate", finite=False),
                                    _number(dt, "dt", finite=False),
                                    _number(time_limit, "time_limit", finite=False),
                                    None if pairs_within is None
                                    else _number(pairs_within, "pairs_within", finite=False)))
    # What the CLI warns of (and exits 3 for): said, not only left in the numbers.
    if not _flag(warn, "warn"):
        return flight
    if flight.collision is not None:
        p, q, d, t = flight.collision
        warnings.warn(f"collision: drones {p} and {q} came within {d:.4f} m of each other at "
                      f"t = {t:.2f} s (2 r_d = {scenario.drone_radius * 2} m)", RuntimeWarning,
                      stacklevel=2)
    for t, drones in flight.unreached_events:
        warnings.warn(f"the failure of drone(s) {list(drones)} at t = {t} s did not happen: the "
                      "flight ended first (time_limit, or no drone left)", RuntimeWarning,
                      stacklevel=2)
    return flight


def generate(shape: str, n: int, spacing: float = 4.0, fail_fraction: float = 0.1,
             seed: int = 1, failure: str = "random", name: Optional[str] = None) -> Scenario:
    """A test formation, as ``regroup generate`` makes it (the same defaults): ``shape`` one of
    grid, ring, random, sphere, lattice; ``n`` slots ``spacing`` metres apart (the closest
    pair); ``fail_fraction`` of the drones failed, ``"random"``ly or as one ``"cluster"``;
    seeded by ``seed``. ``name``: the scenario's name (default ``SHAPE-N``, as the CLI's; give
    each of a sweep's scenarios its own to tell its rows apart)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be a positive integer, not {n!r}")
    if (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer))
            or not 0 <= seed < 2**64):
        raise ValueError(f"seed must be an integer in [0, 2**64), not {seed!r}")
    return Scenario._wrap(_regroup.generate(str(shape), int(n), _number(spacing, "spacing"),
                                            _number(fail_fraction, "fail_fraction"), int(seed),
                                            str(failure), None if name is None else str(name)))


def random_trial(seed: int) -> Scenario:
    """Random trial ``seed`` of regroup's safety studies (docs/SAFETY.md; the Rust
    ``flight_margin`` study flies seeds 0..100,000): from the seed, a grid, ring, jittered
    (``random``) or sphere formation of 2-60 slots, 1.3-5 m apart (2.6-6 m jittered; r_d =
    0.5 m, so some are too tight for capt's guarantee), 5-60 % of the drones failed, and a
    quarter of the planar ones lifted to random altitudes (3D). Named ``trial-SEED``."""
    if (isinstance(seed, (bool, np.bool_)) or not isinstance(seed, (int, np.integer))
            or not 0 <= seed < 2**64):
        raise ValueError(f"seed must be an integer in [0, 2**64), not {seed!r}")
    return Scenario._wrap(_regroup.random_trial(int(seed)))


def set_cache_dir(path: Optional[str]) -> None:
    """Keep min-energy's energy tables in the directory ``path`` (created when first written),
    or nowhere on disk with ``None``. A table takes 1-3 s to fly and is the same for every plan
    of the same model, so kept there it is flown once for all processes (Dask workers, the CLI)
    instead of once in each. The default is the CLI's: ``$REGROUP_CACHE_DIR`` (``off``: none),
    else ``regroup/energy-tables`` in the user's cache directory. A table read back is the one
    flown, to the bit, and only ever used for the very model that flew it."""
    if path is None:
        _regroup.set_cache_dir(None)
        return
    if not isinstance(path, (str, bytes, os.PathLike)):
        raise ValueError(f"path must be a directory's path or None, not {path!r}")
    _regroup.set_cache_dir(os.fsdecode(os.fspath(path)))


def cache_dir() -> Optional[str]:
    """The directory min-energy's energy tables are kept in, or ``None`` (:func:`set_cache_dir`)."""
    d = _regroup.cache_dir()
    return None if d is None else str(d)


from ._sweep import sweep  # noqa: E402  (uses the names above)
