"""Uploaded trajectories (CSV or MCAP) as reference motions.

Formats
-------
**CSV** (``.csv``): comma-separated, a header row naming the columns, one sample per row
(``#`` comment lines and blank lines are skipped; they still count for line numbers).
Time ``t_s`` (s, strictly increasing; the grid may be non-uniform) plus one of

* the **pose form**: ``x_m``, ``y_m`` (m, any right-handed ground frame, z up),
  ``yaw_rad`` (rad, heading of the vehicle x axis, counter-clockwise positive) and
  ``speed_m_s`` (m/s, >= 0). The path through the points and the speed go through the
  smooth reference builder (:mod:`.path_reference`) exactly like a simulated ego; the
  accelerations are derived there. ``yaw_rad`` is used to check the file.
* the **acceleration form**: ``ax_m_s2``, ``ay_m_s2`` (m/s^2, vehicle frame: x forward,
  y left) and ``yaw_rate_rad_s`` (rad/s, left positive), optionally ``speed_m_s`` for the
  initial speed (else 0). These are resampled and filtered with the builder's Gaussian
  speed filter (same ``sigma``); the yaw acceleration is the derivative of the filtered
  yaw rate and the pose (x, y, yaw, speed) is integrated from them for plots. Negative
  speeds (reversing) are allowed here.

If both forms are complete, the pose form is used. Other columns are ignored, except
that a column that names one of the quantities in other units (``speed_kmh``, ``yaw_deg``,
``t_ms`` ...) is an error, so is a ``yaw_rad`` that matches the direction of travel only
when read as degrees and a ``speed_m_s`` that is 3.6 times the speed between the points
(km/h).

**MCAP** (``.mcap``): one channel with ``message_encoding = "json"``, preferably on the
topic ``/wmds/trajectory`` (used if several channels exist), schema name
``wmds.Trajectory`` (encoding ``jsonschema``, see :data:`MCAP_SCHEMA`). Each message is a
JSON object with the same field names as the CSV columns, one sample per message, in
file order (time is taken from ``t_s``, not from the MCAP log time). Errors name the
0-based index of the message on that channel.

Every problem raises :class:`~wmds_service.errors.InputError` with field ``trajectory``
and a message naming the file, the line (CSV) or message index (MCAP), and the problem.
"""

from __future__ import annotations

import csv
import json
import math
import re
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from wmds_service.errors import InputError
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import ScenarioInfo
from wmds_service.scenarios.path_reference import (
    DEFAULT_SPEED_SIGMA_S,
    SPEED_KERNEL_TRUNCATE,
    polyline_arc_length,
    reference_from_path,
)

FloatArray = NDArray[np.float64]

TIME_COLUMN = "t_s"
POSE_COLUMNS = ("x_m", "y_m", "yaw_rad", "speed_m_s")
ACCEL_COLUMNS = ("ax_m_s2", "ay_m_s2", "yaw_rate_rad_s")
MCAP_TOPIC = "/wmds/trajectory"
MCAP_SCHEMA_NAME = "wmds.Trajectory"
#: JSON schema of one MCAP message (documentation; the loader checks the fields itself).
MCAP_SCHEMA: dict = {
    "type": "object",
    "properties": {name: {"type": "number"}
                   for name in (TIME_COLUMN, *POSE_COLUMNS, *ACCEL_COLUMNS)},
    "required": [TIME_COLUMN],
}
_FIELD = "trajectory"
_MAX_SAMPLES = 2_000_000

# a column that names a known quantity in other units -> (quantity, unit, SI column)
_UNIT_HINTS: tuple[tuple[str, str, str], ...] = (
    (r"^(t|time)_(ms|msec|us|min|h)$", "time", TIME_COLUMN),
    (r"^(speed|v|vel|velocity)_(kmh|kph|km_h|mph|kn|kt|knots)$", "speed", "speed_m_s"),
    (r"^(yaw|heading|psi)_(deg|degrees)$", "yaw", "yaw_rad"),
    (r"^(yaw_rate|r|psi_dot)_(deg_s|dps|deg_per_s)$", "yaw rate", "yaw_rate_rad_s"),
    (r"^(ax|ay|a_x|a_y)_(g|mg)$", "acceleration", "ax_m_s2 / ay_m_s2"),
    (r"^(x|y)_(km|cm|mm|ft|mi)$", "position", "x_m / y_m"),
)


