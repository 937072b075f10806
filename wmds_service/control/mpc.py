"""Model-predictive motion cueing in the hall (``mca.mode = mpc``; beyond the paper).

The classical MCA (:mod:`.cueing`) tilts at its rate limits toward ``asin(a / g)`` and washes
the base out with fixed gains, whatever the hall allows. This MCA plans, every
``mca.solve_period_s``, the base's earth-frame acceleration and the cabin tilt over a horizon
so that what the driver *perceives* (the otolith model of :mod:`wmds_service.perception` on
the specific force, the canals' mid band on the tilt rates) follows what the vehicle's driver
perceives, inside the hall and the platform's capability. The plan is a sparse QP solved by
OSQP, warm-started from the previous solve; the compiled loop applies it per 1 ms step through
the reference rows (``REF.MPC_*``, :func:`.cueing.mpc_demand`), so the motion control behind
it is the same as for the classical MCA.

Formulation (``h = mca.step_s``, ``N = horizon_s / h`` stages, heading known per stage):

* state (14): base position p, velocity v, acceleration a (earth frame, 2 each), tilt angles
  theta = (tilt_x, tilt_y) and rates w (platform frame), and the otolith model's state (2 per
  axis) driven by the *error* f_vehicle - f_simulator (the model is linear, so this is the
  difference of the two perceived signals);
* input (4): jerk j (earth frame), tilt acceleration u; each held over a stage;
* the simulator's specific force, averaged over a stage, platform frame:
  ``R(-psi_k) (a + h/2 j) + g (theta + h/2 w + h^2/6 u)`` (``sin theta ~ theta``: 0.7 % at
  0.2 rad); psi_k the platform heading, which follows the vehicle's (yaw is passed in full),
  so the model is linear time-varying and only these coefficients change between solves;
* cost (per stage, times h): w_perceived (C z)^2 / thr^2 per axis, w_tilt_rate w^2 / thr^2
  (roll, pitch), w_tilt |theta|^2, washout w_p |p|^2 + w_v |v|^2, terminal W_p |p_N|^2 +
  W_v |v_N|^2, w_j |j|^2, w_u |u|^2, the hall slack w_s (s + s^2);
* constraints: the hall (circle: an inscribed ``hall_faces``-gon; rectangle: its 4 sides) less
  ``hall_margin_m``, softened by one slack per stage; |a| and |j| in an inscribed octagon of the
  platform limits (:func:`platform_limits`); |theta| <= tilt.max_angle_rad, |w| <=
  tilt.max_rate_rad_s, |u| <= tilt.max_acc_rad_s2 per axis (paper §3.1 thresholds).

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
OCTAGON = 8  # faces of the acceleration / jerk polygons


@dataclass(frozen=True, slots=True)
class PlatformLimits:
    """What the platform can give, from the plant parameters (:func:`platform_limits`)."""

    accel_friction_m_s2: float  # mu_lim g: every wheel at the friction cap (sum Fz = m g)
    accel_motor_m_s2: float  # 3 T_max / (r m): every hub motor at its torque limit
    force_rate_1_s: float  # v_low / sigma_alpha: the tire's force build-up rate
    accel_m_s2: float  # what the MPC may use: fraction x min of the two
    jerk_m_s3: float  # accel x force rate


def platform_limits(plant: PlantParams, control: ControlParams) -> PlatformLimits:
    """The acceleration and jerk the MPC may demand.

    Acceleration: the three tires give at most ``mu_lim Fz_i`` each, and the wheel loads sum to
    ``m g`` whatever the load transfer, so an equal-utilisation allocation (the MC's) reaches
    ``mu_lim g``; the hub motors give ``3 T_max / (r_loaded m)``. Jerk: a tire's force follows
    its slip with the lag ``sigma_alpha / v`` (relaxation length at the static load); at the
    low-speed band ``mc.low_speed_m_s`` (the hall speeds) the force changes at most at
    ``a v_low / sigma_alpha``. Both times ``mca.capability_fraction`` (the rest is kept for the
    yaw acceleration, the PI's corrections and the load transfer).
    """
    g = GRAVITY_M_S2
    a_fric = control.mc.friction_limit * g
    r = static_loaded_radius_m(plant)
    a_motor = 3.0 * plant.drive_motor.max_hub_torque_nm / (r * plant.mass.total_mass_kg)
    tire = load_plant_tire(plant)
    _, sigma_alpha = tire_relaxation_lengths(tire.as_array(), plant.static_wheel_load_n)
    rate = control.mc.low_speed_m_s / sigma_alpha
    a = control.mca.capability_fraction * min(a_fric, a_motor)
    return PlatformLimits(accel_friction_m_s2=a_fric, accel_motor_m_s2=a_motor,
                          force_rate_1_s=rate, accel_m_s2=a, jerk_m_s3=a * rate)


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

    def as_dict(self, preview: bool, period_s: float, step_s: float, horizon_n: int,
                limits: PlatformLimits) -> dict[str, Any]:
        return {
            "mode": "mpc", "preview": preview, "solve_period_s": period_s, "step_s": step_s,
            "horizon_steps": horizon_n, "solves": self.solves, "solved": self.solved,
            "fallback_shifted": self.fallback_shifted,
            "fallback_classical": self.fallback_classical,
            "solve_time_ms": _distribution(self.solve_times_s),
            "solve_cpu_ms": _distribution(self.solve_cpu_s),
            "iterations_mean": float(np.mean(self.iterations)) if self.iterations else 0.0,
            "hall_slack_max_m": self.slack_max_m,
            "accel_limit_m_s2": limits.accel_m_s2, "jerk_limit_m_s3": limits.jerk_m_s3,
        }


def vehicle_specific_force(reference: Any) -> FloatArray:
    """(n_samples, 2) the vehicle's specific force in its frame, as the perception metrics
    take it (:func:`wmds_service.perception.stimuli`): (ax - g sin pitch, ay + g sin roll)."""
    g = GRAVITY_M_S2
    return np.column_stack((
        np.asarray(reference.ax_m_s2, dtype=np.float64) - g * np.sin(reference.pitch_rad),
        np.asarray(reference.ay_m_s2, dtype=np.float64) + g * np.sin(reference.roll_rad)))


class CueingMpc:
    """The model-predictive MCA of one run (module docstring). ``fill`` plans and writes the
    demand rows of the next period before the loop runs it; ``observe`` reads what the loop
    did (the driver's actual specific force) after it."""

    def __init__(self, refs: FloatArray, vehicle_f: FloatArray, plant: PlantParams,
                 control: ControlParams, perception: PerceptionParams | None = None,
                 solver_factory: Any = None) -> None:
        import osqp
        import scipy.sparse as sp

        self._osqp = osqp
        m = control.mca
        self.control = control
        self.dt = plant.solver.dt_s
        self.h = m.step_s
        self.n = max(2, int(round(m.horizon_s / m.step_s)))
        self.period = max(1, int(round(m.solve_period_s / self.dt)))
        self.preview = bool(m.preview)
        self.refs = refs
        self.source = control.mc.state_source
        self.limits = platform_limits(plant, control)
        self.stats = MpcStats()
        self.update_a = True
        perc = perception or load_perception_params()
        self.thr = (perc.threshold.fx_m_s2, perc.threshold.fy_m_s2)
        # canal thresholds: tilt_x renders ax (pitch), tilt_y ay (roll)
        self.thr_rate = (perc.threshold.pitch_rate_rad_s, perc.threshold.roll_rate_rad_s)
        oto = otolith_tf(perc.otolith)
        self.oto_h = discretize_zoh(oto, self.h)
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
        self._build(sp)
        self.solver = (solver_factory or osqp.OSQP)()
        self.solver.setup(self.P, self.q, self.A, self.l, self.u, warm_starting=True,
                          polishing=False, verbose=False, max_iter=int(m.max_iter),
                          eps_abs=m.eps, eps_rel=m.eps, check_termination=5,
                          adaptive_rho=True)

    # ---- QP structure ------------------------------------------------------------------
    def _xi(self, k: int, j: int) -> int:
        return k * NX + j

    def _ui(self, k: int, j: int) -> int:
        return (self.n + 1) * NX + k * NU + j

    def _si(self, k: int) -> int:  # k = 1..N
        return (self.n + 1) * NX + self.n * NU + (k - 1)

    def _build(self, sp: Any) -> None:
        n, h, c = self.n, self.h, self.control
        m = c.mca
        g = GRAVITY_M_S2
        nz = (n + 1) * NX + n * NU + n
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

        co = self.oto_h.c
        for k in range(1, n + 1):
            for ax, base in ((0, IZX), (1, IZY)):
                w = h * m.w_perceived / self.thr[ax] ** 2
                for a_ in range(2):
                    for b_ in range(2):
                        pcost(self._xi(k, base + a_), self._xi(k, base + b_),
                              2.0 * w * co[a_] * co[b_])
                pcost(self._xi(k, IW + ax), self._xi(k, IW + ax),
                      2.0 * h * m.w_tilt_rate / self.thr_rate[ax] ** 2)
                pcost(self._xi(k, ITH + ax), self._xi(k, ITH + ax), 2.0 * h * m.w_tilt)
                wp = h * m.w_position_1_m2 + (m.w_terminal_position_1_m2 if k == n else 0.0)
                wv = h * m.w_velocity_s2_m2 + (m.w_terminal_velocity_s2_m2 if k == n else 0.0)
                pcost(self._xi(k, IP + ax), self._xi(k, IP + ax), 2.0 * wp)
                pcost(self._xi(k, IV + ax), self._xi(k, IV + ax), 2.0 * wv)
            si = self._si(k)
            pcost(si, si, 2.0 * m.w_slack_1_m2)
        for k in range(n):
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
        for j in range(NX):
            ent(new_row(0.0, 0.0), self._xi(0, j), 1.0)
        # dynamics
        ad, bd = self.oto_h.ad, self.oto_h.bd
        self.rows_dyn = row[0]
        self.psi_entries: list[tuple[int, int, int, float, int]] = []  # (row, col, kind, scale, k)
        for k in range(n):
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
                        ent(r, x0 + IA + src, 1.0)  # placeholder, set per solve
                        self.psi_entries.append((r, x0 + IA + src, ax * 2 + src, -bd[i], k))
                        ent(r, u0 + src, 1.0)
                        self.psi_entries.append((r, u0 + src, ax * 2 + src,
                                                 -bd[i] * h / 2, k))
        # the rows of the otolith equations, for the reference term
        self.oto_rows = np.array([[self.rows_dyn + k * NX + 10 + a for a in range(4)]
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
        for k in range(n):
            for f in range(half):
                b = lim.jerk_m_s3 * od
                r = new_row(-b, b)
                ent(r, self._ui(k, 0), on[f, 0])
                ent(r, self._ui(k, 1), on[f, 1])
            for ax in range(2):
                ent(new_row(-tc.max_acc_rad_s2, tc.max_acc_rad_s2), self._ui(k, 2 + ax), 1.0)
        nrow = row[0]
        # variables scaled to their typical size (x = D x~): the ADMM iterations converge in
        # a few tens of steps instead of hundreds (the raw weights span ~1e8)
        typical = np.empty(NX)
        typical[IP:IP + 2] = max(m.hall_radius_m, m.hall_x_m, m.hall_y_m)
        typical[IV:IV + 2] = 3.0
        typical[IA:IA + 2] = lim.accel_m_s2
        typical[ITH:ITH + 2] = tc.max_angle_rad
        typical[IW:IW + 2] = tc.max_rate_rad_s
        typical[IZX:IZX + 2] = typical[IZY:IZY + 2] = (1.0, 3.5)
        dscale = np.ones(nz)
        for k in range(n + 1):
            dscale[self._xi(k, 0):self._xi(k, 0) + NX] = typical
        for k in range(n):
            dscale[self._ui(k, 0):self._ui(k, 0) + 2] = lim.jerk_m_s3
            dscale[self._ui(k, 2):self._ui(k, 2) + 2] = tc.max_acc_rad_s2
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
        # where the heading-dependent entries sit in A.data (column-major)
        idx = np.empty(len(self.psi_entries), dtype=np.int64)
        for e, (r, col, _, _, _) in enumerate(self.psi_entries):
            start, stop = a.indptr[col], a.indptr[col + 1]
            pos = start + int(np.searchsorted(a.indices[start:stop], r))
            if a.indices[pos] != r:
                raise AssertionError("heading entry not found in the QP matrix")
            idx[e] = pos
        self.psi_idx = idx
        self.psi_kind = np.array([e[2] for e in self.psi_entries])
        self.psi_scale = np.array([e[3] * dscale[e[1]] for e in self.psi_entries])
        self.psi_stage = np.array([e[4] for e in self.psi_entries])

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
        n, h = self.n, self.h
        m = int(round(h / self.dt))
        kmax = self.f_veh.shape[0]
        if self.preview:
            starts = np.minimum(k0 + np.arange(n) * m, kmax - 1)
            stops = np.minimum(starts + m, kmax)
            cnt = np.maximum(stops - starts, 1)[:, None]
            f = (self.f_cum[stops] - self.f_cum[starts]) / cnt
            mid = np.minimum(starts + m // 2, kmax - 1)
            heading = psi + (self.yaw[mid] - self.yaw[min(k0, kmax - 1)])
            return f, heading
        tau = self.control.mca.prediction_decay_s
        t = (np.arange(n) + 0.5) * h
        decay = np.exp(-t / tau) if tau > 0 else np.ones(n)
        f = self.f_veh[min(k0, kmax - 1)][None, :] * decay[:, None]
        r = self.yaw_rate[min(k0, kmax - 1)]
        heading = psi + (r * tau * (1.0 - decay) if tau > 0 else r * t)
        return f, heading

    def _observe_start(self, k0: int, sim_f0: FloatArray) -> None:
        if not self.z_started:
            e0 = self.f_veh[k0] - sim_f0
            for ax in range(2):
                self.z[ax] = self.oto_dt.steady_state(float(e0[ax]))
            self.z_started = True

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
                       self.z[0, 0], self.z[0, 1], self.z[1, 0], self.z[1, 1]])
        f, heading = self._prediction(k0, psi)
        cps, sps = np.cos(heading), np.sin(heading)
        # R(-psi): row 0 (x) = [c, s], row 1 (y) = [-s, c]; kind = axis * 2 + source
        coef = np.stack((cps, sps, -sps, cps), axis=1)  # (N, 4)
        ax_vals = coef[self.psi_stage, self.psi_kind] * self.psi_scale
        lo = self.l
        hi = self.u
        lo[self.rows_init:self.rows_init + NX] = x0
        hi[self.rows_init:self.rows_init + NX] = x0
        bd = self.oto_h.bd
        rhs = -np.column_stack((bd[0] * f[:, 0], bd[1] * f[:, 0], bd[0] * f[:, 1],
                                bd[1] * f[:, 1]))
        lo[self.oto_rows] = rhs
        hi[self.oto_rows] = rhs
        t0 = time.perf_counter()
        c0 = time.thread_time()
        if self.update_a:
            self.solver.update(l=lo, u=hi, Ax=ax_vals, Ax_idx=self.psi_idx)
        else:
            self.solver.update(l=lo, u=hi)
        cold = self.stats.solves == 0
        if cold:  # no warm start yet: the first solve may take longer
            self.solver.update_settings(max_iter=10 * int(self.control.mca.max_iter))
        res = self.solver.solve(raise_error=False)
        if cold:
            self.solver.update_settings(max_iter=int(self.control.mca.max_iter))
        self.stats.solve_cpu_s.append(time.thread_time() - c0)
        self.stats.solve_times_s.append(time.perf_counter() - t0)
        self.stats.solves += 1
        status = res.info.status_val
        self.stats.iterations.append(int(res.info.iter))
        if res.x is not None and res.x.shape[0] != self.nz:
            raise AssertionError((status, res.x.shape))
        ok = (status == self._osqp.SolverStatus.OSQP_SOLVED and res.x is not None
              and bool(np.all(np.isfinite(res.x))))
        if ok:
            self.stats.solved += 1
            self.plan = np.array(res.x) * self.dscale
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
        stage = min(self.n - 1, max(0, int((k0 - self.plan_k) * self.dt / self.h)))
        ui = self._ui(stage, 0)
        jerk = self.plan[ui:ui + 2]
        uacc = self.plan[ui + 2:ui + 4]
        self._apply(k0, k1, jerk, uacc, th, w)

    def _apply(self, k0: int, k1: int, jerk: FloatArray, uacc: FloatArray, th: FloatArray,
               w: FloatArray) -> None:
        """Per-step demand rows from the stage inputs: the acceleration ramps with the jerk
        (inside the octagon of the limit), the tilt integrates its acceleration exactly,
        within the tilt limits (braking at the acceleration limit when the angle limit is
        near, the rate clipped at its bound)."""
        tc = self.control.tilt
        dt = self.dt
        a_lim = self.limits.accel_m_s2
        refs = self.refs
        a = self.a_cmd.copy()
        th = th.copy()
        w = w.copy()
        acc_max, rate_max, ang_max = tc.max_acc_rad_s2, tc.max_rate_rad_s, tc.max_angle_rad
        for k in range(k0, k1):
            a = a + jerk * dt
            na = math.hypot(a[0], a[1])
            if na > a_lim:
                a *= a_lim / na
            for ax in range(2):
                u = min(acc_max, max(-acc_max, float(uacc[ax])))
                w_new = min(rate_max, max(-rate_max, w[ax] + u * dt))
                # never faster toward a limit than can stop at it under acc_max (the QP holds
                # this only to its tolerance): cap the rate by sqrt(2 acc room), the room
                # taken after a step at the fastest rate this step can reach
                for sgn in (1.0, -1.0):
                    room = ang_max - sgn * th[ax] - (abs(w[ax]) + acc_max * dt) * dt
                    cap = math.sqrt(2.0 * acc_max * max(0.0, room))
                    if sgn * w_new > cap:
                        w_new = sgn * max(cap, sgn * w[ax] - acc_max * dt)
                th_new = th[ax] + 0.5 * (w[ax] + w_new) * dt
                if abs(th_new) > ang_max:  # within one step of the limit: rest on it
                    th_new = math.copysign(ang_max, th_new)
                    w_new = 0.0
                th[ax] = th_new
                w[ax] = w_new
            refs[k, REF.MPC_ON] = 1.0
            refs[k, REF.MPC_AX_E] = a[0]
            refs[k, REF.MPC_AY_E] = a[1]
            refs[k, REF.MPC_TILT_X] = th[0]
            refs[k, REF.MPC_TILT_X_RATE] = w[0]
            refs[k, REF.MPC_TILT_Y] = th[1]
            refs[k, REF.MPC_TILT_Y_RATE] = w[1]
        self.a_cmd = a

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
        if self.refs[k1 - 1, REF.MPC_ON] == 0.0:
            axb = float(ds[-1, D.AX_DEM])
            ayb = float(ds[-1, D.AY_DEM])
            psi = float(ds[-1, D.PSI_EST])
            c, s = math.cos(psi), math.sin(psi)
            self.a_cmd = np.array([c * axb - s * ayb, s * axb + c * ayb])

    def summary(self) -> dict[str, Any]:
        return self.stats.as_dict(self.preview, self.period * self.dt, self.h, self.n,
                                  self.limits)
