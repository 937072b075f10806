"""Wheel loads (Newton, 3-point support at CG height) and the equal-utilisation force
distribution (paper §3.2, SPEC §4.2).

References are independent: numpy solves of the support equations, scipy SLSQP for the
min-max distribution.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import minimize

from plant.params import PlantParams
from wmds_service.control.allocation import DISTRIBUTE_WORK, distribute_forces, wheel_loads
from wmds_service.control.params import (
    SETUPS,
    ControlParams,
    build_control_vector,
)

# independent geometry and mass (paper Table 2)
G = 9.80665
MASS_KG = 1200.0
IZZ_KG_M2 = 945.0 + 3 * 1.09  # platform + steer units: the moment the allocation produces
CG_HEIGHT_M = 0.48
R_C = 2.54 / math.sqrt(3.0)
WX = np.array([R_C, -0.5 * R_C, -0.5 * R_C])
WY = np.array([0.0, 0.5 * math.sqrt(3.0) * R_C, -0.5 * math.sqrt(3.0) * R_C])
NO_CAP = 10.0  # friction-limit argument that never scales the distribution down

# --------------------------------------------------------------------------- helpers
def _newton_loads_numpy(ax: float, ay: float) -> np.ndarray:
    a = np.vstack([np.ones(3), WX, WY])
    b = np.array([MASS_KG * G, -MASS_KG * CG_HEIGHT_M * ax, -MASS_KG * CG_HEIGHT_M * ay])
    return np.linalg.solve(a, b)


def _kernel_loads(ax: float, ay: float) -> np.ndarray:
    a = np.vstack([np.ones(3), WX, WY])
    out = np.empty(3)
    wheel_loads(ax, ay, MASS_KG, G, CG_HEIGHT_M, np.linalg.inv(a).ravel(), out)
    return out


def _allocate(
    fx: float, fy: float, mz: float, fz: np.ndarray, iterations: int = 30, mu: float = NO_CAP
) -> tuple[float, np.ndarray]:
    f = np.empty(6)
    weights = np.zeros(3)  # reweighting state: cold start
    util = distribute_forces(fx, fy, mz, np.asarray(fz, dtype=np.float64), WX, WY,
                             iterations, mu, f, weights, np.empty(DISTRIBUTE_WORK))
    return float(util), f.reshape(3, 2)


def _residual(f: np.ndarray, fx: float, fy: float, mz: float) -> np.ndarray:
    return np.array([
        f[:, 0].sum() - fx, f[:, 1].sum() - fy, np.sum(WX * f[:, 1] - WY * f[:, 0]) - mz])


def _utilisation(f: np.ndarray, fz: np.ndarray) -> np.ndarray:
    return np.hypot(f[:, 0], f[:, 1]) / fz


def _minmax_slsqp(fx: float, fy: float, mz: float, fz: np.ndarray) -> float:
    """min t s.t. the three equations and |F_i| <= t Fz_i (smooth: squared), from the
    minimum-norm solution: an independent solution of the min-max distribution."""
    a = np.zeros((3, 6))
    for i in range(3):
        a[0, 2 * i] = 1.0
        a[1, 2 * i + 1] = 1.0
        a[2, 2 * i] = -WY[i]
        a[2, 2 * i + 1] = WX[i]
    b = np.array([fx, fy, mz])
    f0 = np.linalg.pinv(a) @ b
    t0 = float(_utilisation(f0.reshape(3, 2), fz).max())
    scale = t0 if t0 > 0 else 1.0

    def util_margin(z: np.ndarray) -> np.ndarray:
        f = z[:6].reshape(3, 2)
        return (z[6] * fz / scale) ** 2 - (f[:, 0] ** 2 + f[:, 1] ** 2) / scale**2

    res = minimize(
        lambda z: z[6], np.r_[f0, t0], method="SLSQP",
        constraints=[{"type": "eq", "fun": lambda z: (a @ z[:6] - b) / scale},
                     {"type": "ineq", "fun": util_margin}],
        options={"ftol": 1e-15, "maxiter": 1000},
    )  # fmt: skip
    assert np.abs(a @ res.x[:6] - b).max() < 1e-6 * max(1.0, np.abs(b).max())
    return float(max(res.x[6], _utilisation(res.x[:6].reshape(3, 2), fz).max()))


def _random_demands(n: int, seed: int, yaw_ratio: tuple[float, float]) -> list[tuple]:
    """(ax, ay, fx, fy, mz, Newton loads): CG accelerations up to 6 m/s^2 and a yaw moment
    of |mz| = ratio * |F| * R_c (ratio drawn from ``yaw_ratio``)."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        ax, ay = rng.uniform(-6.0, 6.0, 2)
        fx, fy = MASS_KG * ax, MASS_KG * ay
        ratio = rng.uniform(*yaw_ratio)
        mz = ratio * math.hypot(fx, fy) * R_C * rng.choice([-1.0, 1.0])
        out.append((ax, ay, fx, fy, mz, _newton_loads_numpy(ax, ay)))
    return out


