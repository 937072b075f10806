"""The runner and its artifacts: metrics schema, MCAP content, live frames, bad input, hull;
its scenario side: library names and trajectory files through the registry."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from wmds_service.errors import InputError
from wmds_service.reference import SIGNAL_UNITS
from wmds_service.runner import (
    job_reference,
    parameter_keys,
    prepare_job,
    prepare_trajectory_job,
    run_to_directory,
    validate_job,
)
from wmds_service.scenarios.trajectory_file import load_trajectory_file

ERROR_KEYS = {"unit", "mean", "rms", "p50_abs", "p95_abs", "p99_abs", "max_abs",
              "drift_per_min", "latency_ms"}


@pytest.fixture(scope="module")
def short_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict, list[dict]]:
    out = tmp_path_factory.mktemp("run")
    frames: list[dict] = []
    metrics = run_to_directory("horizontal8", "dynCLC", out, duration_s=2.0,
                               on_sample=frames.append, sample_every=20)
    return out, metrics, frames


@pytest.fixture(scope="module")
def channel_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, list[dict], list]:
    """A short run with the live channel callback on (what Foxglove live gets)."""
    out = tmp_path_factory.mktemp("run-channels")
    frames: list[dict] = []
    steps: list = []
    run_to_directory("horizontal8", "dynCLC", out, duration_s=1.0, on_sample=frames.append,
                     sample_every=20, on_channels=lambda t, c: steps.append((t, c)))
    return out, frames, steps


def _mcap_by_t(path: Path) -> dict[str, dict[float, dict]]:
    by_t: dict[str, dict[float, dict]] = {}
    with path.open("rb") as fh:
        for _, channel, message in make_reader(fh).iter_messages():
            body = json.loads(message.data)
            by_t.setdefault(channel.topic, {})[round(body["t"], 6)] = body
    return by_t


def test_frame_wheel_utilization_and_duration(channel_run) -> None:  # type: ignore[no-untyped-def]
    out, frames, _ = channel_run
    wheels = _mcap_by_t(out / "run.mcap")["/wmds/wheels"]
    metrics = json.loads((out / "metrics.json").read_text())
    assert len(frames) == 50
    for f in frames:
        assert f["duration_s"] == pytest.approx(1.0)
        w = wheels[round(f["t"], 6)]
        for i in range(3):
            # |(Fx, Fy)| / Fz from the recorded forces (9 significant digits there)
            want = math.hypot(w[f"fx_{i}"], w[f"fy_{i}"]) / w[f"fz_{i}"]
            assert f[f"util_{i}"] == pytest.approx(want, rel=1e-6)
            assert 0.0 <= f[f"util_{i}"] <= metrics["actuators"]["friction_utilization_max"]
    # the horizontal-8 loads the tires from standstill: utilisation grows
    assert max(f["util_0"] for f in frames[-5:]) > 4 * max(f["util_0"] for f in frames[:5])


def test_live_channels_equal_run_mcap(channel_run) -> None:  # type: ignore[no-untyped-def]
    out, frames, steps = channel_run
    recorded = _mcap_by_t(out / "run.mcap")
    assert [t for t, _ in steps] == [f["t"] for f in frames]
    for t, channels in steps:
        assert set(channels) == set(recorded)
        for topic, values in channels.items():
            ref = recorded[topic][round(t, 6)]
            assert set(values) == set(ref)
            for name, value in values.items():
                assert value == pytest.approx(ref[name], rel=1e-8, abs=1e-12), (topic, name)


def test_metrics_schema(short_run: tuple[Path, dict, list[dict]]) -> None:
    out, metrics, _ = short_run
    on_disk = json.loads((out / "metrics.json").read_text())
    assert on_disk == metrics
    assert metrics["scenario"] == "horizontal8"
    assert metrics["setup"] == "dynCLC"
    assert metrics["duration_s"] == pytest.approx(2.0)
    assert metrics["dt_s"] == 0.001
    assert metrics["finite"] is True
    for axis in ("ax", "ay", "yaw_acc"):
        assert set(metrics["errors"][axis]) == ERROR_KEYS
    e = metrics["errors"]["ay"]
    assert e["p50_abs"] <= e["p95_abs"] <= e["p99_abs"] <= e["max_abs"]
    assert e["rms"] >= abs(e["mean"])
    assert set(metrics["reference"]) == {"ax_max_abs", "ay_max_abs", "yaw_acc_max_abs",
                                         "jerk_p99_abs"}
    assert set(metrics["workspace"]) >= {"max_distance_m", "bbox_m", "hull_area_m2",
                                         "path_length_m", "max_tilt_rad"}
    assert set(metrics["actuators"]) >= {
        "friction_utilization_max", "friction_utilization_p95", "drive_torque_peak_nm",
        "steer_rate_peak_rad_s", "power_peak_w", "energy_j"}
    # 2 s at 12.2 m/s: the WMDS drives the maneuver at full scale (washout off)
    assert metrics["workspace"]["path_length_m"] == pytest.approx(2.0 * 12.2, rel=0.02)
    for name in ("error_cdf.png", "timeseries.png", "workspace.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_mcap_holds_every_sample(short_run: tuple[Path, dict, list[dict]]) -> None:
    out, _, _ = short_run
    counts: dict[str, int] = {}
    last: dict[str, dict] = {}
    with (out / "run.mcap").open("rb") as fh:
        reader = make_reader(fh)
        for schema, channel, message in reader.iter_messages():
            assert schema.encoding == "jsonschema"
            assert channel.message_encoding == "json"
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            last[channel.topic] = json.loads(message.data)
    assert set(counts) == {"/reference", "/wmds/accel", "/wmds/state", "/wmds/imu",
                           "/wmds/wheels", "/control"}
    assert set(counts.values()) == {2000}  # full rate, 1 ms, 2 s
    assert last["/reference"]["t"] == pytest.approx(1.999)
    assert last["/reference"]["speed"] == pytest.approx(12.2)


def test_live_frames(short_run: tuple[Path, dict, list[dict]]) -> None:
    _, _, frames = short_run
    assert len(frames) == 100  # every 20 steps of 2000
    assert [f["seq"] for f in frames] == list(range(100))
    assert frames[1]["t"] - frames[0]["t"] == pytest.approx(0.02)
    keys = {"seq", "t", "ax_ref", "ay_ref", "yaw_acc_ref", "ax", "ay", "yaw_acc", "x", "y",
            "psi", "roll_tilt", "pitch_tilt", "util_0", "util_1", "util_2", "duration_s"}
    assert all(set(f) == keys and all(math.isfinite(v) for v in f.values()) for f in frames)
    # recorded float32 values go out as their shortest decimal (at most 9 significant
    # digits), not as the float64 expansion of the float32 (up to 17)
    xs = [f["x"] for f in frames]
    assert any(abs(x) > 1.0 for x in xs)
    for x in xs:
        assert len(repr(x).lstrip("-").replace(".", "").lstrip("0").split("e")[0]) <= 9


@pytest.mark.parametrize(
    ("kwargs", "field", "choice"),
    [
        ({"scenario": "nope"}, "scenario", "horizontal8"),
        ({"setup": "fastCLC"}, "setup", "dynCLC"),
        ({"params": {"tire.bogus": 1.0}}, "params.tire.bogus", "tire.friction_scale"),
        ({"params": {"tire.friction_scale": float("nan")}}, "params.tire.friction_scale", None),
        ({"params": {"drive_motor.gear_ratio": -1.0}}, "params.drive_motor.gear_ratio", None),
        ({"duration_s": 0.0}, "duration_s", None),
        ({"duration_s": float("inf")}, "duration_s", None),
    ],
)
def test_bad_input_names_the_field(kwargs: dict, field: str, choice: str | None) -> None:
    args = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": None, "params": {}}
    args.update(kwargs)
    with pytest.raises(InputError) as err:
        validate_job(args["scenario"], args["setup"], args["duration_s"], args["params"])
    assert err.value.field == field
    if choice is not None:
        assert choice in err.value.choices


def test_paper_maneuvers_default_cueing_off_traffic_on() -> None:
    job = prepare_job("horizontal8", "dynCLC")
    assert (job.control.tilt.enabled, job.control.washout.enabled) == (0, 0)
    job = prepare_job("horizontal8", "dynCLC", params={"washout.enabled": 1})
    assert job.control.washout.enabled == 1
    # the tire sweep changes the plant tire and the MC's c_alpha together (paper §4.3)
    job = prepare_job("horizontal8", "dynCLC", params={"tire.cornering_stiffness_scale": 0.6})
    assert job.control.mc.cornering_stiffness_scale == 0.6
    assert "workspace.limit_m" in parameter_keys()


def test_workspace_limit_flags_exceedance(tmp_path: Path) -> None:
    m = run_to_directory("horizontal8", "dynCLC", tmp_path, duration_s=3.0,
                         params={"workspace.limit_m": 10.0})
    assert m["workspace"]["limit_m"] == 10.0
    assert m["workspace"]["exceeds_limit"] is (m["workspace"]["max_distance_m"] > 10.0)
    assert m["workspace"]["exceeds_limit"] is True  # 3 s at 12.2 m/s leaves a 10 m hall


def test_hull_area_matches_scipy() -> None:
    from scipy.spatial import ConvexHull

    from wmds_service.metrics import hull_area_m2

    rng = np.random.default_rng(11)
    for n in (3, 7, 500):
        pts = rng.normal(size=(n, 2)) * [30.0, 5.0]
        assert hull_area_m2(pts) == pytest.approx(ConvexHull(pts).volume, rel=1e-12)
    square = np.array([[0, 0], [2, 0], [2, 2], [0, 2], [1, 1], [2, 1]], dtype=float)
    assert hull_area_m2(square) == pytest.approx(4.0, rel=1e-15)
    assert hull_area_m2(np.array([[0.0, 0.0], [1.0, 1.0], [3.0, 3.0]])) == 0.0  # collinear
    # a path: a circle sampled at 1 ms for 60 s, traversed several times, on a float32 grid
    # (duplicate points and points on hull edges)
    t = np.arange(60000) * 1e-3
    path = np.column_stack((25.0 * np.cos(0.5 * t), 25.0 * np.sin(0.5 * t)))
    path = np.vstack((path, path[::7])).astype(np.float32).astype(np.float64)
    assert hull_area_m2(path) == pytest.approx(ConvexHull(path).volume, rel=1e-12)
    assert hull_area_m2(path) == pytest.approx(np.pi * 25.0**2, rel=1e-6)


def test_run_path_does_not_import_scipy() -> None:
    """A paper-maneuver run stays out of scipy's subpackages and matplotlib (~30 MB of
    imports against the run's memory budget; numba itself imports only the bare package)."""
    heavy = "{'scipy.interpolate', 'scipy.spatial', 'scipy.integrate', 'scipy.optimize', " \
            "'scipy.ndimage', 'matplotlib'}"
    code = ("import sys; from wmds_service.runner import prepare_job, run_job; "
            "run_job(prepare_job('tjunction', 'dynCLC', 0.5)); "
            f"print(sorted(set(sys.modules) & {heavy}))")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300, check=True)
    assert proc.stdout.strip() == "[]"


