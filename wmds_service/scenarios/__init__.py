"""The scenario library: paper maneuvers, SUMO and highway-env traffic, uploaded files.

A scenario is data (STYLE.md): a name resolves to a :class:`ScenarioInfo` and a builder of
its :class:`~wmds_service.reference.ReferenceMotion`.
"""

from __future__ import annotations

from pathlib import Path

from wmds_service.errors import InputError
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import ScenarioError, ScenarioInfo
from wmds_service.scenarios.paper import PAPER_SCENARIOS, build_paper_reference

__all__ = ["ScenarioError", "ScenarioInfo", "build_reference", "get_scenario", "list_scenarios"]


def _traffic() -> dict[str, ScenarioInfo]:
    try:
        from wmds_service.scenarios.traffic import TRAFFIC_SCENARIOS
    except ImportError:
        return {}
    return dict(TRAFFIC_SCENARIOS)


def list_scenarios() -> list[ScenarioInfo]:
    """Every scenario of the library, paper maneuvers first."""
    return [*PAPER_SCENARIOS.values(), *_traffic().values()]


def get_scenario(name: str) -> ScenarioInfo:
    """The scenario called ``name``; an unknown name lists the valid ones."""
    for info in list_scenarios():
        if info.name == name:
            return info
    raise InputError("scenario", f"unknown scenario '{name}'",
                     tuple(s.name for s in list_scenarios()))


def build_reference(name: str, dt_s: float, seed: int = 0) -> ReferenceMotion:
    """Build the reference motion of scenario ``name`` at step ``dt_s``."""
    info = get_scenario(name)
    if info.source == "paper":
        return build_paper_reference(name, dt_s)
    from wmds_service.scenarios.traffic import build_traffic_reference

    return build_traffic_reference(name, dt_s=dt_s, seed=seed)


def load_trajectory(path: Path, dt_s: float) -> ReferenceMotion:
    """An uploaded trajectory file (CSV or MCAP) as a reference motion."""
    from wmds_service.scenarios.traffic import load_trajectory_file

    return load_trajectory_file(path, dt_s=dt_s)
