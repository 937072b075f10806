"""Artifacts of one run, this tree against another: the MCAP writer, and ``wmds run`` whole.

    .venv/bin/python benchmarks/bench_artifacts.py [--base /work/main] [--duration 60]
        [--repeats 3] [--out results/bench_artifacts.json]

Per tree (this one and ``--base``), measured in fresh processes with that tree first on
``PYTHONPATH``, alternating the trees in each repeat (the VM is shared; its load average is
recorded with each figure):

* ``mcap``: a child runs ``horizontal8`` x ``dynCLC`` (``--duration`` s) once, writes the MCAP
  once (numba cache load, first-call costs), then times ``write_mcap`` three times: best
  wall s and its CPU s (``time.process_time``: all threads of the process), file size.
* ``run``: ``python -m api.cli run --scenario horizontal8 --setup dynCLC --out DIR`` (MCAP,
  plots, metrics) under ``/usr/bin/time -v``: wall s, user+sys CPU s, peak RSS (MB) of
  that process, after one untimed run to warm the numba cache.

Variants: ``this`` (its kernels from the ahead-of-time module when built and current,
``wmds build-kernels``), ``this-jit`` (the same tree with ``WMDS_AOT=0``) and ``base``. Each
repeat also times a pure-Python loop of 10^7 additions (``vm_loop_s``: the VM's speed then).
Results go to ``benchmarks/results/bench_artifacts.json`` with the ratios base / this and
this-jit / this.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import re
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]

_MCAP_CHILD = r"""
import json, sys, time
from pathlib import Path
from wmds_service.runner import prepare_job, run_job
from wmds_service.outputs import write_mcap
out = Path(sys.argv[1])
result, _ = run_job(prepare_job("horizontal8", "dynCLC", float(sys.argv[2]), {}))
write_mcap(result, out)
rows = []
for _ in range(3):
    t0, c0 = time.perf_counter(), time.process_time()
    path = write_mcap(result, out)
    rows.append((time.perf_counter() - t0, time.process_time() - c0))
wall, cpu = min(rows)
print(json.dumps({"wall_s": round(wall, 3), "cpu_s": round(cpu, 3),
                  "bytes": path.stat().st_size, "messages": 6 * result.n_steps}))
"""


def _env(tree: Path, extra: dict[str, str] | None = None) -> dict[str, str]:
    env = dict(os.environ) | (extra or {})
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(tree), env.get("PYTHONPATH")]))
    return env


def mcap_figures(tree: Path, duration_s: float,
                 extra: dict[str, str] | None = None) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="wmds-bench-mcap-") as tmp:
        out = subprocess.run([sys.executable, "-c", _MCAP_CHILD, tmp, str(duration_s)],
                             env=_env(tree, extra), cwd=tree, capture_output=True,
                             text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1]) | {"load": os.getloadavg()[0]}


def run_figures(tree: Path, duration_s: float,
                extra: dict[str, str] | None = None) -> dict[str, Any]:
    with tempfile.TemporaryDirectory(prefix="wmds-bench-run-") as tmp:
        cmd = ["/usr/bin/time", "-v", sys.executable, "-m", "api.cli", "run", "--scenario",
               "horizontal8", "--setup", "dynCLC", "--duration", str(duration_s),
               "--out", tmp]
        proc = subprocess.run(cmd, env=_env(tree, extra), cwd=tree, capture_output=True,
                              text=True, check=True)
    text = proc.stderr

    def field(name: str) -> str:
        m = re.search(rf"{re.escape(name)}: (.+)", text)
        if m is None:
            raise RuntimeError(f"/usr/bin/time gave no '{name}':\n{text[-2000:]}")
        return m.group(1).strip()

    wall = field("Elapsed (wall clock) time (h:mm:ss or m:ss)").split(":")
    wall_s = sum(float(x) * 60 ** i for i, x in enumerate(reversed(wall)))
    return {"wall_s": round(wall_s, 3),
            "cpu_s": round(float(field("User time (seconds)"))
                           + float(field("System time (seconds)")), 3),
            "peak_rss_mb": round(int(field("Maximum resident set size (kbytes)")) / 1024, 1),
            "load": os.getloadavg()[0]}


def vm_speed_s() -> float:
    """How fast the shared VM is right now: a pure-Python loop of 10^7 additions, s (about
    1.0 s on this machine at its usual speed)."""
    code = "import time\nt = time.perf_counter()\ns = 0\nfor i in range(10**7):\n    s += i\n" \
        "print(time.perf_counter() - t)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return round(float(out.stdout), 3)


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--base", type=Path, default=Path("/work/main"))
    p.add_argument("--duration", type=float, default=60.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--out", type=Path,
                   default=ROOT / "benchmarks" / "results" / "bench_artifacts.json")
    args = p.parse_args()
    # "this" runs its kernels from the ahead-of-time module when it is built and current
    # (wmds build-kernels), "this-jit" the same tree with WMDS_AOT=0
    trees = {"this": ROOT, "this-jit": ROOT, "base": args.base.resolve()}
    extras = {"this": {}, "this-jit": {"WMDS_AOT": "0"}, "base": {}}
    for name, tree in trees.items():  # warm the numba caches of the trees
        run_figures(tree, args.duration, extras[name])
    rows: dict[str, dict[str, list[dict[str, Any]]]] = {k: {"mcap": [], "run": []}
                                                        for k in trees}
    vm = []
    for _ in range(args.repeats):
        vm.append(vm_speed_s())
        for name, tree in trees.items():
            rows[name]["mcap"].append(mcap_figures(tree, args.duration, extras[name]))
            rows[name]["run"].append(run_figures(tree, args.duration, extras[name]))
            print(name, rows[name]["mcap"][-1], rows[name]["run"][-1], flush=True)

    def best(name: str, kind: str, key: str) -> float:
        return float(min(r[key] for r in rows[name][kind]))

    summary = {name: {"mcap_wall_s": best(name, "mcap", "wall_s"),
                      "mcap_cpu_s": best(name, "mcap", "cpu_s"),
                      "mcap_bytes": rows[name]["mcap"][0]["bytes"],
                      "run_wall_s": best(name, "run", "wall_s"),
                      "run_cpu_s": best(name, "run", "cpu_s"),
                      "run_peak_rss_mb": best(name, "run", "peak_rss_mb")} for name in trees}
    ratios = {key: round(summary["base"][key] / summary["this"][key], 2)
              for key in summary["this"]}
    ratios_jit = {key: round(summary["this-jit"][key] / summary["this"][key], 2)
                  for key in summary["this"]}
    out = {"command": " ".join([Path(sys.executable).name, *sys.argv]),
           "trees": {k: str(v) for k, v in trees.items()}, "duration_s": args.duration,
           "machine": platform.platform(), "cpus": os.cpu_count(), "best": summary,
           "ratio_base_over_this": ratios, "ratio_jit_over_this": ratios_jit,
           "vm_loop_s": vm, "runs": rows}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps({"best": summary, "ratio_base_over_this": ratios,
                      "ratio_jit_over_this": ratios_jit, "vm_loop_s": vm}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
