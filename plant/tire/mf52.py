"""Magic Formula 5.2 / PAC2002 steady-state tire kernels.

Equations: Pacejka, *Tire and Vehicle Dynamics*, 2nd ed. (2006), section 4.3.2 and Appendix 3
(numbers ``(4.E..)``), in the MF 5.2 form of the MF-Tyre 5.2 / ADAMS PAC2002 manual, with the
conventions of MFeval 4.0 (M. Furlan) run with ``useMode = 111``:

* axes ISO-W (TYDEX W) at the contact patch; ``kappa = -Vsx/|Vx|`` (positive kappa: driving,
  positive Fx); positive ``alpha`` gives negative Fy; ``alpha* = alpha`` and ``gamma* = gamma``
  (no tan/sin substitution); combined slip on; no turn slip; MF 5.2 has no pressure terms;
* limit checks on: inputs saturated to the file's FZMIN/FZMAX, KPUMIN/KPUMAX, ALPMIN/ALPMAX,
  CAMMIN/CAMMAX, curvature factors Ex, Ey, Exa, Eyk and Et clamped to <= 1;
* MFeval's steady-state low-speed treatment below ``VXLOW`` (``p[VXLOW] = 0`` switches it off):
  for ``|vx| <= VXLOW`` the shifts SHx, SVx, SHy, SVy, SVyk, the trail t and the residual
  moment Mzr are multiplied by the raised cosine ``1 - 0.5 (1 + cos(pi vx / VXLOW))`` (0 at
  standstill), and while ``|vx| + |tan(alpha) vx| < VXLOW`` alpha is scaled linearly toward 0.

Checked against MFeval 4.0 on every row of ``tests/data/mf52_reference.csv`` (Vx = 10 m/s,
Fz 2..9.4 kN, combined slip, camber 0 and 0.05 rad): worst deviation 5.7e-15 relative to
max(|value|, 1). MF-Tyre 6.1 / 6.2 files are evaluated by :mod:`plant.tire.mf6x`; the vectorised
evaluators and the version dispatch are in :mod:`plant.tire.evaluate`. Where the reference
does not pin MFeval's behaviour down, this module does the following (documented guesses):

* Fz below FZMIN is saturated to FZMIN (limit checks on); ``fz <= 0`` means no contact and
  returns zero forces;
* ``vx < 0``: kappa keeps its ISO-W meaning ``-Vsx/|Vx|`` and Fx is not mirrored (MFeval mirrors
  Fx0 for Vx < 0, as its kappa follows the sign of Vx); the trail changes sign with
  cos(alpha') = Vx/Vc and the residual moment with sign(Vx), as in MFeval;
* ``kappa`` itself is not reduced at low speed (MFeval reduces only the kappa it exports);
* LGAX, LGAY, LGAZ act as the MF 5.2 camber scalings (gamma_x = gamma LGAX ...); MFeval uses the
  MF 6.1 factors LKYC/LKZC there, which MF 5.2 files lack (= 1), so the two differ only for a
  file with LGA* != 1;
* the equivalent slip angles (4.E77)/(4.E78) drop MFeval's factor sign(alpha_t), sign(alpha_r)
  (Mz is even in them), which differs only at alpha_t or alpha_r exactly 0.

Every kernel is plain Python on floats and the float64 parameter vector ``p`` (layout
:mod:`plant.tire._layout`), wrapped by :func:`plant._jit.kernel`, so the same code runs compiled
(numba ``njit``) inside other kernels or, with ``WMDS_NO_JIT=1``, as plain Python.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from plant._jit import kernel
from plant.smooth import smooth_sign
from plant.tire._layout import (
    ALPMAX,
    ALPMIN,
    CAMMAX,
    CAMMIN,
    FNOMIN,
    FZMAX,
    FZMIN,
    KPUMAX,
    KPUMIN,
    LCX,
    LCY,
    LEX,
    LEY,
    LFZO,
    LGAX,
    LGAY,
    LGAZ,
    LHX,
    LHY,
    LKX,
    LKY,
    LMUX,
    LMUY,
    LMY,
    LONGVL,
    LRES,
    LS,
    LSGAL,
    LSGKP,
    LTR,
    LVX,
    LVY,
    LVYKA,
    LXAL,
    LYKA,
    PCX1,
    PCY1,
    PDX1,
    PDX2,
    PDX3,
    PDY1,
    PDY2,
    PDY3,
    PEX1,
    PEX2,
    PEX3,
    PEX4,
    PEY1,
    PEY2,
    PEY3,
    PEY4,
    PHX1,
    PHX2,
    PHY1,
    PHY2,
    PHY3,
    PKX1,
    PKX2,
    PKX3,
    PKY1,
    PKY2,
    PKY3,
    PTX1,
    PTX2,
    PTX3,
    PTY1,
    PTY2,
    PVX1,
    PVX2,
    PVY1,
    PVY2,
    PVY3,
    PVY4,
    QBZ1,
    QBZ2,
    QBZ3,
    QBZ4,
    QBZ5,
    QBZ9,
    QBZ10,
    QCZ1,
    QDZ1,
    QDZ2,
    QDZ3,
    QDZ4,
    QDZ6,
    QDZ7,
    QDZ8,
    QDZ9,
    QEZ1,
    QEZ2,
    QEZ3,
    QEZ4,
    QEZ5,
    QHZ1,
    QHZ2,
    QHZ3,
    QHZ4,
    QSY1,
    QSY2,
    QSY3,
    QSY4,
    RBX1,
    RBX2,
    RBY1,
    RBY2,
    RBY3,
    RCX1,
    RCY1,
    REX1,
    REX2,
    REY1,
    REY2,
    RHX1,
    RHY1,
    RHY2,
    RVY1,
    RVY2,
    RVY3,
    RVY4,
    RVY5,
    RVY6,
    SSZ1,
    SSZ2,
    SSZ3,
    SSZ4,
    UNLOADED_RADIUS,
    VXLOW,
)

#: Small number keeping denominators away from zero, as MFeval's epsilon (Pacejka 2006 p. 177).
EPSILON = 1e-6

#: Speed scale (m/s) of the tanh that makes the rolling resistance moment change sign smoothly
#: through vx = 0 (tanh(vx / 0.1 m/s) is 0.995 at 0.3 m/s).
ROLLING_RESISTANCE_SIGN_SPEED_M_S = 0.1


@kernel
def _clamp(x: float, low: float, high: float) -> float:
    # written with comparisons (not min/max) so NaN passes through identically in both paths
    if x < low:
        return low
    if x > high:
        return high
    return x


@kernel
def _sign(x: float) -> float:
    # MATLAB sign(): 0 at 0, as in MFeval
    if x > 0.0:
        return 1.0
    if x < 0.0:
        return -1.0
    return 0.0


@kernel
def _sign_nonzero(x: float) -> float:
    # sign() with sign(0) = 1: keeps "D + eps*sign(D)" denominators nonzero (4.E16, 4.E26)
    if x < 0.0:
        return -1.0
    return 1.0


@kernel
def _cos_atan(x: float) -> float:
    # cos(atan(x)) = 1/sqrt(1 + x^2): one sqrt instead of atan + cos
    return 1.0 / math.sqrt(1.0 + x * x)


@kernel
def _sin_2atan(x: float) -> float:
    # sin(2 atan(x)) = 2x / (1 + x^2), finite for every finite x
    if abs(x) > 1e150:
        return 2.0 / x
    return 2.0 * x / (1.0 + x * x)


@kernel
def _magic(b: float, c: float, e: float, x: float) -> float:
    # C atan(Bx - E(Bx - atan(Bx))): the argument of the sine/cosine of every MF curve (4.E9)
    bx = b * x
    return c * math.atan(bx - e * (bx - math.atan(bx)))


@kernel
def _cornering_stiffness(p: npt.NDArray[np.float64], fz: float, gamma_y: float) -> float:
    # Kya = PKY1 Fz0' sin(2 atan(Fz / (PKY2 Fz0'))) (1 - PKY3 |gamma_y|) LKY   (4.E25, MF 5.2)
    fz0p = p[LFZO] * p[FNOMIN]
    load_at_peak = p[PKY2] * fz0p
    if load_at_peak == 0.0:
        return 0.0  # PKY2 = 0 (missing): the limit sin(2 atan(inf)) = 0, in both paths
    return (
        p[PKY1]
        * fz0p
        * _sin_2atan(fz / load_at_peak)
        * (1.0 - p[PKY3] * abs(gamma_y))
        * p[LKY]
    )


@kernel
def mf52_forces(
    p: npt.NDArray[np.float64],
    fz: float,
    kappa: float,
    alpha: float,
    gamma: float,
    vx: float,
) -> tuple[float, float, float]:
    """Steady-state MF 5.2 forces and aligning moment at one operating point.

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector, shape ``(N_PARAMETERS,)``, from
        :meth:`TireParameters.as_array`.
    fz : float
        Vertical load (N); ``fz <= 0`` (no contact) gives zero forces, otherwise it is
        saturated to [FZMIN, FZMAX].
    kappa : float
        Longitudinal slip ``-Vsx/|Vx|`` (-), saturated to [KPUMIN, KPUMAX].
    alpha : float
        Slip angle (rad), saturated to [ALPMIN, ALPMAX].
    gamma : float
        Inclination (camber) angle (rad), saturated to [CAMMIN, CAMMAX].
    vx : float
        Longitudinal speed of the wheel centre (m/s); enters the low-speed reduction (below
        VXLOW), cos(alpha') of the trail and the sign of the residual moment.

    Returns
    -------
    fx, fy, mz : float
        Longitudinal force (N), lateral force (N), self-aligning moment (N m), ISO-W axes.
    """
    if fz <= 0.0:
        return 0.0, 0.0, 0.0

    # --- MFeval input processing (limit checks on) -------------------------------------------
    abs_vx = abs(vx)
    reduction = 1.0
    vxlow = p[VXLOW]
    if vxlow > 0.0:
        if abs_vx <= vxlow:
            # raised cosine from 0 at standstill to 1 at VXLOW (MFeval "reductionSmooth")
            reduction = 1.0 - 0.5 * (1.0 + math.cos(math.pi * vx / vxlow))
        speed_sum = abs_vx + abs(math.tan(alpha) * vx)
        if speed_sum < vxlow:
            alpha = alpha * speed_sum / vxlow
    fz = _clamp(fz, p[FZMIN], p[FZMAX])
    kappa = _clamp(kappa, p[KPUMIN], p[KPUMAX])
    alpha = _clamp(alpha, p[ALPMIN], p[ALPMAX])
    gamma = _clamp(gamma, p[CAMMIN], p[CAMMAX])

    # --- basic quantities ---------------------------------------------------------------------
    r0 = p[UNLOADED_RADIUS]
    fz0 = p[FNOMIN]
    fz0p = p[LFZO] * fz0  # Fz0' (4.E1)
    dfz = (fz - fz0p) / fz0p  # (4.E2)
    gamma_x = gamma * p[LGAX]  # MF 5.2 camber scalings
    gamma_y = gamma * p[LGAY]
    gamma_z = gamma * p[LGAZ]
    # cos(alpha') = Vcx / Vc' with Vcy = tan(alpha)|Vcx| and Vc' = Vc + eps   (4.E6, 4.E6a)
    tan_alpha = math.tan(alpha)
    vcy = tan_alpha * abs_vx
    cos_alpha_prime = vx / (math.sqrt(vx * vx + vcy * vcy) + EPSILON)

    # --- pure longitudinal slip, Fx0 (4.E9)-(4.E18) ------------------------------------------
    c_x = p[PCX1] * p[LCX]  # (4.E11)
    mu_x = (p[PDX1] + p[PDX2] * dfz) * (1.0 - p[PDX3] * gamma_x * gamma_x) * p[LMUX]  # (4.E13)
    d_x = mu_x * fz  # (4.E12)
    k_xk = fz * (p[PKX1] + p[PKX2] * dfz) * math.exp(p[PKX3] * dfz) * p[LKX]  # (4.E15)
    b_x = k_xk / (c_x * d_x + EPSILON * _sign_nonzero(d_x))  # (4.E16)
    s_hx = (p[PHX1] + p[PHX2] * dfz) * p[LHX] * reduction  # (4.E17)
    s_vx = fz * (p[PVX1] + p[PVX2] * dfz) * p[LVX] * p[LMUX] * reduction  # (4.E18)
    kappa_x = kappa + s_hx  # (4.E10)
    e_x = (
        (p[PEX1] + p[PEX2] * dfz + p[PEX3] * dfz * dfz) * (1.0 - p[PEX4] * _sign(kappa_x)) * p[LEX]
    )  # (4.E14)
    e_x = min(e_x, 1.0)
    fx0 = d_x * math.sin(_magic(b_x, c_x, e_x, kappa_x)) + s_vx  # (4.E9)

    # --- pure side slip, Fy0 (4.E19)-(4.E29), MF 5.2 camber terms ----------------------------
    k_ya = _cornering_stiffness(p, fz, gamma_y)  # (4.E25)
    s_hy = ((p[PHY1] + p[PHY2] * dfz) * p[LHY] + p[PHY3] * gamma_y) * reduction  # (4.E27)
    s_vy = (
        fz
        * ((p[PVY1] + p[PVY2] * dfz) * p[LVY] + (p[PVY3] + p[PVY4] * dfz) * gamma_y)
        * p[LMUY]
        * reduction
    )  # (4.E29)
    alpha_y = alpha + s_hy  # (4.E20)
    c_y = p[PCY1] * p[LCY]  # (4.E21)
    mu_y = (p[PDY1] + p[PDY2] * dfz) * (1.0 - p[PDY3] * gamma_y * gamma_y) * p[LMUY]  # (4.E23)
    d_y = mu_y * fz  # (4.E22)
    e_y = (
        (p[PEY1] + p[PEY2] * dfz) * (1.0 - (p[PEY3] + p[PEY4] * gamma_y) * _sign(alpha_y)) * p[LEY]
    )  # (4.E24)
    e_y = min(e_y, 1.0)
    b_y = k_ya / (c_y * d_y + EPSILON * _sign_nonzero(d_y))  # (4.E26)
    fy0 = d_y * math.sin(_magic(b_y, c_y, e_y, alpha_y)) + s_vy  # (4.E19)

    # --- combined slip, Fx (4.E50)-(4.E57) ---------------------------------------------------
    c_xa = p[RCX1]  # (4.E55)
    e_xa = min(p[REX1] + p[REX2] * dfz, 1.0)  # (4.E56)
    s_hxa = p[RHX1]  # (4.E57)
    b_xa = p[RBX1] * _cos_atan(p[RBX2] * kappa) * p[LXAL]  # (4.E54)
    # (4.E52); without a shift (RHX1 = 0) the normalisation is cos(0) = 1 exactly
    g_xa0 = math.cos(_magic(b_xa, c_xa, e_xa, s_hxa)) if s_hxa != 0.0 else 1.0
    g_xa = math.cos(_magic(b_xa, c_xa, e_xa, alpha + s_hxa)) / g_xa0  # (4.E51), (4.E53)
    fx = g_xa * fx0  # (4.E50)

    # --- combined slip, Fy (4.E58)-(4.E67) ---------------------------------------------------
    d_vyk = (
        mu_y
        * fz
        * (p[RVY1] + p[RVY2] * dfz + p[RVY3] * gamma_y)
        * _cos_atan(p[RVY4] * alpha)
    )  # (4.E67)
    s_vyk = 0.0  # (4.E66); a file without kappa-induced side force (RVY1..3 = 0) skips it
    if d_vyk != 0.0:
        s_vyk = d_vyk * math.sin(p[RVY5] * math.atan(p[RVY6] * kappa)) * p[LVYKA] * reduction
    s_hyk = p[RHY1] + p[RHY2] * dfz  # (4.E65)
    e_yk = min(p[REY1] + p[REY2] * dfz, 1.0)  # (4.E64)
    c_yk = p[RCY1]  # (4.E63)
    b_yk = p[RBY1] * _cos_atan(p[RBY2] * (alpha - p[RBY3])) * p[LYKA]  # (4.E62)
    g_yk0 = math.cos(_magic(b_yk, c_yk, e_yk, s_hyk)) if s_hyk != 0.0 else 1.0  # (4.E60)
    g_yk = math.cos(_magic(b_yk, c_yk, e_yk, kappa + s_hyk)) / g_yk0  # (4.E59), (4.E61)
    fy = g_yk * fy0 + s_vyk  # (4.E58)

    # --- aligning moment: trail and residual torque of pure slip (4.E31)-(4.E49) --------------
    k_ya_prime = k_ya + EPSILON * _sign_nonzero(k_ya)  # (4.E39)
    alpha_r = alpha + s_hy + s_vy / k_ya_prime  # (4.E37), (4.E38)
    alpha_t = alpha + (p[QHZ1] + p[QHZ2] * dfz + (p[QHZ3] + p[QHZ4] * dfz) * gamma_z)  # (4.E34/35)
    b_t = (
        (p[QBZ1] + p[QBZ2] * dfz + p[QBZ3] * dfz * dfz)
        * (1.0 + p[QBZ4] * gamma_z + p[QBZ5] * abs(gamma_z))
        * p[LKY]
        / p[LMUY]
    )  # (4.E40)
    c_t = p[QCZ1]  # (4.E41)
    # MF 5.2 normalises the peak trail with the unscaled FNOMIN: Fz R0/Fz0 (MFeval writes
    # R0/Fz0' and multiplies t by LFZO, which is the same)   (4.E42), (4.E43)
    d_t = (
        fz
        * (p[QDZ1] + p[QDZ2] * dfz)
        * (1.0 + p[QDZ3] * gamma_z + p[QDZ4] * gamma_z * gamma_z)
        * (r0 / fz0)
        * p[LTR]
    )
    e_t = p[QEZ1] + p[QEZ2] * dfz + p[QEZ3] * dfz * dfz  # (4.E44)
    e_t_sign = p[QEZ4] + p[QEZ5] * gamma_z
    if e_t_sign != 0.0:
        e_t = e_t * (1.0 + e_t_sign * (2.0 / math.pi) * math.atan(b_t * c_t * alpha_t))
    e_t = min(e_t, 1.0)
    b_r = p[QBZ9] * p[LKY] / p[LMUY] + p[QBZ10] * b_y * c_y  # (4.E45)
    d_r = (
        fz
        * r0
        * ((p[QDZ6] + p[QDZ7] * dfz) * p[LRES] + (p[QDZ8] + p[QDZ9] * dfz) * gamma_z)
        * p[LMUY]
        * _sign(vx)
        * math.cos(alpha)
    )  # (4.E47), Cr = 1 (4.E46)

    # --- combined slip aligning moment (4.E71)-(4.E78) ---------------------------------------
    # equivalent slip angles (4.E77), (4.E78). MFeval multiplies them by sign(alpha_t/r); the
    # trail and residual cosines are even functions, so the sign is left out (this only differs
    # from MFeval where alpha_t or alpha_r is exactly 0, and keeps Mz continuous there).
    kappa_term = (k_xk / k_ya_prime) * kappa
    kappa_term = kappa_term * kappa_term
    tan_alpha_t = tan_alpha if alpha_t == alpha else math.tan(alpha_t)
    tan_alpha_r = math.tan(alpha_r)
    alpha_t_eq = math.atan(math.sqrt(tan_alpha_t * tan_alpha_t + kappa_term))
    alpha_r_eq = math.atan(math.sqrt(tan_alpha_r * tan_alpha_r + kappa_term))
    trail = (
        d_t * math.cos(_magic(b_t, c_t, e_t, alpha_t_eq)) * cos_alpha_prime * reduction
    )  # (4.E73)
    m_zr = d_r * _cos_atan(b_r * alpha_r_eq) * reduction  # (4.E75)
    s = (
        r0 * (p[SSZ1] + p[SSZ2] * (fy / fz0) + (p[SSZ3] + p[SSZ4] * dfz) * gamma_z) * p[LS]
    )  # (4.E76)
    # MF 5.2: Fy' = Fy - SVyk, the lateral force without the kappa-induced side force. MFeval
    # 4.0 removes an SVyk whose friction coefficient lacks the camber factor (1 - PDY3 gamma_y^2)
    # (its mu_y of a zero-camber Fy0 evaluation, presumably) while gamma stays in the RVY3 term;
    # found from the reference values, which it matches only this way at camber and kappa != 0.
    s_vyk_prime = s_vyk * (p[PDY1] + p[PDY2] * dfz) * p[LMUY] / mu_y if mu_y != 0.0 else 0.0
    mz = -trail * (fy - s_vyk_prime) + m_zr + s * fx  # (4.E71), (4.E72)
    return fx, fy, mz


@kernel
def mf52_cornering_stiffness(p: npt.NDArray[np.float64], fz: float) -> float:
    """Cornering stiffness magnitude |Kya| at zero camber (N/rad), eq. (4.E25).

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector from :meth:`TireParameters.as_array`.
    fz : float
        Vertical load (N), saturated to [FZMIN, FZMAX] as in :func:`mf52_forces`; ``fz <= 0``
        gives 0.

    Returns
    -------
    float
        ``|PKY1 Fz0' sin(2 atan(Fz / (PKY2 Fz0'))) LKY|`` (N/rad).
    """
    if fz <= 0.0:
        return 0.0
    fz = _clamp(fz, p[FZMIN], p[FZMAX])
    return abs(_cornering_stiffness(p, fz, 0.0))


@kernel
def relaxation_lengths(p: npt.NDArray[np.float64], fz: float) -> tuple[float, float]:
    """MF 5.2 relaxation lengths at zero camber.

    ``sigma_kappa = Fz (PTX1 + PTX2 dfz) exp(-PTX3 dfz) (R0/Fz0) LSGKP`` and
    ``sigma_alpha = PTY1 sin(2 atan(Fz / (PTY2 Fz0'))) R0 LFZO LSGAL`` (MF-Tyre 5.2 / PAC2002
    manual). They are the lengths of the first-order transient slip model of Pacejka (2006),
    ch. 7: ``sigma d(slip')/dt + |vx| slip' = slip velocity``.

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector from :meth:`TireParameters.as_array`.
    fz : float
        Vertical load (N), saturated to [FZMIN, FZMAX] (also for ``fz <= 0``, so that a
        relaxation length stays positive for a file with FZMIN > 0 and a slip-state ODE
        ``sigma d(slip)/dt + |vx| slip = ...`` never divides by zero).

    Returns
    -------
    sigma_kappa_m, sigma_alpha_m : float
        Longitudinal and lateral relaxation lengths (m).
    """
    fz = _clamp(fz, p[FZMIN], p[FZMAX])
    fz0 = p[FNOMIN]
    fz0p = p[LFZO] * fz0
    dfz = (fz - fz0p) / fz0p
    r0 = p[UNLOADED_RADIUS]
    sigma_kappa = fz * (p[PTX1] + p[PTX2] * dfz) * math.exp(-p[PTX3] * dfz) * (r0 / fz0) * p[LSGKP]
    if p[PTY2] == 0.0:
        sigma_alpha = 0.0  # PTY2 = 0 (missing): the limit sin(2 atan(inf)) = 0
    else:
        sigma_alpha = (
            p[PTY1] * _sin_2atan(fz / (p[PTY2] * fz0p)) * r0 * p[LFZO] * p[LSGAL]
        )
    return sigma_kappa, sigma_alpha


@kernel
def rolling_resistance_moment(p: npt.NDArray[np.float64], fz: float, fx: float, vx: float) -> float:
    """MF 5.2 rolling resistance moment My about the wheel spin axis (ISO-W).

    ``My = -R0 Fz (QSY1 + QSY2 Fx/Fz0 + QSY3 |vx/LONGVL| + QSY4 (vx/LONGVL)^4) LMY s(vx)``
    (MF-Tyre 5.2 / PAC2002 manual). The moment opposes rolling: for forward rolling (vx > 0,
    spin about +y) it is negative. The sign factor ``s(vx) = tanh(vx / 0.1 m/s)`` replaces
    sign(vx) so that My passes smoothly and continuously through zero at standstill (it is
    odd in vx; ``ROLLING_RESISTANCE_SIGN_SPEED_M_S`` sets the 0.1 m/s).

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector from :meth:`TireParameters.as_array`.
    fz : float
        Vertical load (N); negative values count as 0 (no contact, no moment).
    fx : float
        Longitudinal force (N), e.g. from :func:`mf52_forces`.
    vx : float
        Longitudinal speed of the wheel centre (m/s).

    Returns
    -------
    float
        Rolling resistance moment (N m).
    """
    if fz <= 0.0:
        return 0.0
    v_ratio = vx / p[LONGVL]
    v_ratio2 = v_ratio * v_ratio
    coefficient = (
        p[QSY1] + p[QSY2] * fx / p[FNOMIN] + p[QSY3] * abs(v_ratio) + p[QSY4] * v_ratio2 * v_ratio2
    )
    sign_smooth = smooth_sign(vx / ROLLING_RESISTANCE_SIGN_SPEED_M_S)
    return -p[UNLOADED_RADIUS] * fz * coefficient * p[LMY] * sign_smooth