# --------------------------------------------------------------------------- wheel loads
def test_wheel_loads_match_numpy_support_solve() -> None:
    rng = np.random.default_rng(0)
    worst = 0.0
    for ax, ay in [(0.0, 0.0), (4.0, 0.0), (0.0, -6.0), *rng.uniform(-8, 8, (200, 2))]:
        mine = _kernel_loads(ax, ay)
        ref = _newton_loads_numpy(ax, ay)
        worst = max(worst, float(np.abs(mine - ref).max()))
        np.testing.assert_allclose(mine, ref, rtol=1e-12, atol=1e-9)
    print(f"wheel_loads vs numpy: max |diff| {worst:.2e} N")
    np.testing.assert_allclose(_kernel_loads(0.0, 0.0), MASS_KG * G / 3.0, rtol=1e-14)
    # braking (ax < 0) loads the front wheel 0
    assert _kernel_loads(-4.0, 0.0)[0] > MASS_KG * G / 3.0 + 500.0


def test_wheel_loads_from_control_vector_match(plant: PlantParams, control: ControlParams) -> None:
    """The controller's own load matrix (C.LOAD_INV) solves the same equations."""
    from wmds_service.control.layout import C

    c = build_control_vector(control, plant, SETUPS["dynCLC"], full_scale=False)
    np.testing.assert_allclose(c[C.WHEEL_X:C.WHEEL_X + 3], WX, atol=1e-12)
    np.testing.assert_allclose(c[C.WHEEL_Y:C.WHEEL_Y + 3], WY, atol=1e-12)
    out = np.empty(3)
    wheel_loads(2.5, -3.0, c[C.MASS], c[C.G], c[C.H_CG], c[C.LOAD_INV:C.LOAD_INV + 9], out)
    np.testing.assert_allclose(out, _newton_loads_numpy(2.5, -3.0), rtol=1e-12)


# --------------------------------------------------------------------------- allocation
@pytest.mark.parametrize(("n", "seed", "yaw_ratio", "label"), [
    (2000, 1, (0.0, 0.1), "|mz| <= 0.1 |F| R"), (1000, 2, (0.1, 1.5), "yaw-dominated")])
def test_allocation_residual(n: int, seed: int, yaw_ratio: tuple[float, float],
                             label: str) -> None:
    worst = 0.0
    for _, _, fx, fy, mz, fz in _random_demands(n, seed=seed, yaw_ratio=yaw_ratio):
        _, f = _allocate(fx, fy, mz, fz)
        worst = max(worst, float(np.abs(_residual(f, fx, fy, mz)).max()))
    print(f"allocation residual, {label}: max {worst:.2e} N (N m)")
    assert worst < 1e-9


def test_allocation_equal_utilisation_translation_and_small_yaw() -> None:
    worst = 0.0
    for _, _, fx, fy, mz, fz in (*_random_demands(500, seed=3, yaw_ratio=(0.0, 0.0)),
                                 *_random_demands(500, seed=4, yaw_ratio=(0.0, 0.005))):
        util, f = _allocate(fx, fy, mz, fz)
        u = _utilisation(f, fz)
        worst = max(worst, float(np.ptp(u) / u.max()))
        assert util == pytest.approx(u.max(), rel=1e-12)
    print(f"equal utilisation (|mz| <= 0.005 |F| R): max spread {worst:.2e}")
    assert worst < 1e-6


def test_allocation_equal_utilisation_moderate_yaw(control: ControlParams) -> None:
    """|mz| = 1-5 % of |F| R_c: wherever equal utilisation is reachable, it is reached."""
    iterations = control.mc.allocation_iterations
    spread = 0.0
    for _, _, fx, fy, mz, fz in _random_demands(500, seed=5, yaw_ratio=(0.01, 0.05)):
        _, f_conv = _allocate(fx, fy, mz, fz, iterations=1000)
        u_conv = _utilisation(f_conv, fz)
        if np.ptp(u_conv) / u_conv.max() > 1e-9:
            continue  # equal utilisation is not the min-max for this demand
        _, f = _allocate(fx, fy, mz, fz, iterations=iterations)
        u = _utilisation(f, fz)
        spread = max(spread, float(np.ptp(u) / u.max()))
    print(f"equal utilisation (|mz| = 1-5 % |F| R, {iterations} iterations): spread {spread:.2e}")
    assert spread < 1e-6


