"""Building the ahead-of-time kernel module (:mod:`plant._aot`): ``wmds build-kernels``.

The module holds every signature the kernels are called with in :data:`BUILD_JOBS`: the
four control setups, the MPC cueing with and without preview, the state observer and the
MF slip model, each for a few seconds with its metrics and MCAP written. A kernel called
later with other argument types (another study, a benchmark loop) is a miss: that process
runs the JIT, as without the module.

The build runs in a child process with ``WMDS_AOT=0`` (its kernels must be numba
dispatchers, whose signatures are exported); ``python -m wmds_service.kernels`` is that
child. The module depends on every ``*.py`` file of ``plant`` and ``wmds_service`` (the
manifest records their sha256): an edit anywhere makes it stale, and processes use the JIT
until it is built again.
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from plant import _aot, _jit

BUILD_DURATION_S = 2.0  # long enough to pass every code path of a run once
BUILD_JOBS: tuple[tuple[str, str, dict[str, Any]], ...] = (
    ("horizontal8", "kinOLC", {}),
    ("horizontal8", "dynOLC", {}),
    ("horizontal8", "kinCLC", {}),
    ("horizontal8", "dynCLC", {}),
    ("horizontal8", "dynCLC", {"mca.mode": "mpc"}),
    ("horizontal8", "dynCLC", {"mca.mode": "mpc", "mca.preview": 0}),
    ("horizontal8", "dynCLC", {"mc.state_source": 2}),
    ("horizontal8", "dynCLC", {"mc.slip_model": 1}),
)


def source_files() -> list[Path]:
    """The files the module depends on: every ``*.py`` of ``plant`` and ``wmds_service``."""
    root = _aot.source_root()
    return sorted(p for d in ("plant", "wmds_service") for p in (root / d).rglob("*.py"))


def module_state() -> tuple[Path, str | None]:
    """The module's directory and why it is not usable here (None: built and current)."""
    directory, _, why = _aot.current_manifest(_jit.cache_base_dir())
    return directory, why


def _build_here() -> dict[str, Any]:
    """Run :data:`BUILD_JOBS` with the JIT, then compile their kernels (this process must
    have ``WMDS_AOT=0``)."""
    from wmds_service.runner import prepare_job, run_job, write_artifacts

    if _aot.ENABLED:
        raise RuntimeError("the kernel build needs WMDS_AOT=0 (numba dispatchers)")
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="wmds-kernels-") as tmp:
        for n, (scenario, setup, params) in enumerate(BUILD_JOBS):
            job = prepare_job(scenario, setup, BUILD_DURATION_S, params)
            result, metrics = run_job(job)
            write_artifacts(result, metrics, Path(tmp) / str(n), plots=False)
    t_jobs = time.perf_counter() - t0
    exports = _aot.exports_of(_jit.compiled_kernels())
    directory = _aot.build(exports, source_files(), _jit.cache_base_dir())
    return {"directory": str(directory), "kernels": len({e.name for e in exports}),
            "signatures": len(exports), "jobs_s": round(t_jobs, 1),
            "compile_s": round(time.perf_counter() - t0 - t_jobs, 1)}


def build(force: bool = False) -> dict[str, Any]:
    """Build the module unless it is current (``force``: always); returns what was done.

    Raises
    ------
    RuntimeError
        The build failed (the child's output is in the message); processes keep using
        the JIT.
    """
    from wmds_service.processes import run_python

    directory, why = module_state()
    if why is None and not force:
        return {"directory": str(directory), "built": False, "reason": "up to date"}
    cannot = _aot.why_not_buildable()
    if cannot is not None:
        raise RuntimeError(f"cannot build the kernel module: {cannot}; runs use the JIT")
    proc = run_python(["-m", "wmds_service.kernels"], env_extra={"WMDS_AOT": "0"},
                      numba_cache_dir=_jit.cache_base_dir())
    if proc.returncode != 0:
        raise RuntimeError(f"kernel build failed (exit {proc.returncode}):\n"
                           f"{proc.stdout}{proc.stderr}")
    report: dict[str, Any] = json.loads(proc.stdout.strip().splitlines()[-1])
    report.update(built=True, reason=why or "forced")
    return report


if __name__ == "__main__":
    print(json.dumps(_build_here()))
    sys.exit(0)
