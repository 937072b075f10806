"""Ahead-of-time compiled kernels: the numba kernels a run calls, as one extension module.

A process that runs its kernels through the JIT pays before the first one returns: numba's
import (~0.3 s), the set-up of its compiler contexts and the loading of each cached kernel
(~0.3-0.5 s), about half of a 60 s ``wmds run`` on two cores (issue #13). ``numba.pycc``
compiles the same kernel sources, with the same options, into a plain CPython extension
module that imports in under a millisecond and needs no numba at run time.

* Build (``wmds build-kernels``): a process in JIT mode runs representative jobs, then
  :func:`build` compiles every signature its kernels were called with into one module and
  writes it with a manifest into :func:`aot_dir` (next to the JIT cache): the sha256 of each
  source file it was built from, the Python and numba versions and the CPU.
* Use: at the first kernel definition of a process (:func:`plant._jit.kernel`),
  :func:`load` reads the manifest and checks every listed file's sha256, the versions and
  the CPU. When all match, each kernel becomes an :class:`AotKernel` that calls the module's
  function built for the argument types of the call (typed as numba types them).
* A call with argument types the module was not built for (a *miss*) turns the whole
  process over to the JIT (:func:`to_jit`): every kernel gets its numba dispatcher, the
  module globals that name an :class:`AotKernel` are rebound to it (compiled callers must
  see dispatchers) and the wrappers forward to them. A run never mixes the two, and a miss
  costs what the JIT costs anyway.

``WMDS_AOT=0`` turns the module off (the JIT as before); ``WMDS_NO_JIT=1`` turns both off.
This module imports neither numba nor numpy until it builds or checks argument types.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.machinery
import importlib.util
import json
import os
import sys
import tempfile
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

MANIFEST = "manifest.json"
FORMAT = 1  # manifest layout version

ENABLED: bool = os.environ.get("WMDS_AOT", "1") not in ("0", "false", "no")


@dataclass(frozen=True)
class KernelOptions:
    """How :mod:`plant._jit` compiles a kernel (the module builds it with the same)."""

    refcounted: bool
    inline: bool


Table = dict[tuple[str, ...], Callable[..., Any]]
CompileJit = Callable[[Callable[..., Any], KernelOptions], Callable[..., Any]]


def kernel_name(func: Callable[..., Any]) -> str:
    """``module:qualname``, the key of a kernel in the manifest."""
    return f"{func.__module__}:{func.__qualname__}"


def arg_code(value: Any) -> str:
    """The type of an argument as numba types it, as a short string: arrays by dtype,
    dimensions, layout (C, F, A as numba reads the flags) and writability; Python floats,
    ints and bools as float64, int64 and boolean; numpy scalars by their dtype."""
    import numpy as np

    if isinstance(value, np.ndarray):
        f = value.flags
        layout = "C" if f.c_contiguous else "F" if f.f_contiguous else "A"
        aligned = "" if f.aligned else "u"
        return f"{value.dtype.str}{value.ndim}{layout}{'w' if f.writeable else 'r'}{aligned}"
    t = type(value)
    if t is float:
        return "<f8"
    if t is bool:
        return "|b1"
    if t is int:
        return "<i8"
    if isinstance(value, np.generic):
        return str(value.dtype.str)
    return f"?{t.__module__}.{t.__qualname__}"


def numba_type_code(t: Any) -> str | None:
    """:func:`arg_code` of what a numba type accepts, or None for a type the module does
    not export (tuples, records, ...: a call with it is a miss)."""
    import numpy as np
    from numba.core import types

    try:
        if isinstance(t, types.Array):
            if not t.aligned or t.layout not in ("C", "F", "A"):
                return None
            dtype = np.dtype(str(t.dtype)).str
            return f"{dtype}{t.ndim}{t.layout}{'w' if t.mutable else 'r'}"
        if isinstance(t, types.Boolean):
            return "|b1"
        if isinstance(t, (types.Integer, types.Float)):
            return str(np.dtype(str(t)).str)
    except TypeError:
        return None
    return None


def cpu_fingerprint() -> str:
    """What the module's machine code depends on: machine, CPU model and feature flags."""
    text = os.uname().machine  # not platform.processor(): it runs `uname -p`
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as f:
            for line in f:
                key = line.split(":", 1)[0].strip()
                if key in ("model name", "flags", "Features", "CPU part"):
                    text += line
                if not line.strip():  # first processor only
                    break
    except OSError:
        pass
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _numba_version() -> str:
    """The installed numba's version, from the name of its ``.dist-info`` directory on
    ``sys.path`` (``importlib.metadata`` costs 35-50 ms of imports and lookup at every
    process start; it is asked only when no such directory is found)."""
    for entry in sys.path:
        try:
            found = sorted(Path(entry or ".").glob("numba-*.dist-info"))
        except OSError:
            continue
        if found:
            return found[0].name[len("numba-"):-len(".dist-info")]
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("numba")
    except PackageNotFoundError:
        return ""


