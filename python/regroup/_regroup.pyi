"""Type stubs of the native module (python/src/lib.rs). Use the public API in regroup/__init__.py;
these are its building blocks. Indices 0-based; metres, seconds, joules."""
from typing import List, Optional, Tuple

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IndexArray = npt.NDArray[np.int64]

class _Scenario:
    name: str
    slots: FloatArray  # (m, 3)
    positions: FloatArray  # (m, 3)
    failed: IndexArray
    survivors: IndexArray
    drone_radius: float
    events: List[Tuple[float, List[int]]]
    def to_toml(self) -> str: ...

class _Plan:
    drones: IndexArray
    slots: IndexArray
    planner: str
    valid: bool
    problems: List[str]
    certified: bool
    total_distance: float
    max_distance: float
    sum_squared_distance: float
    planning_time_s: float
    repair: Optional[str]
    repair_kind: Optional[str]
    def to_json(self) -> str: ...

class _Flight:
    times: FloatArray  # (T,)
    drones: IndexArray
    positions: FloatArray  # (T, n, 3)
    velocities: FloatArray  # (T, n, 3)
    samples_flown: IndexArray
    settled: bool
    phases: int
    plan_times: FloatArray  # (phases,)
    collision: Optional[Tuple[int, int, float, float]]
    unreached_events: List[Tuple[float, List[int]]]
    def metrics_json(self) -> str: ...
    def plans(self) -> List[_Plan]: ...

def scenario_from_text(text: str, format: str, origin: str) -> _Scenario: ...
def load(name_or_path: str) -> _Scenario: ...
def builtin_names() -> List[str]: ...
def generate(shape: str, n: int, spacing: float, fail_fraction: float, seed: int,
             failure: str, name: Optional[str]) -> _Scenario: ...
def random_trial(seed: int) -> _Scenario: ...
def set_cache_dir(dir: Optional[str]) -> None: ...
def cache_dir() -> Optional[str]: ...
def plan(scenario: _Scenario, planner: str, fill: str, safe: bool, lambda_: Optional[float],
         los_clearance: Optional[float], budget: Optional[int], reference: str = ...,
         max_speed: float = ...) -> _Plan: ...
def place(scenario: _Scenario, planner: str, fill: str, placement: str, scale_low: float,
          scale_high: float) -> Tuple[_Scenario, str]: ...
def assign(starts: FloatArray, targets: FloatArray, cost: str) -> Tuple[IndexArray, IndexArray]: ...
def linear_sum_assignment(cost: FloatArray, maximize: bool) -> Tuple[IndexArray, IndexArray]: ...
def simulate(scenario: _Scenario, plan: Optional[_Plan], planner: str, fill: str, safe: bool,
             reference: str, max_speed: float, sample_rate: float, dt: float,
             time_limit: float, pairs_within: Optional[float]) -> _Flight: ...
