"""Run one job into an output folder: the function the CLI, sweeps and the service call.

Contract (stable; used by ``api/`` and ``wmds_service/jobs``):

``run_to_directory(scenario, setup, out_dir, *, duration_s=None, params=None, on_sample=None,
sample_every=20, seed=0) -> dict``
    Runs ``scenario`` with control ``setup`` through MCA -> MC -> plant, writes
    ``metrics.json``, ``run.mcap`` and PNG plots into ``out_dir`` (created if needed), and
    returns the metrics dict (the content of metrics.json). ``params`` maps dotted parameter
    keys (``tire.cornering_stiffness_scale``) to numbers. ``on_sample(frame: dict)`` is called
    every ``sample_every`` simulation steps with a frame of plain floats:
    ``seq, t, ax_ref, ay_ref, yaw_acc_ref, ax, ay, yaw_acc, x, y, psi, roll_tilt, pitch_tilt``.
    Bad names/values raise :class:`wmds_service.errors.InputError` (a ValueError) whose
    ``field`` names the offending field and ``choices`` lists valid names where that applies.
"""

from __future__ import annotations

import math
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
from wmds_service.outputs import write_mcap, write_metrics, write_plots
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
MAX_DURATION_S = 3600.0
# run-level keys that are neither plant nor control parameters
RUN_KEYS = ("workspace.limit_m",)


def list_scenarios() -> list[ScenarioInfo]:
    return _list_scenarios()


def list_setups() -> list[str]:
    return list(SETUPS)


def parameter_keys() -> tuple[str, ...]:
    """Every dotted key a job may override."""
    return (*plant_keys(), *control_keys(), *RUN_KEYS)


def _split_params(params: Mapping[str, Any]) -> tuple[dict, dict, dict]:
    plant: dict[str, Any] = {}
    control: dict[str, Any] = {}
    run: dict[str, Any] = {}
    valid = parameter_keys()
    for key, value in params.items():
        if key not in valid:
            raise InputError(f"params.{key}", "unknown parameter", valid)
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


def _resolve_parameters(
    cueing_on_by_default: bool, setup: str, duration_s: float | None,
    params: Mapping[str, Any],
) -> _Resolved:
    """Check the setup, duration and overrides; resolve plant and control parameters."""
    get_setup(setup)
    if duration_s is not None:
        if isinstance(duration_s, bool) or not isinstance(duration_s, int | float) or not (
                math.isfinite(duration_s) and 0.0 < duration_s <= MAX_DURATION_S):
            raise InputError("duration_s", f"must be a number in (0, {MAX_DURATION_S}] s, "
                             f"got {duration_s!r}")
    plant_o, control_o, run_o = _split_params(params)
    # paper maneuvers: tilt coordination and washout off (paper §4); traffic, files: on
    cue = 1 if cueing_on_by_default else 0
    control_o = {"tilt.enabled": cue, "washout.enabled": cue, **control_o}
    try:
        plant = apply_overrides(load_plant_params(), plant_o)
        control = load_control_params(overrides=control_o)
    except ParameterError as exc:
        raise InputError(f"params.{exc.key}", str(exc), exc.choices) from exc
    limit = run_o.get("workspace.limit_m")
    if limit is not None and not (isinstance(limit, int | float) and limit > 0):
        raise InputError("params.workspace.limit_m", f"must be > 0, got {limit!r}")
    return _Resolved(plant, control, float(limit) if limit is not None else None)


def prepare_job(
    scenario: str, setup: str, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None,
) -> JobConfig:
    """Validate a job on a library scenario and resolve its parameters; bad input raises
    :class:`InputError`. Only library names are accepted (a job request never names a
    file of the server)."""
    info = get_scenario(scenario)
    params = dict(params or {})
    r = _resolve_parameters(info.cueing_on_by_default, setup, duration_s, params)
    return JobConfig(scenario=info, setup_name=setup, plant=r.plant, control=r.control,
                     duration_s=duration_s, overrides=params,
                     workspace_limit_m=r.workspace_limit_m, spec=scenario)


