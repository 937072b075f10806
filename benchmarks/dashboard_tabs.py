"""Frame rate of the dashboard with N tabs open on one job (live, then replayed).

Usage: ``PYTHONPATH=. python benchmarks/dashboard_tabs.py [--tabs 10] [--window 10]
[--no-throttle]``. Starts ``python -m api`` on a free port, keeps its one worker busy with a
short job while the tabs open on a queued 60 s horizontal-8 job, then measures per tab, over
``--window`` seconds: frames received, frames drawn and redraws per second, and the mean
redraw time; then the same on the finished job (replayed by the server at 50 frames/s).
Needs Debian's chromium (``/usr/bin/chromium``) and Playwright.
"""

from __future__ import annotations

import argparse
import os
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import httpx
from playwright.sync_api import sync_playwright

ROOT = Path(__file__).resolve().parents[1]
ARGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
NO_THROTTLE = ["--disable-renderer-backgrounding", "--disable-backgrounding-occluded-windows",
               "--disable-background-timer-throttling"]
STATS = "() => ({...window.wmdsStats, dt: window.wmdsStats.drawTimesMs.slice(-200)," \
        " now: performance.now()})"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def measure(pages: list[Any], window_s: float, label: str) -> None:
    before = [p.evaluate(STATS) for p in pages]
    time.sleep(window_s)
    after = [p.evaluate(STATS) for p in pages]
    rows = []
    for a, b in zip(before, after, strict=True):
        dt = (b["now"] - a["now"]) / 1000
        times = b["dt"] or [0.0]
        rows.append(((b["framesReceived"] - a["framesReceived"]) / dt,
                     (b["framesDrawn"] - a["framesDrawn"]) / dt,
                     (b["draws"] - a["draws"]) / dt, sum(times) / len(times)))
    cols = list(zip(*rows, strict=True))

    def stat(i: int) -> str:
        mean = sum(cols[i]) / len(cols[i])
        return f"min {min(cols[i]):.1f} mean {mean:.1f} max {max(cols[i]):.1f}"

    print(f"{label}: {len(pages)} tabs, per tab over {window_s:.0f} s: frames received/s "
          f"{stat(0)}; frames drawn/s {stat(1)}; redraws/s {stat(2)}; redraw time mean "
          f"{sum(cols[3]) / len(cols[3]):.1f} ms", flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tabs", type=int, default=10)
    parser.add_argument("--window", type=float, default=10.0)
    parser.add_argument("--no-throttle", action="store_true",
                        help="ask chromium not to throttle background tabs")
    args = parser.parse_args()
    port = free_port()
    env = dict(os.environ, PYTHONPATH=str(ROOT), WMDS_MAX_WORKERS="1")
    env.pop("WMDS_API_KEY", None)
    proc = subprocess.Popen(
        [sys.executable, "-m", "api", "--port", str(port), "--data-dir",
         tempfile.mkdtemp(prefix="wmds-tabs")],
        cwd=ROOT, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
        start_new_session=True)
    url = f"http://127.0.0.1:{port}"
    try:
        for _ in range(600):
            try:
                if httpx.get(url + "/healthz").status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        http = httpx.Client(base_url=url, timeout=10)
        with sync_playwright() as pw:
            ctx = pw.chromium.launch_persistent_context(
                tempfile.mkdtemp(prefix="wmds-tabs-profile"), executable_path="/usr/bin/chromium",
                headless=True, args=ARGS + (NO_THROTTLE if args.no_throttle else []),
                viewport={"width": 1500, "height": 1100})
            # the worker is busy with this one while the tabs open on the queued target
            http.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "kinOLC",
                                        "duration_s": 20.0})
            job = http.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "dynCLC",
                                              "duration_s": 60.0}).json()
            pages = []
            for _ in range(args.tabs):
                page = ctx.new_page()
                page.goto(f"{url}/?job={job['id']}")
                pages.append(page)
            while not any(p.evaluate("() => window.wmdsStats.framesReceived") for p in pages):
                time.sleep(0.1)
            measure(pages, args.window, "live job")
            while http.get(f"/v1/jobs/{job['id']}").json()["status"] not in (
                    "succeeded", "failed"):
                time.sleep(1)
            for page in pages:
                page.goto(f"{url}/?job={job['id']}")
            for page in pages:
                page.wait_for_function("() => window.wmdsStats.framesReceived > 50",
                                       timeout=120_000)
            measure(pages, args.window, "replay (server paces 50 frames/s)")
            ctx.close()
    finally:
        proc.terminate()
        proc.wait(20)
    return 0


if __name__ == "__main__":
    sys.exit(main())
