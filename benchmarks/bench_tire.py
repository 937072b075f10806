"""Tire kernel speed, before and after a change, side by side in one run.

Usage::

    PYTHONPATH=$PWD nice -n 10 /work/main/.venv/bin/python benchmarks/bench_tire.py \
        --base bf90246 [--rounds 7] [--points 2000]

The script extracts ``plant/`` of the ``--base`` commit into a temporary directory and times,
alternately in fresh child processes (one CPU each), the compiled ``mf52_forces`` of the base
tree and of the working tree on the same operating points (the WMDS tire, loads 1.5..6.5 kN,
|kappa| <= 0.15, |alpha| <= 0.15 rad, vx 0.3..15 m/s, camber 0; the plant's calls). The working
tree also times the dispatch ``tire_forces`` on the same MF 5.2 tire and ``mf6x_forces`` on
the MF 6.1 example file. It prints the median over the rounds of each child's best time per
call (best of 60 short batches, so that some run unpreempted on a shared machine), the ratio
working/base, and whether the MF 5.2 results of the two trees are bit-identical (sha256 of the
output arrays).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
MF61_FILE = REPO / "tests" / "data" / "MagicFormula61_Parameters.tir"

_CHILD = r"""
import hashlib, json, os, sys, time
import numpy as np
import numba
os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[-1]})
import plant.tire as T

rng = np.random.default_rng(20261217)
n = int(sys.argv[1])
fz = rng.uniform(1500.0, 6500.0, n)
kappa = rng.uniform(-0.15, 0.15, n)
alpha = rng.uniform(-0.15, 0.15, n)
vx = rng.uniform(0.3, 15.0, n)

def make_loop(f):
    @numba.njit(cache=False)
    def loop(p, fz, kappa, alpha, vx, out):
        for i in range(fz.shape[0]):
            a, b, c = f(p, fz[i], kappa[i], alpha[i], 0.0, vx[i])
            out[0, i] = a
            out[1, i] = b
            out[2, i] = c
    return loop

def time_it(f, p):
    loop = make_loop(f)
    out = np.empty((3, n))
    loop(p, fz, kappa, alpha, vx, out)  # compile
    best = float("inf")
    for _ in range(60):
        t0 = time.perf_counter()
        loop(p, fz, kappa, alpha, vx, out)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e9, hashlib.sha256(out.tobytes()).hexdigest()[:16]

wmds = T.read_tir(T.WMDS_TIRE_FILE).as_array()
result = {"mf52_forces": time_it(T.mf52_forces, wmds)}
if hasattr(T, "tire_forces"):
    result["tire_forces (MF 5.2)"] = time_it(T.tire_forces, wmds)
    result["mf6x_forces (MF 6.1)"] = time_it(T.mf6x_forces, T.read_tir(sys.argv[2]).as_array())
print(json.dumps(result))
"""


def _run(tree: Path, points: int) -> dict[str, list[object]]:
    env = dict(os.environ, PYTHONPATH=str(tree))
    env.pop("WMDS_NO_JIT", None)
    done = subprocess.run(
        [sys.executable, "-c", _CHILD, str(points), str(MF61_FILE)],
        cwd=tree, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    return json.loads(done.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="git commit to compare against")
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--points", type=int, default=2_000)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        archive = subprocess.run(
            ["git", "archive", args.base, "plant"], cwd=REPO, capture_output=True, check=True
        ).stdout
        archive_path = base / "plant.tar"
        archive_path.write_bytes(archive)
        with tarfile.open(archive_path) as tar:
            tar.extractall(base, filter="data")
        times: dict[str, dict[str, list[float]]] = {"base": {}, "work": {}}
        hashes: dict[str, set[str]] = {"base": set(), "work": set()}
        for _ in range(args.rounds):
            for label, tree in (("base", base), ("work", REPO)):
                for name, (ns, digest) in _run(tree, args.points).items():
                    times[label].setdefault(name, []).append(float(ns))  # type: ignore[arg-type]
                    if name == "mf52_forces":
                        hashes[label].add(str(digest))
    base_ns = statistics.median(times["base"]["mf52_forces"])
    print(f"base {args.base}: mf52_forces {base_ns:.1f} ns/call (median of {args.rounds} rounds)")
    for name, values in times["work"].items():
        ns = statistics.median(values)
        print(f"work tree : {name:22s} {ns:6.1f} ns/call   ratio to base mf52_forces "
              f"{ns / base_ns:.3f}")  # fmt: skip
    same = hashes["base"] == hashes["work"] and len(hashes["base"]) == 1
    print(f"MF 5.2 outputs bit-identical base vs work: {same} ({sorted(hashes['work'])})")


if __name__ == "__main__":
    main()
