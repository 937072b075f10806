"""One code path for plain and compiled kernels.

Every hot kernel is written once as plain Python on floats and float64 arrays and wrapped
with :func:`kernel`. The wrapper compiles it with numba (``nopython``, cached on disk) unless
``WMDS_NO_JIT=1`` is set in the environment, in which case the very same function runs as
plain Python. Tests run both paths and compare them.

numba's on-disk cache of a function is not invalidated when a kernel it calls, defined in
another file, changes. So the cache directory is keyed by a hash of all kernel sources
(``plant/`` and ``wmds_service/control/``): any edit gives a fresh cache, and a second
process with unchanged sources pays no compile.

Kernels run without numba's reference counting (see :func:`kernel`); the few that allocate
are marked :func:`allocating_kernel`.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

F = TypeVar("F", bound=Callable[..., object])

JIT_ENABLED: bool = os.environ.get("WMDS_NO_JIT", "0") not in ("1", "true", "yes")

_ROOT = Path(__file__).resolve().parents[1]
_KERNEL_DIRS = (_ROOT / "plant", _ROOT / "wmds_service" / "control")


def kernel_source_hash() -> str:
    """sha256 (first 16 hex digits) over the sources of every compiled kernel."""
    h = hashlib.sha256()
    for d in _KERNEL_DIRS:
        for path in sorted(d.rglob("*.py")):
            h.update(path.name.encode())
            h.update(path.read_bytes())
    return h.hexdigest()[:16]


def _configure_cache() -> None:
    if "NUMBA_CACHE_DIR" in os.environ and not os.environ.get("WMDS_NUMBA_CACHE_KEYED"):
        return  # the user chose a cache directory
    base = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "wmds" / "numba"
    os.environ["NUMBA_CACHE_DIR"] = str(base / kernel_source_hash())
    os.environ["WMDS_NUMBA_CACHE_KEYED"] = "1"
    import numba.core.config

    numba.core.config.reload_config()


def _skip_blas_probe() -> None:
    """Let numba record "no BLAS" instead of importing scipy.linalg in every process.

    numba's ``numba.np.arraymath`` probes for BLAS when it is first imported (at the first
    kernel call) by importing ``scipy.linalg.cython_blas``, which loads all of scipy.linalg
    and its OpenBLAS: 15-20 MB of resident memory in each simulation worker. No kernel here
    uses BLAS (``np.dot``, ``np.linalg``), so the probe is made to fail once, and
    scipy.linalg stays importable for everything else afterwards.
    """
    blocked = "scipy.linalg.cython_blas"
    if "numba.np.arraymath" in sys.modules or blocked in sys.modules:
        return
    sys.modules[blocked] = None  # type: ignore[assignment]  # import -> ImportError
    try:
        import numba.np.arraymath  # noqa: F401
    finally:
        del sys.modules[blocked]


if JIT_ENABLED:
    _configure_cache()
    _skip_blas_probe()


def _compile(func: F, *, refcounted: bool) -> F:
    if not JIT_ENABLED:
        return func
    import numba

    njit: Any = numba.njit  # its stubs do not list the private _nrt option
    # nogil: a kernel touches no Python object, so other threads (a sweep's feeder, the
    # service) run while it computes
    return njit(cache=True, error_model="numpy", nogil=True,  # type: ignore[no-any-return]
                _nrt=refcounted)(func)


def kernel(func: F) -> F:
    """Compile ``func`` with numba (cached) unless ``WMDS_NO_JIT=1``.

    A kernel borrows every array from its caller and allocates none, so it is compiled
    without numba's reference-counting runtime (the ``_nrt=False`` option): each array
    argument, row view or slice would otherwise cost an atomic increment and decrement,
    30 % of the closed loop's time (measured with ``perf``: 2.46 -> 1.79 µs per step).
    The caller (Python or an :func:`allocating_kernel`) holds the arrays for the call.
    A kernel that calls ``np.empty`` or returns an array does not compile this way: use
    :func:`allocating_kernel` for it.
    """
    return _compile(func, refcounted=False)


def allocating_kernel(func: F) -> F:
    """Like :func:`kernel`, for the few kernels that allocate or return arrays (numba's
    reference counting on). Keep them out of per-step loops."""
    return _compile(func, refcounted=True)
