"""Child processes: the one way this package starts a Python child, and the target launcher.

* :mod:`.env` -- :func:`child_env`, :func:`run_python`, :func:`start_python`: a child
  interpreter with the environment it needs (this tree on ``PYTHONPATH``, headless SDL,
  unbuffered output, an optional numba cache directory).
* :mod:`.launcher` -- :func:`run_target`: run a ``"module:function"`` target in a fresh
  interpreter and get its arrays back; the child entry is :mod:`.child`.
"""

from __future__ import annotations

from wmds_service.processes.env import child_env, run_python, start_python
from wmds_service.processes.launcher import ChildFailed, parse_target, run_target

__all__ = ["ChildFailed", "child_env", "parse_target", "run_python", "run_target",
           "start_python"]
