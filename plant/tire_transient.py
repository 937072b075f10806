"""Tire transients and forces at the contact patch (SPEC §2).

The Magic Formula of the tire file (MF 5.2 or MF 6.1 / 6.2, :mod:`plant.tire`) is evaluated
on the transient slips kappa', alpha' of a first-order relaxation, sigma ds/dt + |Vx| s =
slip velocity, updated implicitly: slip stays finite at standstill (the tread then acts as a
spring). Below ``tire.low_speed_fade_m_s`` an extra damping force proportional to the slip
velocity fades in (raised cosine) to damp the tread mode.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import P
from plant.tire import tire_forces, tire_relaxation_lengths, tire_rolling_resistance_moment

FloatArray = NDArray[np.float64]

SLIP_STATE_LIMIT = 1.5  # |kappa'|, |alpha'| bound (the .tir KPU/ALP ranges are +-1.5)
MIN_RELAXATION_M = 1e-3  # keeps the implicit relaxation update defined for a lifted wheel


@inline_kernel
def clip(v: float, lo: float, hi: float) -> float:
    """``v`` limited to [lo, hi]."""
    return lo if v < lo else (hi if v > hi else v)


@inline_kernel
def low_speed_fade(speed: float, v_fade: float) -> float:
    """1 at standstill, 0 from ``v_fade`` on, raised cosine in between (C1-smooth)."""
    if speed >= v_fade:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * speed / v_fade))


@inline_kernel
def transient_slips(
    tp: FloatArray, fz: float, kappa_t: float, alpha_t: float, vcx: float, vsx: float,
    vcy: float, dt: float,
) -> tuple[float, float]:
    """The transient slips (kappa' [-], alpha' [rad]) after one implicit relaxation step
    from (``kappa_t``, ``alpha_t``), at load ``fz`` [N], contact-point velocity ``vcx, vcy``
    [m/s, wheel frame] and longitudinal slip velocity ``vsx`` = vcx - omega r [m/s]."""
    sig_k, sig_a = tire_relaxation_lengths(tp, fz)
    if sig_k < MIN_RELAXATION_M:
        sig_k = MIN_RELAXATION_M
    if sig_a < MIN_RELAXATION_M:
        sig_a = MIN_RELAXATION_M
    avx = abs(vcx)
    kappa_new = (sig_k * kappa_t / dt - vsx) / (sig_k / dt + avx)
    alpha_new = (sig_a * alpha_t / dt + vcy) / (sig_a / dt + avx)
    return (clip(kappa_new, -SLIP_STATE_LIMIT, SLIP_STATE_LIMIT),
            clip(alpha_new, -SLIP_STATE_LIMIT, SLIP_STATE_LIMIT))


@inline_kernel
def contact_forces(
    p: FloatArray, tp: FloatArray, fz: float, kappa_t: float, alpha_t: float, vcx: float,
    vsx: float, vcy: float, fade: float,
) -> tuple[float, float, float, float]:
    """Tire forces in the wheel frame (ISO-W): (Fx, Fy [N], Mz aligning, My rolling
    resistance [N m]) from the transient slips, with the low-speed damping weighted by
    ``fade`` (:func:`low_speed_fade`) and the load. A lifted wheel (fz = 0) gives nothing."""
    if not fz > 0.0:
        return 0.0, 0.0, 0.0, 0.0
    fx, fy, mz = tire_forces(tp, fz, kappa_t, alpha_t, 0.0, vcx)
    my = tire_rolling_resistance_moment(tp, fz, fx, vcx)
    ft0 = p[P.FZ_STATIC]
    load = fz / ft0 if fz < ft0 else 1.0
    w = fade * load
    fx -= p[P.C_LOW_X] * w * vsx
    fy -= p[P.C_LOW_Y] * w * vcy
    return fx, fy, mz, my
