"""Run one traffic simulation in a separate Python process and return the ego's record.

libsumo allows one simulation per process and holds the GIL while it steps, and a SUMO
failure may abort the whole process; highway-env mutates module-level class attributes of
its vehicle types. Each simulation therefore runs in a fresh interpreter started with
``python -m wmds_service.scenarios._worker`` (no ``fork`` of the caller, no re-import of the
caller's ``__main__``). The child writes the record as an ``.npz`` file (no pickle); on a
failure it writes the simulator's message to an ``.error`` file and exits with status 3.
The caller turns that into a :class:`~wmds_service.scenarios.base.ScenarioError` and keeps
running.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import traceback
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.scenarios.base import ScenarioError

#: Directory that contains the ``wmds_service`` package (put on the child's PYTHONPATH).
_PACKAGE_ROOT = Path(__file__).resolve().parents[2]
WORKER_TIMEOUT_S = 600.0
_LABELS = {"sumo": "SUMO", "highway-env": "highway-env"}


def run_in_worker(source: str, name: str, seed: int, options: dict[str, str],
                  *, timeout_s: float = WORKER_TIMEOUT_S) -> dict[str, np.ndarray]:
    """Simulate scenario ``name`` of ``source`` in a child process.

    Parameters
    ----------
    source : {"sumo", "highway-env"}
    name : str
        Scenario name (as in the traffic registry).
    seed : int
        Random seed handed to the simulator.
    options : dict of str
        Source-specific plain options (e.g. the built SUMO scenario directory).
    timeout_s : float
        Wall-clock limit of the child (s).

    Returns
    -------
    dict of ndarray
        The ego record written by the child.

    Raises
    ------
    ScenarioError
        With the simulator's message if the simulation failed, or the child's exit status
        and the end of its stderr if it died.
    """
    with tempfile.TemporaryDirectory(prefix="wmds-traffic-") as tmp:
        out = Path(tmp) / "record.npz"
        err = out.with_suffix(".error")
        env = dict(os.environ)
        env["PYTHONPATH"] = os.pathsep.join(
            p for p in (str(_PACKAGE_ROOT), env.get("PYTHONPATH", "")) if p
        )
        env.setdefault("SDL_VIDEODRIVER", "dummy")
        env.setdefault("SDL_AUDIODRIVER", "dummy")
        env["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"
        cmd = [sys.executable, "-m", "wmds_service.scenarios._worker", source, name,
               str(int(seed)), str(out), json.dumps(options, sort_keys=True)]
        try:
            proc = subprocess.run(cmd, env=env, capture_output=True, text=True,
                                  timeout=timeout_s, check=False)
        except subprocess.TimeoutExpired as exc:
            raise ScenarioError(
                f"scenario '{name}': {_LABELS.get(source, source)} simulation did not "
                f"finish within {timeout_s:.0f} s"
            ) from exc
        label = _LABELS.get(source, source)
        if err.exists():
            raise ScenarioError(f"scenario '{name}': {label} failed: {err.read_text().strip()}")
        if proc.returncode != 0 or not out.exists():
            tail = "\n".join(proc.stderr.strip().splitlines()[-8:])
            raise ScenarioError(
                f"scenario '{name}': {label} worker process exited with status "
                f"{proc.returncode}: {tail}"
            )
        with np.load(out, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}


def _main(argv: list[str]) -> int:
    source, name, seed, out, options = argv[1], argv[2], int(argv[3]), Path(argv[4]), argv[5]
    opts = json.loads(options)
    try:
        if source == "sumo":
            from wmds_service.scenarios import sumo_source

            record = sumo_source.record_ego(name, seed, Path(opts["build_dir"]),
                                            traffic=opts.get("traffic", "1") == "1")
        elif source == "highway-env":
            from wmds_service.scenarios import highway_source

            record = highway_source.record_ego(name, seed)
        else:
            raise ValueError(f"unknown traffic source '{source}'")
    except Exception as exc:  # noqa: BLE001 - the simulator's own message goes to the caller
        where = traceback.extract_tb(exc.__traceback__)[-1]
        text = str(exc) or type(exc).__name__
        if not isinstance(exc, RuntimeError):  # ours carry their context; others: where
            text = f"{type(exc).__name__}: {text} (in {Path(where.filename).name}:{where.lineno})"
        out.with_suffix(".error").write_text(text)
        return 3
    tmp = out.with_name(out.stem + ".partial.npz")
    arrays: dict[str, Any] = dict(record)
    np.savez(tmp, **arrays)
    tmp.replace(out)
    return 0


if __name__ == "__main__":
    sys.exit(_main(sys.argv))
