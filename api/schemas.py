"""Request and response bodies. Requests are strict: unknown fields, wrong types, NaN and
infinities are rejected; each schema converts to or from a ``wmds_service`` value."""

from __future__ import annotations

from collections.abc import Mapping
from datetime import datetime
from typing import Annotated, Any

from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    JsonValue,
    ModelWrapValidatorHandler,
    PrivateAttr,
    StringConstraints,
    model_validator,
)

from wmds_service.jobs import ArtifactInfo, Job, JobSpec, JobStatus
from wmds_service.scenarios.base import ScenarioInfo

MAX_DURATION_S = 3600.0
MAX_PARAMS = 64
TIRE_FILE_KEY = "tire.file"  # the parameter that takes a string

ParamKey = Annotated[
    str,
    StringConstraints(
        pattern=r"^[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)+$", max_length=128
    ),
]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False, frozen=True)


UploadId = Annotated[str, StringConstraints(pattern=r"^[0-9a-f]{64}$")]
SimTime = Annotated[float, Field(ge=0.0, le=86400.0)]


class TrajectoryRef(_Strict):
    """An uploaded trajectory (``POST /v1/uploads`` of a CSV or MCAP file)."""

    upload: UploadId


class SumoRef(_Strict):
    """One vehicle of an uploaded SUMO scenario zip as the ego."""

    upload: UploadId
    config: str = Field(min_length=1, max_length=255, description="A .sumocfg of the zip.")
    ego: str = Field(min_length=1, max_length=200, description="The ego's vehicle id.")
    begin_s: SimTime | None = Field(default=None, description="Window start (sim. time, s).")
    end_s: SimTime | None = Field(default=None, description="Window end (sim. time, s).")


class TireRef(_Strict):
    """An uploaded ``.tir`` file; sets the job's ``tire.file`` parameter (issue #17)."""

    upload: UploadId


