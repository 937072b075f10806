"""Artifacts of a run: ``metrics.json``, ``run.mcap`` (Foxglove-ready); the PNG plots are
:mod:`wmds_service.plots`.

Files are written under a temporary name and renamed, so a reader never sees half a file.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np

from plant.layout import X, Y
from wmds_service.control.layout import D
from wmds_service.files import atomic_write
from wmds_service.mcap_bulk import Topic, write_json_mcap
from wmds_service.simulation import SimulationResult

MCAP_CHUNK_ROWS = 500  # samples per MCAP chunk (~0.8 MB of JSON before zstd)
REFERENCE_ROWS = 2000  # samples converted to Python rows at a time (reference writer)


def json_safe(value: Any) -> Any:
    """``value`` with every non-finite float replaced by None (JSON has no NaN): a diverged
    run still gets its metrics.json, with ``finite: false`` and nulls where it diverged."""
    if isinstance(value, dict):
        return {k: json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [json_safe(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_metrics(metrics: dict[str, Any], out_dir: Path) -> Path:
    path = out_dir / "metrics.json"
    with atomic_write(path, durable=False) as fh:  # an artifact: see atomic_write
        json.dump(json_safe(metrics), fh, indent=2, allow_nan=False)
        fh.write("\n")
    return path


def channel_columns(
    result: SimulationResult, rows: slice | None = None
) -> dict[str, dict[str, np.ndarray]]:
    """Every recorded signal, grouped into MCAP channels (SI units; the unit of each field is
    in its JSON schema description): at full rate, or for the steps ``rows`` only (the live
    Foxglove channels take the streamed steps of a running simulation)."""
    n = result.n_steps
    rows = slice(0, n) if rows is None else rows
    ref = result.reference
    xs = result.states[1:][rows]  # state at the end of each step
    y = result.outputs[rows]
    d = result.diagnostics[rows]
    u = result.inputs[rows]
    ax, ay, yz = result.perceived(rows)
    wheels: dict[str, np.ndarray] = {}
    for i in range(3):
        wheels.update({
            f"fz_{i}": y[:, Y.FZ + i], f"fx_{i}": y[:, Y.FX + i], f"fy_{i}": y[:, Y.FY + i],
            f"mz_{i}": y[:, Y.MZ + i], f"kappa_{i}": y[:, Y.KAPPA + i],
            f"alpha_{i}": y[:, Y.ALPHA + i], f"hub_torque_{i}": y[:, Y.HUB_TORQUE + i],
            f"hub_torque_dem_{i}": u[:, i],
            f"steer_angle_{i}": xs[:, X.DELTA + i], f"steer_dem_{i}": u[:, 3 + i],
            f"steer_torque_{i}": y[:, Y.STEER_TORQUE + i], f"omega_{i}": xs[:, X.OMEGA + i],
        })
    return {
        "/reference": {
            "ax": ref.ax_m_s2[:n][rows], "ay": ref.ay_m_s2[:n][rows],
            "yaw_acc": ref.yaw_acc_rad_s2[:n][rows], "yaw_rate": ref.yaw_rate_rad_s[:n][rows],
            "speed": ref.speed_m_s[:n][rows], "x": ref.x_m[:n][rows], "y": ref.y_m[:n][rows],
            "yaw": ref.yaw_rad[:n][rows],
        },
        "/wmds/accel": {
            "ax": ax, "ay": ay, "yaw_acc": yz,
            "ax_platform": y[:, Y.AX_TRUE], "ay_platform": y[:, Y.AY_TRUE],
        },
        "/wmds/state": {
            "x": xs[:, X.POS_X], "y": xs[:, X.POS_Y], "psi": xs[:, X.PSI],
            "vx": xs[:, X.VEL_X], "vy": xs[:, X.VEL_Y], "yaw_rate": xs[:, X.YAW_RATE],
            "heave": xs[:, X.HEAVE], "roll": xs[:, X.ROLL], "pitch": xs[:, X.PITCH],
        },
        "/wmds/imu": {
            "ax": y[:, Y.IMU_AX], "ay": y[:, Y.IMU_AY], "yaw_rate": y[:, Y.IMU_YAW_RATE],
            "yaw_acc": y[:, Y.IMU_YAW_ACC],
        },
        "/wmds/wheels": wheels,
        "/control": {
            "ax_dem": d[:, D.AX_DEM], "ay_dem": d[:, D.AY_DEM],
            "yaw_acc_dem": d[:, D.YAW_ACC_DEM], "ax_cmd": d[:, D.AX_CMD],
            "ay_cmd": d[:, D.AY_CMD], "yaw_acc_cmd": d[:, D.YAW_ACC_CMD],
            "tilt_pitch": -d[:, D.TILT_X], "tilt_roll": d[:, D.TILT_Y],
            "utilization_dem": d[:, D.UTIL_MAX],
            # the state the controller used (its state source: calculated, observer, ideal)
            "vx_est": d[:, D.VX_EST], "vy_est": d[:, D.VY_EST], "psi_est": d[:, D.PSI_EST],
        },
    }


def schema_name(topic: str) -> str:
    """The schema name of a channel in ``run.mcap`` (``/wmds/accel`` -> ``wmds.accel``)."""
    return topic.strip("/").replace("/", ".")


def channel_schema(fields: Iterable[str]) -> dict[str, Any]:
    """The JSON schema of a channel in ``run.mcap``: ``t`` (s) and one number per field."""
    return {
        "type": "object",
        "properties": {"t": {"type": "number", "description": "s"}}
        | {k: {"type": "number"} for k in fields},
    }


def mcap_topics(cols: dict[str, dict[str, np.ndarray]]) -> list[Topic]:
    """The JSON-schema channel of each group: ``t`` (s) and its fields, all numbers."""
    return [Topic(topic=topic, schema_name=schema_name(topic),
                  schema=json.dumps(channel_schema(fields)).encode(), fields=tuple(fields))
            for topic, fields in cols.items()]


def write_mcap(result: SimulationResult, out_dir: Path) -> Path:
    """All signals at full rate, one JSON-schema channel per group (opens in Foxglove).

    Every number is written with 9 significant digits, as ``'%.9g'`` prints it (float32
    values read back exactly), a non-finite one as ``null``. The message records are built
    chunk by chunk by compiled kernels (:mod:`wmds_service.mcap_bulk`).
    """
    path = out_dir / "run.mcap"
    cols = channel_columns(result)
    topics = mcap_topics(cols)
    columns = [v for fields in cols.values() for v in fields.values()]
    t_ns = np.round(result.t_s * 1e9).astype(np.int64)
    with atomic_write(path, "wb", durable=False) as fh:
        write_json_mcap(fh, topics, columns, result.t_s[:result.n_steps], t_ns[:result.n_steps],
                        rows_per_chunk=MCAP_CHUNK_ROWS)
    return path


def write_mcap_reference(result: SimulationResult, out_dir: Path) -> Path:
    """The former writer, one ``mcap.writer.Writer.add_message`` per message (~12 µs each):
    the independent reference of the tests and benchmarks of :func:`write_mcap`. Same
    channels and JSON; a channel with a non-finite value is written with ``json.dumps``
    (shortest repr) instead of 9 digits."""
    from mcap.writer import Writer

    path = out_dir / "run.mcap"
    cols = channel_columns(result)
    t_ns = np.round(result.t_s * 1e9).astype(np.int64)
    with atomic_write(path, "wb") as fh:
        w = Writer(fh)
        w.start(profile="", library="wmds")
        ids = {}
        for topic, fields in cols.items():
            sid = w.register_schema(name=schema_name(topic), encoding="jsonschema",
                                    data=json.dumps(channel_schema(fields)).encode())
            ids[topic] = w.register_channel(topic=topic, message_encoding="json", schema_id=sid)
        # one JSON document per sample and channel, built from a per-channel template in
        # chunks of rows (bounded memory). 9 significant digits (float32-and-better: plots and
        # analysis need no more, and it formats twice as fast as repr). A channel with a
        # non-finite value (a diverged run) takes the slow path: json with null.
        templates = {
            topic: ("{" + ", ".join(f'"{name}": %.9g' for name in ("t", *fields)) + "}")
            for topic, fields in cols.items()}
        finite = {topic: all(bool(np.isfinite(v).all()) for v in fields.values())
                  for topic, fields in cols.items()}
        order = list(cols)
        for k0 in range(0, result.n_steps, REFERENCE_ROWS):
            k1 = min(result.n_steps, k0 + REFERENCE_ROWS)
            ts = result.t_s[k0:k1].tolist()
            rows = {topic: np.column_stack([v[k0:k1] for v in cols[topic].values()]).tolist()
                    for topic in order}
            for j in range(k1 - k0):
                tk = int(t_ns[k0 + j])
                for topic in order:
                    if finite[topic]:
                        data = (templates[topic] % (ts[j], *rows[topic][j])).encode()
                    else:
                        data = _json_with_null(("t", *cols[topic]), (ts[j], *rows[topic][j]))
                    w.add_message(ids[topic], log_time=tk, publish_time=tk, sequence=k0 + j,
                                  data=data)
        w.finish()
    return path


def _json_with_null(names: tuple[str, ...], values: tuple[float, ...]) -> bytes:
    """One JSON message with non-finite values as null (JSON has no NaN)."""
    return json.dumps({n: (v if np.isfinite(v) else None)
                       for n, v in zip(names, values, strict=True)}).encode()
