"""The tire the plant runs on: the parameter set's .tir file at its inflation pressure, with the
plant's scalings.

``tire.file`` names a file shipped in ``plant/tire/data`` (:func:`shipped_tires`) or, from the
command line, a path; ``tire.inflation_pressure_pa`` (MF 6.1 / 6.2 only, 0 = the file's
INFLPRES) sets the pressure the ``PP*`` terms act at. Every error of a file (syntax, unknown
FITTYP, missing coefficient, non-SI unit, pressure outside [PRESMIN, PRESMAX]) is a
:class:`~plant.params.ParameterError` of ``tire.file`` / ``tire.inflation_pressure_pa`` whose
message names the file, the line and the key.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from plant.params import ParameterError, PlantParams
from plant.tire import (
    WMDS_TIRE_FILE,
    TireParameterError,
    TireParameters,
    TirFormatError,
    read_tir,
    with_inflation_pressure,
    with_scaling,
)

TIRE_DATA_DIR = WMDS_TIRE_FILE.parent


def shipped_tires() -> tuple[str, ...]:
    """Names of the ``.tir`` files shipped in ``plant/tire/data`` (valid ``tire.file`` of a job)."""
    return tuple(sorted(p.name for p in TIRE_DATA_DIR.glob("*.tir")))


def tire_path(name: str) -> Path:
    """Resolve ``tire.file``: a file shipped in ``plant/tire/data`` or a path on disk."""
    if name and Path(name).name == name:
        packaged = TIRE_DATA_DIR / name
        if packaged.is_file():
            return packaged
    path = Path(name)
    if name and path.is_file():
        return path
    raise ParameterError("tire.file", f"no such tire file '{name}'", shipped_tires())


def is_default_tire(params: PlantParams) -> bool:
    """True if ``tire.file`` is the WMDS's own tire (``wmds_pac2002.tir``) at its pressure."""
    return tire_path(params.tire.file).resolve() == WMDS_TIRE_FILE.resolve()


def _line_of(path: str, key: str) -> int | None:
    """1-based line of ``KEY =`` in a .tir file (for messages), None if absent."""
    text = Path(path).read_bytes().decode("latin-1")
    for number, line in enumerate(text.splitlines(), start=1):
        name, equals, _ = line.partition("=")
        if equals and name.strip().upper() == key:
            return number
    return None


@functools.lru_cache(maxsize=32)
def _read(digest: str, path: str, pressure_pa: float) -> TireParameters:
    # keyed by the file's content (``digest``): an edited file at the same path is read anew
    try:
        tire = read_tir(path)
    except TirFormatError as exc:
        raise ParameterError("tire.file", str(exc)) from exc
    if pressure_pa == 0.0:
        return tire
    if not tire.is_mf6x:
        raise ParameterError(
            "tire.inflation_pressure_pa",
            f"{path}: {tire.version} has no pressure terms (FITTYP {tire.FITTYP}); only MF 6.1 /"
            " 6.2 files (FITTYP 61 / 62) take a pressure, 0 keeps the file's",
        )
    lo, hi = tire.pressure_range_pa
    if not lo <= pressure_pa <= hi:
        raise ParameterError(
            "tire.inflation_pressure_pa",
            f"{pressure_pa:g} Pa is outside the range of {path}: [PRESMIN, PRESMAX] = "
            f"[{lo:g}, {hi:g}] Pa (line {_line_of(path, 'PRESMIN')}, key PRESMIN; line "
            f"{_line_of(path, 'PRESMAX')}, key PRESMAX)",
        )
    try:
        return with_inflation_pressure(tire, pressure_pa)
    except TireParameterError as exc:  # pragma: no cover - range checked above
        raise ParameterError("tire.inflation_pressure_pa", f"{path}: {exc}") from exc


@functools.lru_cache(maxsize=32)
def _load(digest: str, path: str, pressure_pa: float, ky_scale: float,
          mu_scale: float) -> TireParameters:
    return with_scaling(
        _read(digest, path, pressure_pa),
        LKY=ky_scale,
        LMUX=mu_scale,
        LMUY=mu_scale,
    )


def _key(params: PlantParams) -> tuple[str, str, float]:
    path = tire_path(params.tire.file)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()
    return digest, str(path), params.tire.inflation_pressure_pa


def load_file_tire(params: PlantParams) -> TireParameters:
    """``tire.file`` at ``tire.inflation_pressure_pa``, without the plant's scalings (what the
    MC's cornering stiffness is derived from)."""
    return _read(*_key(params))


def load_plant_tire(params: PlantParams) -> TireParameters:
    """The plant tire: ``tire.file`` at ``tire.inflation_pressure_pa``, with LKY scaled by
    ``tire.cornering_stiffness_scale`` and LMUX, LMUY by ``tire.friction_scale`` (paper §4.3
    changes the plant tire's stiffness)."""
    return _load(*_key(params), params.tire.cornering_stiffness_scale, params.tire.friction_scale)
