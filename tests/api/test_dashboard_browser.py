"""The dashboard in a real browser: Debian's chromium driven by Playwright, against real
``python -m api`` (``wmds serve``) subprocesses.

Skipped, loudly, only when chromium or Playwright is missing (``make browser`` installs
chromium where apt is available). Screenshots go to the test's tmp output folder.
"""

from __future__ import annotations

import json
import os
import shutil
import time
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import pytest

CHROMIUM_CANDIDATES = ("/usr/bin/chromium", "/usr/bin/chromium-browser")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
JOB_S = 4.0  # simulated seconds of the horizontal-8 job: 200 frames at 50 Hz
JOB_TIMEOUT_MS = 300_000


def chromium_path() -> str | None:
    """Debian's chromium binary, or None."""
    found = os.environ.get("WMDS_CHROMIUM") or shutil.which("chromium")
    for path in (found, *CHROMIUM_CANDIDATES):
        if path and Path(path).is_file() and os.access(path, os.X_OK):
            return path
    return None


def _skip_loudly(reason: str) -> None:
    message = f"BROWSER TESTS SKIPPED: {reason}"
    warnings.warn(message, stacklevel=2)
    print(f"\n{'!' * 72}\n{message}\n{'!' * 72}")
    pytest.skip(message)


@pytest.fixture(scope="module")
def browser_context(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    """A headless chromium (fresh profile) for the module."""
    path = chromium_path()
    if path is None:
        _skip_loudly("no chromium binary (apt-get install chromium, or `make browser`)")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        _skip_loudly("playwright is not installed (pip install -e '.[dev]')")
    profile = tmp_path_factory.mktemp("chromium-profile")
    with sync_playwright() as pw:
        context = pw.chromium.launch_persistent_context(
            str(profile),
            executable_path=path,
            headless=True,
            args=CHROMIUM_ARGS,
            viewport={"width": 1500, "height": 1100},
        )
        yield context
        context.close()


class Console:
    """Console errors and uncaught exceptions of a page."""

    def __init__(self, page: Any) -> None:
        self.errors: list[str] = []
        page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: self.errors.append(f"uncaught: {e}"))

    def unexpected(self, allowed: tuple[str, ...] = ()) -> list[str]:
        return [e for e in self.errors if not any(a in e for a in allowed)]


