"""Vestibular perception: what a person feels of the vehicle's motion and of the WMDS's.

Linear models of the two organs (parameters and sources in
``wmds_service/data/perception_default.toml``):

- otoliths, per axis of specific force f: ``K (tau_a s + 1) / ((tau_l s + 1)(tau_s s + 1))``;
- semicircular canals, per axis of angular velocity w:
  ``tau_l tau_a s^2 / ((tau_l s + 1)(tau_s s + 1)(tau_a s + 1))``.

Each is turned into a state space (controllable canonical form) and discretised exactly at the
loop's step for a zero-order-hold input (``[[A, B], [0, 0]] dt`` through the matrix
exponential), then run over a whole recorded signal (post-processing, one compiled recursion
per signal). Five channels: ``fx``, ``fy`` (otolith), ``roll_rate``, ``pitch_rate``,
``yaw_rate`` (canals).

Stimuli (:func:`stimuli`), vehicle frame x forward, y left, z up (ISO 8855):

- vehicle: the reference's ax, ay and its roll, pitch, yaw rates (roll and pitch are zero
  in the planar references); with a roll/pitch angle the gravity component
  ``(-g sin(pitch), g sin(roll))`` is part of its specific force;
- simulator: what the driver gets, ``SimulationResult.perceived()`` (the platform's true CG
  acceleration plus the cabin tilt's ``g sin(tilt)``) for fx, fy; the cabin tilt's rate
  (roll = tilt_y, left side up +; pitch = -tilt_x, tilt_x being nose up +) and the platform
  yaw rate for the canals. The chassis' small spring roll and pitch are not included (the
  recorded simulated acceleration, which the errors of eq. 9-11 compare, leaves them out too).

Both sides start in the steady state of their first sample (a person who has been in the
initial motion for a long time), so a run that starts moving does not open with a start-up
transient that only reflects the model's zero initial state.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from plant._jit import kernel
from plant.params import (
    GRAVITY_M_S2,
    ParameterError,
    build_sections,
    read_toml,
    replace_dotted,
    section_keys,
)

FloatArray = NDArray[np.float64]
DEFAULT_PERCEPTION_FILE = Path(__file__).resolve().parent / "data" / "perception_default.toml"
CHANNELS = ("fx", "fy", "roll_rate", "pitch_rate", "yaw_rate")
CHANNEL_UNITS = {"fx": "m/s^2", "fy": "m/s^2", "roll_rate": "rad/s", "pitch_rate": "rad/s",
                 "yaw_rate": "rad/s"}
# a perceived signal whose standard deviation is below this fraction of its channel's threshold
# is taken as constant: its Pearson correlation is undefined (reported as null)
CONSTANT_FRACTION = 1e-6


@dataclass(frozen=True, slots=True, kw_only=True)
class Otolith:
    """Otolith model (Young & Meiry 1968 time constants; gain K: unit DC gain)."""

    gain: float = 1.0
    tau_a_s: float = 13.2
    tau_l_s: float = 5.33
    tau_s_s: float = 0.66


@dataclass(frozen=True, slots=True, kw_only=True)
class Canal:
    """Semicircular-canal model (Peters 1969 long time constants, Young & Oman 1969
    adaptation)."""

    tau_l_roll_s: float = 6.1
    tau_l_pitch_s: float = 5.3
    tau_l_yaw_s: float = 10.2
    tau_s_s: float = 0.1
    tau_a_s: float = 30.0


@dataclass(frozen=True, slots=True, kw_only=True)
class Threshold:
    """Detection thresholds (Benson et al. 1986 translation, 1989 rotation)."""

    fx_m_s2: float = 0.063
    fy_m_s2: float = 0.057
    roll_rate_rad_s: float = 0.03560471674
    pitch_rate_rad_s: float = 0.03612831551
    yaw_rate_rad_s: float = 0.02617993878

    def of(self, channel: str) -> float:
        """The threshold of ``channel`` (one of :data:`CHANNELS`) in its unit."""
        suffix = "_m_s2" if channel in ("fx", "fy") else "_rad_s"
        try:
            return float(getattr(self, channel + suffix))
        except AttributeError:
            raise ValueError(f"unknown perception channel '{channel}' "
                             f"(valid: {', '.join(CHANNELS)})") from None


@dataclass(frozen=True, slots=True, kw_only=True)
class PerceptionParams:
    otolith: Otolith = Otolith()
    canal: Canal = Canal()
    threshold: Threshold = Threshold()


PERCEPTION_SECTIONS: dict[str, type] = {"otolith": Otolith, "canal": Canal,
                                        "threshold": Threshold}


def perception_keys() -> tuple[str, ...]:
    """Dotted ``section.key`` names of the perception parameters."""
    return section_keys(PERCEPTION_SECTIONS)


def load_perception_params(
    path: Path | str | None = None, overrides: Mapping[str, Any] | None = None
) -> PerceptionParams:
    """Load the perception parameter file (unknown sections and keys fail, naming the file)
    and apply dotted overrides (``canal.tau_l_yaw_s``). Every value must be > 0."""
    path = Path(path) if path is not None else DEFAULT_PERCEPTION_FILE
    p = PerceptionParams(**build_sections(read_toml(path), PERCEPTION_SECTIONS, str(path)))
    p = replace_dotted(p, PERCEPTION_SECTIONS, overrides or {})
    for sec in PERCEPTION_SECTIONS:
        obj = getattr(p, sec)
        for f in fields(obj):
            v = getattr(obj, f.name)
            if not v > 0.0:
                raise ParameterError(f"{sec}.{f.name}", f"must be > 0, got {v} (in {path})")
    return p


@dataclass(frozen=True, slots=True)
class TransferFunction:
    """``num(s) / den(s)``, coefficients in descending powers of s (strictly proper)."""

    num: tuple[float, ...]
    den: tuple[float, ...]


def otolith_tf(p: Otolith) -> TransferFunction:
    """``K (tau_a s + 1) / ((tau_l s + 1)(tau_s s + 1))`` (specific force in and out)."""
    den = np.polymul([p.tau_l_s, 1.0], [p.tau_s_s, 1.0])
    return TransferFunction(num=(p.gain * p.tau_a_s, p.gain), den=tuple(float(c) for c in den))


def canal_tf(p: Canal, axis: str) -> TransferFunction:
    """``tau_l tau_a s^2 / ((tau_l s + 1)(tau_s s + 1)(tau_a s + 1))`` for ``axis`` 'roll',
    'pitch' or 'yaw' (angular velocity in and out, unit gain in mid band)."""
    taus = {"roll": p.tau_l_roll_s, "pitch": p.tau_l_pitch_s, "yaw": p.tau_l_yaw_s}
    if axis not in taus:
        raise ValueError(f"unknown canal axis '{axis}' (valid: roll, pitch, yaw)")
    tl = taus[axis]
    den = np.polymul(np.polymul([tl, 1.0], [p.tau_s_s, 1.0]), [p.tau_a_s, 1.0])
    return TransferFunction(num=(tl * p.tau_a_s, 0.0, 0.0), den=tuple(float(c) for c in den))


def channel_tf(params: PerceptionParams, channel: str) -> TransferFunction:
    """The model of one of :data:`CHANNELS`."""
    if channel in ("fx", "fy"):
        return otolith_tf(params.otolith)
    if channel in ("roll_rate", "pitch_rate", "yaw_rate"):
        return canal_tf(params.canal, channel.removesuffix("_rate"))
    raise ValueError(f"unknown perception channel '{channel}' (valid: {', '.join(CHANNELS)})")


def tf_to_ss(tf: TransferFunction) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Controllable canonical form ``(A (n, n), B (n,), C (n,))`` of a strictly proper
    transfer function (D = 0)."""
    den = np.asarray(tf.den, dtype=np.float64)
    num = np.asarray(tf.num, dtype=np.float64)
    if den.shape[0] < 2 or den[0] == 0.0:
        raise ValueError(f"denominator {tf.den} must have degree >= 1")
    n = den.shape[0] - 1
    if num.shape[0] > n:
        if np.any(num[: num.shape[0] - n] != 0.0):
            raise ValueError(f"transfer function {tf.num} / {tf.den} is not strictly proper")
        num = num[num.shape[0] - n:]
    a_coef = den[1:] / den[0]
    b_coef = np.concatenate((np.zeros(n - num.shape[0]), num)) / den[0]
    a = np.zeros((n, n))
    a[0, :] = -a_coef
    a[1:, :-1] = np.eye(n - 1)
    b = np.zeros(n)
    b[0] = 1.0
    return a, b, b_coef.copy()


