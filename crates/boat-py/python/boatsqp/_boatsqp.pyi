"""Type stubs of the compiled module (checked with ``python -m mypy.stubtest boatsqp._boatsqp``)."""

from __future__ import annotations

import os
from typing import Any, ClassVar, Iterable, Optional, Tuple, Union, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = [
    "__version__",
    "ScenarioError",
    "SolverError",
    "Scenario",
    "Result",
    "solve",
    "solve_many",
    "dynamics",
    "jacobians",
    "simulate",
    "current_at",
]
__version__: str

_Array = NDArray[np.float64]
_Path = Union[str, "os.PathLike[str]"]

class ScenarioError(ValueError):
    """A scenario, boat, current, setting or argument is invalid."""

    field: Optional[str]
    value: Optional[str]

class SolverError(RuntimeError):
    """A failure inside the planner that no input should cause."""

@final
class Scenario:
    """One planning problem in the scenario format of SCENARIO.md."""

    @classmethod
    def from_file(cls, path: _Path) -> Scenario: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Scenario: ...
    @classmethod
    def from_json(cls, text: str) -> Scenario: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_json(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def boat(self) -> dict[str, float]: ...
    @property
    def hull(self) -> Optional[dict[str, Any]]: ...
    @property
    def current(self) -> dict[str, Any]: ...
    @property
    def start(self) -> _Array: ...
    @property
    def goal(self) -> list[Optional[float]]: ...
    @property
    def goal_tolerance(self) -> _Array: ...
    @property
    def horizon(self) -> dict[str, Any]: ...
    @property
    def steps(self) -> int: ...
    @property
    def dt(self) -> float: ...
    @property
    def limits(self) -> dict[str, float]: ...
    @property
    def start_inputs(self) -> Optional[list[float]]: ...
    @property
    def obstacles(self) -> list[dict[str, Any]]: ...
    @property
    def clearance(self) -> float: ...
    @property
    def costs(self) -> dict[str, float]: ...
    @property
    def solver(self) -> dict[str, Any]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> Tuple[Any, Tuple[str]]: ...

@final
class Result:
    """What ``solve`` returns: trajectory, residuals, history and diagnosis."""

    @classmethod
    def from_json(cls, text: str) -> Result: ...
    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Result: ...
    def to_dict(self) -> dict[str, Any]: ...
    def to_json(self) -> str: ...
    def relaxed_scenario(self, scenario: Union[Scenario, dict[str, Any], _Path]) -> Scenario: ...
    @property
    def name(self) -> str: ...
    @property
    def success(self) -> bool: ...
    @property
    def status(self) -> str: ...
    @property
    def message(self) -> str: ...
    @property
    def dt(self) -> float: ...
    @property
    def duration(self) -> float: ...
    @property
    def times(self) -> _Array: ...
    @property
    def states(self) -> _Array: ...
    @property
    def inputs(self) -> _Array: ...
    @property
    def iterations(self) -> int: ...
    @property
    def solve_time(self) -> float: ...
    @property
    def cost(self) -> float: ...
    @property
    def max_defect(self) -> float: ...
    @property
    def min_clearance(self) -> Optional[float]: ...
    @property
    def min_swept_clearance(self) -> Optional[float]: ...
    @property
    def history(self) -> list[dict[str, Any]]: ...
    @property
    def diagnosis(self) -> list[dict[str, Any]]: ...
    def __eq__(self, value: object, /) -> bool: ...
    def __ne__(self, value: object, /) -> bool: ...
    __hash__: ClassVar[None]  # type: ignore[assignment]
    def __reduce__(self) -> Tuple[Any, Tuple[str]]: ...

def solve(
    scenario: Union[Scenario, dict[str, Any], _Path],
    *,
    initial_guess: Union[str, Tuple[ArrayLike, ArrayLike], Result, None] = None,
    **settings: Any,
) -> Result: ...
def solve_many(
    scenarios: Iterable[Union[Scenario, dict[str, Any], _Path]],
    threads: Optional[int] = None,
    **settings: Any,
) -> list[Result]: ...
def dynamics(
    state: ArrayLike,
    control: ArrayLike,
    boat: Optional[dict[str, Any]] = None,
    current: Optional[dict[str, Any]] = None,
    t: float = 0.0,
) -> _Array: ...
def jacobians(
    state: ArrayLike,
    control: ArrayLike,
    boat: Optional[dict[str, Any]] = None,
    current: Optional[dict[str, Any]] = None,
    t: float = 0.0,
) -> Tuple[_Array, _Array]: ...
def simulate(
    start: ArrayLike,
    inputs: ArrayLike,
    dt: float,
    boat: Optional[dict[str, Any]] = None,
    current: Optional[dict[str, Any]] = None,
    method: str = "rk4",
    *,
    substeps: Optional[int] = None,
    rtol: Optional[float] = None,
    atol: Optional[float] = None,
) -> Tuple[_Array, _Array]: ...
def current_at(
    current: Optional[dict[str, Any]],
    x: ArrayLike,
    y: ArrayLike,
    t: float = 0.0,
) -> Tuple[_Array, _Array]: ...
def _panic(message: str, guard: str = "solve", threads: Optional[int] = None) -> None: ...
def _campaign(
    controller: str,
    runs: int,
    noise: Optional[dict[str, Any]],
    seed: int,
    replan_every: float,
    arrival: Optional[list[float]],
    substeps: int,
    margin: float,
    aim: Optional[list[float]],
    keep_paths: bool,
) -> str: ...
def _monte_carlo_plan(scenario: Union[Scenario, dict[str, Any], str, os.PathLike[str]], campaign: str) -> Result: ...
def _monte_carlo_runs(
    scenario: Union[Scenario, dict[str, Any], str, os.PathLike[str]],
    plan: Result,
    campaign: str,
    runs: list[int],
    threads: Optional[int] = None,
) -> str: ...
def _monte_carlo_summary(outcomes: str) -> str: ...
