"""Shared fixtures of the wmds_service tests."""

from __future__ import annotations

import numpy as np
import pytest

from wmds_service.control.params import SETUPS
from wmds_service.runner import prepare_job
from wmds_service.scenarios.paper import build_reference
from wmds_service.simulation import SimulationResult, simulate


@pytest.fixture(scope="session")
def accel_arc_result() -> SimulationResult:
    """1 s accelerating (2 m/s^2) on a 30 m arc with tilt coordination on, so that both
    tilt channels (pitch renders ax, roll renders ay) are far from zero (the arrays of a
    result are read-only: one run serves every test)."""
    job = prepare_job("horizontal8", "dynCLC", params={"tilt.enabled": 1})
    ref = build_reference(
        name="accel-arc", description="2 m/s^2 on a 30 m arc", dt_s=0.001, duration_s=1.0,
        v0_m_s=8.0, accel_knots=[(0.05, 0.3, 2.0)],
        curvature=lambda s: (np.full_like(s, 1.0 / 30.0), np.zeros_like(s)))
    return simulate(ref, SETUPS["dynCLC"], job.plant, job.control)
