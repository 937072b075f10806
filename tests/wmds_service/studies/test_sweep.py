"""Sweeps in worker processes: same rows as in one process, in job order, failures isolated."""

from __future__ import annotations

import os

import pytest

from wmds_service.studies import sweep
from wmds_service.studies.sweep import SweepJob, expand_grid, run_sweep


def _jobs() -> list[SweepJob]:
    jobs = expand_grid(["horizontal8", "tjunction"], ["dynCLC", "kinOLC"],
                       {"tire.cornering_stiffness_scale": [0.8, 1.2]}, duration_s=1.0)
    # one bad job in the middle: its row carries the error, the others run
    jobs.insert(3, SweepJob(scenario="horizontal8", setup="dynCLC",
                            params={"mc.friction_limit": -1.0}, duration_s=1.0))
    return jobs


def _strip(rows: list[dict]) -> list[tuple]:
    return [(r["scenario"], r["setup"], r["params"], r.get("error"),
             r.get("metrics", {}).get("errors")) for r in rows]


@pytest.fixture(scope="module")
def serial_rows() -> list[dict]:
    return run_sweep(_jobs(), workers=1, progress=False)


def test_parallel_rows_equal_serial_rows(serial_rows: list[dict]) -> None:
    """Whether a job ran in this process (while the pool starts) or in a worker, its row
    is the same, and the rows come back in job order."""
    rows = run_sweep(_jobs(), workers=2, progress=False)
    assert len(rows) == len(_jobs()) == 9
    pids = {r["pid"] for r in rows}
    assert os.getpid() in pids and len(pids) >= 2  # both this process and workers ran jobs
    assert _strip(rows) == _strip(serial_rows)
    assert "mc.friction_limit" in rows[3]["error"]
    assert all("metrics" in r for i, r in enumerate(rows) if i != 3)


def test_sweep_survives_a_pool_that_cannot_start(
    serial_rows: list[dict], monkeypatch: pytest.MonkeyPatch
) -> None:
    """If the worker pool cannot start, this process runs every job itself."""
    def broken() -> None:
        raise RuntimeError("no worker processes here")

    monkeypatch.setattr(sweep, "_pool_context", broken)
    rows = run_sweep(_jobs(), workers=2, progress=False)
    assert _strip(rows) == _strip(serial_rows)
    assert {r["pid"] for r in rows} == {os.getpid()}