def test_allocation_warm_start_matches_cold_start() -> None:
    """The closed loop warm-starts the reweighting from the previous step: same answer."""
    worst = 0.0
    demands = _random_demands(200, seed=7, yaw_ratio=(0.0, 0.05))
    weights = np.zeros(3)
    for _, _, fx, fy, mz, fz in demands:
        f_warm = np.empty(6)
        distribute_forces(fx, fy, mz, fz, WX, WY, 30, NO_CAP, f_warm, weights,
                          np.empty(DISTRIBUTE_WORK))
        _, f_cold = _allocate(fx, fy, mz, fz)
        worst = max(worst, float(np.abs(f_warm.reshape(3, 2) - f_cold).max()))
    print(f"allocation warm vs cold start: max |dF| {worst:.2e} N")
    assert worst < 1e-6


def test_allocation_minmax_matches_slsqp_where_equal_is_not_optimal() -> None:
    fz = np.array([3923.0, 3811.0, 4035.0])
    fx, fy, mz = 0.0, 588.0, -616.0
    util, f = _allocate(fx, fy, mz, fz)
    u = _utilisation(f, fz)
    ref = _minmax_slsqp(fx, fy, mz, fz)
    print(f"min-max: allocation {util:.10f}, SLSQP {ref:.10f} (rel {util / ref - 1:+.2e}); "
          f"utilisations {u}")
    assert np.abs(_residual(f, fx, fy, mz)).max() < 1e-6
    # wheel 0 sits near the instantaneous centre: it stays below the others
    assert u[0] < 0.5 * u.max()
    assert util == pytest.approx(ref, rel=1e-6)


def test_allocation_minmax_not_above_slsqp_on_random_demands() -> None:
    worst = 0.0
    for _, _, fx, fy, mz, fz in _random_demands(60, seed=6, yaw_ratio=(0.1, 0.4)):
        util, _ = _allocate(fx, fy, mz, fz)
        worst = max(worst, util / _minmax_slsqp(fx, fy, mz, fz) - 1.0)
    print(f"min-max vs SLSQP on random yaw-dominated demands: worst excess {worst:.2e}")
    assert worst < 1e-6


def test_allocation_friction_cap_scales_all_wheels() -> None:
    fz = _newton_loads_numpy(0.0, 5.0)
    util, f = _allocate(0.0, MASS_KG * 5.0, 0.0, fz, mu=0.3)
    assert util == pytest.approx(5.0 / G, rel=1e-9)  # demanded, before the cap
    np.testing.assert_allclose(_utilisation(f, fz), 0.3, rtol=1e-9)
    zero_util, zero_f = _allocate(0.0, 0.0, 0.0, fz)
    assert zero_util == 0.0 and np.all(zero_f == 0.0)


