"""Run ``wmds bench --json`` N times (fresh processes) and record the medians.

    .venv/bin/python benchmarks/bench_loop.py [-n 5] [-- extra wmds bench arguments]

Each repetition is a separate ``wmds bench`` process (pinned to CPU 0 by the bench itself),
so the medians smooth over what other processes on the machine did meanwhile. Writes every
repetition and the medians to ``benchmarks/results/bench_loop.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

RESULTS = Path(__file__).resolve().parent / "results"
SCALARS = ("realtime_factor", "realtime_factor_cpu", "wall_s", "cpu_s", "compile_s",
           "compile_cold_s", "compile_cache_load_s", "import_s", "us_per_tire_call",
           "metrics_s", "mcap_s", "mcap_bytes", "plots_s", "peak_rss_mb", "baseline_rss_mb",
           "peak_rss_artifacts_mb")


def _wmds() -> list[str]:
    exe = Path(sys.executable).with_name("wmds")
    if exe.exists():
        return [str(exe)]
    found = shutil.which("wmds")
    return [found] if found else [sys.executable, "-m", "wmds_service.cli"]


def _median(values: list[Any]) -> float | None:
    nums = [v for v in values if isinstance(v, int | float) and not isinstance(v, bool)]
    return statistics.median(nums) if nums else None


def main(argv: list[str] | None = None) -> dict[str, Any]:
    """Run the repetitions.

    Parameters
    ----------
    argv : list of str, optional
        Command-line arguments (default: ``sys.argv[1:]``).

    Returns
    -------
    dict
        Every repetition and the medians, also written as JSON to ``--out``.
    """
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-n", type=int, default=5, help="repetitions")
    ap.add_argument("--out", default=str(RESULTS / "bench_loop.json"), help="results file")
    ap.add_argument("bench_args", nargs="*", help="passed to `wmds bench` (after --)")
    args = ap.parse_args(argv)
    runs = []
    for i in range(args.n):
        proc = subprocess.run([*_wmds(), "bench", "--json", *args.bench_args],
                              capture_output=True, text=True, check=True)
        r = json.loads(proc.stdout)
        runs.append(r)
        print(f"[{i + 1}/{args.n}] RTF {r['realtime_factor']:.1f}  loop "
              f"{r['us_per_step']['loop']:.2f} µs/step  load {os.getloadavg()[0]:.2f}")
    med: dict[str, Any] = {k: _median([r.get(k) for r in runs]) for k in SCALARS}
    med["us_per_step"] = {k: _median([r["us_per_step"][k] for r in runs])
                          for k in runs[0]["us_per_step"]}
    out = {"n": args.n, "bench_args": args.bench_args, "median": med, "runs": runs,
           "date": time.strftime("%Y-%m-%dT%H:%M:%S%z")}
    u = med["us_per_step"]
    print(f"median of {args.n}: RTF {med['realtime_factor']:.1f}, wall {med['wall_s']:.3f} s, "
          f"µs/step tire {u['tire']:.2f} MC {u['motion_control']:.2f} plant {u['plant']:.2f} "
          f"loop {u['loop']:.2f}")
    path = Path(args.out)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {path}")
    return out


if __name__ == "__main__":
    main()
