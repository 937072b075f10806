"""highway-env as a second traffic source: intersection, roundabout and U-turn, headless.

Each scenario takes highway-env's own environment (road network and traffic as the
environment builds them for the seed) and replaces the agent by a *careful driver*
(:class:`_CarefulEgo`, an :class:`highway_env.vehicle.behavior.IDMVehicle` without lane
changes) that follows the environment's planned route:

* **Speed limited by curvature.** The route's lane centre lines are joined and smoothed
  with the common builder (:func:`.path_reference.smooth_path`); the ego's desired speed
  at route position ``s`` is ``min(v_max, sqrt(a_lat / |kappa(s')|) ...)`` over the road
  ahead, lowered so that every later bend can be reached braking at ``b_comf``
  (``v(s) = min_{s' >= s} sqrt(v_curve(s')**2 + 2 b_plan (s' - s))``), which the ego
  tracks with a one-second preview and time constant. With
  ``a_lat = 2 m/s^2`` the lateral acceleration is that of a careful driver.
* **Traffic.** The IDM follows the nearest vehicle on the route ahead (any vehicle within
  2 m of the route centre line, heading along it). Yielding is highway-env's own
  regulation (:class:`highway_env.road.regulation.RegulatedRoad`: the lower lane priority
  yields). The roundabout environment ships without regulation; here it gets the same
  regulated road with the ring lanes given priority over the entries (entering traffic
  yields to circulating traffic). A yielding ego brakes to a stop at ``b_comf``.
* **Longitudinal smoothness.** The commanded acceleration is limited to
  ``[-b_max, a_max]`` and its rate to ``jerk_max``; the speed never goes negative.
  The ego does not take part in collision handling (highway-env would otherwise freeze a
  crashed car in one step): its interactions are through car following and yielding.

Frames: highway-env draws y downward and lays its roads out for right-hand traffic as
seen on screen, so the world frame of the reference mirrors y (``y_world = -y_env``): a
turn that looks like a left turn on highway-env's screen is a left turn (positive yaw
rate) in the reference.

Reference: ``t = 0`` is the end of the environment's reset; the ego's odometer
(distance travelled, from its own explicit Euler update ``s += v dt``) is its position
on the smoothed route, and the common builder produces the reference.
"""

from __future__ import annotations

import math
import os
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios.base import (
    Record,
    ScenarioError,
    ScenarioInfo,
    TrafficSimulator,
    simulate_in_child,
)
from wmds_service.scenarios.path_reference import (
    SmoothPath,
    clean_polyline,
    reference_from_path,
    smooth_path,
)

#: Smoothing of highway-env's lane centre lines (m). Its arcs join straights with a step
#: in curvature, and some lanes do not even meet: the roundabout's entry lanes end 5.6 m
#: before the ring lane starts, with a 46 deg change of heading across the gap, which
#: highway-env's steering controller simply bridges. 2.5 m spreads such joins over about
#: 10 m, as a driver steers them.
PATH_SIGMA_M = 2.5
#: Simulation frequency used for all scenarios (Hz).
SIM_FREQUENCY_HZ = 15
_PAD_S = 2.0
_ROUTE_SAMPLE_M = 0.5


@dataclass(frozen=True, slots=True, kw_only=True)
class CarefulDriver:
    """The careful ego driver's parameters.

    Attributes
    ----------
    lat_acc_max_m_s2 : float
        Lateral acceleration the curve speed is chosen for (m/s^2).
    speed_max_m_s : float
        Desired speed on straight road, capped by the lane's limit (m/s).
    accel_max_m_s2 : float
        Largest acceleration (m/s^2); also the IDM's comfortable acceleration.
    brake_comf_m_s2 : float
        Comfortable braking for bends, stops and yielding (m/s^2, positive).
    brake_max_m_s2 : float
        Largest braking for car following (m/s^2, positive).
    jerk_max_m_s3 : float
        Rate limit of the commanded acceleration (m/s^3).
    time_gap_s, jam_gap_m : float
        IDM time gap (s) and jam distance (m).
    preview_s : float
        The allowed speed is read this far ahead at the current speed (s).
    speed_time_constant_s : float
        Time constant of the speed tracking ``a = (v_allowed - v) / T`` (s).
    plan_brake_m_s2 : float
        Braking assumed when the allowed speed is lowered ahead of bends (m/s^2); below
        ``brake_comf_m_s2`` so that the tracking lag is covered.
    """

    lat_acc_max_m_s2: float = 2.0
    speed_max_m_s: float = 13.89
    accel_max_m_s2: float = 2.0
    brake_comf_m_s2: float = 2.0
    brake_max_m_s2: float = 4.0
    jerk_max_m_s3: float = 4.0
    time_gap_s: float = 1.5
    jam_gap_m: float = 3.0
    preview_s: float = 1.5
    speed_time_constant_s: float = 1.0
    plan_brake_m_s2: float = 1.2