def source_root() -> Path:
    """The directory that holds ``plant/`` (the sources' paths are relative to it)."""
    return Path(__file__).resolve().parent.parent


def aot_dir(cache_base: Path) -> Path:
    """Where this checkout's module lives for this interpreter and CPU: one directory per
    source root, so checkouts sharing a cache do not replace each other's module."""
    # os.uname, not platform.platform(): that runs `uname -p` in a subprocess (14 ms)
    uname = os.uname()
    key = "\n".join((str(source_root()), sys.version, uname.sysname, uname.machine,
                     cpu_fingerprint()))
    return cache_base / "aot" / hashlib.sha256(key.encode()).hexdigest()[:16]


def _relative(path: Path, root: Path) -> str:
    """``path`` relative to ``root`` when under it, else absolute (test kernels)."""
    p = path.resolve()
    return p.relative_to(root).as_posix() if p.is_relative_to(root) else str(p)


def file_sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def check_manifest(manifest: Mapping[str, Any], root: Path) -> str | None:
    """Why the module of ``manifest`` does not fit this process (None when it does)."""
    if manifest.get("format") != FORMAT:
        return "manifest format"
    if manifest.get("python") != sys.version:
        return "python version"
    if manifest.get("cpu") != cpu_fingerprint():
        return "cpu"
    if manifest.get("numba") != _numba_version():
        return "numba version"
    for rel, digest in manifest.get("sources", {}).items():
        try:
            if file_sha256(root / rel) != digest:
                return f"{rel} changed"
        except OSError:
            return f"{rel} missing"
    return None


@dataclass
class _State:
    tables: dict[str, Table] | None = None  # kernel name -> argument codes -> function
    reason: str = ""  # why the module is not used ("" when it is)
    jit: bool = False  # turned over to the JIT (a miss, or no module)
    misses: list[str] | None = None


_state: _State | None = None
_wrappers: list[AotKernel] = []
_compile_jit: CompileJit | None = None


def _load_module(directory: Path, manifest: Mapping[str, Any]) -> Any:
    name = str(manifest["module"])
    path = directory / str(manifest["file"])
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    if spec is None:
        raise ImportError(f"no module spec for {path}")
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module


NOT_BUILT = "not built"


def current_manifest(cache_base: Path) -> tuple[Path, dict[str, Any], str | None]:
    """The module's directory, its manifest, and why it does not fit this process
    (:data:`NOT_BUILT`, or :func:`check_manifest`'s reason; None: built and current)."""
    directory = aot_dir(cache_base)
    try:
        manifest = json.loads((directory / MANIFEST).read_text())
    except (OSError, ValueError):
        return directory, {}, NOT_BUILT
    return directory, manifest, check_manifest(manifest, source_root())


def load(cache_base: Path) -> _State:
    """The process's AOT state, read once: the tables of a fitting module, or why none."""
    global _state
    if _state is not None:
        return _state
    state = _State(misses=[])
    directory, manifest, why = current_manifest(cache_base)
    if why is not None:
        state.reason = (f"{why} (wmds build-kernels)" if why == NOT_BUILT
                        else f"stale: {why} (wmds build-kernels)")
    else:
        try:
            module = _load_module(directory, manifest)
        except (ImportError, OSError) as exc:
            state.reason = f"cannot load: {exc}"
        else:
            state.tables = {name: {tuple(codes): getattr(module, symbol)
                                   for codes, symbol in entries}
                            for name, entries in manifest["kernels"].items()}
    state.jit = state.tables is None
    _state = state
    return state