def prepare_trajectory_job(
    path: Path, setup: str, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None,
) -> tuple[JobConfig, ReferenceMotion]:
    """A job on an uploaded trajectory file (CSV or MCAP), source ``file``: cueing on by
    default, as for traffic scenarios. Bad files raise :class:`InputError` naming the file
    and line. The scenario is named ``file:<file name>`` in the metrics and outputs."""
    params = dict(params or {})
    r = _resolve_parameters(FILE_SOURCE.cueing_on_by_default, setup, duration_s, params)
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
    params: Mapping[str, Any] | None = None, seed: int = 0,
) -> tuple[JobConfig, ReferenceMotion]:
    """A job on one vehicle of a SUMO configuration (source ``sumocfg``, see
    :mod:`wmds_service.scenarios.sumocfg_source`): cueing on by default, as for traffic.
    Bad config, ego or window raise :class:`InputError` (fields ``sumo_config``, ``ego``,
    ``begin_s``, ``end_s``); a SUMO failure while running raises ``ScenarioError``."""
    params = dict(params or {})
    r = _resolve_parameters(SUMOCFG_SOURCE.cueing_on_by_default, setup, duration_s, params)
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
    params: Mapping[str, Any] | None = None,
) -> None:
    """Raise :class:`InputError` if the job is invalid (names, keys, values)."""
    prepare_job(scenario, setup, duration_s, params)


def job_reference(job: JobConfig, seed: int = 0) -> ReferenceMotion:
    """The reference motion of a prepared job (truncated to its duration)."""
    ref = resolve(job.spec, allow_files=True).reference(job.plant.solver.dt_s, seed)
    if job.duration_s is not None and job.duration_s < ref.duration_s:
        ref = ref.truncated(job.duration_s)
    return ref


def run_job(
    job: JobConfig, *, reference: ReferenceMotion | None = None,
    on_sample: FrameCallback | None = None, sample_every: int = 20, seed: int = 0,
) -> tuple[SimulationResult, dict[str, Any]]:
    """Run a prepared job; returns the result and its metrics."""
    ref = reference if reference is not None else job_reference(job, seed)
    setup = get_setup(job.setup_name)
    on_chunk = None
    if on_sample is not None:
        on_chunk = _frame_emitter(on_sample, max(1, int(sample_every)))
    result = simulate(ref, setup, job.plant, job.control, on_chunk=on_chunk)
    metrics = compute_metrics(result, overrides=job.overrides, limit_m=job.workspace_limit_m)
    return result, metrics


def _recorded(v: np.floating) -> float:
    """A recorded value as the shortest decimal that reads back to it: a float32 record's
    0.1 is sent as 0.1, not as its float64 expansion 0.10000000149011612."""
    return float(str(v))


def _frame_emitter(on_sample: FrameCallback, every: int):
    from plant.layout import X

    seq = [0]

    def emit(res: SimulationResult, k0: int, k1: int) -> None:
        start = ((k0 + every - 1) // every) * every
        rows = slice(start, k1, every)
        ax, ay, yz = res.perceived(rows)
        ref = res.reference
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
            }
            seq[0] += 1
            on_sample(frame)

    return emit


def write_artifacts(
    result: SimulationResult, metrics: dict[str, Any], out_dir: Path, *, mcap: bool = True,
    plots: bool = True,
) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    if mcap:
        write_mcap(result, out_dir)
    if plots:
        write_plots(result, out_dir)
    write_metrics(metrics, out_dir)  # last: its presence marks a complete run folder


def run_to_directory(
    scenario: str, setup: str, out_dir: Path | str, *, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, on_sample: FrameCallback | None = None,
    sample_every: int = 20, seed: int = 0,
) -> dict[str, Any]:
    """Validate, run, and write metrics.json, run.mcap and plots into ``out_dir``."""
    job = prepare_job(scenario, setup, duration_s, params)
    result, metrics = run_job(job, on_sample=on_sample, sample_every=sample_every, seed=seed)
    write_artifacts(result, metrics, Path(out_dir))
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
                        duration_s: float | None, params: Mapping[str, Any]) -> None:
    """Raise :class:`InputError` if an upload job is invalid (without running SUMO)."""
    upload_source_spec(upload, store)
    if upload.get("kind") != "maneuvers":
        _resolve_parameters(True, setup, duration_s, dict(params))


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
) -> dict[str, Any]:
    """:func:`run_to_directory` for an upload job (``JobSpec.upload``)."""
    spec = upload_source_spec(upload, store)
    if upload.get("kind") == "maneuvers":
        return mine_to_directory(parse_spec(spec).config, out_dir, seed=seed)
    if spec.startswith("file:"):
        job, ref = prepare_trajectory_job(Path(spec[len("file:"):]), setup, duration_s, params)
    else:
        job, ref = prepare_sumo_config_job(parse_spec(spec), setup, duration_s, params, seed)
    result, metrics = run_job(job, reference=ref, on_sample=on_sample,
                              sample_every=sample_every, seed=seed)
    write_artifacts(result, metrics, Path(out_dir))
    return metrics