def expm(m: FloatArray) -> FloatArray:
    """Matrix exponential by scaling and squaring with a Taylor series, for the small
    matrices here (numpy only: a run's process does not import scipy.linalg).

    The matrix is scaled by 2^-s to a 1-norm <= 1/2, where the degree-18 Taylor remainder is
    below 2^-18 / 18! ~ 5e-22 relative, then squared s times."""
    m = np.asarray(m, dtype=np.float64)
    norm = float(np.abs(m).sum(axis=0).max()) if m.size else 0.0
    s = max(0, int(math.ceil(math.log2(norm / 0.5)))) if norm > 0.5 else 0
    x = m / (2.0 ** s)
    term = np.eye(m.shape[0])
    out = term.copy()
    for k in range(1, 19):
        term = term @ x / k
        out = out + term
    for _ in range(s):
        out = out @ out
    return out


@dataclass(frozen=True, slots=True)
class DiscreteModel:
    """``x[k+1] = ad x[k] + bd u[k]``, ``y[k] = c x[k]`` at step ``dt_s`` (ZOH exact)."""

    ad: FloatArray
    bd: FloatArray
    c: FloatArray
    dt_s: float

    def steady_state(self, u0: float) -> FloatArray:
        """The state that a constant input ``u0`` holds in place: ``(I - ad)^-1 bd u0``."""
        n = self.ad.shape[0]
        return np.asarray(np.linalg.solve(np.eye(n) - self.ad, self.bd * u0), dtype=np.float64)

    @property
    def dc_gain(self) -> float:
        return float(self.c @ self.steady_state(1.0))


