"""What every scenario source declares: the scenario record, the source interface, errors.

A *source* is one kind of scenario (:data:`SOURCES`): the paper's analytic maneuvers,
SUMO and highway-env traffic, uploaded trajectory files. Each is an object with the
:class:`ScenarioSource` interface; :mod:`.registry` maps a scenario name (or a file spec)
to its source. The traffic kinds also describe their simulator with a
:class:`TrafficSimulator`, which :mod:`.traffic` wraps with the reference cache.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from wmds_service.errors import ScenarioError
from wmds_service.processes.launcher import ChildFailed, run_target
from wmds_service.reference import ReferenceMotion

SOURCES: tuple[str, ...] = ("paper", "sumo", "highway-env", "file", "sumocfg")
#: Wall-clock limit of one traffic simulation in its child process (s).
SIMULATION_TIMEOUT_S = 600.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ScenarioInfo:
    """A scenario in the library.

    ``cueing_on_by_default`` is False for the paper maneuvers (paper §4: tilt coordination
    and washout off so the reference is the vehicle's own ax, ay, yaw acceleration) and True
    for traffic scenarios.
    """

    name: str
    source: str
    description: str
    duration_s: float
    cueing_on_by_default: bool


class ScenarioSource(Protocol):
    """One kind of scenario.

    ``kind`` is one of :data:`SOURCES`; ``scenarios`` maps the names this source offers to
    their records (empty for the file source, whose scenarios are files);
    ``reference(key, dt_s, seed)`` builds the reference motion of a scenario name (or, for
    the file source, a file path) at sample time ``dt_s`` (s) with random ``seed``.
    """

    @property
    def kind(self) -> str: ...

    @property
    def scenarios(self) -> Mapping[str, ScenarioInfo]: ...

    def reference(self, key: str, dt_s: float, seed: int = 0) -> ReferenceMotion: ...


Record = dict[str, np.ndarray]


@dataclass(frozen=True, slots=True, kw_only=True)
class TrafficSimulator:
    """A traffic simulator as the reference pipeline sees it.

    Attributes
    ----------
    kind : str
        Source kind (``"sumo"``, ``"highway-env"``).
    scenarios : mapping of str to ScenarioInfo
        The scenarios it offers.
    simulate : callable
        ``simulate(name, seed, cache_root) -> record``: runs the simulation (in a child
        process) and returns the ego record; ``cache_root`` holds build products.
    reference_from_record : callable
        ``(name, record, dt_s) -> ReferenceMotion``.
    input_digest : callable
        ``name -> str``: what the simulation depends on besides the code (input files,
        simulator versions), for the reference cache key.
    """

    kind: str
    scenarios: Mapping[str, ScenarioInfo]
    simulate: Callable[[str, int, Path], Record]
    reference_from_record: Callable[[str, Record, float], ReferenceMotion]
    input_digest: Callable[[str], str]


def simulate_in_child(label: str, name: str, target: str, kwargs: Mapping[str, Any], *,
                      timeout_s: float = SIMULATION_TIMEOUT_S) -> Record:
    """Run the recording function ``target`` (``"module:function"``) of scenario ``name`` in
    a child process (:func:`wmds_service.processes.run_target`).

    Raises
    ------
    ScenarioError
        ``"scenario '<name>': <label> failed: <the simulator's message>"``, or the child's
        exit status and the end of its stderr if it died, or the time limit.
    """
    try:
        return run_target(target, kwargs, timeout_s=timeout_s)
    except ChildFailed as exc:
        if exc.reason == "raised":
            msg = f"{label} failed: {exc.detail}"
        elif exc.reason == "exited":
            msg = f"{label} worker process exited with status {exc.returncode}: {exc.detail}"
        else:
            msg = f"{label} simulation did not finish within {timeout_s:.0f} s"
        raise ScenarioError(f"scenario '{name}': {msg}") from exc
