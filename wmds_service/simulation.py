"""``simulate(reference, setup, plant_params, control_params)``: one run, one frozen result.

The loop itself is compiled (``wmds_service.control.closed_loop.run_chunk``); this module
prepares the arrays, runs the loop in chunks (handing each finished chunk to an optional
callback for live consumers) and packs the recorded signals into a :class:`SimulationResult`.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plant.layout import NOISE, U, X, Y
from plant.model import build_plant_vector, initial_state
from plant.params import GRAVITY_M_S2, PlantParams
from plant.plant_tire import load_plant_tire
from wmds_service.control.closed_loop import (
    LW,
    initial_controller_state,
    initial_outputs,
    run_chunk,
)
from wmds_service.control.layout import CS, REF, D, McaMode
from wmds_service.control.params import ControlParams, Setup, build_control_vector
from wmds_service.reference import ReferenceMotion

FloatArray = NDArray[np.float64]
ChunkCallback = Callable[["SimulationResult", int, int], None]
DEFAULT_CHUNK_STEPS = 500
RECORD_DTYPE = np.float32  # recorded signals: 7 significant digits, half the memory of float64


def column(a: NDArray[np.floating], j: int) -> FloatArray:
    """Column ``j`` of a recorded array as float64, whatever the record's type (sums and
    differences of a float32 record are taken in float64)."""
    return a[:, j].astype(np.float64)


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """One run: the time grid, the recorded arrays (named indices in the layouts; float32
    unless ``simulate(record_dtype=...)`` asked for float64), and the inputs that produced
    it. Arrays are read-only once the run has finished."""

    reference: ReferenceMotion
    setup: Setup
    plant_params: PlantParams
    control_params: ControlParams
    t_s: FloatArray
    states: NDArray[np.floating]  # (n+1, X.N) plant states, k = 0..n
    outputs: NDArray[np.floating]  # (n, Y.N) plant outputs of each step
    inputs: NDArray[np.floating]  # (n, U.N) hub torque and steer demands
    diagnostics: NDArray[np.floating]  # (n, D.N) controller diagnostics
    params_hash: str
    # the model-predictive MCA's counters and solve times (mca.mode = mpc), else None;
    # filled in while the run goes
    cueing: dict[str, Any] | None = None

    @property
    def n_steps(self) -> int:
        return int(self.outputs.shape[0])

    def perceived(self, rows: slice = slice(None)) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Simulated ax, ay, yaw acceleration the driver gets: the platform's true
        acceleration plus the tilt's gravity component (paper eq. 9-11 'sim'), for the
        steps ``rows`` (default: all)."""
        g = GRAVITY_M_S2
        y = self.outputs[rows]
        d = self.diagnostics[rows]
        ax = column(y, Y.AX_TRUE) + g * np.sin(column(d, D.TILT_X))
        ay = column(y, Y.AY_TRUE) + g * np.sin(column(d, D.TILT_Y))
        return ax, ay, column(y, Y.YAW_ACC_TRUE)


def params_hash(plant: PlantParams, control: ControlParams, setup: Setup) -> str:
    """sha256 of the full parameter set and setup (identifies a configuration).

    With the classical MCA the ``mca`` section (the MPC's parameters, which then do not act)
    is left out, so a classical configuration keeps the hash it had before the MPC existed."""
    ctrl = asdict(control)
    if control.mca.mode == McaMode.CLASSICAL:
        del ctrl["mca"]
    blob = json.dumps(
        {"plant": asdict(plant), "control": ctrl, "setup": asdict(setup)},
        sort_keys=True,
    )
    return hashlib.sha256(blob.encode()).hexdigest()


def reference_array(ref: ReferenceMotion) -> FloatArray:
    """(n, REF.N) array the loop reads."""
    r = np.empty((ref.n_samples, REF.N))
    r[:, REF.AX] = ref.ax_m_s2
    r[:, REF.AY] = ref.ay_m_s2
    r[:, REF.YAW_RATE] = ref.yaw_rate_rad_s
    r[:, REF.YAW_ACC] = ref.yaw_acc_rad_s2
    r[:, REF.YAW] = ref.yaw_rad - ref.yaw_rad[0]
    r[:, REF.SPEED] = ref.speed_m_s
    return r


def has_sensor_noise(plant: PlantParams) -> bool:
    """Whether any sensor has noise (else the loop reads one row of zeros for every step)."""
    s = plant.sensors
    return max(s.imu_accel_noise_std_m_s2, s.imu_gyro_noise_std_rad_s,
               s.imu_yaw_acc_noise_std_rad_s2, s.encoder_noise_std_rad_s) > 0.0


def sensor_noise(plant: PlantParams, n: int) -> FloatArray:
    """Seeded standard-normal sensor noise samples (zeros when every std is zero)."""
    s = plant.sensors
    if not has_sensor_noise(plant):
        return np.zeros((n, NOISE.N))
    return np.random.default_rng(s.seed).standard_normal((n, NOISE.N))


@dataclass(frozen=True, slots=True)
class LoopInputs:
    """Everything the compiled loop reads besides the reference, built once per run by
    :func:`build_loop` (``simulate`` and the benchmark's replays use the same)."""

    plant_vector: FloatArray  # (P.N,)
    tire_vector: FloatArray  # the plant tire's coefficients
    control_vector: FloatArray  # (C.N,)
    x0: FloatArray  # (X.N,) initial plant state
    cs0: FloatArray  # (CS.N,) initial controller state
    y0: FloatArray  # (Y.N,) plant outputs "before step 0"