def discretize_zoh(tf: TransferFunction, dt_s: float) -> DiscreteModel:
    """Exact discretisation for an input held constant over each step:
    ``expm([[A, B], [0, 0]] dt) = [[Ad, Bd], [0, 1]]``."""
    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    a, b, c = tf_to_ss(tf)
    n = a.shape[0]
    m = np.zeros((n + 1, n + 1))
    m[:n, :n] = a * dt_s
    m[:n, n] = b * dt_s
    e = expm(m)
    return DiscreteModel(ad=np.ascontiguousarray(e[:n, :n]),
                         bd=np.ascontiguousarray(e[:n, n]), c=c, dt_s=dt_s)


@kernel
def _run_model(ad: FloatArray, bd: FloatArray, c: FloatArray, u: FloatArray, x: FloatArray,
               xn: FloatArray, y: FloatArray) -> None:
    """Run the recursion over ``u`` from the state ``x`` (updated in place; ``xn`` scratch
    of the same size) into ``y``."""
    m = x.shape[0]
    for k in range(u.shape[0]):
        acc = 0.0
        for i in range(m):
            acc += c[i] * x[i]
        y[k] = acc
        uk = u[k]
        for i in range(m):
            s = bd[i] * uk
            for j in range(m):
                s += ad[i, j] * x[j]
            xn[i] = s
        for i in range(m):
            x[i] = xn[i]


def simulate_model(model: DiscreteModel, u: FloatArray, x0: FloatArray | None = None
                   ) -> FloatArray:
    """Output ``y[k] = c x[k]`` of ``model`` driven by ``u`` (shape (n,)) from ``x0``
    (default zero), as ``scipy.signal.dlsim`` defines it."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    n = model.ad.shape[0]
    x = np.zeros(n) if x0 is None else np.array(x0, dtype=np.float64)
    if x.shape != (n,):
        raise ValueError(f"x0 must have shape ({n},), got {x.shape}")
    y = np.empty(u.shape[0])
    _run_model(model.ad, model.bd, model.c, u, x, np.empty(n), y)
    return y


def perceive(params: PerceptionParams, channel: str, u: FloatArray, dt_s: float) -> FloatArray:
    """The perceived signal of ``channel`` for the stimulus ``u`` sampled at ``dt_s``,
    starting in the steady state of ``u[0]``."""
    model = discretize_zoh(channel_tf(params, channel), dt_s)
    u = np.asarray(u, dtype=np.float64)
    if u.shape[0] == 0:
        return np.zeros(0)
    return simulate_model(model, u, model.steady_state(float(u[0])))


def _rate(angle: FloatArray, dt_s: float) -> FloatArray:
    """Mean rate over each step (backward difference, 0 at the first sample): held over the
    step, it integrates back to the angle exactly."""
    return np.diff(angle, prepend=angle[:1]) / dt_s


def stimuli(result: Any) -> tuple[dict[str, FloatArray], dict[str, FloatArray]]:
    """``(vehicle, simulator)`` stimuli of each channel for a ``SimulationResult``, on the
    run's n steps (see the module docstring for what each side feels)."""
    from plant.layout import X
    from wmds_service.control.layout import D

    def column(a: Any, j: int) -> FloatArray:  # a float64 copy of a (float32) record column
        return np.asarray(a[:, j], dtype=np.float64)

    ref = result.reference
    n = result.n_steps
    dt = float(result.plant_params.solver.dt_s)
    g = GRAVITY_M_S2
    roll = np.asarray(ref.roll_rad[:n], dtype=np.float64)
    pitch = np.asarray(ref.pitch_rad[:n], dtype=np.float64)
    vehicle = {
        "fx": ref.ax_m_s2[:n] - g * np.sin(pitch),
        "fy": ref.ay_m_s2[:n] + g * np.sin(roll),
        "roll_rate": np.asarray(ref.roll_rate_rad_s[:n], dtype=np.float64),
        "pitch_rate": np.asarray(ref.pitch_rate_rad_s[:n], dtype=np.float64),
        "yaw_rate": np.asarray(ref.yaw_rate_rad_s[:n], dtype=np.float64),
    }
    ax, ay, _ = result.perceived()
    simulator = {
        "fx": ax,
        "fy": ay,
        "roll_rate": _rate(column(result.diagnostics, D.TILT_Y), dt),
        "pitch_rate": _rate(-column(result.diagnostics, D.TILT_X), dt),
        "yaw_rate": column(result.states[1:], X.YAW_RATE),  # state at the end of each step
    }
    return vehicle, simulator


