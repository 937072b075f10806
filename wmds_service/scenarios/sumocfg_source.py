"""Any SUMO scenario (a user's ``.sumocfg``) as a scenario source, one vehicle as the ego.

Spec: ``sumocfg:<path>?ego=<vehicle id>[&begin=<s>][&end=<s>]`` (:func:`make_spec`,
:func:`parse_spec`). Accepted only where the caller allows files (the CLI's
``--sumo-config``; an uploaded scenario in the service, whose path the server chooses).

The whole scenario runs as configured (its net, routes, additional files, traffic lights and
other traffic, and its own step length); only the options the reference pipeline depends on
are overridden, always, and every run says so (:func:`override_note`, in the reference's
description):

* ``--step-method.ballistic true``, as in the library scenarios
  (``scenarios/sumo/*/*.sumocfg``): with the ballistic update SUMO's speed is piecewise
  linear in time, which the speed filter of :mod:`.path_reference` interpolates exactly at
  any step length;
* ``--seed``: the job's seed, so that the same seed gives the same traffic;
* ``--error-log`` (to pass SUMO's own messages on) and ``--no-step-log``.

The step length is the config's own ``step-length`` (SUMO's default
:data:`DEFAULT_STEP_LENGTH_S` if it sets none), passed on explicitly so that the value used
is the value reported. It is not forced to the library scenarios' 0.05 s: a city of
thousands of vehicles costs SUMO 7 times more at 0.05 s than at 0.5 s
(``benchmarks/results/bench_city.md``), a mined window is only the same traffic when the ego
is run at the step it was mined at (:mod:`.maneuvers` uses the same command), and the speed
filter (a Gaussian of 0.25 s on the piecewise-linear speed) gives turn references within the
jerk bound from 1 s steps too (``tests/wmds_service/scenarios/test_sumocfg.py``).

The ego is recorded from ``begin - PAD`` to ``end + PAD`` (``PAD_S`` plus one step)
(default: its departure to its arrival) in a child process (libsumo, one simulation per
process); the simulation runs only as far as the ego needs. Its lanes (including junction-
internal ones) become the path, its SUMO speed the speed trace, both through the smooth
builder of :mod:`.path_reference` exactly like the library SUMO scenarios
(:mod:`.sumo_source`).

Bad input raises :class:`~wmds_service.errors.InputError`: field ``sumo_config`` (missing
file, not a SUMO configuration, SUMO cannot load it: SUMO's message follows), ``ego`` (never
departs: a few ids that do are listed), ``begin_s`` / ``end_s`` (outside the ego's drive: the
valid range is given).
"""

from __future__ import annotations

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from urllib.parse import parse_qsl, quote, urlencode

import numpy as np

from wmds_service.errors import InputError
from wmds_service.processes.launcher import ChildFailed, run_target
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import SIMULATION_TIMEOUT_S, ScenarioError, ScenarioInfo
from wmds_service.scenarios.path_reference import reference_from_path

SUMOCFG_PREFIX = "sumocfg:"
#: SUMO's own default ``--step-length`` (s), used when the config sets none.
DEFAULT_STEP_LENGTH_S = 1.0
#: Simulated time recorded before ``begin`` and after ``end`` beyond one step, for the speed
#: filter (s): more than its kernel's half width (6 x 0.25 s).
PAD_S = 2.0
#: Longest simulated time a run may reach (s): one day.
MAX_SIM_TIME_S = 86400.0
#: How many departed vehicle ids an "ego never departs" error lists.
LISTED_IDS = 8
#: Options set on every run besides the seed (name -> value), see the module docstring.
FORCED_OPTIONS: dict[str, str] = {"step-method.ballistic": "true"}
_INPUT_TAG = "INPUT["


@dataclass(frozen=True, slots=True)
class ConfigRun:
    """One ego of a SUMO configuration: the config file, the vehicle id and the window
    (simulation time, s; None: its departure / its arrival)."""

    config: str
    ego: str
    begin_s: float | None = None
    end_s: float | None = None


def make_spec(run: ConfigRun) -> str:
    """The spec string of a run (``sumocfg:<path>?ego=...``)."""
    query: dict[str, str] = {"ego": run.ego}
    if run.begin_s is not None:
        query["begin"] = repr(float(run.begin_s))
    if run.end_s is not None:
        query["end"] = repr(float(run.end_s))
    return f"{SUMOCFG_PREFIX}{quote(run.config, safe='/:._-~')}?{urlencode(query)}"


