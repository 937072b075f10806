"""Run one job into an output folder: the function the CLI, sweeps and the service call.

Contract (stable; used by ``api/`` and ``wmds_service/jobs``):

``run_to_directory(scenario, setup, out_dir, *, duration_s=None, params=None, on_sample=None,
sample_every=20, seed=0) -> dict``
    Runs ``scenario`` with control ``setup`` through MCA -> MC -> plant, writes
    ``metrics.json``, ``run.mcap`` and PNG plots into ``out_dir`` (created if needed), and
    returns the metrics dict (the content of metrics.json). ``params`` maps dotted parameter
    keys (``tire.cornering_stiffness_scale``) to numbers. ``on_sample(frame: dict)`` is called
    every ``sample_every`` simulation steps with a frame of plain floats:
    ``seq, t, ax_ref, ay_ref, yaw_acc_ref, ax, ay, yaw_acc, x, y, psi, roll_tilt, pitch_tilt``,
    ``util_0, util_1, util_2`` (per-wheel friction utilisation |F|/Fz) and ``duration_s``
    (the run's simulated length). ``on_channels(t, {topic: {field: value}})``, when given,
    gets the ``run.mcap`` channel values (:func:`wmds_service.outputs.channel_columns`) of
    every streamed step.
    Bad names/values raise :class:`wmds_service.errors.InputError` (a ValueError) whose
    ``field`` names the offending field and ``choices`` lists valid names where that applies.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from plant.params import (
    ParameterError,
    PlantParams,
    apply_overrides,
    load_plant_params,
)
from plant.params import parameter_keys as plant_keys
from plant.plant_tire import load_plant_tire
from plant.plant_tire import shipped_tires as _shipped_tires
from wmds_service.control.layout import D
from wmds_service.control.params import (
    CONTROL_SECTIONS,
    SETUPS,
    ControlParams,
    control_keys,
    get_setup,
    load_control_params,
)
from wmds_service.errors import InputError
from wmds_service.metrics import compute_metrics
from wmds_service.outputs import write_mcap, write_metrics
from wmds_service.plot_process import PlotProcess
from wmds_service.plots import plot_data, write_plots
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios import ScenarioInfo, file_spec, get_scenario, resolve
from wmds_service.scenarios import list_scenarios as _list_scenarios
from wmds_service.scenarios.sumocfg_source import (
    SUMOCFG_SOURCE,
    ConfigRun,
    checked_run,
    make_spec,
    parse_spec,
)
from wmds_service.scenarios.trajectory_file import FILE_SOURCE
from wmds_service.simulation import SimulationResult, simulate
from wmds_service.uploads import UploadNotFound, UploadStore

FrameCallback = Callable[[dict[str, float]], None]
# (t, {topic: {field: value}}): the run.mcap channels of one streamed step
ChannelCallback = Callable[[float, dict[str, dict[str, float]]], None]
MAX_DURATION_S = 3600.0
# run-level keys that are neither plant nor control parameters
RUN_KEYS = ("workspace.limit_m", "workspace.hall_m")


def list_scenarios() -> list[ScenarioInfo]:
    return _list_scenarios()


def shipped_tires() -> tuple[str, ...]:
    """The tire files a job may name (``tire.file``)."""
    return _shipped_tires()


def list_setups() -> list[str]:
    return list(SETUPS)


def parameter_keys() -> tuple[str, ...]:
    """Every dotted key a job may override."""
    return (*plant_keys(), *control_keys(), *RUN_KEYS)


def _hall_size(value: Any) -> tuple[float, float]:
    """``workspace.hall_m``: a rectangular hall [Lx, Ly] in m, as a two-number list or the
    string "LxxLy" / "Lx,Ly" (the command line's --set)."""
    items: Any = value
    if isinstance(value, str):
        items = value.lower().replace("x", ",").split(",")
    try:
        lx, ly = (float(v) for v in items)
    except (TypeError, ValueError):
        raise InputError("params.workspace.hall_m",
                         f"expected [Lx, Ly] in m (or 'LxxLy'), got {value!r}") from None
    if not (math.isfinite(lx) and math.isfinite(ly) and lx > 0 and ly > 0):
        raise InputError("params.workspace.hall_m", f"must be two lengths > 0, got {value!r}")
    return lx, ly


def _split_params(params: Mapping[str, Any]) -> tuple[dict, dict, dict]:
    plant: dict[str, Any] = {}
    control: dict[str, Any] = {}
    run: dict[str, Any] = {}
    valid = parameter_keys()
    for key, value in params.items():
        if key not in valid:
            raise InputError(f"params.{key}", "unknown parameter", valid)
        if key == "workspace.hall_m":
            run[key] = _hall_size(value)
            continue
        if isinstance(value, bool) or not isinstance(value, int | float | str):
            raise InputError(f"params.{key}", f"expected a number, got {value!r}")
        if isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"params.{key}", f"must be finite, got {value!r}")
        if key in RUN_KEYS:
            run[key] = value
        elif key.split(".")[0] in CONTROL_SECTIONS:
            control[key] = value
        else:
            plant[key] = value
    # paper §4.3: the tire sweep changes the plant tire and the MC's c_alpha together
    if "tire.cornering_stiffness_scale" in plant and "mc.cornering_stiffness_scale" not in control:
        control["mc.cornering_stiffness_scale"] = plant["tire.cornering_stiffness_scale"]
    return plant, control, run


