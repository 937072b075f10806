"""The scenario registry: every name resolves to its source, file specs, errors."""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np
import pytest

from wmds_service.errors import InputError
from wmds_service.processes import parse_target
from wmds_service.reference import SIGNAL_UNITS
from wmds_service.scenarios import base, highway_source, registry, sumo_source
from wmds_service.scenarios.paper import PAPER_SCENARIOS
from wmds_service.scenarios.traffic import TRAFFIC_SCENARIOS, TrafficSource
from wmds_service.scenarios.trajectory_file import load_trajectory_file

# the library as the paper (Tables 5, 6, Fig. 14) and the traffic folders define it
EXPECTED_SOURCES = {
    "tjunction": "paper", "horizontal8": "paper", "horizontal8-slow": "paper",
    "standstill": "paper",
    "sumo-right-turn": "sumo", "sumo-left-turn": "sumo", "sumo-u-turn": "sumo",
    "sumo-pull-out": "sumo", "sumo-stop-and-go": "sumo", "sumo-reverse-park": "sumo",
    "hwenv-intersection": "highway-env", "hwenv-roundabout": "highway-env",
    "hwenv-u-turn": "highway-env",
}


def test_sources_are_the_declared_kinds_in_listing_order() -> None:
    assert tuple(registry.SOURCES) == base.SOURCES == ("paper", "sumo", "highway-env", "file",
                                                         "sumocfg")
    for kind, source in registry.SOURCES.items():
        assert source.kind == kind
        assert all(info.source == kind for info in source.scenarios.values())


def test_every_listed_scenario_resolves_to_its_own_source() -> None:
    listed = registry.list_scenarios()
    assert [i.name for i in listed] == list(EXPECTED_SOURCES)  # paper first, no duplicates
    for info in listed:
        resolved = registry.resolve(info.name)
        assert resolved.key == info.name
        assert resolved.source is registry.SOURCES[EXPECTED_SOURCES[info.name]]
        assert registry.get_scenario(info.name) is info
        assert resolved.source.scenarios[info.name] is info
        # paper maneuvers with cueing off (paper §4), traffic with it on
        assert info.cueing_on_by_default is (info.source != "paper")


@pytest.mark.parametrize("name", list(PAPER_SCENARIOS))
def test_paper_scenarios_build_through_the_registry(name: str) -> None:
    ref = registry.build_reference(name, 0.01)
    assert (ref.name, ref.source) == (name, "paper")
    assert ref.duration_s == pytest.approx(PAPER_SCENARIOS[name].duration_s, abs=0.01)


def test_traffic_sources_run_their_record_function_in_a_child() -> None:
    for module, kind in ((sumo_source, "sumo"), (highway_source, "highway-env")):
        source = registry.SOURCES[kind]
        assert isinstance(source, TrafficSource) and source.simulator is module.SIMULATOR
        mod_name, fn_name = parse_target(module.RECORD_TARGET)
        assert getattr(importlib.import_module(mod_name), fn_name) is module.record_ego
    assert {n: i.source for n, i in TRAFFIC_SCENARIOS.items()} == {
        n: s for n, s in EXPECTED_SOURCES.items() if s != "paper"}


def test_unknown_name_is_an_input_error_naming_the_valid_choices() -> None:
    for call in (registry.get_scenario, registry.resolve):
        with pytest.raises(InputError) as err:
            call("horizontal9")
        assert err.value.field == "scenario"
        assert err.value.choices == tuple(EXPECTED_SOURCES)
        assert str(err.value) == ("scenario: unknown scenario 'horizontal9' (valid: "
                                  + ", ".join(EXPECTED_SOURCES) + ")")
    with pytest.raises(InputError) as err:
        registry.get_source("carla")
    assert err.value.field == "source" and err.value.choices == base.SOURCES


def _csv(path: Path) -> Path:
    t = np.arange(0.0, 4.01, 0.1)
    cols = (t, 0.5 * np.sin(t), np.sin(0.7 * t), 0.1 * np.sin(0.7 * t))
    rows = "".join(",".join(repr(float(v)) for v in r) + "\n" for r in zip(*cols, strict=True))
    path.write_text("t_s,ax_m_s2,ay_m_s2,yaw_rate_rad_s\n" + rows)
    return path


def test_a_file_spec_resolves_only_where_files_are_allowed(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    spec = registry.file_spec(path)
    assert spec == f"file:{path}"
    with pytest.raises(InputError) as err:
        registry.resolve(spec)  # e.g. a job request: never reads a server file
    assert err.value.field == "scenario" and "not accepted here" in str(err.value)
    with pytest.raises(InputError, match="names no file"):
        registry.resolve("file:", allow_files=True)
    resolved = registry.resolve(spec, allow_files=True)
    assert resolved.source is registry.SOURCES["file"] and resolved.key == str(path)
    ref = registry.build_reference(spec, 0.002, allow_files=True)
    direct = load_trajectory_file(path, dt_s=0.002)
    assert (ref.name, ref.source) == ("file:drive.csv", "file")
    for signal in SIGNAL_UNITS:
        assert getattr(ref, signal).tobytes() == getattr(direct, signal).tobytes()
    info = registry.SOURCES["file"].info(ref)  # type: ignore[attr-defined]
    assert (info.name, info.source, info.cueing_on_by_default) == ("file:drive.csv", "file",
                                                                   True)
    assert info.duration_s == pytest.approx(4.0)