def _number(field: str, raw: str | float | None) -> float | None:
    if raw is None:
        return None
    try:
        value = float(raw)
    except (TypeError, ValueError):
        raise InputError(field, f"expected a number of seconds, got {raw!r}") from None
    if not (math.isfinite(value) and 0.0 <= value <= MAX_SIM_TIME_S):
        raise InputError(field, f"must be a time in [0, {MAX_SIM_TIME_S:.0f}] s, got {raw!r}")
    return value


def parse_spec(key: str) -> ConfigRun:
    """Inverse of :func:`make_spec` (``key`` with or without the prefix)."""
    from urllib.parse import unquote

    body = key[len(SUMOCFG_PREFIX):] if key.startswith(SUMOCFG_PREFIX) else key
    path, _, query = body.partition("?")
    fields = dict(parse_qsl(query, keep_blank_values=True))
    unknown = sorted(set(fields) - {"ego", "begin", "end"})
    if unknown:
        raise InputError("scenario", f"'{key}': unknown field '{unknown[0]}'",
                         ("ego", "begin", "end"))
    if not path:
        raise InputError("sumo_config", f"'{key}' names no .sumocfg file")
    if not fields.get("ego"):
        raise InputError("ego", f"'{key}': no ego vehicle given (ego=<vehicle id>)")
    return checked_run(ConfigRun(unquote(path), fields["ego"], _number("begin_s", fields.get(
        "begin")), _number("end_s", fields.get("end"))))


def checked_run(run: ConfigRun) -> ConfigRun:
    """Check what can be checked without SUMO: the window's order and the config file."""
    begin = _number("begin_s", run.begin_s)
    end = _number("end_s", run.end_s)
    if begin is not None and end is not None and not end > begin:
        raise InputError("end_s", f"must be after begin_s ({begin:g} s), got {end:g} s")
    check_config(run.config)
    return ConfigRun(run.config, str(run.ego), begin, end)


def check_config(path: Path | str) -> Path:
    """The config file, checked to exist and to be a SUMO configuration (XML whose root is
    ``configuration`` or ``sumoConfiguration``) naming a net file.

    Raises
    ------
    InputError
        Field ``sumo_config``, naming the file and what is wrong.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError("sumo_config", f"file '{p}' does not exist"
                         + (" (it is a folder)" if p.is_dir() else ""))
    try:
        root = ET.parse(p).getroot()
    except ET.ParseError as exc:
        raise InputError("sumo_config", f"'{p}' is not XML: {exc}") from None
    if root.tag not in ("configuration", "sumoConfiguration"):
        raise InputError("sumo_config", f"'{p}' is not a SUMO configuration (root element "
                         f"<{root.tag}>, expected <configuration>)")
    if _option(root, "net-file") is None:
        raise InputError("sumo_config", f"'{p}' names no net-file (<input><net-file "
                         "value=.../></input>)")
    step_length_s(p)
    return p


def _option(root: ET.Element, name: str) -> str | None:
    for el in root.iter(name):
        value = el.get("value")
        if value is not None:
            return value
    return None


#: The options of a configuration that name its input files.
INPUT_OPTIONS = ("net-file", "route-files", "additional-files")


def input_files(path: Path | str) -> list[Path]:
    """The configuration and the files it names as inputs (``net-file``, ``route-files``,
    ``additional-files``; comma or space separated, relative to the configuration's folder),
    in that order."""
    p = Path(path)
    root = ET.parse(p).getroot()
    out = [p]
    for name in INPUT_OPTIONS:
        for item in (_option(root, name) or "").replace(",", " ").split():
            out.append(p.parent / item)
    return out


def config_options(path: Path | str) -> dict[str, str | None]:
    """The config's own values of the options a run overrides (None: not set)."""
    root = ET.parse(Path(path)).getroot()
    return {name: _option(root, name) for name in (*FORCED_OPTIONS, "seed", "step-length")}


def step_length_s(path: Path | str) -> float:
    """The config's ``step-length`` (s), :data:`DEFAULT_STEP_LENGTH_S` if it sets none.

    Raises
    ------
    InputError
        Field ``sumo_config``: the value is not a positive number of seconds.
    """
    raw = _option(ET.parse(Path(path)).getroot(), "step-length")
    if raw is None:
        return DEFAULT_STEP_LENGTH_S
    try:
        value = float(raw)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0.0):
        raise InputError("sumo_config", f"'{path}': step-length must be a positive number "
                         f"of seconds, got {raw!r}")
    return value


