"""Compare the closed loop of two source trees: µs per step and how far the results differ.

    .venv/bin/python benchmarks/compare_trees.py BASE_TREE OTHER_TREE [-r 9] [--set K=V ...]

Each tree is a directory holding ``plant/`` and ``wmds_service/`` (e.g. a ``git worktree`` of
a branch with a kernel change). For each tree a fresh process, pinned to CPU 0, runs
horizontal8 x dynCLC (60 s) ``-r`` times and reports the best and median thread-CPU µs per
step (CPU time: robust to other processes on a shared machine) and the acceleration error
RMS; then the largest state difference between the two runs is printed. Every tree gets its
own numba cache directory (keyed by its kernel sources), so the first run of a changed tree
compiles once.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

_CHILD = r"""
import json, os, sys, time
root, reps, params, out = sys.argv[1], int(sys.argv[2]), json.loads(sys.argv[3]), sys.argv[4]
sys.path.insert(0, root)
if hasattr(os, "sched_setaffinity"):
    os.sched_setaffinity(0, {0})
import numpy as np
import wmds_service.simulation as sim
assert sim.__file__.startswith(root), sim.__file__
from wmds_service.control.params import get_setup
from wmds_service.metrics import compute_metrics
from wmds_service.runner import job_reference, prepare_job
job = prepare_job("horizontal8", "dynCLC", None, params)
ref = job_reference(job)
setup = get_setup("dynCLC")
sim.simulate(ref.truncated(0.01), setup, job.plant, job.control)
cpu = []
for _ in range(reps):
    c0 = time.thread_time()
    res = sim.simulate(ref, setup, job.plant, job.control)
    cpu.append(time.thread_time() - c0)
np.save(out, res.states)
m = compute_metrics(res, overrides={})
print(json.dumps({"us_best": min(cpu) / res.n_steps * 1e6,
                  "us_median": float(np.median(cpu)) / res.n_steps * 1e6,
                  "rms": {k: m["errors"][k]["rms"] for k in ("ax", "ay", "yaw_acc")}}))
"""


def run_tree(root: Path, reps: int, params: dict, states: Path) -> dict:
    """Time the loop of one tree in a fresh process.

    Parameters
    ----------
    root : Path
        Directory holding ``plant/`` and ``wmds_service/``.
    reps : int
        Timed repetitions.
    params : dict
        Dotted parameter overrides.
    states : Path
        ``.npy`` file that receives the run's states, (n+1, X.N).

    Returns
    -------
    dict
        ``us_best``, ``us_median`` [µs per step, thread CPU] and ``rms`` per axis.
    """
    proc = subprocess.run(
        [sys.executable, "-c", _CHILD, str(root), str(reps), json.dumps(params), str(states)],
        capture_output=True, text=True, check=False, cwd=str(root))
    if proc.returncode != 0:
        raise SystemExit(f"{root}: {proc.stderr[-2000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> None:
    """Compare the trees given on the command line.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("base", type=Path)
    ap.add_argument("other", type=Path)
    ap.add_argument("-r", "--repeats", type=int, default=9)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    import numpy as np

    from wmds_service.cli.command import parse_set

    params = parse_set(args.set)
    with tempfile.TemporaryDirectory() as tmp:
        files = [Path(tmp) / "base.npy", Path(tmp) / "other.npy"]
        results = [run_tree(t.resolve(), args.repeats, params, f)
                   for t, f in zip((args.base, args.other), files, strict=True)]
        a, b = (np.load(f) for f in files)
    for tree, r in zip((args.base, args.other), results, strict=True):
        rms = ", ".join(f"{k} {v:.10g}" for k, v in r["rms"].items())
        print(f"{tree}: {r['us_best']:.3f} µs/step best, {r['us_median']:.3f} median; rms {rms}")
    gain = results[0]["us_best"] - results[1]["us_best"]
    print(f"gain {gain:.3f} µs/step ({100 * gain / results[0]['us_best']:.0f} %)")
    if np.array_equal(a, b):
        print("states bit-identical")
    else:
        from plant.layout import X

        d = np.abs(a - b).max(axis=0)
        j = int(np.argmax(d))
        block = max((m for m in X if m != X.N and m <= j), key=int)  # per-wheel blocks of 3
        name = block.name if block == j else f"{block.name} + {j - block}"
        print(f"max |state difference| {d[j]:.3g} ({name}); position "
              f"{max(d[X.POS_X], d[X.POS_Y]):.3g} m, yaw {d[X.PSI]:.3g} rad")


if __name__ == "__main__":
    main()
