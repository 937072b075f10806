"""Fixtures of the control-chain tests: the default parameter sets."""

from __future__ import annotations

import pytest

from plant.params import PlantParams, load_plant_params
from wmds_service.control.params import ControlParams, load_control_params


@pytest.fixture(scope="module")
def plant() -> PlantParams:
    return load_plant_params()


@pytest.fixture(scope="module")
def control() -> ControlParams:
    return load_control_params()
