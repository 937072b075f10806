"""The plant's integrator, kept apart from the model: one semi-implicit (symplectic) Euler
step of the mechanical degrees of freedom.

Velocities advance with the accelerations the model computed at the current configuration,
then positions with the new velocities (SPEC §2: plain explicit Euler on the stiff tire and
suspension springs drifts). The model's first-order states (tire relaxation, motor currents,
servo integrators) are discretised exactly or implicitly by the model itself.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel
from plant.layout import N_WHEELS, A, X

FloatArray = NDArray[np.float64]


@inline_kernel
def semi_implicit_euler(x: FloatArray, acc: FloatArray, dt: float, x_new: FloatArray) -> None:
    """Advance the mechanical states of ``x`` (X.N,) by ``dt`` [s] with the accelerations
    ``acc`` (A.N,) into ``x_new``; the other entries of ``x_new`` are left as they are."""
    vx_new = x[X.VEL_X] + acc[A.VEL_X] * dt
    vy_new = x[X.VEL_Y] + acc[A.VEL_Y] * dt
    r_new = x[X.YAW_RATE] + acc[A.YAW] * dt
    x_new[X.VEL_X] = vx_new
    x_new[X.VEL_Y] = vy_new
    x_new[X.YAW_RATE] = r_new
    x_new[X.POS_X] = x[X.POS_X] + vx_new * dt
    x_new[X.POS_Y] = x[X.POS_Y] + vy_new * dt
    x_new[X.PSI] = x[X.PSI] + r_new * dt
    for i in range(N_WHEELS):
        x_new[X.OMEGA + i] = x[X.OMEGA + i] + acc[A.OMEGA + i] * dt  # spin angle not kept
        dd_new = x[X.DELTA_RATE + i] + acc[A.STEER + i] * dt
        x_new[X.DELTA_RATE + i] = dd_new
        x_new[X.DELTA + i] = x[X.DELTA + i] + dd_new * dt
        zud_new = x[X.ZU_RATE + i] + acc[A.ZU + i] * dt
        x_new[X.ZU_RATE + i] = zud_new
        x_new[X.ZU + i] = x[X.ZU + i] + zud_new * dt
    hr = x[X.HEAVE_RATE] + acc[A.HEAVE] * dt
    rr = x[X.ROLL_RATE] + acc[A.ROLL] * dt
    pr = x[X.PITCH_RATE] + acc[A.PITCH] * dt
    x_new[X.HEAVE_RATE] = hr
    x_new[X.ROLL_RATE] = rr
    x_new[X.PITCH_RATE] = pr
    x_new[X.HEAVE] = x[X.HEAVE] + hr * dt
    x_new[X.ROLL] = x[X.ROLL] + rr * dt
    x_new[X.PITCH] = x[X.PITCH] + pr * dt