@dataclass(frozen=True, slots=True)
class JobConfig:
    """A validated job: everything ``simulate`` needs.

    ``spec`` is what the reference is built from (:func:`wmds_service.scenarios.resolve`):
    the scenario name, or ``file:<path>`` for a trajectory job.
    """

    scenario: ScenarioInfo
    setup_name: str
    plant: PlantParams
    control: ControlParams
    duration_s: float | None
    overrides: dict[str, Any]
    workspace_limit_m: float | None
    spec: str


@dataclass(frozen=True, slots=True)
class _Resolved:
    plant: PlantParams
    control: ControlParams
    workspace_limit_m: float | None


def _check_tire(plant: PlantParams, allow_tire_paths: bool) -> None:
    """``tire.file`` must be a shipped tire unless paths are allowed (command line), and the
    file must read: its errors name the file, line and key (``params.tire.file``)."""
    name = plant.tire.file
    if not allow_tire_paths and name not in shipped_tires():
        raise InputError("params.tire.file",
                         f"'{name}' is not a shipped tire (a job names a tire file of "
                         "plant/tire/data, never a path)", _shipped_tires())
    try:
        load_plant_tire(plant)
    except ParameterError as exc:
        raise InputError(f"params.{exc.key}", exc.message, exc.choices) from exc


def _resolve_parameters(
    cueing_on_by_default: bool, setup: str, duration_s: float | None,
    params: Mapping[str, Any], allow_tire_paths: bool = False,
) -> _Resolved:
    """Check the setup, duration and overrides; resolve plant and control parameters."""
    get_setup(setup)
    if duration_s is not None:
        if isinstance(duration_s, bool) or not isinstance(duration_s, int | float) or not (
                math.isfinite(duration_s) and 0.0 < duration_s <= MAX_DURATION_S):
            raise InputError("duration_s", f"must be a number in (0, {MAX_DURATION_S}] s, "
                             f"got {duration_s!r}")
    plant_o, control_o, run_o = _split_params(params)
    limit = run_o.get("workspace.limit_m")
    if limit is not None and not (isinstance(limit, int | float) and limit > 0):
        raise InputError("params.workspace.limit_m", f"must be > 0, got {limit!r}")
    # paper maneuvers: tilt coordination and washout off (paper §4); traffic, files: on
    cue = 1 if cueing_on_by_default else 0
    control_o = {"tilt.enabled": cue, "washout.enabled": cue, **control_o}
    # the job's hall is the MPC's hall constraint (unless the mca keys set it themselves);
    # classical jobs keep their parameter set (and hash) as before
    mpc = str(control_o.get("mca.mode", "")).strip().lower() in ("mpc", "1", "1.0")
    if mpc and isinstance(limit, int | float):
        control_o.setdefault("mca.hall_radius_m", limit)
    if mpc and "workspace.hall_m" in run_o:
        lx, ly = run_o["workspace.hall_m"]
        control_o.setdefault("mca.hall_x_m", lx)
        control_o.setdefault("mca.hall_y_m", ly)
    try:
        plant = apply_overrides(load_plant_params(), plant_o)
        control = load_control_params(overrides=control_o)
    except ParameterError as exc:
        raise InputError(f"params.{exc.key}", str(exc), exc.choices) from exc
    _check_tire(plant, allow_tire_paths)
    return _Resolved(plant, control, float(limit) if limit is not None else None)