def override_note(path: Path | str, seed: int) -> str:
    """One line saying which SUMO options a run sets, what the config had, and the step
    length the run uses (the config's own)."""
    own = config_options(path)
    forced = {**FORCED_OPTIONS, "seed": str(int(seed))}
    parts = [f"--{k} {v} (config: {own[k] if own[k] is not None else 'unset'})"
             for k, v in forced.items()]
    step = (f"the config's {step_length_s(path):g} s" if own["step-length"] is not None
            else f"SUMO's default {DEFAULT_STEP_LENGTH_S:g} s (config: unset)")
    return "SUMO options set by wmds: " + ", ".join(parts) + f"; step length {step}"


def sumo_command(config: Path | str, seed: int, error_log: Path | str) -> list[str]:
    """The SUMO command line of a run (see the module docstring)."""
    cmd = ["sumo", "-c", str(config), "--step-length", f"{step_length_s(config)!r}"]
    for key, value in FORCED_OPTIONS.items():
        cmd += [f"--{key}", value]
    return cmd + ["--seed", str(int(seed)), "--error-log", str(error_log),
                  "--no-step-log", "true", "--duration-log.disable", "true"]


def load_check(config: Path | str, seed: int = 0) -> None:
    """Let the ``sumo`` binary load the configuration (net, additional files, the first
    routes) with the options of a run and stop at once: a scenario SUMO cannot load is bad
    input, reported with SUMO's own error lines, without a libsumo child (libsumo takes
    its process down on some broken inputs).

    Raises
    ------
    InputError
        Field ``sumo_config``: ``SUMO cannot load '<file>': <SUMO's Error lines>``, or the
        signal SUMO crashed with while loading.
    """
    import signal
    import subprocess

    path = check_config(config)
    root = ET.parse(path).getroot()
    begin = _option(root, "begin") or "0"
    with tempfile.TemporaryDirectory(prefix="wmds-sumocheck-") as tmp:
        log = Path(tmp) / "errors.log"
        cmd = sumo_command(path.resolve(), seed, log)
        cmd[0] = str(Path(_sumo_home()) / "bin" / "sumo")
        env = dict(os.environ, SUMO_HOME=_sumo_home())
        try:
            proc = subprocess.run([*cmd, "--end", begin], cwd=path.resolve().parent, env=env,
                                  capture_output=True, text=True, check=False, timeout=300)
        except subprocess.TimeoutExpired:
            raise InputError("sumo_config", f"SUMO did not load '{path}' within 300 s"
                             ) from None
        if proc.returncode == 0:
            return
        if proc.returncode < 0:
            sig = signal.Signals(-proc.returncode).name
            raise InputError("sumo_config", f"SUMO cannot load '{path}': it crashed "
                             f"({sig}) while reading the inputs; check that the net file "
                             "is a netconvert/netgenerate output (every edge's from/to "
                             "junction defined)")
        raise InputError("sumo_config", f"SUMO cannot load '{path}': "
                         f"{sumo_errors(log, (proc.stderr or proc.stdout).strip())}")


class ChildInputError(RuntimeError):
    """Bad input found inside the child; crosses the process boundary as its message."""

    def __init__(self, field: str, message: str) -> None:
        super().__init__(f"{_INPUT_TAG}{field}] {message}")


def from_child(exc: ChildFailed, label: str) -> Exception:
    """The error to raise for a failed child: an :class:`InputError` if the child found bad
    input (:class:`ChildInputError`), else a :class:`ScenarioError`."""
    if exc.reason == "raised" and exc.detail.startswith(_INPUT_TAG):
        field, _, message = exc.detail[len(_INPUT_TAG):].partition("] ")
        return InputError(field, message)
    if exc.reason == "raised":
        return ScenarioError(f"{label}: SUMO failed: {exc.detail}")
    if exc.reason == "exited":
        return ScenarioError(f"{label}: SUMO worker exited with status {exc.returncode}: "
                             f"{exc.detail}")
    return ScenarioError(f"{label}: SUMO did not finish within {SIMULATION_TIMEOUT_S:.0f} s")


def start_sumo(traci: Any, config: Path | str, seed: int, log: Path) -> None:  # noqa: ANN401
    """``traci.start`` with :func:`sumo_command`; a config SUMO cannot load is bad input
    (field ``sumo_config``) carrying SUMO's own error lines."""
    os.environ.setdefault("SUMO_HOME", _sumo_home())
    try:
        traci.start(sumo_command(config, seed, log))
    except traci.TraCIException as exc:
        raise ChildInputError("sumo_config", f"SUMO cannot load '{config}': "
                              f"{sumo_errors(log, str(exc))}") from exc


