"""The smooth reference builder against closed-form geometry and kinematics."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios._reverse_park import ReverseParkScript
from wmds_service.scenarios.path_reference import (
    concatenate_motions,
    motion_along_path,
    reference_from_path,
    reference_quality,
    smooth_path,
    smooth_speed_profile,
    to_reference,
)


def _arc_polyline(radius: float, turn_rad: float, chord_m: float, lead_m: float) -> np.ndarray:
    """Straight lead-in along +x, a left arc (polygon with ~chord_m chords), lead-out."""
    n = max(2, int(math.ceil(radius * turn_rad / chord_m)))
    phi = np.linspace(0.0, turn_rad, n + 1)
    arc = np.column_stack((radius * np.sin(phi), radius * (1.0 - np.cos(phi))))
    start = np.array([[-lead_m, 0.0]])
    out_dir = np.array([math.cos(turn_rad), math.sin(turn_rad)])
    end = arc[-1] + lead_m * out_dir
    return np.vstack((start, arc, end))


def test_circle_curvature_heading_and_position() -> None:
    radius, turn = 20.0, 1.5 * math.pi
    pts = _arc_polyline(radius, turn, chord_m=1.0, lead_m=40.0)
    path = smooth_path(pts, sigma_m=2.0)
    arc_len = radius * turn
    mid = np.linspace(40.0 + 10.0, 40.0 + arc_len - 10.0, 50)
    ps = path.evaluate(mid)
    # polygon with 1 m chords: curvature of the circle to 0.1 %
    np.testing.assert_allclose(ps.kappa_1_m, 1.0 / radius, rtol=1e-3)
    np.testing.assert_allclose(ps.dkappa_1_m2, 0.0, atol=1e-5)
    # the whole turn is kept exactly
    ends = path.evaluate(np.array([path.s_min_m, path.s_max_m])).theta_rad
    assert ends[1] - ends[0] == pytest.approx(turn, abs=1e-9)
    # on the circle within a few cm (chord sagitta 1/(8R) = 6 mm, the corner cutting at
    # the arc's ends and the mean-offset placement)
    dist = np.hypot(ps.x_m, ps.y_m - radius)
    np.testing.assert_allclose(dist, radius, atol=0.05)


def test_sharp_corner_spreads_the_turn_as_a_gaussian() -> None:
    sigma = 2.0
    pts = np.array([[0.0, 0.0], [50.0, 0.0], [50.0, 50.0]])
    path = smooth_path(pts, sigma_m=sigma)
    s = np.linspace(20.0, 80.0, 6001)
    ps = path.evaluate(s)
    gauss = (math.pi / 2) / (sigma * math.sqrt(2 * math.pi)) * np.exp(
        -0.5 * ((s - 50.0) / sigma) ** 2)
    np.testing.assert_allclose(ps.kappa_1_m, gauss, atol=1e-6)
    # slope of the curvature: central difference of kappa
    fd = np.gradient(ps.kappa_1_m, s)
    np.testing.assert_allclose(ps.dkappa_1_m2[1:-1], fd[1:-1], atol=1e-5)
    # heading is the integral of the curvature; arc length is exact (unit tangent)
    th = path.evaluate(np.array([0.0, 100.0])).theta_rad
    assert th[1] - th[0] == pytest.approx(math.pi / 2, abs=1e-9)
    dx, dy = np.diff(ps.x_m), np.diff(ps.y_m)
    assert float(np.sum(np.hypot(dx, dy))) == pytest.approx(60.0, rel=1e-6)


def test_straight_path_is_exact() -> None:
    a = math.radians(30.0)
    pts = np.array([[3.0, 4.0], [3.0 + 100 * math.cos(a), 4.0 + 100 * math.sin(a)]])
    path = smooth_path(pts, sigma_m=2.0)
    s = np.linspace(-10.0, 110.0, 121)
    ps = path.evaluate(s)
    np.testing.assert_allclose(ps.x_m, 3.0 + s * math.cos(a), atol=1e-9)
    np.testing.assert_allclose(ps.y_m, 4.0 + s * math.sin(a), atol=1e-9)
    np.testing.assert_allclose(ps.theta_rad, a, atol=1e-12)
    np.testing.assert_allclose(ps.kappa_1_m, 0.0, atol=1e-12)
    with pytest.raises(ValueError, match="outside the path"):
        path.evaluate(np.array([path.s_max_m + 1.0]))


def test_speed_filter_is_exact_on_ramps_and_keeps_sign_and_distance() -> None:
    # piecewise-linear stop-and-go trace: steps of 2.5 m/s^2 in the acceleration
    t = np.array([0.0, 2.0, 6.0, 9.0, 14.0, 18.0, 30.0])
    v = np.array([10.0, 10.0, 0.0, 0.0, 6.0, 6.0, 6.0])
    sigma = 0.25
    prof = smooth_speed_profile(t, v, t0_s=0.0, duration_s=30.0, dt_s=0.001, s0_m=5.0,
                                sigma_s=sigma)
    assert prof.t_s.shape == (30001,)
    assert np.all(prof.v_m_s >= 0.0)  # a positive kernel keeps a stop a stop
    # far from the corners the filter is exact (a Gaussian leaves linear functions alone)
    i = int(4.0 / 0.001)
    assert prof.v_m_s[i] == pytest.approx(5.0, abs=1e-9)
    assert prof.a_m_s2[i] == pytest.approx(-2.5, abs=1e-6)  # kernel cut at 6 sigma
    # the distance travelled is kept: integral of the raw trace
    raw = float(np.trapezoid(v, t))
    assert prof.s_m[-1] - 5.0 == pytest.approx(raw, abs=1e-3)
    # acceleration is the derivative of the speed; the jerk of a 2.5 m/s^2 step is
    # bounded by 2.5 / (sigma sqrt(2 pi))
    np.testing.assert_allclose(np.gradient(prof.v_m_s, 0.001)[5:-5], prof.a_m_s2[5:-5],
                               atol=1e-4)
    jerk = np.abs(np.gradient(prof.a_m_s2, 0.001))
    assert jerk.max() <= 2.5 / (sigma * math.sqrt(2 * math.pi)) * 1.01


def test_reference_along_an_arc_matches_the_closed_form(kinematic_residuals) -> None:  # noqa: ANN001
    radius = 25.0
    pts = _arc_polyline(radius, math.pi / 2, chord_m=0.5, lead_m=60.0)
    t = np.array([0.0, 40.0])
    v = np.array([8.0, 8.0])
    ref = reference_from_path(pts, t, v, s0_m=10.0, t0_s=0.0, duration_s=20.0, dt_s=0.002,
                              name="arc", source="test", description="arc")
    assert (ref.x_m[0], ref.y_m[0], ref.yaw_rad[0]) == (0.0, 0.0, 0.0)
    # on the arc: ay = v^2 / R, yaw rate = v / R
    # (the arc is s = 60 .. 99.3 m on the polyline; keep 4 sigma away from its ends)
    on_arc = (ref.t_s > (60.0 + 8.0 - 10.0) / 8.0) & (ref.t_s < (99.27 - 8.0 - 10.0) / 8.0)
    np.testing.assert_allclose(ref.ay_m_s2[on_arc], 64.0 / radius, rtol=2e-3)
    np.testing.assert_allclose(ref.yaw_rate_rad_s[on_arc], 8.0 / radius, rtol=2e-3)
    assert ref.yaw_rad[-1] == pytest.approx(math.pi / 2, abs=1e-9)
    res = kinematic_residuals(ref)
    assert res["ay"] < 0.01 and res["ay_vs_v2kappa"] < 0.01
    assert res["speed"] < 1e-3 and res["yaw_rate"] < 1e-3 and res["yaw_acc"] < 1e-2


def test_reversing_keeps_the_frame_conventions(kinematic_residuals) -> None:  # noqa: ANN001
    script = ReverseParkScript()
    path, s_stop = script.path(10.0, 5.0, 0.3)
    t, v = script.speed_trace(0.0)
    prof = smooth_speed_profile(t, v, t0_s=0.0, duration_s=20.0, dt_s=0.002, s0_m=s_stop)
    ref = to_reference(motion_along_path(path, prof), prof.t_s, name="rev", source="test",
                       description="rev", dt_s=0.002)
    assert ref.speed_m_s.min() == pytest.approx(-script.max_speed_m_s, abs=1e-3)
    assert np.all(ref.speed_m_s <= 1e-9)
    # ends parallel to where it stopped, the lateral offset to the right, behind it
    assert ref.yaw_rad[-1] == pytest.approx(0.0, abs=2e-3)
    assert ref.y_m[-1] == pytest.approx(-script.lateral_offset_m, abs=0.05)
    assert -script.reverse_length_m < ref.x_m[-1] < -0.8 * script.reverse_length_m
    # steering right while reversing turns the nose left: yaw rate > 0 first, ay < 0
    first = ref.t_s < 0.5 * ref.duration_s
    assert ref.yaw_rate_rad_s[first].max() > 0.1
    assert ref.ay_m_s2[first].min() < -0.1
    # the turning radius is a passenger car's
    assert 1.0 / script.kappa_max() == pytest.approx(5.7, abs=0.05)
    res = kinematic_residuals(ref)
    assert res["speed"] < 1e-3 and res["ax"] < 1e-2 and res["ay"] < 1e-2
    assert res["yaw_rate"] < 1e-3


def test_concatenated_motions_join_on_one_grid() -> None:
    pts = np.array([[0.0, 0.0], [100.0, 0.0]])
    prof = smooth_speed_profile([0.0, 1.0], [1.0, 1.0], t0_s=0.0, duration_s=1.0, dt_s=0.1,
                                s0_m=0.0)
    m = motion_along_path(smooth_path(pts), prof)
    joined = concatenate_motions([m, m])
    assert joined.x_m.shape == (2 * prof.t_s.size,)
    with pytest.raises(ValueError, match="nothing to concatenate"):
        concatenate_motions([])


def test_reference_quality_of_a_known_signal() -> None:
    dt, amp, omega = 0.001, 2.0, 1.5
    t = dt * np.arange(20001)
    z = np.zeros_like(t)
    ref = ReferenceMotion(name="sine", source="test", description="", dt_s=dt, t_s=t, x_m=z,
                          y_m=z, yaw_rad=z, speed_m_s=z, ax_m_s2=amp * np.sin(omega * t),
                          ay_m_s2=z, yaw_rate_rad_s=z, yaw_acc_rad_s2=0.5 * np.cos(t))
    q = reference_quality(ref)
    assert set(q) == {"ax_max_abs", "ay_max_abs", "yaw_acc_max_abs", "jerk_p99_abs"}
    assert q["ax_max_abs"] == pytest.approx(amp, rel=1e-6)
    assert q["ay_max_abs"] == 0.0
    assert q["yaw_acc_max_abs"] == pytest.approx(0.5)
    # |jerk| = A w |cos|; its 99th percentile is A w cos(0.005 pi) = 0.99988 A w
    assert q["jerk_p99_abs"] == pytest.approx(amp * omega * math.cos(0.005 * math.pi),
                                              rel=2e-3)


def test_bad_inputs_are_refused() -> None:
    with pytest.raises(ValueError, match="no segment longer"):
        smooth_path(np.array([[0.0, 0.0], [0.0, 0.001]]))
    with pytest.raises(ValueError, match="sigma_m must be > 0"):
        smooth_path(np.array([[0.0, 0.0], [1.0, 0.0]]), sigma_m=0.0)
    with pytest.raises(ValueError, match="strictly increasing"):
        smooth_speed_profile([0.0, 0.0], [1.0, 1.0], t0_s=0.0, duration_s=1.0, dt_s=0.1,
                             s0_m=0.0)
