"""Child entry of :func:`wmds_service.processes.launcher.run_target`.

``python -m wmds_service.processes.child TARGET OUT KWARGS_JSON`` imports the module of
``TARGET`` (``"package.module:function"``), calls ``function(**KWARGS)`` and writes the
returned mapping of arrays to ``OUT`` (an ``.npz``, written under another name and renamed,
so a half-written file is never read). If that fails it writes the message to ``OUT`` with
the suffix ``.error`` and exits with status 3.

This module imports only the standard library and numpy at import time, nothing of the
code it runs: the target's module is imported by name when the child starts.
"""

from __future__ import annotations

import importlib
import json
import sys
import traceback
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

TARGET_RAISED = 3  # the same as launcher.TARGET_RAISED (not imported: see the docstring)
_USAGE = "usage: python -m wmds_service.processes.child MODULE:FUNCTION OUT.npz KWARGS_JSON"


def _describe(exc: BaseException) -> str:
    """The exception's message; other than a RuntimeError (which carries its own context)
    also its type and where it was raised."""
    text = str(exc) or type(exc).__name__
    if isinstance(exc, RuntimeError):
        return text
    frames = traceback.extract_tb(exc.__traceback__)
    where = f" (in {Path(frames[-1].filename).name}:{frames[-1].lineno})" if frames else ""
    return f"{type(exc).__name__}: {text}{where}"


def _load(target: str):  # noqa: ANN202 - any callable
    module_name, sep, function = target.partition(":")
    if not sep or not module_name or not function:
        raise ValueError(f"target {target!r} is not of the form 'package.module:function'")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"cannot import module '{module_name}' of target {target}: "
                         f"{exc}") from exc
    fn = getattr(module, function, None)
    if not callable(fn):
        raise ValueError(f"module '{module_name}' has no function '{function}'")
    return fn


def main(argv: list[str]) -> int:
    if len(argv) != 4:
        print(_USAGE, file=sys.stderr)
        return 2
    target, out = argv[1], Path(argv[2])
    try:
        kwargs = json.loads(argv[3])
        if not isinstance(kwargs, dict):
            raise ValueError(f"KWARGS_JSON must be a JSON object, got {argv[3]!r}")
        result = _load(target)(**kwargs)
        if not isinstance(result, Mapping):
            raise TypeError(f"{target} returned {type(result).__name__}, not a mapping of "
                            "arrays")
        arrays: dict[str, Any] = {str(k): np.asarray(v) for k, v in result.items()}
    except Exception as exc:  # noqa: BLE001 - the message goes to the caller
        out.with_suffix(".error").write_text(_describe(exc))
        return TARGET_RAISED
    tmp = out.with_name(out.stem + ".partial.npz")
    np.savez(tmp, **arrays)
    tmp.replace(out)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
