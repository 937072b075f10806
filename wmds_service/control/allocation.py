"""Wheel loads and force distribution with equal friction utilisation (paper §3.2, Fig. 5).

Wheel loads: the three-point support is statically determinate, so Newton's law at CG height
h gives them exactly: sum Fz = m g, sum Fz x_i = -m h ax, sum Fz y_i = -m h ay.

Distribution: the planar force (Fx, Fy) and yaw moment Mz must be produced by three wheel force
vectors F_i (6 unknowns, 3 equations). Every weighted minimum-norm solution
``F_i = c_i A_i^T lambda`` with ``sum_i c_i A_i A_i^T lambda = b`` meets the three equations
exactly. The weights are iterated, ``c_i <- Fz_i / |A_i^T lambda|`` (a Lawson-type
reweighting), which drives the utilisations ``|F_i| / Fz_i`` toward a common value, and the
iterate with the lowest maximum utilisation is kept: the min-max ("largest equal friction
reserve") distribution. The reweighting is warm-started from the previous step's weights and
then polished by Newton's method on the equal-utilisation equations (all three
``|F_i|/Fz_i`` equal, the min-max point when all wheels are active), which converges to
round-off. In the closed loop the Newton starts from the previous step's multipliers and, when
it converges, the reweighting is skipped; the weights are then set to the reweighting's fixed
point at that solution, so that a step on which the Newton fails (the demand entering a regime
without an equal point) restarts the reweighting from the present distribution rather than
from the weights of the last step that needed it, which may be seconds and another wheel's
regime old (that gave one-step force spikes of up to 1.3 kN, session 5).
When a wheel sits near the instantaneous centre of the demanded motion (large yaw
moment, little force) no such point exists, and the best reweighting iterate (lowest maximum)
is kept, with that wheel below the others. A final minimum-norm projection makes the force and
moment equations hold to round-off in every case.
If the maximum exceeds the friction limit, all forces are scaled down together.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel, kernel

FloatArray = NDArray[np.float64]
MIN_WEIGHT_RATIO = 1e-6
NEWTON_ITERATIONS = 12
FALLBACK_ITERATIONS = 4000


class DW(IntEnum):
    """Scratch layout of :func:`distribute_forces` (floats of its ``work``)."""

    B = 0  # the demand (Fx, Fy, Mz)
    WEIGHTS = 3  # reweighting weights (3)
    FZ = 6  # the wheel loads, floored (3)
    BEST = 9  # the best reweighting iterate's forces (6)
    BEST_LAM = 15  # and its multipliers (3)
    REWEIGHT = 18  # _reweight's scratch (18)
    NU = 36  # equal-utilisation multipliers (3), then the Newton's scratch (27)
    NEWTON = 39
    FINISH = 66  # constraint projection (15)
    N = 81


DISTRIBUTE_WORK = DW.N  # scratch floats of distribute_forces


@inline_kernel
def wheel_loads(
    ax: float, ay: float, m: float, g: float, h: float, load_inv: FloatArray, out: FloatArray
) -> None:
    """Newton wheel loads [N] for CG acceleration (ax, ay) [m/s², platform frame]."""
    b0 = m * g
    b1 = -m * h * ax
    b2 = -m * h * ay
    for i in range(3):
        out[i] = load_inv[3 * i] * b0 + load_inv[3 * i + 1] * b1 + load_inv[3 * i + 2] * b2


@kernel
def _solve3(a: FloatArray, b: FloatArray, out: FloatArray) -> None:
    """Solve the 3x3 system a @ out = b (a row-major, 9 entries) by Cramer's rule."""
    det = (a[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (a[3] * a[8] - a[5] * a[6])
           + a[2] * (a[3] * a[7] - a[4] * a[6]))
    d0 = (b[0] * (a[4] * a[8] - a[5] * a[7]) - a[1] * (b[1] * a[8] - a[5] * b[2])
          + a[2] * (b[1] * a[7] - a[4] * b[2]))
    d1 = (a[0] * (b[1] * a[8] - a[5] * b[2]) - b[0] * (a[3] * a[8] - a[5] * a[6])
          + a[2] * (a[3] * b[2] - b[1] * a[6]))
    d2 = (a[0] * (a[4] * b[2] - b[1] * a[7]) - a[1] * (a[3] * b[2] - b[1] * a[6])
          + b[0] * (a[3] * a[7] - a[4] * a[6]))
    out[0] = d0 / det
    out[1] = d1 / det
    out[2] = d2 / det


@kernel
def _constraint_residual(b: FloatArray, wx: FloatArray, wy: FloatArray, f: FloatArray,
                         out: FloatArray) -> None:
    """out = b - sum_i A_i F_i (force x, force y, moment)."""
    out[0] = b[0]
    out[1] = b[1]
    out[2] = b[2]
    for i in range(3):
        out[0] -= f[2 * i]
        out[1] -= f[2 * i + 1]
        out[2] -= wx[i] * f[2 * i + 1] - wy[i] * f[2 * i]


@kernel
def _project_constraints(b: FloatArray, wx: FloatArray, wy: FloatArray, f: FloatArray,
                         work: FloatArray) -> None:
    """Minimum-norm correction F += A^T (A A^T)^-1 (b - A F): the equations then hold to
    round-off whatever the conditioning of the weighted solve was."""
    res = work[0:3]
    _constraint_residual(b, wx, wy, f, res)
    g = work[3:12]
    g[:] = 0.0
    for i in range(3):
        g[0] += 1.0
        g[2] += -wy[i]
        g[4] += 1.0
        g[5] += wx[i]
        g[8] += wx[i] * wx[i] + wy[i] * wy[i]
    g[6] = g[2]
    g[7] = g[5]
    lam = work[12:15]
    _solve3(g, res, lam)
    for i in range(3):
        f[2 * i] += lam[0] - wy[i] * lam[2]
        f[2 * i + 1] += lam[1] + wx[i] * lam[2]


@kernel
def _equal_utilisation_newton(
    b: FloatArray, fz: FloatArray, wx: FloatArray, wy: FloatArray, lam0: FloatArray,
    f_out: FloatArray, work: FloatArray,
) -> bool:
    """Solve |nu| sum_i Fz_i A_i w_i/|w_i| = b (w_i = A_i^T nu) by Newton from ``lam0``'s
    direction; on success write F_i = |nu| Fz_i w_i/|w_i| into f_out and return True."""
    nu = work[0:3]
    # initial scale: the common utilisation of the reweighting iterate
    util0 = 0.0
    for i in range(3):
        util0 += math.hypot(f_out[2 * i], f_out[2 * i + 1]) / fz[i] / 3.0
    nl = math.sqrt(lam0[0] ** 2 + lam0[1] ** 2 + lam0[2] ** 2)
    if nl <= 0.0 or util0 <= 0.0:
        return False
    for j in range(3):
        nu[j] = lam0[j] / nl * util0
    return _newton_nu(b, fz, wx, wy, nu, f_out, work[3:30])


@kernel
def _newton_nu(
    b: FloatArray, fz: FloatArray, wx: FloatArray, wy: FloatArray, nu: FloatArray,
    f_out: FloatArray, work: FloatArray,
) -> bool:
    """Newton iteration on ``nu`` (updated in place) for the equal-utilisation equations;
    on success write the forces into f_out and return True."""
    h = work[0:3]
    jac = work[3:12]
    step = work[12:15]
    bnorm = math.sqrt(b[0] ** 2 + b[1] ** 2 + b[2] ** 2)
    g = work[15:18]
    dg = work[18:27]
    for _ in range(NEWTON_ITERATIONS):
        mu = math.sqrt(nu[0] ** 2 + nu[1] ** 2 + nu[2] ** 2)
        for j in range(3):
            g[j] = 0.0
        for j in range(9):
            dg[j] = 0.0
        for i in range(3):
            a0 = nu[0] - wy[i] * nu[2]
            a1 = nu[1] + wx[i] * nu[2]
            n = math.sqrt(a0 * a0 + a1 * a1)
            if n < 1e-14 * mu:
                return False
            u0 = a0 / n
            u1 = a1 / n
            g[0] += fz[i] * u0
            g[1] += fz[i] * u1
            g[2] += fz[i] * (wx[i] * u1 - wy[i] * u0)
        for j in range(3):
            h[j] = b[j] - mu * g[j]
        if math.sqrt(h[0] ** 2 + h[1] ** 2 + h[2] ** 2) <= 1e-12 * bnorm:
            for i in range(3):
                a0 = nu[0] - wy[i] * nu[2]
                a1 = nu[1] + wx[i] * nu[2]
                n = math.sqrt(a0 * a0 + a1 * a1)
                f_out[2 * i] = mu * fz[i] * a0 / n
                f_out[2 * i + 1] = mu * fz[i] * a1 / n
            return True
        for i in range(3):  # Jacobian only when another step is needed
            a0 = nu[0] - wy[i] * nu[2]
            a1 = nu[1] + wx[i] * nu[2]
            n = math.sqrt(a0 * a0 + a1 * a1)
            u0 = a0 / n
            u1 = a1 / n
            # d(u)/d(w) = (I - u u^T)/n ; d(w)/d(nu) = A_i^T ; then A_i (...) A_i^T
            p00 = (1.0 - u0 * u0) / n
            p01 = -u0 * u1 / n
            p11 = (1.0 - u1 * u1) / n
            # rows of A_i: (1, 0), (0, 1), (-y, x); columns of A_i^T the same
            r = (-wy[i], wx[i])
            m00 = p00
            m01 = p01
            m02 = p00 * r[0] + p01 * r[1]
            m11 = p11
            m12 = p01 * r[0] + p11 * r[1]
            m22 = r[0] * (p00 * r[0] + p01 * r[1]) + r[1] * (p01 * r[0] + p11 * r[1])
            dg[0] += fz[i] * m00
            dg[1] += fz[i] * m01
            dg[2] += fz[i] * m02
            dg[4] += fz[i] * m11
            dg[5] += fz[i] * m12
            dg[8] += fz[i] * m22
        dg[3] = dg[1]
        dg[6] = dg[2]
        dg[7] = dg[5]
        # J = g nu^T/mu + mu dg
        for r_ in range(3):
            for c_ in range(3):
                jac[3 * r_ + c_] = g[r_] * nu[c_] / mu + mu * dg[3 * r_ + c_]
        _solve3(jac, h, step)
        if not (math.isfinite(step[0]) and math.isfinite(step[1]) and math.isfinite(step[2])):
            return False
        for j in range(3):
            nu[j] += step[j]
    return False


@kernel
def _reweight(
    b: FloatArray, fzs: FloatArray, wx: FloatArray, wy: FloatArray, c: FloatArray,
    iterations: int, util: float, best: FloatArray, best_lam: FloatArray, work: FloatArray,
    middle_norm: bool = False,
) -> float:
    """Lawson-type reweighting from weights ``c`` (updated): keeps in ``best``/``best_lam``
    the iterate with the lowest max utilisation below ``util``; returns that utilisation.
    ``middle_norm``: see :func:`_normalise_weights`."""
    lam = work[0:3]
    lam[:] = 0.0
    gmat = work[3:12]
    f = work[12:18]
    for _ in range(iterations):
        for j in range(9):
            gmat[j] = 0.0
        for i in range(3):
            x = wx[i]
            y = wy[i]
            gmat[0] += c[i]
            gmat[2] += -c[i] * y
            gmat[4] += c[i]
            gmat[5] += c[i] * x
            gmat[8] += c[i] * (x * x + y * y)
        gmat[6] = gmat[2]
        gmat[7] = gmat[5]
        _solve3(gmat, b, lam)
        it_util = 0.0
        for i in range(3):
            px = lam[0] - wy[i] * lam[2]
            py = lam[1] + wx[i] * lam[2]
            f[2 * i] = c[i] * px
            f[2 * i + 1] = c[i] * py
            n = math.sqrt(px * px + py * py)
            mu = c[i] * n / fzs[i]
            if mu > it_util:
                it_util = mu
            c[i] = fzs[i] / n if n > 1e-12 else c[i] * 1e3
        if it_util < util:
            util = it_util
            for j in range(6):
                best[j] = f[j]
            for j in range(3):
                best_lam[j] = lam[j]
        _normalise_weights(c, middle_norm)
    return util


@inline_kernel
def _normalise_weights(c: FloatArray, middle_norm: bool) -> None:
    """Bound the weight ratio (keeps the 3x3 system well conditioned).

    Default: divide by the largest weight, floor at ``MIN_WEIGHT_RATIO``. ``middle_norm``
    (``mc.allocation_weight_norm`` = 1, off by default): divide by the middle weight and clamp
    to [MIN_WEIGHT_RATIO, 1/MIN_WEIGHT_RATIO]. Where no equal-utilisation point exists the
    low wheel's weight grows without bound against the other two (Lawson: the inactive
    point's weight in the residual goes to zero); divided by the largest, both active wheels'
    weights reach the floor and are then equal, so their ratio, which sets how the force is
    shared between them, is lost and the iteration sits on a fixed point above the min-max
    (session 5, benchmarks/results/alloc_fix.md). Divided by the middle one, the active
    wheels keep their ratio and only the low wheel's weight is capped."""
    if middle_norm:
        cmid = c[0] + c[1] + c[2] - max(c[0], max(c[1], c[2])) - min(c[0], min(c[1], c[2]))
        for i in range(3):
            c[i] = min(max(c[i] / cmid, MIN_WEIGHT_RATIO), 1.0 / MIN_WEIGHT_RATIO)
    else:
        cmax = max(c[0], max(c[1], c[2]))
        for i in range(3):
            c[i] = max(c[i] / cmax, MIN_WEIGHT_RATIO)


@kernel
def _fixed_point_weights(fzs: FloatArray, wx: FloatArray, wy: FloatArray, nu: FloatArray,
                         weights: FloatArray, middle_norm: bool = False) -> None:
    """The reweighting's weights at the equal-utilisation point ``nu`` (its fixed point,
    c_i = Fz_i / |A_i^T nu|, scaled as :func:`_reweight` keeps them), so that a step on which
    the warm Newton fails restarts the reweighting from the present distribution, not from
    the weights of the last step that needed it."""
    for i in range(3):
        a0 = nu[0] - wy[i] * nu[2]
        a1 = nu[1] + wx[i] * nu[2]
        weights[i] = fzs[i] / max(math.sqrt(a0 * a0 + a1 * a1), 1e-300)
    _normalise_weights(weights, middle_norm)


@kernel
def _finish(b: FloatArray, fzs: FloatArray, wx: FloatArray, wy: FloatArray, f_out: FloatArray,
            mu_limit: float, work: FloatArray) -> float:
    """Exact constraint projection, then the friction cap; returns the max utilisation."""
    _project_constraints(b, wx, wy, f_out, work)
    util = 0.0
    for i in range(3):
        u = math.hypot(f_out[2 * i], f_out[2 * i + 1]) / fzs[i]
        if u > util:
            util = u
    if util > mu_limit:
        s = mu_limit / util
        for j in range(6):
            f_out[j] *= s
    return util


@kernel
def distribute_forces(
    fx: float, fy: float, mz: float, fz: FloatArray, wx: FloatArray, wy: FloatArray,
    iterations: int, mu_limit: float, f_out: FloatArray, weights: FloatArray,
    work: FloatArray, nu_io: FloatArray | None = None, weight_norm: int = 0,
) -> float:
    """Distribute (fx, fy) [N] and mz [N m] over three wheels at (wx, wy) [m].

    Parameters
    ----------
    fz : (3,) wheel loads [N] (weights of the friction utilisation)
    f_out : (6,) receives (Fx_0, Fy_0, Fx_1, Fy_1, Fx_2, Fy_2) [N], platform frame
    weights : (3,) reweighting state, read as the warm start and updated (all <= 0: cold);
        after a converged Newton the fixed point of the reweighting at its solution
    work : (DISTRIBUTE_WORK,) scratch
    nu_io : (3,) optional, the previous step's equal-utilisation multipliers (zeros: none):
        Newton starts from them and the reweighting is skipped when it converges
    weight_norm : 0 (default) the reweighting weights divided by the largest, 1 by the middle
        one (``mc.allocation_weight_norm``, off by default; see :func:`_normalise_weights`)
    Returns the demanded utilisation max_i |F_i|/Fz_i before the friction-limit cap.
    """
    middle_norm = weight_norm == 1
    b = work[DW.B:DW.B + 3]
    b[0] = fx
    b[1] = fy
    b[2] = mz
    c = work[DW.WEIGHTS:DW.WEIGHTS + 3]
    fzs = work[DW.FZ:DW.FZ + 3]
    fz_floor = 1e-3 * (abs(fz[0]) + abs(fz[1]) + abs(fz[2])) + 1e-9
    warm = weights[0] > 0.0 and weights[1] > 0.0 and weights[2] > 0.0
    for i in range(3):
        fzs[i] = fz[i] if fz[i] > fz_floor else fz_floor
        c[i] = weights[i] if warm else fzs[i]
    if abs(fx) + abs(fy) + abs(mz) < 1e-12:
        for j in range(6):
            f_out[j] = 0.0
        return 0.0
    if nu_io is not None and abs(nu_io[0]) + abs(nu_io[1]) + abs(nu_io[2]) > 0.0:
        # the closed loop: the demand moved little since the last step
        nu = work[DW.NU:DW.NU + 3]
        for j in range(3):
            nu[j] = nu_io[j]
        if _newton_nu(b, fzs, wx, wy, nu, f_out, work[DW.NEWTON:DW.FINISH]):
            for j in range(3):
                nu_io[j] = nu[j]
            _fixed_point_weights(fzs, wx, wy, nu, weights, middle_norm)
            return _finish(b, fzs, wx, wy, f_out, mu_limit, work[DW.FINISH:DW.N])
    best = work[DW.BEST:DW.BEST + 6]
    best_lam = work[DW.BEST_LAM:DW.BEST_LAM + 3]
    best_lam[:] = 0.0
    util = _reweight(b, fzs, wx, wy, c, iterations + 1, np.inf, best, best_lam,
                     work[DW.REWEIGHT:DW.NU], middle_norm)
    for i in range(3):
        weights[i] = c[i]
    # Newton polish of the equal-utilisation point (KKT point of the min-max with all three
    # wheels active): F_i = mu Fz_i w_i/|w_i|, w_i = A_i^T nu, mu = |nu|, constraints = b.
    # Converges quadratically from the reweighting iterate; kept only if it converges.
    for j in range(6):
        f_out[j] = best[j]
    if _equal_utilisation_newton(b, fzs, wx, wy, best_lam, f_out, work[DW.NU:DW.FINISH]):
        if nu_io is not None:
            for j in range(3):
                nu_io[j] = work[DW.NU + j]
        return _finish(b, fzs, wx, wy, f_out, mu_limit, work[DW.FINISH:DW.N])
    else:
        if nu_io is not None:
            nu_io[:] = 0.0
        # no equal point: a wheel stays below the others; the min-max iterate converges
        # only linearly there. A cold call continues the reweighting to convergence; a warm
        # one (the closed loop) keeps tracking it over the next steps instead.
        more = iterations + 1 if warm else FALLBACK_ITERATIONS
        util = _reweight(b, fzs, wx, wy, c, more, util, best, best_lam,
                         work[DW.REWEIGHT:DW.NU], middle_norm)
        for i in range(3):
            weights[i] = c[i]
        for j in range(6):
            f_out[j] = best[j]
    _project_constraints(b, wx, wy, f_out, work[DW.FINISH:DW.N])
    if util > mu_limit:
        s = mu_limit / util
        for j in range(6):
            f_out[j] *= s
    return util
