"""Service settings: environment variables with the ``WMDS_`` prefix, overridden by CLI flags."""

from __future__ import annotations

import ipaddress
import os
from pathlib import Path

from pydantic import Field, SecretStr, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


def _cpu_count() -> int:
    return os.cpu_count() or 1


class Settings(BaseSettings):
    """How ``wmds serve`` runs.

    Every field reads ``WMDS_<FIELD>`` from the environment (``WMDS_API_KEY``,
    ``WMDS_MAX_WORKERS``, ...); keyword arguments (the CLI flags) win over the environment.
    """

    model_config = SettingsConfigDict(env_prefix="WMDS_", extra="ignore", frozen=True)

    host: str = "127.0.0.1"
    port: int = Field(default=8000, ge=0, le=65535)
    data_dir: Path = Path("./wmds-data")
    api_key: SecretStr | None = Field(
        default=None, description="When set, every endpoint but /healthz needs this bearer token."
    )
    insecure: bool = Field(
        default=False, description="Allow a non-loopback bind address without an API key."
    )
    max_workers: int = Field(default_factory=_cpu_count, ge=1, description="Jobs run at once.")
    job_timeout_s: float = Field(default=1800.0, gt=0.0, description="Wall time limit per job.")
    max_queued: int = Field(default=1000, ge=1, description="Queued jobs before 429.")
    max_body_bytes: int = Field(default=64 * 1024, ge=1024, description="Request body limit.")
    max_upload_bytes: int = Field(
        default=64 * 1024 * 1024, ge=1024, description="Size limit of one POST /v1/uploads file."
    )
    max_unzipped_bytes: int = Field(
        default=512 * 1024 * 1024, ge=1024, description="Most bytes a scenario zip unpacks to."
    )
    stream_queue_size: int = Field(
        default=1024, ge=1, description="Frames buffered per stream subscriber."
    )
    sample_every: int = Field(default=20, ge=1, description="Simulation steps per frame.")
    dask_scheduler: str | None = Field(
        default=None, description="tcp://HOST:PORT: run jobs on this Dask cluster."
    )
    dask_callback_url: str | None = Field(
        default=None,
        description="http://HOST:PORT at which the Dask workers reach this API "
        "(default: http://<host>:<port>, 127.0.0.1 for a wildcard bind).",
    )
    foxglove_port: int | None = Field(
        default=None,
        ge=0,
        le=65535,
        description="Serve running jobs' channels over the Foxglove WebSocket protocol on this "
        "port (same host and API key as the HTTP API); off when unset.",
    )
    log_level: str = "info"

    @field_validator("api_key", mode="before")
    @classmethod
    def _empty_key_is_none(cls, value: object) -> object:
        return None if value == "" else value

    @field_validator("dask_scheduler", "dask_callback_url", mode="before")
    @classmethod
    def _empty_is_none(cls, value: object) -> object:
        return None if value == "" else value

    @field_validator("dask_scheduler")
    @classmethod
    def _scheduler_address(cls, value: str | None) -> str | None:
        if value is not None and not value.startswith(("tcp://", "tls://")):
            raise ValueError(f"expected tcp://HOST:PORT or tls://HOST:PORT, got {value!r}")
        return value

    @property
    def callback_url(self) -> str:
        """Where Dask workers reach this API."""
        if self.dask_callback_url:
            return self.dask_callback_url
        host = self.host
        if host in ("0.0.0.0", "::", "[::]", ""):
            host = "127.0.0.1"
        elif ":" in host and not host.startswith("["):
            host = f"[{host}]"
        return f"http://{host}:{self.port}"

    @property
    def auth_enabled(self) -> bool:
        """Whether requests must carry the API key."""
        return self.api_key is not None


def is_loopback(host: str) -> bool:
    """Whether ``host`` (an address or ``localhost``) only listens on the loopback interface."""
    if host.lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False
