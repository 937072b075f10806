"""Files shipped inside the installed packages (package data), found with
:mod:`importlib.resources` so that a wheel install reads the same files as the checkout."""

from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def package_path(package: str, *parts: str) -> Path:
    """The file or directory ``parts`` inside the installed ``package`` as a filesystem path.

    The project installs as plain files (wheel or editable), so the resource is a real path:
    SUMO and the ``.tir`` reader need one. An install from a zip archive cannot give that and
    is refused with a clear message instead of a failure later.
    """
    resource = files(package).joinpath(*parts)
    path = Path(str(resource))
    if not isinstance(resource, Path) and not path.exists():
        raise FileNotFoundError(
            f"package data {package}/{'/'.join(parts)} is not a file on disk ({resource!r}); "
            "install the wmds package unzipped (pip install wmds)")
    return path
