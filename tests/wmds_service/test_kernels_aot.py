"""``wmds build-kernels`` and the runs that use its module: the same bytes as the JIT's,
without importing numba (issue #13: a run's start-up)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from plant import _aot

pytestmark = pytest.mark.skipif(_aot.why_not_buildable() is not None,
                                reason=str(_aot.why_not_buildable()))

ROOT = Path(__file__).resolve().parents[2]

PROBE = '''
import json, sys
from pathlib import Path
from wmds_service.runner import prepare_job, run_job, write_artifacts
from plant import _aot
params = json.loads(sys.argv[2])
job = prepare_job("horizontal8", "dynCLC", 8.0, params)
result, metrics = run_job(job)
write_artifacts(result, metrics, Path(sys.argv[1]), plots=False)
print(json.dumps({"status": _aot.status(), "numba": "numba" in sys.modules}))
'''


def _wmds(*args: str, aot: bool = True) -> subprocess.CompletedProcess[str]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), WMDS_AOT="1" if aot else "0")
    return subprocess.run([sys.executable, "-m", "api.cli", *args], env=env, cwd=ROOT,
                          capture_output=True, text=True, timeout=900, check=False)


def _probe(out: Path, params: dict[str, object], aot: bool) -> dict[str, object]:
    env = dict(os.environ, PYTHONPATH=str(ROOT), WMDS_AOT="1" if aot else "0")
    proc = subprocess.run([sys.executable, "-c", PROBE, str(out), json.dumps(params)],
                          env=env, cwd=ROOT, capture_output=True, text=True, timeout=600,
                          check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def built() -> dict[str, object]:
    proc = _wmds("build-kernels", "--json")
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


def test_build_kernels_builds_once_then_is_current(built: dict[str, object]) -> None:
    again = _wmds("build-kernels", "--json")
    assert again.returncode == 0
    assert json.loads(again.stdout) == {"directory": built["directory"], "built": False,
                                        "reason": "up to date"}
    check = _wmds("build-kernels", "--check", "--json")
    assert check.returncode == 0 and json.loads(check.stdout)["current"] is True


@pytest.mark.parametrize("params", [{}, {"mca.mode": "mpc"},
                                    {"mca.mode": "mpc", "mca.preview": 0},
                                    {"mc.state_source": 2}],
                         ids=["classical", "mpc", "mpc-no-preview", "observer"])
def test_a_run_on_the_module_writes_the_jits_bytes_without_numba(
        built: dict[str, object], tmp_path: Path, params: dict[str, object]) -> None:
    aot = _probe(tmp_path / "aot", params, aot=True)
    jit = _probe(tmp_path / "jit", params, aot=False)
    assert aot == {"status": {"kernels": "aot", "reason": "", "misses": []}, "numba": False}
    assert jit["numba"] is True
    assert (tmp_path / "aot" / "run.mcap").read_bytes() == \
        (tmp_path / "jit" / "run.mcap").read_bytes()
    metrics = [json.loads((tmp_path / d / "metrics.json").read_text()) for d in ("aot", "jit")]
    for m in metrics:  # the MPC's measured solve times are the one thing that may differ
        for key in ("solve_time_ms", "solve_cpu_ms"):
            m.get("mca", {}).pop(key, None)
    assert metrics[0] == metrics[1]


def test_check_says_why_a_module_is_not_current(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_CACHE_DIR=str(tmp_path / "empty"))
    proc = subprocess.run([sys.executable, "-m", "api.cli", "build-kernels", "--check",
                           "--json"], env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=120, check=False)
    assert proc.returncode == 1
    report = json.loads(proc.stdout)
    assert report["current"] is False and report["reason"] == "not built"


def test_without_a_c_compiler_the_build_says_so_and_runs_keep_the_jit(tmp_path: Path) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT), NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               PATH=str(tmp_path), CC="no-such-compiler")
    proc = subprocess.run([sys.executable, "-m", "api.cli", "build-kernels"], env=env,
                          cwd=ROOT, capture_output=True, text=True, timeout=120, check=False)
    assert proc.returncode == 1
    assert "cannot build the kernel module: no C compiler" in proc.stdout
    assert not (tmp_path / "cache" / "aot").exists()
