"""Vertical dynamics (SPEC §2, paper §3.3.3): a sprung body (heave, roll, pitch) on three
body springs/dampers over three unsprung wheels on the tire's vertical spring/damper.

The horizontal tire forces act at ground level; the roll/pitch moment they put on the body
is the whole-system CG height times their sum, plus the sprung body's gravity moment when it
rolls/pitches. The three-point support is statically determinate, so steady loads follow
Newton's law (tested).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import P, X

FloatArray = NDArray[np.float64]


@inline_kernel
def corner_vertical(x: FloatArray, p: FloatArray, i: int, g: float) -> tuple[float, float, float]:
    """Corner ``i``: body-spring force between the body corner and the unsprung mass [N, up on
    the body], tire load Fz [N, >= 0: a lifted wheel carries nothing] and the unsprung mass's
    vertical acceleration [m/s²]; ``g`` gravity [m/s²]."""
    wx = p[P.WHEEL_X + i]
    wy = p[P.WHEEL_Y + i]
    m_u = p[P.M_UNSPRUNG]
    zb = x[X.HEAVE] + wy * x[X.ROLL] - wx * x[X.PITCH]
    zbd = x[X.HEAVE_RATE] + wy * x[X.ROLL_RATE] - wx * x[X.PITCH_RATE]
    zu = x[X.ZU + i]
    zud = x[X.ZU_RATE + i]
    fs0 = p[P.M_SPRUNG] * g / 3.0  # static body-spring force per corner
    f_spring = fs0 + p[P.K_BODY] * (zu - zb) + p[P.C_BODY] * (zud - zbd)
    fz = p[P.FZ_STATIC] - p[P.K_TIRE] * zu - p[P.C_TIRE] * zud
    if fz < 0.0:
        fz = 0.0
    zu_acc = (fz - f_spring - m_u * g) / m_u
    return f_spring, fz, zu_acc


@inline_kernel
def sprung_body_acc(
    x: FloatArray, p: FloatArray, g: float, heave_force: float, roll_moment: float,
    pitch_moment: float, fbx_sum: float, fby_sum: float,
) -> tuple[float, float, float]:
    """Heave [m/s²], roll and pitch [rad/s²] accelerations of the sprung body from the summed
    body-spring force and its roll/pitch moments, and the summed horizontal tire forces
    ``fbx_sum, fby_sum`` [N, platform frame] acting at ground level."""
    m_s = p[P.M_SPRUNG]
    h_cg = p[P.H_CG]
    gm = m_s * g * p[P.H_SPRUNG]
    heave_acc = (heave_force - m_s * g) / m_s
    roll_acc = (roll_moment + h_cg * fby_sum + gm * x[X.ROLL]) / p[P.I_ROLL]
    pitch_acc = (pitch_moment - h_cg * fbx_sum + gm * x[X.PITCH]) / p[P.I_ROLL]
    return heave_acc, roll_acc, pitch_acc
