"""Immutable, typed MF 5.2 / PAC2002 tire parameter set.

:class:`TireParameters` holds one ``float`` field per MF 5.2 coefficient, named exactly like the
ADAMS ``.tir`` key (``PKY1``, ``LKY``, ``FNOMIN`` ...), in the SI units of an ADAMS file whose
``[UNITS]`` are meter / newton / radian / second (the only units :func:`plant.tire.read_tir`
accepts). Unit-suffixed properties (``fnomin_n``, ``unloaded_radius_m`` ...) give the physical
quantities the rest of the plant uses.

Defaults of fields a file may omit follow MFeval 4.0: a scaling factor ``Lxxx`` that is not given
is 1 and a coefficient that is not given is 0. MFeval needs the remaining model values to be
present; for these the defaults are: ``LONGVL`` 16.7 m/s and ``VXLOW`` 1 m/s (the ADAMS/TNO
defaults), a missing range is unbounded (``FZMIN`` 0 N, the others +-inf), dimensions and
vertical stiffness/damping 0. ``FNOMIN`` and ``UNLOADED_RADIUS`` are required: the equations are
normalised by them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from plant.tire._layout import N_PARAMETERS, SECTIONS, TireIndex

#: Names of the MF 5.2 scaling factors (the ``[SCALING_COEFFICIENTS]`` section).
SCALING_NAMES: tuple[str, ...] = tuple(
    name for name, section in SECTIONS.items() if section == "SCALING_COEFFICIENTS"
)

#: MF 5.2 model-type codes (``FITTYP``) implemented here: 6 (MF 5.2 / PAC2002) and 21 (MF 5.2 as
#: written by some TNO tools; MFeval treats both as MF 5.2).
SUPPORTED_FITTYP: tuple[int, ...] = (6, 21)

_RANGES: tuple[tuple[str, str], ...] = (
    ("FZMIN", "FZMAX"),
    ("KPUMIN", "KPUMAX"),
    ("ALPMIN", "ALPMAX"),
    ("CAMMIN", "CAMMAX"),
)


@dataclass(frozen=True, slots=True, kw_only=True)
class TireParameters:
    """MF 5.2 / PAC2002 coefficients of one tire (ADAMS ``.tir`` keys, SI units).

    Build it with :func:`plant.tire.read_tir`; change scaling factors with
    :func:`plant.tire.with_scaling`. :meth:`as_array` gives the float64 vector ``p`` that the
    compiled kernels take, laid out by :class:`plant.tire.TireIndex`.

    ``source`` is the file the parameters were read from (not part of equality or hash);
    ``extras`` keeps, as ``("SECTION.KEY", "raw value")`` pairs, every entry of the file that
    MF 5.2 does not use (header, units, pressure and turn-slip terms, MF 6.1 extras ...).
    """

    FITTYP: int = 6
    # [MODEL]
    LONGVL: float = 16.7
    VXLOW: float = 1.0
    # [DIMENSION]
    UNLOADED_RADIUS: float
    WIDTH: float = 0.0
    ASPECT_RATIO: float = 0.0
    RIM_RADIUS: float = 0.0
    RIM_WIDTH: float = 0.0
    # [VERTICAL]
    FNOMIN: float
    VERTICAL_STIFFNESS: float = 0.0
    VERTICAL_DAMPING: float = 0.0
    BREFF: float = 0.0
    DREFF: float = 0.0
    FREFF: float = 0.0
    # [LONG_SLIP_RANGE]
    KPUMIN: float = -math.inf
    KPUMAX: float = math.inf
    # [SLIP_ANGLE_RANGE]
    ALPMIN: float = -math.inf
    ALPMAX: float = math.inf
    # [INCLINATION_ANGLE_RANGE]
    CAMMIN: float = -math.inf
    CAMMAX: float = math.inf
    # [VERTICAL_FORCE_RANGE]
    FZMIN: float = 0.0
    FZMAX: float = math.inf
    # [SCALING_COEFFICIENTS]
    LFZO: float = 1.0
    LCX: float = 1.0
    LMUX: float = 1.0
    LEX: float = 1.0
    LKX: float = 1.0
    LHX: float = 1.0
    LVX: float = 1.0
    LGAX: float = 1.0
    LCY: float = 1.0
    LMUY: float = 1.0
    LEY: float = 1.0
    LKY: float = 1.0
    LHY: float = 1.0
    LVY: float = 1.0
    LGAY: float = 1.0
    LTR: float = 1.0
    LRES: float = 1.0
    LGAZ: float = 1.0
    LXAL: float = 1.0
    LYKA: float = 1.0
    LVYKA: float = 1.0
    LS: float = 1.0
    LSGKP: float = 1.0
    LSGAL: float = 1.0
    LGYR: float = 1.0
    LMX: float = 1.0
    LVMX: float = 1.0
    LMY: float = 1.0
    # [LONGITUDINAL_COEFFICIENTS]
    PCX1: float = 0.0
    PDX1: float = 0.0
    PDX2: float = 0.0
    PDX3: float = 0.0
    PEX1: float = 0.0
    PEX2: float = 0.0
    PEX3: float = 0.0
    PEX4: float = 0.0
    PKX1: float = 0.0
    PKX2: float = 0.0
    PKX3: float = 0.0
    PHX1: float = 0.0
    PHX2: float = 0.0
    PVX1: float = 0.0
    PVX2: float = 0.0
    RBX1: float = 0.0
    RBX2: float = 0.0
    RCX1: float = 0.0
    REX1: float = 0.0
    REX2: float = 0.0
    RHX1: float = 0.0
    PTX1: float = 0.0
    PTX2: float = 0.0
    PTX3: float = 0.0
    # [OVERTURNING_COEFFICIENTS]
    QSX1: float = 0.0
    QSX2: float = 0.0
    QSX3: float = 0.0
    # [LATERAL_COEFFICIENTS]
    PCY1: float = 0.0
    PDY1: float = 0.0
    PDY2: float = 0.0
    PDY3: float = 0.0
    PEY1: float = 0.0
    PEY2: float = 0.0
    PEY3: float = 0.0
    PEY4: float = 0.0
    PKY1: float = 0.0
    PKY2: float = 0.0
    PKY3: float = 0.0
    PHY1: float = 0.0
    PHY2: float = 0.0
    PHY3: float = 0.0
    PVY1: float = 0.0
    PVY2: float = 0.0
    PVY3: float = 0.0
    PVY4: float = 0.0
    RBY1: float = 0.0
    RBY2: float = 0.0
    RBY3: float = 0.0
    RCY1: float = 0.0
    REY1: float = 0.0
    REY2: float = 0.0
    RHY1: float = 0.0
    RHY2: float = 0.0
    RVY1: float = 0.0
    RVY2: float = 0.0
    RVY3: float = 0.0
    RVY4: float = 0.0
    RVY5: float = 0.0
    RVY6: float = 0.0
    PTY1: float = 0.0
    PTY2: float = 0.0
    # [ROLLING_COEFFICIENTS]
    QSY1: float = 0.0
    QSY2: float = 0.0
    QSY3: float = 0.0
    QSY4: float = 0.0
    # [ALIGNING_COEFFICIENTS]
    QBZ1: float = 0.0
    QBZ2: float = 0.0
    QBZ3: float = 0.0
    QBZ4: float = 0.0
    QBZ5: float = 0.0
    QBZ9: float = 0.0
    QBZ10: float = 0.0
    QCZ1: float = 0.0
    QDZ1: float = 0.0
    QDZ2: float = 0.0
    QDZ3: float = 0.0
    QDZ4: float = 0.0
    QDZ6: float = 0.0
    QDZ7: float = 0.0
    QDZ8: float = 0.0
    QDZ9: float = 0.0
    QEZ1: float = 0.0
    QEZ2: float = 0.0
    QEZ3: float = 0.0
    QEZ4: float = 0.0
    QEZ5: float = 0.0
    QHZ1: float = 0.0
    QHZ2: float = 0.0
    QHZ3: float = 0.0
    QHZ4: float = 0.0
    SSZ1: float = 0.0
    SSZ2: float = 0.0
    SSZ3: float = 0.0
    SSZ4: float = 0.0
    QTZ1: float = 0.0
    MBELT: float = 0.0
    source: str = field(default="", compare=False)
    extras: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.FITTYP not in SUPPORTED_FITTYP:
            raise ValueError(f"FITTYP {self.FITTYP} is not MF 5.2; supported: {SUPPORTED_FITTYP}")
        for name in TireIndex.__members__:
            value = getattr(self, name)
            if not isinstance(value, (int, float)) or math.isnan(value):
                raise ValueError(f"{name} must be a number, got {value!r}")
        # the kernels divide by these
        for name in ("FNOMIN", "UNLOADED_RADIUS", "LFZO", "LMUY", "LONGVL"):
            value = getattr(self, name)
            if not (0.0 < value < math.inf):
                raise ValueError(f"{name} must be positive and finite, got {value!r}")
        for low, high in _RANGES:
            if not getattr(self, low) <= getattr(self, high):
                raise ValueError(f"{low} > {high}: {getattr(self, low)} > {getattr(self, high)}")

    # ----------------------------------------------------------------- physical quantities
    @property
    def unloaded_radius_m(self) -> float:
        """Free (unloaded) tire radius R0 (m)."""
        return float(self.UNLOADED_RADIUS)

    @property
    def width_m(self) -> float:
        """Nominal section width (m)."""
        return float(self.WIDTH)

    @property
    def fnomin_n(self) -> float:
        """Nominal wheel load FNOMIN (N), as written in the file."""
        return float(self.FNOMIN)

    @property
    def nominal_load_n(self) -> float:
        """Scaled nominal load Fz0' = LFZO * FNOMIN (N), eq. (4.E1) of Pacejka (2006)."""
        return float(self.LFZO * self.FNOMIN)

    @property
    def vertical_stiffness_n_m(self) -> float:
        """Tire vertical stiffness (N/m)."""
        return float(self.VERTICAL_STIFFNESS)

    @property
    def vertical_damping_n_s_m(self) -> float:
        """Tire vertical damping (N s/m)."""
        return float(self.VERTICAL_DAMPING)

    @property
    def longvl_m_s(self) -> float:
        """Reference (measurement) speed LONGVL (m/s), used by the rolling resistance."""
        return float(self.LONGVL)

    @property
    def vxlow_m_s(self) -> float:
        """Speed VXLOW (m/s) below which the steady-state low-speed reduction acts (0: off)."""
        return float(self.VXLOW)

    @property
    def fz_range_n(self) -> tuple[float, float]:
        """Valid vertical load range (FZMIN, FZMAX) (N); inputs are saturated to it."""
        return (float(self.FZMIN), float(self.FZMAX))

    @property
    def kappa_range(self) -> tuple[float, float]:
        """Valid longitudinal slip range (KPUMIN, KPUMAX) (-)."""
        return (float(self.KPUMIN), float(self.KPUMAX))

    @property
    def alpha_range_rad(self) -> tuple[float, float]:
        """Valid slip angle range (ALPMIN, ALPMAX) (rad)."""
        return (float(self.ALPMIN), float(self.ALPMAX))

    @property
    def gamma_range_rad(self) -> tuple[float, float]:
        """Valid inclination (camber) angle range (CAMMIN, CAMMAX) (rad)."""
        return (float(self.CAMMIN), float(self.CAMMAX))

    # ----------------------------------------------------------------- kernel view
    def as_array(self) -> npt.NDArray[np.float64]:
        """Return the kernel parameter vector ``p``.

        Returns
        -------
        numpy.ndarray
            float64, shape ``(N_PARAMETERS,)``; ``p[TireIndex.PKY1] == self.PKY1`` etc.
        """
        p = np.empty(N_PARAMETERS, dtype=np.float64)
        for name, index in TireIndex.__members__.items():
            p[index] = getattr(self, name)
        return p


