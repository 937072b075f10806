"""The tire the plant runs on: the parameter set's .tir file with the plant's scalings."""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from plant.params import ParameterError, PlantParams
from plant.tire import WMDS_TIRE_FILE, TireParameters, read_tir, with_scaling


def tire_path(name: str) -> Path:
    """Resolve ``tire.file``: a file shipped in ``plant/tire/data`` or a path on disk."""
    packaged = WMDS_TIRE_FILE.parent / name
    if packaged.is_file():
        return packaged
    path = Path(name)
    if path.is_file():
        return path
    shipped = sorted(p.name for p in WMDS_TIRE_FILE.parent.glob("*.tir"))
    raise ParameterError("tire.file", f"no such tire file '{name}'", tuple(shipped))


@functools.lru_cache(maxsize=32)
def _load(digest: str, path: str, ky_scale: float, mu_scale: float) -> TireParameters:
    # keyed by the file's content (``digest``): an edited file at the same path is read anew
    tire = read_tir(path)
    return with_scaling(
        tire,
        LKY=ky_scale,
        LMUX=mu_scale,
        LMUY=mu_scale,
    )


def load_plant_tire(params: PlantParams) -> TireParameters:
    """The plant tire: ``tire.file`` with LKY scaled by ``tire.cornering_stiffness_scale`` and
    LMUX, LMUY by ``tire.friction_scale`` (paper §4.3 changes the plant tire's stiffness)."""
    path = tire_path(params.tire.file)
    return _load(
        hashlib.sha256(path.read_bytes()).hexdigest(),
        str(path),
        params.tire.cornering_stiffness_scale,
        params.tire.friction_scale,
    )
