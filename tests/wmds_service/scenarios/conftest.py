"""Shared fixtures of the scenario tests.

* ``kinematic_residuals``: independent kinematic checks of a reference motion, recomputed
  from its pose (x, y, yaw) by plain finite differences, so the builder's closed-form
  accelerations are checked from the outside.
* ``sumo_runs`` / ``highway_runs``: every traffic scenario simulated once per test session
  (seed 0, 1 ms), each in its own worker process, two at a time.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios import highway_source, sumo_source

DT_S = 0.001


def _central(values: np.ndarray, h: float, stride: int) -> np.ndarray:
    """Central difference over ``stride`` samples; NaN at the ends."""
    out = np.full(values.shape, np.nan)
    out[stride:-stride] = (values[2 * stride:] - values[:-2 * stride]) / (2 * stride * h)
    return out


def kinematic_residuals(ref: ReferenceMotion, stride_s: float = 0.01) -> dict[str, float]:
    """Largest differences between the reference's signals and its own differentiated pose.

    Velocity and acceleration come from central differences of x, y over ``stride_s``;
    the acceleration is rotated into the vehicle frame with the reference's yaw.

    Returns
    -------
    dict
        ``speed`` (m/s), ``ax``, ``ay`` (m/s^2), ``yaw_rate`` (rad/s), ``yaw_acc``
        (rad/s^2): max over interior samples of the absolute difference; and
        ``ay_vs_v2kappa`` (m/s^2): max |ay - v^2 kappa| with kappa from the differentiated
        pose, ``kappa = sign(v) (x' y'' - y' x'') / |v|^3`` where |v| > 0.5 m/s.
    """
    h = ref.dt_s
    k = max(1, int(round(stride_s / h)))
    vx, vy = _central(ref.x_m, h, k), _central(ref.y_m, h, k)
    axw, ayw = _central(vx, h, k), _central(vy, h, k)
    c, s = np.cos(ref.yaw_rad), np.sin(ref.yaw_rad)
    v_long = c * vx + s * vy  # signed speed along the vehicle x axis
    a_long = c * axw + s * ayw
    a_lat = -s * axw + c * ayw
    r = _central(ref.yaw_rad, h, k)
    r_dot = _central(ref.yaw_rate_rad_s, h, k)
    speed = np.hypot(vx, vy)
    moving = speed > 0.5
    # curvature of the track in the direction of travel, turned into the curvature along
    # the vehicle x axis (opposite sign while reversing)
    kappa = np.where(moving, np.sign(v_long) * (vx * ayw - vy * axw)
                     / np.maximum(speed, 1e-9) ** 3, 0.0)
    v = ref.speed_m_s
    ok = np.isfinite(a_long)

    def worst(a: np.ndarray, b: np.ndarray, mask: np.ndarray | None = None) -> float:
        m = ok if mask is None else ok & mask
        return float(np.max(np.abs(a[m] - b[m]))) if np.any(m) else 0.0

    return {
        "speed": worst(v_long, v),
        "ax": worst(a_long, ref.ax_m_s2),
        "ay": worst(a_lat, ref.ay_m_s2),
        "yaw_rate": worst(r, ref.yaw_rate_rad_s),
        "yaw_acc": worst(r_dot, ref.yaw_acc_rad_s2),
        "ay_vs_v2kappa": worst(ref.ay_m_s2, v * v * kappa, moving),
    }


@pytest.fixture(name="kinematic_residuals", scope="session")
def _kinematic_residuals_fixture():  # noqa: ANN202
    return kinematic_residuals


@pytest.fixture(scope="session")
def cache_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A private cache root (SUMO builds, references) for the whole session."""
    return tmp_path_factory.mktemp("wmds-cache")


def _run_all(names, run):  # noqa: ANN001, ANN202
    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(names, pool.map(run, names), strict=True))


@pytest.fixture(scope="session")
def sumo_runs(cache_root: Path) -> dict[str, tuple[dict, ReferenceMotion]]:
    """name -> (SUMO ego record, reference) for every SUMO scenario, seed 0."""
    def run(name: str) -> tuple[dict, ReferenceMotion]:
        rec = sumo_source.simulate(name, 0, build_root=cache_root / "sumo-build")
        return rec, sumo_source.reference_from_record(name, rec, DT_S)

    return _run_all(list(sumo_source.SUMO_SCENARIOS), run)


@pytest.fixture(scope="session")
def highway_runs() -> dict[str, tuple[dict, ReferenceMotion]]:
    """name -> (highway-env ego record, reference) for every highway-env scenario, seed 0."""
    def run(name: str) -> tuple[dict, ReferenceMotion]:
        rec = highway_source.simulate(name, 0)
        return rec, highway_source.reference_from_record(name, rec, DT_S)

    return _run_all(list(highway_source.HIGHWAY_SCENARIOS), run)