def sumo_errors(log: Path, fallback: str) -> str:
    """SUMO's ``Error:`` lines from its error log (else ``fallback``), joined by `` | ``."""
    lines: list[str] = []
    if log.exists():
        text = log.read_text(errors="replace").replace("Quitting (on error).", "")
        lines = [" ".join(ln.split()) for ln in text.split("\nError")]
        lines = [ln if ln.startswith("Error") else "Error" + ln for ln in lines if ln]
    return " | ".join(lines) if lines else fallback


def _sumo_home() -> str:
    import sumo

    return str(sumo.SUMO_HOME)


def record_config_ego(config: str, ego: str, seed: int, begin_s: float | None = None,
                      end_s: float | None = None) -> dict[str, np.ndarray]:
    """Run the configuration in libsumo and record ``ego`` (call only inside a child
    process: the target :data:`RECORD_TARGET`).

    Returns
    -------
    dict of ndarray
        Per step from ``begin - PAD`` (at the earliest its departure): ``t_s``, ``s_front_m``
        (front bumper along ``path_xy``, m), ``speed_m_s``, ``x_m``, ``y_m``; once:
        ``path_xy``, ``lanes``, ``ego_length_m``, ``depart_s``, ``arrival_s`` (NaN if it
        had not arrived when recording stopped), ``t0_s`` and ``t1_s`` (the window).
    """
    import libsumo as traci

    from wmds_service.scenarios.sumo_source import _lane_geometry_factor, _lane_polyline

    with tempfile.TemporaryDirectory(prefix="wmds-sumocfg-") as tmp:
        log = Path(tmp) / "sumo-errors.log"
        start_sumo(traci, config, seed, log)
        try:
            return _record(traci, ego, begin_s, end_s, _lane_polyline, _lane_geometry_factor)
        except traci.TraCIException as exc:
            raise RuntimeError(sumo_errors(log, str(exc))) from exc
        finally:
            traci.close()


def _record(traci: Any, ego: str, begin_s: float | None, end_s: float | None,  # noqa: ANN401
            lane_polyline: Any, geometry_factor: Any) -> dict[str, np.ndarray]:  # noqa: ANN401
    departed: list[str] = []
    rows: list[tuple[float, int, float, float, float, float]] = []
    lanes: list[str] = []
    depart = math.nan
    arrival = math.nan
    length = math.nan
    t = 0.0
    sim_end = float(traci.simulation.getEndTime())
    pad = PAD_S + float(traci.simulation.getDeltaT())
    while True:
        if math.isnan(depart) and traci.simulation.getMinExpectedNumber() <= 0:
            break
        if sim_end >= 0.0 and t >= sim_end - 1e-9 or t > MAX_SIM_TIME_S:
            break
        traci.simulationStep()
        t = float(traci.simulation.getTime())
        if math.isnan(depart):
            new = traci.simulation.getDepartedIDList()
            if ego not in new:
                departed.extend(new[:max(0, LISTED_IDS - len(departed))])
                continue
            depart = t
            length = float(traci.vehicle.getLength(ego))
            if end_s is not None and end_s <= depart:
                raise ChildInputError("end_s", f"{end_s:g} s is not after the departure of "
                                      f"'{ego}' at {depart:g} s")
        if ego in traci.simulation.getArrivedIDList():
            arrival = t
            break
        if ego in traci.simulation.getStartingTeleportIDList():
            raise RuntimeError(f"SUMO teleported the ego '{ego}' at t={t:.2f} s")
        if begin_s is not None and t < begin_s - pad - 1e-9:
            continue
        lane = traci.vehicle.getLaneID(ego)
        if lane and (not lanes or lanes[-1] != lane):
            lanes.append(lane)
        x, y = traci.vehicle.getPosition(ego)
        rows.append((t, len(lanes) - 1, traci.vehicle.getLanePosition(ego),
                     traci.vehicle.getSpeed(ego), x, y))
        if end_s is not None and t >= end_s + pad - 1e-9:
            break
    if math.isnan(depart):
        some = ", ".join(departed) if departed else "none"
        raise ChildInputError("ego", f"vehicle '{ego}' never departs in this scenario "
                              f"(ran to t={t:g} s); vehicles that do: {some}")
    drive = f"'{ego}' drives from {depart:g} s to " + (
        f"{arrival:g} s" if not math.isnan(arrival) else "beyond the recorded window")
    if begin_s is not None and begin_s < depart - 1e-9:
        raise ChildInputError("begin_s", f"{begin_s:g} s is before the departure ({drive})")
    if begin_s is not None and not math.isnan(arrival) and begin_s >= arrival - 1e-9:
        raise ChildInputError("begin_s", f"{begin_s:g} s is not before the arrival ({drive})")
    if end_s is not None and not math.isnan(arrival) and end_s > arrival + 1e-9:
        raise ChildInputError("end_s", f"{end_s:g} s is after the arrival ({drive})")
    if end_s is not None and math.isnan(arrival) and rows and rows[-1][0] < end_s - 1e-9:
        raise ChildInputError("end_s", f"{end_s:g} s is after the end of the scenario at "
                              f"{t:g} s ({drive})")
    if len(rows) < 2:
        raise ChildInputError("ego", f"'{ego}' is in the network for less than two steps "
                              f"({drive})")
    t0 = depart if begin_s is None else begin_s
    t1 = float(rows[-1][0]) if end_s is None else end_s
    path_xy, lane_start = lane_polyline(traci, lanes)
    arr = np.array(rows, dtype=np.float64)
    idx = arr[:, 1].astype(int)
    factor = np.array([geometry_factor(traci, ln) for ln in lanes])
    return {
        "t_s": arr[:, 0], "s_front_m": lane_start[idx] + arr[:, 2] * factor[idx],
        "speed_m_s": arr[:, 3], "x_m": arr[:, 4], "y_m": arr[:, 5], "path_xy": path_xy,
        "lanes": np.array(lanes), "ego_length_m": np.asarray(length),
        "depart_s": np.asarray(depart), "arrival_s": np.asarray(arrival),
        "t0_s": np.asarray(t0), "t1_s": np.asarray(t1),
    }