def build_loop(
    reference: ReferenceMotion, setup: Setup, plant_params: PlantParams,
    control_params: ControlParams, *, start_moving: bool | None = None,
) -> LoopInputs:
    """The loop's parameter vectors and initial states for a run (see :func:`simulate` for
    ``start_moving``)."""
    if start_moving is None:
        start_moving = control_params.washout.enabled == 0
    if start_moving:
        x0 = initial_state(plant_params, speed_m_s=float(reference.speed_m_s[0]),
                           yaw_rate_rad_s=float(reference.yaw_rate_rad_s[0]))
    else:
        x0 = initial_state(plant_params)
    cv = build_control_vector(control_params, plant_params, setup, full_scale=start_moving)
    return LoopInputs(
        plant_vector=build_plant_vector(plant_params),
        tire_vector=load_plant_tire(plant_params).as_array(),
        control_vector=cv, x0=x0, cs0=initial_controller_state(x0, cv),
        y0=initial_outputs(x0))


def simulate(
    reference: ReferenceMotion,
    setup: Setup,
    plant_params: PlantParams,
    control_params: ControlParams,
    *,
    start_moving: bool | None = None,
    on_chunk: ChunkCallback | None = None,
    chunk_steps: int = DEFAULT_CHUNK_STEPS,
    record_dtype: type[np.floating] = RECORD_DTYPE,
) -> SimulationResult:
    """Run ``reference`` through MCA -> MC -> plant with ``setup``.

    Parameters
    ----------
    start_moving : bool, optional
        Start the WMDS with the reference vehicle's initial speed and yaw rate (the WMDS
        then drives the maneuver at full scale, as in the paper's tests with washout off).
        Default: True when washout is off, False (start at rest) when it is on.
    on_chunk : callable, optional
        ``on_chunk(partial_result, k0, k1)`` after steps k0..k1-1 are done (live streams).
    record_dtype : numpy float type
        Type of the recorded arrays (default float32: 7 significant digits, half the memory
        of a float64 record). The loop itself always runs in float64 on its own working
        arrays, so the record's precision does not change the run.
    """
    dt = plant_params.solver.dt_s
    if not math.isclose(reference.dt_s, dt, rel_tol=1e-9):
        raise ValueError(f"reference dt {reference.dt_s} s differs from solver.dt_s {dt} s")
    n = reference.n_samples - 1
    if record_dtype not in (np.float32, np.float64):
        raise ValueError(f"record_dtype must be numpy.float32 or numpy.float64, got {record_dtype}")
    loop = build_loop(reference, setup, plant_params, control_params,
                      start_moving=start_moving)
    pp, tp, cv, x0 = loop.plant_vector, loop.tire_vector, loop.control_vector, loop.x0
    # the loop's float64 working arrays: plant and controller states as ping-pong buffers
    xw = np.empty((2, X.N))
    xw[0] = x0
    css = np.empty((2, CS.N))
    css[0] = loop.cs0
    # the record, every row written by the loop
    xs = np.empty((n + 1, X.N), dtype=record_dtype)
    xs[0] = x0
    ys = np.empty((n, Y.N), dtype=record_dtype)
    us = np.empty((n, U.N), dtype=record_dtype)
    ds = np.empty((n, D.N), dtype=record_dtype)
    refs = reference_array(reference)
    noise = sensor_noise(plant_params, n) if has_sensor_noise(plant_params) else np.zeros(
        (1, NOISE.N))
    y_last = loop.y0.copy()
    work = np.empty(LW.N)
    mpc = None
    cueing: dict[str, Any] | None = None
    if control_params.mca.mode == McaMode.MPC:
        from wmds_service.control.mpc import CueingMpc, vehicle_specific_force

        mpc = CueingMpc(refs, vehicle_specific_force(reference), plant_params, control_params)
        cueing = {}
    result = SimulationResult(
        reference=reference, setup=setup, plant_params=plant_params,
        control_params=control_params, t_s=np.asarray(reference.t_s[:n]), states=xs,
        outputs=ys, inputs=us, diagnostics=ds,
        params_hash=params_hash(plant_params, control_params, setup), cueing=cueing,
    )
    k = 0
    step = max(1, chunk_steps) if on_chunk is not None else n
    while k < n:
        k1 = min(n, k + step)
        if mpc is None:
            run_chunk(k, k1, refs, noise, pp, tp, cv, xw, css, y_last, work, xs, ys, us, ds)
        else:
            # the MPC plans each of its periods, the loop runs it, the MPC reads what it did
            kk = k
            while kk < k1:
                kk1 = min(k1, kk + mpc.period)
                mpc.fill(kk, kk1, css[kk % 2], xw[kk % 2])
                run_chunk(kk, kk1, refs, noise, pp, tp, cv, xw, css, y_last, work, xs, ys, us,
                          ds)
                mpc.observe(kk, kk1, ys, ds)
                kk = kk1
        if on_chunk is not None:
            on_chunk(result, k, k1)
        k = k1
    if mpc is not None and cueing is not None:
        cueing.update(mpc.summary())
    for arr in (xs, ys, us, ds):
        arr.setflags(write=False)
    return result