def prepare_job(
    scenario: str, setup: str, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, *, allow_tire_paths: bool = False,
) -> JobConfig:
    """Validate a job on a library scenario and resolve its parameters; bad input raises
    :class:`InputError`. Only library names are accepted (a job request never names a
    file of the server): ``tire.file`` must be a shipped tire unless ``allow_tire_paths``
    (the command line's own files)."""
    info = get_scenario(scenario)
    params = dict(params or {})
    r = _resolve_parameters(info.cueing_on_by_default, setup, duration_s, params,
                            allow_tire_paths)
    return JobConfig(scenario=info, setup_name=setup, plant=r.plant, control=r.control,
                     duration_s=duration_s, overrides=params,
                     workspace_limit_m=r.workspace_limit_m, spec=scenario)


def prepare_trajectory_job(
    path: Path, setup: str, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, *, allow_tire_paths: bool = False,
) -> tuple[JobConfig, ReferenceMotion]:
    """A job on an uploaded trajectory file (CSV or MCAP), source ``file``: cueing on by
    default, as for traffic scenarios. Bad files raise :class:`InputError` naming the file
    and line. The scenario is named ``file:<file name>`` in the metrics and outputs."""
    params = dict(params or {})
    r = _resolve_parameters(FILE_SOURCE.cueing_on_by_default, setup, duration_s, params,
                            allow_tire_paths)
    spec = file_spec(Path(path))
    ref = resolve(spec, allow_files=True).reference(r.plant.solver.dt_s)
    if duration_s is not None and duration_s < ref.duration_s:
        ref = ref.truncated(duration_s)
    job = JobConfig(scenario=FILE_SOURCE.info(ref), setup_name=setup, plant=r.plant,
                    control=r.control, duration_s=duration_s, overrides=params,
                    workspace_limit_m=r.workspace_limit_m, spec=spec)
    return job, ref


def prepare_sumo_config_job(
    run: ConfigRun, setup: str, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, seed: int = 0, *, allow_tire_paths: bool = False,
) -> tuple[JobConfig, ReferenceMotion]:
    """A job on one vehicle of a SUMO configuration (source ``sumocfg``, see
    :mod:`wmds_service.scenarios.sumocfg_source`): cueing on by default, as for traffic.
    Bad config, ego or window raise :class:`InputError` (fields ``sumo_config``, ``ego``,
    ``begin_s``, ``end_s``); a SUMO failure while running raises ``ScenarioError``."""
    params = dict(params or {})
    r = _resolve_parameters(SUMOCFG_SOURCE.cueing_on_by_default, setup, duration_s, params,
                            allow_tire_paths)
    spec = make_spec(run)
    ref = resolve(spec, allow_files=True).reference(r.plant.solver.dt_s, seed)
    if duration_s is not None and duration_s < ref.duration_s:
        ref = ref.truncated(duration_s)
    job = JobConfig(scenario=SUMOCFG_SOURCE.info(ref), setup_name=setup, plant=r.plant,
                    control=r.control, duration_s=duration_s, overrides=params,
                    workspace_limit_m=r.workspace_limit_m, spec=spec)
    return job, ref


