"""Benchmark of one run: real-time factor, compile time, µs per step per component, memory.

``run_bench(...)`` measures, for one scenario x setup (default ``horizontal8`` x ``dynCLC``,
60 s at the solver step):

* ``compile_s``: the first call of the compiled loop in this process (a compile or a load
  from numba's on-disk cache; ``compile_cache_hit`` says which, from the dispatcher's cache
  statistics), and in fresh subprocesses the cold compile (empty cache directory) and the
  cache load (same directory, second process);
* the whole loop: :func:`wmds_service.simulation.simulate` without metrics or MCAP, best of
  ``repeats``; ``realtime_factor`` = simulated s / wall s (compile excluded);
* µs per step of each component, each called in a compiled loop (the helpers below call the
  real kernels) over inputs recorded from that run: the tire (:func:`tire_forces`, three calls
  per step), motion control (:func:`controller_step`) and the plant (:func:`plant_step`);
* outside the timed part: metrics, MCAP writing (time and size), plots, and the peak RSS of a
  fresh subprocess that does only the run (``run_job``: simulate + metrics, full recording),
  then also the same after writing the artifacts.

The bench process pins itself to one CPU (``os.sched_setaffinity``) where the OS allows it;
subprocesses inherit the affinity. Times are wall-clock ``time.perf_counter``; every figure of
the timed part is the best of ``repeats`` (other processes may share the machine).
"""

from __future__ import annotations

import json
import os
import platform
import resource
import sys
import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plant import _aot
from plant._jit import JIT_ENABLED, kernel, kernel_source_hash
from plant.model import plant_step
from plant.tire import tire_forces
from wmds_service.control.closed_loop import controller_step
from wmds_service.processes import run_python

FloatArray = NDArray[np.float64]
RSS_LIMIT_MB = 200.0
TIRE_CALLS_PER_STEP = 3
COMPILE_PROBE_S = 0.01  # reference length of the first (compiling) call
# a fresh interpreter that times its own imports of the simulation stack
_CHILD_CODE = (
    "import json, sys, time; t0 = time.perf_counter(); import wmds_service.studies.bench as b; "
    "print(json.dumps(b._child(sys.argv[1:], t0)))"
)


@kernel
def _tire_loop(
    tp: FloatArray, fz: FloatArray, kappa: FloatArray, alpha: FloatArray, vx: FloatArray,
) -> float:
    """Call :func:`tire_forces` at every recorded operating point; returns a checksum (so
    the calls cannot be optimised away)."""
    acc = 0.0
    for i in range(fz.shape[0]):
        fx, fy, mz = tire_forces(tp, fz[i], kappa[i], alpha[i], 0.0, vx[i])
        acc += fx + fy + mz
    return acc


@kernel
def _plant_loop(
    xs: FloatArray, us: FloatArray, noise: FloatArray, pp: FloatArray, tp: FloatArray,
    x_new: FloatArray, y: FloatArray, work: FloatArray,
) -> float:
    """Call :func:`plant_step` on every recorded (state, input) pair of a run (``x_new``,
    ``y``, ``work``: scratch)."""
    acc = 0.0
    for k in range(us.shape[0]):
        plant_step(xs[k], us[k], noise[k], pp, tp, x_new, y, work)
        acc += x_new[0]
    return acc


@kernel
def _controller_loop(
    cs: FloatArray, y_meas: FloatArray, xs: FloatArray, refs: FloatArray, c: FloatArray,
    tp: FloatArray, u: FloatArray, d: FloatArray, work: FloatArray,
) -> float:
    """Replay :func:`controller_step` over a run's recorded measurements and true states.

    ``cs`` (2, CS.N) holds the initial controller state in row 0 and is used as a
    ping-pong buffer: with the run's own inputs the replay retraces the run's controller
    trajectory exactly. ``u``, ``d``, ``work``: scratch.
    """
    acc = 0.0
    for k in range(y_meas.shape[0]):
        controller_step(cs[k % 2], y_meas[k], xs[k], refs[k], c, tp, u, cs[(k + 1) % 2], d,
                        work)
        acc += u[0]
    return acc


def pin_to_one_cpu(cpu: int = 0) -> list[int] | None:
    """Pin this process (and its future children) to ``cpu``.

    Parameters
    ----------
    cpu : int
        Index of the CPU to run on.

    Returns
    -------
    list of int or None
        The CPUs this process may run on afterwards; None where the OS has no affinity call.
    """
    if not hasattr(os, "sched_setaffinity"):
        return None
    try:
        os.sched_setaffinity(0, {cpu})
    except OSError:
        pass  # not allowed or no such CPU: keep the current set, reported below
    return sorted(os.sched_getaffinity(0))


