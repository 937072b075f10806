"""The paper's test maneuvers (§4.1, Tables 5 and 6) as analytic reference motions.

Each maneuver is a longitudinal acceleration profile a(t) and a path curvature profile
kappa(s) over the arc length s. Both are made smooth enough to be physical:

* acceleration changes follow raised-cosine ramps (``ACCEL_RAMP_S``), so the longitudinal
  jerk is bounded by pi/2 * 4 m/s² / 0.8 s = 7.9 m/s³;
* curvature changes follow raised-cosine transitions over a length chosen so that the
  lateral jerk v³ dkappa/ds stays within ``LATERAL_JERK_LIMIT`` (a clothoid-like spiral
  with continuous yaw acceleration).

From v(t), s(t), kappa(s): ay = v² kappa, yaw rate = v kappa,
yaw acceleration = a kappa + v² dkappa/ds. Roll, pitch and heave are zero (flat road).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np
from numpy.typing import NDArray

from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import ScenarioError, ScenarioInfo

FloatArray = NDArray[np.float64]

ACCEL_RAMP_S = 0.8  # s, raised-cosine ramp of every acceleration change
LATERAL_JERK_LIMIT = 8.0  # m/s³, peak lateral jerk in curvature transitions
CORNER_RADIUS_M = 25.0  # paper Tables 5 and 6


def _smooth_step(xi: FloatArray) -> FloatArray:
    """0 -> 1 raised cosine on [0, 1], clipped outside."""
    x = np.clip(xi, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * x))


def _smooth_step_slope(xi: FloatArray) -> FloatArray:
    x = np.clip(xi, 0.0, 1.0)
    inside = (xi > 0.0) & (xi < 1.0)
    return np.where(inside, 0.5 * np.pi * np.sin(np.pi * x), 0.0)


def _piecewise_smooth(
    u: FloatArray, knots: list[tuple[float, float, float]]
) -> tuple[FloatArray, FloatArray]:
    """Sum of raised-cosine steps: each knot (start, length, change). Returns value, slope."""
    val = np.zeros_like(u)
    slope = np.zeros_like(u)
    for start, length, change in knots:
        xi = (u - start) / length
        val += change * _smooth_step(xi)
        slope += change * _smooth_step_slope(xi) / length
    return val, slope


def build_reference(
    *, name: str, description: str, dt_s: float, duration_s: float, v0_m_s: float,
    accel_knots: list[tuple[float, float, float]],
    curvature: Callable[[FloatArray], tuple[FloatArray, FloatArray]],
) -> ReferenceMotion:
    """Reference motion from acceleration knots (time, ramp length, change in m/s²) and a
    curvature profile ``curvature(s) -> (kappa [1/m], dkappa/ds [1/m²])``."""
    n = int(round(duration_s / dt_s)) + 1
    t: FloatArray = np.arange(n, dtype=np.float64) * dt_s
    ax, _ = _piecewise_smooth(t, accel_knots)
    # trapezoidal integration; clamp tiny negative speeds from round-off at the stop
    v = v0_m_s + np.concatenate(([0.0], np.cumsum(0.5 * (ax[1:] + ax[:-1]) * dt_s)))
    v = np.where(np.abs(v) < 1e-9, 0.0, v)
    s = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt_s)))
    kappa, dkappa = curvature(s)
    yaw_rate = v * kappa
    yaw = np.concatenate(([0.0], np.cumsum(0.5 * (yaw_rate[1:] + yaw_rate[:-1]) * dt_s)))
    x = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] * np.cos(yaw[1:]) + v[:-1]
                                                * np.cos(yaw[:-1])) * dt_s)))
    y = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] * np.sin(yaw[1:]) + v[:-1]
                                                * np.sin(yaw[:-1])) * dt_s)))
    return ReferenceMotion(
        name=name, source="paper", description=description, dt_s=dt_s, t_s=t,
        x_m=x, y_m=y, yaw_rad=yaw, speed_m_s=v, ax_m_s2=ax, ay_m_s2=v * v * kappa,
        yaw_rate_rad_s=yaw_rate, yaw_acc_rad_s2=ax * kappa + v * v * dkappa,
    )


def _transition_length(v: float, dkappa_total: float) -> float:
    """Length of a raised-cosine curvature change keeping v³ dkappa/ds <= the jerk limit."""
    return max(1.0, 0.5 * math.pi * v**3 * abs(dkappa_total) / LATERAL_JERK_LIMIT)


def tjunction(dt_s: float = 0.001) -> ReferenceMotion:
    """Paper Table 5: 5.3 m/s, brake at 4 m/s² to a stop, stop, 90 deg right turn on a 25 m
    corner while re-accelerating at 4 m/s² to 5.3 m/s."""
    v0, a = 5.3, 4.0
    hold = v0 / a - ACCEL_RAMP_S  # constant part so that the ramps + hold remove v0 exactly
    t_brake = 2.0
    t_stop_end = t_brake + 2 * ACCEL_RAMP_S + hold + 2.0
    knots = [
        (t_brake, ACCEL_RAMP_S, -a), (t_brake + ACCEL_RAMP_S + hold, ACCEL_RAMP_S, a),
        (t_stop_end, ACCEL_RAMP_S, a), (t_stop_end + ACCEL_RAMP_S + hold, ACCEL_RAMP_S, -a),
    ]
    # distance to the stop line: integrate the braking profile on the time grid
    t = np.arange(0.0, t_stop_end, dt_s)
    acc, _ = _piecewise_smooth(t, knots[:2])
    v = v0 + np.concatenate(([0.0], np.cumsum(0.5 * (acc[1:] + acc[:-1]) * dt_s)))
    s_stop = float(np.sum(0.5 * (v[1:] + v[:-1]) * dt_s))
    k = -1.0 / CORNER_RADIUS_M  # right turn
    lt = _transition_length(v0, k)
    # 90 deg: constant arc + two half-weighted transitions turn by pi/2 in total
    arc = 0.5 * math.pi * CORNER_RADIUS_M - lt
    s_in = s_stop + 0.5  # the turn starts just after pulling away

    def curvature(s: FloatArray) -> tuple[FloatArray, FloatArray]:
        return _piecewise_smooth(s, [(s_in, lt, k), (s_in + lt + arc, lt, -k)])

    return build_reference(
        name="tjunction", description="paper Table 5: brake to a stop, 90 deg right turn "
        "on a 25 m corner while re-accelerating", dt_s=dt_s,
        duration_s=t_stop_end + 12.0, v0_m_s=v0, accel_knots=knots, curvature=curvature,
    )


H8_DESIGN_SPEED_M_S = 12.2  # paper Table 6; the path is the same at every speed (Fig. 14)


def horizontal8(speed_m_s: float = 12.2, duration_s: float = 60.0,
                dt_s: float = 0.001, name: str = "horizontal8") -> ReferenceMotion:
    """Paper Table 6: figure eight of two 25 m circles at constant speed, starting at the
    crossing point (straight), alternating left and right laps. The curvature transitions
    are laid out for 12.2 m/s, so the slow variant drives the same path (paper Fig. 14)."""
    k = 1.0 / CORNER_RADIUS_M
    lt_half = _transition_length(H8_DESIGN_SPEED_M_S, k)  # 0 -> +k at the start
    lt_full = _transition_length(H8_DESIGN_SPEED_M_S, 2 * k)  # +k -> -k between the loops
    lap = 2.0 * math.pi * CORNER_RADIUS_M
    knots = [(0.0, lt_half, k)]
    s_pos = lt_half + lap - 0.5 * lt_half - 0.5 * lt_full
    sign = -1.0
    total = speed_m_s * duration_s + lap
    while s_pos < total:
        knots.append((s_pos, lt_full, 2 * k * sign))
        s_pos += lt_full + lap - lt_full
        sign = -sign

    def curvature(s: FloatArray) -> tuple[FloatArray, FloatArray]:
        return _piecewise_smooth(s, knots)

    return build_reference(
        name=name, description=f"paper Table 6: figure eight, two 25 m circles at "
        f"{speed_m_s} m/s", dt_s=dt_s, duration_s=duration_s, v0_m_s=speed_m_s,
        accel_knots=[], curvature=curvature,
    )


def standstill(dt_s: float = 0.001) -> ReferenceMotion:
    """Zero motion for 10 s (sanity check: the base must stay put)."""
    return build_reference(
        name="standstill", description="no motion for 10 s (sanity check)", dt_s=dt_s,
        duration_s=10.0, v0_m_s=0.0, accel_knots=[],
        curvature=lambda s: (np.zeros_like(s), np.zeros_like(s)),
    )


PAPER_SCENARIOS: dict[str, ScenarioInfo] = {
    "tjunction": ScenarioInfo(name="tjunction", source="paper", duration_s=18.125,
                              description="paper Table 5 T-junction: stop, 90 deg right "
                              "turn on 25 m while accelerating", cueing_on_by_default=False),
    "horizontal8": ScenarioInfo(name="horizontal8", source="paper", duration_s=60.0,
                                description="paper Table 6 horizontal-8, 25 m circles, "
                                "12.2 m/s (ay 6 m/s^2)", cueing_on_by_default=False),
    "horizontal8-slow": ScenarioInfo(name="horizontal8-slow", source="paper", duration_s=60.0,
                                     description="horizontal-8 at 7.1 m/s (ay 2 m/s^2), paper "
                                     "Fig. 14", cueing_on_by_default=False),
    "standstill": ScenarioInfo(name="standstill", source="paper", duration_s=10.0,
                               description="zero motion for 10 s (sanity)",
                               cueing_on_by_default=False),
}


_BUILDERS: dict[str, Callable[[float], ReferenceMotion]] = {
    "tjunction": tjunction,
    "horizontal8": lambda dt_s: horizontal8(12.2, 60.0, dt_s),
    "horizontal8-slow": lambda dt_s: horizontal8(7.1, 60.0, dt_s, name="horizontal8-slow"),
    "standstill": standstill,
}


def build_paper_reference(name: str, dt_s: float) -> ReferenceMotion:
    """The reference of paper maneuver ``name`` (a key of :data:`PAPER_SCENARIOS`) at step
    ``dt_s`` (s).

    Raises
    ------
    ScenarioError
        Unknown name (the message lists the paper maneuvers).
    """
    try:
        builder = _BUILDERS[name]
    except KeyError:
        raise ScenarioError(f"unknown paper scenario '{name}' "
                            f"(known: {', '.join(PAPER_SCENARIOS)})") from None
    return builder(dt_s)


class PaperSource:
    """The paper's maneuvers as a scenario source (analytic, the seed is not used)."""

    kind = "paper"
    scenarios: Mapping[str, ScenarioInfo] = PAPER_SCENARIOS

    def reference(self, key: str, dt_s: float, seed: int = 0) -> ReferenceMotion:
        return build_paper_reference(key, dt_s)


PAPER_SOURCE = PaperSource()