def _swept_demands(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A smooth demand path: a 600 N force turning once while the yaw moment swings three
    times between +-0.6 |F| R_c. It crosses into and out of the demands without an equal
    point (a wheel near the instantaneous centre) six times, each wheel in turn."""
    t = np.linspace(0.0, 1.0, n)
    fx = 600.0 * np.cos(2.0 * math.pi * t)
    fy = 600.0 * np.sin(2.0 * math.pi * t)
    mz = 0.6 * 600.0 * R_C * np.cos(6.0 * math.pi * t)
    return fx, fy, mz


def test_allocation_closed_loop_follows_converged_distribution_across_regimes() -> None:
    """The closed loop's state (weights and Newton multipliers carried from step to step) on
    a smooth demand: where the warm Newton fails (entering a no-equal-point regime), the
    reweighting restarts from weights of the present distribution, so the forces stay at the
    converged min-max distribution of each step (a cold call run to convergence) and change
    smoothly. Weights left from the last step that needed the reweighting (hundreds of steps
    and another wheel's regime ago) put them 76 N off for one step on this path."""
    fx, fy, mz = _swept_demands(4000)
    weights = np.zeros(3)
    nu = np.zeros(3)
    work = np.empty(DISTRIBUTE_WORK)
    f = np.empty(6)
    f_prev = np.empty(6)
    ref_prev = np.empty(6)
    worst_dev = worst_step = worst_step_ref = worst_fixed_point = 0.0
    failures = 0
    for k in range(len(fx)):
        fz = _newton_loads_numpy(fx[k] / MASS_KG, fy[k] / MASS_KG)
        warm = bool(np.any(nu != 0.0))
        distribute_forces(fx[k], fy[k], mz[k], fz, WX, WY, 3, NO_CAP, f, weights, work, nu)
        newton_ok = bool(np.any(nu != 0.0))
        failures += warm and not newton_ok
        if warm and newton_ok:
            # the weights are the reweighting's fixed point at the present distribution:
            # F_i = s c_i A_i^T nu with one scale s for all wheels
            g = np.column_stack([nu[0] - WY * nu[2], nu[1] + WX * nu[2]]) * weights[:, None]
            s = np.sum(f.reshape(3, 2) * g) / np.sum(g * g)
            worst_fixed_point = max(worst_fixed_point,
                                    float(np.abs(f.reshape(3, 2) - s * g).max()))
        _, f_ref = _allocate(fx[k], fy[k], mz[k], fz)
        worst_dev = max(worst_dev, float(np.abs(f.reshape(3, 2) - f_ref).max()))
        if k > 0:
            worst_step = max(worst_step, float(np.abs(f - f_prev).max()))
            worst_step_ref = max(worst_step_ref, float(np.abs(f_ref.ravel() - ref_prev).max()))
        f_prev[:] = f
        ref_prev[:] = f_ref.ravel()
    print(f"closed-loop allocation on the swept path: {failures} warm-Newton failures, max "
          f"|F - converged| {worst_dev:.2f} N, largest one-step change {worst_step:.2f} N "
          f"(converged {worst_step_ref:.2f} N), weights off the fixed point by "
          f"{worst_fixed_point:.1e} N")
    assert failures >= 4  # the path does exercise the restart (6 regime entries)
    assert worst_fixed_point < 1e-9 * 600.0
    # the warm reweighting tracks the min-max iterate over a few steps after each entry
    # (it converges only linearly there): within 2 % of the demanded force
    assert worst_dev < 0.02 * 600.0
    assert worst_step < 0.02 * 600.0


def _closed_loop_excess(weight_norm: int, n: int = 4000, every: int = 4) -> tuple[float, int]:
    """The closed loop's state on the swept path with ``weight_norm``: the largest relative
    excess of its max utilisation over the SLSQP min-max on the steps without an equal point
    (the warm fallback; every ``every``-th of them), and how many such steps were compared."""
    fx, fy, mz = _swept_demands(n)
    weights = np.zeros(3)
    nu = np.zeros(3)
    work = np.empty(DISTRIBUTE_WORK)
    f = np.empty(6)
    worst = 0.0
    fallback = compared = 0
    for k in range(n):
        fz = _newton_loads_numpy(fx[k] / MASS_KG, fy[k] / MASS_KG)
        distribute_forces(fx[k], fy[k], mz[k], fz, WX, WY, 3, NO_CAP, f, weights, work, nu,
                          weight_norm)
        if np.all(nu == 0.0):  # no equal point: the reweighting's iterate was kept
            fallback += 1
            if fallback % every == 0:
                t = _minmax_slsqp(fx[k], fy[k], mz[k], fz)
                worst = max(worst, float(_utilisation(f.reshape(3, 2), fz).max()) / t - 1.0)
                compared += 1
    return worst, compared


def test_allocation_middle_weight_norm_tracks_the_min_max_without_equal_point() -> None:
    """Session 5 diagnosis: where no equal point exists the low wheel's weight grows without
    bound; divided by the largest (the default) both active wheels' weights end at the
    MIN_WEIGHT_RATIO floor, equal, and the warm reweighting sits on that fixed point above
    the min-max. ``weight_norm=1`` (divided by the middle weight) keeps their ratio: the
    closed loop then stays on the min-max (SLSQP) on those steps."""
    worst_default, compared = _closed_loop_excess(0)
    worst_middle, compared_middle = _closed_loop_excess(1)
    print(f"swept path, steps without equal point: excess over SLSQP default "
          f"{100 * worst_default:.2f} %, middle-weight norm {100 * worst_middle:.4f} % "
          f"({compared}, {compared_middle} steps)")
    assert compared >= 50 and compared_middle >= 50
    assert worst_middle < 1e-4
    assert worst_default > 0.01  # the defect the switch removes (it is off by default)


def test_allocation_weight_norm_off_by_default_and_checked() -> None:
    from plant.params import ParameterError
    from wmds_service.control.layout import C
    from wmds_service.control.params import load_control_params

    control = load_control_params()
    assert control.mc.allocation_weight_norm == 0
    c = build_control_vector(control, PlantParams(), SETUPS["dynCLC"], full_scale=False)
    assert c[C.ALLOC_WNORM] == 0.0
    on = load_control_params(overrides={"mc.allocation_weight_norm": 1})
    c_on = build_control_vector(on, PlantParams(), SETUPS["dynCLC"], full_scale=False)
    assert c_on[C.ALLOC_WNORM] == 1.0
    with pytest.raises(ParameterError, match="mc.allocation_weight_norm"):
        load_control_params(overrides={"mc.allocation_weight_norm": 2})
