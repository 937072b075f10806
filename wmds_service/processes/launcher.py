"""Run a ``"module:function"`` target in a fresh Python interpreter and get its arrays back.

Used where a computation must not share the caller's process: libsumo allows one
simulation per process and holds the GIL while it steps, a SUMO failure may abort the
whole process, and highway-env mutates module-level class attributes of its vehicle types.
:func:`run_target` starts ``python -m wmds_service.processes.child`` (no ``fork`` of the
caller, no re-import of the caller's ``__main__``) with :func:`~.env.run_python`; the child
imports the target's module itself, calls ``function(**kwargs)`` and writes the returned
arrays as an ``.npz`` file (no pickle). If the target raises, the child writes the message
to an ``.error`` file and exits with status :data:`TARGET_RAISED`; the caller gets a
:class:`ChildFailed` and keeps running.
"""

from __future__ import annotations

import json
import re
import subprocess
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.processes.env import run_python

#: The child entry module (``python -m CHILD_MODULE TARGET OUT KWARGS``).
CHILD_MODULE = "wmds_service.processes.child"
#: Exit status of a child whose target raised (its message is in the ``.error`` file).
TARGET_RAISED = 3
DEFAULT_TIMEOUT_S = 600.0
_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_TARGET = re.compile(rf"^{_IDENT}(\.{_IDENT})*:{_IDENT}$")
_STDERR_LINES = 8


class ChildFailed(RuntimeError):
    """A target run in a child process failed.

    Attributes
    ----------
    target : str
        The ``"module:function"`` target.
    reason : {"raised", "exited", "timeout"}
        The target raised (``detail`` is its message), the child died without a result
        (``detail`` is the end of its stderr, ``returncode`` its exit status), or it ran
        past the time limit (``detail`` names the limit).
    detail : str
    returncode : int or None
    """

    def __init__(self, target: str, reason: str, detail: str,
                 returncode: int | None = None) -> None:
        self.target = target
        self.reason = reason
        self.detail = detail
        self.returncode = returncode
        if reason == "raised":
            text = f"{target} raised: {detail}"
        elif reason == "exited":
            text = f"{target}: child process exited with status {returncode}: {detail}"
        else:
            text = f"{target}: {detail}"
        super().__init__(text)


def parse_target(target: str) -> tuple[str, str]:
    """Split ``"package.module:function"`` into module and function name.

    Raises
    ------
    ValueError
        Not of that form (the message names the string and the expected form).
    """
    if not isinstance(target, str) or not _TARGET.match(target):
        raise ValueError(f"target {target!r} is not of the form 'package.module:function'")
    module, function = target.split(":")
    return module, function


def run_target(target: str, kwargs: Mapping[str, Any] | None = None, *,
               timeout_s: float = DEFAULT_TIMEOUT_S,
               extra_path: Sequence[Path | str] = ()) -> dict[str, np.ndarray]:
    """Call ``function(**kwargs)`` of ``target`` in a fresh interpreter.

    Parameters
    ----------
    target : str
        ``"package.module:function"``; the function returns a mapping of names to arrays
        (anything ``numpy.savez`` stores without pickle).
    kwargs : mapping, optional
        Keyword arguments, plain JSON values.
    timeout_s : float
        Wall-clock limit of the child (s); it is killed after that.
    extra_path : sequence of path
        More folders for the child's ``PYTHONPATH`` (after this tree).

    Returns
    -------
    dict of ndarray
        What the function returned.

    Raises
    ------
    ValueError
        ``target`` is malformed or ``kwargs`` is not JSON (nothing is started).
    ChildFailed
        The target raised, the child died, or it ran past ``timeout_s``.
    """
    parse_target(target)
    try:
        args = json.dumps(dict(kwargs or {}), sort_keys=True, allow_nan=False)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"target {target}: kwargs must be plain JSON values ({exc})") from None
    with tempfile.TemporaryDirectory(prefix="wmds-child-") as tmp:
        out = Path(tmp) / "result.npz"
        err = out.with_suffix(".error")
        try:
            proc = run_python(["-m", CHILD_MODULE, target, str(out), args],
                              extra_path=extra_path, timeout_s=timeout_s)
        except subprocess.TimeoutExpired as exc:
            raise ChildFailed(target, "timeout",
                              f"did not finish within {timeout_s:.0f} s") from exc
        if err.exists():
            raise ChildFailed(target, "raised", err.read_text().strip(), proc.returncode)
        if proc.returncode != 0 or not out.exists():
            tail = "\n".join(proc.stderr.strip().splitlines()[-_STDERR_LINES:])
            raise ChildFailed(target, "exited", tail, proc.returncode)
        with np.load(out, allow_pickle=False) as data:
            return {key: data[key] for key in data.files}
