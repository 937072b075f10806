"""The planar rigid platform (SPEC §2): total mass 1200 kg, the yaw inertia of the wheel point
masses 945 kg m² (paper Table 2); the steer units' own inertia turns with their motors."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import P

FloatArray = NDArray[np.float64]


@inline_kernel
def platform_acc(
    p: FloatArray, cos_psi: float, sin_psi: float, fbx_sum: float, fby_sum: float,
    mz_sum: float,
) -> tuple[float, float, float, float, float]:
    """Newton-Euler of the platform from the summed horizontal tire forces ``fbx_sum,
    fby_sum`` [N, platform frame] and yaw moment ``mz_sum`` [N m]: (ax, ay [m/s², platform
    frame], psi_dd [rad/s²], ax, ay [m/s², earth frame])."""
    m = p[P.MASS]
    axb = fbx_sum / m
    ayb = fby_sum / m
    psi_dd = mz_sum / p[P.IZZ_PLATFORM]
    return (axb, ayb, psi_dd, cos_psi * axb - sin_psi * ayb, sin_psi * axb + cos_psi * ayb)