#: The child-process target of a run (:func:`record_config_ego`).
RECORD_TARGET = "wmds_service.scenarios.sumocfg_source:record_config_ego"


def simulate_config(run: ConfigRun, seed: int = 0) -> dict[str, np.ndarray]:
    """Record the ego of ``run`` in a child process (:func:`record_config_ego`).

    Raises
    ------
    InputError
        Bad config, ego or window (see the module docstring).
    ScenarioError
        SUMO failed while running (its message follows).
    """
    run = checked_run(run)
    load_check(run.config, seed)
    kwargs: Mapping[str, Any] = {"config": str(Path(run.config).resolve()), "ego": run.ego,
                                 "seed": int(seed), "begin_s": run.begin_s, "end_s": run.end_s}
    try:
        return run_target(RECORD_TARGET, kwargs, timeout_s=SIMULATION_TIMEOUT_S)
    except ChildFailed as exc:
        raise from_child(exc, f"'{run.config}', ego '{run.ego}'") from exc


def reference_from_config_record(run: ConfigRun, rec: Mapping[str, np.ndarray], dt_s: float,
                                 seed: int) -> ReferenceMotion:
    """The smooth reference of a recorded ego (middle of the car, like :mod:`.sumo_source`)."""
    t = rec["t_s"]
    t0 = float(rec["t0_s"])
    t1 = float(rec["t1_s"])
    half = 0.5 * float(rec["ego_length_m"])
    s0 = float(np.interp(t0, t, rec["s_front_m"])) - half
    window = f"{t0:g}..{t1:g} s"
    return reference_from_path(
        rec["path_xy"], t, rec["speed_m_s"], s0_m=s0, t0_s=t0, duration_s=t1 - t0, dt_s=dt_s,
        name=f"sumocfg:{Path(run.config).name}:{run.ego}", source="sumo",
        description=f"'{run.ego}' in {Path(run.config).name}, {window}; "
                    f"{override_note(run.config, seed)}")


class SumoConfigSource:
    """Users' SUMO configurations as a scenario source (kind ``sumocfg``; key: the spec
    body, see :func:`parse_spec`). Cueing on by default, as for the library's traffic."""

    kind = "sumocfg"
    scenarios: Mapping[str, ScenarioInfo] = {}
    cueing_on_by_default = True

    def reference(self, key: str, dt_s: float, seed: int = 0) -> ReferenceMotion:
        """The ego's reference (same seed, same bits: SUMO is deterministic)."""
        run = parse_spec(key)
        return reference_from_config_record(run, simulate_config(run, seed), dt_s, seed)

    def info(self, ref: ReferenceMotion) -> ScenarioInfo:
        """The scenario record of a built reference."""
        return ScenarioInfo(name=ref.name, source=self.kind, description=ref.description,
                            duration_s=ref.duration_s,
                            cueing_on_by_default=self.cueing_on_by_default)


SUMOCFG_SOURCE = SumoConfigSource()