def flatten(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def submit_h8(page: Any, duration: str, limit: str = "60") -> None:
    page.select_option("#scenario", "horizontal8")
    page.select_option("#setup", "dynCLC")
    page.fill("#duration", duration)
    page.fill("#hall-limit", limit)
    page.click("#submit")


def wait_finished(page: Any) -> dict[str, Any]:
    """Wait for >= 100 drawn frames, status succeeded and the metrics shown; the stats."""
    page.wait_for_function(
        "() => window.wmdsStats.framesDrawn >= 100 && window.wmdsStats.status === 'succeeded'"
        " && window.wmdsStats.metricsShown !== null",
        timeout=JOB_TIMEOUT_MS,
        polling=200,
    )
    stats: dict[str, Any] = page.evaluate("() => window.wmdsStats")
    return stats


def check_metrics_shown(page: Any, http: httpx.Client, job_id: str) -> int:
    """The metrics table equals ``GET /v1/jobs/{id}/metrics``, value by value."""
    metrics = flatten(http.get(f"/v1/jobs/{job_id}/metrics").json())
    rows = page.eval_on_selector_all(
        "#metrics-table tbody tr",
        "rows => rows.map(r => [r.dataset.key, r.dataset.value, r.children[1].textContent])",
    )
    assert len(rows) >= 10, rows
    for key, value, text in rows:
        assert json.loads(value) == metrics[key], key
        assert text not in ("", "–"), key
    return len(rows)


def test_dashboard_runs_a_horizontal8_job_live(server_factory, browser_context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    started = time.monotonic()
    server = server_factory(WMDS_MAX_WORKERS="1")
    http = httpx.Client(base_url=server.url, timeout=10)
    page = browser_context.new_page()
    console = Console(page)
    page.goto(server.url + "/")
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    # the catalogue came from the API
    scenarios = {s["name"] for s in http.get("/v1/scenarios").json()}
    options = set(page.eval_on_selector_all("#scenario option", "o => o.map(x => x.value)"))
    assert options == scenarios
    submit_h8(page, str(JOB_S))
    stats = wait_finished(page)
    job_id = stats["jobId"]
    job = http.get(f"/v1/jobs/{job_id}").json()
    assert job["status"] == "succeeded" and job["spec"]["duration_s"] == JOB_S
    assert job["spec"]["params"] == {"workspace.limit_m": 60.0}
    # every frame of the run reached the page (4 s at 50 Hz: t = 0, 0.02, ... 3.98)
    assert stats["framesReceived"] == round(JOB_S * 50)
    assert stats["framesDrawn"] == stats["framesReceived"]
    assert page.text_content("#job-status") == "succeeded"
    assert page.eval_on_selector("#job-progress", "p => p.value") == 1
    shown = check_metrics_shown(page, http, job_id)
    # artifacts listed with their names; the CDF drawn with one trace per axis
    names = {a["name"] for a in http.get(f"/v1/jobs/{job_id}/artifacts").json()["artifacts"]}
    links = set(page.eval_on_selector_all("#artifacts a", "a => a.map(x => x.textContent)"))
    assert links == names and "run.mcap" in links
    assert page.evaluate("() => document.getElementById('plot-cdf').data.length") == 3
    # the job list shows it, with its score
    page.click("#jobs-refresh")
    page.wait_for_selector(f"#jobs-table tr[data-job-id='{job_id}']")
    row = page.text_content(f"#jobs-table tr[data-job-id='{job_id}']")
    assert "succeeded" in row and "horizontal8" in row and "dynCLC" in row
    page.screenshot(path=str(tmp_path / "dashboard.png"), full_page=True)
    assert console.unexpected() == []
    elapsed = time.monotonic() - started
    print(f"\nbrowser test: {elapsed:.1f} s, {shown} metrics shown, "
          f"{stats['draws']} draws, screenshot {tmp_path / 'dashboard.png'}")
    page.close()


def test_dashboard_with_api_key(server_factory, browser_context, tmp_path) -> None:  # type: ignore[no-untyped-def]
    key = "dashboard-test-key-123"
    server = server_factory(WMDS_API_KEY=key, WMDS_MAX_WORKERS="1")
    http = httpx.Client(
        base_url=server.url, timeout=10, headers={"Authorization": f"Bearer {key}"}
    )
    page = browser_context.new_page()
    console = Console(page)
    page.goto(server.url + "/")
    # asked for the key before anything else; a wrong one is refused with a clear message
    page.wait_for_selector("#key-dialog[open]", timeout=30_000)
    page.fill("#key-input", "wrong-key")
    page.click("#key-submit")
    page.wait_for_selector("#banner:not([hidden])")
    assert "Wrong API key" in page.text_content("#banner")
    page.wait_for_selector("#key-dialog[open]")
    page.fill("#key-input", key)
    page.click("#key-submit")
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    assert page.is_hidden("#banner")
    # the server's 422 message next to the field
    submit_h8(page, "-1")
    page.wait_for_function(
        "() => document.querySelector('[data-error-for=\"duration_s\"]').textContent !== ''"
    )
    assert "greater than 0" in page.text_content("[data-error-for='duration_s']")
    submit_h8(page, str(JOB_S))
    stats = wait_finished(page)
    check_metrics_shown(page, http, stats["jobId"])
    # kept for the browser session: a reload does not ask again
    assert page.evaluate("() => sessionStorage.getItem('wmds_api_key')") == key
    page.reload()
    page.wait_for_selector("body[data-ready='1']", timeout=60_000)
    assert not page.is_visible("#key-dialog")
    # two finished jobs side by side
    server_jobs = http.post("/v1/jobs", json={"scenario": "horizontal8", "setup": "kinOLC",
                                              "duration_s": 2.0}).json()
    deadline = time.monotonic() + 240
    while http.get(f"/v1/jobs/{server_jobs['id']}").json()["status"] != "succeeded":
        assert time.monotonic() < deadline, "second job did not finish"
        time.sleep(0.5)
    page.click("#jobs-refresh")
    for job_id in (stats["jobId"], server_jobs["id"]):
        page.check(f"#jobs-table tr[data-job-id='{job_id}'] input")
    page.click("#compare")
    page.wait_for_selector("#compare-panel:not([hidden])")
    page.wait_for_function("() => (document.getElementById('plot-compare').data || []).length == 6")
    rows = page.eval_on_selector_all("#compare-table tbody tr", "r => r.map(x => x.dataset.key)")
    assert "errors.ay.rms" in rows and "score" in rows
    page.screenshot(path=str(tmp_path / "dashboard-key.png"), full_page=True)
    # the server goes away: the page says so
    server.stop()
    page.wait_for_function(
        "() => document.getElementById('banner').textContent.includes('Cannot reach')",
        timeout=15_000,
    )
    page.screenshot(path=str(tmp_path / "dashboard-server-gone.png"))
    # only the refusals this test provoked: the wrong key (401), the bad duration (422), the
    # stopped server (connection refused)
    assert console.unexpected(("401", "422", "ERR_CONNECTION_REFUSED")) == []
    page.close()
