"""Sweeps on a real Dask cluster (a scheduler and two worker processes on loopback, started
here): the rows equal the local pool's exactly, files come back to the submitting machine,
``--scheduler`` is checked before anything runs."""

from __future__ import annotations

import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import dask_cluster  # tests/support, on pytest's pythonpath
import distributed  # noqa: F401  (a dev dependency: without it these tests fail, they do not skip)
import pytest

from wmds_service.errors import InputError
from wmds_service.scaleout.cluster import parse_scheduler
from wmds_service.scaleout.sweep import run_sweep_on_dask
from wmds_service.studies.sweep import expand_grid, run_sweep

pytestmark = pytest.mark.timeout(600)

ROOT = dask_cluster.ROOT


@pytest.fixture(scope="module")
def cluster(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Any]:
    c = dask_cluster.DaskCluster(tmp_path_factory.mktemp("dask"), n_workers=2)
    try:
        yield c.start()
    finally:
        c.stop()


def _strip(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    return [{k: v for k, v in r.items() if k != "pid"} for r in rows]


def test_sweep_on_cluster_equals_local_pool(cluster: Any, tmp_path: Path) -> None:
    grid = {"tire.cornering_stiffness_scale": [0.7, 1.0, 1.3]}
    local = expand_grid(["horizontal8"], ["dynCLC", "kinOLC"], grid, duration_s=1.5,
                        out_root=tmp_path / "local")
    remote = expand_grid(["horizontal8"], ["dynCLC", "kinOLC"], grid, duration_s=1.5,
                         out_root=tmp_path / "remote")
    rows_local = run_sweep(local, workers=2, progress=False)
    rows_dask = run_sweep_on_dask(remote, cluster.address, progress=False)
    assert len(rows_dask) == len(rows_local) == 6
    assert all("error" not in r for r in rows_dask), rows_dask
    # exactly the same numbers, not approximately: same code, deterministic runs
    assert _strip(rows_dask) == _strip(rows_local)
    # the runs happened in the cluster's worker processes, not here nor in a local pool
    from distributed import Client

    with Client(cluster.address) as client:
        worker_pids = set(client.run(lambda: __import__("os").getpid()).values())
    assert {r["pid"] for r in rows_dask} <= worker_pids
    # each run's metrics.json came back over the network, byte for byte what the local
    # pool wrote
    for a, b in zip(local, remote, strict=True):
        assert a.out_dir is not None and b.out_dir is not None
        la, lb = Path(a.out_dir) / "metrics.json", Path(b.out_dir) / "metrics.json"
        assert lb.read_bytes() == la.read_bytes()
    workers_dirs = [cluster.base / f"worker{i}" for i in range(2)]
    assert not any(p.name == "metrics.json" for d in workers_dirs for p in d.rglob("*"))


def test_failing_run_fails_alone_on_cluster(cluster: Any) -> None:
    jobs = expand_grid(["horizontal8"], ["dynCLC"], {"solver.dt_s": [0.001, -1.0]},
                       duration_s=0.5)
    rows = run_sweep_on_dask(jobs, cluster.address, progress=False)
    assert "metrics" in rows[0]
    assert "error" in rows[1] and "dt" in rows[1]["error"]


@pytest.mark.parametrize("text", ["tcp://host", "local:0", "http://a:1", "local:x", "",
                                  "tcp://a:70000"])
def test_bad_scheduler_is_input_error(text: str) -> None:
    with pytest.raises(InputError, match="--scheduler"):
        parse_scheduler(text)


def test_good_scheduler_forms() -> None:
    assert parse_scheduler("tcp://10.0.0.5:8786").address == "tcp://10.0.0.5:8786"
    assert parse_scheduler("local:3").local_workers == 3
    assert parse_scheduler("tls://sched.example:8786").address is not None


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    import os

    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-m", "api.cli", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def test_cli_sweep_with_scheduler(cluster: Any, tmp_path: Path) -> None:
    out = tmp_path / "out"
    proc = _cli("sweep", "--scenario", "horizontal8", "--setup", "dynCLC", "--set",
                "tire.cornering_stiffness_scale=0.8,1.2", "--duration", "1",
                "--scheduler", cluster.address, "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((out / "summary.json").read_text())
    assert len(rows) == 2 and all(r["error"] == "" for r in rows)
    assert len(list(out.rglob("metrics.json"))) == 2


def test_cli_bad_scheduler_exit_2_and_unreachable_exit_3(tmp_path: Path) -> None:
    bad = _cli("sweep", "--scenario", "horizontal8", "--duration", "1", "--scheduler",
               "tcp:/nope", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert bad.returncode == 2 and "--scheduler" in bad.stderr
    port = dask_cluster.free_port()
    gone = _cli("sweep", "--scenario", "horizontal8", "--duration", "1", "--scheduler",
                f"tcp://127.0.0.1:{port}", "--out", str(tmp_path / "o"), cwd=tmp_path)
    assert gone.returncode == 3 and "no Dask scheduler answered" in gone.stderr


TINY_SUITE = '''[suite]
name = "tiny"
duration_s = 1.5

[suite.expect]
"finite" = { equals = true }

[[case]]
scenario = "horizontal8"
setup = "dynCLC"

[[case]]
name = "tj-kin"
scenario = "tjunction"
setup = "kinOLC"
'''


def test_cli_regress_on_cluster_matches_local_baseline(cluster: Any, tmp_path: Path) -> None:
    suite = tmp_path / "tiny.toml"
    suite.write_text(TINY_SUITE)
    local = _cli("regress", "--suite", str(suite), "--jobs", "1", "--update-baseline",
                 "--report", str(tmp_path / "rep-local"), cwd=tmp_path)
    assert local.returncode == 0, local.stderr
    remote = _cli("regress", "--suite", str(suite), "--scheduler", cluster.address,
                  "--rtol", "0", "--report", str(tmp_path / "rep-dask"), cwd=tmp_path)
    assert remote.returncode == 0, remote.stdout + remote.stderr
    assert f"dask {cluster.address}" in remote.stderr
    for case in ("horizontal8__dynCLC", "tj-kin"):
        a = tmp_path / "rep-local" / "runs" / case / "metrics.json"
        b = tmp_path / "rep-dask" / "runs" / case / "metrics.json"
        assert b.read_bytes() == a.read_bytes()
    both = _cli("regress", "--suite", str(suite), "--scheduler", cluster.address,
                "--server", "http://127.0.0.1:1", cwd=tmp_path)
    assert both.returncode == 2 and "--scheduler" in both.stderr