@dataclass(frozen=True, slots=True)
class _Table:
    """Parsed samples: columns as float arrays plus where each sample came from."""

    columns: dict[str, FloatArray]
    where: list[str]  # "line 7" / "message 3", one per sample
    header_where: str


def _err(path: Path, where: str, problem: str) -> InputError:
    return InputError(_FIELD, f"{path.name}, {where}: {problem}")


def _check_unit_hints(path: Path, names: Iterable[str], where: str) -> None:
    for name in names:
        low = name.strip().lower()
        for pattern, quantity, si in _UNIT_HINTS:
            m = re.match(pattern, low)
            if m:
                raise _err(path, where, f"column '{name}' gives the {quantity} in "
                           f"'{m.group(2)}'; give {si} in SI units")


def _read_csv(path: Path) -> _Table:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _err(path, "line 1", f"not a UTF-8 text file ({exc.reason})") from None
    header: list[str] | None = None
    header_line = 0
    rows: list[list[str]] = []
    where: list[str] = []
    for lineno, row in enumerate(csv.reader(text.splitlines()), start=1):
        if not row or all(not c.strip() for c in row) or row[0].lstrip().startswith("#"):
            continue
        if header is None:
            header = [c.strip() for c in row]
            header_line = lineno
            continue
        if len(row) != len(header):
            raise _err(path, f"line {lineno}",
                       f"{len(row)} values but the header has {len(header)} columns")
        rows.append(row)
        where.append(f"line {lineno}")
        if len(rows) > _MAX_SAMPLES:
            raise _err(path, f"line {lineno}", f"more than {_MAX_SAMPLES} samples")
    if header is None:
        raise _err(path, "line 1", "empty file (no header row)")
    if len(set(header)) != len(header):
        dup = sorted({h for h in header if header.count(h) > 1})
        raise _err(path, f"line {header_line}", f"duplicate column(s) {', '.join(dup)}")
    hw = f"line {header_line}"
    _check_unit_hints(path, header, hw)
    needed = _needed_columns(path, header, hw)
    cols: dict[str, FloatArray] = {}
    for name in needed:
        j = header.index(name)
        vals = np.empty(len(rows))
        for i, row in enumerate(rows):
            cell = row[j].strip()
            try:
                vals[i] = float(cell)
            except ValueError:
                raise _err(path, where[i], f"'{cell}' in column {name} is not a number"
                           ) from None
        cols[name] = vals
    return _Table(cols, where, hw)


