"""What every scenario source declares about a scenario."""

from __future__ import annotations

from dataclasses import dataclass

SOURCES: tuple[str, ...] = ("paper", "sumo", "highway-env", "file")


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


class ScenarioError(ValueError):
    """A scenario could not be found or built (message names the scenario and the cause)."""
