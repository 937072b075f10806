"""The kernel decorators: hot kernels run without numba's reference counting."""

from __future__ import annotations

import numpy as np
import pytest

from plant import _aot, _jit
from plant.model import plant_step, run_plant
from wmds_service.control.closed_loop import controller_step, run_chunk

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED,
                                reason="WMDS_NO_JIT=1: numba compilation is off")


def _refcounted(k: object) -> object:
    """The reference-counting option a kernel was made with (a numba dispatcher's, or the
    one the ahead-of-time module compiled it with, plant._aot)."""
    if isinstance(k, _aot.AotKernel):
        return k.options.refcounted
    return k.targetoptions.get("_nrt")  # type: ignore[attr-defined]


def test_hot_kernels_are_compiled_without_reference_counting() -> None:
    for k in (plant_step, controller_step, run_chunk):
        assert _refcounted(k) is False, k.__name__
    assert _refcounted(run_plant) is True


def _zeros_like_plus_one(x: np.ndarray) -> np.ndarray:
    return np.zeros_like(x) + 1.0


def _zeros_like_plus_one_allocating(x: np.ndarray) -> np.ndarray:
    # the same body under another name: numba's disk cache keys a function by its name and
    # line, not by the reference-counting flag, so one function must not be compiled both ways
    return np.zeros_like(x) + 1.0


def test_a_kernel_that_allocates_must_say_so() -> None:
    """Without reference counting an allocation has no owner: numba refuses to compile it,
    and the same body compiles as an allocating kernel."""
    import numba.core.errors

    with pytest.raises(numba.core.errors.TypingError):
        _jit.kernel(_zeros_like_plus_one)(np.ones(3))
    np.testing.assert_array_equal(
        _jit.allocating_kernel(_zeros_like_plus_one_allocating)(np.ones(3)), np.ones(3))


def _hash_of(dirs: list) -> str:
    """The cache key computed independently: sha256 over every layer's files, in order."""
    import hashlib

    h = hashlib.sha256()
    for d in dirs:
        for path in sorted(d.rglob("*.py")):
            h.update(path.relative_to(d).as_posix().encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def test_cache_key_covers_a_kernels_layer_and_those_below(tmp_path, monkeypatch) -> None:
    """A plant kernel is keyed by plant's sources only; a kernel of a layer above by that
    layer's and plant's: an edit of a callee in plant gives the caller a fresh cache."""
    from pathlib import Path

    import plant.model
    import wmds_service.control.closed_loop

    plant_dir = Path(plant.model.__file__).resolve().parent
    control_dir = Path(wmds_service.control.closed_loop.__file__).resolve().parent
    assert _jit.kernel_source_hash(plant.model.__file__) == _hash_of([plant_dir])
    assert _jit.kernel_source_hash(wmds_service.control.closed_loop.__file__) == _hash_of(
        [plant_dir, control_dir])

    layer = tmp_path / "layer"
    layer.mkdir()
    (layer / "k.py").write_text("def f(x):\n    return x\n")
    monkeypatch.setattr(_jit, "_kernel_dirs", [*_jit._kernel_dirs])
    monkeypatch.setattr(_jit, "_hashes", {})
    _jit.register_kernel_sources(layer)
    before = _jit.kernel_source_hash(str(layer / "k.py"))
    assert before == _hash_of([*_jit._kernel_dirs])
    plant_key = _jit.kernel_source_hash(plant.model.__file__)
    (layer / "k.py").write_text("def f(x):\n    return x + 1\n")
    monkeypatch.setattr(_jit, "_hashes", {})
    assert _jit.kernel_source_hash(str(layer / "k.py")) != before
    assert _jit.kernel_source_hash(plant.model.__file__) == plant_key
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nc"))
    assert _jit.kernel_cache_dir(plant.model.__file__) == tmp_path / "nc" / plant_key


def test_importing_the_kernels_changes_no_environment() -> None:
    """Importing and compiling the stack leaves os.environ alone and numba's own cache
    setting as it was (the cache directory is set per kernel while it is defined)."""
    import subprocess
    import sys
    from pathlib import Path

    root = Path(__file__).resolve().parents[2]
    code = (
        "import os, sys; before = dict(os.environ)\n"
        "import numba.core.config as cfg; dir0 = cfg.CACHE_DIR\n"
        "import wmds_service.control.closed_loop\n"
        "assert dict(os.environ) == before, set(os.environ) ^ set(before)\n"
        "assert cfg.CACHE_DIR == dir0, cfg.CACHE_DIR\n"
        "assert all(m is not None for m in sys.modules.values())\n"
        "print('ok')\n")
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0 and out.stdout.strip() == "ok", out.stderr
