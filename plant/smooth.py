"""Smooth sign functions shared by the plant, the tire and the controller kernels."""

from __future__ import annotations

import math

from plant._jit import inline_kernel

TANH_SATURATED = 19.07  # tanh(x) rounds to exactly +-1.0 in float64 from |x| > 19.0616 on


@inline_kernel
def smooth_sign(x: float) -> float:
    """tanh(x), returning +-1 without the call where tanh is +-1 in float64 anyway."""
    if x > TANH_SATURATED:
        return 1.0
    if x < -TANH_SATURATED:
        return -1.0
    return math.tanh(x)
