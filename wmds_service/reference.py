"""The reference motion: the simulated vehicle's motion that the WMDS has to render.

Every scenario source (paper maneuvers, SUMO, highway-env, uploaded trajectories) turns its
input into one :class:`ReferenceMotion`, sampled at the simulation step. The motion cueing
algorithm reads only the 6-DOF fields (translational accelerations and angular rates /
accelerations in the vehicle frame); the pose fields are kept for plots and reports.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

# name -> unit of every per-sample signal of a ReferenceMotion
SIGNAL_UNITS: dict[str, str] = {
    "t_s": "s",
    "x_m": "m",
    "y_m": "m",
    "yaw_rad": "rad",
    "speed_m_s": "m/s",
    "ax_m_s2": "m/s^2",
    "ay_m_s2": "m/s^2",
    "az_m_s2": "m/s^2",
    "roll_rad": "rad",
    "pitch_rad": "rad",
    "roll_rate_rad_s": "rad/s",
    "pitch_rate_rad_s": "rad/s",
    "yaw_rate_rad_s": "rad/s",
    "roll_acc_rad_s2": "rad/s^2",
    "pitch_acc_rad_s2": "rad/s^2",
    "yaw_acc_rad_s2": "rad/s^2",
}


@dataclass(frozen=True, slots=True, kw_only=True)
class ReferenceMotion:
    """Vehicle motion sampled on a uniform time grid.

    All arrays have shape ``(n,)`` and the same length. Accelerations are in the vehicle
    frame (x forward, y left, z up; ISO 8855): ``ax_m_s2`` and ``ay_m_s2`` are the planar
    acceleration of the vehicle's reference point expressed in its own frame, i.e. for a
    path with curvature kappa at speed v: ``ax = dv/dt``, ``ay = v**2 * kappa``.
    """

    name: str
    source: str
    description: str
    dt_s: float
    t_s: FloatArray
    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    speed_m_s: FloatArray
    ax_m_s2: FloatArray
    ay_m_s2: FloatArray
    yaw_rate_rad_s: FloatArray
    yaw_acc_rad_s2: FloatArray
    az_m_s2: FloatArray = field(default_factory=lambda: np.zeros(0))
    roll_rad: FloatArray = field(default_factory=lambda: np.zeros(0))
    pitch_rad: FloatArray = field(default_factory=lambda: np.zeros(0))
    roll_rate_rad_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    pitch_rate_rad_s: FloatArray = field(default_factory=lambda: np.zeros(0))
    roll_acc_rad_s2: FloatArray = field(default_factory=lambda: np.zeros(0))
    pitch_acc_rad_s2: FloatArray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        n = self.t_s.shape[0]
        if n < 2:
            raise ValueError(f"reference '{self.name}': needs at least 2 samples, got {n}")
        for name in SIGNAL_UNITS:
            arr = getattr(self, name)
            if arr.shape[0] == 0:
                # optional roll/pitch/heave channels default to zero (flat road)
                object.__setattr__(self, name, np.zeros(n))
                arr = getattr(self, name)
            if arr.shape != (n,):
                raise ValueError(
                    f"reference '{self.name}': signal '{name}' has shape {arr.shape}, "
                    f"expected ({n},)"
                )
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"reference '{self.name}': signal '{name}' has non-finite values")
            arr.setflags(write=False)
        if not np.allclose(np.diff(self.t_s), self.dt_s, rtol=1e-6, atol=1e-9):
            raise ValueError(f"reference '{self.name}': time grid is not uniform at dt={self.dt_s}")

    @property
    def n_samples(self) -> int:
        return int(self.t_s.shape[0])

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1] - self.t_s[0])

    def truncated(self, duration_s: float) -> ReferenceMotion:
        """The first ``duration_s`` seconds of this reference."""
        n = min(self.n_samples, int(round(duration_s / self.dt_s)) + 1)
        kw = {name: getattr(self, name)[:n].copy() for name in SIGNAL_UNITS}
        return ReferenceMotion(
            name=self.name, source=self.source, description=self.description,
            dt_s=self.dt_s, **kw,
        )