def _best(fn: Callable[[], Any], repeats: int) -> tuple[float, float, Any]:
    """Best wall time and best thread CPU time [s] of ``repeats`` calls of ``fn()``, and the
    last return value. On a shared machine the CPU time shows what the wall time lost to
    other processes."""
    best = float("inf")
    best_cpu = float("inf")
    out = None
    for _ in range(max(1, repeats)):
        c0 = time.thread_time()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.thread_time() - c0)
    return best, best_cpu, out


def _cache_hit(dispatcher: Any) -> bool | None:
    """Whether a numba dispatcher's compile came from the disk cache (None: no JIT)."""
    stats = getattr(dispatcher, "stats", None)
    if stats is None:
        return None
    if stats.cache_hits:
        return True
    if stats.cache_misses:
        return False
    return None


def _run_child(args: list[str], numba_cache_dir: str | None = None) -> dict[str, Any]:
    proc = run_python(["-c", _CHILD_CODE, *args], numba_cache_dir=numba_cache_dir)
    if proc.returncode != 0:
        raise RuntimeError(f"bench child {args} failed:\n{proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def fresh_process_compile(scenario: str, setup: str) -> dict[str, Any]:
    """Cold compile and cache load of the loop, each in a fresh process.

    The first child runs with an empty numba cache directory (a cold compile of every
    kernel), the second with the directory the first one filled (a pure cache load).

    Parameters
    ----------
    scenario, setup : str
        Scenario and control setup of the probe run.

    Returns
    -------
    dict
        ``compile_cold_s``, ``compile_cache_load_s`` [s] (the first call of the loop in each
        child), whether each was a cache hit, and ``import_s`` [s] (importing the simulation
        stack in the second child).
    """
    with tempfile.TemporaryDirectory(prefix="wmds-bench-numba-") as cache:
        cold = _run_child(["compile", scenario, setup], cache)
        warm = _run_child(["compile", scenario, setup], cache)
    return {"compile_cold_s": cold["first_call_s"], "compile_cold_cache_hit": cold["cache_hit"],
            "compile_cache_load_s": warm["first_call_s"],
            "compile_cache_load_hit": warm["cache_hit"], "import_s": warm["import_s"]}


def peak_rss_of_run(
    scenario: str, setup: str, duration_s: float | None,
    params: Mapping[str, Any] | None = None, *, artifacts: bool = True,
) -> dict[str, Any]:
    """Peak resident memory [MB] of a fresh process that does only one run (``run_job``:
    simulate at full recording + metrics), and optionally then writes its artifacts.

    The peak is ``getrusage(RUSAGE_SELF).ru_maxrss``. Linux carries ``ru_maxrss`` over
    ``fork``/``vfork`` + ``exec``, so a child started from a large parent reports at least the
    parent's peak; the child therefore also reads ``VmHWM`` (the high-water mark of its own
    address space, fresh at ``exec``) from ``/proc/self/status``, and ``peak_rss_mb`` is that
    where it exists. Call this before the calling process has grown.

    Parameters
    ----------
    scenario, setup : str
        Scenario and control setup of the run.
    duration_s : float or None
        Run only the first ``duration_s`` seconds (None: the whole scenario).
    params : mapping, optional
        Dotted parameter overrides.
    artifacts : bool
        Also write MCAP, plots and metrics.json (to a temporary folder) after the run.

    Returns
    -------
    dict
        ``peak_rss_mb`` (after the run), ``peak_rss_getrusage_mb``, ``baseline_rss_mb`` (after
        the imports and the reference, before the run), ``peak_rss_artifacts_mb`` (after also
        writing the artifacts; None if ``artifacts`` is False), ``rss_cache_hit`` (the child
        loaded the loop from the numba cache).
    """
    args = ["rss", scenario, setup, "" if duration_s is None else repr(duration_s),
            "1" if artifacts else "0", json.dumps(dict(params or {}))]
    return _run_child(args)


def _wheel_vx(xs: FloatArray, pp: FloatArray) -> FloatArray:
    """(n, 3) wheel-frame contact-point speed vcx [m/s] per state, as :func:`plant_step`."""
    from plant.layout import P, X

    psi = xs[:, X.PSI]
    vxb = np.cos(psi) * xs[:, X.VEL_X] + np.sin(psi) * xs[:, X.VEL_Y]
    vyb = -np.sin(psi) * xs[:, X.VEL_X] + np.cos(psi) * xs[:, X.VEL_Y]
    r = xs[:, X.YAW_RATE]
    out = np.empty((xs.shape[0], 3))
    for i in range(3):
        ui = vxb - r * pp[P.WHEEL_Y + i]
        vi = vyb + r * pp[P.WHEEL_X + i]
        d = xs[:, X.DELTA + i]
        out[:, i] = np.cos(d) * ui + np.sin(d) * vi
    return out


def component_times(ref: Any, st: Any, plant: Any, control: Any, repeats: int
                    ) -> tuple[dict[str, float], float]:
    """µs per step of the tire (3 calls), motion control and plant, each replayed in a
    compiled loop over the inputs recorded from a float64 run of the same configuration (so
    that the replays retrace it exactly); and µs per tire call. Best of ``repeats``."""
    from plant.layout import U, X, Y
    from plant.model import PLANT_WORK
    from wmds_service.control.closed_loop import CW
    from wmds_service.control.layout import D
    from wmds_service.simulation import build_loop, reference_array, sensor_noise, simulate

    full = simulate(ref, st, plant, control, record_dtype=np.float64)
    n = full.n_steps
    loop = build_loop(ref, st, plant, control)  # what simulate() ran on
    pp, tp, cv = loop.plant_vector, loop.tire_vector, loop.control_vector
    xs = np.ascontiguousarray(full.states)
    us = np.ascontiguousarray(full.inputs)
    ys = np.ascontiguousarray(full.outputs)
    noise = sensor_noise(plant, n)
    refs = reference_array(ref)
    y_meas = np.vstack([loop.y0[None, :], ys[:-1]])
    cs0 = loop.cs0

    fz = np.ascontiguousarray(ys[:, Y.FZ:Y.FZ + 3]).ravel()
    kappa = np.ascontiguousarray(ys[:, Y.KAPPA:Y.KAPPA + 3]).ravel()
    alpha = np.ascontiguousarray(ys[:, Y.ALPHA:Y.ALPHA + 3]).ravel()
    vx = np.ascontiguousarray(_wheel_vx(xs[:-1], pp)).ravel()
    contact = fz > 0.0  # the plant calls the tire only for a wheel on the ground
    fz, kappa, alpha, vx = fz[contact], kappa[contact], alpha[contact], vx[contact]

    def tire() -> float:
        return _tire_loop(tp, fz, kappa, alpha, vx)

    def plant_only() -> float:
        return _plant_loop(xs, us, noise, pp, tp, np.empty(X.N), np.empty(Y.N),
                           np.empty(PLANT_WORK))

    def controller_only() -> float:
        cs = np.empty((2, cs0.shape[0]))
        cs[0] = cs0
        return _controller_loop(cs, y_meas, xs, refs, cv, tp, np.empty(U.N), np.empty(D.N),
                                np.empty(CW.N))

    for fn in (tire, plant_only, controller_only):
        fn()  # compile / cache load of the helper, not timed
    tire_s, _, _ = _best(tire, repeats)
    plant_s, _, _ = _best(plant_only, repeats)
    mc_s, _, _ = _best(controller_only, repeats)
    us_tire_call = tire_s / max(1, fz.shape[0]) * 1e6
    return {"tire": us_tire_call * TIRE_CALLS_PER_STEP, "motion_control": mc_s / n * 1e6,
            "plant": plant_s / n * 1e6}, us_tire_call


def artifact_times(result: Any, limit_m: float | None, plots: bool) -> dict[str, Any]:
    """Seconds of the metrics, the MCAP (and its bytes) and, with ``plots``, the plots
    (matplotlib imported before the clock starts) of ``result``; not best-of."""
    from wmds_service.metrics import compute_metrics
    from wmds_service.outputs import write_mcap
    from wmds_service.plots import write_plots

    t0 = time.perf_counter()
    compute_metrics(result, overrides={}, limit_m=limit_m)
    out: dict[str, Any] = {"metrics_s": time.perf_counter() - t0, "plots_s": None}
    with tempfile.TemporaryDirectory(prefix="wmds-bench-") as tmp:
        t0 = time.perf_counter()
        path = write_mcap(result, Path(tmp))
        out["mcap_s"] = time.perf_counter() - t0
        out["mcap_bytes"] = int(path.stat().st_size)
        if plots:
            import matplotlib

            matplotlib.use("Agg")
            import matplotlib.pyplot  # noqa: F401  (import time is not plotting time)

            t0 = time.perf_counter()
            write_plots(result, Path(tmp))
            out["plots_s"] = time.perf_counter() - t0
    return out


def run_bench(
    scenario: str = "horizontal8", setup: str = "dynCLC", *, duration_s: float | None = None,
    params: Mapping[str, Any] | None = None, repeats: int = 3, cpu: int | None = 0,
    cold: bool = True, rss: bool = True, plots: bool = True,
) -> dict[str, Any]:
    """Measure one run and its components (see the module docstring).

    Parameters
    ----------
    scenario, setup : str
        Scenario and control setup names (``wmds scenarios``, ``wmds setups``).
    duration_s : float, optional
        Run only the first ``duration_s`` seconds of the scenario (default: all of it).
    params : mapping, optional
        Dotted parameter overrides, as for ``wmds run --set`` (``wmds params``).
    repeats : int
        Timed repetitions; every timed figure is the best of them.
    cpu : int or None
        CPU to pin this process to; None leaves the affinity alone.
    cold : bool
        Also measure the cold compile and the cache load in fresh subprocesses.
    rss : bool
        Also measure the peak RSS of the run in a fresh subprocess.
    plots : bool
        Also time writing the PNG plots.

    Returns
    -------
    dict
        Plain JSON-serialisable figures: ``realtime_factor``, ``wall_s`` [s], ``compile_s``
        [s], ``us_per_step`` {``tire``, ``motion_control``, ``plant``, ``loop``} [µs],
        ``metrics_s``, ``mcap_s`` [s], ``mcap_bytes``, ``plots_s`` [s], ``peak_rss_mb``
        [MB] (None where not measured) and the context of the measurement.
    """
    affinity = pin_to_one_cpu(cpu) if cpu is not None else None
    # first, while this process is still small (see peak_rss_of_run)
    params = dict(params or {})
    rss_info = (peak_rss_of_run(scenario, setup, duration_s, params, artifacts=plots)
                if rss else {})

    from wmds_service.control.closed_loop import run_chunk
    from wmds_service.control.params import get_setup
    from wmds_service.runner import job_reference, prepare_job
    from wmds_service.simulation import simulate

    job = prepare_job(scenario, setup, duration_s, params)
    ref = job_reference(job)
    st = get_setup(setup)
    plant, control = job.plant, job.control

    # ---- first call: compile or cache load (a short reference, same array types)
    probe = ref.truncated(min(COMPILE_PROBE_S, ref.duration_s))
    t0 = time.perf_counter()
    simulate(probe, st, plant, control)
    compile_s = time.perf_counter() - t0
    cache_hit = _cache_hit(run_chunk)

    # ---- the whole loop, compile excluded
    wall_s, cpu_s, result = _best(lambda: simulate(ref, st, plant, control), repeats)
    # what the loop ran on (the component loops below are kernels of this module, which the
    # ahead-of-time module does not hold: they turn the process over to the JIT)
    kernels = _aot.status()["kernels"] if JIT_ENABLED else "python"
    n = result.n_steps
    sim_s = n * plant.solver.dt_s

    us_per_step, us_tire_call = component_times(ref, st, plant, control, repeats)
    us_per_step["loop"] = wall_s / n * 1e6
    artifacts = artifact_times(result, job.workspace_limit_m, plots)

    out: dict[str, Any] = {
        "scenario": scenario,
        "setup": setup,
        "params": params,
        "duration_s": sim_s,
        "dt_s": plant.solver.dt_s,
        "n_steps": n,
        "repeats": repeats,
        "timing": f"best of {repeats}, time.perf_counter",
        "cpu_affinity": affinity,
        "jit": JIT_ENABLED,
        "kernels": kernels,
        "kernel_source_hash": kernel_source_hash(),
        "realtime_factor": sim_s / wall_s,
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "realtime_factor_cpu": sim_s / cpu_s if cpu_s > 0.0 else None,
        "compile_s": compile_s,
        "compile_cache_hit": cache_hit,
        "us_per_step": us_per_step,
        "us_per_tire_call": us_tire_call,
        **artifacts,
        "peak_rss_mb": None,
        "peak_rss_limit_mb": RSS_LIMIT_MB,
        "python": platform.python_version(),
        "numpy": np.__version__,
    }
    try:
        import numba

        out["numba"] = numba.__version__
    except ImportError:  # pragma: no cover - numba is a dependency
        out["numba"] = None
    if cold:
        out.update(fresh_process_compile(scenario, setup))
    if rss:
        out.update(rss_info)
        out["peak_rss_ok"] = out["peak_rss_mb"] < RSS_LIMIT_MB
    return out


def format_report(r: dict[str, Any]) -> str:
    """A human-readable summary of :func:`run_bench`'s result.

    Parameters
    ----------
    r : dict
        The dict :func:`run_bench` returned.

    Returns
    -------
    str
        A few lines of text.
    """
    u = r["us_per_step"]

    def opt(key: str, fmt: str, unit: str) -> str:
        v = r.get(key)
        return "n/a" if v is None else f"{v:{fmt}} {unit}"

    hit = {True: "cache hit", False: "compiled", None: "no JIT"}[r["compile_cache_hit"]]
    if r.get("kernels") == "aot":
        hit = "ahead-of-time module, no numba"
    over = ", EXCEEDED" if r.get("peak_rss_ok") is False else ""
    lines = [
        f"{r['scenario']} x {r['setup']}: {r['duration_s']:.1f} s simulated, "
        f"{r['n_steps']} steps of {r['dt_s'] * 1e3:g} ms, {r['timing']}, "
        f"CPUs {r['cpu_affinity']}",
        f"real-time factor {r['realtime_factor']:8.1f}   wall {r['wall_s']:.3f} s, "
        f"CPU {r['cpu_s']:.3f} s (simulate, no metrics/MCAP)",
        f"first call       {r['compile_s']:8.3f} s ({hit})",
        f"fresh process    cold compile {opt('compile_cold_s', '.2f', 's')}, "
        f"cache load {opt('compile_cache_load_s', '.3f', 's')}, "
        f"imports {opt('import_s', '.2f', 's')}",
        "µs per step      "
        f"tire {u['tire']:.2f} (3 x {r['us_per_tire_call']:.3f})  "
        f"motion control {u['motion_control']:.2f}  plant {u['plant']:.2f}  "
        f"loop {u['loop']:.2f}",
        f"not timed        metrics {r['metrics_s']:.3f} s, MCAP {r['mcap_s']:.2f} s "
        f"({r['mcap_bytes'] / 1e6:.1f} MB), plots {opt('plots_s', '.2f', 's')}",
        f"peak RSS         {opt('peak_rss_mb', '.1f', 'MB')} run "
        f"(limit {r['peak_rss_limit_mb']:.0f} MB{over}; imports + reference "
        f"{opt('baseline_rss_mb', '.1f', 'MB')}; with MCAP + plots "
        f"{opt('peak_rss_artifacts_mb', '.1f', 'MB')})",
    ]
    return "\n".join(lines)


def _maxrss_mb() -> float:
    # ru_maxrss is in KiB on Linux, bytes on macOS
    scale = 1.0 if sys.platform == "darwin" else 1024.0
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * scale / 2**20


def _vm_hwm_mb() -> float | None:
    """Peak RSS of this process image [MB] (Linux ``VmHWM``), None elsewhere."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass  # no procfs: fall back to getrusage
    return None


def _peak_mb() -> float:
    hwm = _vm_hwm_mb()
    return hwm if hwm is not None else _maxrss_mb()


def _child(argv: list[str], t_start: float) -> dict[str, Any]:
    """Subprocess entry points: ``compile SCENARIO SETUP`` and
    ``rss SCENARIO SETUP DURATION ARTIFACTS PARAMS_JSON``; ``t_start`` is the
    ``perf_counter`` reading taken before the child imported this module."""
    what, scenario, setup = argv[:3]
    from wmds_service.control.closed_loop import run_chunk
    from wmds_service.control.params import get_setup
    from wmds_service.runner import job_reference, prepare_job, run_job
    from wmds_service.simulation import simulate

    import_s = time.perf_counter() - t_start
    if what == "compile":
        job = prepare_job(scenario, setup, COMPILE_PROBE_S)
        ref = job_reference(job)
        t0 = time.perf_counter()
        simulate(ref, get_setup(setup), job.plant, job.control)
        return {"import_s": import_s, "first_call_s": time.perf_counter() - t0,
                "cache_hit": _cache_hit(run_chunk)}
    if what == "rss":
        duration = float(argv[3]) if argv[3] else None
        job = prepare_job(scenario, setup, duration, json.loads(argv[5]))
        ref = job_reference(job)
        baseline = _peak_mb()
        result, metrics = run_job(job, reference=ref)
        out: dict[str, Any] = {
            "peak_rss_mb": _peak_mb(), "peak_rss_getrusage_mb": _maxrss_mb(),
            "baseline_rss_mb": baseline, "rss_cache_hit": _cache_hit(run_chunk),
            "rss_steps": result.n_steps, "peak_rss_artifacts_mb": None}
        if argv[4] == "1":
            from wmds_service.runner import write_artifacts

            with tempfile.TemporaryDirectory(prefix="wmds-bench-rss-") as tmp:
                write_artifacts(result, metrics, Path(tmp))
            out["peak_rss_artifacts_mb"] = _peak_mb()
        return out
    raise SystemExit(f"unknown bench child '{what}'")