def status() -> dict[str, Any]:
    """What this process runs: ``{"kernels": "aot" | "jit" | "unresolved", "reason",
    "misses"}`` (for benchmarks and tests)."""
    if not ENABLED:
        return {"kernels": "jit", "reason": "WMDS_AOT=0", "misses": []}
    if _state is None:  # no kernel defined yet (or WMDS_NO_JIT=1: plain Python)
        return {"kernels": "unresolved", "reason": "", "misses": []}
    return {"kernels": "jit" if _state.jit else "aot", "reason": _state.reason,
            "misses": list(_state.misses or [])}


class AotKernel:
    """A kernel served by the compiled module (see the module docstring); ``py_func`` is
    the plain function, as on a numba dispatcher."""

    def __init__(self, func: Callable[..., Any], options: KernelOptions, table: Table) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self.options = options
        self._table = table
        self._jit: Callable[..., Any] | None = None
        _wrappers.append(self)

    def __call__(self, *args: Any, **kwargs: Any) -> Any:
        jit = self._jit
        if jit is None:
            if not kwargs:
                codes = tuple(map(arg_code, args))
                fn = self._table.get(codes)
                if fn is not None:
                    return fn(*args)
            else:
                codes = ("<keywords>",)
            to_jit(f"{kernel_name(self.py_func)}({', '.join(codes)})")
            jit = self._jit
            assert jit is not None
        return jit(*args, **kwargs)

    def __repr__(self) -> str:
        return f"<AotKernel {kernel_name(self.py_func)}>"


def wrap(func: Callable[..., Any], options: KernelOptions, compile_jit: CompileJit,
         cache_base: Path) -> Callable[..., Any] | None:
    """The AOT kernel for ``func``, or None when the process runs the JIT (no fitting
    module, or turned over by a miss): the caller compiles it with numba then."""
    global _compile_jit
    _compile_jit = compile_jit
    state = load(cache_base)
    if state.jit or state.tables is None:
        return None
    return AotKernel(func, options, state.tables.get(kernel_name(func), {}))


def to_jit(reason: str) -> None:
    """Turn the process over to the JIT (a miss: ``reason``): dispatchers for every kernel,
    module globals rebound to them, the wrappers forward."""
    state = _state
    assert state is not None and _compile_jit is not None
    if state.misses is not None:
        state.misses.append(reason)
    if state.jit:
        return
    state.jit = True
    state.reason = f"miss: {reason}"
    compiled = {id(w): _compile_jit(w.py_func, w.options) for w in _wrappers}
    for w in _wrappers:
        w._jit = compiled[id(w)]
    for module in list(sys.modules.values()):
        namespace = getattr(module, "__dict__", None)
        if not isinstance(namespace, dict):
            continue
        for key, value in list(namespace.items()):
            if type(value) is AotKernel:
                namespace[key] = compiled[id(value)]


# --- building -------------------------------------------------------------------------


def jit_disabled() -> bool:
    """``WMDS_NO_JIT`` is set (1, true, yes): kernels run as plain Python. Read here, the
    module both this one and :mod:`plant._jit` (which imports this one) take it from."""
    return os.environ.get("WMDS_NO_JIT", "0") in ("1", "true", "yes")


def why_not_buildable() -> str | None:
    """Why this process cannot build the module (None when it can): kernels not compiled
    (``WMDS_NO_JIT=1``), or no C compiler for ``numba.pycc``'s C part."""
    import shutil

    if jit_disabled():
        return "WMDS_NO_JIT=1: the kernels are not compiled"
    if not any(shutil.which(c) for c in (os.environ.get("CC", "cc"), "cc", "gcc", "clang")):
        return "no C compiler (cc, gcc or clang; or $CC): numba.pycc needs one"
    return None


@dataclass(frozen=True)
class Export:
    """One signature of one kernel to compile: the plain function, its options, the numba
    signature and the argument codes it serves."""

    name: str
    func: Callable[..., Any]
    options: KernelOptions
    signature: Any
    codes: tuple[str, ...]


