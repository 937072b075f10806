"""The kernel decorators: hot kernels run without numba's reference counting."""

from __future__ import annotations

import numpy as np
import pytest

from plant import _jit
from plant.model import plant_step, run_plant
from wmds_service.control.closed_loop import controller_step, run_chunk

pytestmark = pytest.mark.skipif(not _jit.JIT_ENABLED,
                                reason="WMDS_NO_JIT=1: numba compilation is off")


def test_hot_kernels_are_compiled_without_reference_counting() -> None:
    for k in (plant_step, controller_step, run_chunk):
        assert k.targetoptions.get("_nrt") is False, k.__name__  # type: ignore[attr-defined]
    assert run_plant.targetoptions.get("_nrt") is True  # type: ignore[attr-defined]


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