@dataclass(frozen=True, slots=True, kw_only=True)
class HighwayScenario:
    """One highway-env scenario of the library.

    Attributes
    ----------
    name : str
        Registry name.
    env_id : str
        Gymnasium id of the highway-env environment.
    description : str
        One line for listings.
    duration_s : float
        Reference length (s).
    destination : str
        highway-env road node the ego is routed to.
    config : dict
        Environment configuration overrides.
    spawn_every_s : float
        Period of the environment's own traffic spawning step (intersection), 0 for none.
    priority_ring : bool
        Give the roundabout's ring lanes priority over the entries (regulated road).
    driver : CarefulDriver
    """

    name: str
    env_id: str
    description: str
    duration_s: float
    destination: str
    config: dict = field(default_factory=dict)
    spawn_every_s: float = 0.0
    priority_ring: bool = False
    driver: CarefulDriver = field(default_factory=CarefulDriver)


HIGHWAY_SCENARIOS: dict[str, HighwayScenario] = {
    s.name: s
    for s in (
        HighwayScenario(
            name="hwenv-intersection", env_id="intersection-v2", duration_s=25.0,
            destination="o1", spawn_every_s=1.0,
            description="highway-env crossroads: left turn from the minor road, yielding "
                        "to crossing and oncoming traffic",
        ),
        HighwayScenario(
            name="hwenv-roundabout", env_id="roundabout-v1", duration_s=30.0,
            destination="nxs", priority_ring=True,
            description="highway-env roundabout: enter, yield to circulating traffic, "
                        "leave at the opposite exit",
        ),
        HighwayScenario(
            name="hwenv-u-turn", env_id="u-turn-v1", duration_s=30.0, destination="d",
            driver=CarefulDriver(speed_max_m_s=16.0),
            description="highway-env U-turn on a 20 m radius behind slow and stalled "
                        "traffic",
        ),
    )
}


def _spec(name: str) -> HighwayScenario:
    try:
        return HIGHWAY_SCENARIOS[name]
    except KeyError:
        raise ScenarioError(f"unknown highway-env scenario '{name}'") from None


def _route_polyline(network, route: list[tuple]) -> tuple[np.ndarray, list[tuple]]:  # noqa: ANN001
    """Centre-line points (env frame) of the lanes the ego will follow along ``route``.

    The lane of each road segment is chosen with highway-env's own rule
    (``RoadNetwork.next_lane`` from the end of the previous lane), so the polyline is the
    lane sequence the ego's steering controller follows. Returns points and lane indices.
    """
    plan = list(route)
    lanes = [plan[0] if plan[0][2] is not None else (*plan[0][:2], 0)]
    roads = [r[:2] for r in route]
    while lanes[-1][:2] != roads[-1]:
        cur = network.get_lane(lanes[-1])
        nxt = network.next_lane(lanes[-1], route=plan, position=cur.position(cur.length, 0.0))
        if nxt[:2] not in roads or nxt == lanes[-1]:
            raise ScenarioError(f"highway-env route {route} is not connected at {lanes[-1]}")
        lanes.append(nxt)
    points = []
    for index in lanes:
        lane = network.get_lane(index)
        n = max(2, int(math.ceil(lane.length / _ROUTE_SAMPLE_M)) + 1)
        s = np.linspace(0.0, lane.length, n)
        points.append(np.array([lane.position(si, 0.0) for si in s], dtype=np.float64))
    return np.concatenate(points), lanes


