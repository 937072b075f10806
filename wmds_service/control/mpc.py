"""Model-predictive motion cueing in the hall (``mca.mode = mpc``; beyond the paper).

The classical MCA (:mod:`.cueing`) tilts at its rate limits toward ``asin(a / g)`` and washes
the base out with fixed gains, whatever the hall allows. This MCA plans, every
``mca.solve_period_s``, the base's earth-frame acceleration and the cabin tilt over a horizon
so that what the driver *perceives* (the otolith model of :mod:`wmds_service.perception` on
the specific force, the canals' mid band on the tilt rates) follows what the vehicle's driver
perceives, inside the hall and the platform's capability. The plan is a sparse QP solved by
PIQP (interior point, :class:`PiqpBackend`) or OSQP (ADMM, warm-started, :class:`OsqpBackend`;
``mca.solver``); :func:`apply_plan` writes its first stage per 1 ms step into the reference
rows (``REF.MPC_*``, :func:`.cueing.mpc_demand`), so the motion control behind it is the same
as for the classical MCA.

Formulation (N stages of lengths ``h_k``: the first ``mca.step_s``, growing by
``mca.stage_growth`` over ``mca.horizon_s``, :func:`stage_steps`; heading known per stage):

* state (14): base position p, velocity v, acceleration a (earth frame, 2 each), tilt angles
  theta = (tilt_x, tilt_y) and rates w (platform frame), and the otolith model's state (2 per
  axis) driven by the *error* f_vehicle - f_simulator (the model is linear, so this is the
  difference of the two perceived signals);
* input (4): jerk j (earth frame), tilt acceleration u; each held over a stage;
* the simulator's specific force, averaged over a stage, platform frame:
  ``R(-psi_k) (a + h/2 j) + g (theta + h/2 w + h^2/6 u)`` (``sin theta ~ theta``: 0.7 % at
  0.2 rad); psi_k the platform heading, which follows the vehicle's (yaw is passed in full),
  so the model is linear time-varying and only these coefficients change between solves;
* cost (per stage, times h_k): w_perceived (C z)^2 / thr^2 per axis, w_tilt_rate w^2 / thr^2
  (roll, pitch), w_tilt |theta|^2, washout w_p |p|^2 + w_v |v|^2, terminal W_p |p_N|^2 +
  W_v |v_N|^2, w_j |j|^2, w_u |u|^2, the hall slack w_s (s + s^2); with preview
  (``mca.canal_model``, default 2) one more state per tilt axis, the canal's long lag
  ``x' = (w - x) / tau_l``, and a hinge ``w_canal_hinge h sigma / thr`` with
  ``sigma >= |w - x| - canal_hinge_fraction thr`` on the pitch axis: the perceived tilt rate
  over the threshold is what the false-cue metric counts;
* constraints: the hall (circle: an inscribed ``hall_faces``-gon; rectangle: its 4 sides) less
  ``hall_margin_m``, softened by one slack per stage; |a| and |j| in an inscribed octagon of the
  platform limits (:func:`platform_limits`); |theta| <= tilt.max_angle_rad, |w| <=
  tilt.max_rate_rad_s, |u| <= tilt.max_acc_rad_s2 per axis (paper §3.1 thresholds). With
  ``mca.jerk_along_wheels`` (with preview, by default) a crawling base whose wheels point one
  way may change its force along them at the tire's build-up rate in the first
  ``mca.jerk_wheels_stages`` stages (:meth:`CueingMpc.wheel_direction`, ``_wheel_rows``).

Without preview the vehicle's current specific force, plus its rate over the last solve period
carried for ``mca.prediction_trend_s`` (the onset in progress), is predicted to decay
(``mca.prediction_decay_s``), and its change since the solve is passed through per step
(``mca.onset_passthrough``, :meth:`CueingMpc._pass_onset`). And the plan is held near what
the classical MCA would command for that prediction (:func:`classical_rollout`): a cost
``w_classical (a - a_cl)^2 / thr^2 + w_classical (g (theta - theta_cl))^2 / thr^2`` per node,
so that where the prediction is poor it falls back toward the classical law, with the hall
constraint and the perception cost on top (``mca.w_classical``; only the linear cost changes
between solves).

Optionally (``mca.tracking_lag``, off by default) two more states model the base's tracking
lag: the acceleration it delivers, started from the measured one, follows the command at once
along the base's velocity and with the tire's lag ``sigma_alpha / |v|`` across it
(:meth:`CueingMpc._lag_values`, exact per stage).

With preview (``mca.rest_deadband``, default 2) an L1 cost on the planned acceleration while
the base stands (:meth:`CueingMpc.rest_weight`; epigraph variables ``t >= |a|`` per node and
axis): the standing wheels do not deliver a demand below the hold band, and the L1 cost plans
such small demands exactly 0, so the tilt is not set against an acceleration that never comes.

A solve that fails or stops at ``max_iter`` never leaves the platform without a command: the
previous plan continues (shifted to the current time) for at most ``fallback_hold_s``, then the
classical MCA takes the steps (``REF.MPC_ON = 0``); both are counted.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plant._jit import inline_kernel, kernel
from plant.layout import X, Y
from plant.params import GRAVITY_M_S2, PlantParams
from plant.plant_tire import load_plant_tire
from plant.tire import tire_relaxation_lengths
from wmds_service.control.layout import CS, REF, D, StateSource
from wmds_service.control.params import ControlParams, static_loaded_radius_m
from wmds_service.perception import (
    PerceptionParams,
    _run_model,
    discretize_zoh,
    load_perception_params,
    otolith_tf,
)

FloatArray = NDArray[np.float64]
NX = 14  # p(2) v(2) a(2) theta(2) w(2) z_x(2) z_y(2)
NU = 4  # j(2) u(2)
IP, IV, IA, ITH, IW, IZX, IZY = 0, 2, 4, 6, 8, 10, 12
IAA = 14  # with mca.tracking_lag: the base's delivered acceleration (2, earth frame), NX + 2
OCTAGON = 8  # faces of the acceleration / jerk polygons
# OSQP adapts its step size rho every this many iterations. Its default (0) times the
# adaptation by the measured setup time, so the iterates depend on the machine's load: a
# fixed count keeps runs deterministic (a multiple of check_termination = 5)
ADAPTIVE_RHO_INTERVAL = 25


@dataclass(frozen=True, slots=True)
class PlatformLimits:
    """What the platform can give, from the plant parameters (:func:`platform_limits`)."""

    accel_friction_m_s2: float  # mu_lim g: every wheel at the friction cap (sum Fz = m g)
    accel_motor_m_s2: float  # 3 T_max / (r m): every hub motor at its torque limit
    force_rate_1_s: float  # v_low / sigma_alpha: the tire's force build-up rate
    accel_m_s2: float  # what the MPC may use: fraction x min of the two
    jerk_m_s3: float  # min(accel x force rate, the MC's crawl jerk bound): turning the force
    jerk_along_m_s3: float  # accel x force rate: changing the force along its direction
    force_direction_m_s2: float  # below: the wheels hold their steer (mc.hold_force_n)


def platform_limits(plant: PlantParams, control: ControlParams) -> PlatformLimits:
    """The acceleration and jerk the MPC may demand.

    Acceleration: the three tires give at most ``mu_lim Fz_i`` each, and the wheel loads sum to
    ``m g`` whatever the load transfer, so an equal-utilisation allocation (the MC's) reaches
    ``mu_lim g``; the hub motors give ``3 T_max / (r_loaded m)``. Jerk: a tire's force follows
    its slip with the lag ``sigma_alpha / v`` (relaxation length at the static load); at the
    low-speed band ``mc.low_speed_m_s`` (the hall speeds) the force changes at most at
    ``a v_low / sigma_alpha``. Both times ``mca.capability_fraction`` (the rest is kept for the
    yaw acceleration, the PI's corrections and the load transfer). The jerk is further held
    to the motion control's own crawl bound ``mc.steer_jerk_limit_m_s3`` (a wheel's force
    turns at most at ``m j / |F|``, so a demand whose acceleration changes faster is not
    followed at a crawl, the MPC's hall speeds, and the misaligned wheels then yaw the base).
    """
    g = GRAVITY_M_S2
    a_fric = control.mc.friction_limit * g
    r = static_loaded_radius_m(plant)
    a_motor = 3.0 * plant.drive_motor.max_hub_torque_nm / (r * plant.mass.total_mass_kg)
    tire = load_plant_tire(plant)
    _, sigma_alpha = tire_relaxation_lengths(tire.as_array(), plant.static_wheel_load_n)
    rate = control.mc.low_speed_m_s / sigma_alpha
    a = control.mca.capability_fraction * min(a_fric, a_motor)
    j = a * rate
    if control.mc.steer_jerk_limit_m_s3 > 0.0:  # what the MC's steering follows at a crawl
        j = min(j, control.mc.steer_jerk_limit_m_s3)
    a_dir = 3.0 * control.mc.hold_force_n / plant.mass.total_mass_kg
    return PlatformLimits(accel_friction_m_s2=a_fric, accel_motor_m_s2=a_motor,
                          force_rate_1_s=rate, accel_m_s2=a, jerk_m_s3=j,
                          jerk_along_m_s3=a * rate, force_direction_m_s2=a_dir)


def hall_faces(control: ControlParams) -> tuple[FloatArray, FloatArray]:
    """Half-planes ``n . p <= b`` (rows of ``n`` (M, 2), ``b`` (M,)) of the hall, about its
    centre (the start point), less the margin: a circle as the inscribed regular polygon of
    ``mca.hall_faces`` faces (inside the circle), a rectangle as its four sides."""
    m = control.mca
    if m.hall_x_m > 0.0:
        n = np.array([[1.0, 0.0], [-1.0, 0.0], [0.0, 1.0], [0.0, -1.0]])
        b = np.array([m.hall_x_m / 2, m.hall_x_m / 2, m.hall_y_m / 2, m.hall_y_m / 2])
        return n, b - m.hall_margin_m
    k = m.hall_faces
    ang = (np.arange(k) + 0.5) * 2.0 * math.pi / k
    n = np.column_stack((np.cos(ang), np.sin(ang)))
    b = np.full(k, (m.hall_radius_m - m.hall_margin_m) * math.cos(math.pi / k))
    return n, b


def _octagon() -> tuple[FloatArray, float]:
    """Normals of an octagon inscribed in the unit circle and its faces' distance."""
    ang = np.arange(OCTAGON) * 2.0 * math.pi / OCTAGON
    return np.column_stack((np.cos(ang), np.sin(ang))), math.cos(math.pi / OCTAGON)


def jerk_along(mca: Any) -> bool:
    """Whether the jerk bound is split along/across the force (``mca.jerk_along_force``: 0
    never, 1 always, 2 only without preview, where the plan cannot anticipate an onset)."""
    return mca.jerk_along_force == 1 or (mca.jerk_along_force == 2 and not mca.preview)


def with_preview_switch(value: int, preview: Any) -> bool:
    """An MPC option of the kind 0 never, 1 always, 2 only with preview: whether it is on."""
    return value == 1 or (value == 2 and bool(preview))


def tracking_lag_on(mca: Any) -> bool:
    """Whether the prediction models the base's tracking lag (``mca.tracking_lag``: 0 never,
    the default; 1 always; 2 only with preview, where it was measured to help)."""
    return with_preview_switch(mca.tracking_lag, mca.preview)


def jerk_wheels_on(mca: Any) -> bool:
    """Whether the first stage's jerk bound follows the wheels' direction
    (``mca.jerk_along_wheels``: 0 never, 1 always, 2 only with preview); only where the
    split bound of ``mca.jerk_along_force`` is off (that one turns every stage's bound)."""
    return with_preview_switch(mca.jerk_along_wheels, mca.preview) and not jerk_along(mca)


def rest_deadband_on(mca: Any) -> bool:
    """Whether the plan carries the rest deadband (``mca.rest_deadband``: 0 never; 1 always;
    2 only with preview, the default, where it was measured to help) with a weight > 0."""
    return with_preview_switch(mca.rest_deadband, mca.preview) and mca.w_rest_l1 > 0.0


def canal_on(mca: Any) -> bool:
    """Whether the QP carries the canals' long lag per tilt axis (``mca.canal_model``: 0
    never, the default; 1 always; 2 only with preview)."""
    return with_preview_switch(mca.canal_model, mca.preview)


def stage_steps(control: ControlParams, dt_s: float) -> NDArray[np.int64]:
    """Loop steps per MPC stage: the first ``mca.step_s``, each next one ``mca.stage_growth``
    times longer (rounded to whole steps), until ``mca.horizon_s`` is covered; a remainder
    shorter than half the next stage joins the last one."""
    m = control.mca
    total = max(2, int(round(m.horizon_s / dt_s)))
    out: list[int] = []
    h = m.step_s
    while sum(out) < total:
        k = max(1, int(round(h / dt_s)))
        rest = total - sum(out)
        if k >= rest or rest - k < 0.5 * k * m.stage_growth:
            k = rest
        out.append(k)
        h *= m.stage_growth
    return np.asarray(out, dtype=np.int64)


def _distribution(times_s: list[float]) -> dict[str, float]:
    """mean, p50, p90, p99, max [ms] of a list of durations [s] (zeros when empty)."""
    t = np.asarray(times_s, dtype=np.float64) * 1e3
    if t.size == 0:
        return {"mean": 0.0, "p50": 0.0, "p90": 0.0, "p99": 0.0, "max": 0.0}
    return {"mean": float(t.mean()), "p50": float(np.percentile(t, 50)),
            "p90": float(np.percentile(t, 90)), "p99": float(np.percentile(t, 99)),
            "max": float(t.max())}


@dataclass
class MpcStats:
    """Counters of a run (``metrics.json["mca"]``)."""

    solves: int = 0
    solved: int = 0
    fallback_shifted: int = 0
    fallback_classical: int = 0
    solve_times_s: list[float] = field(default_factory=list)  # wall clock, update + solve
    solve_cpu_s: list[float] = field(default_factory=list)  # this thread's CPU time
    iterations: list[int] = field(default_factory=list)
    slack_max_m: float = 0.0
    rest_deadband_solves: int = 0
    wheel_aligned_solves: int = 0  # mca.jerk_along_wheels: first stage along the wheels

    def as_dict(self, preview: bool, period_s: float, step_s: float, horizon_n: int,
                limits: PlatformLimits, solver: str = "osqp") -> dict[str, Any]:
        return {
            "mode": "mpc", "solver": solver, "preview": preview, "solve_period_s": period_s,
            "step_s": step_s, "horizon_steps": horizon_n, "solves": self.solves,
            "solved": self.solved,
            "fallback_shifted": self.fallback_shifted,
            "fallback_classical": self.fallback_classical,
            "solve_time_ms": _distribution(self.solve_times_s),
            "solve_cpu_ms": _distribution(self.solve_cpu_s),
            "iterations_mean": float(np.mean(self.iterations)) if self.iterations else 0.0,
            "hall_slack_max_m": self.slack_max_m,
            "rest_deadband_solves": self.rest_deadband_solves,
            "wheel_aligned_solves": self.wheel_aligned_solves,
            "accel_limit_m_s2": limits.accel_m_s2, "jerk_limit_m_s3": limits.jerk_m_s3,
        }


def vehicle_specific_force(reference: Any) -> FloatArray:
    """(n_samples, 2) the vehicle's specific force in its frame, as the perception metrics
    take it (:func:`wmds_service.perception.stimuli`): (ax - g sin pitch, ay + g sin roll)."""
    g = GRAVITY_M_S2
    return np.column_stack((
        np.asarray(reference.ax_m_s2, dtype=np.float64) - g * np.sin(reference.pitch_rad),
        np.asarray(reference.ay_m_s2, dtype=np.float64) + g * np.sin(reference.roll_rad)))


@kernel
def apply_plan(refs: FloatArray, k0: int, k1: int, jerk_x: float, jerk_y: float,
               uacc_x: float, uacc_y: float, a: FloatArray, th: FloatArray, w: FloatArray,
               a_lim: float, acc_max: float, rate_max: float, ang_max: float,
               dt: float) -> None:
    """Write the per-step demand rows ``k0..k1-1`` of ``refs`` from one stage's inputs: the
    earth-frame acceleration ``a`` ramps with the jerk (inside the circle of ``a_lim``), the
    tilt (angles ``th``, rates ``w``, per axis) integrates its acceleration exactly, within
    the tilt limits: the acceleration clipped at ``acc_max``, the rate at ``rate_max`` and
    never faster toward an angle limit than can stop at it under ``acc_max`` (the QP holds
    this only to its tolerance), the angle resting on ``ang_max`` when within one step of it.
    ``a``, ``th`` and ``w`` are updated in place to the state after step ``k1 - 1``."""
    for k in range(k0, k1):
        ax = a[0] + jerk_x * dt
        ay = a[1] + jerk_y * dt
        na = math.sqrt(ax * ax + ay * ay)
        if na > a_lim:
            ax *= a_lim / na
            ay *= a_lim / na
        a[0] = ax
        a[1] = ay
        for i in range(2):
            u = min(acc_max, max(-acc_max, uacc_x if i == 0 else uacc_y))
            w_old = w[i]
            w_new = min(rate_max, max(-rate_max, w_old + u * dt))
            # the room to each limit after a step at the fastest rate this step can reach
            for sgn in (1.0, -1.0):
                room = ang_max - sgn * th[i] - (abs(w_old) + acc_max * dt) * dt
                cap = math.sqrt(2.0 * acc_max * max(0.0, room))
                if sgn * w_new > cap:
                    w_new = sgn * max(cap, sgn * w_old - acc_max * dt)
            th_new = th[i] + 0.5 * (w_old + w_new) * dt
            if abs(th_new) > ang_max:  # within one step of the limit: rest on it
                th_new = math.copysign(ang_max, th_new)
                w_new = 0.0
            th[i] = th_new
            w[i] = w_new
        refs[k, REF.MPC_ON] = 1.0
        refs[k, REF.MPC_AX_E] = ax
        refs[k, REF.MPC_AY_E] = ay
        refs[k, REF.MPC_TILT_X] = th[0]
        refs[k, REF.MPC_TILT_X_RATE] = w[0]
        refs[k, REF.MPC_TILT_Y] = th[1]
        refs[k, REF.MPC_TILT_Y_RATE] = w[1]


@inline_kernel
def _tilt_substep(th: float, w: float, sin_target: float, smax: float, rate_max: float,
                  acc_max: float, dt: float) -> tuple[float, float]:
    """One substep of the classical tilt tracker (:func:`.cueing.tilt_track`) toward
    ``asin(sin_target)`` clipped to ``asin(smax)``."""
    target = math.asin(min(smax, max(-smax, sin_target)))
    err = target - th
    v_des = math.copysign(min(rate_max, math.sqrt(2.0 * acc_max * abs(err)), abs(err) / dt),
                          err)
    dv = min(acc_max * dt, max(-acc_max * dt, v_des - w))
    w_new = min(rate_max, max(-rate_max, w + dv))
    return th + w_new * dt, w_new


@kernel
def classical_rollout(f: FloatArray, heading: FloatArray, hs: FloatArray, p0: FloatArray,
                      v0: FloatArray, th0: FloatArray, w0: FloatArray, g: float,
                      tilt_on: float, rate_max: float, acc_max: float, ang_max: float,
                      kv: float, kd: float, sub_dt: float, a_out: FloatArray,
                      th_out: FloatArray) -> None:
    """What the classical MCA (:func:`.cueing.mca_step`: tilt toward ``asin(f / g)`` at its
    rate and acceleration limits, the rest of ``f`` by the base, plus the washout
    ``-(kv v + kd p)``) would command over the horizon for the predicted vehicle force ``f``
    (N, 2; platform frame, per stage) at the headings ``heading`` (N,), from the base's
    position ``p0``, velocity ``v0`` (earth frame) and the tilt ``th0``, rates ``w0``.
    Integrated in substeps of at most ``sub_dt``; writes the earth-frame acceleration
    ``a_out`` (N, 2) and the tilt ``th_out`` (N, 2) at each stage's end (the QP's nodes
    1..N)."""
    px = p0[0]
    py = p0[1]
    vx = v0[0]
    vy = v0[1]
    thx = th0[0]
    thy = th0[1]
    wx = w0[0]
    wy = w0[1]
    smax = math.sin(ang_max)
    ax = 0.0
    ay = 0.0
    for k in range(hs.shape[0]):
        m = max(1, int(math.ceil(hs[k] / sub_dt - 1e-9)))
        dt = hs[k] / m
        c = math.cos(heading[k])
        s = math.sin(heading[k])
        for _ in range(m):
            if tilt_on != 0.0:
                thx, wx = _tilt_substep(thx, wx, f[k, 0] / g, smax, rate_max, acc_max, dt)
                thy, wy = _tilt_substep(thy, wy, f[k, 1] / g, smax, rate_max, acc_max, dt)
            bx = f[k, 0] - g * math.sin(thx)
            by = f[k, 1] - g * math.sin(thy)
            ax = c * bx - s * by - (kv * vx + kd * px)
            ay = s * bx + c * by - (kv * vy + kd * py)
            px += vx * dt + 0.5 * ax * dt * dt
            py += vy * dt + 0.5 * ay * dt * dt
            vx += ax * dt
            vy += ay * dt
        a_out[k, 0] = ax
        a_out[k, 1] = ay
        th_out[k, 0] = thx
        th_out[k, 1] = thy


class OsqpBackend:
    """OSQP (ADMM) on the QP ``min 1/2 x'Px + q'x, l <= Ax <= u``, warm-started from the
    previous solution; the heading-dependent entries of A change in place (``psi_idx``)."""

    name = "osqp"

    def __init__(self, p: Any, q: FloatArray, a: Any, lo: FloatArray, hi: FloatArray,
                 psi_idx: NDArray[np.int64], mca: Any, factory: Any = None) -> None:
        import osqp

        self._status_ok = osqp.SolverStatus.OSQP_SOLVED
        self.psi_idx = psi_idx
        self.update_g = True  # (l, u and the indexed entries are updated on every solve)
        self.max_iter = int(mca.max_iter)
        self.solver = (factory or osqp.OSQP)()
        self.solver.setup(p, q, a, lo, hi, warm_starting=True, polishing=False, verbose=False,
                          max_iter=self.max_iter, eps_abs=mca.eps, eps_rel=mca.eps,
                          check_termination=5, adaptive_rho=True,
                          adaptive_rho_interval=ADAPTIVE_RHO_INTERVAL)

    def solve(self, lo: FloatArray, hi: FloatArray, a_vals: FloatArray,
              cold: bool, q: FloatArray | None = None) -> tuple[bool, FloatArray | None, int]:
        if q is not None:
            self.solver.update(q=q, l=lo, u=hi, Ax=a_vals, Ax_idx=self.psi_idx)
        else:
            self.solver.update(l=lo, u=hi, Ax=a_vals, Ax_idx=self.psi_idx)
        if cold:  # no warm start yet: the first solve may take longer
            self.solver.update_settings(max_iter=10 * self.max_iter)
        res = self.solver.solve(raise_error=False)
        if cold:
            self.solver.update_settings(max_iter=self.max_iter)
        ok = res.info.status_val == self._status_ok and res.x is not None
        return ok, (None if res.x is None else np.asarray(res.x)), int(res.info.iter)


class PiqpBackend:
    """PIQP (proximal interior point) on the same QP, split as it takes it: the equality rows
    (``l = u``: initial state, dynamics) as ``A x = b``, the rows on one variable (tilt,
    slack) as bounds on it, the rest (hall, acceleration and jerk polygons) as
    ``h_l <= G x <= h_u``. An interior-point solve needs 10-15 iterations from any start
    (no warm start), one sparse LDL' factorisation each."""

    name = "piqp"

    def __init__(self, p: Any, q: FloatArray, a: Any, lo: FloatArray, hi: FloatArray,
                 psi_idx: NDArray[np.int64], mca: Any, factory: Any = None) -> None:
        import piqp
        import scipy.sparse as sp

        self._status_ok = piqp.Status.PIQP_SOLVED
        ar = sp.csr_matrix(a)
        nnz_row = np.diff(ar.indptr)
        self.eq = np.flatnonzero(lo == hi)
        single = np.flatnonzero((lo != hi) & (nnz_row == 1))
        self.ineq = np.flatnonzero((lo != hi) & (nnz_row != 1))
        nz = a.shape[1]
        self.box_col = ar.indices[ar.indptr[single]]
        self.box_val = ar.data[ar.indptr[single]]
        if np.unique(self.box_col).shape[0] != single.shape[0] or np.any(self.box_val <= 0):
            raise AssertionError("one positive bound row per bounded variable expected")
        self.box_rows = single
        self.nz = nz
        # A_eq with its entries in the order of a's column-major data, to update in place
        marker = sp.csc_matrix((np.arange(1, a.nnz + 1, dtype=np.float64), a.indices.copy(),
                                a.indptr.copy()), shape=a.shape)
        eq_marker = sp.csc_matrix(marker[self.eq])
        eq_marker.sort_indices()
        self.eq_src = eq_marker.data.astype(np.int64) - 1  # a.data index of each A_eq entry
        self.a_data = a.data.copy()
        self.a_eq = sp.csc_matrix((self.a_data[self.eq_src], eq_marker.indices,
                                   eq_marker.indptr), shape=eq_marker.shape)
        self.psi_idx = psi_idx
        g_marker = sp.csc_matrix(marker[self.ineq])
        g_marker.sort_indices()
        self.g_src = g_marker.data.astype(np.int64) - 1
        g = sp.csc_matrix((self.a_data[self.g_src], g_marker.indices, g_marker.indptr),
                          shape=g_marker.shape)
        self.g = g
        self.solver = factory() if factory is not None else piqp.SparseSolver()
        st = self.solver.settings
        st.verbose = False
        st.compute_timings = False
        st.eps_abs = st.eps_rel = float(mca.eps)
        st.max_iter = int(mca.max_iter)
        xl, xu = self._bounds(lo, hi)
        self.solver.setup(sp.csc_matrix(p), q, self.a_eq, lo[self.eq], g, lo[self.ineq],
                          hi[self.ineq], xl, xu)
        self.update_g = True

    def _bounds(self, lo: FloatArray, hi: FloatArray) -> tuple[FloatArray, FloatArray]:
        xl = np.full(self.nz, -np.inf)
        xu = np.full(self.nz, np.inf)
        xl[self.box_col] = lo[self.box_rows] / self.box_val
        xu[self.box_col] = hi[self.box_rows] / self.box_val
        return xl, xu

    def solve(self, lo: FloatArray, hi: FloatArray, a_vals: FloatArray,
              cold: bool, q: FloatArray | None = None) -> tuple[bool, FloatArray | None, int]:
        self.a_data[self.psi_idx] = a_vals
        self.a_eq.data[:] = self.a_data[self.eq_src]
        # the variable bounds do not change between solves, G and its bounds only with
        # mca.jerk_along_force (the jerk rows turn with the force)
        if self.update_g:
            self.g.data[:] = self.a_data[self.g_src]
            self.solver.update(A=self.a_eq, b=lo[self.eq], G=self.g, h_l=lo[self.ineq],
                               h_u=hi[self.ineq], c=q)
        else:
            self.solver.update(A=self.a_eq, b=lo[self.eq], c=q)
        status = self.solver.solve()
        x = np.asarray(self.solver.result.x)
        return status == self._status_ok, x, int(self.solver.result.info.iter)


BACKENDS: dict[int, type] = {0: OsqpBackend, 1: PiqpBackend}  # mca.solver


class CueingMpc:
    """The model-predictive MCA of one run (module docstring). ``fill`` plans and writes the
    demand rows of the next period before the loop runs it; ``observe`` reads what the loop
    did (the driver's actual specific force) after it."""

    def __init__(self, refs: FloatArray, vehicle_f: FloatArray, plant: PlantParams,
                 control: ControlParams, perception: PerceptionParams | None = None,
                 solver_factory: Any = None) -> None:
        import scipy.sparse as sp

        m = control.mca
        self.control = control
        self.dt = plant.solver.dt_s
        self.steps = stage_steps(control, self.dt)  # loop steps per stage
        self.n = int(self.steps.shape[0])
        self.hs = self.steps * self.dt  # stage lengths [s]
        self.h = float(self.hs[0])
        # stage start (and, last, the horizon's end) in loop steps from the solve
        self.offsets = np.concatenate(([0], np.cumsum(self.steps)))
        self.period = max(1, int(round(m.solve_period_s / self.dt)))
        self.preview = bool(m.preview)
        self.refs = refs
        self.source = control.mc.state_source
        self.limits = platform_limits(plant, control)
        self.stats = MpcStats()
        perc = perception or load_perception_params()
        self.thr = (perc.threshold.fx_m_s2, perc.threshold.fy_m_s2)
        # canal thresholds: tilt_x renders ax (pitch), tilt_y ay (roll)
        self.thr_rate = (perc.threshold.pitch_rate_rad_s, perc.threshold.roll_rate_rad_s)
        oto = otolith_tf(perc.otolith)
        models = {int(k): discretize_zoh(oto, float(k) * self.dt) for k in set(self.steps)}
        self.oto_st = [models[int(k)] for k in self.steps]  # otolith ZOH per stage
        self.bd_st = np.array([mo.bd for mo in self.oto_st])  # (N, 2)
        self.oto_dt = discretize_zoh(oto, self.dt)
        # the vehicle's specific force per loop step (platform frame) and its running sums
        self.f_veh = np.ascontiguousarray(vehicle_f, dtype=np.float64)  # (n_ref, 2)
        self.f_cum = np.vstack((np.zeros((1, 2)), np.cumsum(self.f_veh, axis=0)))
        self.yaw = refs[:, REF.YAW].copy()
        self.yaw_rate = refs[:, REF.YAW_RATE].copy()
        # otolith error state (x, y), steady state of the first sample: both sides start
        # steady in their own first sample (perception.perceive), the model is linear
        self.z = np.zeros((2, 2))
        self.z_started = False
        self.a_cmd = np.zeros(2)
        self.plan: FloatArray | None = None
        self.plan_k = 0
        self.hold_steps = int(round(m.fallback_hold_s / self.dt))
        # the base's tracking lag in the prediction (mca.tracking_lag; :meth:`_lag_values`)
        self.lag = tracking_lag_on(m)
        self.nx = NX + 2 if self.lag else NX
        # the canals' long lag per tilt axis (mca.canal_model): states after the others
        self.canal = canal_on(m)
        self.icx = self.nx  # index of the canal state (tilt_x, tilt_y) when on
        if self.canal:
            self.nx += 2
        # canal.tau_l of the tilt axes: tilt_x renders ax (pitch), tilt_y ay (roll)
        self.tau_canal = (perc.canal.tau_l_pitch_s, perc.canal.tau_l_roll_s)
        self.xc = np.zeros(2)  # the canal long-lag state of the applied tilt rates
        self.tilt_last: FloatArray | None = None  # tilt at the last observed step
        self.sigma_m = control.mc.low_speed_m_s / self.limits.force_rate_1_s  # sigma_alpha
        self.a_meas = np.zeros(2)  # the base's acceleration at the last step, earth frame
        # without preview: a cost on the deviation from what the classical MCA would command
        # for the predicted reference (mca.w_classical; :func:`classical_rollout`)
        self.w_cls = float(m.w_classical) if not self.preview else 0.0
        self.cls_w = np.zeros((self.n, 4))  # per node 1..N: a_x, a_y, theta_x, theta_y
        self._build(sp)
        self.q0 = self.q.copy()
        if self.w_cls > 0.0:  # compile / load the kernel before the first timed solve
            self._classical_q(np.zeros((self.n, 2)), np.zeros(self.n), np.zeros(2),
                              np.zeros(2), np.zeros(2), np.zeros(2))
        self.along = jerk_along(m)
        if self.along:
            self.l[self.jerk_rows], self.u[self.jerk_rows] = self._jerk_bounds(
                np.zeros((self.n, 2)))
            self.A.data[self.jerk_idx] = self._jerk_coefficients(np.zeros((self.n, 2)))
        if self.lag:
            self.A.data[self.lag_idx] = self._lag_values(np.zeros(self.n), np.array([1.0, 0.0]),
                                                         0.0)
        self.backend = BACKENDS[int(m.solver)](self.P, self.q, self.A, self.l, self.u,
                                               self.var_idx, m, solver_factory)
        self.backend.update_g = self.along or self.wheels
        # with the rest deadband, a second solver on the QP without it (the leading block)
        # plans while the deadband's weight is 0: a moving base's plan is the one before
        self.backend_base = self.backend
        if self.l1:
            nb, zb = self.nrow_base, self.nz_base
            self.backend_base = BACKENDS[int(m.solver)](
                sp.csc_matrix(self.P[:zb, :zb]), self.q[:zb].copy(),
                sp.csc_matrix(self.A[:nb, :zb]), self.l[:nb].copy(), self.u[:nb].copy(),
                self.var_idx_base, m, solver_factory)
            self.backend_base.update_g = self.along or self.wheels
        self.used: set[int] = set()  # backends that have solved (the first solve is cold)

    # ---- QP structure ------------------------------------------------------------------
    def _xi(self, k: int, j: int) -> int:
        return k * self.nx + j

    def _ui(self, k: int, j: int) -> int:
        return (self.n + 1) * self.nx + k * NU + j

    def _si(self, k: int) -> int:  # k = 1..N
        return (self.n + 1) * self.nx + self.n * NU + (k - 1)

    def _ci(self, k: int, ax: int) -> int:  # k = 1..N: canal hinge slack (mca.w_canal_hinge)
        na = len(self.hinge_axes)
        return (self.n + 1) * self.nx + self.n * NU + self.n + na * (k - 1) \
            + self.hinge_axes.index(ax)

    def _ti(self, k: int, ax: int) -> int:  # k = 1..N: |a_ax| at node k (mca.w_rest_l1)
        return (self.n + 1) * self.nx + self.n * NU + self.n + self.nhinge \
            + 2 * (k - 1) + ax

    def _build(self, sp: Any) -> None:
        n, hs, c = self.n, self.hs, self.control
        m = c.mca
        g = GRAVITY_M_S2
        self.l1 = rest_deadband_on(m)
        # hinge weights per tilt axis: tilt_x (pitch) mca.w_canal_hinge, tilt_y (roll)
        # mca.w_canal_hinge_roll; slack variables only for the axes with a weight
        self.hinge_w = (float(m.w_canal_hinge), float(m.w_canal_hinge_roll))
        self.hinge_axes = [ax for ax in range(2) if self.canal and self.hinge_w[ax] > 0.0]
        self.hinge = bool(self.hinge_axes)
        self.nhinge = n * len(self.hinge_axes)
        nz = (n + 1) * self.nx + n * NU + n + self.nhinge + (2 * n if self.l1 else 0)
        self.nz = nz
        # ---- cost
        pr: list[int] = []
        pc: list[int] = []
        pv: list[float] = []

        def pcost(i: int, j: int, v: float) -> None:
            if i <= j:
                pr.append(i)
                pc.append(j)
                pv.append(v)

        co = self.oto_st[0].c
        for k in range(1, n + 1):
            h = float(hs[k - 1])  # node k ends stage k - 1
            for ax, base in ((0, IZX), (1, IZY)):
                w = h * m.w_perceived / self.thr[ax] ** 2
                for a_ in range(2):
                    for b_ in range(2):
                        pcost(self._xi(k, base + a_), self._xi(k, base + b_),
                              2.0 * w * co[a_] * co[b_])
                wr = 2.0 * h * m.w_tilt_rate / self.thr_rate[ax] ** 2
                pcost(self._xi(k, IW + ax), self._xi(k, IW + ax), wr)
                if self.canal and m.canal_quadratic:  # on the perceived rate (w - x)^2
                    ic = self._xi(k, self.icx + ax)
                    pcost(self._xi(k, IW + ax), ic, -wr)
                    pcost(ic, ic, wr)
                pcost(self._xi(k, ITH + ax), self._xi(k, ITH + ax), 2.0 * h * m.w_tilt)
                wp = h * m.w_position_1_m2 + (m.w_terminal_position_1_m2 if k == n else 0.0)
                wv = h * m.w_velocity_s2_m2 + (m.w_terminal_velocity_s2_m2 if k == n else 0.0)
                pcost(self._xi(k, IP + ax), self._xi(k, IP + ax), 2.0 * wp)
                pcost(self._xi(k, IV + ax), self._xi(k, IV + ax), 2.0 * wv)
            if self.w_cls > 0.0:  # deviation from the classical MCA's command, in thresholds
                thr_a = math.sqrt(self.thr[0] * self.thr[1])  # earth frame: both axes
                for ax in range(2):
                    wa = h * self.w_cls / thr_a ** 2
                    wt = h * self.w_cls * g * g / self.thr[ax] ** 2
                    pcost(self._xi(k, IA + ax), self._xi(k, IA + ax), 2.0 * wa)
                    pcost(self._xi(k, ITH + ax), self._xi(k, ITH + ax), 2.0 * wt)
                    self.cls_w[k - 1, ax] = wa
                    self.cls_w[k - 1, 2 + ax] = wt
            si = self._si(k)
            pcost(si, si, 2.0 * m.w_slack_1_m2)
        for k in range(n):
            h = float(hs[k])
            for ax in range(2):
                pcost(self._ui(k, ax), self._ui(k, ax), 2.0 * h * m.w_jerk_s6_m2)
                pcost(self._ui(k, 2 + ax), self._ui(k, 2 + ax), 2.0 * h * m.w_tilt_acc_s4)
        # tiny regularisation keeps the KKT system quasi-definite on every variable
        for i in range(nz):
            pcost(i, i, 1e-9)
        self.P = sp.csc_matrix(sp.coo_matrix((pv, (pr, pc)), shape=(nz, nz)))
        self.q = np.zeros(nz)
        for k in range(1, n + 1):
            self.q[self._si(k)] = m.w_slack_1_m2
            for ax in self.hinge_axes:
                self.q[self._ci(k, ax)] = self.hinge_w[ax] * float(hs[k - 1]) \
                    / self.thr_rate[ax]
        # ---- constraints
        ar: list[int] = []
        ac: list[int] = []
        av: list[float] = []
        lo: list[float] = []
        hi: list[float] = []
        row = [0]

        def new_row(lb: float, ub: float) -> int:
            lo.append(lb)
            hi.append(ub)
            row[0] += 1
            return row[0] - 1

        def ent(r: int, col: int, v: float) -> None:
            ar.append(r)
            ac.append(col)
            av.append(v)

        inf = math.inf
        # initial state
        self.rows_init = row[0]
        for j in range(self.nx):
            ent(new_row(0.0, 0.0), self._xi(0, j), 1.0)
        # dynamics
        self.rows_dyn = row[0]
        self.psi_entries: list[tuple[int, int, int, float, int]] = []  # (row, col, kind, scale, k)
        # (row, col, kind, out comp, src comp, k, scale) of mca.tracking_lag's entries
        self.lag_entries: list[tuple[int, int, int, int, int, int, float]] = []
        for k in range(n):
            h = float(hs[k])
            ad, bd = self.oto_st[k].ad, self.oto_st[k].bd
            x0 = self._xi(k, 0)
            x1 = self._xi(k + 1, 0)
            u0 = self._ui(k, 0)
            for ax in range(2):
                # p+ = p + h v + h^2/2 a + h^3/6 j
                r = new_row(0.0, 0.0)
                ent(r, x1 + IP + ax, -1.0)
                ent(r, x0 + IP + ax, 1.0)
                ent(r, x0 + IV + ax, h)
                ent(r, x0 + IA + ax, h * h / 2)
                ent(r, u0 + ax, h ** 3 / 6)
                r = new_row(0.0, 0.0)
                ent(r, x1 + IV + ax, -1.0)
                ent(r, x0 + IV + ax, 1.0)
                ent(r, x0 + IA + ax, h)
                ent(r, u0 + ax, h * h / 2)
                r = new_row(0.0, 0.0)
                ent(r, x1 + IA + ax, -1.0)
                ent(r, x0 + IA + ax, 1.0)
                ent(r, u0 + ax, h)
                r = new_row(0.0, 0.0)
                ent(r, x1 + ITH + ax, -1.0)
                ent(r, x0 + ITH + ax, 1.0)
                ent(r, x0 + IW + ax, h)
                ent(r, u0 + 2 + ax, h * h / 2)
                r = new_row(0.0, 0.0)
                ent(r, x1 + IW + ax, -1.0)
                ent(r, x0 + IW + ax, 1.0)
                ent(r, u0 + 2 + ax, h)
            # otolith error: z+ = Ad z + Bd (f_veh - f_sim), f_sim per axis (stage average)
            for ax, base in ((0, IZX), (1, IZY)):
                for i in range(2):
                    r = new_row(0.0, 0.0)
                    ent(r, x1 + base + i, -1.0)
                    for j in range(2):
                        ent(r, x0 + base + j, ad[i, j])
                    ent(r, x0 + ITH + ax, -bd[i] * g)
                    ent(r, x0 + IW + ax, -bd[i] * g * h / 2)
                    ent(r, u0 + 2 + ax, -bd[i] * g * h * h / 6)
                    # heading-dependent: platform-frame component ax of R(-psi)(a + h/2 j)
                    for src in range(2):
                        if self.lag:  # R(-psi) times the delivered acceleration's average
                            for kind, col in enumerate((x0 + IAA + src, x0 + IA + src,
                                                        u0 + src)):
                                ent(r, col, 1.0)  # placeholder, set per solve
                                self.lag_entries.append((r, col, kind, ax, src, k, -bd[i]))
                            continue
                        ent(r, x0 + IA + src, 1.0)  # placeholder, set per solve
                        self.psi_entries.append((r, x0 + IA + src, ax * 2 + src, -bd[i], k))
                        ent(r, u0 + src, 1.0)
                        self.psi_entries.append((r, u0 + src, ax * 2 + src,
                                                 -bd[i] * h / 2, k))
            # the delivered acceleration: a_d+ = M3 a_d + M4 a + M5 j (:meth:`_lag_values`)
            for comp in range(2 if self.lag else 0):
                r = new_row(0.0, 0.0)
                ent(r, x1 + IAA + comp, -1.0)
                for kind, base_col in ((3, x0 + IAA), (4, x0 + IA), (5, u0)):
                    for src in range(2):
                        ent(r, base_col + src, 1.0)  # placeholder, set per solve
                        self.lag_entries.append((r, base_col + src, kind, comp, src, k, 1.0))
            # the canal's long lag, exact for w + u t over the stage:
            # x+ = E x + (1 - E) w + (h - tau (1 - E)) u, E = exp(-h / tau)
            for ax in range(2 if self.canal else 0):
                tau = self.tau_canal[ax]
                ee = math.exp(-h / tau)
                r = new_row(0.0, 0.0)
                ent(r, x1 + self.icx + ax, -1.0)
                ent(r, x0 + self.icx + ax, ee)
                ent(r, x0 + IW + ax, 1.0 - ee)
                ent(r, u0 + 2 + ax, h - tau * (1.0 - ee))
        # the rows of the otolith equations, for the reference term
        self.oto_rows = np.array([[self.rows_dyn + k * self.nx + 10 + a for a in range(4)]
                                  for k in range(n)])
        # hall
        hn, hb = hall_faces(c)
        for k in range(1, n + 1):
            for f in range(hn.shape[0]):
                r = new_row(-inf, float(hb[f]))
                ent(r, self._xi(k, IP), hn[f, 0])
                ent(r, self._xi(k, IP + 1), hn[f, 1])
                ent(r, self._si(k), -1.0)
            ent(new_row(0.0, inf), self._si(k), 1.0)
        # acceleration and jerk octagons, tilt boxes
        on, od = _octagon()
        half = OCTAGON // 2
        lim = self.limits
        tc = c.tilt
        for k in range(1, n + 1):
            for f in range(half):
                b = lim.accel_m_s2 * od
                r = new_row(-b, b)
                ent(r, self._xi(k, IA), on[f, 0])
                ent(r, self._xi(k, IA + 1), on[f, 1])
            for ax in range(2):
                ent(new_row(-tc.max_angle_rad, tc.max_angle_rad), self._xi(k, ITH + ax), 1.0)
                ent(new_row(-tc.max_rate_rad_s, tc.max_rate_rad_s), self._xi(k, IW + ax), 1.0)
            # the canal hinge: sigma >= |w - x| - fraction thr, sigma >= 0
            for ax in self.hinge_axes:
                b = m.canal_hinge_fraction * self.thr_rate[ax]
                ci = self._ci(k, ax)
                for sgn in (1.0, -1.0):
                    r = new_row(-b, inf)
                    ent(r, ci, 1.0)
                    ent(r, self._xi(k, IW + ax), sgn)
                    ent(r, self._xi(k, self.icx + ax), -sgn)
                ent(new_row(0.0, inf), ci, 1.0)
        # jerk: along the force direction of each stage (from the previous plan) and across
        # it, the coefficients set per solve (:meth:`_jerk_rows`)
        # (mca.jerk_along_force; else the octagon of the crawl bound)
        self.jerk_entries: list[tuple[int, int, int, int, int]] = []  # row col kind comp k
        along = jerk_along(m)
        self.wheels = jerk_wheels_on(m)
        self.oct0_rows: list[int] = []
        self.wheel_rows: list[int] = []
        self.wheel_entries: list[tuple[int, int, int, int, int]] = []  # row col kind comp k
        nw = (n if m.jerk_wheels_stages == 0 else min(n, m.jerk_wheels_stages)) \
            if self.wheels else 0
        self.wheel_stages = nw
        self.jerk_rows = np.empty((n, 2 if along else 0), dtype=np.int64)
        for k in range(n):
            for kind in range(2 if along else 0):
                b = lim.jerk_m_s3 * od
                r = new_row(-b, b)
                self.jerk_rows[k, kind] = r
                for comp in range(2):
                    ent(r, self._ui(k, comp), 1.0)  # placeholder, set per solve
                    self.jerk_entries.append((r, self._ui(k, comp), kind, comp, k))
            for f in range(0 if along else half):
                b = lim.jerk_m_s3 * od
                r = new_row(-b, b)
                ent(r, self._ui(k, 0), on[f, 0])
                ent(r, self._ui(k, 1), on[f, 1])
                if k < nw:
                    self.oct0_rows.append(r)
            # mca.jerk_along_wheels: the jerk of the first nw stages along the wheels' common
            # direction and across it, coefficients and bounds set per solve (:meth:`_wheel_rows`)
            for kind in range(2 if k < nw else 0):
                b = max(lim.jerk_along_m_s3, lim.jerk_m_s3)
                r = new_row(-b, b)
                self.wheel_rows.append(r)
                for comp in range(2):
                    ent(r, self._ui(k, comp), 1.0)  # placeholder, set per solve
                    self.wheel_entries.append((r, self._ui(k, comp), kind, comp, k))
            for ax in range(2):
                ent(new_row(-tc.max_acc_rad_s2, tc.max_acc_rad_s2), self._ui(k, 2 + ax), 1.0)
        # the rest deadband's epigraph: t >= |a| per node and axis (mca.w_rest_l1), the
        # last rows and variables, so that the QP without them is the leading block
        self.nrow_base = row[0]
        self.nz_base = nz - (2 * n if self.l1 else 0)
        for k in range(1, n + 1) if self.l1 else ():
            for ax in range(2):
                for sgn in (1.0, -1.0):
                    r = new_row(0.0, inf)
                    ent(r, self._ti(k, ax), 1.0)
                    ent(r, self._xi(k, IA + ax), sgn)
        nrow = row[0]
        # variables scaled to their typical size (x = D x~): the ADMM iterations converge in
        # a few tens of steps instead of hundreds (the raw weights span ~1e8)
        typical = np.empty(self.nx)
        typical[IP:IP + 2] = max(m.hall_radius_m, m.hall_x_m, m.hall_y_m)
        typical[IV:IV + 2] = 3.0
        typical[IA:IA + 2] = lim.accel_m_s2
        typical[ITH:ITH + 2] = tc.max_angle_rad
        typical[IW:IW + 2] = tc.max_rate_rad_s
        typical[IZX:IZX + 2] = typical[IZY:IZY + 2] = (1.0, 3.5)
        if self.lag:
            typical[IAA:IAA + 2] = lim.accel_m_s2
        if self.canal:
            typical[self.icx:self.icx + 2] = tc.max_rate_rad_s
        dscale = np.ones(nz)
        for k in range(n + 1):
            dscale[self._xi(k, 0):self._xi(k, 0) + self.nx] = typical
        for k in range(n):
            dscale[self._ui(k, 0):self._ui(k, 0) + 2] = lim.jerk_m_s3
            dscale[self._ui(k, 2):self._ui(k, 2) + 2] = tc.max_acc_rad_s2
        if self.hinge:
            self.hinge_idx = np.arange(self._ci(1, self.hinge_axes[0]),
                                       self._ci(n, self.hinge_axes[-1]) + 1)
            dscale[self.hinge_idx] = tc.max_rate_rad_s
        if self.l1:
            dscale[self._ti(1, 0):self._ti(n, 1) + 1] = lim.accel_m_s2
            self.l1_idx = np.arange(self._ti(1, 0), self._ti(n, 1) + 1)
            # per unit weight: h_k per node and axis, in the scaled variables
            self.l1_q = np.repeat(hs, 2) * lim.accel_m_s2
        self.dscale = dscale
        dm = sp.diags(dscale)
        self.P = sp.csc_matrix(sp.triu(dm @ self.P @ dm))
        self.q = self.q * dscale
        av = [v * dscale[col] for v, col in zip(av, ac, strict=True)]
        a = sp.csc_matrix(sp.coo_matrix((av, (ar, ac)), shape=(nrow, nz)))
        a.sort_indices()
        self.A = a
        self.l = np.asarray(lo, dtype=np.float64)
        self.u = np.asarray(hi, dtype=np.float64)

        def positions(entries: list[tuple[int, int, int, Any, int]], a: Any = a
                      ) -> NDArray[np.int64]:
            """Where the (row, col, ...) entries sit in a.data (column-major)."""
            idx = np.empty(len(entries), dtype=np.int64)
            for e, (r, col, *_) in enumerate(entries):
                start, stop = a.indptr[col], a.indptr[col + 1]
                pos = start + int(np.searchsorted(a.indices[start:stop], r))
                if a.indices[pos] != r:
                    raise AssertionError("varying entry not found in the QP matrix")
                idx[e] = pos
            return idx

        self.psi_idx = positions(self.psi_entries)
        self.psi_kind = np.array([e[2] for e in self.psi_entries], dtype=np.int64)
        self.psi_scale = np.array([e[3] * dscale[e[1]] for e in self.psi_entries])
        self.psi_stage = np.array([e[4] for e in self.psi_entries], dtype=np.int64)
        self.jerk_idx = positions(self.jerk_entries)  # type: ignore[arg-type]
        self.jerk_kind = np.array([e[2] for e in self.jerk_entries])
        self.jerk_comp = np.array([e[3] for e in self.jerk_entries])
        self.jerk_stage = np.array([e[4] for e in self.jerk_entries])
        self.jerk_scale = np.array([dscale[e[1]] for e in self.jerk_entries])
        self.lag_idx = positions(self.lag_entries)  # type: ignore[arg-type]
        le = np.array([e[2:6] for e in self.lag_entries], dtype=np.int64).reshape(-1, 4)
        self.lag_kind, self.lag_out, self.lag_src, self.lag_stage = le.T
        self.lag_scale = np.array([e[6] * dscale[e[1]] for e in self.lag_entries])
        self.wheel_idx = positions(self.wheel_entries)  # type: ignore[arg-type]
        self.wheel_kind = np.array([e[2] for e in self.wheel_entries], dtype=np.int64)
        self.wheel_comp = np.array([e[3] for e in self.wheel_entries], dtype=np.int64)
        self.wheel_scale = np.array([dscale[e[1]] for e in self.wheel_entries])
        self.oct0 = np.array(self.oct0_rows, dtype=np.int64)
        self.oct0_bound = np.asarray(hi, dtype=np.float64)[self.oct0]  # the crawl octagon
        self.wheel_r = np.array(self.wheel_rows, dtype=np.int64)
        self.var_idx = np.concatenate((self.psi_idx, self.lag_idx, self.jerk_idx,
                                       self.wheel_idx))
        # the same entries in the leading block (the QP without the rest deadband)
        base = a[:self.nrow_base, :self.nz_base]
        self.var_idx_base = np.concatenate([positions(e, base) for e in (  # type: ignore[arg-type]
            self.psi_entries, self.lag_entries, self.jerk_entries, self.wheel_entries)])

    # ---- per solve -----------------------------------------------------------------------
    def _state(self, cs: FloatArray, x_true: FloatArray) -> tuple[float, float, float, float,
                                                                  float]:
        """(px, py, vx, vy, psi) the controller's state source gives at this step."""
        if self.source == StateSource.OBSERVER:
            z = cs[CS.OBS_Z:CS.OBS_Z + 5]  # px, py, vx, vy, psi (layout.CS)
            return float(z[0]), float(z[1]), float(z[2]), float(z[3]), float(z[4])
        if self.source == StateSource.IDEAL:
            return (float(x_true[X.POS_X]), float(x_true[X.POS_Y]), float(x_true[X.VEL_X]),
                    float(x_true[X.VEL_Y]), float(x_true[X.PSI]))
        return (float(cs[CS.PX_EST]), float(cs[CS.PY_EST]), float(cs[CS.VX_EST]),
                float(cs[CS.VY_EST]), float(cs[CS.PSI_EST]))

    def _prediction(self, k0: int, psi: float) -> tuple[FloatArray, FloatArray]:
        """Vehicle specific force per stage (N, 2) (stage averages, platform frame) and the
        platform heading per stage (N,)."""
        kmax = self.f_veh.shape[0]
        if self.preview:
            starts = np.minimum(k0 + self.offsets[:-1], kmax - 1)
            stops = np.minimum(k0 + self.offsets[1:], kmax)
            cnt = np.maximum(stops - starts, 1)[:, None]
            f = (self.f_cum[stops] - self.f_cum[starts]) / cnt
            mid = np.minimum(k0 + self.offsets[:-1] + self.steps // 2, kmax - 1)
            heading = psi + (self.yaw[mid] - self.yaw[min(k0, kmax - 1)])
            return f, heading
        tau = self.control.mca.prediction_decay_s
        t = (self.offsets[:-1] + 0.5 * self.steps) * self.dt
        decay = np.exp(-t / tau) if tau > 0 else np.ones(self.n)
        kc = min(k0, kmax - 1)
        f0 = self.f_veh[kc][None, :]
        tr = self.control.mca.prediction_trend_s
        kb = max(0, kc - self.period)
        if tr > 0.0 and kc > kb:
            # the onset in progress goes on: the force's rate over the last solve period
            # (causal), carried with the saturation time tr, then the whole decays
            rate = (self.f_veh[kc] - self.f_veh[kb]) / ((kc - kb) * self.dt)
            f0 = f0 + rate[None, :] * (tr * (1.0 - np.exp(-t / tr)))[:, None]
        f = f0 * decay[:, None]
        r = self.yaw_rate[kc]
        heading = psi + (r * tau * (1.0 - decay) if tau > 0 else r * t)
        return f, heading

    def _classical_q(self, f: FloatArray, heading: FloatArray, p0: FloatArray, v0: FloatArray,
                     th0: FloatArray, w0: FloatArray) -> FloatArray:
        """The QP's linear cost with the classical MCA's plan as the target of the
        ``mca.w_classical`` terms: ``w (x - x_cl)^2 = w x^2 - 2 w x_cl x + const``."""
        c = self.control
        a_cl = np.empty((self.n, 2))
        th_cl = np.empty((self.n, 2))
        classical_rollout(np.ascontiguousarray(f), np.ascontiguousarray(heading),
                          np.ascontiguousarray(self.hs, dtype=np.float64), p0, v0,
                          np.ascontiguousarray(th0), np.ascontiguousarray(w0), GRAVITY_M_S2,
                          float(c.tilt.enabled), c.tilt.max_rate_rad_s, c.tilt.max_acc_rad_s2,
                          c.tilt.max_angle_rad, 1.0 / c.washout.tau_v_s,
                          1.0 / c.washout.tau_d_s ** 2, c.mca.classical_substep_s, a_cl, th_cl)
        q = self.q0.copy()
        for k in range(1, self.n + 1):
            for ax in range(2):
                ia = self._xi(k, IA + ax)
                it = self._xi(k, ITH + ax)
                q[ia] -= 2.0 * self.cls_w[k - 1, ax] * a_cl[k - 1, ax] * self.dscale[ia]
                q[it] -= 2.0 * self.cls_w[k - 1, 2 + ax] * th_cl[k - 1, ax] * self.dscale[it]
        return q

    def tracking_lag(self, vx: float, vy: float) -> tuple[FloatArray, float]:
        """(unit velocity direction (2,), lag [s]) of the base's delivered acceleration
        across its velocity: ``sigma_alpha / |v|`` (the tire's force build-up over its
        relaxation length), at most ``mca.tracking_lag_max_s``; below
        ``mc.standstill_speed_m_s`` (where the wheels turn to the force, not the velocity)
        faded linearly to 0 at rest, so the model has no step at that speed."""
        speed = math.hypot(vx, vy)
        m = self.control.mca
        v_st = self.control.mc.standstill_speed_m_s
        if speed < 1e-3:
            return np.array([1.0, 0.0]), 0.0
        e = np.array([vx, vy]) / speed
        if speed < v_st:
            return e, min(self.sigma_m / v_st, m.tracking_lag_max_s) * speed / v_st
        return e, min(self.sigma_m / speed, m.tracking_lag_max_s)

    def _lag_values(self, heading: FloatArray, e: FloatArray, tau: float) -> FloatArray:
        """The entries of ``mca.tracking_lag`` (order of ``lag_entries``). The delivered
        acceleration a_d follows the command a + j t (a ramp over the stage of length h) at
        once along the velocity direction e (projector P = e e') and with the lag tau across
        it (Q = I - P): with alpha = exp(-h / tau), beta = tau (1 - alpha) / h, exactly
        ``a_d(h) = (alpha Q) a_d + (P + (1 - alpha) Q) a + (h P + (h - tau (1 - alpha)) Q) j``
        and its stage average ``(beta Q) a_d + (P + (1 - beta) Q) a + (h/2 P + (h/2 - tau +
        tau beta) Q) j``, which the otolith rows take turned by R(-psi_k). tau = 0: a_d = a."""
        n = self.n
        pm = np.outer(e, e)
        qm = np.eye(2) - pm
        h = self.hs
        alpha = np.exp(-h / tau) if tau > 0 else np.zeros(n)
        beta = tau * (1.0 - alpha) / h
        mats = np.empty((6, n, 2, 2))
        mats[0] = beta[:, None, None] * qm
        mats[1] = pm + (1.0 - beta)[:, None, None] * qm
        mats[2] = (h / 2)[:, None, None] * pm + (h / 2 - tau + tau * beta)[:, None, None] * qm
        mats[3] = alpha[:, None, None] * qm
        mats[4] = pm + (1.0 - alpha)[:, None, None] * qm
        mats[5] = h[:, None, None] * pm + (h - tau * (1.0 - alpha))[:, None, None] * qm
        c, sn = np.cos(heading), np.sin(heading)
        rot = np.stack((np.stack((c, sn), axis=1), np.stack((-sn, c), axis=1)), axis=1)
        mats[:3] = np.einsum("kij,mkjl->mkil", rot, mats[:3])  # R(-psi_k) M
        return mats[self.lag_kind, self.lag_stage, self.lag_out, self.lag_src] * self.lag_scale

    def _force_directions(self, k0: int) -> FloatArray:
        """(N, 2) the base acceleration the previous plan has at each new stage's middle
        (the current command without one): the direction the wheels' forces point."""
        mid = self.offsets[:-1] + self.steps / 2
        if self.plan is None:
            return np.tile(self.a_cmd, (self.n, 1))
        t = mid + (k0 - self.plan_k)
        nodes = self.plan[:(self.n + 1) * self.nx].reshape(self.n + 1, self.nx)
        return np.column_stack((np.interp(t, self.offsets, nodes[:, IA]),
                                np.interp(t, self.offsets, nodes[:, IA + 1])))

    def _unit(self, acc: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        norm = np.hypot(acc[:, 0], acc[:, 1])
        known = norm >= self.limits.force_direction_m_s2
        e = np.where(known[:, None], acc / np.maximum(norm, 1e-12)[:, None],
                     np.array([math.sqrt(0.5), math.sqrt(0.5)]))
        return e, known

    def _jerk_coefficients(self, acc: FloatArray) -> FloatArray:
        """The jerk rows' entries: (e_x, e_y) along the force, (-e_y, e_x) across it."""
        e, _ = self._unit(acc)
        coef = np.stack((np.stack((e[:, 0], e[:, 1]), axis=1),
                         np.stack((-e[:, 1], e[:, 0]), axis=1)), axis=1)  # (N, kind, comp)
        return coef[self.jerk_stage, self.jerk_kind, self.jerk_comp] * self.jerk_scale

    def _jerk_bounds(self, acc: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(N, 2) bounds of the jerk rows: along a known force direction the tire's build-up
        rate, across it the MC's crawl bound; without a direction (a force below the hold
        force) the crawl bound on both (a square inside its circle)."""
        _, known = self._unit(acc)
        lim = self.limits
        slow = lim.jerk_m_s3
        b = np.empty((self.n, 2))
        b[:, 0] = np.where(known, max(lim.jerk_along_m_s3, slow), slow / math.sqrt(2.0))
        b[:, 1] = np.where(known, slow, slow / math.sqrt(2.0))
        return -b, b

    def wheel_direction(self, psi: float, x_true: FloatArray) -> FloatArray | None:
        """The wheels' common rolling direction (earth frame, unit; sign free), or None if
        they do not share one: every wheel (heading psi + measured steer angle, modulo pi)
        within ``asin(crawl bound / along bound)`` of their mean, the misalignment at which a
        jerk at the along bound has the crawl bound across a wheel."""
        lim = self.limits
        tol = math.asin(min(1.0, lim.jerk_m_s3 / max(lim.jerk_along_m_s3, lim.jerk_m_s3)))
        ang = psi + np.asarray(x_true[X.DELTA:X.DELTA + 3], dtype=np.float64)
        c2 = float(np.mean(np.cos(2.0 * ang)))
        s2 = float(np.mean(np.sin(2.0 * ang)))
        mean = 0.5 * math.atan2(s2, c2)  # the mean axis (angles doubled: sign free)
        dev = np.abs(np.angle(np.exp(2j * (ang - mean)))) / 2.0
        if float(dev.max()) > tol:
            return None
        return np.array([math.cos(mean), math.sin(mean)])

    def _wheel_rows(self, e: FloatArray | None, lo: FloatArray, hi: FloatArray) -> FloatArray:
        """``mca.jerk_along_wheels``: with the wheels sharing the direction e, the first
        stage's jerk along e up to the tire's build-up rate (the hub torque changes a force
        along the wheels, no steering) and across it up to the crawl bound, the octagon opened
        to the along bound; else the crawl octagon and the two rows open. Sets the bounds,
        returns the rows' entries (order of ``wheel_entries``)."""
        lim = self.limits
        fast = max(lim.jerk_along_m_s3, lim.jerk_m_s3)
        if e is None:  # the two rows at the along bound, outside the crawl octagon
            lo[self.oct0], hi[self.oct0] = -self.oct0_bound, self.oct0_bound
            lo[self.wheel_r], hi[self.wheel_r] = -fast, fast
            e = np.array([1.0, 0.0])
        else:
            self.stats.wheel_aligned_solves += 1
            scale = fast / lim.jerk_m_s3
            lo[self.oct0], hi[self.oct0] = -self.oct0_bound * scale, self.oct0_bound * scale
            b = np.tile(np.array([fast, lim.jerk_m_s3]), self.wheel_stages)
            lo[self.wheel_r], hi[self.wheel_r] = -b, b
        coef = np.array([[e[0], e[1]], [-e[1], e[0]]])  # (kind, comp)
        return coef[self.wheel_kind, self.wheel_comp] * self.wheel_scale

    def _observe_start(self, k0: int, sim_f0: FloatArray) -> None:
        if not self.z_started:
            e0 = self.f_veh[k0] - sim_f0
            for ax in range(2):
                self.z[ax] = self.oto_dt.steady_state(float(e0[ax]))
            self.z_started = True

    def rest_weight(self, vx: float, vy: float) -> float:
        """The rest deadband's weight at the base's speed (``mca.w_rest_l1``): full at rest,
        fading linearly to 0 at ``mc.standstill_speed_m_s``, above which the wheels turn to
        the demanded force at any size."""
        v_st = self.control.mca.rest_speed_m_s
        fade = max(0.0, 1.0 - math.hypot(vx, vy) / v_st)
        return float(self.control.mca.w_rest_l1) * fade

    def fill(self, k0: int, k1: int, cs: FloatArray, x_true: FloatArray) -> None:
        """Plan at step ``k0`` (controller state ``cs``, plant state ``x_true``) and write the
        demand rows k0..k1-1 of the reference array."""
        if not self.z_started:
            tilt = np.array([cs[CS.TILT_X], cs[CS.TILT_Y]])
            self._observe_start(k0, GRAVITY_M_S2 * np.sin(tilt))
        px, py, vx, vy, psi = self._state(cs, x_true)
        th = np.array([cs[CS.TILT_X], cs[CS.TILT_Y]])
        w = np.array([cs[CS.TILT_X_RATE], cs[CS.TILT_Y_RATE]])
        x0 = np.array([px, py, vx, vy, self.a_cmd[0], self.a_cmd[1], th[0], th[1], w[0], w[1],
                       self.z[0, 0], self.z[0, 1], self.z[1, 0], self.z[1, 1]]
                      + ([self.a_meas[0], self.a_meas[1]] if self.lag else [])
                      + ([self.xc[0], self.xc[1]] if self.canal else []))
        f, heading = self._prediction(k0, psi)
        cps, sps = np.cos(heading), np.sin(heading)
        # R(-psi): row 0 (x) = [c, s], row 1 (y) = [-s, c]; kind = axis * 2 + source
        coef = np.stack((cps, sps, -sps, cps), axis=1)  # (N, 4)
        ax_vals = coef[self.psi_stage, self.psi_kind] * self.psi_scale
        if self.lag:
            e, tau = self.tracking_lag(vx, vy)
            ax_vals = np.concatenate((ax_vals, self._lag_values(heading, e, tau)))
        if self.along:
            acc = self._force_directions(k0)
            ax_vals = np.concatenate((ax_vals, self._jerk_coefficients(acc)))
        lo = self.l
        hi = self.u
        lo[self.rows_init:self.rows_init + self.nx] = x0
        hi[self.rows_init:self.rows_init + self.nx] = x0
        bd = self.bd_st
        rhs = -np.column_stack((bd[:, 0] * f[:, 0], bd[:, 1] * f[:, 0], bd[:, 0] * f[:, 1],
                                bd[:, 1] * f[:, 1]))
        lo[self.oto_rows] = rhs
        hi[self.oto_rows] = rhs
        if self.along:
            lo[self.jerk_rows], hi[self.jerk_rows] = self._jerk_bounds(acc)
        if self.wheels:  # only while the base crawls (mca.jerk_wheels_max_speed_m_s)
            vmax = self.control.mca.jerk_wheels_max_speed_m_s
            slow = vmax <= 0.0 or math.hypot(vx, vy) < vmax
            ax_vals = np.concatenate((ax_vals, self._wheel_rows(
                self.wheel_direction(psi, x_true) if slow else None, lo, hi)))
        t0 = time.perf_counter()
        c0 = time.thread_time()
        q = self._classical_q(f, heading, np.array([px, py]), np.array([vx, vy]), th, w) \
            if self.w_cls > 0.0 else None
        backend, nz, nr = self.backend, self.nz, lo.shape[0]
        gate_v = self.control.mca.canal_hinge_speed_m_s
        if self.hinge and gate_v > 0.0:  # the hinge fades in from gate_v to 2 gate_v
            gate = min(1.0, max(0.0, math.hypot(vx, vy) / gate_v - 1.0))
            if q is None:
                q = self.q0.copy()
            q[self.hinge_idx] = gate * self.q0[self.hinge_idx]
        if self.l1 and self.rest_weight(vx, vy) > 0.0:  # the rest deadband: its linear cost
            if q is None:
                q = self.q0.copy()
            q[self.l1_idx] = self.rest_weight(vx, vy) * self.l1_q
            self.stats.rest_deadband_solves += 1
        elif self.l1:  # the QP without it
            backend, nz, nr = self.backend_base, self.nz_base, self.nrow_base
            q = None if q is None else q[:nz]
        cold = id(backend) not in self.used
        self.used.add(id(backend))
        ok, x, iters = backend.solve(lo[:nr], hi[:nr], ax_vals, cold, q)
        self.stats.solve_cpu_s.append(time.thread_time() - c0)
        self.stats.solve_times_s.append(time.perf_counter() - t0)
        self.stats.solves += 1
        self.stats.iterations.append(iters)
        if x is not None and x.shape[0] != nz:
            raise AssertionError(("solution size", x.shape))
        ok = ok and x is not None and bool(np.all(np.isfinite(x)))
        if ok:
            assert x is not None
            self.stats.solved += 1
            self.plan = x * self.dscale[:nz]
            self.plan_k = k0
            slack = self.plan[self._si(1):self._si(self.n) + 1]
            self.stats.slack_max_m = max(self.stats.slack_max_m, float(slack.max()))
        elif self.plan is not None and k1 - self.plan_k <= self.hold_steps:
            self.stats.fallback_shifted += 1
        else:
            self.stats.fallback_classical += 1
            self.plan = None
            self.refs[k0:k1, REF.MPC_ON] = 0.0
            return
        assert self.plan is not None
        # the stage of the plan that holds now (0 after a solve, later ones in a fall back)
        stage = min(self.n - 1, int(np.searchsorted(self.offsets, k0 - self.plan_k,
                                                    side="right")) - 1)
        ui = self._ui(stage, 0)
        p = self.plan
        tc = self.control.tilt
        apply_plan(self.refs, k0, k1, float(p[ui]), float(p[ui + 1]), float(p[ui + 2]),
                   float(p[ui + 3]), self.a_cmd, th, w, self.limits.accel_m_s2,
                   tc.max_acc_rad_s2, tc.max_rate_rad_s, tc.max_angle_rad, self.dt)
        if not self.preview and self.control.mca.onset_passthrough:
            self._pass_onset(k0, k1, psi)

    def _pass_onset(self, k0: int, k1: int, psi: float) -> None:
        """Without preview: add to the planned acceleration, per step, what the vehicle's
        specific force has changed since the solve (the onset the plan could not know),
        turned into the earth frame; the next solve starts from the acceleration so reached
        (and predicts from the new value)."""
        kmax = self.f_veh.shape[0]
        kk = np.minimum(np.arange(k0, k1), kmax - 1)
        t = (kk - k0) * self.dt
        tau = self.control.mca.prediction_decay_s
        decay = np.exp(-t / tau) if tau > 0 else np.ones(t.shape[0])
        k0c = min(k0, kmax - 1)
        resid = self.f_veh[kk] - self.f_veh[k0c][None, :]  # the change since the solve
        r = self.yaw_rate[k0c]
        heading = psi + (r * tau * (1.0 - decay) if tau > 0 else r * t)
        c, sn = np.cos(heading), np.sin(heading)
        ex = c * resid[:, 0] - sn * resid[:, 1]
        ey = sn * resid[:, 0] + c * resid[:, 1]
        self.refs[k0:k1, REF.MPC_AX_E] += ex
        self.refs[k0:k1, REF.MPC_AY_E] += ey
        # the next solve starts from it: scaled into the QP's acceleration octagon, so that
        # holding it is feasible whatever the jerk bound
        a = self.a_cmd + np.array([ex[-1], ey[-1]])
        on, od = _octagon()
        reach = float(np.max(on @ a)) / (self.limits.accel_m_s2 * od)
        self.a_cmd[:] = a / reach if reach > 1.0 else a

    def observe(self, k0: int, k1: int, outputs: NDArray[np.floating],
                diagnostics: NDArray[np.floating]) -> None:
        """Advance the otolith error state over the steps the loop just ran (the driver's
        specific force as ``SimulationResult.perceived``); after a classical fall back, take
        the commanded acceleration from the loop's demand."""
        g = GRAVITY_M_S2
        ys = outputs[k0:k1]
        ds = diagnostics[k0:k1]
        sim_x = ys[:, Y.AX_TRUE].astype(np.float64) + g * np.sin(
            ds[:, D.TILT_X].astype(np.float64))
        sim_y = ys[:, Y.AY_TRUE].astype(np.float64) + g * np.sin(
            ds[:, D.TILT_Y].astype(np.float64))
        out = np.empty(k1 - k0)
        scratch = np.empty(2)
        for ax, sim in ((0, sim_x), (1, sim_y)):
            e = np.ascontiguousarray(self.f_veh[k0:k1, ax] - sim)
            _run_model(self.oto_dt.ad, self.oto_dt.bd, self.oto_dt.c, e, self.z[ax], scratch,
                       out)
        if self.canal:  # the canals' long lag over the applied tilt rates (per step)
            tilt = np.column_stack((ds[:, D.TILT_X], ds[:, D.TILT_Y])).astype(np.float64)
            prev = tilt[:1] if self.tilt_last is None else self.tilt_last[None, :]
            rates = np.diff(np.vstack((prev, tilt)), axis=0) / self.dt
            for ax in range(2):
                ee = math.exp(-self.dt / self.tau_canal[ax])
                xc = float(self.xc[ax])
                for wv in rates[:, ax]:
                    xc = ee * xc + (1.0 - ee) * float(wv)
                self.xc[ax] = xc
            self.tilt_last = tilt[-1].copy()
        if self.lag:  # the delivered acceleration (the last 5 ms), earth frame
            axm = float(np.mean(ys[-5:, Y.AX_TRUE]))
            aym = float(np.mean(ys[-5:, Y.AY_TRUE]))
            psi_m = float(ds[-1, D.PSI_EST])
            cm, sm = math.cos(psi_m), math.sin(psi_m)
            self.a_meas = np.array([cm * axm - sm * aym, sm * axm + cm * aym])
        if self.refs[k1 - 1, REF.MPC_ON] == 0.0:
            axb = float(ds[-1, D.AX_DEM])
            ayb = float(ds[-1, D.AY_DEM])
            psi = float(ds[-1, D.PSI_EST])
            c, s = math.cos(psi), math.sin(psi)
            self.a_cmd = np.array([c * axb - s * ayb, s * axb + c * ayb])

    def summary(self) -> dict[str, Any]:
        return self.stats.as_dict(self.preview, self.period * self.dt, self.h, self.n,
                                  self.limits, self.backend.name)
