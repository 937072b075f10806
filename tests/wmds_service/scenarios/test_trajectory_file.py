"""Uploaded trajectories: CSV and MCAP, both forms, and the errors for bad files."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from mcap.writer import Writer

from wmds_service.errors import InputError
from wmds_service.reference import SIGNAL_UNITS
from wmds_service.scenarios.path_reference import reference_quality
from wmds_service.scenarios.trajectory_file import (
    MCAP_TOPIC,
    load_trajectory_file,
    write_trajectory_mcap,
)

RADIUS_M = 20.0


def _drive(dt: float = 0.1) -> dict[str, np.ndarray]:
    """Accelerate to 8 m/s on a straight, a 90 deg left arc of 20 m, straight again."""
    t = np.arange(0.0, 20.0 + dt / 2, dt)
    v = np.minimum(t, 8.0)
    s = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)))
    arc = RADIUS_M * math.pi / 2
    phi = np.clip((s - 40.0) / RADIUS_M, 0.0, math.pi / 2)
    x = np.where(s < 40.0, s, 40.0 + RADIUS_M * np.sin(phi))
    y = np.where(s < 40.0, 0.0, RADIUS_M * (1.0 - np.cos(phi)))
    after = s > 40.0 + arc
    x = np.where(after, 40.0 + RADIUS_M, x)
    y = np.where(after, RADIUS_M + (s - 40.0 - arc), y)
    return {"t_s": t, "x_m": x, "y_m": y, "yaw_rad": phi, "speed_m_s": v}


def _write_csv(path: Path, cols: dict[str, np.ndarray], header: list[str] | None = None,
               preamble: str = "") -> Path:
    names = header or list(cols)
    rows = zip(*(cols[c] for c in cols), strict=True)
    path.write_text(preamble + ",".join(names) + "\n"
                    + "".join(",".join(repr(float(v)) for v in r) + "\n" for r in rows))
    return path


def _rows(cols: dict[str, np.ndarray]) -> list[dict[str, float]]:
    return [dict(zip(cols, map(float, r), strict=True)) for r in zip(*cols.values(),
                                                                     strict=True)]


def test_pose_csv_becomes_a_smooth_reference(tmp_path: Path, kinematic_residuals) -> None:  # noqa: ANN001
    ref = load_trajectory_file(_write_csv(tmp_path / "drive.csv", _drive()), dt_s=0.001)
    assert ref.name == "file:drive.csv" and ref.source == "file"
    assert ref.duration_s == pytest.approx(20.0)
    assert (ref.x_m[0], ref.y_m[0], ref.yaw_rad[0]) == (0.0, 0.0, 0.0)
    assert ref.yaw_rad[-1] == pytest.approx(math.pi / 2, abs=1e-6)
    # on the arc (t = 9 .. 12.9 s, at 8 m/s; 4 sigma = 1 s from its ends): ay = v^2 / R
    on_arc = (ref.t_s > 10.1) & (ref.t_s < 11.8)
    np.testing.assert_allclose(ref.ay_m_s2[on_arc], 64.0 / RADIUS_M, rtol=0.01)
    q = reference_quality(ref)
    assert q["jerk_p99_abs"] <= 10.0 and q["yaw_acc_max_abs"] <= 3.0
    assert q["ax_max_abs"] == pytest.approx(1.0, abs=0.01)
    res = kinematic_residuals(ref)
    assert res["ay_vs_v2kappa"] < 0.01 and res["ax"] < 5e-3


def test_mcap_and_csv_give_the_same_reference(tmp_path: Path) -> None:
    cols = _drive()
    csv_ref = load_trajectory_file(_write_csv(tmp_path / "drive.csv", cols), dt_s=0.002)
    write_trajectory_mcap(tmp_path / "drive.mcap", _rows(cols))
    mcap_ref = load_trajectory_file(tmp_path / "drive.mcap", dt_s=0.002)
    for name in SIGNAL_UNITS:
        assert getattr(mcap_ref, name).tobytes() == getattr(csv_ref, name).tobytes(), name


def test_acceleration_form_is_integrated(tmp_path: Path) -> None:
    t = np.arange(0.0, 10.0001, 0.05)
    ax = np.where(t < 5.0, 1.0, 0.0)
    r = np.where(t >= 6.0, 0.2, 0.0)
    v = np.minimum(t, 5.0)
    cols = {"t_s": t, "ax_m_s2": ax, "ay_m_s2": v * r, "yaw_rate_rad_s": r}
    ref = load_trajectory_file(_write_csv(tmp_path / "imu.csv", cols), dt_s=0.001)
    i8 = int(round(8.0 / 0.001))
    # the speed is the integral of the (linearly interpolated) samples of ax
    assert ref.speed_m_s[i8] == pytest.approx(float(np.trapezoid(ax, t)), abs=1e-6)
    assert ref.ay_m_s2[i8] == pytest.approx(1.0, abs=1e-6)
    assert ref.yaw_rad[-1] == pytest.approx(float(np.trapezoid(r, t)), abs=1e-6)
    np.testing.assert_allclose(np.gradient(ref.yaw_rate_rad_s, 0.001)[5:-5],
                               ref.yaw_acc_rad_s2[5:-5], atol=1e-3)
    # reversing is allowed in this form: initial speed from the optional column
    back = {"t_s": t, "ax_m_s2": 0 * t, "ay_m_s2": 0 * t, "yaw_rate_rad_s": 0 * t,
            "speed_m_s": -1.0 + 0 * t}
    ref = load_trajectory_file(_write_csv(tmp_path / "back.csv", back))
    assert ref.x_m[-1] == pytest.approx(-10.0, abs=1e-6)


def _expect(path: Path, message: str) -> None:
    with pytest.raises(InputError) as err:
        load_trajectory_file(path)
    assert err.value.field == "trajectory"
    assert str(err.value) == f"trajectory: {path.name}, {message}"


def test_csv_errors_name_file_line_and_problem(tmp_path: Path) -> None:
    good = _drive()
    p = tmp_path / "bad.csv"
    p.write_text("t_s,x_m,y_m\n0,0,0\n1,1,0\n")
    _expect(p, "line 1: missing column(s): yaw_rad, speed_m_s (pose form) or ax_m_s2, "
               "ay_m_s2, yaw_rate_rad_s (acceleration form)")
    p.write_text("time,x_m,y_m,yaw_rad,speed_m_s\n0,0,0,0,0\n")
    _expect(p, "line 1: missing column t_s (time, s)")
    _write_csv(p, {**good, "speed_m_s": good["speed_m_s"] * 3.6},
               header=["t_s", "x_m", "y_m", "yaw_rad", "speed_kmh"])
    _expect(p, "line 1: column 'speed_kmh' gives the speed in 'kmh'; give speed_m_s in SI "
               "units")
    # comment and blank lines count: the header is line 3 here, sample k is line k + 4
    t = good["t_s"].copy()
    t[7] = t[5]
    _write_csv(p, {**good, "t_s": t}, preamble="# my drive\n\n")
    _expect(p, "line 11: time is not increasing (t_s = 0.5 after 0.6)")
    x = good["x_m"].copy()
    x[3] = np.nan
    _write_csv(p, {**good, "x_m": x})
    _expect(p, "line 5: x_m is nan (not a finite number)")
    p.write_text("t_s,x_m,y_m,yaw_rad,speed_m_s\n0,0,0,0,0\n0.1,abc,0,0,0\n")
    _expect(p, "line 3: 'abc' in column x_m is not a number")
    p.write_text("t_s,x_m,y_m,yaw_rad,speed_m_s\n0,0,0,0,0\n0.1,0,0\n")
    _expect(p, "line 3: 3 values but the header has 5 columns")
    _write_csv(p, {**good, "yaw_rad": np.degrees(good["yaw_rad"])})
    first_big = int(np.flatnonzero(np.degrees(good["yaw_rad"]) > 2 * math.pi)[0])
    _expect(p, f"line {first_big + 2}: yaw_rad = {np.degrees(good['yaw_rad'])[first_big]:g} "
               "looks like degrees (the direction of travel matches yaw read as degrees)")
    _write_csv(p, {**good, "speed_m_s": good["speed_m_s"] * 3.6})
    _expect(p, "line 12: speed_m_s is 3.6 times the speed between the points (3.78 vs "
               "1.05 m/s): it looks like km/h")
    v = good["speed_m_s"].copy()
    v[4] = -0.5
    _write_csv(p, {**good, "speed_m_s": v})
    _expect(p, "line 6: speed_m_s = -0.5 is negative; the pose form needs forward motion "
               "(give reversing in the acceleration form)")
    p.write_text("")
    _expect(p, "line 1: empty file (no header row)")


def test_file_level_errors(tmp_path: Path) -> None:
    _expect(tmp_path / "none.csv", "file: no such file")
    p = tmp_path / "drive.txt"
    p.write_text("t_s\n")
    _expect(p, "file: unknown file type '.txt' (use .csv or .mcap)")
    with pytest.raises(InputError, match=r"dt_s: must be in \(0, 0.1\] s, got 0"):
        load_trajectory_file(p, dt_s=0)


def _raw_mcap(path: Path, payloads: list[bytes], topic: str = MCAP_TOPIC,
              encoding: str = "json") -> Path:
    with path.open("wb") as f:
        w = Writer(f)
        w.start()
        sid = w.register_schema(name="x", encoding="jsonschema", data=b"{}")
        ch = w.register_channel(topic=topic, message_encoding=encoding, schema_id=sid)
        for k, data in enumerate(payloads):
            w.add_message(channel_id=ch, log_time=k, publish_time=k, data=data)
        w.finish()
    return path


def test_mcap_errors_name_file_message_and_problem(tmp_path: Path) -> None:
    rows = _rows(_drive())
    p = tmp_path / "bad.mcap"
    broken = [dict(r) for r in rows]
    del broken[4]["yaw_rad"]
    write_trajectory_mcap(p, broken)
    _expect(p, "message 4: field yaw_rad is missing")
    broken = [dict(r) for r in rows]
    broken[9]["t_s"] = 0.0
    write_trajectory_mcap(p, broken)
    _expect(p, "message 9: time is not increasing (t_s = 0 after 0.8)")
    broken = [dict(r) for r in rows]
    broken[2]["x_m"] = "far"
    write_trajectory_mcap(p, broken)
    _expect(p, "message 2: field x_m is not a number ('far')")
    _raw_mcap(p, [json.dumps(rows[0]).encode(), b"{not json"])
    with pytest.raises(InputError, match=r"bad.mcap, message 1: not valid JSON"):
        load_trajectory_file(p)
    _raw_mcap(p, [b"\x00\x01"], topic="/imu", encoding="cdr")
    _expect(p, f"summary: need one JSON channel (topic {MCAP_TOPIC}), found channels: /imu")
    p.write_bytes(b"this is not an mcap file")
    with pytest.raises(InputError, match=r"bad.mcap, file: not a readable MCAP file"):
        load_trajectory_file(p)
