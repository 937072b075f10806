"""The scripted reversing into a kerbside parking space (SUMO does not reverse road vehicles).

Geometry: from the stop beside the gap the car reverses along an S-shaped path whose
curvature, as a function of the distance reversed ``u``, is a full sine period,
``kappa(u) = -kappa_max * sin(2 pi u / U)``: first steered to the right (the rear swings
toward the kerb), then to the left, ending parallel to the road ``lateral_offset_m`` to
the right of where it stopped. ``kappa_max`` is solved so that the end point lies exactly at
that offset; with the defaults (10 m reversed, 2.7 m to the right) it is 0.175 1/m, a 5.7 m
turning radius, close to a passenger car's smallest. Curvature follows the sign convention
of :mod:`.path_reference` (``dtheta/ds`` along the signed distance ``s`` on the vehicle's
x axis, left positive), so while reversing (``s`` decreasing) a negative curvature turns the
nose to the left.

Speed: a trapezoid, ``-accel`` to ``-max_speed`` and back to rest, covering exactly the
reversed length, starting ``prep_s`` after SUMO's decision that the lane behind is clear
(the driver engages reverse); the common speed filter smooths its corners.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from wmds_service.scenarios.path_reference import SmoothPath, smooth_path

FloatArray = NDArray[np.float64]
_N_POINTS = 401
_PATH_SIGMA_M = 0.3
#: The scripted trace holds zero speed this long after the manoeuvre (s).
_HOLD_S = 120.0


@dataclass(frozen=True, slots=True, kw_only=True)
class ReverseParkScript:
    """Parameters of the scripted reversing manoeuvre.

    Attributes
    ----------
    lateral_offset_m : float
        Lane centre to parking-space centre, to the right (m).
    reverse_length_m : float
        Arc length reversed (m).
    max_speed_m_s : float
        Largest reversing speed (m/s, positive number).
    accel_m_s2 : float
        Speed ramp up and down (m/s^2).
    min_wait_s : float
        Standstill at the stop before SUMO's traffic is checked (s).
    prep_s : float
        From the decision to reverse to the first movement (s): the driver engages
        reverse and looks back. At 1.5 s (6 speed-filter sigmas) no reversing speed leaks
        to before the decision.
    clear_behind_m : float
        No other vehicle may be this close behind on the ego's lane (m).
    """

    lateral_offset_m: float = 2.7
    reverse_length_m: float = 10.0
    max_speed_m_s: float = 1.0
    accel_m_s2: float = 0.5
    min_wait_s: float = 2.0
    prep_s: float = 1.5
    clear_behind_m: float = 60.0

    def kappa_max(self) -> float:
        """Peak curvature (1/m) that puts the end point at the lateral offset."""
        u = np.linspace(0.0, self.reverse_length_m, _N_POINTS)

        def miss(k: float) -> float:
            return float(self._lateral(u, k)[-1]) - self.lateral_offset_m

        from scipy.optimize import brentq  # lazy: scipy is a large import

        return float(brentq(miss, 1e-6, 2.0 * math.pi / self.reverse_length_m, xtol=1e-12))

    def _heading(self, u: FloatArray, kappa_max: float) -> FloatArray:
        span = self.reverse_length_m
        return kappa_max * span / (2.0 * math.pi) * (1.0 - np.cos(2.0 * math.pi * u / span))

    def _lateral(self, u: FloatArray, kappa_max: float) -> FloatArray:
        """Offset to the right of the stop position (m) after reversing ``u``."""
        from scipy.integrate import cumulative_trapezoid

        return cumulative_trapezoid(np.sin(self._heading(u, kappa_max)), u, initial=0.0)

    def path(self, x_stop_m: float, y_stop_m: float, theta_stop_rad: float
             ) -> tuple[SmoothPath, float]:
        """The reversing path in the world frame, from the stop position.

        Returns
        -------
        path : SmoothPath
            Oriented along the car's x axis (from the parking space to the stop position).
        s_at_stop_m : float
            Arc length of the stop position on ``path`` (m).
        """
        k = self.kappa_max()
        u = np.linspace(0.0, self.reverse_length_m, _N_POINTS)
        th = self._heading(u, k)
        from scipy.integrate import cumulative_trapezoid

        back = cumulative_trapezoid(np.cos(th), u, initial=0.0)  # distance moved backwards
        right = self._lateral(u, k)
        c, s = math.cos(theta_stop_rad), math.sin(theta_stop_rad)
        # world position: stop - back * (forward axis) - right * (left axis)
        px = x_stop_m - back * c + right * s
        py = y_stop_m - back * s - right * c
        pts = np.column_stack((px, py))[::-1]  # in the car's forward direction
        path = smooth_path(pts, sigma_m=_PATH_SIGMA_M, anchor="last")
        # the smoothing tilts the heading at the stop a little (about 2.5 mrad): turn the
        # polyline about the stop point so that the car does not yaw at standstill
        miss = float(path.evaluate(np.array([path.length_m])).theta_rad[0]) - theta_stop_rad
        cm, sm = math.cos(-miss), math.sin(-miss)
        rel = pts - pts[-1]
        pts = pts[-1] + np.column_stack((cm * rel[:, 0] - sm * rel[:, 1],
                                         sm * rel[:, 0] + cm * rel[:, 1]))
        path = smooth_path(pts, sigma_m=_PATH_SIGMA_M, anchor="last")
        return path, path.length_m

    def speed_trace(self, t_decision_s: float) -> tuple[FloatArray, FloatArray]:
        """Signed speed breakpoints (s, m/s) after the decision time (linear in between)."""
        v, a, length = self.max_speed_m_s, self.accel_m_s2, self.reverse_length_m
        t_ramp = v / a
        d_ramp = 0.5 * v * t_ramp
        if 2.0 * d_ramp >= length:  # never reaches max speed: triangle
            t_ramp = math.sqrt(length / a)
            v = a * t_ramp
            d_ramp = 0.5 * length
        t_cruise = (length - 2.0 * d_ramp) / v
        t1 = t_decision_s + self.prep_s
        times = [t1, t1 + t_ramp, t1 + t_ramp + t_cruise, t1 + 2.0 * t_ramp + t_cruise]
        speeds = [0.0, -v, -v, 0.0]
        times = [t_decision_s + 0.5 * self.prep_s, *times, times[-1] + _HOLD_S]
        speeds = [0.0, *speeds, 0.0]
        return np.array(times), np.array(speeds)
