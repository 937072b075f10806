"""SUMO scenarios: real netconvert and libsumo runs, each in its own child process."""

from __future__ import annotations

import math
import re
import shutil
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pytest

from wmds_service.reference import SIGNAL_UNITS
from wmds_service.scenarios import sumo_source
from wmds_service.scenarios.base import ScenarioError, simulate_in_child
from wmds_service.scenarios.path_reference import reference_quality, smooth_path
from wmds_service.scenarios.traffic import TRAFFIC_SCENARIOS, build_traffic_reference

NAMES = list(sumo_source.SUMO_SCENARIOS)


@pytest.mark.parametrize("name", NAMES)
def test_reference_quality_bounds(sumo_runs, name: str) -> None:  # noqa: ANN001
    _rec, ref = sumo_runs[name]
    q = reference_quality(ref)
    assert q["jerk_p99_abs"] <= 10.0
    assert q["yaw_acc_max_abs"] <= 3.0
    # urban driving: no lateral or longitudinal peak beyond what a driver uses in town
    assert q["ay_max_abs"] <= 4.0 and q["ax_max_abs"] <= 4.0
    assert ref.source == "sumo" and ref.name == name
    assert ref.duration_s == pytest.approx(TRAFFIC_SCENARIOS[name].duration_s, abs=1e-9)
    assert ref.t_s[0] == 0.0 and ref.dt_s == 0.001
    assert (ref.x_m[0], ref.y_m[0], ref.yaw_rad[0]) == (0.0, 0.0, 0.0)


@pytest.mark.parametrize("name", NAMES)
def test_accelerations_match_the_pose(sumo_runs, kinematic_residuals, name: str) -> None:  # noqa: ANN001
    _rec, ref = sumo_runs[name]
    res = kinematic_residuals(ref)
    assert res["ay_vs_v2kappa"] < 0.01  # ay = v^2 kappa of the reference's own track
    assert res["speed"] < 1e-3 and res["yaw_rate"] < 1e-3
    assert res["ax"] < 5e-3 and res["ay"] < 5e-3 and res["yaw_acc"] < 5e-3


@pytest.mark.parametrize("name", NAMES)
def test_speeds_are_physical(sumo_runs, name: str) -> None:  # noqa: ANN001
    rec, ref = sumo_runs[name]
    v = ref.speed_m_s
    if name == "sumo-reverse-park":
        t_rev = float(rec["t_reverse_s"]) - float(rec["t_s"][0])
        assert np.all(v[ref.t_s < t_rev] >= 0.0)
        assert v.min() == pytest.approx(-1.0, abs=1e-3)  # the scripted reversing
        assert ref.y_m[-1] == pytest.approx(-2.7, abs=0.1)  # in the space, right of lane
        assert ref.yaw_rad[-1] == pytest.approx(0.0, abs=0.01)
    else:
        assert np.all(v >= 0.0)
    assert v.max() <= 13.89 * 1.4 + 0.1  # speed limits (70 km/h on the divided road)


@pytest.mark.parametrize("name", NAMES)
def test_reference_follows_the_sumo_ego(sumo_runs, name: str) -> None:  # noqa: ANN001
    """Front bumper of the reference vs SUMO's position, heading vs SUMO's angle."""
    rec, ref = sumo_runs[name]
    half = 0.5 * float(rec["ego_length_m"])
    path = smooth_path(rec["path_xy"])
    p0 = path.evaluate(np.array([rec["s_front_m"][0] - half]))
    x0, y0, th0 = float(p0.x_m[0]), float(p0.y_m[0]), float(p0.theta_rad[0])
    t = rec["t_s"] - rec["t_s"][0]
    keep = t <= ref.duration_s
    if not math.isnan(float(rec["t_reverse_s"])):
        keep &= rec["t_s"] <= float(rec["t_reverse_s"])  # SUMO does not reverse
    i = np.round(t[keep] / ref.dt_s).astype(int)
    c, s = math.cos(th0), math.sin(th0)
    dx, dy = rec["x_m"][keep] - x0, rec["y_m"][keep] - y0
    front_x = ref.x_m[i] + half * np.cos(ref.yaw_rad[i])
    front_y = ref.y_m[i] + half * np.sin(ref.yaw_rad[i])
    dist = np.hypot(c * dx + s * dy - front_x, -s * dx + c * dy - front_y)
    assert dist.max() < 0.5
    # SUMO's angle: degrees clockwise from north
    heading = np.radians(90.0 - rec["angle_deg"][keep]) - th0
    assert np.abs(np.angle(np.exp(1j * (heading - ref.yaw_rad[i])))).max() < 0.05
    # the lane polyline and SUMO's own odometer agree
    drift = (rec["s_front_m"] - rec["s_front_m"][0]) - (rec["odometer_m"] - rec["odometer_m"][0])
    assert np.abs(drift).max() < 0.05


def test_turn_radii_are_realistic(sumo_runs) -> None:  # noqa: ANN001
    """Smallest path radius of each manoeuvre (from ay / v^2 of the reference)."""
    expect = {"sumo-right-turn": (6.0, 14.0), "sumo-left-turn": (10.0, 25.0),
              "sumo-u-turn": (6.5, 8.5), "sumo-reverse-park": (5.0, 6.5)}
    for name, (lo, hi) in expect.items():
        _rec, ref = sumo_runs[name]
        moving = np.abs(ref.speed_m_s) > 0.5
        kappa = np.abs(ref.yaw_rate_rad_s[moving] / ref.speed_m_s[moving])
        assert lo <= 1.0 / kappa.max() <= hi, name