def exports_of(kernels: Iterable[tuple[Any, KernelOptions]]) -> list[Export]:
    """Every signature the numba ``dispatchers`` were compiled for that the module can
    serve (arguments of array, float, integer or boolean type)."""
    out = []
    for dispatcher, options in kernels:
        for sig in dispatcher.signatures:
            codes = [numba_type_code(t) for t in sig]
            if any(c is None for c in codes):
                continue
            ret = dispatcher.overloads[sig].signature.return_type
            out.append(Export(kernel_name(dispatcher.py_func), dispatcher.py_func, options,
                              ret(*sig), tuple(c for c in codes if c is not None)))
    return out


def build(exports: list[Export], sources: Iterable[Path], cache_base: Path) -> Path:
    """Compile ``exports`` into one module with ``numba.pycc`` and write it with its
    manifest (``sources``: the files it depends on) into :func:`aot_dir`; returns that
    directory. Each kernel is compiled with the options of its JIT dispatcher (error model
    numpy, the GIL released, reference counting only for allocating kernels)."""
    import numba.pycc.compiler as pycc_compiler
    from numba.core.codegen import AOTCPUCodegen
    from numba.pycc import CC

    root = source_root()
    digests = {_relative(p, root): file_sha256(p) for p in sources}
    tag = hashlib.sha256(json.dumps(
        [digests, [(e.name, e.codes) for e in exports]], sort_keys=True).encode()
    ).hexdigest()[:12]
    module_name = f"wmds_kernels_{tag}"
    directory = aot_dir(cache_base)
    directory.mkdir(parents=True, exist_ok=True)
    options = {id(e.func): e.options for e in exports}
    compile_extra = pycc_compiler.compile_extra

    def compile_with_kernel_options(typingctx: Any, targetctx: Any, func: Any, args: Any,
                                    return_type: Any, flags: Any, locals: Any,
                                    **kw: Any) -> Any:
        own = flags.copy()
        own.error_model = "numpy"
        own.release_gil = True
        opt = options.get(id(func))
        own.nrt = bool(opt.refcounted) if opt is not None else flags.nrt
        return compile_extra(typingctx, targetctx, func, args, return_type, own, locals, **kw)

    cc = CC(module_name, source_module=__name__)
    cc.target_cpu = "host"
    cc.verbose = False
    table: dict[str, list[tuple[list[str], str]]] = {}
    for n, e in enumerate(exports):
        symbol = f"k{n}"
        cc.export(symbol, e.signature)(e.func)
        table.setdefault(e.name, []).append((list(e.codes), symbol))
    setattr(pycc_compiler, "compile_extra", compile_with_kernel_options)  # noqa: B010
    # the host's ISA features as the JIT takes them (pycc would take only those the CPU
    # model implies, which a VM may not offer): the same machine code as the JIT's
    features = AOTCPUCodegen._customize_tm_features
    setattr(AOTCPUCodegen, "_customize_tm_features",  # noqa: B010
            lambda self: self._get_host_cpu_features())
    try:
        # built in a temporary directory next to the target and moved in whole: a process
        # loading the module, or a second build at the same time, never sees a partial file
        with tempfile.TemporaryDirectory(dir=directory, prefix=".build-") as tmp:
            cc.output_dir = tmp
            cwd = os.getcwd()
            os.chdir(tmp)  # distutils writes its temporaries next to the working directory
            try:
                cc.compile()
            finally:
                os.chdir(cwd)
            os.replace(Path(tmp) / cc.output_file, directory / cc.output_file)
    finally:
        setattr(pycc_compiler, "compile_extra", compile_extra)  # noqa: B010
        setattr(AOTCPUCodegen, "_customize_tm_features", features)  # noqa: B010
    manifest = {
        "format": FORMAT, "module": module_name, "file": cc.output_file,
        "python": sys.version, "numba": _numba_version(), "cpu": cpu_fingerprint(),
        "root": str(root), "sources": digests, "kernels": table,
    }
    for old in directory.glob("wmds_kernels_*"):
        if old.name != cc.output_file:
            old.unlink(missing_ok=True)
    part = directory / f"{MANIFEST}.{os.getpid()}.part"
    part.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    part.replace(directory / MANIFEST)
    return directory
