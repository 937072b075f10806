"""The scenario library: paper maneuvers, SUMO and highway-env traffic, uploaded files.

A scenario is data (STYLE.md): a name resolves (:mod:`.registry`) to its source and a
:class:`ScenarioInfo`, and the source builds its
:class:`~wmds_service.reference.ReferenceMotion`.
"""

from __future__ import annotations

from pathlib import Path

from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import ScenarioError, ScenarioInfo
from wmds_service.scenarios.registry import (
    SOURCES,
    build_reference,
    file_spec,
    get_scenario,
    list_scenarios,
    resolve,
)

__all__ = ["SOURCES", "ScenarioError", "ScenarioInfo", "build_reference", "file_spec",
           "get_scenario", "list_scenarios", "load_trajectory", "resolve"]


def load_trajectory(path: Path, dt_s: float) -> ReferenceMotion:
    """An uploaded trajectory file (CSV or MCAP) as a reference motion."""
    return build_reference(file_spec(path), dt_s, allow_files=True)
