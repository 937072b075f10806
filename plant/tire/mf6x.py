"""MF-Tyre 6.1 / 6.2 steady-state tire kernels (FITTYP 61 / 62), inflation pressure included.

Equations: Pacejka, *Tire and Vehicle Dynamics*, 3rd ed. (2012), section 4.3.2 (numbers
``(4.E..)``), with the pressure terms of Besselink, Schmeitz & Pacejka, "An improved Magic
Formula/Swift tyre model that can handle inflation pressure changes", Vehicle System Dynamics
48 (S1), 2010 (numbers ``(A..)``, the MF-Tyre 6.1 equation manual's form), in the conventions of
MFeval 4.0 (M. Furlan) run with ``useMode = 111`` or, with ``p[ALPHA_STAR] = 1``, ``121``:

* axes ISO-W (TYDEX W) at the contact patch; ``kappa = -Vsx/|Vx|`` (positive kappa: driving,
  positive Fx); positive ``alpha`` gives negative Fy; combined slip on; no turn slip (phit = 0:
  every zeta factor is 1);
* ``alpha* = alpha``, ``gamma* = gamma`` or, alpha-star on, ``alpha* = tan(alpha) sign(Vx)``,
  ``gamma* = sin(gamma)`` (4.E3), (4.E4); as in MFeval, a few terms use gamma itself (noted);
* pressure: ``dpi = (p - NOMPRES)/NOMPRES`` (4.E2b) at ``p = INFLPRES`` (or the pressure given
  to :func:`mf6x_forces_at_pressure`), saturated to [PRESMIN, PRESMAX] like MFeval;
* limit checks on (as MFeval): Fz saturated to FZMAX; below FZMIN only the peak trail Dt and
  the residual moment Dr use FZMIN (MFeval's ``Fz_lowLimit``), the forces use Fz itself;
  kappa, alpha, gamma saturated to [KPUMIN, KPUMAX], [ALPMIN, ALPMAX], [CAMMIN, CAMMAX]; the
  curvature factors Ex, Ey, Exa, Eyk and Et clamped to <= 1;
* friction scalings: ``LMUV`` (4.E7) is 0 and the digressive factor ``A_mu`` of (4.E8) is 1, as
  in MFeval (which found A_mu = 1 to match the TNO solver): ``LMU* = LMU' = LMU``.

Where the reference files (``tests/data/mf6*_reference*.csv``, Vx = 10 m/s) do not pin MFeval's
behaviour down, this module does what :mod:`plant.tire.mf52` does, so that every version behaves
alike in the plant: ``fz <= 0`` gives zero forces; the low-speed treatment below VXLOW (raised
cosine on the shifts, the trail and Mzr, alpha scaled toward 0; kappa not reduced); for
``vx < 0`` kappa keeps its ISO-W meaning and Fx0 is not mirrored; the equivalent slip angles
(4.E77), (4.E78) drop the factor sign(alpha_t), sign(alpha_r) (the functions they enter are
even).

Every kernel is plain Python on floats and the float64 parameter vector ``p`` (layout
:mod:`plant.tire._layout`), wrapped by :func:`plant._jit.kernel`.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from plant._jit import kernel
from plant.smooth import smooth_sign
from plant.tire._layout import (
    ALPHA_STAR,
    ALPMAX,
    ALPMIN,
    CAMMAX,
    CAMMIN,
    FNOMIN,
    FZMAX,
    FZMIN,
    INFLPRES,
    KPUMAX,
    KPUMIN,
    LATERAL_STIFFNESS,
    LCX,
    LCY,
    LEX,
    LEY,
    LFZO,
    LHX,
    LHY,
    LKX,
    LKY,
    LKYC,
    LKZC,
    LMUX,
    LMUY,
    LMY,
    LONGITUDINAL_STIFFNESS,
    LONGVL,
    LRES,
    LS,
    LTR,
    LVX,
    LVY,
    LVYKA,
    LXAL,
    LYKA,
    NOMPRES,
    PCFX1,
    PCFX2,
    PCFX3,
    PCFY1,
    PCFY2,
    PCFY3,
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
    PEY5,
    PHX1,
    PHX2,
    PHY1,
    PHY2,
    PKX1,
    PKX2,
    PKX3,
    PKY1,
    PKY2,
    PKY3,
    PKY4,
    PKY5,
    PKY6,
    PKY7,
    PPX1,
    PPX2,
    PPX3,
    PPX4,
    PPY1,
    PPY2,
    PPY3,
    PPY4,
    PPY5,
    PPZ1,
    PPZ2,
    PRESMAX,
    PRESMIN,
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
    QDZ10,
    QDZ11,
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
    QSY7,
    QSY8,
    RBX1,
    RBX2,
    RBX3,
    RBY1,
    RBY2,
    RBY3,
    RBY4,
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
from plant.tire.mf52 import (
    EPSILON,
    ROLLING_RESISTANCE_SIGN_SPEED_M_S,
    _clamp,
    _cos_atan,
    _magic,
    _sign,
    _sign_nonzero,
)


@kernel
def _atan_ratio(numerator: float, denominator: float) -> float:
    # atan(n / d), with the limit +-pi/2 for d = 0 (a coefficient missing from the file), the
    # same in plain Python (which would raise) and numba (which would give inf)
    if denominator == 0.0:
        if numerator == 0.0:
            return 0.0
        return math.copysign(0.5 * math.pi, numerator)
    return math.atan(numerator / denominator)


@kernel
def _cornering_stiffness(
    p: npt.NDArray[np.float64], fz: float, dpi: float, gamma_s: float
) -> float:
    # Kya = PKY1 Fz0' (1 + PPY1 dpi) (1 - PKY3 |g*|)
    #       sin(PKY4 atan((Fz/Fz0') / ((PKY2 + PKY5 g*^2)(1 + PPY2 dpi)))) LKY      (4.E25)
    fz0p = p[LFZO] * p[FNOMIN]
    load_ratio = fz / fz0p
    peak_load = (p[PKY2] + p[PKY5] * gamma_s * gamma_s) * (1.0 + p[PPY2] * dpi)
    return (
        p[PKY1]
        * fz0p
        * (1.0 + p[PPY1] * dpi)
        * (1.0 - p[PKY3] * abs(gamma_s))
        * math.sin(p[PKY4] * _atan_ratio(load_ratio, peak_load))
        * p[LKY]
    )


@kernel
def _pure_side_slip(
    p: npt.NDArray[np.float64],
    fz: float,
    dfz: float,
    dpi: float,
    alpha_s: float,
    gamma_s: float,
    reduction: float,
) -> tuple[float, float, float, float, float, float, float]:
    # Fy0 (4.E19)-(4.E30) of MF 6.1; returns Fy0, mu_y, Kya, SHy, SVy, By, Cy
    k_ya = _cornering_stiffness(p, fz, dpi, gamma_s)  # (4.E25)
    k_ya_prime = k_ya + EPSILON * _sign_nonzero(k_ya)  # (4.E39): Kya + eps sign(Kya)
    s_vyg = fz * (p[PVY3] + p[PVY4] * dfz) * gamma_s * p[LKYC] * p[LMUY]  # (4.E28)
    k_yg0 = fz * (p[PKY6] + p[PKY7] * dfz) * (1.0 + p[PPY5] * dpi) * p[LKYC]  # (4.E30)
    s_hy = (
        (p[PHY1] + p[PHY2] * dfz) * p[LHY] + (k_yg0 * gamma_s - s_vyg) / k_ya_prime
    ) * reduction  # (4.E27), zeta0 = zeta4 = 1
    s_vy = (fz * (p[PVY1] + p[PVY2] * dfz) * p[LVY] * p[LMUY] + s_vyg) * reduction  # (4.E29)
    alpha_y = alpha_s + s_hy  # (4.E20)
    c_y = p[PCY1] * p[LCY]  # (4.E21)
    mu_y = (
        (p[PDY1] + p[PDY2] * dfz)
        * (1.0 + p[PPY3] * dpi + p[PPY4] * dpi * dpi)
        * (1.0 - p[PDY3] * gamma_s * gamma_s)
        * p[LMUY]
    )  # (4.E23)
    d_y = mu_y * fz  # (4.E22), zeta2 = 1
    sign_alpha_y = _sign_nonzero(alpha_y)  # MFeval takes sign(0) = 1 here
    e_y = (
        (p[PEY1] + p[PEY2] * dfz)
        * (1.0 + p[PEY5] * gamma_s * gamma_s - (p[PEY3] + p[PEY4] * gamma_s) * sign_alpha_y)
        * p[LEY]
    )  # (4.E24)
    e_y = min(e_y, 1.0)
    b_y = k_ya / (c_y * d_y + EPSILON * _sign_nonzero(d_y))  # (4.E26)
    fy0 = d_y * math.sin(_magic(b_y, c_y, e_y, alpha_y)) + s_vy  # (4.E19)
    return fy0, mu_y, k_ya, s_hy, s_vy, b_y, c_y


@kernel
def _g_yk(
    p: npt.NDArray[np.float64], dfz: float, kappa: float, alpha_s: float, gamma_s: float
) -> float:
    # weighting function Gyk of Fy in combined slip (4.E59)-(4.E65)
    s_hyk = p[RHY1] + p[RHY2] * dfz  # (4.E65)
    e_yk = min(p[REY1] + p[REY2] * dfz, 1.0)  # (4.E64)
    c_yk = p[RCY1]  # (4.E63)
    b_yk = (
        (p[RBY1] + p[RBY4] * gamma_s * gamma_s) * _cos_atan(p[RBY2] * (alpha_s - p[RBY3])) * p[LYKA]
    )  # (4.E62)
    g_yk0 = math.cos(_magic(b_yk, c_yk, e_yk, s_hyk)) if s_hyk != 0.0 else 1.0  # (4.E60)
    return math.cos(_magic(b_yk, c_yk, e_yk, kappa + s_hyk)) / g_yk0  # (4.E59), (4.E61)


@kernel
def mf6x_forces_at_pressure(
    p: npt.NDArray[np.float64],
    fz: float,
    kappa: float,
    alpha: float,
    gamma: float,
    vx: float,
    pressure: float,
) -> tuple[float, float, float]:
    """Steady-state MF 6.1 / 6.2 forces and aligning moment at one operating point.

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector of an MF 6.x tire, from :meth:`TireParameters.as_array`.
    fz : float
        Vertical load (N); ``fz <= 0`` (no contact) gives zero forces; saturated to FZMAX.
    kappa : float
        Longitudinal slip ``-Vsx/|Vx|`` (-), saturated to [KPUMIN, KPUMAX].
    alpha : float
        Slip angle (rad), saturated to [ALPMIN, ALPMAX].
    gamma : float
        Inclination (camber) angle (rad), saturated to [CAMMIN, CAMMAX].
    vx : float
        Longitudinal speed of the wheel centre (m/s).
    pressure : float
        Inflation pressure (Pa), saturated to [PRESMIN, PRESMAX].

    Returns
    -------
    fx, fy, mz : float
        Longitudinal force (N), lateral force (N), self-aligning moment (N m), ISO-W axes.
    """
    if fz <= 0.0:
        return 0.0, 0.0, 0.0

    # --- input processing (MFeval limit checks, low-speed treatment of plant.tire.mf52) ------
    abs_vx = abs(vx)
    reduction = 1.0
    vxlow = p[VXLOW]
    if vxlow > 0.0:
        if abs_vx <= vxlow:
            reduction = 1.0 - 0.5 * (1.0 + math.cos(math.pi * vx / vxlow))
        speed_sum = abs_vx + abs(math.tan(alpha) * vx)
        if speed_sum < vxlow:
            alpha = alpha * speed_sum / vxlow
    fz_low = max(fz, p[FZMIN])  # MFeval's Fz_lowLimit, for Dt and Dr only
    fz = min(fz, p[FZMAX])
    fz_low = min(fz_low, p[FZMAX])
    kappa = _clamp(kappa, p[KPUMIN], p[KPUMAX])
    alpha = _clamp(alpha, p[ALPMIN], p[ALPMAX])
    gamma = _clamp(gamma, p[CAMMIN], p[CAMMAX])
    pressure = _clamp(pressure, p[PRESMIN], p[PRESMAX])

    # --- basic quantities (4.E1)-(4.E6) --------------------------------------------------------
    r0 = p[UNLOADED_RADIUS]
    fz0 = p[FNOMIN]
    fz0p = p[LFZO] * fz0  # (4.E1)
    dfz = (fz - fz0p) / fz0p  # (4.E2a)
    dpi = (pressure - p[NOMPRES]) / p[NOMPRES]  # (4.E2b)
    tan_alpha = math.tan(alpha)
    if p[ALPHA_STAR] != 0.0:
        alpha_s = tan_alpha * _sign(vx)  # (4.E3)
        gamma_s = math.sin(gamma)  # (4.E4)
    else:
        alpha_s = alpha
        gamma_s = gamma
    # cos(alpha') = Vcx / Vc' with Vcy = tan(alpha)|Vcx|, Vc' = Vc + eps   (4.E6), (4.E6a)
    vcy = tan_alpha * abs_vx
    cos_alpha_prime = vx / (math.sqrt(vx * vx + vcy * vcy) + EPSILON)

    # --- pure longitudinal slip, Fx0 (4.E9)-(4.E18) with pressure (A8)-(A12) --------------------
    c_x = p[PCX1] * p[LCX]  # (4.E11)
    mu_x = (
        (p[PDX1] + p[PDX2] * dfz)
        * (1.0 + p[PPX3] * dpi + p[PPX4] * dpi * dpi)
        * (1.0 - p[PDX3] * gamma * gamma)
        * p[LMUX]
    )  # (4.E13); gamma, not gamma*, as MFeval
    d_x = mu_x * fz  # (4.E12), zeta1 = 1
    k_xk = (
        fz
        * (p[PKX1] + p[PKX2] * dfz)
        * math.exp(p[PKX3] * dfz)
        * (1.0 + p[PPX1] * dpi + p[PPX2] * dpi * dpi)
        * p[LKX]
    )  # (4.E15)
    b_x = k_xk / (c_x * d_x + EPSILON * _sign_nonzero(d_x))  # (4.E16)
    s_hx = (p[PHX1] + p[PHX2] * dfz) * p[LHX] * reduction  # (4.E17)
    s_vx = fz * (p[PVX1] + p[PVX2] * dfz) * p[LVX] * p[LMUX] * reduction  # (4.E18)
    kappa_x = kappa + s_hx  # (4.E10)
    e_x = (
        (p[PEX1] + p[PEX2] * dfz + p[PEX3] * dfz * dfz) * (1.0 - p[PEX4] * _sign(kappa_x)) * p[LEX]
    )  # (4.E14)
    e_x = min(e_x, 1.0)
    fx0 = d_x * math.sin(_magic(b_x, c_x, e_x, kappa_x)) + s_vx  # (4.E9)

    # --- pure side slip, Fy0 (4.E19)-(4.E30) ----------------------------------------------------
    fy0, mu_y, k_ya, s_hy, s_vy, b_y, c_y = _pure_side_slip(
        p, fz, dfz, dpi, alpha_s, gamma_s, reduction
    )
    if p[ALPHA_STAR] != 0.0 and vx < 0.0:
        fy0 = -fy0  # MFeval: alpha* = tan(alpha) sign(Vx) flips, the force does not

    # --- combined slip, Fx (4.E50)-(4.E57) ------------------------------------------------------
    c_xa = p[RCX1]  # (4.E55)
    e_xa = min(p[REX1] + p[REX2] * dfz, 1.0)  # (4.E56)
    s_hxa = p[RHX1]  # (4.E57)
    b_xa = (
        (p[RBX1] + p[RBX3] * gamma_s * gamma_s) * _cos_atan(p[RBX2] * kappa) * p[LXAL]
    )  # (4.E54)
    g_xa0 = math.cos(_magic(b_xa, c_xa, e_xa, s_hxa)) if s_hxa != 0.0 else 1.0  # (4.E52)
    g_xa = math.cos(_magic(b_xa, c_xa, e_xa, alpha_s + s_hxa)) / g_xa0  # (4.E51), (4.E53)
    fx = g_xa * fx0  # (4.E50)

    # --- combined slip, Fy (4.E58)-(4.E67) ------------------------------------------------------
    d_vyk = (
        mu_y * fz * (p[RVY1] + p[RVY2] * dfz + p[RVY3] * gamma_s) * _cos_atan(p[RVY4] * alpha_s)
    )  # (4.E67)
    s_vyk = 0.0  # (4.E66); a file without kappa-induced side force (RVY1..3 = 0) skips it
    if d_vyk != 0.0:
        s_vyk = d_vyk * math.sin(p[RVY5] * math.atan(p[RVY6] * kappa)) * p[LVYKA] * reduction
    g_yk = _g_yk(p, dfz, kappa, alpha_s, gamma_s)
    fy = g_yk * fy0 + s_vyk  # (4.E58)

    # --- aligning moment of pure slip: trail and residual moment (4.E31)-(4.E49) ---------------
    k_ya_prime = k_ya + EPSILON * _sign_nonzero(k_ya)  # (4.E39)
    alpha_r = alpha_s + s_hy + s_vy / k_ya_prime  # (4.E37), (4.E38)
    alpha_t = alpha_s + (
        p[QHZ1] + p[QHZ2] * dfz + (p[QHZ3] + p[QHZ4] * dfz) * gamma_s
    )  # (4.E34), (4.E35)
    b_t = (
        (p[QBZ1] + p[QBZ2] * dfz + p[QBZ3] * dfz * dfz)
        * (1.0 + p[QBZ4] * gamma + p[QBZ5] * abs(gamma))
        * p[LKY]
        / p[LMUY]
    )  # (A58) (the form of (4.E40) MFeval matches TNO with; gamma, not gamma*)
    c_t = p[QCZ1]  # (4.E41)
    d_t = (
        (p[QDZ1] + p[QDZ2] * dfz)
        * (1.0 - p[PPZ1] * dpi)
        * (1.0 + p[QDZ3] * gamma + p[QDZ4] * gamma * gamma)
        * fz_low
        * (r0 / fz0p)
        * p[LTR]
    )  # (A60) = (4.E42), (4.E43) without |gamma| in the QDZ3 term, as MFeval
    e_t = (p[QEZ1] + p[QEZ2] * dfz + p[QEZ3] * dfz * dfz) * (
        1.0 + (p[QEZ4] + p[QEZ5] * gamma_s) * (2.0 / math.pi) * math.atan(b_t * c_t * alpha_t)
    )  # (4.E44)
    e_t = min(e_t, 1.0)
    b_r = p[QBZ9] * p[LKY] / p[LMUY] + p[QBZ10] * b_y * c_y  # (4.E45), zeta6 = 1
    d_r = (
        fz_low
        * r0
        * (
            (p[QDZ6] + p[QDZ7] * dfz) * p[LRES]
            + (
                (p[QDZ8] + p[QDZ9] * dfz) * (1.0 + p[PPZ2] * dpi)
                + (p[QDZ10] + p[QDZ11] * dfz) * abs(gamma_s)
            )
            * gamma_s
            * p[LKZC]
        )
        * p[LMUY]
        * _sign(vx)
        * math.cos(alpha_s)
    )  # (4.E47), Cr = zeta7 = 1 (4.E46), zeta8 = 1; cos(alpha*) as MFeval

    # --- combined slip aligning moment (4.E71)-(4.E78), (A54)-(A56) -----------------------------
    kappa_term = (k_xk / k_ya_prime) * kappa
    kappa_term = kappa_term * kappa_term
    tan_alpha_t = math.tan(alpha_t)
    tan_alpha_r = math.tan(alpha_r)
    alpha_t_eq = math.atan(math.sqrt(tan_alpha_t * tan_alpha_t + kappa_term))  # (A55)
    alpha_r_eq = math.atan(math.sqrt(tan_alpha_r * tan_alpha_r + kappa_term))  # (A54)
    # trail (4.E73); times LFZO as in the TNO solver (found by MFeval)
    trail = (
        d_t * math.cos(_magic(b_t, c_t, e_t, alpha_t_eq)) * cos_alpha_prime * p[LFZO] * reduction
    )
    m_zr = d_r * _cos_atan(b_r * alpha_r_eq) * reduction  # (4.E75)
    s = r0 * (p[SSZ1] + p[SSZ2] * (fy / fz0) + (p[SSZ3] + p[SSZ4] * dfz) * gamma) * p[LS]  # (A56)
    # Fy' of (4.E74): Fy0 at zero camber, weighted by Gyk at the actual camber (MFeval's match
    # with the TNO solver)
    if gamma_s != 0.0:
        fy0_camber0 = _pure_side_slip(p, fz, dfz, dpi, alpha_s, 0.0, reduction)[0]
        if p[ALPHA_STAR] != 0.0 and vx < 0.0:
            fy0_camber0 = -fy0_camber0
    else:
        fy0_camber0 = fy0
    fy_prime = g_yk * fy0_camber0  # (4.E74)
    mz = -trail * fy_prime + m_zr + s * fx  # (4.E71), (4.E72)
    return fx, fy, mz


@kernel
def mf6x_forces(
    p: npt.NDArray[np.float64],
    fz: float,
    kappa: float,
    alpha: float,
    gamma: float,
    vx: float,
) -> tuple[float, float, float]:
    """Steady-state MF 6.1 / 6.2 forces and moment at the tire's inflation pressure INFLPRES.

    Same signature and conventions as :func:`plant.tire.mf52_forces`; see
    :func:`mf6x_forces_at_pressure`.

    Returns
    -------
    fx, fy, mz : float
        Longitudinal force (N), lateral force (N), self-aligning moment (N m), ISO-W axes.
    """
    return mf6x_forces_at_pressure(p, fz, kappa, alpha, gamma, vx, p[INFLPRES])


@kernel
def mf6x_cornering_stiffness(p: npt.NDArray[np.float64], fz: float) -> float:
    """Cornering stiffness magnitude |Kya| at zero camber and INFLPRES (N/rad), eq. (4.E25).

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector of an MF 6.x tire.
    fz : float
        Vertical load (N), saturated to FZMAX; ``fz <= 0`` gives 0.

    Returns
    -------
    float
        ``|PKY1 Fz0' (1 + PPY1 dpi) sin(PKY4 atan((Fz/Fz0') / (PKY2 (1 + PPY2 dpi)))) LKY|``.
    """
    if fz <= 0.0:
        return 0.0
    fz = min(fz, p[FZMAX])
    pressure = _clamp(p[INFLPRES], p[PRESMIN], p[PRESMAX])
    dpi = (pressure - p[NOMPRES]) / p[NOMPRES]
    return abs(_cornering_stiffness(p, fz, dpi, 0.0))


@kernel
def mf6x_relaxation_lengths(p: npt.NDArray[np.float64], fz: float) -> tuple[float, float]:
    """MF 6.1 relaxation lengths at zero camber and slip: ``sigma = K / C``.

    ``sigma_kappa = |Kxk / Cx|``, ``sigma_alpha = |Kya / Cy|`` with the overall tire stiffnesses
    ``Cx = LONGITUDINAL_STIFFNESS (1 + PCFX1 dfz + PCFX2 dfz^2)(1 + PCFX3 dpi)`` and
    ``Cy = LATERAL_STIFFNESS (1 + PCFY1 dfz + PCFY2 dfz^2)(1 + PCFY3 dpi)`` (Besselink et al.
    2010, eqs. (17)-(19); MFeval). Same use as :func:`plant.tire.relaxation_lengths`.

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector of an MF 6.x tire.
    fz : float
        Vertical load (N), saturated to [FZMIN, FZMAX] and, as a numerical floor (not a model
        term), to at least 1 % of FNOMIN: MF 6.x files have FZMIN = 0, where Kxk = Kya = 0,
        and a slip-state ODE ``sigma d(slip)/dt + |vx| slip = ...`` must never see sigma = 0.

    Returns
    -------
    sigma_kappa_m, sigma_alpha_m : float
        Longitudinal and lateral relaxation lengths (m).
    """
    fz = _clamp(fz, max(p[FZMIN], 0.01 * p[FNOMIN]), p[FZMAX])
    fz0p = p[LFZO] * p[FNOMIN]
    dfz = (fz - fz0p) / fz0p
    pressure = _clamp(p[INFLPRES], p[PRESMIN], p[PRESMAX])
    dpi = (pressure - p[NOMPRES]) / p[NOMPRES]
    k_xk = (
        fz
        * (p[PKX1] + p[PKX2] * dfz)
        * math.exp(p[PKX3] * dfz)
        * (1.0 + p[PPX1] * dpi + p[PPX2] * dpi * dpi)
        * p[LKX]
    )  # (4.E15)
    k_ya = _cornering_stiffness(p, fz, dpi, 0.0)  # (4.E25)
    c_x = (
        p[LONGITUDINAL_STIFFNESS] * (1.0 + p[PCFX1] * dfz + p[PCFX2] * dfz * dfz)
        * (1.0 + p[PCFX3] * dpi)
    )  # fmt: skip
    c_y = (
        p[LATERAL_STIFFNESS] * (1.0 + p[PCFY1] * dfz + p[PCFY2] * dfz * dfz)
        * (1.0 + p[PCFY3] * dpi)
    )  # fmt: skip
    return abs(k_xk / c_x), abs(k_ya / c_y)


@kernel
def mf6x_rolling_resistance_moment(
    p: npt.NDArray[np.float64], fz: float, fx: float, vx: float
) -> float:
    """MF 6.1 rolling resistance moment My about the wheel spin axis (ISO-W), at zero camber.

    ``My = -R0 Fz0 LMY (QSY1 + QSY2 Fx/Fz0 + QSY3 |vx/LONGVL| + QSY4 (vx/LONGVL)^4)
    (Fz/Fz0)^QSY7 (p/NOMPRES)^QSY8 s(vx)`` (Besselink et al. 2010, eq. (A48), as MFeval; the
    camber terms QSY5, QSY6 vanish at gamma = 0), with the smooth sign ``s(vx)`` of
    :func:`plant.tire.rolling_resistance_moment`.

    Parameters
    ----------
    p : numpy.ndarray
        float64 parameter vector of an MF 6.x tire.
    fz : float
        Vertical load (N); ``fz <= 0`` gives 0.
    fx : float
        Longitudinal force (N).
    vx : float
        Longitudinal speed of the wheel centre (m/s).

    Returns
    -------
    float
        Rolling resistance moment (N m).
    """
    if fz <= 0.0:
        return 0.0
    fz0 = p[FNOMIN]
    pressure = _clamp(p[INFLPRES], p[PRESMIN], p[PRESMAX])
    v_ratio = vx / p[LONGVL]
    v_ratio2 = v_ratio * v_ratio
    coefficient = (
        p[QSY1] + p[QSY2] * fx / fz0 + p[QSY3] * abs(v_ratio) + p[QSY4] * v_ratio2 * v_ratio2
    )
    load_pressure = (fz / fz0) ** p[QSY7] * (pressure / p[NOMPRES]) ** p[QSY8]
    sign_smooth = smooth_sign(vx / ROLLING_RESISTANCE_SIGN_SPEED_M_S)
    return -p[UNLOADED_RADIUS] * fz0 * p[LMY] * coefficient * load_pressure * sign_smooth