def validate_job(
    scenario: str, setup: str, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, *, allow_tire_paths: bool = False,
) -> None:
    """Raise :class:`InputError` if the job is invalid (names, keys, values)."""
    prepare_job(scenario, setup, duration_s, params, allow_tire_paths=allow_tire_paths)


def job_reference(job: JobConfig, seed: int = 0) -> ReferenceMotion:
    """The reference motion of a prepared job (truncated to its duration)."""
    ref = resolve(job.spec, allow_files=True).reference(job.plant.solver.dt_s, seed)
    if job.duration_s is not None and job.duration_s < ref.duration_s:
        ref = ref.truncated(job.duration_s)
    return ref


def run_job(
    job: JobConfig, *, reference: ReferenceMotion | None = None,
    on_sample: FrameCallback | None = None, sample_every: int = 20, seed: int = 0,
    on_channels: ChannelCallback | None = None,
) -> tuple[SimulationResult, dict[str, Any]]:
    """Run a prepared job; returns the result and its metrics. ``on_channels`` (with
    ``on_sample``) gets the ``run.mcap`` channel values of each streamed step."""
    ref = reference if reference is not None else job_reference(job, seed)
    setup = get_setup(job.setup_name)
    on_chunk = None
    if on_sample is not None:
        on_chunk = _frame_emitter(on_sample, max(1, int(sample_every)), on_channels)
    result = simulate(ref, setup, job.plant, job.control, on_chunk=on_chunk)
    metrics = compute_metrics(result, overrides=job.overrides, limit_m=job.workspace_limit_m)
    return result, metrics


def _recorded(v: np.floating) -> float:
    """A recorded value as the shortest decimal that reads back to it: a float32 record's
    0.1 is sent as 0.1, not as its float64 expansion 0.10000000149011612."""
    return float(str(v))


def wheel_utilization(fx: np.ndarray, fy: np.ndarray, fz: np.ndarray) -> np.ndarray:
    """Friction utilisation |(Fx, Fy)| / Fz per wheel, 0 where a wheel carries Fz <= 1 N
    (off the ground): the per-wheel form of ``actuators.friction_utilization_max``."""
    f = np.hypot(fx, fy)
    return np.where(fz > 1.0, f / np.maximum(fz, 1.0), 0.0)


