"""Start a Python child process with the environment it needs.

Every place of ``wmds_service`` that starts a Python child (the target launcher of the
traffic simulations, the job executor, the benchmark's fresh-process probes) goes through
:func:`run_python` (blocking) or :func:`start_python` (asyncio); both take the environment
from :func:`child_env`:

* ``PYTHONPATH`` starts with the folder that holds this ``wmds_service``, so the child
  imports the same tree as the parent, installed or not, whatever its working directory;
* ``SDL_VIDEODRIVER`` / ``SDL_AUDIODRIVER`` default to ``dummy`` and the pygame banner is
  off (highway-env imports pygame; a child never opens a window or a sound device);
* ``PYTHONUNBUFFERED`` defaults to ``1`` (a child's output reaches its pipe or log as it is
  written, also when it is killed);
* ``numba_cache_dir`` gives the child that numba cache directory, used as given (the
  child does not key it by the kernel sources, see ``plant._jit``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # asyncio is imported by the one caller that starts asyncio children
    import asyncio

#: The folder that contains the ``wmds_service`` package (first on the child's PYTHONPATH).
PACKAGE_ROOT = Path(__file__).resolve().parents[2]
_HEADLESS = {"SDL_VIDEODRIVER": "dummy", "SDL_AUDIODRIVER": "dummy"}


def child_env(extra: Mapping[str, str] | None = None, *, extra_path: Sequence[Path | str] = (),
              numba_cache_dir: Path | str | None = None) -> dict[str, str]:
    """The environment of a Python child: this process's, plus what the child needs.

    Parameters
    ----------
    extra : mapping of str, optional
        Variables set last (they win over everything else).
    extra_path : sequence of path
        Folders put on ``PYTHONPATH`` after :data:`PACKAGE_ROOT`, before the inherited entries.
    numba_cache_dir : path, optional
        ``NUMBA_CACHE_DIR`` of the child: the base directory under which its kernels are
        cached, keyed by their sources (:mod:`plant._jit`).

    Returns
    -------
    dict of str
        A new dict (``os.environ`` is not changed).
    """
    env = dict(os.environ)
    path = [str(PACKAGE_ROOT), *(str(p) for p in extra_path), env.get("PYTHONPATH", "")]
    env["PYTHONPATH"] = os.pathsep.join(p for p in path if p)
    for key, value in _HEADLESS.items():
        env.setdefault(key, value)
    env["PYGAME_HIDE_SUPPORT_PROMPT"] = "1"
    env.setdefault("PYTHONUNBUFFERED", "1")
    if numba_cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(numba_cache_dir)
    for key, value in (extra or {}).items():
        if not isinstance(value, str):
            raise TypeError(f"child environment variable {key} must be a str, got {value!r}")
        env[key] = value
    return env


def _argv(args: Sequence[str]) -> list[str]:
    if isinstance(args, str):
        raise TypeError("args must be a sequence of arguments, not one string")
    return [sys.executable, *args]


def run_python(args: Sequence[str], *, env_extra: Mapping[str, str] | None = None,
               extra_path: Sequence[Path | str] = (),
               numba_cache_dir: Path | str | None = None, timeout_s: float | None = None,
               cwd: Path | str | None = None) -> subprocess.CompletedProcess[str]:
    """Run ``python <args>`` to the end with :func:`child_env`; stdout and stderr are captured
    as text.

    Raises
    ------
    subprocess.TimeoutExpired
        The child ran longer than ``timeout_s`` (it is killed).
    """
    env = child_env(env_extra, extra_path=extra_path, numba_cache_dir=numba_cache_dir)
    return subprocess.run(_argv(args), env=env, cwd=None if cwd is None else str(cwd),
                          capture_output=True, text=True, timeout=timeout_s, check=False)


async def start_python(args: Sequence[str], *, env_extra: Mapping[str, str] | None = None,
                       extra_path: Sequence[Path | str] = (),
                       numba_cache_dir: Path | str | None = None,
                       **kwargs: Any) -> asyncio.subprocess.Process:
    """Start ``python <args>`` as an asyncio subprocess with :func:`child_env`.

    ``kwargs`` go to :func:`asyncio.create_subprocess_exec` (``stdin``, ``stdout``,
    ``stderr``, ``start_new_session``, ``cwd``); ``env`` is not accepted.
    """
    if "env" in kwargs:
        raise TypeError("start_python builds the environment itself; pass env_extra")
    import asyncio

    env = child_env(env_extra, extra_path=extra_path, numba_cache_dir=numba_cache_dir)
    return await asyncio.create_subprocess_exec(*_argv(args), env=env, **kwargs)
