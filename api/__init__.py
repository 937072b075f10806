"""HTTP/WebSocket service of the WMDS toolchain: ``create_app(settings)`` and ``serve``."""

from api.app import create_app
from api.settings import Settings

__all__ = ["Settings", "create_app"]
