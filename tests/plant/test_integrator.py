"""The integrator kept apart from the model: semi-implicit (symplectic) Euler."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant.integrator import semi_implicit_euler
from plant.layout import A, X


def _oscillate(omega: float, dt: float, n: int, symplectic: bool) -> np.ndarray:
    """x'' = -omega^2 x on the unsprung vertical DOF of wheel 0; returns the energy per step."""
    x = np.zeros(X.N)
    x[X.ZU] = 1.0
    acc = np.zeros(A.N)
    x_new = np.zeros(X.N)
    energy = np.empty(n)
    for k in range(n):
        acc[A.ZU] = -omega * omega * x[X.ZU]
        if symplectic:
            semi_implicit_euler(x, acc, dt, x_new)
        else:  # explicit Euler, the scheme SPEC §2 rules out
            x_new[:] = x
            x_new[X.ZU_RATE] = x[X.ZU_RATE] + acc[A.ZU] * dt
            x_new[X.ZU] = x[X.ZU] + x[X.ZU_RATE] * dt
        x, x_new = x_new, x
        energy[k] = 0.5 * x[X.ZU_RATE] ** 2 + 0.5 * omega * omega * x[X.ZU] ** 2
    return energy


def test_semi_implicit_euler_keeps_a_stiff_spring_bounded() -> None:
    """A stiff spring mode (60 Hz at the 1 ms step, like the unsprung mass on the tire)
    keeps its energy within omega dt of the start over 2000 periods, while explicit Euler
    multiplies it by (1 + (omega dt)^2) every step."""
    omega = 2.0 * math.pi * 60.0
    dt = 1e-3
    n = int(2000 * 2.0 * math.pi / omega / dt)
    e0 = 0.5 * omega * omega
    sym = _oscillate(omega, dt, n, True) / e0
    assert 1.0 - omega * dt < sym.min() and sym.max() < 1.0 + omega * dt
    expl = _oscillate(omega, dt, 100, False) / e0
    assert expl[-1] == pytest.approx((1.0 + (omega * dt) ** 2) ** 100, rel=1e-9)


def test_positions_advance_with_the_new_velocity() -> None:
    """Every mechanical pair moves by (v + a dt) dt; the other states are left alone."""
    rng = np.random.default_rng(3)
    x = rng.standard_normal(X.N)
    acc = rng.standard_normal(A.N)
    dt = 1e-3
    x_new = np.full(X.N, np.nan)
    semi_implicit_euler(x, acc, dt, x_new)
    pairs = [(X.POS_X, X.VEL_X, A.VEL_X), (X.POS_Y, X.VEL_Y, A.VEL_Y), (X.PSI, X.YAW_RATE, A.YAW),
             (X.HEAVE, X.HEAVE_RATE, A.HEAVE), (X.ROLL, X.ROLL_RATE, A.ROLL),
             (X.PITCH, X.PITCH_RATE, A.PITCH)]
    pairs += [(X.DELTA + i, X.DELTA_RATE + i, A.STEER + i) for i in range(3)]
    pairs += [(X.ZU + i, X.ZU_RATE + i, A.ZU + i) for i in range(3)]
    for pos, vel, a in pairs:
        v_new = x[vel] + acc[a] * dt
        assert x_new[vel] == v_new
        assert x_new[pos] == x[pos] + v_new * dt
    for i in range(3):
        assert x_new[X.OMEGA + i] == x[X.OMEGA + i] + acc[A.OMEGA + i] * dt
    touched = {p for p, _, _ in pairs} | {v for _, v, _ in pairs} | {X.OMEGA + i for i in range(3)}
    untouched = [j for j in range(X.N) if j not in touched]
    assert np.isnan(x_new[untouched]).all()  # first-order states: the model's own business
