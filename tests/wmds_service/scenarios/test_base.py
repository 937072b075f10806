"""A traffic simulation's child failure becomes a ScenarioError naming scenario and simulator."""

from __future__ import annotations

import pytest

from wmds_service.scenarios.base import ScenarioError, simulate_in_child


def test_a_raising_simulation_names_the_scenario_and_the_simulator() -> None:
    # json.loads raises JSONDecodeError: a stand-in for a simulator's exception
    with pytest.raises(ScenarioError) as err:
        simulate_in_child("SUMO", "sumo-x", "json:loads", {"s": "{"})
    assert str(err.value).startswith(
        "scenario 'sumo-x': SUMO failed: JSONDecodeError: Expecting property name enclosed "
        "in double quotes: line 1 column 2 (char 1) (in decoder.py:")


def test_a_dead_child_gives_its_exit_status() -> None:
    with pytest.raises(ScenarioError) as err:
        simulate_in_child("highway-env", "hwenv-x", "os:abort", {})
    assert str(err.value).startswith(
        "scenario 'hwenv-x': highway-env worker process exited with status -6")


def test_the_simulation_time_limit_is_named() -> None:
    # no child starts within 1 ms: a stand-in for a hanging simulator
    with pytest.raises(ScenarioError) as err:
        simulate_in_child("SUMO", "sumo-x", "runpy:run_path",
                          {"path_name": "/dev/null", "run_name": "x"}, timeout_s=1e-3)
    assert str(err.value) == "scenario 'sumo-x': SUMO simulation did not finish within 0 s"
