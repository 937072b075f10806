"""Wheel loads and force distribution with equal friction utilisation (paper §3.2, Fig. 5).

Wheel loads: the three-point support is statically determinate, so Newton's law at CG height
h gives them exactly: sum Fz = m g, sum Fz x_i = -m h ax, sum Fz y_i = -m h ay.

Distribution: the planar force (Fx, Fy) and yaw moment Mz must be produced by three wheel force
vectors F_i (6 unknowns, 3 equations). Every weighted minimum-norm solution
``F_i = c_i A_i^T lambda`` with ``sum_i c_i A_i A_i^T lambda = b`` meets the three equations
exactly. The weights are iterated, ``c_i <- Fz_i / |A_i^T lambda|`` (a Lawson-type
reweighting), which drives the utilisations ``|F_i| / Fz_i`` toward a common value, and the
iterate with the lowest maximum utilisation is kept: the min-max ("largest equal friction
reserve") distribution. Where the demand allows it all three utilisations are equal; when a
wheel sits near the instantaneous centre of the demanded motion (large yaw moment, little
force) loading it up to the others' utilisation would raise the maximum, and it stays below.
If the maximum exceeds the friction limit, all forces are scaled down together.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel

FloatArray = NDArray[np.float64]
MIN_WEIGHT_RATIO = 1e-6


@kernel
def wheel_loads(
    ax: float, ay: float, m: float, g: float, h: float, load_inv: FloatArray, out: FloatArray
) -> None:
    """Newton wheel loads [N] for CG acceleration (ax, ay) [m/s², platform frame]."""
    b0 = m * g
    b1 = -m * h * ax
    b2 = -m * h * ay
    for i in range(3):
        out[i] = load_inv[3 * i] * b0 + load_inv[3 * i + 1] * b1 + load_inv[3 * i + 2] * b2


@kernel
def _solve3(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """Solve the 3x3 system a @ out = b (a row-major, 9 entries) by Cramer's rule."""
    det = (a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6])
           + a[2] * (a[3] * a[7] - a[4] * a[6]))
    d0 = (b[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (b[1] * a[8] - a[5] * b[2])
          + a[2] * (b[1] * a[7] - a[4] * b[2]))
    d1 = (a[0] * (b[1] * a[8] - a[5] * b[2]) - b[0] * (a[3] * a[8] - a[5] * a[6])
          + a[2] * (a[3] * b[2] - b[1] * a[6]))
    d2 = (a[0] * (a[4] * b[2] - b[1] * a[7]) - a[1] * (a[3] * b[2] - b[1] * a[6])
          + b[0] * (a[3] * a[7] - a[4] * a[6]))
    out[0] = d0 / det
    out[1] = d1 / det
    out[2] = d2 / det


@kernel
def distribute_forces(
    fx: float, fy: float, mz: float, fz: FloatArray, wx: FloatArray, wy: FloatArray,
    iterations: int, mu_limit: float, f_out: FloatArray,
) -> float:
    """Distribute (fx, fy) [N] and mz [N m] over three wheels at (wx, wy) [m].

    Parameters
    ----------
    fz : (3,) wheel loads [N] (weights of the friction utilisation)
    f_out : (6,) receives (Fx_0, Fy_0, Fx_1, Fy_1, Fx_2, Fy_2) [N], platform frame
    Returns the demanded utilisation max_i |F_i|/Fz_i before the friction-limit cap.
    """
    b = np.empty(3)
    b[0] = fx
    b[1] = fy
    b[2] = mz
    lam = np.zeros(3)
    gmat = np.empty(9)
    c = np.empty(3)
    fzs = np.empty(3)
    fz_floor = 1e-3 * (abs(fz[0]) + abs(fz[1]) + abs(fz[2])) + 1e-9
    for i in range(3):
        fzs[i] = fz[i] if fz[i] > fz_floor else fz_floor
        c[i] = fzs[i]
    if abs(fx) + abs(fy) + abs(mz) < 1e-12:
        for j in range(6):
            f_out[j] = 0.0
        return 0.0
    best = np.empty(6)
    util = np.inf
    for _ in range(iterations + 1):
        for j in range(9):
            gmat[j] = 0.0
        for i in range(3):
            x = wx[i]
            y = wy[i]
            gmat[0] += c[i]
            gmat[2] += -c[i] * y
            gmat[4] += c[i]
            gmat[5] += c[i] * x
            gmat[8] += c[i] * (x * x + y * y)
        gmat[6] = gmat[2]
        gmat[7] = gmat[5]
        _solve3(gmat, b, lam)
        it_util = 0.0
        for i in range(3):
            px = lam[0] - wy[i] * lam[2]
            py = lam[1] + wx[i] * lam[2]
            f_out[2 * i] = c[i] * px
            f_out[2 * i + 1] = c[i] * py
            mu = c[i] * math.sqrt(px * px + py * py) / fzs[i]
            if mu > it_util:
                it_util = mu
            n = math.sqrt(px * px + py * py)
            c[i] = fzs[i] / n if n > 1e-12 else c[i] * 1e3
        if it_util < util:
            util = it_util
            for j in range(6):
                best[j] = f_out[j]
        cmax = max(c[0], max(c[1], c[2]))
        for i in range(3):
            # bounded weight ratio keeps the 3x3 system well conditioned
            c[i] = max(c[i] / cmax, MIN_WEIGHT_RATIO)
    for j in range(6):
        f_out[j] = best[j]
    if util > mu_limit:
        s = mu_limit / util
        for j in range(6):
            f_out[j] *= s
    return util
