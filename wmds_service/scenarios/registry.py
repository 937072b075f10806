"""The one place that maps a scenario name, or a file spec, to its source.

Sources, in listing order (:data:`SOURCES`): ``paper`` (:mod:`.paper`), ``sumo`` and
``highway-env`` (:mod:`.traffic`, simulated by :mod:`.sumo_source` and
:mod:`.highway_source`), ``file`` (:mod:`.trajectory_file`), ``sumocfg`` (a user's SUMO
configuration, :mod:`.sumocfg_source`).

A *spec* is either the name of a library scenario (``horizontal8``, ``sumo-right-turn``)
or ``file:<path>`` for a trajectory file, or ``sumocfg:<path>?ego=<id>[&begin=..&end=..]``
for one vehicle of a SUMO configuration. File specs are accepted only where the caller
says so (``allow_files=True``: the CLI's ``--trajectory``), never for a name that came from
a job request, so a service client cannot make the server read its files.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from wmds_service.errors import InputError
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import ScenarioInfo, ScenarioSource
from wmds_service.scenarios.paper import PAPER_SOURCE
from wmds_service.scenarios.sumocfg_source import SUMOCFG_PREFIX, SUMOCFG_SOURCE
from wmds_service.scenarios.traffic import TRAFFIC_SOURCES
from wmds_service.scenarios.trajectory_file import FILE_PREFIX, FILE_SOURCE

__all__ = ["SOURCES", "Resolved", "build_reference", "file_spec", "get_scenario",
           "get_source", "list_scenarios", "resolve"]

#: Every scenario source by kind, in listing order.
_ALL: tuple[ScenarioSource, ...] = (PAPER_SOURCE, *TRAFFIC_SOURCES.values(), FILE_SOURCE,
                                        SUMOCFG_SOURCE)
SOURCES: Mapping[str, ScenarioSource] = {s.kind: s for s in _ALL}
_BY_NAME: dict[str, ScenarioSource] = {}
for _source in SOURCES.values():
    for _name in _source.scenarios:
        if _name in _BY_NAME:
            raise RuntimeError(f"scenario '{_name}' is offered by both the "
                               f"{_BY_NAME[_name].kind} and the {_source.kind} source")
        _BY_NAME[_name] = _source


@dataclass(frozen=True, slots=True)
class Resolved:
    """A spec resolved: the source and its key (the scenario name, or the file path)."""

    source: ScenarioSource
    key: str

    def reference(self, dt_s: float, seed: int = 0) -> ReferenceMotion:
        """Build the reference motion at sample time ``dt_s`` (s)."""
        return self.source.reference(self.key, dt_s, seed)


def list_scenarios() -> list[ScenarioInfo]:
    """Every named scenario of the library, paper maneuvers first."""
    return [info for source in SOURCES.values() for info in source.scenarios.values()]


def _names() -> tuple[str, ...]:
    return tuple(_BY_NAME)


def get_source(kind: str) -> ScenarioSource:
    """The source of kind ``kind``; an unknown kind lists the valid ones."""
    try:
        return SOURCES[kind]
    except KeyError:
        raise InputError("source", f"unknown scenario source '{kind}'", tuple(SOURCES)) from None


def get_scenario(name: str) -> ScenarioInfo:
    """The library scenario called ``name``; an unknown name lists the valid ones.

    Raises
    ------
    InputError
        Field ``scenario``, with every valid name as the choices.
    """
    source = _BY_NAME.get(name)
    if source is None:
        raise InputError("scenario", f"unknown scenario '{name}'", _names())
    return source.scenarios[name]


def file_spec(path: Path | str) -> str:
    """The spec of a trajectory file (``file:<path>``)."""
    return f"{FILE_PREFIX}{path}"


def resolve(spec: str, *, allow_files: bool = False) -> Resolved:
    """The source and key of ``spec`` (a scenario name, or ``file:<path>``).

    Raises
    ------
    InputError
        Field ``scenario``: an unknown name (choices: every valid name), a file spec where
        ``allow_files`` is False, or a file spec without a path.
    """
    source = _BY_NAME.get(spec)
    if source is not None:
        return Resolved(source, spec)
    if isinstance(spec, str) and spec.startswith(FILE_PREFIX):
        if not allow_files:
            raise InputError("scenario", f"'{spec}': trajectory files are not accepted "
                             "here, only library scenarios", _names())
        path = spec[len(FILE_PREFIX):]
        if not path:
            raise InputError("scenario", f"'{spec}': the file spec names no file "
                             f"(expected '{FILE_PREFIX}<path>')")
        return Resolved(FILE_SOURCE, path)
    if isinstance(spec, str) and spec.startswith(SUMOCFG_PREFIX):
        if not allow_files:
            raise InputError("scenario", f"'{spec}': SUMO configurations are not accepted "
                             "here, only library scenarios", _names())
        return Resolved(SUMOCFG_SOURCE, spec[len(SUMOCFG_PREFIX):])
    raise InputError("scenario", f"unknown scenario '{spec}'", _names())


def build_reference(spec: str, dt_s: float, seed: int = 0, *,
                    allow_files: bool = False) -> ReferenceMotion:
    """The reference motion of ``spec`` (see :func:`resolve`) at sample time ``dt_s`` (s)."""
    return resolve(spec, allow_files=allow_files).reference(dt_s, seed)