def with_scaling(tire: TireParameters, **factors: float) -> TireParameters:
    """Return a copy of ``tire`` with MF 5.2 scaling factors multiplied.

    Each factor multiplies the file's value (``LKY=0.6`` on a file with ``LKY = 1`` gives
    ``LKY = 0.6``; on a file with ``LKY = 0.5`` it gives 0.3), so the named quantity is always
    scaled by the given number relative to ``tire``. MF 5.2 uses a factor everywhere the
    quantity appears: ``LKY`` scales the cornering stiffness Kya (4.E25) and with it the trail
    and residual-torque slopes Bt and Br; ``LMUX``/``LMUY`` scale the friction coefficients.

    Parameters
    ----------
    tire : TireParameters
        Parameter set to copy.
    **factors : float
        Scaling factor name (``LKY``, ``LMUX``, ... see ``SCALING_NAMES``) and its multiplier (-).

    Returns
    -------
    TireParameters
        New parameter set; ``tire`` is unchanged.

    Raises
    ------
    ValueError
        If a name is not an MF 5.2 scaling factor or a multiplier is not finite.
    """
    unknown = sorted(set(factors) - set(SCALING_NAMES))
    if unknown:
        raise ValueError(
            f"not MF 5.2 scaling factors: {', '.join(unknown)}; known: {', '.join(SCALING_NAMES)}"
        )
    changes: dict[str, Any] = {}
    for name, factor in factors.items():
        factor = float(factor)
        if not math.isfinite(factor):
            raise ValueError(f"scaling multiplier {name}={factor!r} is not finite")
        changes[name] = float(getattr(tire, name)) * factor
    return dataclasses.replace(tire, **changes)
