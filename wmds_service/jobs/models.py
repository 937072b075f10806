"""Plain values of the job service: job status, job spec, job record, artifact record."""

from __future__ import annotations

import enum
import hashlib
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime


class JobStatus(enum.StrEnum):
    """Life cycle ``queued -> running -> succeeded | failed | cancelled``."""

    QUEUED = "queued"
    RUNNING = "running"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    CANCELLED = "cancelled"

    @property
    def is_terminal(self) -> bool:
        """True for ``succeeded``, ``failed`` and ``cancelled``."""
        return self in TERMINAL_STATUSES


TERMINAL_STATUSES: frozenset[JobStatus] = frozenset(
    {JobStatus.SUCCEEDED, JobStatus.FAILED, JobStatus.CANCELLED}
)

# Every legal transition; the store refuses all others.
TRANSITIONS: frozenset[tuple[JobStatus, JobStatus]] = frozenset(
    {
        (JobStatus.QUEUED, JobStatus.RUNNING),
        (JobStatus.QUEUED, JobStatus.CANCELLED),
        (JobStatus.QUEUED, JobStatus.FAILED),
        (JobStatus.RUNNING, JobStatus.SUCCEEDED),
        (JobStatus.RUNNING, JobStatus.FAILED),
        (JobStatus.RUNNING, JobStatus.CANCELLED),
    }
)


def _param(value: object) -> float | str:
    """A parameter value as stored: a string (``tire.file``) as it is, anything else a float."""
    return value if isinstance(value, str) else float(value)  # type: ignore[arg-type]


@dataclass(frozen=True, slots=True, kw_only=True)
class JobSpec:
    """What to run: the arguments of :func:`wmds_service.runner.run_to_directory`.

    Parameters
    ----------
    scenario : str
        Scenario name (``horizontal8``, ``standstill``, ...).
    setup : str
        Control setup (``kinOLC``, ``dynOLC``, ``kinCLC``, ``dynCLC``).
    duration_s : float or None
        Simulated duration in s; None runs the scenario's own duration.
    params : mapping of str to float or str
        Dotted parameter keys to values (``tire.cornering_stiffness_scale``; a string for
        ``tire.file``: a shipped tire name, or a server-side file set from an upload).
    upload : mapping, optional
        What to run instead of a library scenario (:mod:`wmds_service.uploads`):
        ``{"kind": "trajectory", "id": ID}``, ``{"kind": "sumo", "id": ID, "config":
        "run.sumocfg", "ego": "veh12", "begin_s": s | None, "end_s": s | None}`` or
        ``{"kind": "maneuvers", "id": ID, "config": "run.sumocfg"}`` (the mining as a job).
        ``scenario`` then only names the job (``upload:<kind>:<id>``).
    plots : bool
        Also draw the PNG plots (error CDF, time series, hall floor, perception; ~0.7 s of
        CPU per job, more than a short job's simulation and MCAP together). Off by default:
        a service job's results are ``metrics.json`` and ``run.mcap``.
    """

    scenario: str
    setup: str
    duration_s: float | None = None
    params: Mapping[str, float | str] = field(default_factory=dict)
    upload: Mapping[str, object] | None = None
    plots: bool = False

    def to_dict(self) -> dict[str, object]:
        """The spec as plain JSON-able values, parameter keys sorted (``upload`` only when
        set and ``plots`` only when true, so that the fingerprints of library jobs are
        unchanged)."""
        out: dict[str, object] = {
            "scenario": self.scenario,
            "setup": self.setup,
            "duration_s": None if self.duration_s is None else float(self.duration_s),
            "params": {key: _param(self.params[key]) for key in sorted(self.params)},
        }
        if self.upload is not None:
            out["upload"] = {key: self.upload[key] for key in sorted(self.upload)}
        if self.plots:
            out["plots"] = True
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, object]) -> JobSpec:
        """Inverse of :meth:`to_dict`."""
        duration = data.get("duration_s")
        params = data.get("params") or {}
        assert isinstance(params, Mapping)
        return cls(
            scenario=str(data["scenario"]),
            setup=str(data["setup"]),
            duration_s=None if duration is None else float(duration),  # type: ignore[arg-type]
            params={str(k): _param(v) for k, v in params.items()},  # type: ignore[arg-type]
            upload=dict(upload) if isinstance(upload := data.get("upload"), Mapping) else None,
            plots=data.get("plots") is True,
        )

    def fingerprint(self) -> str:
        """sha256 of the canonical JSON of the spec: equal specs, equal fingerprints."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True, slots=True, kw_only=True)
class ArtifactInfo:
    """One file a finished job produced.

    Parameters
    ----------
    name : str
        Path relative to the job's artifact folder, ``/``-separated (``run.mcap``).
    size_bytes : int
        File size.
    sha256 : str
        Hex digest of the content.
    """

    name: str
    size_bytes: int
    sha256: str


@dataclass(frozen=True, slots=True, kw_only=True)
class Job:
    """A job as the store holds it.

    ``summary`` holds the headline metrics of a succeeded job (plain floats), ``error`` the
    message of a failed one.
    """

    id: str
    status: JobStatus
    spec: JobSpec
    created_at: datetime
    started_at: datetime | None = None
    finished_at: datetime | None = None
    error: str | None = None
    summary: Mapping[str, float] | None = None
    pid: int | None = None


