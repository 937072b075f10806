"""highway-env scenarios: the real environments, headless, each in a worker process."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wmds_service.reference import SIGNAL_UNITS
from wmds_service.scenarios import highway_source
from wmds_service.scenarios.base import ScenarioError
from wmds_service.scenarios.path_reference import reference_quality, smooth_path
from wmds_service.scenarios.traffic import TRAFFIC_SCENARIOS, build_traffic_reference

NAMES = list(highway_source.HIGHWAY_SCENARIOS)


@pytest.mark.parametrize("name", NAMES)
def test_reference_quality_bounds(highway_runs, name: str) -> None:  # noqa: ANN001
    _rec, ref = highway_runs[name]
    q = reference_quality(ref)
    assert q["jerk_p99_abs"] <= 10.0
    assert q["yaw_acc_max_abs"] <= 3.0
    # a careful driver: curve speed for 2 m/s^2; bends that highway-env joins with a kink
    # (roundabout entries) are taken a little faster because of the speed-tracking lag
    assert q["ay_max_abs"] <= 2.6
    assert ref.source == "highway-env" and ref.name == name
    assert ref.duration_s == pytest.approx(TRAFFIC_SCENARIOS[name].duration_s, abs=1e-9)
    assert (ref.x_m[0], ref.y_m[0], ref.yaw_rad[0]) == (0.0, 0.0, 0.0)
    assert np.all(ref.speed_m_s >= 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_accelerations_match_the_pose(highway_runs, kinematic_residuals, name: str) -> None:  # noqa: ANN001
    _rec, ref = highway_runs[name]
    res = kinematic_residuals(ref)
    assert res["ay_vs_v2kappa"] < 0.01
    assert res["speed"] < 1e-3 and res["yaw_rate"] < 1e-3
    assert res["ax"] < 5e-3 and res["ay"] < 5e-3 and res["yaw_acc"] < 5e-3


@pytest.mark.parametrize("name", NAMES)
def test_reference_follows_the_highway_env_ego(highway_runs, name: str) -> None:  # noqa: ANN001
    """The reference (on the lane centre lines) stays near highway-env's own car."""
    rec, ref = highway_runs[name]
    path = smooth_path(rec["path_xy"], sigma_m=highway_source.PATH_SIGMA_M)
    p0 = path.evaluate(np.array([float(rec["s0_m"])]))
    x0, y0, th0 = float(p0.x_m[0]), float(p0.y_m[0]), float(p0.theta_rad[0])
    keep = rec["t_s"] <= ref.duration_s
    # positions are recorded at the start of each step; t_s is its middle
    t_pos = rec["t_s"][keep] - 0.5 / highway_source.SIM_FREQUENCY_HZ
    i = np.round(t_pos / ref.dt_s).astype(int)
    c, s = math.cos(th0), math.sin(th0)
    dx, dy = rec["x_m"][keep] - x0, rec["y_m"][keep] - y0
    dist = np.hypot(c * dx + s * dy - ref.x_m[i], -s * dx + c * dy - ref.y_m[i])
    # highway-env's steering controller cuts corners and bridges the lane gaps, and the
    # odometer laid onto the centre line drifts along it by the length difference
    assert dist.max() < 2.0
    assert np.median(dist) < 0.6


def test_the_intersection_ego_turns_left_and_yields(highway_runs) -> None:  # noqa: ANN001
    rec, ref = highway_runs["hwenv-intersection"]
    assert ref.yaw_rad[-1] == pytest.approx(math.pi / 2, abs=1e-6)  # left = positive yaw
    assert ref.ay_m_s2.max() > 1.0 and ref.ay_m_s2.min() > -0.05
    assert rec["yielding"].sum() > 0  # highway-env's regulation stopped the ego
    assert rec["n_near"].max() >= 3


def test_the_roundabout_and_u_turn_geometry(highway_runs) -> None:  # noqa: ANN001
    _rec, ref = highway_runs["hwenv-roundabout"]
    # counter-clockwise ring (right-hand traffic): entering and leaving bend to the
    # right, the ring itself to the left; in through the south entry, out to the north
    assert ref.ay_m_s2.min() < -1.0 and ref.ay_m_s2.max() > 1.0
    assert abs(ref.yaw_rad[-1]) < 0.05
    rec, ref = highway_runs["hwenv-u-turn"]
    assert ref.yaw_rad[-1] == pytest.approx(math.pi, abs=1e-3)
    moving = ref.speed_m_s > 1.0
    radius = 1.0 / np.abs(ref.yaw_rate_rad_s[moving] / ref.speed_m_s[moving]).max()
    assert 19.0 < radius < 21.0
    # slower traffic ahead holds the ego below its desired speed
    assert rec["n_near"].max() >= 2


def test_same_seed_same_reference_bit_for_bit(highway_runs, cache_root) -> None:  # noqa: ANN001
    name = "hwenv-roundabout"
    again = build_traffic_reference(name, 0.001, 0, cache_dir=cache_root, use_cache=False)
    _rec, ref = highway_runs[name]
    for signal in SIGNAL_UNITS:
        assert getattr(again, signal).tobytes() == getattr(ref, signal).tobytes(), signal


def test_unknown_highway_scenario() -> None:
    with pytest.raises(ScenarioError, match="unknown highway-env scenario 'hwenv-nope'"):
        highway_source.simulate("hwenv-nope")
