"""Smooth reference builder: a path and a speed profile become a :class:`ReferenceMotion`.

Every traffic source (SUMO, highway-env, uploaded x/y trajectories, the scripted reversing
manoeuvre) hands this module the same two things:

1. the **path** the ego's reference point follows, as a polyline in a right-handed world
   frame (x, y in m, z up);
2. the **speed profile**: signed speed samples ``v(t)`` (m/s) on the source's own time grid,
   and the path position (arc length, m) at the first sample.

Nothing is differentiated from the source's heading. Simulators draw junction paths as
polylines, so their heading is a staircase in arc length; differentiating it gives a yaw rate
made of steps and lateral accelerations with spikes beyond 10 m/s². Instead:

* **Path.** The heading of the polyline is a staircase ``theta(s)``; its derivative is a
  train of impulses ``dtheta_i * delta(s - s_i)`` at the vertices. Convolving with a Gaussian
  of standard deviation ``sigma_m`` (in arc length) gives the closed forms

  ``theta(s) = theta_0 + sum_i dtheta_i * Phi((s - s_i) / sigma)``,
  ``kappa(s) = sum_i dtheta_i * phi((s - s_i) / sigma) / sigma``,
  ``dkappa/ds(s) = -sum_i dtheta_i * (s - s_i) / sigma**2 * phi(...) / sigma``

  (Phi, phi: standard normal CDF and PDF). The heading change of every turn is kept exactly
  (the impulses keep their area); corners are spread over about ``±2 sigma`` like the
  clothoid a driver steers; curvature and its slope are continuous. x and y are the
  integrals of ``cos theta`` and ``sin theta`` (so ``s`` is the exact arc length of the
  smoothed path), shifted so that the smoothed path lies on the polyline in the mean.
* **Speed.** The source's speed samples are interpolated linearly onto the output grid
  (exact for SUMO's ballistic update, whose speed is piecewise linear) and filtered with a
  zero-phase Gaussian of standard deviation ``sigma_t_s``; ``ax`` is the derivative of that
  Gaussian applied to the same samples, so it is continuous and its derivative (jerk) is
  bounded by the size of the source's acceleration steps divided by ``2.5 sigma_t_s``. A
  Gaussian is a positive kernel: it never turns a non-negative speed negative, and it keeps
  the distance travelled. The path position is the integral of the filtered speed.
* **Kinematics** along the path at the path position ``s(t)``, speed ``v`` and ``a = dv/dt``:
  ``ax = a``, ``ay = v**2 * kappa``, yaw rate ``= v * kappa``, yaw acceleration
  ``= a * kappa + v**2 * dkappa/ds``. These hold for negative (reversing) speed too: ``s``
  is then a signed distance along the vehicle's x axis that decreases while reversing, and
  ``kappa = dtheta/ds`` keeps the sign a steering angle gives it (left = positive).

Frames and conventions of the output (see :mod:`wmds_service.reference`): x forward, y left,
z up (ISO 8855); the pose (x, y, yaw) is expressed in a frame where the ego's reference point
is at the origin heading +x at ``t = 0``, and yaw is continuous (unwrapped). The 6-DOF
channels the motion cueing needs beyond the planar ones are set for a flat, level road and a
rigid car body: roll, pitch and their rates and accelerations are 0, and the vertical
(kinematic) acceleration ``az`` is 0 (gravity is added where specific forces are formed).

Reference quality (:func:`reference_quality`) is defined here once and reused by the
metrics: ``jerk_p99_abs`` is the 99th percentile over all samples of the magnitude of the
2-D jerk vector ``(d ax/dt, d ay/dt)`` in the vehicle frame, with the derivatives taken by
second-order central differences (``numpy.gradient``) on the reference's own time grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import ArrayLike, NDArray

from wmds_service.reference import ReferenceMotion

FloatArray = NDArray[np.float64]

#: Gaussian standard deviation of the path smoothing for lane-network paths (m).
DEFAULT_PATH_SIGMA_M = 2.0
#: Gaussian standard deviation of the speed smoothing (s).
DEFAULT_SPEED_SIGMA_S = 0.25
#: The speed kernel is cut at this many standard deviations: at 4 the cut derivative
#: kernel under-reads a constant acceleration by 0.1 %, at 6 by less than 1e-7.
SPEED_KERNEL_TRUNCATE = 6.0
#: Grid spacing on which the smoothed path is tabulated before spline interpolation (m).
PATH_GRID_M = 0.05
#: Vertices closer than this are merged before headings are formed (m).
MIN_SEGMENT_M = 0.01
_SQRT_2PI = math.sqrt(2.0 * math.pi)


@dataclass(frozen=True, slots=True)
class PathSample:
    """Path quantities at a set of arc-length positions (all shape ``(n,)``).

    Attributes
    ----------
    x_m, y_m : ndarray
        Position in the world frame (m).
    theta_rad : ndarray
        Heading of the path tangent, continuous (rad).
    kappa_1_m : ndarray
        Signed curvature ``dtheta/ds``, left turns positive (1/m).
    dkappa_1_m2 : ndarray
        ``d kappa / ds`` (1/m^2).
    """

    x_m: FloatArray
    y_m: FloatArray
    theta_rad: FloatArray
    kappa_1_m: FloatArray
    dkappa_1_m2: FloatArray


class SmoothPath:
    """A planar path smoothed in heading; evaluate it at arc-length positions.

    Build it with :func:`smooth_path`. Arc length ``s = 0`` is the first vertex of the input
    polyline; the path extends as straight lines (the first and last headings) before 0 and
    beyond the polyline's length, so that it can be evaluated anywhere in
    ``[s_min_m, s_max_m]``.
    """

    __slots__ = ("length_m", "s_max_m", "s_min_m", "sigma_m", "_dkappa", "_kappa", "_theta",
                 "_x", "_y")

    def __init__(self, *, s_grid: FloatArray, theta: FloatArray, kappa: FloatArray,
                 dkappa: FloatArray, x: FloatArray, y: FloatArray, length_m: float,
                 sigma_m: float) -> None:
        self.length_m = float(length_m)
        self.sigma_m = float(sigma_m)
        self.s_min_m = float(s_grid[0])
        self.s_max_m = float(s_grid[-1])
        from scipy.interpolate import CubicHermiteSpline, CubicSpline  # lazy: ~30 MB import

        self._theta = CubicSpline(s_grid, theta)
        self._kappa = CubicSpline(s_grid, kappa)
        self._dkappa = CubicSpline(s_grid, dkappa)
        # x, y as Hermite interpolants of value and tangent on the grid
        self._x = CubicHermiteSpline(s_grid, x, np.cos(theta))
        self._y = CubicHermiteSpline(s_grid, y, np.sin(theta))

    def evaluate(self, s_m: ArrayLike) -> PathSample:
        """Path quantities at arc-length positions ``s_m`` (m), shape ``(n,)``.

        Raises
        ------
        ValueError
            If a position lies outside ``[s_min_m, s_max_m]``.
        """
        s = np.asarray(s_m, dtype=np.float64)
        if s.size and (s.min() < self.s_min_m - 1e-9 or s.max() > self.s_max_m + 1e-9):
            raise ValueError(
                f"path position {s.min():.3f}..{s.max():.3f} m outside the path "
                f"[{self.s_min_m:.3f}, {self.s_max_m:.3f}] m"
            )
        return PathSample(
            x_m=self._x(s), y_m=self._y(s), theta_rad=self._theta(s),
            kappa_1_m=self._kappa(s), dkappa_1_m2=self._dkappa(s),
        )


def polyline_arc_length(points_xy: ArrayLike) -> FloatArray:
    """Cumulative arc length (m) at each vertex of a polyline of shape ``(n, 2)``."""
    p = np.asarray(points_xy, dtype=np.float64)
    seg = np.hypot(np.diff(p[:, 0]), np.diff(p[:, 1]))
    return np.concatenate(([0.0], np.cumsum(seg)))


def clean_polyline(points_xy: ArrayLike, min_segment_m: float = MIN_SEGMENT_M) -> FloatArray:
    """Drop vertices closer than ``min_segment_m`` to the previous kept vertex.

    Parameters
    ----------
    points_xy : array_like, shape (n, 2)
        Polyline vertices (m).
    min_segment_m : float
        Minimum segment length kept (m).

    Returns
    -------
    ndarray, shape (m, 2)
    """
    p = np.asarray(points_xy, dtype=np.float64)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 2:
        raise ValueError(f"polyline must have shape (n>=2, 2), got {p.shape}")
    keep = [0]
    for i in range(1, p.shape[0]):
        if math.hypot(*(p[i] - p[keep[-1]])) >= min_segment_m:
            keep.append(i)
    if len(keep) < 2:
        raise ValueError("polyline has no segment longer than "
                         f"{min_segment_m} m")
    return p[keep]


def required_extension(points_xy: ArrayLike, s_m: FloatArray, sigma_m: float) -> float:
    """Straight extension (m) a path needs so that positions ``s_m`` lie on it.

    Sources hold the last speed once their vehicle has left the network; the path then
    continues straight along the last heading.
    """
    length = float(polyline_arc_length(clean_polyline(points_xy))[-1])
    beyond = max(float(np.max(s_m)) - length, -float(np.min(s_m)), 0.0)
    return max(6.0 * sigma_m + 20.0, beyond + 6.0 * sigma_m + 5.0)


def smooth_path(points_xy: ArrayLike, *, sigma_m: float = DEFAULT_PATH_SIGMA_M,
                extension_m: float | None = None, grid_m: float = PATH_GRID_M,
                anchor: str = "mean") -> SmoothPath:
    """Smooth a polyline by Gaussian smoothing of its heading (see module docstring).

    Parameters
    ----------
    points_xy : array_like, shape (n, 2)
        Polyline vertices in a right-handed world frame (m), in driving order.
    sigma_m : float
        Standard deviation of the Gaussian in arc length (m).
    extension_m : float, optional
        Straight extension before the first and after the last vertex (m); default
        ``6 * sigma_m + 20``.
    grid_m : float
        Spacing of the tabulation grid (m).
    anchor : {"mean", "last"}
        Where the smoothed path is pinned to the polyline: zero mean offset over all
        segments (weighted by length), or exactly through the last vertex (used where a
        scripted path must start exactly where the car stands).

    Returns
    -------
    SmoothPath
    """
    from scipy.interpolate import CubicSpline
    from scipy.special import ndtr

    if anchor not in ("mean", "last"):
        raise ValueError(f"anchor must be 'mean' or 'last', got {anchor!r}")
    if not sigma_m > 0.0:
        raise ValueError(f"sigma_m must be > 0, got {sigma_m}")
    p = clean_polyline(points_xy)
    seg = np.diff(p, axis=0)
    seg_len = np.hypot(seg[:, 0], seg[:, 1])
    heading = np.unwrap(np.arctan2(seg[:, 1], seg[:, 0]))
    s_vertex = np.concatenate(([0.0], np.cumsum(seg_len)))
    length = float(s_vertex[-1])
    # heading steps at the interior vertices
    s_step = s_vertex[1:-1]
    d_theta = np.diff(heading)
    ext = 6.0 * sigma_m + 20.0 if extension_m is None else float(extension_m)
    n_grid = int(math.ceil((length + 2.0 * ext) / grid_m)) + 1
    s_grid = -ext + grid_m * np.arange(n_grid, dtype=np.float64)

    theta = np.full(n_grid, heading[0])
    kappa = np.zeros(n_grid)
    dkappa = np.zeros(n_grid)
    # closed-form convolution of the impulse train with the Gaussian; chunked over steps
    # so that the (grid x steps) work arrays stay small
    for lo in range(0, s_step.size, 256):
        z = (s_grid[:, None] - s_step[None, lo:lo + 256]) / sigma_m
        dth = d_theta[None, lo:lo + 256]
        pdf = np.exp(-0.5 * z * z) / _SQRT_2PI
        theta += (dth * ndtr(z)).sum(axis=1)
        kappa += (dth * pdf).sum(axis=1) / sigma_m
        dkappa += (-dth * z * pdf).sum(axis=1) / (sigma_m * sigma_m)

    # integrate the unit tangent (Simpson-exact for the cubic interpolant of cos/sin)
    cx = CubicSpline(s_grid, np.cos(theta)).antiderivative()
    cy = CubicSpline(s_grid, np.sin(theta)).antiderivative()
    x = cx(s_grid)
    y = cy(s_grid)
    if anchor == "last":
        x += float(p[-1, 0] - cx(length))
        y += float(p[-1, 1] - cy(length))
    else:
        # zero mean offset from the polyline, weighted by segment length
        mid_s = 0.5 * (s_vertex[:-1] + s_vertex[1:])
        mid_p = 0.5 * (p[:-1] + p[1:])
        w = seg_len / seg_len.sum()
        x += float(np.sum(w * (mid_p[:, 0] - cx(mid_s))))
        y += float(np.sum(w * (mid_p[:, 1] - cy(mid_s))))
    return SmoothPath(s_grid=s_grid, theta=theta, kappa=kappa, dkappa=dkappa, x=x, y=y,
                      length_m=length, sigma_m=sigma_m)


@dataclass(frozen=True, slots=True)
class SpeedProfile:
    """Smoothed longitudinal motion on the output time grid (all shape ``(n,)``).

    Attributes
    ----------
    t_s : ndarray
        Output time grid starting at 0 (s).
    s_m : ndarray
        Path position (signed arc length) of the reference point (m).
    v_m_s : ndarray
        Signed speed along the vehicle x axis (m/s).
    a_m_s2 : ndarray
        ``dv/dt`` (m/s^2).
    """

    t_s: FloatArray
    s_m: FloatArray
    v_m_s: FloatArray
    a_m_s2: FloatArray

    def sliced(self, start: int, stop: int | None = None, *,
               s_shift_m: float = 0.0) -> SpeedProfile:
        """Samples ``start:stop``, with the path position shifted by ``s_shift_m`` (m)."""
        sl = slice(start, stop)
        return SpeedProfile(t_s=self.t_s[sl], s_m=self.s_m[sl] + s_shift_m,
                            v_m_s=self.v_m_s[sl], a_m_s2=self.a_m_s2[sl])


def smooth_speed_profile(t_src_s: ArrayLike, v_src_m_s: ArrayLike, *, t0_s: float,
                         duration_s: float, dt_s: float, s0_m: float,
                         sigma_s: float = DEFAULT_SPEED_SIGMA_S) -> SpeedProfile:
    """Resample and smooth a speed trace; integrate it to a path position.

    Parameters
    ----------
    t_src_s, v_src_m_s : array_like, shape (m,)
        The source's time stamps (s, strictly increasing) and signed speeds (m/s). Outside
        their span the speed is held constant.
    t0_s : float
        Source time of the reference's first sample (s).
    duration_s : float
        Reference duration (s); the output has ``round(duration_s / dt_s) + 1`` samples.
    dt_s : float
        Output sample time (s).
    s0_m : float
        Path position of the reference point at ``t0_s`` (m).
    sigma_s : float
        Standard deviation of the zero-phase Gaussian speed filter (s).

    Returns
    -------
    SpeedProfile
    """
    from scipy.ndimage import gaussian_filter1d

    if not dt_s > 0.0:
        raise ValueError(f"dt_s must be > 0, got {dt_s}")
    t_src = np.asarray(t_src_s, dtype=np.float64)
    v_src = np.asarray(v_src_m_s, dtype=np.float64)
    if t_src.ndim != 1 or t_src.shape != v_src.shape or t_src.size < 2:
        raise ValueError("speed trace needs matching 1-D time and speed arrays (>= 2 samples)")
    if np.any(np.diff(t_src) <= 0.0):
        raise ValueError("speed trace time stamps must be strictly increasing")
    n = int(round(duration_s / dt_s)) + 1
    sig = sigma_s / dt_s
    pad = int(math.ceil(SPEED_KERNEL_TRUNCATE * sig)) + 1
    k = np.arange(-pad, n + pad, dtype=np.float64)
    v_fine = np.interp(t0_s + k * dt_s, t_src, v_src)
    v_smooth = gaussian_filter1d(v_fine, sig, order=0, mode="nearest",
                                 truncate=SPEED_KERNEL_TRUNCATE)
    a_smooth = gaussian_filter1d(v_fine, sig, order=1, mode="nearest",
                                 truncate=SPEED_KERNEL_TRUNCATE) / dt_s
    v = v_smooth[pad:pad + n]
    a = a_smooth[pad:pad + n]
    # trapezoidal integral of the smoothed speed
    s = s0_m + np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * dt_s)))
    t = dt_s * np.arange(n, dtype=np.float64)
    return SpeedProfile(t_s=t, s_m=s, v_m_s=v, a_m_s2=a)


@dataclass(frozen=True, slots=True)
class PlanarMotion:
    """World-frame planar motion of the reference point (all shape ``(n,)``)."""

    x_m: FloatArray
    y_m: FloatArray
    yaw_rad: FloatArray
    speed_m_s: FloatArray
    ax_m_s2: FloatArray
    ay_m_s2: FloatArray
    yaw_rate_rad_s: FloatArray
    yaw_acc_rad_s2: FloatArray
    kappa_1_m: FloatArray


def motion_along_path(path: SmoothPath, profile: SpeedProfile) -> PlanarMotion:
    """Vehicle-frame accelerations and world pose along a path (see module docstring).

    Parameters
    ----------
    path : SmoothPath
    profile : SpeedProfile

    Returns
    -------
    PlanarMotion
    """
    ps = path.evaluate(profile.s_m)
    v, a, k = profile.v_m_s, profile.a_m_s2, ps.kappa_1_m
    return PlanarMotion(
        x_m=ps.x_m, y_m=ps.y_m, yaw_rad=ps.theta_rad, speed_m_s=v, ax_m_s2=a,
        ay_m_s2=v * v * k, yaw_rate_rad_s=v * k,
        yaw_acc_rad_s2=a * k + v * v * ps.dkappa_1_m2, kappa_1_m=k,
    )


def concatenate_motions(parts: list[PlanarMotion]) -> PlanarMotion:
    """Join motions of consecutive pieces of one time grid (in time order).

    Used for manoeuvres whose path branches at a standstill (reversing into a parking
    space after driving forward along the lane).
    """
    if not parts:
        raise ValueError("nothing to concatenate")
    return PlanarMotion(**{
        f.name: np.concatenate([getattr(m, f.name) for m in parts])
        for f in fields(PlanarMotion)
    })


def to_reference(motion: PlanarMotion, t_s: FloatArray, *, name: str, source: str,
                 description: str, dt_s: float) -> ReferenceMotion:
    """Express a world-frame motion in the ego-start frame and wrap it as a reference.

    The pose is rotated and translated so that the reference point starts at the origin
    heading +x; vehicle-frame quantities are unchanged by that. Roll, pitch, their rates and
    accelerations and ``az`` are zero (flat, level road; rigid body).
    """
    th0 = float(motion.yaw_rad[0])
    c, s = math.cos(th0), math.sin(th0)
    dx = motion.x_m - motion.x_m[0]
    dy = motion.y_m - motion.y_m[0]
    return ReferenceMotion(
        name=name, source=source, description=description, dt_s=dt_s,
        t_s=np.ascontiguousarray(t_s, dtype=np.float64),
        x_m=c * dx + s * dy,
        y_m=-s * dx + c * dy,
        yaw_rad=motion.yaw_rad - th0,
        speed_m_s=motion.speed_m_s.copy(),
        ax_m_s2=motion.ax_m_s2.copy(),
        ay_m_s2=motion.ay_m_s2.copy(),
        yaw_rate_rad_s=motion.yaw_rate_rad_s.copy(),
        yaw_acc_rad_s2=motion.yaw_acc_rad_s2.copy(),
    )


def reference_from_path(points_xy: ArrayLike, t_src_s: ArrayLike, v_src_m_s: ArrayLike, *,
                        s0_m: float, t0_s: float, duration_s: float, dt_s: float, name: str,
                        source: str, description: str,
                        path_sigma_m: float = DEFAULT_PATH_SIGMA_M,
                        speed_sigma_s: float = DEFAULT_SPEED_SIGMA_S) -> ReferenceMotion:
    """Polyline + speed trace -> reference motion (the common path of all sources).

    Parameters
    ----------
    points_xy : array_like, shape (n, 2)
        Path polyline in a right-handed world frame (m), in driving order.
    t_src_s, v_src_m_s : array_like, shape (m,)
        Source time stamps (s) and signed speeds (m/s).
    s0_m : float
        Arc length along the polyline of the reference point at ``t0_s`` (m).
    t0_s, duration_s, dt_s : float
        Start (source time), duration and sample time of the reference (s).
    name, source, description : str
        Carried into the :class:`ReferenceMotion`.
    path_sigma_m, speed_sigma_s : float
        Smoothing of the path (m) and of the speed (s).
    """
    prof = smooth_speed_profile(t_src_s, v_src_m_s, t0_s=t0_s, duration_s=duration_s,
                                dt_s=dt_s, s0_m=s0_m, sigma_s=speed_sigma_s)
    path = smooth_path(points_xy, sigma_m=path_sigma_m,
                       extension_m=required_extension(points_xy, prof.s_m, path_sigma_m))
    motion = motion_along_path(path, prof)
    return to_reference(motion, prof.t_s, name=name, source=source, description=description,
                        dt_s=dt_s)


def planar_jerk(ax: FloatArray, ay: FloatArray, dt_s: float) -> FloatArray:
    """Magnitude of the planar jerk ``hypot(d ax/dt, d ay/dt)`` (m/s^3) of accelerations
    sampled at ``dt_s``, derivatives by central differences (one-sided at the ends)."""
    return np.hypot(np.gradient(ax, dt_s), np.gradient(ay, dt_s))


def jerk_magnitude(ref: ReferenceMotion) -> FloatArray:
    """Magnitude of the planar jerk ``(d ax/dt, d ay/dt)`` in the vehicle frame (m/s^3)."""
    return planar_jerk(ref.ax_m_s2, ref.ay_m_s2, ref.dt_s)


def reference_quality(ref: ReferenceMotion) -> dict[str, float]:
    """Quality figures of a reference motion (pure function, no side effects).

    Parameters
    ----------
    ref : ReferenceMotion

    Returns
    -------
    dict
        ``ax_max_abs`` (m/s^2), ``ay_max_abs`` (m/s^2), ``yaw_acc_max_abs`` (rad/s^2) and
        ``jerk_p99_abs`` (m/s^3): the 99th percentile (linear interpolation, numpy's
        default) over all samples of ``hypot(d ax/dt, d ay/dt)``, derivatives by central
        differences on the reference's time grid.
    """
    return {
        "ax_max_abs": float(np.max(np.abs(ref.ax_m_s2))),
        "ay_max_abs": float(np.max(np.abs(ref.ay_m_s2))),
        "yaw_acc_max_abs": float(np.max(np.abs(ref.yaw_acc_rad_s2))),
        "jerk_p99_abs": float(np.percentile(jerk_magnitude(ref), 99.0)),
    }
