"""One code path for plain and compiled kernels.

Every hot kernel is written once as plain Python on floats and float64 arrays and wrapped
with :func:`kernel`. The wrapper compiles it with numba (``nopython``, cached on disk) unless
``WMDS_NO_JIT=1`` is set in the environment, in which case the very same function runs as
plain Python. Tests run both paths and compare them.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import TypeVar

F = TypeVar("F", bound=Callable[..., object])

JIT_ENABLED: bool = os.environ.get("WMDS_NO_JIT", "0") not in ("1", "true", "yes")


def kernel(func: F) -> F:
    """Compile ``func`` with numba (cached) unless ``WMDS_NO_JIT=1``."""
    if not JIT_ENABLED:
        return func
    import numba

    return numba.njit(cache=True, fastmath=False, error_model="numpy")(func)  # type: ignore[return-value]
