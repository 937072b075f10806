"""The traffic registry contract: names, metadata, errors, the reference cache."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wmds_service.reference import SIGNAL_UNITS
from wmds_service.scenarios.base import ScenarioError
from wmds_service.scenarios.traffic import (
    TRAFFIC_SCENARIOS,
    build_traffic_reference,
    build_traffic_references,
)

EXPECTED = {
    "sumo-right-turn": "sumo", "sumo-left-turn": "sumo", "sumo-u-turn": "sumo",
    "sumo-pull-out": "sumo", "sumo-stop-and-go": "sumo", "sumo-reverse-park": "sumo",
    "hwenv-intersection": "highway-env", "hwenv-roundabout": "highway-env",
    "hwenv-u-turn": "highway-env",
}


def test_registry_lists_every_traffic_scenario() -> None:
    assert {n: i.source for n, i in TRAFFIC_SCENARIOS.items()} == EXPECTED
    for name, info in TRAFFIC_SCENARIOS.items():
        assert info.name == name
        assert info.cueing_on_by_default is True
        assert 20.0 <= info.duration_s <= 60.0
        assert info.description and "\n" not in info.description


def test_unknown_name_and_bad_step_are_scenario_errors() -> None:
    with pytest.raises(ScenarioError) as err:
        build_traffic_reference("sumo-nope")
    assert str(err.value) == ("unknown traffic scenario 'sumo-nope' (known: "
                              + ", ".join(EXPECTED) + ")")
    with pytest.raises(ScenarioError, match=r"scenario 'sumo-u-turn': dt_s must be in "
                                            r"\(0, 0.1\] s, got -0.001"):
        build_traffic_reference("sumo-u-turn", dt_s=-0.001)
    with pytest.raises(ScenarioError, match=r"scenario 'hwenv-u-turn': seed must be an "
                                            r"integer in \[0, 2\^31\), got -1"):
        build_traffic_reference("hwenv-u-turn", seed=-1)


def test_reference_cache_is_written_and_read(tmp_path: Path) -> None:
    name = "sumo-pull-out"
    first = build_traffic_reference(name, 0.002, 3, cache_dir=tmp_path)
    entries = list((tmp_path / "traffic-ref").glob("*.npz"))
    assert len(entries) == 1
    assert list((tmp_path / "sumo-build").glob("pull_out-*/pull_out/pull_out.net.xml"))
    again = build_traffic_reference(name, 0.002, 3, cache_dir=tmp_path)
    for signal in SIGNAL_UNITS:
        assert getattr(again, signal).tobytes() == getattr(first, signal).tobytes()
    # the cache really is read: a tampered entry comes back as stored
    with np.load(entries[0]) as z:
        data = {k: z[k] for k in z.files}
    data["ax_m_s2"] = data["ax_m_s2"] + 1.0
    np.savez(entries[0], **data)
    tampered = build_traffic_reference(name, 0.002, 3, cache_dir=tmp_path)
    np.testing.assert_array_equal(tampered.ax_m_s2, first.ax_m_s2 + 1.0)
    fresh = build_traffic_reference(name, 0.002, 3, cache_dir=tmp_path, use_cache=False)
    assert fresh.ax_m_s2.tobytes() == first.ax_m_s2.tobytes()
    # another seed or step is another entry
    build_traffic_reference(name, 0.002, 4, cache_dir=tmp_path)
    assert len(list((tmp_path / "traffic-ref").glob("*.npz"))) == 2


def test_building_several_keeps_going_past_a_failure(tmp_path: Path) -> None:
    out = build_traffic_references(["sumo-stop-and-go", "hwenv-nope"], 0.01,
                                   cache_dir=tmp_path)
    assert out["sumo-stop-and-go"].duration_s == pytest.approx(60.0)
    assert isinstance(out["hwenv-nope"], ScenarioError)
