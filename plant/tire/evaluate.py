"""One entry point for every Magic Formula version: compiled dispatch kernels and the
vectorised evaluators.

The dispatch kernels have the signatures of the MF 5.2 kernels and branch on the version field
``p[FITTYP]`` of the parameter vector: MF 5.2 files (FITTYP 6 / 21) run the unchanged
:mod:`plant.tire.mf52` kernels, MF-Tyre 6.1 / 6.2 files (61 / 62) the :mod:`plant.tire.mf6x`
ones. A caller that only ever sees MF 5.2 may keep calling :func:`plant.tire.mf52_forces`.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from plant._jit import inline_kernel, kernel
from plant.tire._layout import FITTYP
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
from plant.tire.parameters import TireParameters

#: ``p[FITTYP]`` above this is MF 6.x (61, 62); below it MF 5.2 (6, 21).
_MF6X_THRESHOLD = 40.0


@inline_kernel
def tire_forces(
    p: npt.NDArray[np.float64],
    fz: float,
    kappa: float,
    alpha: float,
    gamma: float,
    vx: float,
) -> tuple[float, float, float]:
    """Steady-state Fx, Fy, Mz of any supported version (signature of ``mf52_forces``).

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector from :meth:`TireParameters.as_array`.
    fz, kappa, alpha, gamma, vx : float
        Vertical load (N), longitudinal slip (-), slip angle (rad), inclination (rad),
        wheel-centre speed (m/s), as for :func:`plant.tire.mf52_forces`.

    Returns
    -------
    fx, fy, mz : float
        Longitudinal force (N), lateral force (N), self-aligning moment (N m), ISO-W axes.
    """
    if p[FITTYP] > _MF6X_THRESHOLD:
        return mf6x_forces(p, fz, kappa, alpha, gamma, vx)
    return mf52_forces(p, fz, kappa, alpha, gamma, vx)


@kernel
def tire_cornering_stiffness(p: npt.NDArray[np.float64], fz: float) -> float:
    """|Kya| at zero camber (N/rad) of any version (MF 6.x: at INFLPRES), eq. (4.E25)."""
    if p[FITTYP] > _MF6X_THRESHOLD:
        return mf6x_cornering_stiffness(p, fz)
    return mf52_cornering_stiffness(p, fz)


@inline_kernel
def tire_relaxation_lengths(p: npt.NDArray[np.float64], fz: float) -> tuple[float, float]:
    """(sigma_kappa, sigma_alpha) (m) of any version: MF 5.2 PTX/PTY, MF 6.x K / C."""
    if p[FITTYP] > _MF6X_THRESHOLD:
        return mf6x_relaxation_lengths(p, fz)
    return relaxation_lengths(p, fz)


@inline_kernel
def tire_rolling_resistance_moment(
    p: npt.NDArray[np.float64], fz: float, fx: float, vx: float
) -> float:
    """Rolling resistance moment My (N m) of any version (MF 6.x: (A48) at INFLPRES)."""
    if p[FITTYP] > _MF6X_THRESHOLD:
        return mf6x_rolling_resistance_moment(p, fz, fx, vx)
    return rolling_resistance_moment(p, fz, fx, vx)


@kernel
def _forces_loop(
    p: npt.NDArray[np.float64],
    fz: npt.NDArray[np.float64],
    kappa: npt.NDArray[np.float64],
    alpha: npt.NDArray[np.float64],
    gamma: npt.NDArray[np.float64],
    vx: npt.NDArray[np.float64],
    out: npt.NDArray[np.float64],
) -> None:
    for i in range(fz.shape[0]):
        fx, fy, mz = tire_forces(p, fz[i], kappa[i], alpha[i], gamma[i], vx[i])
        out[0, i] = fx
        out[1, i] = fy
        out[2, i] = mz


@kernel
def _forces_loop_at_pressure(
    p: npt.NDArray[np.float64],
    fz: npt.NDArray[np.float64],
    kappa: npt.NDArray[np.float64],
    alpha: npt.NDArray[np.float64],
    gamma: npt.NDArray[np.float64],
    vx: npt.NDArray[np.float64],
    pressure: npt.NDArray[np.float64],
    out: npt.NDArray[np.float64],
) -> None:
    for i in range(fz.shape[0]):
        fx, fy, mz = mf6x_forces_at_pressure(
            p, fz[i], kappa[i], alpha[i], gamma[i], vx[i], pressure[i]
        )
        out[0, i] = fx
        out[1, i] = fy
        out[2, i] = mz


def _flat(x: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    return np.ascontiguousarray(x, dtype=np.float64).reshape(-1)


def steady_state_forces(
    tire: TireParameters,
    fz: npt.ArrayLike,
    kappa: npt.ArrayLike,
    alpha: npt.ArrayLike,
    gamma: npt.ArrayLike,
    vx: npt.ArrayLike,
    *,
    pressure: npt.ArrayLike | None = None,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Steady-state forces and moment of any version, vectorised over broadcastable inputs.

    Evaluates :func:`tire_forces` (MF 5.2: :func:`plant.tire.mf52_forces`, MF 6.x:
    :func:`plant.tire.mf6x_forces`) at every element of ``np.broadcast_arrays(...)``.

    Parameters
    ----------
    tire : TireParameters
        Tire coefficients.
    fz : array_like
        Vertical load (N).
    kappa : array_like
        Longitudinal slip ``-Vsx/|Vx|`` (-).
    alpha : array_like
        Slip angle (rad).
    gamma : array_like
        Inclination angle (rad).
    vx : array_like
        Longitudinal wheel-centre speed (m/s).
    pressure : array_like, optional
        Inflation pressure (Pa), MF 6.x only; saturated to [PRESMIN, PRESMAX] as MFeval does
        with a pressure input. Default: the tire's INFLPRES.

    Returns
    -------
    fx, fy, mz : numpy.ndarray
        float64 arrays of the broadcast shape: longitudinal force (N), lateral force (N),
        self-aligning moment (N m), ISO-W. Scalar inputs give 0-d arrays (``float(fx)``).

    Raises
    ------
    ValueError
        If a pressure is given for an MF 5.2 tire (no pressure terms) or is not finite.
    """
    inputs = [fz, kappa, alpha, gamma, vx]
    if pressure is not None:
        if not tire.is_mf6x:
            raise ValueError(
                f"pressure: {tire.version} has no pressure terms; an MF 6.1 / 6.2 tire is needed"
            )
        pressure_arr = np.asarray(pressure, dtype=np.float64)
        if not np.all(np.isfinite(pressure_arr)):
            raise ValueError("pressure must be finite (Pa)")
        inputs.append(pressure_arr)
    arrays = np.broadcast_arrays(*(np.asarray(x, dtype=np.float64) for x in inputs))
    shape = arrays[0].shape
    flat = [_flat(a) for a in arrays]
    out = np.empty((3, flat[0].shape[0]), dtype=np.float64)
    p = tire.as_array()
    if pressure is None:
        _forces_loop(p, flat[0], flat[1], flat[2], flat[3], flat[4], out)
    else:
        _forces_loop_at_pressure(p, flat[0], flat[1], flat[2], flat[3], flat[4], flat[5], out)
    return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)