class JobRequest(_Strict):
    """``POST /v1/jobs`` body: exactly one of ``scenario`` (a library name), ``trajectory``
    or ``sumo`` (an upload)."""

    scenario: str | None = Field(default=None, min_length=1, max_length=100,
                                 description="Scenario name.")
    trajectory: TrajectoryRef | None = None
    sumo: SumoRef | None = None
    tire: TireRef | None = None
    setup: str = Field(min_length=1, max_length=32, description="Control setup.")
    duration_s: float | None = Field(
        default=None,
        gt=0.0,
        le=MAX_DURATION_S,
        description="Simulated duration in s; null runs the scenario's own duration.",
    )
    plots: bool = Field(
        default=False,
        description="Also draw the PNG plots (error_cdf, timeseries, workspace, perception; "
        "~0.7 s of CPU per job). Off by default: the results are metrics.json and run.mcap.",
    )
    params: dict[ParamKey, float] = Field(
        default_factory=dict,
        max_length=MAX_PARAMS,
        description="Parameter overrides by dotted key (tire.cornering_stiffness_scale); "
        "The one string value: tire.file, the name of a shipped tire file, never a path "
        "(another name is a 422 listing the shipped ones; an uploaded tire is `tire`).",
        json_schema_extra={"additionalProperties": False},
    )

    _tire_file: str | None = PrivateAttr(default=None)

    @model_validator(mode="wrap")
    @classmethod
    def _string_tire_file(cls, data: Any, handler: ModelWrapValidatorHandler[JobRequest]
                          ) -> JobRequest:
        # params are numbers, except a string tire.file (checked against the shipped tires
        # by the service: 422 with the choices); every other string stays a float_type error
        tire_file = None
        if isinstance(data, dict) and isinstance(data.get("params"), dict):
            value = data["params"].get(TIRE_FILE_KEY)
            if isinstance(value, str):
                tire_file = value
                data = {**data, "params": {k: v for k, v in data["params"].items()
                                           if k != TIRE_FILE_KEY}}
        model = handler(data)
        model._tire_file = tire_file
        return model

    @model_validator(mode="after")
    def _one_source(self) -> JobRequest:
        given = [k for k in ("scenario", "trajectory", "sumo") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of scenario, trajectory, sumo (got "
                             f"{', '.join(given) or 'none'})")
        return self

    def to_spec(self) -> JobSpec:
        """The domain value."""
        upload: dict[str, object] | None = None
        scenario = self.scenario or ""
        if self.trajectory is not None:
            upload = {"kind": "trajectory", "id": self.trajectory.upload}
            scenario = f"upload:trajectory:{self.trajectory.upload}"
        elif self.sumo is not None:
            upload = {"kind": "sumo", "id": self.sumo.upload, "config": self.sumo.config,
                      "ego": self.sumo.ego, "begin_s": self.sumo.begin_s,
                      "end_s": self.sumo.end_s}
            scenario = f"upload:sumo:{self.sumo.upload}"
        if self.tire is not None:
            upload = {**(upload or {}), "tire": self.tire.upload}
        params: dict[str, float | str] = dict(self.params)
        if self._tire_file is not None:
            params[TIRE_FILE_KEY] = self._tire_file
        return JobSpec(
            scenario=scenario,
            setup=self.setup,
            duration_s=self.duration_s,
            params=params,
            upload=upload,
            plots=self.plots,
        )


class JobSpecOut(BaseModel):
    """What a job runs."""

    scenario: str
    setup: str
    duration_s: float | None
    params: dict[str, float | str]
    upload: dict[str, JsonValue] | None = None
    plots: bool = False


class JobOut(BaseModel):
    """A job. ``metrics`` holds the headline metrics once it succeeded, ``error`` the message
    of a failed job."""

    id: str
    status: JobStatus
    created_at: datetime
    started_at: datetime | None
    finished_at: datetime | None
    spec: JobSpecOut
    error: str | None
    metrics: dict[str, float] | None

    @classmethod
    def from_job(cls, job: Job) -> JobOut:
        """Map a store record."""
        return cls(
            id=job.id,
            status=job.status,
            created_at=job.created_at,
            started_at=job.started_at,
            finished_at=job.finished_at,
            spec=JobSpecOut(
                scenario=job.spec.scenario,
                setup=job.spec.setup,
                duration_s=job.spec.duration_s,
                params=dict(job.spec.params),
                upload=None if job.spec.upload is None else dict(job.spec.upload),  # type: ignore[arg-type]
                plots=job.spec.plots,
            ),
            error=job.error,
            metrics=None if job.summary is None else dict(job.summary),
        )


class JobPage(BaseModel):
    """One page of jobs, newest first; pass ``next_cursor`` as ``cursor`` for the next."""

    items: list[JobOut]
    next_cursor: str | None


class ArtifactOut(BaseModel):
    """One file of a finished job."""

    name: str
    size_bytes: int
    sha256: str

    @classmethod
    def from_info(cls, info: ArtifactInfo) -> ArtifactOut:
        """Map a store record."""
        return cls(name=info.name, size_bytes=info.size_bytes, sha256=info.sha256)


class ArtifactList(BaseModel):
    """A job's artifacts (empty until it succeeded)."""

    job_id: str
    artifacts: list[ArtifactOut]


class ScenarioOut(BaseModel):
    """A scenario in the library."""

    name: str
    source: str
    description: str
    duration_s: float
    cueing_on_by_default: bool

    @classmethod
    def from_info(cls, info: ScenarioInfo) -> ScenarioOut:
        """Map a scenario record."""
        return cls(
            name=info.name,
            source=info.source,
            description=info.description,
            duration_s=info.duration_s,
            cueing_on_by_default=info.cueing_on_by_default,
        )


class SetupOut(BaseModel):
    """A control setup (paper §3.4)."""

    name: str


class Health(BaseModel):
    """``GET /healthz``."""

    status: str
    version: str
    running: int
    max_workers: int
    queued: int
    auth_required: bool = Field(
        default=False,
        description="Whether the other endpoints need the API key (the dashboard asks for it).",
    )

    @classmethod
    def from_counts(
        cls, version: str, counts: Mapping[str, int], auth_required: bool = False
    ) -> Health:
        """Map the service's counters."""
        return cls(status="ok", version=version, auth_required=auth_required, **counts)


class ErrorDetail(BaseModel):
    """One thing wrong with a request."""

    loc: list[str | int]
    field: str
    msg: str
    type: str
    choices: list[str] | None = None


class ValidationErrorResponse(BaseModel):
    """422 body."""

    detail: list[ErrorDetail]


class ErrorResponse(BaseModel):
    """Body of 401, 404, 409, 413 and 429 responses."""

    detail: str
    status: str | None = None
    job_id: str | None = None