@pytest.fixture(scope="module")
def empty_road_runs(cache_root: Path) -> dict[str, dict]:
    def run(name: str) -> dict:
        return sumo_source.simulate(name, 0, build_root=cache_root / "sumo-build",
                                    traffic=False)

    with ThreadPoolExecutor(max_workers=2) as pool:
        return dict(zip(NAMES, pool.map(run, NAMES), strict=True))


@pytest.mark.parametrize("name", NAMES)
def test_traffic_matters_to_the_ego(sumo_runs, empty_road_runs, name: str) -> None:  # noqa: ANN001
    """The same seed on empty roads: the ego gets further or reverses sooner."""
    rec, _ref = sumo_runs[name]
    empty = empty_road_runs[name]
    assert rec["n_near"].max() >= 3 and empty["n_near"].max() <= 2  # parked cars only
    if name == "sumo-reverse-park":
        assert float(rec["t_reverse_s"]) > float(empty["t_reverse_s"]) + 2.0
    else:
        assert rec["odometer_m"][-1] < empty["odometer_m"][-1] - 30.0


def test_same_seed_same_reference_bit_for_bit(sumo_runs, cache_root: Path) -> None:  # noqa: ANN001
    """A second worker process, through the registry, reproduces the fixture's run."""
    name = "sumo-left-turn"
    again = build_traffic_reference(name, 0.001, 0, cache_dir=cache_root, use_cache=False)
    _rec, ref = sumo_runs[name]
    for signal in SIGNAL_UNITS:
        assert getattr(again, signal).tobytes() == getattr(ref, signal).tobytes(), signal
    other = build_traffic_reference(name, 0.001, 1, cache_dir=cache_root, use_cache=False)
    assert not np.array_equal(other.speed_m_s, ref.speed_m_s)  # the seed drives traffic


def _strip_header(net_xml: str) -> str:
    return re.sub(r"<!-- generated on .*?-->", "", net_xml, count=1, flags=re.S)


def test_netconvert_build_is_deterministic_and_recorded(tmp_path: Path) -> None:
    spec = sumo_source.SUMO_SCENARIOS["sumo-left-turn"]
    a = sumo_source.build_scenario(spec, tmp_path / "a")
    b = sumo_source.build_scenario(spec, tmp_path / "b")
    net_a = (a / "left_turn" / "left_turn.net.xml").read_text()
    net_b = (b / "left_turn" / "left_turn.net.xml").read_text()
    assert _strip_header(net_a) == _strip_header(net_b)
    # the recorded options are in effect; the signal program is the one written
    assert 'junctionLinkDetail="20"' in net_a and 'limitTurnSpeed="2.00"' in net_a
    assert '<tlLogic id="C" type="static" programID="0" offset="0">' in net_a
    assert a.name == f"left_turn-{sumo_source.scenario_digest(spec)[:16]}"
    # a second call reuses the build
    assert sumo_source.build_scenario(spec, tmp_path / "a") == a


def test_turnarounds_only_where_intended(sumo_runs, cache_root: Path) -> None:  # noqa: ANN001
    for spec in sumo_source.SUMO_SCENARIOS.values():
        build = sumo_source.build_scenario(spec, cache_root / "sumo-build")
        net = (build / spec.directory / f"{spec.directory}.net.xml").read_text()
        turns = re.findall(r'<connection from="([^:"][^"]*)" to="([^"]+)"[^>]*dir="t"', net)
        expected = [("e_in", "w_out")] if spec.directory == "u_turn" else []
        assert turns == expected, spec.name


def test_sumo_failure_is_a_scenario_error_and_the_caller_goes_on(cache_root: Path,
                                                                  tmp_path: Path) -> None:
    spec = sumo_source.SUMO_SCENARIOS["sumo-right-turn"]
    good = sumo_source.build_scenario(spec, cache_root / "sumo-build")
    broken = tmp_path / "broken"
    shutil.copytree(good, broken)
    routes = broken / "right_turn" / "right_turn.rou.xml"
    routes.write_text(routes.read_text().replace('edges="SC CE"', 'edges="SC NOPE"'))
    with pytest.raises(ScenarioError) as err:
        simulate_in_child("SUMO", spec.name, sumo_source.RECORD_TARGET,
                          {"name": spec.name, "seed": 0, "build_dir": str(broken)})
    assert str(err.value) == (
        "scenario 'sumo-right-turn': SUMO failed: The edge 'NOPE' within the route 'r_ego' "
        "is not known.\n The route can not be build."
    )
    # this process is unaffected: the next simulation runs
    rec = simulate_in_child("SUMO", spec.name, sumo_source.RECORD_TARGET,
                            {"name": spec.name, "seed": 0, "build_dir": str(good)})
    assert rec["t_s"].size > 100


def test_netconvert_failure_is_a_scenario_error(tmp_path: Path) -> None:
    src = sumo_source.SCENARIO_ROOT / "right_turn"
    work = tmp_path / "right_turn"
    shutil.copytree(src, work)
    nodes = work / "right_turn.nod.xml"
    nodes.write_text(nodes.read_text().replace('<node id="C" x="0.00"', '<node id="C" x="zero"'))
    with pytest.raises(ScenarioError) as err:
        sumo_source.run_netconvert(work / "right_turn.netccfg")
    assert str(err.value).startswith(
        "netconvert failed for right_turn.netccfg: Error: Attribute 'x' in definition of "
        "node 'C' Invalid Number Format (double) zero."
    )
