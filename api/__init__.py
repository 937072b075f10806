"""HTTP/WebSocket service of the WMDS toolchain: ``create_app(settings)`` and ``serve``.

``create_app`` and ``Settings`` are resolved on first use (PEP 562), so the console script's
other commands (``api.cli``) do not import FastAPI and the job service.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from api.app import create_app
    from api.settings import Settings

__all__ = ["Settings", "create_app"]


def __getattr__(name: str) -> Any:
    if name == "create_app":
        from api.app import create_app

        return create_app
    if name == "Settings":
        from api.settings import Settings

        return Settings
    raise AttributeError(f"module 'api' has no attribute {name!r}")
