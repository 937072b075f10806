"""Magic Formula 5.2 / PAC2002 tire model (paper section 3.3.1, Table 1).

* :func:`read_tir` reads an ADAMS ``.tir`` file (FITTYP 6) into immutable
  :class:`TireParameters`; :data:`WMDS_TIRE_FILE` is the project's own tire.
* :func:`steady_state_forces` evaluates Fx, Fy, Mz (ISO-W, MFeval ``useMode = 111``) over
  broadcast numpy arrays; :func:`cornering_stiffness` and :func:`with_scaling` support the
  cornering-stiffness sweep.
* The compiled scalar kernels :func:`mf52_forces`, :func:`relaxation_lengths`,
  :func:`rolling_resistance_moment` and :func:`mf52_cornering_stiffness` take the parameter
  vector ``p = tire.as_array()`` (layout :class:`TireIndex`) and can be called from other
  numba kernels.
"""

from __future__ import annotations

from pathlib import Path

from plant.resources import package_path
from plant.tire._layout import N_PARAMETERS, TireIndex
from plant.tire.mf52 import (
    cornering_stiffness,
    mf52_cornering_stiffness,
    mf52_forces,
    relaxation_lengths,
    rolling_resistance_moment,
    steady_state_forces,
)
from plant.tire.parameters import SCALING_NAMES, TireParameters, with_scaling
from plant.tire.tir_reader import TirFormatError, TirWarning, read_tir

#: The project's tire: MF 5.2 file of the paper's 195/65R15 tire scaled to R0 = 0.15 m.
WMDS_TIRE_FILE: Path = package_path("plant.tire", "data", "wmds_pac2002.tir")

__all__ = [
    "N_PARAMETERS",
    "SCALING_NAMES",
    "WMDS_TIRE_FILE",
    "TireIndex",
    "TireParameters",
    "TirFormatError",
    "TirWarning",
    "cornering_stiffness",
    "mf52_cornering_stiffness",
    "mf52_forces",
    "read_tir",
    "relaxation_lengths",
    "rolling_resistance_moment",
    "steady_state_forces",
    "with_scaling",
]