def _csv(path: Path, seconds: float = 4.0) -> Path:
    t = np.arange(0.0, seconds + 0.05, 0.1)
    cols = (t, 0.5 * np.sin(t), np.sin(0.7 * t), 0.1 * np.sin(0.7 * t))
    path.write_text("t_s,ax_m_s2,ay_m_s2,yaw_rate_rad_s\n" + "".join(
        ",".join(repr(float(v)) for v in row) + "\n" for row in zip(*cols, strict=True)))
    return path


def _same(a, b) -> bool:  # noqa: ANN001
    return all(getattr(a, s).tobytes() == getattr(b, s).tobytes() for s in SIGNAL_UNITS)


def test_a_trajectory_job_is_the_file_source_with_cueing_on(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    params = {"tire.cornering_stiffness_scale": 0.8}
    job, ref = prepare_trajectory_job(path, "dynCLC", params=params)
    info = job.scenario
    assert (info.name, info.source, info.cueing_on_by_default) == ("file:drive.csv", "file",
                                                                   True)
    assert info.duration_s == pytest.approx(4.0) and info.description == ref.description
    assert (ref.name, ref.source) == ("file:drive.csv", "file")
    assert job.spec == f"file:{path}" and job.overrides == params
    assert (job.control.tilt.enabled, job.control.washout.enabled) == (1, 1)
    # resolved like a traffic scenario (cueing on, the tire sweep coupled into the MC)
    traffic = prepare_job("sumo-right-turn", "dynCLC", params=params)
    assert job.plant == traffic.plant and job.control == traffic.control
    assert job.control.mc.cornering_stiffness_scale == 0.8
    assert _same(job_reference(job), ref)
    assert _same(load_trajectory_file(path, dt_s=job.plant.solver.dt_s), ref)


def test_a_trajectory_job_honours_duration_and_overrides(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    job, ref = prepare_trajectory_job(path, "kinOLC", 2.0, {"tilt.enabled": 0})
    assert ref.duration_s == pytest.approx(2.0) and job.duration_s == 2.0
    assert (job.control.tilt.enabled, job.control.washout.enabled) == (0, 1)
    assert _same(job_reference(job), ref)
    with pytest.raises(InputError) as err:
        prepare_trajectory_job(path, "dynCLC", 0.0)
    assert err.value.field == "duration_s"
    with pytest.raises(InputError) as err:
        prepare_trajectory_job(path, "fastCLC")
    assert err.value.field == "setup"


def test_a_job_request_cannot_name_a_file(tmp_path: Path) -> None:
    path = _csv(tmp_path / "drive.csv")
    for spec in (str(path), f"file:{path}"):
        with pytest.raises(InputError) as err:
            prepare_job(spec, "dynCLC")
        assert err.value.field == "scenario" and "horizontal8" in err.value.choices


def test_library_jobs_take_the_cueing_default_of_their_source() -> None:
    paper = prepare_job("standstill", "dynCLC", 1.0)
    assert (paper.control.tilt.enabled, paper.control.washout.enabled) == (0, 0)
    assert paper.spec == "standstill" and paper.scenario.source == "paper"
    ref = job_reference(paper)
    assert (ref.name, ref.source) == ("standstill", "paper")
    assert ref.duration_s == pytest.approx(1.0)
