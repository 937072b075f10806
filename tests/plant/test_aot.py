"""The ahead-of-time kernel module (plant._aot): built from a small kernel file of the test,
used by fresh processes without numba, exact against the JIT, and handed over to the JIT on
a miss or when a source changed."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from plant import _aot

pytestmark = pytest.mark.skipif(_aot.why_not_buildable() is not None,
                                reason=str(_aot.why_not_buildable()))

ROOT = Path(__file__).resolve().parents[2]

KERNELS = '''
from plant._jit import allocating_kernel, inline_kernel, kernel


@inline_kernel
def _half(x):
    return 0.5 * x


@kernel
def scaled_sum(a, out, k):
    s = 0.0
    for i in range(a.shape[0]):
        out[i] = _half(a[i]) * k + 1.0 / 3.0
        s += out[i]
    return s


@kernel
def ratio(x, y):
    return x / y


@allocating_kernel
def doubled(a):
    return a * 2.0
'''

# what a process prints: the AOT status before and after each call, and the results (repr)
PROBE = '''
import json, sys
import numpy as np
import aot_probe_kernels as m
from plant import _aot
out = {"after_import": _aot.status()["kernels"]}
a = np.linspace(-1.0, 2.0, 7)
buf = np.empty(7)
out["sum"] = repr(m.scaled_sum(a, buf, 3.0))
out["buf"] = [repr(float(v)) for v in buf]
out["ratio"] = repr(m.ratio(1.0, 0.0))
out["doubled"] = [repr(float(v)) for v in m.doubled(a)]
out["status"] = _aot.status()
out["numba_imported"] = "numba" in sys.modules
if "--miss" in sys.argv:
    out["sum32"] = repr(m.scaled_sum(a.astype(np.float32), buf, 3.0))
    out["after_miss"] = _aot.status()
    out["numba_after_miss"] = "numba" in sys.modules
    out["global_type"] = type(m.scaled_sum).__name__
print(json.dumps(out))
'''

BUILD = '''
import json, sys
from pathlib import Path
import numpy as np
import aot_probe_kernels as m
from plant import _aot, _jit
a = np.linspace(-1.0, 2.0, 7)
m.scaled_sum(a, np.empty(7), 3.0)
m.ratio(1.0, 0.0)
m.doubled(a)
exports = _aot.exports_of(_jit.compiled_kernels())
d = _aot.build(exports, [Path(m.__file__)], Path(sys.argv[1]))
print(json.dumps({"dir": str(d), "names": sorted({e.name for e in exports})}))
'''


def _python(code: str, tmp: Path, *args: str, aot: bool = True) -> dict:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), str(tmp / "src")])
    env["NUMBA_CACHE_DIR"] = str(tmp / "cache")
    env["WMDS_AOT"] = "1" if aot else "0"
    proc = subprocess.run([sys.executable, "-c", code, *args], env=env, capture_output=True,
                          text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])  # type: ignore[no-any-return]


@pytest.fixture(scope="module")
def built(tmp_path_factory: pytest.TempPathFactory) -> Path:
    tmp = tmp_path_factory.mktemp("aot")
    (tmp / "src").mkdir()
    (tmp / "src" / "aot_probe_kernels.py").write_text(KERNELS)
    report = _python(BUILD, tmp, str(tmp / "cache"), aot=False)
    # the inline kernel is compiled into its caller only: no signature of its own
    assert report["names"] == ["aot_probe_kernels:doubled", "aot_probe_kernels:ratio",
                               "aot_probe_kernels:scaled_sum"]
    manifest = json.loads((Path(report["dir"]) / _aot.MANIFEST).read_text())
    assert set(manifest["kernels"]) >= {"aot_probe_kernels:scaled_sum",
                                        "aot_probe_kernels:doubled"}
    return tmp


def test_a_fresh_process_runs_the_module_without_numba_and_exactly_as_the_jit(
        built: Path) -> None:
    aot = _python(PROBE, built)
    jit = _python(PROBE, built, aot=False)
    assert aot["after_import"] == "aot"
    assert aot["status"] == {"kernels": "aot", "reason": "", "misses": []}
    assert aot["numba_imported"] is False
    assert jit["status"]["kernels"] == "jit" and jit["numba_imported"] is True
    for key in ("sum", "buf", "ratio", "doubled"):
        assert aot[key] == jit[key], key
    # the JIT's error model (numpy: 1/0 is inf, no ZeroDivisionError) holds in the module
    assert aot["ratio"] == "inf"
    expected = 0.5 * np.linspace(-1.0, 2.0, 7) * 3.0 + 1.0 / 3.0
    assert [float(v) for v in aot["buf"]] == expected.tolist()


def test_a_call_the_module_was_not_built_for_turns_the_process_over_to_the_jit(
        built: Path) -> None:
    out = _python(PROBE, built, "--miss")
    assert out["numba_imported"] is False
    assert out["after_miss"]["kernels"] == "jit"
    (miss,) = out["after_miss"]["misses"]
    assert miss.startswith("aot_probe_kernels:scaled_sum(<f41Cw, <f81Cw, <f8)")
    assert out["numba_after_miss"] is True
    assert out["global_type"] == "CPUDispatcher"  # module globals rebound to dispatchers
    a = np.linspace(-1.0, 2.0, 7).astype(np.float32)
    assert float(out["sum32"]) == pytest.approx(float(np.sum(0.5 * a.astype(np.float64) * 3.0
                                                             + 1.0 / 3.0)), rel=1e-12)


def test_an_edited_source_makes_the_module_stale(built: Path) -> None:
    # the module's manifest names the original file: edit that one, restore it after
    src = built / "src" / "aot_probe_kernels.py"
    text = src.read_text()
    try:
        src.write_text(text + "\n# edited\n")
        out = _python(PROBE, built)
    finally:
        src.write_text(text)
    assert out["after_import"] == "jit"
    assert out["status"]["reason"].startswith("stale: ")
    assert "aot_probe_kernels.py changed" in out["status"]["reason"]
    assert out["numba_imported"] is True
    assert _python(PROBE, built)["after_import"] == "aot"  # restored: current again


@pytest.mark.parametrize("value", [
    np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3), order="F"), np.zeros((4, 4))[:, 1],
    np.zeros(5, dtype=np.int64), np.zeros(5, dtype=np.uint8), np.zeros(2, dtype=np.float32),
    np.frombuffer(b"\0" * 16, dtype=np.float64), 1.5, 3, True, np.float64(2.0),
    np.int32(7), np.float32(1.0),
])
def test_argument_codes_agree_with_numbas_typeof(value: object) -> None:
    import numba

    assert _aot.arg_code(value) == _aot.numba_type_code(numba.typeof(value))


def test_types_the_module_does_not_serve_have_no_code() -> None:
    import numba

    assert _aot.numba_type_code(numba.typeof((1.0, 2.0))) is None
    assert _aot.arg_code((1.0, 2.0)).startswith("?")


def test_a_manifest_for_another_interpreter_or_cpu_does_not_fit(tmp_path: Path) -> None:
    base = {"format": _aot.FORMAT, "python": sys.version, "cpu": _aot.cpu_fingerprint(),
            "numba": _aot._numba_version(), "sources": {}}
    assert _aot.check_manifest(base, tmp_path) is None
    assert _aot.check_manifest({**base, "python": "2.7"}, tmp_path) == "python version"
    assert _aot.check_manifest({**base, "cpu": "other"}, tmp_path) == "cpu"
    assert _aot.check_manifest({**base, "numba": "0.1"}, tmp_path) == "numba version"
    assert _aot.check_manifest({**base, "sources": {"gone.py": "0"}}, tmp_path) == \
        "gone.py missing"
    assert _aot.check_manifest({**base, "format": 0}, tmp_path) == "manifest format"


def test_the_module_directory_is_per_checkout(monkeypatch: pytest.MonkeyPatch) -> None:
    here = _aot.aot_dir(Path("/cache"))
    assert here.parent == Path("/cache/aot") and here == _aot.aot_dir(Path("/cache"))
    monkeypatch.setattr(_aot, "source_root", lambda: Path("/elsewhere"))
    assert _aot.aot_dir(Path("/cache")) != here
