"""The run artifacts (wmds_service/outputs.py), read back as a consumer reads them: the MCAP
with the ``mcap`` reader against the recorded arrays (channel layout written out here, not
taken from the writer), metrics.json with ``json``, the PNGs by their header."""

from __future__ import annotations

import dataclasses
import json
import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader

from plant.layout import X, Y
from wmds_service.control.layout import D
from wmds_service.outputs import write_mcap, write_metrics
from wmds_service.plots import write_plots
from wmds_service.simulation import SimulationResult

REPO = Path(__file__).resolve().parents[2]
G = 9.80665  # m/s^2, standard gravity (CGPM 1901)
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def result(accel_arc_result: SimulationResult) -> SimulationResult:
    return accel_arc_result  # conftest: 1 s accelerating on an arc, tilt coordination on


def _read(path: Path) -> dict[str, dict]:
    """Per topic: schema, encodings, and every message (log/publish time, sequence, JSON)."""
    out: dict[str, dict] = {}
    with path.open("rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages():
            assert schema is not None, channel.topic
            topic = out.setdefault(channel.topic, {
                "schema_encoding": schema.encoding, "schema": json.loads(schema.data),
                "message_encoding": channel.message_encoding, "log": [], "publish": [],
                "seq": [], "data": []})
            topic["log"].append(message.log_time)
            topic["publish"].append(message.publish_time)
            topic["seq"].append(message.sequence)
            topic["data"].append(json.loads(message.data))
    return out


@pytest.fixture(scope="module")
def mcap_dir(result: SimulationResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("mcap")
    assert write_mcap(result, out) == out / "run.mcap"
    return out


@pytest.fixture(scope="module")
def mcap(mcap_dir: Path) -> dict[str, dict]:
    return _read(mcap_dir / "run.mcap")


def _readme_topics() -> set[str]:
    text = (REPO / "README.md").read_text()
    m = re.search(r"JSON-schema channels(.*?)opens in Foxglove", text, re.DOTALL)
    assert m, "README: the sentence listing the MCAP channels"
    return set(re.findall(r"`(/[^`]+)`", m.group(1)))


def _expected(r: SimulationResult) -> dict[str, dict[str, tuple[np.ndarray, bool]]]:
    """Topic -> field -> (source values, whether they are float32 record values that must
    read back exactly). The perceived accelerations are float64 sums of float32 values."""
    n = r.n_steps
    ref = r.reference
    xs = r.states[1:]  # the state at the end of each step
    y, u, d = r.outputs, r.inputs, r.diagnostics
    f64 = d.astype(np.float64)
    yf = y.astype(np.float64)
    wheels: dict[str, tuple[np.ndarray, bool]] = {}
    for i in range(3):
        wheels |= {
            f"fz_{i}": (y[:, Y.FZ + i], True), f"fx_{i}": (y[:, Y.FX + i], True),
            f"fy_{i}": (y[:, Y.FY + i], True), f"mz_{i}": (y[:, Y.MZ + i], True),
            f"kappa_{i}": (y[:, Y.KAPPA + i], True), f"alpha_{i}": (y[:, Y.ALPHA + i], True),
            f"hub_torque_{i}": (y[:, Y.HUB_TORQUE + i], True),
            f"hub_torque_dem_{i}": (u[:, i], True),
            f"steer_angle_{i}": (xs[:, X.DELTA + i], True),
            f"steer_dem_{i}": (u[:, 3 + i], True),
            f"steer_torque_{i}": (y[:, Y.STEER_TORQUE + i], True),
            f"omega_{i}": (xs[:, X.OMEGA + i], True),
        }
    return {
        "/reference": {
            "ax": (ref.ax_m_s2[:n], False), "ay": (ref.ay_m_s2[:n], False),
            "yaw_acc": (ref.yaw_acc_rad_s2[:n], False),
            "yaw_rate": (ref.yaw_rate_rad_s[:n], False), "speed": (ref.speed_m_s[:n], False),
            "x": (ref.x_m[:n], False), "y": (ref.y_m[:n], False),
            "yaw": (ref.yaw_rad[:n], False)},
        "/wmds/accel": {
            "ax": (yf[:, Y.AX_TRUE] + G * np.sin(f64[:, D.TILT_X]), False),
            "ay": (yf[:, Y.AY_TRUE] + G * np.sin(f64[:, D.TILT_Y]), False),
            "yaw_acc": (y[:, Y.YAW_ACC_TRUE], True),
            "ax_platform": (y[:, Y.AX_TRUE], True), "ay_platform": (y[:, Y.AY_TRUE], True)},
        "/wmds/state": {
            "x": (xs[:, X.POS_X], True), "y": (xs[:, X.POS_Y], True),
            "psi": (xs[:, X.PSI], True), "vx": (xs[:, X.VEL_X], True),
            "vy": (xs[:, X.VEL_Y], True), "yaw_rate": (xs[:, X.YAW_RATE], True),
            "heave": (xs[:, X.HEAVE], True), "roll": (xs[:, X.ROLL], True),
            "pitch": (xs[:, X.PITCH], True)},
        "/wmds/imu": {
            "ax": (y[:, Y.IMU_AX], True), "ay": (y[:, Y.IMU_AY], True),
            "yaw_rate": (y[:, Y.IMU_YAW_RATE], True), "yaw_acc": (y[:, Y.IMU_YAW_ACC], True)},
        "/wmds/wheels": wheels,
        "/control": {
            "ax_dem": (d[:, D.AX_DEM], True), "ay_dem": (d[:, D.AY_DEM], True),
            "yaw_acc_dem": (d[:, D.YAW_ACC_DEM], True), "ax_cmd": (d[:, D.AX_CMD], True),
            "ay_cmd": (d[:, D.AY_CMD], True), "yaw_acc_cmd": (d[:, D.YAW_ACC_CMD], True),
            "tilt_pitch": (-d[:, D.TILT_X], True), "tilt_roll": (d[:, D.TILT_Y], True),
            "utilization_dem": (d[:, D.UTIL_MAX], True),
            "vx_est": (d[:, D.VX_EST], True), "vy_est": (d[:, D.VY_EST], True),
            "psi_est": (d[:, D.PSI_EST], True)},
    }


# --------------------------------------------------------------------------- MCAP
def test_mcap_has_the_readme_channels(mcap: dict[str, dict], mcap_dir: Path) -> None:
    topics = _readme_topics()
    assert topics == {"/reference", "/wmds/accel", "/wmds/state", "/wmds/imu",
                      "/wmds/wheels", "/control"}
    assert set(mcap) == topics
    for topic, ch in mcap.items():
        assert ch["schema_encoding"] == "jsonschema", topic
        assert ch["message_encoding"] == "json", topic
        assert ch["schema"]["type"] == "object", topic
        props = ch["schema"]["properties"]
        assert all(p["type"] == "number" for p in props.values()), topic
        assert props["t"].get("description") == "s", topic
        for msg in ch["data"][:: 97]:
            assert set(msg) == set(props), f"{topic}: message fields vs its schema"
    assert sorted(p.name for p in mcap_dir.iterdir()) == ["run.mcap"], "no temporary file"


def test_mcap_message_count_and_timestamps(mcap: dict[str, dict],
                                           result: SimulationResult) -> None:
    n = result.n_steps
    assert n == 1000
    t_ns = [round(k * 1_000_000) for k in range(n)]  # 1 ms grid, in ns
    for topic, ch in mcap.items():
        assert len(ch["data"]) == n, topic
        assert ch["log"] == t_ns, topic
        assert ch["publish"] == ch["log"], topic
        assert ch["seq"] == list(range(n)), topic
        assert np.all(np.diff(ch["log"]) > 0), f"{topic}: timestamps strictly increasing"
        t = np.array([m["t"] for m in ch["data"]])
        np.testing.assert_allclose(t, np.arange(n) * 1e-3, rtol=0, atol=1e-12, err_msg=topic)


def test_mcap_values_equal_the_record(mcap: dict[str, dict], result: SimulationResult) -> None:
    """Values from the float32 record read back to the same float32 exactly; float64 values
    (reference, perceived acceleration) to the 9 significant digits written."""
    expected = _expected(result)
    assert set(expected) == set(mcap)
    for topic, fields in expected.items():
        data = mcap[topic]["data"]
        assert set(data[0]) == {"t", *fields}, topic
        for name, (src, exact32) in fields.items():
            got = np.array([m[name] for m in data], dtype=np.float64)
            src = np.asarray(src)
            assert np.isfinite(src).all()
            if exact32:
                assert src.dtype == np.float32, f"{topic}.{name}"
                np.testing.assert_array_equal(got.astype(np.float32), src,
                                              err_msg=f"{topic}.{name}")
            else:
                np.testing.assert_allclose(got, src, rtol=5.0000001e-9, atol=0.0,
                                           err_msg=f"{topic}.{name}")
    # the channels are not all zero: both tilts, a curve and an acceleration are exercised
    ctl = mcap["/control"]["data"]
    for name in ("tilt_roll", "tilt_pitch"):
        tilt = np.array([m[name] for m in ctl])
        print(f"{name}: max |.| {np.abs(tilt).max():.4f} rad")
        assert np.abs(tilt).max() > 0.005, name
    assert mcap["/reference"]["data"][-1]["speed"] > 9.5
    # the exported angles follow ISO 8855 (x forward, y left, z up): rendering a forward
    # acceleration tilts the nose up (negative pitch), a left turn lifts the left side
    # (positive roll)
    assert ctl[-1]["tilt_pitch"] < -0.005 and ctl[-1]["tilt_roll"] > 0.005


def test_mcap_writes_null_for_non_finite_values(result: SimulationResult,
                                                tmp_path: Path) -> None:
    """A diverged run: JSON has no NaN, so the non-finite value reads back as null; its
    channel's other values and the other channels stay exact."""
    outputs = np.array(result.outputs)
    outputs[3, Y.FZ] = np.nan
    outputs[7, Y.FX + 2] = np.inf
    broken = dataclasses.replace(result, outputs=outputs)
    ch = _read(write_mcap(broken, tmp_path))
    wheels = ch["/wmds/wheels"]["data"]
    assert len(wheels) == result.n_steps
    assert wheels[3]["fz_0"] is None and wheels[7]["fx_2"] is None
    assert np.float32(wheels[3]["fx_0"]) == outputs[3, Y.FX]
    assert np.float32(wheels[4]["fz_0"]) == outputs[4, Y.FZ]
    assert wheels[3]["t"] == pytest.approx(0.003, abs=1e-15)
    for k in (0, 3, 500):
        assert np.float32(ch["/wmds/state"]["data"][k]["x"]) == result.states[k + 1, X.POS_X]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.mcap"]


# --------------------------------------------------------------------------- metrics.json
def test_write_metrics_round_trips(tmp_path: Path) -> None:
    metrics = {"scenario": "horizontal8", "errors": {"ay": {"rms": 0.1, "p95_abs": 1e-300}},
               "bbox_m": [1.5, -0.0], "finite": True, "n": 3, "unit": "m/s²"}
    path = write_metrics(metrics, tmp_path)
    assert path == tmp_path / "metrics.json"
    text = path.read_text()
    assert text.endswith("\n")
    assert json.loads(text) == metrics
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"], "no temporary file"
    # a second write replaces the file
    write_metrics({"scenario": "tjunction"}, tmp_path)
    assert json.loads(path.read_text()) == {"scenario": "tjunction"}
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_write_metrics_writes_non_finite_as_null(tmp_path: Path, bad: float) -> None:
    """metrics.json is strict JSON: a diverged run's NaN or inf is written as null (so the
    file, with ``finite: false``, still exists), the rest unchanged, no temporary file."""
    write_metrics({"run": 1}, tmp_path)
    path = write_metrics({"run": 2, "finite": False,
                          "errors": {"ax": {"rms": bad, "max_abs": 1.5}}, "bbox": [bad, 2.0]},
                         tmp_path)
    assert json.loads(path.read_text()) == {"run": 2, "finite": False,
                                            "errors": {"ax": {"rms": None, "max_abs": 1.5}},
                                            "bbox": [None, 2.0]}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


def test_failed_write_leaves_the_old_file_and_no_temporary_file(tmp_path: Path) -> None:
    path = write_metrics({"run": 1}, tmp_path)
    with pytest.raises(TypeError):
        write_metrics({"run": 2, "bad": object()}, tmp_path)  # not JSON serialisable
    assert json.loads(path.read_text()) == {"run": 1}
    assert sorted(p.name for p in tmp_path.iterdir()) == ["metrics.json"]


# --------------------------------------------------------------------------- plots
def _png_size(path: Path) -> tuple[int, int]:
    head = path.read_bytes()[:24]
    assert head[:8] == PNG_MAGIC, path.name
    assert head[12:16] == b"IHDR", path.name
    return struct.unpack(">II", head[16:24])


def test_write_plots(result: SimulationResult, tmp_path: Path) -> None:
    paths = write_plots(result, tmp_path)
    names = ["error_cdf.png", "perception.png", "timeseries.png", "workspace.png"]
    assert sorted(paths) == [tmp_path / n for n in names]
    assert sorted(p.name for p in tmp_path.iterdir()) == names, "no temporary file"
    # figure size [in] x 90 dpi
    sizes = {"error_cdf.png": (1080, 324), "timeseries.png": (900, 630),
             "workspace.png": (495, 495), "perception.png": (900, 900)}
    for p in paths:
        assert _png_size(p) == sizes[p.name], p.name
        assert p.stat().st_size > 10_000, p.name  # axes, lines and labels, not a blank page
