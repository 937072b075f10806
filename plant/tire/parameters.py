"""Immutable, typed Magic Formula tire parameter set (MF 5.2 / PAC2002, MF-Tyre 6.1 / 6.2).

:class:`TireParameters` holds one ``float`` field per coefficient, named exactly like the
ADAMS ``.tir`` key (``PKY1``, ``LKY``, ``FNOMIN`` ...), in the SI units of an ADAMS file whose
``[UNITS]`` are meter / newton / radian / second (the only units :func:`plant.tire.read_tir`
accepts). Unit-suffixed properties (``fnomin_n``, ``unloaded_radius_m`` ...) give the physical
quantities the rest of the plant uses.

Defaults of fields a file may omit follow MFeval 4.0: a scaling factor ``Lxxx`` that is not given
is 1 and a coefficient that is not given is 0. MFeval needs the remaining model values to be
present; for these the defaults are: ``LONGVL`` 16.7 m/s and ``VXLOW`` 1 m/s (the ADAMS/TNO
defaults), a missing range is unbounded (``FZMIN`` 0 N, ``PRESMIN`` 0 Pa, the others +-inf),
dimensions and vertical stiffness/damping 0. ``FNOMIN`` and ``UNLOADED_RADIUS`` are required: the
equations are normalised by them.

MF-Tyre 6.1 / 6.2 (``FITTYP`` 61 / 62) add the inflation-pressure terms (``INFLPRES``,
``NOMPRES``, ``PP*``), the camber-stiffness scalings ``LKYC``/``LKZC``, more camber terms and the
structural stiffnesses of the relaxation lengths. For these versions ``NOMPRES``, a positive
``INFLPRES`` inside ``[PRESMIN, PRESMAX]`` and positive ``LONGITUDINAL_STIFFNESS`` /
``LATERAL_STIFFNESS`` are required (checked here; :func:`plant.tire.read_tir` also requires the
shape coefficients without which the model gives no force). An MF 5.2 set keeps these fields at
their defaults: its file's MF 6 keys are kept in ``extras``, unused, as before.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from plant.tire._layout import N_MF52_PARAMETERS, N_PARAMETERS, SECTIONS, TireIndex

#: Names of the scaling factors (the ``[SCALING_COEFFICIENTS]`` section; LKYC, LKZC: MF 6.x).
SCALING_NAMES: tuple[str, ...] = tuple(
    name for name, section in SECTIONS.items() if section == "SCALING_COEFFICIENTS"
)

#: MF 5.2 model-type codes (``FITTYP``): 6 (MF 5.2 / PAC2002) and 21 (MF 5.2 as written by some
#: TNO tools; evaluated as MF 5.2).
MF52_FITTYP: tuple[int, ...] = (6, 21)

#: MF-Tyre 6.x model-type codes: 61 (MF-Tyre 6.1) and 62 (MF-Tyre 6.2; its force and moment
#: equations are those of 6.1, it differs in the loaded-radius / vertical model).
MF6X_FITTYP: tuple[int, ...] = (61, 62)

#: Every model-type code implemented here.
SUPPORTED_FITTYP: tuple[int, ...] = MF52_FITTYP + MF6X_FITTYP

#: Name of each version, by FITTYP.
VERSION_NAMES: dict[int, str] = {
    6: "MF 5.2 / PAC2002",
    21: "MF 5.2",
    61: "MF-Tyre 6.1",
    62: "MF-Tyre 6.2",
}

#: Fields that only MF 6.x evaluates (an MF 5.2 file's values of these keys stay in ``extras``).
MF6X_ONLY_FIELDS: frozenset[str] = frozenset(
    name for name, index in TireIndex.__members__.items() if index >= N_MF52_PARAMETERS
) - {"FITTYP", "ALPHA_STAR"}

#: Field of :class:`TireParameters` behind each :class:`TireIndex` entry that is not a .tir key.
_FIELD_OF_INDEX: dict[str, str] = {"ALPHA_STAR": "alpha_star"}

_RANGES: tuple[tuple[str, str], ...] = (
    ("FZMIN", "FZMAX"),
    ("KPUMIN", "KPUMAX"),
    ("ALPMIN", "ALPMAX"),
    ("CAMMIN", "CAMMAX"),
    ("PRESMIN", "PRESMAX"),
)


class TireParameterError(ValueError):
    """An invalid parameter value; ``key`` names the offending .tir key (or None)."""

    def __init__(self, key: str | None, message: str) -> None:
        self.key = key
        super().__init__(message)


@dataclass(frozen=True, slots=True, kw_only=True)
class TireParameters:
    """Magic Formula coefficients of one tire (ADAMS ``.tir`` keys, SI units).

    Build it with :func:`plant.tire.read_tir`; change scaling factors with
    :func:`plant.tire.with_scaling`. :meth:`as_array` gives the float64 vector ``p`` that the
    compiled kernels take, laid out by :class:`plant.tire.TireIndex`.

    ``source`` is the file the parameters were read from (not part of equality or hash);
    ``extras`` keeps, as ``("SECTION.KEY", "raw value")`` pairs, every entry of the file that
    the evaluated version does not use (header, units, turn-slip terms, MF 6.2 vertical model,
    and for an MF 5.2 file its pressure and MF 6.1 terms ...). ``alpha_star`` (not a file key)
    switches MFeval's alpha-star definition on (``alpha* = tan(alpha) sign(Vx)``,
    ``gamma* = sin(gamma)``, MFeval ``useMode`` x2x); MF 6.x only.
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
    # --- MF-Tyre 6.1 / 6.2 -------------------------------------------------------------------
    alpha_star: bool = False
    # [OPERATING_CONDITIONS]
    INFLPRES: float = 0.0
    NOMPRES: float = 0.0
    # [INFLATION_PRESSURE_RANGE]
    PRESMIN: float = 0.0
    PRESMAX: float = math.inf
    # [VERTICAL]
    PFZ1: float = 0.0
    # [STRUCTURAL]
    LONGITUDINAL_STIFFNESS: float = 0.0
    LATERAL_STIFFNESS: float = 0.0
    PCFX1: float = 0.0
    PCFX2: float = 0.0
    PCFX3: float = 0.0
    PCFY1: float = 0.0
    PCFY2: float = 0.0
    PCFY3: float = 0.0
    # [SCALING_COEFFICIENTS]
    LKYC: float = 1.0
    LKZC: float = 1.0
    # [LONGITUDINAL_COEFFICIENTS]
    PPX1: float = 0.0
    PPX2: float = 0.0
    PPX3: float = 0.0
    PPX4: float = 0.0
    RBX3: float = 0.0
    # [LATERAL_COEFFICIENTS]
    PEY5: float = 0.0
    PKY4: float = 0.0
    PKY5: float = 0.0
    PKY6: float = 0.0
    PKY7: float = 0.0
    PPY1: float = 0.0
    PPY2: float = 0.0
    PPY3: float = 0.0
    PPY4: float = 0.0
    PPY5: float = 0.0
    RBY4: float = 0.0
    # [ROLLING_COEFFICIENTS]
    QSY5: float = 0.0
    QSY6: float = 0.0
    QSY7: float = 0.0
    QSY8: float = 0.0
    # [ALIGNING_COEFFICIENTS]
    QDZ10: float = 0.0
    QDZ11: float = 0.0
    PPZ1: float = 0.0
    PPZ2: float = 0.0
    source: str = field(default="", compare=False)
    extras: tuple[tuple[str, str], ...] = ()

    def __post_init__(self) -> None:
        if self.FITTYP not in SUPPORTED_FITTYP:
            raise TireParameterError(
                "FITTYP",
                f"FITTYP {self.FITTYP} is not supported; supported: "
                + ", ".join(f"{code} ({VERSION_NAMES[code]})" for code in SUPPORTED_FITTYP),
            )
        for name in TireIndex.__members__:
            value = getattr(self, _FIELD_OF_INDEX.get(name, name))
            if not isinstance(value, (int, float)) or math.isnan(value):
                raise TireParameterError(name, f"{name} must be a number, got {value!r}")
        # the kernels divide by these
        for name in ("FNOMIN", "UNLOADED_RADIUS", "LFZO", "LMUY", "LONGVL"):
            value = getattr(self, name)
            if not (0.0 < value < math.inf):
                raise TireParameterError(
                    name, f"{name} must be positive and finite, got {value!r}"
                )
        for low, high in _RANGES:
            if not getattr(self, low) <= getattr(self, high):
                raise TireParameterError(
                    low, f"{low} > {high}: {getattr(self, low)} > {getattr(self, high)}"
                )
        if not self.is_mf6x:
            if self.alpha_star:
                raise TireParameterError(
                    None, "alpha_star is an MF 6.x option (MF 5.2 is evaluated as useMode 111)"
                )
            return
        # MF 6.x: dpi = (p - NOMPRES) / NOMPRES (4.E2b); sigma = K / C (relaxation lengths)
        for name in ("NOMPRES", "LONGITUDINAL_STIFFNESS", "LATERAL_STIFFNESS"):
            value = getattr(self, name)
            if not (0.0 < value < math.inf):
                raise TireParameterError(
                    name, f"{name} must be positive and finite for {self.version}, got {value!r}"
                )
        if not (0.0 < self.INFLPRES < math.inf) or not (
            self.PRESMIN <= self.INFLPRES <= self.PRESMAX
        ):
            raise TireParameterError(
                "INFLPRES",
                f"inflation pressure {self.INFLPRES!r} Pa is outside the file's valid range "
                f"[PRESMIN, PRESMAX] = [{self.PRESMIN!r}, {self.PRESMAX!r}] Pa (and must be > 0)",
            )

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
        """Tire vertical stiffness (N/m): MF 5.2 ``VERTICAL_STIFFNESS``; MF 6.x at the inflation
        pressure, ``Cz0 (1 + PFZ1 dpi)`` (Besselink et al. 2010, eq. (5), as MFeval)."""
        if self.is_mf6x:
            dpi = (self.INFLPRES - self.NOMPRES) / self.NOMPRES
            return float(self.VERTICAL_STIFFNESS * (1.0 + self.PFZ1 * dpi))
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

    @property
    def pressure_range_pa(self) -> tuple[float, float]:
        """Valid inflation pressure range (PRESMIN, PRESMAX) (Pa); MF 6.x only."""
        return (float(self.PRESMIN), float(self.PRESMAX))

    @property
    def inflation_pressure_pa(self) -> float:
        """Inflation pressure INFLPRES the forces are evaluated at (Pa); 0 for MF 5.2."""
        return float(self.INFLPRES)

    @property
    def nominal_pressure_pa(self) -> float:
        """Nominal (reference) pressure NOMPRES of the pressure terms (Pa); 0 for MF 5.2."""
        return float(self.NOMPRES)

    # ----------------------------------------------------------------- version
    @property
    def is_mf6x(self) -> bool:
        """True for an MF-Tyre 6.1 / 6.2 set (FITTYP 61 / 62)."""
        return self.FITTYP in MF6X_FITTYP

    @property
    def version(self) -> str:
        """The Magic Formula version, e.g. ``"MF-Tyre 6.1 (FITTYP 61)"``."""
        return f"{VERSION_NAMES[self.FITTYP]} (FITTYP {self.FITTYP})"

    @property
    def unsupported(self) -> tuple[str, ...]:
        """What of this tire's model is not evaluated by :mod:`plant.tire` (one line each)."""
        sections = {key.split(".", 1)[0] for key, _ in self.extras if "." in key}
        keys = {key.rsplit(".", 1)[-1] for key, _ in self.extras}
        notes = [
            "turn slip and spin (phit = 0; MFeval useMode xx1)"
            + (": [TURNSLIP_COEFFICIENTS] ignored" if "TURNSLIP_COEFFICIENTS" in sections else ""),
            "overturning moment Mx (QSX*) and the transient / belt dynamics of MF-Swift",
            "effective rolling radius, loaded radius and contact patch (Q_RE0, Q_V*, Q_FZ*, "
            "Q_RA*, Q_RB*); the plant has its own vertical model",
        ]
        if self.is_mf6x:
            if self.FITTYP == 62:
                notes.append(
                    "MF 6.2 vertical force / loaded radius terms (Q_FCY2, Q_CAM1..3, Q_FYS1..3, "
                    "bottoming); forces and moments are those of MF 6.1"
                )
            if "LMUV" in keys:
                notes.append("LMUV (friction decaying with slip speed): ignored, as MFeval")
            if keys & {"QBZ6", "QBZ7", "QBZ8", "QDZ5"}:
                notes.append("QBZ6..8, QDZ5: not part of the MF 6.1 equations (ignored)")
        else:
            notes.append("inflation pressure (MF 5.2 has no pressure terms)")
        return tuple(notes)

    def describe(self) -> str:
        """One paragraph: file, version, nominal data, pressure, what is not evaluated."""
        text = (
            f"{self.source or '<no file>'}: {self.version}, FNOMIN {self.FNOMIN:g} N, "
            f"R0 {self.UNLOADED_RADIUS:g} m"
        )
        if self.is_mf6x:
            text += (
                f", INFLPRES {self.INFLPRES / 1e3:g} kPa (NOMPRES {self.NOMPRES / 1e3:g} kPa, "
                f"valid {self.PRESMIN / 1e3:g}..{self.PRESMAX / 1e3:g} kPa)"
            )
            if self.alpha_star:
                text += ", alpha-star on"
        return text + ". Not evaluated: " + "; ".join(self.unsupported) + "."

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
            p[index] = getattr(self, _FIELD_OF_INDEX.get(name, name))
        return p