def cornering_stiffness(tire: TireParameters, fz: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Cornering stiffness magnitude |Kya| at zero camber, eq. (4.E25), any version.

    Parameters
    ----------
    tire : TireParameters
        Tire coefficients (LKY and LFZO included; MF 6.x at its INFLPRES).
    fz : array_like
        Vertical load (N), saturated like the force kernel.

    Returns
    -------
    numpy.ndarray
        |dFy0/dalpha_y| at alpha_y = 0 (N/rad), float64, shape of ``fz`` (0-d for a scalar).
    """
    p = tire.as_array()
    fz_arr = np.asarray(fz, dtype=np.float64)
    flat = _flat(fz_arr)
    out = np.array([tire_cornering_stiffness(p, float(f)) for f in flat], dtype=np.float64)
    return out.reshape(fz_arr.shape)


def rolling_resistance_lever_m(tire: TireParameters, fz: float) -> float:
    """Rolling-resistance lever ``-My / Fz`` (m) of slow forward rolling at load ``fz``, no Fx.

    The constant of a feed-forward ``M = lever Fz``: MF 5.2 ``R0 QSY1`` (independent of the
    load); MF 6.x ``R0 QSY1 (Fz0/Fz) (Fz/Fz0)^QSY7 (p/NOMPRES)^QSY8`` from (A48), which depends
    on the load through QSY7, hence evaluated at the load the feed-forward is used around
    (e.g. the static wheel load).

    Parameters
    ----------
    tire : TireParameters
        Tire coefficients.
    fz : float
        Vertical load (N), > 0.

    Returns
    -------
    float
        Lever arm (m).

    Raises
    ------
    ValueError
        If ``fz`` is not positive and finite.
    """
    if not (0.0 < fz < np.inf):
        raise ValueError(f"fz must be positive and finite (N), got {fz!r}")
    if not tire.is_mf6x:
        return float(tire.unloaded_radius_m * tire.QSY1)
    fz0 = tire.FNOMIN
    pressure = min(max(tire.INFLPRES, tire.PRESMIN), tire.PRESMAX)
    load_pressure = (fz / fz0) ** tire.QSY7 * (pressure / tire.NOMPRES) ** tire.QSY8
    return float(tire.UNLOADED_RADIUS * tire.QSY1 * tire.LMY * (fz0 / fz) * load_pressure)