def _frame_emitter(on_sample: FrameCallback, every: int,
                   on_channels: ChannelCallback | None = None):
    from plant.layout import X, Y
    from wmds_service.outputs import channel_columns

    seq = [0]

    def emit(res: SimulationResult, k0: int, k1: int) -> None:
        start = ((k0 + every - 1) // every) * every
        rows = slice(start, k1, every)
        ax, ay, yz = res.perceived(rows)
        y = res.outputs[rows]
        util = wheel_utilization(y[:, Y.FX:Y.FX + 3], y[:, Y.FY:Y.FY + 3], y[:, Y.FZ:Y.FZ + 3])
        ref = res.reference
        duration = float(ref.duration_s)
        channels = None
        if on_channels is not None:
            channels = {topic: {name: v.tolist() for name, v in fields.items()}
                        for topic, fields in channel_columns(res, rows).items()}
        for j, k in enumerate(range(start, k1, every)):
            x = res.states[k + 1]
            frame = {
                "seq": seq[0], "t": float(res.t_s[k]),
                "ax_ref": float(ref.ax_m_s2[k]), "ay_ref": float(ref.ay_m_s2[k]),
                "yaw_acc_ref": float(ref.yaw_acc_rad_s2[k]),
                "ax": float(ax[j]), "ay": float(ay[j]), "yaw_acc": float(yz[j]),
                "x": _recorded(x[X.POS_X]), "y": _recorded(x[X.POS_Y]),
                "psi": _recorded(x[X.PSI]),
                "roll_tilt": _recorded(res.diagnostics[k, D.TILT_Y]),
                "pitch_tilt": _recorded(-res.diagnostics[k, D.TILT_X]),
                "util_0": float(util[j, 0]), "util_1": float(util[j, 1]),
                "util_2": float(util[j, 2]),
                "duration_s": duration,
            }
            seq[0] += 1
            on_sample(frame)
            if on_channels is not None and channels is not None:
                t = frame["t"]
                on_channels(t, {topic: {"t": t} | {name: values[j]
                                                    for name, values in fields.items()}
                                for topic, fields in channels.items()})

    return emit


def release_freed_memory() -> None:
    """Give the heap memory freed so far back to the system (glibc ``malloc_trim``; a no-op
    elsewhere): the metrics' and the plot data's temporaries would otherwise stay in the
    process's resident set while the MCAP is written (the 60 s run's peak RSS)."""
    if sys.platform.startswith("linux"):
        import ctypes

        try:  # the process's own symbols, as the job worker finds prctl (no library search)
            ctypes.CDLL(None).malloc_trim(0)
        except (OSError, AttributeError):  # not glibc (musl has no malloc_trim)
            pass


def write_artifacts(
    result: SimulationResult, metrics: dict[str, Any], out_dir: Path, *, mcap: bool = True,
    plots: bool = True, plotter: PlotProcess | None = None,
) -> None:
    """MCAP, plots and metrics.json of a run.

    The plots are drawn while the MCAP is written: by ``plotter`` (a
    :class:`~wmds_service.plot_process.PlotProcess` started before the run, which has imported
    matplotlib meanwhile) when given, else in a thread (the MCAP's kernels and zstd run
    without the GIL, so the two overlap in part). matplotlib is imported only when plots
    are asked for; a ``plotter`` is closed unused when they are not."""
    out_dir.mkdir(parents=True, exist_ok=True)
    if plotter is not None and not plots:
        plotter.close()
        plotter = None
    if plotter is not None:
        try:
            release_freed_memory()  # what the metrics freed, before the plot data is built
            plotter.submit(plot_data(result), out_dir)
            release_freed_memory()
            if mcap:
                write_mcap(result, out_dir)
            plotter.result()  # a plotting error is raised here
        finally:
            plotter.close()
    elif mcap and plots:
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(max_workers=1, thread_name_prefix="wmds-plots") as pool:
            drawn = pool.submit(write_plots, result, out_dir)
            write_mcap(result, out_dir)
            drawn.result()  # a plotting error is raised here, as without the thread
    elif mcap:
        write_mcap(result, out_dir)
    elif plots:
        write_plots(result, out_dir)
    write_metrics(metrics, out_dir)  # last: its presence marks a complete run folder


def run_to_directory(
    scenario: str, setup: str, out_dir: Path | str, *, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, on_sample: FrameCallback | None = None,
    sample_every: int = 20, seed: int = 0, on_channels: ChannelCallback | None = None,
    allow_tire_paths: bool = False, plots: bool = True,
) -> dict[str, Any]:
    """Validate, run, and write metrics.json, run.mcap and (``plots``) the plots into
    ``out_dir`` (``allow_tire_paths``: ``tire.file`` may be a path, see
    :func:`prepare_job`)."""
    job = prepare_job(scenario, setup, duration_s, params, allow_tire_paths=allow_tire_paths)
    result, metrics = run_job(job, on_sample=on_sample, sample_every=sample_every, seed=seed,
                              on_channels=on_channels)
    write_artifacts(result, metrics, Path(out_dir), plots=plots)
    return metrics


def upload_source_spec(upload: Mapping[str, Any], store: UploadStore) -> str:
    """The source spec of an upload job (``file:<stored file>`` or ``sumocfg:<stored
    config>?ego=...``), checked against the store: bad ids, kinds and config names raise
    :class:`InputError` (fields ``trajectory.upload``, ``sumo.upload``, ``sumo.config``,
    ``sumo.ego``, ``sumo.begin_s``, ``sumo.end_s``). The paths come from the store, never from
    the request."""
    kind = upload.get("kind")
    upload_id = str(upload.get("id"))
    try:
        if kind == "trajectory":
            return file_spec(store.trajectory(upload_id))
        if kind in ("sumo", "maneuvers"):
            config = store.sumo_config(upload_id, str(upload.get("config")))
            if kind == "maneuvers":
                return make_spec(ConfigRun(str(config), "-"))
            ego = upload.get("ego")
            if not isinstance(ego, str) or not ego:
                raise InputError("sumo.ego", "a vehicle id of the scenario is needed")
            begin, end = upload.get("begin_s"), upload.get("end_s")
            try:
                run = checked_run(ConfigRun(str(config), ego, begin, end))  # type: ignore[arg-type]
            except InputError as exc:
                raise InputError(f"sumo.{exc.field}", exc.message, exc.choices) from None
            return make_spec(run)
    except UploadNotFound as exc:
        field = "trajectory.upload" if kind == "trajectory" else "sumo.upload"
        raise InputError(field, str(exc)) from None
    raise InputError("upload", f"unknown upload job kind {kind!r}",
                     ("trajectory", "sumo", "maneuvers"))


def validate_upload_job(upload: Mapping[str, Any], store: UploadStore, setup: str,
                        duration_s: float | None, params: Mapping[str, Any], *,
                        allow_tire_paths: bool = False) -> None:
    """Raise :class:`InputError` if an upload job is invalid (without running SUMO)."""
    upload_source_spec(upload, store)
    if upload.get("kind") != "maneuvers":
        _resolve_parameters(True, setup, duration_s, dict(params), allow_tire_paths)


def mine_to_directory(config: Path | str, out_dir: Path | str, *, seed: int = 0
                      ) -> dict[str, Any]:
    """The maneuver mining of a SUMO configuration as a job: ``maneuvers.json`` (the rows of
    ``wmds sumo-maneuvers --json``) and ``metrics.json`` (counts by kind)."""
    import json

    from wmds_service.scenarios.maneuvers import KINDS, mine

    rows = mine(config, seed=seed)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "maneuvers.json").write_text(json.dumps([m.row() for m in rows], indent=1))
    metrics: dict[str, Any] = {
        "scenario": f"sumocfg:{Path(config).name}", "maneuvers": len(rows),
        "by_kind": {k: sum(m.kind == k for m in rows) for k in KINDS},
        "signalised_left_turns": sum(m.kind == "left-turn" and m.signalised for m in rows),
    }
    write_metrics(metrics, out)
    return metrics


def run_upload_to_directory(
    upload: Mapping[str, Any], store: UploadStore, setup: str, out_dir: Path | str, *,
    duration_s: float | None = None, params: Mapping[str, Any] | None = None,
    on_sample: FrameCallback | None = None, sample_every: int = 20, seed: int = 0,
    allow_tire_paths: bool = False, plots: bool = True,
) -> dict[str, Any]:
    """:func:`run_to_directory` for an upload job (``JobSpec.upload``)."""
    spec = upload_source_spec(upload, store)
    if upload.get("kind") == "maneuvers":
        return mine_to_directory(parse_spec(spec).config, out_dir, seed=seed)
    if spec.startswith("file:"):
        job, ref = prepare_trajectory_job(Path(spec[len("file:"):]), setup, duration_s, params,
                                          allow_tire_paths=allow_tire_paths)
    else:
        job, ref = prepare_sumo_config_job(parse_spec(spec), setup, duration_s, params, seed,
                                           allow_tire_paths=allow_tire_paths)
    result, metrics = run_job(job, reference=ref, on_sample=on_sample,
                              sample_every=sample_every, seed=seed)
    write_artifacts(result, metrics, Path(out_dir), plots=plots)
    return metrics