def with_inflation_pressure(tire: TireParameters, pressure_pa: float) -> TireParameters:
    """Return a copy of an MF 6.x ``tire`` evaluated at inflation pressure ``pressure_pa``.

    The pressure terms act through dpi = (p - NOMPRES) / NOMPRES (4.E2b); the forces of
    :func:`plant.tire.tire_forces` and the vertical stiffness follow it.

    Parameters
    ----------
    tire : TireParameters
        An MF 6.1 / 6.2 parameter set.
    pressure_pa : float
        Inflation pressure (Pa), inside the file's [PRESMIN, PRESMAX].

    Returns
    -------
    TireParameters
        New parameter set with ``INFLPRES = pressure_pa``; ``tire`` is unchanged.

    Raises
    ------
    TireParameterError
        If ``tire`` is MF 5.2 (no pressure terms) or the pressure is outside [PRESMIN, PRESMAX].
    """
    if not tire.is_mf6x:
        raise TireParameterError(
            "INFLPRES", f"{tire.version} has no pressure terms; an MF 6.1 / 6.2 file is needed"
        )
    return dataclasses.replace(tire, INFLPRES=float(pressure_pa))


def with_scaling(tire: TireParameters, **factors: float) -> TireParameters:
    """Return a copy of ``tire`` with scaling factors multiplied.

    Each factor multiplies the file's value (``LKY=0.6`` on a file with ``LKY = 1`` gives
    ``LKY = 0.6``; on a file with ``LKY = 0.5`` it gives 0.3), so the named quantity is always
    scaled by the given number relative to ``tire``. MF 5.2 and 6.x use a factor everywhere the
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
        If a name is not a scaling factor or a multiplier is not finite.
    """
    unknown = sorted(set(factors) - set(SCALING_NAMES))
    if unknown:
        raise ValueError(
            f"not scaling factors: {', '.join(unknown)}; known: {', '.join(SCALING_NAMES)}"
        )
    changes: dict[str, Any] = {}
    for name, factor in factors.items():
        factor = float(factor)
        if not math.isfinite(factor):
            raise ValueError(f"scaling multiplier {name}={factor!r} is not finite")
        changes[name] = float(getattr(tire, name)) * factor
    return dataclasses.replace(tire, **changes)