def _pin_single_lane_routes(road) -> None:  # noqa: ANN001 - highway-env Road
    """Give route steps on single-lane roads their lane id 0.

    highway-env's ``position_heading_along_route`` (used by the regulation's conflict
    prediction) keeps the current lane id for an unspecified next lane even where the
    next road has fewer lanes (roundabout ring lane 1 -> single-lane exit), and fails
    with an IndexError. The id is unambiguous on single-lane roads, so it is filled in.
    """
    graph = road.network.graph
    for v in road.vehicles:
        route = getattr(v, "route", None)
        if route:
            v.route = [(f, t, 0 if i is None and len(graph[f][t]) == 1 else i)
                       for f, t, i in route]


def _mirror(points: np.ndarray) -> np.ndarray:
    out = np.array(points, dtype=np.float64, copy=True)
    out[:, 1] *= -1.0
    return out


def _speed_limit_profile(path: SmoothPath, driver: CarefulDriver, v_cap: float
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Allowed speed along the path: curve speed plus braking ahead (s grid, speeds)."""
    s = np.arange(path.s_min_m, path.s_max_m, 0.25)
    kappa = np.abs(path.evaluate(s).kappa_1_m)
    v_curve = np.minimum(v_cap, np.sqrt(driver.lat_acc_max_m_s2 / np.maximum(kappa, 1e-9)))
    v2 = v_curve ** 2
    # backward pass: v(s)^2 <= v(s + ds)^2 + 2 b ds
    ds = s[1] - s[0]
    for i in range(s.size - 2, -1, -1):
        v2[i] = min(v2[i], v2[i + 1] + 2.0 * driver.plan_brake_m_s2 * ds)
    return s, np.sqrt(v2)


def _make_ego_class():  # noqa: ANN202 - the class needs highway_env, imported in the child
    from highway_env.vehicle.behavior import IDMVehicle

    class _CarefulEgo(IDMVehicle):
        """The careful driver (see module docstring); route-following, no lane changes."""

        def setup(self, *, driver: CarefulDriver, route_env: np.ndarray, s0: float,
                  limit_s: np.ndarray, limit_v: np.ndarray, dt: float) -> None:
            self.driver = driver
            self.route_env = route_env
            seg = np.diff(route_env, axis=0)
            self.seg_len = np.hypot(seg[:, 0], seg[:, 1])
            self.seg_dir = seg / self.seg_len[:, None]
            self.seg_s = np.concatenate(([0.0], np.cumsum(self.seg_len)))[:-1]
            self.odometer = s0
            self.limit_s, self.limit_v = limit_s, limit_v
            self.dt = dt
            self.acc_cmd = 0.0
            self.enable_lane_change = False
            self.check_collisions = False
            self.collidable = False
            self.COMFORT_ACC_MAX = driver.accel_max_m_s2
            self.COMFORT_ACC_MIN = -driver.brake_comf_m_s2
            self.TIME_WANTED = driver.time_gap_s
            self.DISTANCE_WANTED = driver.jam_gap_m + self.LENGTH
            self.DELTA = 4.0

        def _leader(self) -> tuple[float, float] | None:
            """Gap (m) and speed along the route (m/s) of the nearest vehicle ahead."""
            best = None
            for other in self.road.vehicles:
                if other is self:
                    continue
                rel = other.position[None, :] - self.route_env[:-1]
                t = np.clip(np.einsum("ij,ij->i", rel, self.seg_dir), 0.0, self.seg_len)
                d = np.hypot(*(rel - t[:, None] * self.seg_dir).T)
                i = int(np.argmin(d))
                if d[i] > 2.0:
                    continue
                direction = self.seg_dir[i]
                v_along = float(np.dot(other.velocity, direction))
                heading_ok = float(np.dot([math.cos(other.heading), math.sin(other.heading)],
                                          direction)) > 0.5
                gap = self.seg_s[i] + t[i] - self.odometer - self.LENGTH
                if not heading_ok or gap < -0.5 * self.LENGTH or gap > 80.0:
                    continue
                if best is None or gap < best[0]:
                    best = (max(gap, 0.1), v_along)
            return best

        def act(self, action=None) -> None:  # noqa: ANN001 - highway-env signature
            self.follow_road()
            steering = float(np.clip(self.steering_control(self.target_lane_index),
                                     -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE))
            d = self.driver
            v = max(self.speed, 0.0)
            v0 = float(np.interp(self.odometer, self.limit_s, self.limit_v))
            lane_limit = self.lane.speed_limit if self.lane is not None else None
            if lane_limit is not None:
                v0 = min(v0, float(lane_limit))
            if getattr(self, "is_yielding", False):
                # stop comfortably for the vehicle that has right of way
                acc = -d.brake_comf_m_s2 if v > 0.0 else 0.0
            else:
                # track the allowed speed a little ahead (curves, lane limit) ...
                v_ahead = float(np.interp(self.odometer + v * d.preview_s, self.limit_s,
                                          self.limit_v))
                if lane_limit is not None:
                    v_ahead = min(v_ahead, float(lane_limit))
                acc = (min(v0, v_ahead) - v) / d.speed_time_constant_s
                # ... and follow the vehicle ahead on the route (IDM)
                lead = self._leader()
                if lead is not None:
                    gap, v_lead = lead
                    s_star = (self.DISTANCE_WANTED - self.LENGTH + v * d.time_gap_s
                              + v * (v - v_lead)
                              / (2.0 * math.sqrt(d.accel_max_m_s2 * d.brake_comf_m_s2)))
                    acc_idm = d.accel_max_m_s2 * (1.0 - (v / max(v0, 0.1)) ** self.DELTA
                                                  - (max(s_star, 0.0) / gap) ** 2)
                    acc = min(acc, acc_idm)
            acc = min(max(acc, -d.brake_max_m_s2), d.accel_max_m_s2)
            step = d.jerk_max_m_s3 * self.dt
            acc = min(max(acc, self.acc_cmd - step), self.acc_cmd + step)
            if v + acc * self.dt < 0.0:  # never reverse
                acc = -v / self.dt
            self.acc_cmd = acc
            self.action = {"steering": steering, "acceleration": acc}

        def step(self, dt: float) -> None:
            self.odometer += max(self.speed, 0.0) * dt
            super().step(dt)

    return _CarefulEgo


def record_ego(name: str, seed: int) -> dict[str, np.ndarray]:
    """Run a highway-env scenario headless and record the ego (call inside a child process:
    the target :data:`RECORD_TARGET`).

    Returns
    -------
    dict of ndarray
        ``t_s`` (s, the middle of each explicit Euler step, where its speed applies),
        ``speed_m_s``, ``odometer_m`` (at the step start), ``x_m``, ``y_m`` (the ego's
        position, mirrored into the world frame), ``path_xy`` (route centre line, world
        frame), ``s0_m`` (ego position on it at ``t = 0``), ``n_near`` (vehicles within
        40 m) and ``yielding`` (1 while highway-env's regulation makes the ego yield).
    """
    os.environ.setdefault("SDL_VIDEODRIVER", "dummy")
    spec = _spec(name)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gymnasium
        import highway_env  # noqa: F401 - registers the environments
        from highway_env.road.regulation import RegulatedRoad

        config = {"simulation_frequency": SIM_FREQUENCY_HZ, "policy_frequency": 1,
                  "duration": spec.duration_s + 10.0, **spec.config}
        env = gymnasium.make(spec.env_id, render_mode=None, config=config)
        env.reset(seed=int(seed))
    u: Any = env.unwrapped  # highway-env's AbstractEnv (untyped)
    road = u.road
    if spec.priority_ring:
        road = RegulatedRoad(network=road.network, vehicles=road.vehicles,
                             np_random=road.np_random, record_history=False)
        for v in road.vehicles:
            v.road = road
        ring = {"se", "ex", "ee", "nx", "ne", "wx", "we", "sx"}
        for frm, tos in road.network.graph.items():
            for to, lanes in tos.items():
                for lane in lanes:
                    lane.priority = 1 if frm in ring and to in ring else 0
        u.road = road
        _pin_single_lane_routes(road)
    old = u.vehicle
    ego_cls = _make_ego_class()
    ego = ego_cls(road, old.position.copy(), heading=old.heading, speed=old.speed)
    ego.plan_route_to(spec.destination)
    if spec.priority_ring:
        graph = road.network.graph
        ego.route = [(f, t, 0 if i is None and len(graph[f][t]) == 1 else i)
                     for f, t, i in ego.route]
    route_env, _lanes = _route_polyline(road.network, ego.route)
    route_env = clean_polyline(route_env)
    path = smooth_path(_mirror(route_env), sigma_m=PATH_SIGMA_M)
    first = road.network.get_lane(ego.route[0])
    s0 = float(first.local_coordinates(ego.position)[0])
    dt = 1.0 / SIM_FREQUENCY_HZ
    v_cap = min(spec.driver.speed_max_m_s, float(first.speed_limit or np.inf))
    limit_s, limit_v = _speed_limit_profile(path, spec.driver, v_cap)
    ego.setup(driver=spec.driver, route_env=route_env, s0=s0, limit_s=limit_s,
              limit_v=limit_v, dt=dt)
    road.vehicles[road.vehicles.index(old)] = ego
    u.controlled_vehicles = [ego]  # the env's ``vehicle`` property reads this list

    n_steps = int(round((spec.duration_s + _PAD_S) / dt))
    spawn_every = int(round(spec.spawn_every_s / dt)) if spec.spawn_every_s > 0 else 0
    rows = []
    for k in range(n_steps):
        near = sum(1 for o in road.vehicles if o is not ego
                   and np.hypot(*(o.position - ego.position)) < 40.0)
        rows.append((k * dt + 0.5 * dt, ego.speed, ego.odometer, ego.position[0],
                     -ego.position[1], near, float(getattr(ego, "is_yielding", False))))
        road.act()
        road.step(dt)
        if spawn_every and (k + 1) % spawn_every == 0:
            u._clear_vehicles()
            u._spawn_vehicle(spawn_probability=u.config["spawn_probability"])
    env.close()
    arr = np.array(rows, dtype=np.float64)
    return {
        "t_s": arr[:, 0], "speed_m_s": arr[:, 1], "odometer_m": arr[:, 2],
        "x_m": arr[:, 3], "y_m": arr[:, 4], "n_near": arr[:, 5], "yielding": arr[:, 6],
        "path_xy": _mirror(route_env), "s0_m": np.asarray(s0),
    }


def simulate(name: str, seed: int = 0) -> dict[str, np.ndarray]:
    """Run the scenario in a child process; returns the ego record."""
    _spec(name)
    return simulate_in_child("highway-env", name, RECORD_TARGET,
                             {"name": name, "seed": int(seed)})


def reference_from_record(name: str, rec: dict[str, np.ndarray], dt_s: float) -> ReferenceMotion:
    """The reference motion of a recorded highway-env run.

    Parameters
    ----------
    name : str
        Scenario name.
    rec : dict of ndarray
        Output of :func:`record_ego`.
    dt_s : float
        Reference sample time (s).
    """
    spec = _spec(name)
    return reference_from_path(
        rec["path_xy"], rec["t_s"], rec["speed_m_s"], s0_m=float(rec["s0_m"]), t0_s=0.0,
        duration_s=spec.duration_s, dt_s=dt_s, name=spec.name, source="highway-env",
        description=spec.description, path_sigma_m=PATH_SIGMA_M,
    )


#: The child-process target of a highway-env run (:func:`record_ego`).
RECORD_TARGET = "wmds_service.scenarios.highway_source:record_ego"


def input_digest(name: str) -> str:
    """What a highway-env reference depends on besides the code: the highway-env and
    gymnasium versions (the road networks and traffic come from the environments)."""
    _spec(name)
    from importlib.metadata import version  # here: 15 ms of every process that imports this

    return f"highway-env {version('highway-env')} gymnasium {version('gymnasium')}"


def _simulate(name: str, seed: int, cache_root: Path) -> Record:
    return simulate(name, seed)  # nothing is built: cache_root is not needed


SIMULATOR = TrafficSimulator(
    kind="highway-env",
    scenarios={s.name: ScenarioInfo(name=s.name, source="highway-env",
                                    description=s.description, duration_s=s.duration_s,
                                    cueing_on_by_default=True)
               for s in HIGHWAY_SCENARIOS.values()},
    simulate=_simulate,
    reference_from_record=reference_from_record,
    input_digest=input_digest,
)