def _read_mcap(path: Path) -> _Table:
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    records: list[Mapping] = []
    where: list[str] = []
    try:
        with path.open("rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            channels = list(summary.channels.values()) if summary is not None else []
            json_channels = [c for c in channels if c.message_encoding == "json"]
            chosen = [c for c in json_channels if c.topic == MCAP_TOPIC]
            if not chosen:
                if len(json_channels) != 1:
                    topics = ", ".join(sorted(c.topic for c in channels)) or "none"
                    raise _err(path, "summary", f"need one JSON channel (topic {MCAP_TOPIC}),"
                               f" found channels: {topics}")
                chosen = json_channels
            channel_id = chosen[0].id
            f.seek(0)
            reader = make_reader(f)
            for idx, (_schema, channel, message) in enumerate(
                    reader.iter_messages(log_time_order=False)):
                if channel.id != channel_id:
                    continue
                k = len(records)
                try:
                    obj = json.loads(message.data)
                except (UnicodeDecodeError, json.JSONDecodeError) as exc:
                    raise _err(path, f"message {k}", f"not valid JSON ({exc})") from None
                if not isinstance(obj, dict):
                    raise _err(path, f"message {k}", "JSON message is not an object")
                records.append(obj)
                where.append(f"message {k}")
                if len(records) > _MAX_SAMPLES or idx > 10 * _MAX_SAMPLES:
                    raise _err(path, f"message {k}", f"more than {_MAX_SAMPLES} samples")
    except McapError as exc:
        raise _err(path, "file", f"not a readable MCAP file ({exc})") from None
    except (OSError, ValueError, EOFError) as exc:
        if isinstance(exc, InputError):
            raise
        raise _err(path, "file", f"not a readable MCAP file ({exc})") from None
    if not records:
        raise _err(path, "message 0", "no messages on the trajectory channel")
    names = sorted(set().union(*(r.keys() for r in records)))
    _check_unit_hints(path, names, "message 0")
    needed = _needed_columns(path, names, "message 0")
    cols: dict[str, FloatArray] = {}
    for name in needed:
        vals = np.empty(len(records))
        for i, r in enumerate(records):
            if name not in r:
                raise _err(path, where[i], f"field {name} is missing")
            v = r[name]
            if isinstance(v, bool) or not isinstance(v, int | float) and v is not None:
                raise _err(path, where[i], f"field {name} is not a number ({v!r})")
            vals[i] = math.nan if v is None else float(v)
        cols[name] = vals
    return _Table(cols, where, "message 0")


def _needed_columns(path: Path, names: Iterable[str], where: str) -> list[str]:
    have = set(names)
    if TIME_COLUMN not in have:
        raise _err(path, where, f"missing column {TIME_COLUMN} (time, s)")
    if all(c in have for c in POSE_COLUMNS):
        return [TIME_COLUMN, *POSE_COLUMNS]
    if all(c in have for c in ACCEL_COLUMNS):
        return [TIME_COLUMN, *ACCEL_COLUMNS] + (["speed_m_s"] if "speed_m_s" in have else [])
    miss_pose = [c for c in POSE_COLUMNS if c not in have]
    miss_acc = [c for c in ACCEL_COLUMNS if c not in have]
    raise _err(path, where, f"missing column(s): {', '.join(miss_pose)} (pose form) or "
               f"{', '.join(miss_acc)} (acceleration form)")


def _validate(path: Path, table: _Table, dt_s: float) -> None:
    cols, where = table.columns, table.where
    n = cols[TIME_COLUMN].size
    if n < 2:
        raise _err(path, where[0] if where else table.header_where,
                   f"needs at least 2 samples, got {n}")
    for name, vals in cols.items():
        bad = np.flatnonzero(~np.isfinite(vals))
        if bad.size:
            i = int(bad[0])
            raise _err(path, where[i], f"{name} is {vals[i]} (not a finite number)")
    t = cols[TIME_COLUMN]
    step = np.diff(t)
    bad = np.flatnonzero(step <= 0.0)
    if bad.size:
        i = int(bad[0]) + 1
        raise _err(path, where[i], f"time is not increasing ({TIME_COLUMN} = {t[i]:g} after "
                   f"{t[i - 1]:g})")
    if t[-1] - t[0] < dt_s:
        raise _err(path, where[-1], f"covers {t[-1] - t[0]:g} s, less than one step "
                   f"({dt_s:g} s)")
    if "x_m" in cols:
        _validate_pose(path, cols, where)


def _validate_pose(path: Path, cols: dict[str, FloatArray], where: list[str]) -> None:
    t, x, y = cols[TIME_COLUMN], cols["x_m"], cols["y_m"]
    yaw, v = cols["yaw_rad"], cols["speed_m_s"]
    neg = np.flatnonzero(v < 0.0)
    if neg.size:
        i = int(neg[0])
        raise _err(path, where[i], f"speed_m_s = {v[i]:g} is negative; the pose form needs "
                   "forward motion (give reversing in the acceleration form)")
    dt = np.diff(t)
    seg = np.hypot(np.diff(x), np.diff(y))
    v_pts = seg / dt
    v_mid = 0.5 * (v[1:] + v[:-1])
    moving = (v_pts > 1.0) & (v_mid > 1.0)
    if np.count_nonzero(moving) >= 3:
        ratio = float(np.median(v_mid[moving] / v_pts[moving]))
        if abs(ratio - 3.6) < 0.3:
            i = int(np.flatnonzero(moving)[0])
            raise _err(path, where[i], f"speed_m_s is 3.6 times the speed between the "
                       f"points ({v_mid[i]:g} vs {v_pts[i]:.3g} m/s): it looks like km/h")
        travel = np.arctan2(np.diff(y), np.diff(x))[moving]
        yaw_mid = 0.5 * (yaw[1:] + yaw[:-1])[moving]

        def mismatch(heading: FloatArray) -> float:
            return float(np.median(np.abs(np.angle(np.exp(1j * (heading - travel))))))

        as_rad, as_deg = mismatch(yaw_mid), mismatch(np.deg2rad(yaw_mid))
        if as_deg < 0.1 < as_rad:
            big = np.flatnonzero(np.abs(yaw) > 2.0 * math.pi)
            i = int(big[0]) if big.size else int(np.flatnonzero(moving)[0])
            raise _err(path, where[i], f"yaw_rad = {yaw[i]:g} looks like degrees (the "
                       "direction of travel matches yaw read as degrees)")
        if as_rad > 0.5:
            i = int(np.flatnonzero(moving)[0])
            raise _err(path, where[i], "yaw_rad does not match the direction of travel "
                       f"from x_m, y_m (median difference {as_rad:.2f} rad)")
    path_len = float(np.sum(seg))
    travelled = float(np.sum(v_mid * dt))
    if abs(travelled - path_len) > 0.1 * path_len + 1.0:
        raise _err(path, where[-1], f"speed_m_s integrates to {travelled:.1f} m but the "
                   f"points are {path_len:.1f} m apart along the path")


def _reference_from_pose(path: Path, cols: dict[str, FloatArray], dt_s: float,
                         name: str) -> ReferenceMotion:
    t = cols[TIME_COLUMN]
    pts = np.column_stack((cols["x_m"], cols["y_m"]))
    # odometer of the samples from the points; s(t0) = 0 at the first point
    if float(polyline_arc_length(pts)[-1]) < 0.05:
        raise _err(path, "file", "the points do not move (path shorter than 5 cm)")
    return reference_from_path(
        pts, t, cols["speed_m_s"], s0_m=0.0, t0_s=float(t[0]),
        duration_s=float(t[-1] - t[0]), dt_s=dt_s, name=name, source="file",
        description=f"uploaded trajectory {path.name} (pose form)",
    )


def _reference_from_accel(path: Path, cols: dict[str, FloatArray], dt_s: float,
                          name: str) -> ReferenceMotion:
    from scipy.integrate import cumulative_trapezoid  # lazy: scipy is a large import
    from scipy.ndimage import gaussian_filter1d

    t = cols[TIME_COLUMN]
    n = int(round((t[-1] - t[0]) / dt_s)) + 1
    tg = t[0] + dt_s * np.arange(n)
    sig = DEFAULT_SPEED_SIGMA_S / dt_s
    pad = int(math.ceil(SPEED_KERNEL_TRUNCATE * sig)) + 1
    tp = t[0] + dt_s * np.arange(-pad, n + pad)

    def smooth(vals: FloatArray, order: int = 0) -> FloatArray:
        fine = np.interp(tp, t, vals)
        out = gaussian_filter1d(fine, sig, order=order, mode="nearest",
                                truncate=SPEED_KERNEL_TRUNCATE)
        return out[pad:pad + n] / dt_s ** order

    ax = smooth(cols["ax_m_s2"])
    ay = smooth(cols["ay_m_s2"])
    r = smooth(cols["yaw_rate_rad_s"])
    r_dot = smooth(cols["yaw_rate_rad_s"], order=1)
    v0 = float(cols["speed_m_s"][0]) if "speed_m_s" in cols else 0.0
    v = v0 + cumulative_trapezoid(ax, dx=dt_s, initial=0.0)
    yaw = cumulative_trapezoid(r, dx=dt_s, initial=0.0)
    x = cumulative_trapezoid(v * np.cos(yaw), dx=dt_s, initial=0.0)
    y = cumulative_trapezoid(v * np.sin(yaw), dx=dt_s, initial=0.0)
    return ReferenceMotion(
        name=name, source="file", description=f"uploaded trajectory {path.name} "
        "(acceleration form)", dt_s=dt_s, t_s=tg - tg[0], x_m=x, y_m=y, yaw_rad=yaw,
        speed_m_s=v, ax_m_s2=ax, ay_m_s2=ay, yaw_rate_rad_s=r, yaw_acc_rad_s2=r_dot,
    )


def load_trajectory_file(path: Path | str, dt_s: float = 0.001) -> ReferenceMotion:
    """Read an uploaded trajectory (CSV or MCAP) and build its reference motion.

    Parameters
    ----------
    path : path
        ``.csv`` or ``.mcap`` file (format in the module docstring).
    dt_s : float
        Reference sample time (s).

    Returns
    -------
    ReferenceMotion
        Named ``file:<file name>``, source ``file``, starting at t = 0, in the ego-start
        frame (pose form) or the integrated frame (acceleration form; starts at the origin
        heading +x).

    Raises
    ------
    InputError
        Field ``trajectory``; the message names the file, the line or message index, and
        the problem.
    """
    p = Path(path)
    if not (isinstance(dt_s, int | float) and 0.0 < float(dt_s) <= 0.1):
        raise InputError("dt_s", f"must be in (0, 0.1] s, got {dt_s!r}")
    if not p.is_file():
        raise _err(p, "file", "no such file")
    suffix = p.suffix.lower()
    if suffix == ".csv":
        table = _read_csv(p)
    elif suffix == ".mcap":
        table = _read_mcap(p)
    else:
        raise _err(p, "file", f"unknown file type '{p.suffix}' (use .csv or .mcap)")
    _validate(p, table, float(dt_s))
    name = f"{FILE_PREFIX}{p.name}"
    if "x_m" in table.columns:
        return _reference_from_pose(p, table.columns, float(dt_s), name)
    return _reference_from_accel(p, table.columns, float(dt_s), name)


#: Prefix of a file scenario's name and of its spec (``file:<path>``).
FILE_PREFIX = "file:"


class FileSource:
    """Uploaded trajectory files as a scenario source.

    A file scenario has no name in the library: its key is the file path (spec
    ``file:<path>``), its reference is named ``file:<file name>``, and it has traffic's
    defaults (``cueing_on_by_default`` True: a recorded drive is reproduced with tilt
    coordination and washout).
    """

    kind = "file"
    scenarios: Mapping[str, ScenarioInfo] = {}
    cueing_on_by_default = True

    def reference(self, key: str, dt_s: float, seed: int = 0) -> ReferenceMotion:
        """The reference of the trajectory file at path ``key`` (see
        :func:`load_trajectory_file`; the seed is not used)."""
        return load_trajectory_file(key, dt_s=dt_s)

    def info(self, ref: ReferenceMotion) -> ScenarioInfo:
        """The scenario record of a loaded file (name, description and duration from it)."""
        return ScenarioInfo(name=ref.name, source=self.kind, description=ref.description,
                            duration_s=ref.duration_s,
                            cueing_on_by_default=self.cueing_on_by_default)


FILE_SOURCE = FileSource()


def write_trajectory_mcap(path: Path | str, samples: Iterable[Mapping[str, float]]) -> None:
    """Write samples (dicts of the CSV column names) as a trajectory MCAP file.

    Parameters
    ----------
    path : path
        Output ``.mcap`` file.
    samples : iterable of mapping
        One mapping per sample, with ``t_s`` (s) and the fields of one form.
    """
    from mcap.writer import Writer

    with Path(path).open("wb") as f:
        w = Writer(f)
        w.start(profile="", library="wmds")
        schema = w.register_schema(name=MCAP_SCHEMA_NAME, encoding="jsonschema",
                                   data=json.dumps(MCAP_SCHEMA).encode())
        ch = w.register_channel(topic=MCAP_TOPIC, message_encoding="json", schema_id=schema)
        for seq, s in enumerate(samples):
            stamp = int(round(float(s.get(TIME_COLUMN, 0.0)) * 1e9))
            w.add_message(channel_id=ch, log_time=max(stamp, 0), publish_time=max(stamp, 0),
                          sequence=seq, data=json.dumps(dict(s)).encode())
        w.finish()


def describe_trajectory_file(path: Path | str) -> dict[str, object]:
    """What an uploaded trajectory holds: ``form`` (``pose`` or ``acceleration``, as
    :func:`load_trajectory_file` reads it), ``duration_s`` and ``samples``. The file is fully
    checked (it is loaded); problems raise :class:`InputError` as there."""
    p = Path(path)
    ref = load_trajectory_file(p)
    table = _read_csv(p) if p.suffix.lower() == ".csv" else _read_mcap(p)
    t = table.columns[TIME_COLUMN]
    return {"form": "pose" if "x_m" in table.columns else "acceleration",
            "duration_s": float(t[-1] - t[0]), "samples": int(t.size),
            "reference_duration_s": float(ref.duration_s)}