def perceived_signals(result: Any, params: PerceptionParams | None = None
                      ) -> dict[str, tuple[FloatArray, FloatArray]]:
    """``{channel: (perceived vehicle, perceived simulator)}`` of a ``SimulationResult``."""
    params = params or load_perception_params()
    dt = float(result.plant_params.solver.dt_s)
    vehicle, simulator = stimuli(result)
    return {ch: (perceive(params, ch, vehicle[ch], dt), perceive(params, ch, simulator[ch], dt))
            for ch in CHANNELS}


def correlation(a: FloatArray, b: FloatArray, constant_below: float) -> float | None:
    """Pearson correlation of ``a`` and ``b``; None when either's standard deviation is
    below ``constant_below`` (a constant signal has no correlation)."""
    sa = float(np.std(a))
    sb = float(np.std(b))
    if sa < constant_below or sb < constant_below or sa == 0.0 or sb == 0.0:
        return None
    r = float(np.mean((a - a.mean()) * (b - b.mean())) / (sa * sb))
    return max(-1.0, min(1.0, r))


def false_cue_mask(vehicle: FloatArray, simulator: FloatArray, threshold: float
                   ) -> NDArray[np.bool_]:
    """Samples where ``|simulator| > threshold`` while the vehicle's perceived signal is not
    above threshold with the same sign (it is below it, or above it with opposite sign)."""
    sim_cue = np.abs(simulator) > threshold
    agrees = (np.abs(vehicle) > threshold) & (vehicle * simulator > 0.0)
    return np.asarray(sim_cue & ~agrees)


def false_cue_s(vehicle: FloatArray, simulator: FloatArray, threshold: float,
                dt_s: float) -> float:
    """Time [s] of the false cues (:func:`false_cue_mask`), each sample counting ``dt_s``."""
    return float(np.count_nonzero(false_cue_mask(vehicle, simulator, threshold)) * dt_s)


def channel_metrics(vehicle: FloatArray, simulator: FloatArray, threshold: float,
                    dt_s: float, unit: str = "") -> dict[str, Any]:
    """The metrics of one channel from its perceived vehicle and simulator signals."""
    e = np.asarray(vehicle, dtype=np.float64) - np.asarray(simulator, dtype=np.float64)
    return {
        "unit": unit,
        "threshold": threshold,
        "rms_error": float(np.sqrt(np.mean(e * e))),
        "correlation": correlation(vehicle, simulator, CONSTANT_FRACTION * threshold),
        "false_cue_s": false_cue_s(vehicle, simulator, threshold, dt_s),
    }


def perception_metrics(result: Any, params: PerceptionParams | None = None) -> dict[str, Any]:
    """``metrics.json["perception"]``: one entry per channel and ``score``, the sum over the
    channels of ``rms_error / threshold`` (dimensionless: RMS perceived error in multiples
    of the detection threshold)."""
    params = params or load_perception_params()
    dt = float(result.plant_params.solver.dt_s)
    sig = perceived_signals(result, params)
    out: dict[str, Any] = {}
    for ch in CHANNELS:
        out[ch] = channel_metrics(*sig[ch], params.threshold.of(ch), dt, CHANNEL_UNITS[ch])
    out["score"] = score(out)
    return out


def score(per_channel: Mapping[str, Mapping[str, Any]]) -> float:
    """Sum over :data:`CHANNELS` of ``rms_error / threshold``."""
    return float(sum(per_channel[ch]["rms_error"] / per_channel[ch]["threshold"]
                     for ch in CHANNELS))


def report_cells(metrics: Mapping[str, Any]) -> str:
    """Two markdown table cells of a run's metrics for the reports (``wmds scenarios-report``,
    ``wmds reproduce``): ``perception score | false cue s of fx/fy/roll/pitch/yaw rate``."""
    p = metrics["perception"]
    cues = "/".join(f"{p[ch]['false_cue_s']:.1f}" for ch in CHANNELS)
    return f"{p['score']:.2f} | {cues}"
