"""The dashboard at ``/``: the page, its own static files, and the plotting library.

The page's files are package data of :mod:`api.dashboard`. The plotting library is the
``plotly.min.js`` bundle that the ``plotly`` PyPI package ships (``plotly/package_data``), served
from the installed package at run time, so no copy of it lives in this repository. The page
holds no data: it loads without the API key and asks for the key when the API answers 401.
"""

from __future__ import annotations

import importlib.util
from functools import cache
from importlib import resources
from pathlib import Path

from fastapi import APIRouter, HTTPException
from fastapi.responses import FileResponse, HTMLResponse

router = APIRouter(include_in_schema=False)

STATIC_FILES = {
    "dashboard.js": "text/javascript; charset=utf-8",
    "dashboard.css": "text/css; charset=utf-8",
}
PLOTLY_BUNDLE = "plotly.min.js"
# the page and its scripts may come only from this server: no CDN, no inline script
CSP = (
    "default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; "
    "img-src 'self' data: blob:; connect-src 'self' ws: wss:; object-src 'none'; "
    "frame-ancestors 'none'"
)


def static_dir() -> Path:
    """The folder of the dashboard's files (package data of ``api.dashboard``)."""
    return Path(str(resources.files("api.dashboard")))


@cache
def plotly_bundle() -> Path | None:
    """``plotly.min.js`` of the installed ``plotly`` package, or None without it."""
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        return None
    for root in spec.submodule_search_locations:
        path = Path(root) / "package_data" / PLOTLY_BUNDLE
        if path.is_file():
            return path
    return None


@router.get("/", response_class=HTMLResponse)
async def index() -> HTMLResponse:
    """The dashboard page."""
    html = (static_dir() / "index.html").read_text(encoding="utf-8")
    return HTMLResponse(html, headers={"Content-Security-Policy": CSP, "Cache-Control": "no-cache"})


@router.get("/dashboard/{name}")
async def dashboard_file(name: str) -> FileResponse:
    """The page's own script and style sheet."""
    if name not in STATIC_FILES:
        raise HTTPException(
            404, detail=f"no dashboard file {name!r}; files: {sorted(STATIC_FILES)}"
        )
    return FileResponse(
        static_dir() / name, media_type=STATIC_FILES[name], headers={"Cache-Control": "no-cache"}
    )


@router.get(f"/vendor/{PLOTLY_BUNDLE}")
async def plotly_js() -> FileResponse:
    """The plotting library, from the installed ``plotly`` package."""
    path = plotly_bundle()
    if path is None:
        raise HTTPException(
            404, detail="the dashboard needs the 'plotly' Python package: pip install plotly"
        )
    return FileResponse(
        path,
        media_type="text/javascript; charset=utf-8",
        headers={"Cache-Control": "public, max-age=86400"},
    )
