"""``wmds serve``: run the app under uvicorn."""

from __future__ import annotations

import logging
import re
from pathlib import Path

import uvicorn

from api.app import create_app
from api.settings import Settings, is_loopback

_TOKEN = re.compile(r"(token=)[^&\s\"']*")


class RedactTokens(logging.Filter):
    """Hide ``?token=`` values: uvicorn logs WebSocket paths with their query string."""

    def filter(self, record: logging.LogRecord) -> bool:
        if isinstance(record.msg, str):
            record.msg = _TOKEN.sub(r"\1***", record.msg)
        if isinstance(record.args, tuple):
            record.args = tuple(
                _TOKEN.sub(r"\1***", a) if isinstance(a, str) else a for a in record.args
            )
        return True


class UnsafeBindError(ValueError):
    """Refusing to listen on a non-loopback address without an API key."""


def check_bind(settings: Settings) -> None:
    """Raise :class:`UnsafeBindError` for a public bind without a key or ``--insecure``."""
    if not is_loopback(settings.host) and not settings.auth_enabled and not settings.insecure:
        raise UnsafeBindError(
            f"refusing to listen on {settings.host} without an API key: set WMDS_API_KEY "
            "or pass --insecure"
        )


def build_settings(
    host: str | None = None,
    port: int | None = None,
    data_dir: Path | str | None = None,
    insecure: bool | None = None,
    **overrides: object,
) -> Settings:
    """Settings from the environment, with the given (non-None) values on top."""
    given = {"host": host, "port": port, "data_dir": data_dir, "insecure": insecure, **overrides}
    return Settings(**{k: v for k, v in given.items() if v is not None})  # type: ignore[arg-type]


def serve(
    host: str | None = None,
    port: int | None = None,
    data_dir: Path | str | None = None,
    insecure: bool | None = None,
    **overrides: object,
) -> None:
    """Serve the API until interrupted (SIGINT/SIGTERM: workers are killed, jobs fail).

    Parameters
    ----------
    host, port : optional
        Bind address; defaults ``127.0.0.1:8000`` (or ``WMDS_HOST``, ``WMDS_PORT``).
    data_dir : path, optional
        Job store and artifacts; default ``./wmds-data`` (``WMDS_DATA_DIR``).
    insecure : bool, optional
        Allow a non-loopback address without ``WMDS_API_KEY``.
    **overrides
        Other :class:`Settings` fields (``max_workers``, ``job_timeout_s``, ...).

    Raises
    ------
    UnsafeBindError
        Non-loopback ``host`` without an API key and without ``insecure``.
    """
    settings = build_settings(host, port, data_dir, insecure, **overrides)
    check_bind(settings)
    config = uvicorn.Config(
        create_app(settings),
        host=settings.host,
        port=settings.port,
        log_level=settings.log_level,
        ws_max_size=64 * 1024,
        timeout_graceful_shutdown=10,
        server_header=False,
    )
    # after uvicorn configured its loggers
    for name in ("uvicorn.error", "uvicorn.access"):
        logging.getLogger(name).addFilter(RedactTokens())
    uvicorn.Server(config).run()
