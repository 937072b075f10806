"""Magic Formula tire models: MF 5.2 / PAC2002 and MF-Tyre 6.1 / 6.2 (paper section 3.3.1).

* :func:`read_tir` reads an ADAMS ``.tir`` file (FITTYP 6 / 21: MF 5.2, 61 / 62: MF 6.1 / 6.2)
  into immutable :class:`TireParameters` (``.version``, ``.unsupported``, ``.describe()``);
  :data:`WMDS_TIRE_FILE` is the project's own (MF 5.2) tire.
* :func:`steady_state_forces` evaluates Fx, Fy, Mz (ISO-W, MFeval ``useMode = 111``; MF 6.x
  optionally at another inflation pressure) over broadcast numpy arrays;
  :func:`cornering_stiffness`, :func:`with_scaling` and :func:`with_inflation_pressure` support
  sweeps.
* Compiled scalar kernels take the parameter vector ``p = tire.as_array()`` (layout
  :class:`TireIndex`, one layout for every version, version field ``p[FITTYP]``) and can be
  called from other numba kernels: the dispatchers :func:`tire_forces`,
  :func:`tire_relaxation_lengths`, :func:`tire_rolling_resistance_moment`,
  :func:`tire_cornering_stiffness` (any version), and per version :func:`mf52_forces`, ... /
  :func:`mf6x_forces`, :func:`mf6x_forces_at_pressure`, ... (same signatures).
"""

from __future__ import annotations

from pathlib import Path

from plant.resources import package_path
from plant.tire._layout import N_PARAMETERS, TireIndex
from plant.tire.evaluate import (
    cornering_stiffness,
    rolling_resistance_lever_m,
    steady_state_forces,
    tire_cornering_stiffness,
    tire_forces,
    tire_relaxation_lengths,
    tire_rolling_resistance_moment,
)
from plant.tire.mf6x import (
    mf6x_cornering_stiffness,
    mf6x_forces,
    mf6x_forces_at_pressure,
    mf6x_relaxation_lengths,
    mf6x_rolling_resistance_moment,
)
from plant.tire.mf52 import (
    mf52_cornering_stiffness,
    mf52_forces,
    relaxation_lengths,
    rolling_resistance_moment,
)
from plant.tire.parameters import (
    SCALING_NAMES,
    SUPPORTED_FITTYP,
    TireParameterError,
    TireParameters,
    with_inflation_pressure,
    with_scaling,
)
from plant.tire.tir_reader import TirFormatError, TirWarning, read_tir

#: The project's tire: MF 5.2 file of the paper's 195/65R15 tire scaled to R0 = 0.15 m.
WMDS_TIRE_FILE: Path = package_path("plant.tire", "data", "wmds_pac2002.tir")

__all__ = [
    "N_PARAMETERS",
    "SCALING_NAMES",
    "SUPPORTED_FITTYP",
    "WMDS_TIRE_FILE",
    "TireIndex",
    "TireParameterError",
    "TireParameters",
    "TirFormatError",
    "TirWarning",
    "cornering_stiffness",
    "mf52_cornering_stiffness",
    "mf52_forces",
    "mf6x_cornering_stiffness",
    "mf6x_forces",
    "mf6x_forces_at_pressure",
    "mf6x_relaxation_lengths",
    "mf6x_rolling_resistance_moment",
    "read_tir",
    "relaxation_lengths",
    "rolling_resistance_lever_m",
    "rolling_resistance_moment",
    "steady_state_forces",
    "tire_cornering_stiffness",
    "tire_forces",
    "tire_relaxation_lengths",
    "tire_rolling_resistance_moment",
    "with_inflation_pressure",
    "with_scaling",
]
