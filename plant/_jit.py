"""One code path for plain and compiled kernels.

Every hot kernel is written once as plain Python on floats and float64 arrays and wrapped
with :func:`kernel`. The wrapper compiles it with numba (``nopython``, cached on disk) unless
``WMDS_NO_JIT=1`` is set in the environment, in which case the very same function runs as
plain Python. Tests run both paths and compare them.

numba's on-disk cache of a function is not invalidated when a kernel it calls, defined in
another file, changes. So each kernel is cached in a directory keyed by a hash of the
sources of its layer and every layer below it: ``plant`` registers itself here, and a layer
above that holds kernels registers its directory with :func:`register_kernel_sources` (in
its package ``__init__``, before its kernels are defined; registration order is layer
order). A kernel outside every registered directory is keyed by all of them. ``plant``
names nothing above it.
An edit anywhere in a kernel's layer or below gives it a fresh cache; a second process with
unchanged sources pays no compile. The base directory is ``$NUMBA_CACHE_DIR`` when set,
else ``$XDG_CACHE_HOME/wmds/numba`` (``~/.cache/wmds/numba``).

Kernels run without numba's reference counting (see :func:`kernel`); the few that allocate
are marked :func:`allocating_kernel`.

When an ahead-of-time module built for these very sources exists (``wmds build-kernels``,
:mod:`plant._aot`), the decorators return kernels served by it instead of numba dispatchers,
and the process does not import numba; ``WMDS_AOT=0`` turns that off.
"""

from __future__ import annotations

import hashlib
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from plant import _aot

F = TypeVar("F", bound=Callable[..., object])

JIT_ENABLED: bool = not _aot.jit_disabled()

_kernel_dirs: list[Path] = [Path(__file__).resolve().parent]  # plant/, then the layers above
_hashes: dict[tuple[Path, ...], str] = {}
_numba_prepared = False
_dispatchers: list[tuple[Any, _aot.KernelOptions]] = []


def register_kernel_sources(directory: Path | str) -> None:
    """Declare that ``directory`` (a package of a layer above ``plant``) holds kernels: the
    kernels defined from now on are cached under a key that covers its ``*.py`` files too."""
    d = Path(directory).resolve()
    if d not in _kernel_dirs:
        _kernel_dirs.append(d)


def _layers_of(source_file: str | None) -> tuple[Path, ...]:
    """The registered layers a kernel defined in ``source_file`` may call into: its own and
    those registered before it (all of them for a file outside every registered layer)."""
    if source_file is not None:
        path = Path(source_file).resolve()
        for n, d in enumerate(_kernel_dirs):
            if path.is_relative_to(d):
                return tuple(_kernel_dirs[:n + 1])
    return tuple(_kernel_dirs)


def kernel_source_hash(source_file: str | None = None) -> str:
    """sha256 (first 16 hex digits) over the sources of the kernel layers that a kernel in
    ``source_file`` depends on (default: every registered layer)."""
    key = _layers_of(source_file)
    if key not in _hashes:
        h = hashlib.sha256()
        for d in key:
            for path in sorted(d.rglob("*.py")):
                h.update(path.relative_to(d).as_posix().encode())
                h.update(path.read_bytes())
        _hashes[key] = h.hexdigest()[:16]
    return _hashes[key]


def cache_base_dir() -> Path:
    """``$NUMBA_CACHE_DIR``, else ``$XDG_CACHE_HOME/wmds/numba`` (``~/.cache/wmds/numba``):
    the JIT cache's directories and the AOT module (:mod:`plant._aot`) live under it."""
    env = os.environ.get("NUMBA_CACHE_DIR")
    return Path(env) if env else Path(
        os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "wmds" / "numba"


def kernel_cache_dir(source_file: str | None = None) -> Path:
    """Where a kernel defined in ``source_file`` is cached (see the module docstring)."""
    return cache_base_dir() / kernel_source_hash(source_file)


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


def compiled_kernels() -> list[tuple[Any, _aot.KernelOptions]]:
    """Every numba dispatcher made in this process, with its options (the AOT build
    exports their signatures)."""
    return list(_dispatchers)


def _compile(func: F, *, refcounted: bool, inline: bool = False) -> F:
    if not JIT_ENABLED:
        return func
    options = _aot.KernelOptions(refcounted=refcounted, inline=inline)
    if _aot.ENABLED:
        wrapped = _aot.wrap(func, options, _jit_compile, cache_base_dir())
        if wrapped is not None:
            return wrapped  # type: ignore[return-value]
    return _jit_compile(func, options)  # type: ignore[return-value]


def _jit_compile(func: Callable[..., Any], options: _aot.KernelOptions) -> Callable[..., Any]:
    global _numba_prepared
    refcounted, inline = options.refcounted, options.inline
    import numba
    import numba.core.config

    if not _numba_prepared:
        _skip_blas_probe()
        _numba_prepared = True
    njit: Any = numba.njit  # its stubs do not list the private _nrt option
    # numba reads its cache directory when the dispatcher is made: set it for this kernel only
    config: Any = numba.core.config
    saved = config.CACHE_DIR
    config.CACHE_DIR = str(kernel_cache_dir(func.__code__.co_filename))
    try:
        # nogil: a kernel touches no Python object, so other threads (a sweep's feeder, the
        # service) run while it computes
        dispatcher = njit(cache=True, error_model="numpy", nogil=True,
                          _nrt=refcounted, inline="always" if inline else "never")(func)
    finally:
        config.CACHE_DIR = saved
    _dispatchers.append((dispatcher, options))
    return dispatcher  # type: ignore[no-any-return]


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


def inline_kernel(func: F) -> F:
    """A :func:`kernel` that numba inlines into its callers (its IR, before LLVM): for the
    small per-block kernels of the hot loop, where a call boundary would cost more than the
    block itself (measured in ``benchmarks/compare_trees.py``)."""
    return _compile(func, refcounted=False, inline=True)


def allocating_kernel(func: F) -> F:
    """Like :func:`kernel`, for the few kernels that allocate or return arrays (numba's
    reference counting on). Keep them out of per-step loops."""
    return _compile(func, refcounted=True)
