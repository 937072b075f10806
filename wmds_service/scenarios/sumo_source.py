"""SUMO traffic scenarios: build the network, run libsumo in a worker, rebuild the ego motion.

The scenario files live in ``scenarios/sumo/<directory>/`` (plain SUMO XML, see the README
there). For a run:

1. :func:`build_scenario` copies the scenario's files and ``scenarios/sumo/common`` into a
   build directory keyed by the SHA-256 of those files and the SUMO version, and runs
   ``netconvert -c <directory>.netccfg`` there (all netconvert options are recorded in that
   file). netconvert's output is deterministic apart from the comment header with the
   time stamp.
2. :func:`record_ego` (inside a child process, see :func:`.base.simulate_in_child`) runs
   libsumo with the
   scenario seed and records, per simulation step, the ego's lane, lane position, odometer,
   speed and SUMO's own position; after the run it assembles the polyline of every lane the
   ego drove on, in order, including the junction-internal lanes.
3. :func:`reference_from_record` turns that record into a reference with the smooth
   builder of :mod:`.path_reference`: SUMO's angle is never differentiated.

The ego's reference point is the middle of the car: SUMO positions a vehicle by its front
bumper on the lane, so the reference point is ``length / 2`` behind it along the same path.

``sumo-reverse-park`` is partly scripted: SUMO does not move road vehicles backwards. SUMO
drives the ego to its stop beside the gap and decides *when* it may reverse (after a
minimum standstill, once no vehicle is within ``clear_behind_m`` behind it on its lane);
the reversing itself is a scripted S-shaped path into the kerbside space with a scripted
speed profile (:mod:`._reverse_park`), run through the same builder.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from plant.resources import package_path
from wmds_service.reference import ReferenceMotion
from wmds_service.scenarios import _reverse_park
from wmds_service.scenarios.base import (
    Record,
    ScenarioError,
    ScenarioInfo,
    TrafficSimulator,
    simulate_in_child,
)
from wmds_service.scenarios.path_reference import (
    DEFAULT_PATH_SIGMA_M,
    DEFAULT_SPEED_SIGMA_S,
    concatenate_motions,
    motion_along_path,
    reference_from_path,
    smooth_path,
    smooth_speed_profile,
    to_reference,
)

#: The SUMO scenario files of the product.
SCENARIO_ROOT = package_path("scenarios", "sumo")
#: Extra simulated time after the reference window, so the speed filter has data (s).
_PAD_S = 2.0
#: Longest time the ego may take to appear in the simulation (s of simulated time).
_MAX_DEPART_S = 900.0


@dataclass(frozen=True, slots=True, kw_only=True)
class SumoScenario:
    """One SUMO scenario of the library.

    Attributes
    ----------
    name : str
        Registry name (``sumo-right-turn``).
    directory : str
        Folder under ``scenarios/sumo`` holding ``<directory>.sumocfg`` and
        ``<directory>.netccfg``.
    description : str
        One line for listings.
    duration_s : float
        Length of the reference from the ego's departure (s).
    ego_id : str
        Vehicle id of the ego in the route file.
    reverse_park : _reverse_park.ReverseParkScript or None
        The scripted reversing manoeuvre, for the one scenario that has it.
    """

    name: str
    directory: str
    description: str
    duration_s: float
    ego_id: str = "ego"
    reverse_park: _reverse_park.ReverseParkScript | None = None


SUMO_SCENARIOS: dict[str, SumoScenario] = {
    s.name: s
    for s in (
        SumoScenario(
            name="sumo-right-turn", directory="right_turn", duration_s=45.0,
            description="T-junction: stop at the stop line, yield, turn right into traffic",
        ),
        SumoScenario(
            name="sumo-left-turn", directory="left_turn", duration_s=45.0,
            description="Signalised crossroads: turn left on green through a gap in "
                        "oncoming traffic",
        ),
        SumoScenario(
            name="sumo-u-turn", directory="u_turn", duration_s=40.0,
            description="Divided road: U-turn through a median opening, yielding to "
                        "oncoming traffic",
        ),
        SumoScenario(
            name="sumo-pull-out", directory="pull_out", duration_s=35.0,
            description="Pull out of a kerbside parking space into flowing traffic",
        ),
        SumoScenario(
            name="sumo-stop-and-go", directory="stop_and_go", duration_s=60.0,
            description="Stop-and-go in the queue behind a traffic light",
        ),
        SumoScenario(
            name="sumo-reverse-park", directory="reverse_park", duration_s=50.0,
            description="Stop beside a kerbside gap, wait for traffic, reverse into it "
                        "(reversing scripted)",
            reverse_park=_reverse_park.ReverseParkScript(),
        ),
    )
}


def sumo_home() -> Path:
    """The SUMO installation of the ``eclipse-sumo`` wheel."""
    import sumo

    return Path(sumo.SUMO_HOME)


def sumo_version() -> str:
    """Version string of the installed SUMO (from the ``eclipse-sumo`` wheel)."""
    from importlib.metadata import version

    return version("eclipse-sumo")


def scenario_files(spec: SumoScenario) -> list[Path]:
    """All input files of a scenario (its folder and ``common``), sorted, as absolute paths."""
    files: list[Path] = []
    for folder in (SCENARIO_ROOT / "common", SCENARIO_ROOT / spec.directory):
        if not folder.is_dir():
            raise ScenarioError(f"scenario '{spec.name}': missing folder {folder}")
        files.extend(sorted(p for p in folder.iterdir()
                            if p.is_file() and p.suffix in (".xml", ".sumocfg", ".netccfg")))
    return files


def scenario_digest(spec: SumoScenario) -> str:
    """SHA-256 over the scenario's input files (names and bytes) and the SUMO version."""
    h = hashlib.sha256()
    h.update(sumo_version().encode())
    for path in scenario_files(spec):
        h.update(str(path.relative_to(SCENARIO_ROOT)).encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def run_netconvert(config: Path) -> None:
    """Run ``netconvert -c config`` in the config's folder.

    Raises
    ------
    ScenarioError
        With netconvert's error output if it fails.
    """
    exe = sumo_home() / "bin" / "netconvert"
    env = dict(os.environ, SUMO_HOME=str(sumo_home()))
    proc = subprocess.run([str(exe), "-c", config.name], cwd=config.parent, env=env,
                          capture_output=True, text=True, check=False, timeout=300)
    if proc.returncode != 0:
        msg = (proc.stderr or proc.stdout).strip()
        raise ScenarioError(f"netconvert failed for {config.name}: {msg}")


def build_scenario(spec: SumoScenario, build_root: Path) -> Path:
    """Build (or reuse) the runnable copy of a scenario; returns its build folder.

    The folder ``build_root/<directory>-<digest16>`` holds ``common/`` and
    ``<directory>/`` with the generated ``<directory>.net.xml``. It is created atomically
    (built in a temporary sibling, then renamed), so concurrent callers are safe.
    """
    final = build_root / f"{spec.directory}-{scenario_digest(spec)[:16]}"
    net = final / spec.directory / f"{spec.directory}.net.xml"
    if net.is_file():
        return final
    build_root.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{spec.directory}-", dir=build_root))
    try:
        for folder in ("common", spec.directory):
            shutil.copytree(SCENARIO_ROOT / folder, tmp / folder)
        run_netconvert(tmp / spec.directory / f"{spec.directory}.netccfg")
        try:
            tmp.rename(final)
        except OSError:
            if not net.is_file():  # lost a race against a broken build: report
                raise
    finally:
        if tmp.exists():
            shutil.rmtree(tmp, ignore_errors=True)
    return final


def record_ego(name: str, seed: int, build_dir: Path | str, *, traffic: bool = True
               ) -> dict[str, np.ndarray]:
    """Run the scenario in libsumo and record the ego (call only inside a child process:
    the target :data:`RECORD_TARGET`).

    Parameters
    ----------
    name : str
        Scenario name.
    seed : int
        SUMO's random seed (``--seed``).
    build_dir : Path or str
        Folder returned by :func:`build_scenario`.
    traffic : bool
        False removes every moving vehicle but the ego as soon as it is inserted (parked
        cars stay): the same scenario on empty roads, to measure what traffic changes.

    Returns
    -------
    dict of ndarray
        Per step: ``t_s`` (s), ``lane_pos_m``, ``odometer_m``, ``s_front_m`` (front bumper
        position along ``path_xy``, m), ``speed_m_s``, ``accel_m_s2``, ``x_m``, ``y_m``
        (SUMO's front-bumper position), ``angle_deg`` (SUMO's heading, for checks only),
        ``n_near`` (other vehicles within 40 m). Once: ``path_xy`` (polyline of the lanes
        driven, shape (m, 2)), ``lanes`` (their ids), ``ego_length_m``,
        ``t_reverse_s`` (start of the scripted reversing, NaN if none).
    """
    import libsumo as traci

    spec = SUMO_SCENARIOS[name]
    os.environ["SUMO_HOME"] = str(sumo_home())
    cfg = Path(build_dir) / spec.directory / f"{spec.directory}.sumocfg"
    with tempfile.TemporaryDirectory(prefix="wmds-sumo-") as tmp:
        log = Path(tmp) / "sumo-errors.log"
        try:
            traci.start(["sumo", "-c", str(cfg), "--seed", str(int(seed)),
                         "--error-log", str(log), "--no-step-log", "true"])
            try:
                rec = _simulate(traci, spec, traffic)
            finally:
                traci.close()
        except traci.TraCIException as exc:
            text = str(exc)
            if log.exists():
                errors = [ln for ln in log.read_text().splitlines() if ln.startswith("Error")]
                if errors:
                    text += " | " + " | ".join(errors)
            raise RuntimeError(text) from exc
    return rec


def _simulate(traci, spec: SumoScenario, traffic: bool  # noqa: ANN001 - libsumo module
              ) -> dict[str, np.ndarray]:
    ego = spec.ego_id
    rows: list[tuple] = []
    lanes_seen: list[str] = []
    t0 = math.nan
    t_rev = math.nan
    stopped_since = math.nan
    script = spec.reverse_park
    while True:
        traci.simulationStep()
        t = traci.simulation.getTime()
        if not traffic:
            for vid in traci.simulation.getDepartedIDList():
                if vid != ego and traci.vehicle.getTypeID(vid) != "parked":
                    traci.vehicle.remove(vid)
        if ego in traci.simulation.getStartingTeleportIDList():
            raise RuntimeError(f"SUMO teleported the ego at t={t:.2f} s")
        if ego in traci.simulation.getCollidingVehiclesIDList():
            raise RuntimeError(f"the ego collided at t={t:.2f} s")
        present = ego in traci.vehicle.getIDList()
        if math.isnan(t0):
            if not present:
                if t > _MAX_DEPART_S:
                    raise RuntimeError(f"vehicle '{ego}' did not depart by t={t:.0f} s")
                continue
            t0 = t
            length = traci.vehicle.getLength(ego)
        if not present:
            break  # the ego has arrived: the speed is held from here on
        lane = traci.vehicle.getLaneID(ego)
        if lane and (not lanes_seen or lanes_seen[-1] != lane):
            lanes_seen.append(lane)
        x, y = traci.vehicle.getPosition(ego)
        near = 0
        for other in traci.vehicle.getIDList():
            if other != ego:
                ox, oy = traci.vehicle.getPosition(other)
                near += (ox - x) ** 2 + (oy - y) ** 2 < 40.0 ** 2
        rows.append((t, len(lanes_seen) - 1, traci.vehicle.getLanePosition(ego),
                     traci.vehicle.getDistance(ego), traci.vehicle.getSpeed(ego),
                     traci.vehicle.getAcceleration(ego), x, y, traci.vehicle.getAngle(ego),
                     near))
        if script is not None and math.isnan(t_rev):
            if traci.vehicle.isStopped(ego):
                if math.isnan(stopped_since):
                    stopped_since = t
                if t - stopped_since >= script.min_wait_s - 1e-9 and _clear_behind(
                        traci, ego, lane, script.clear_behind_m):
                    t_rev = t
        t_end = t0 + spec.duration_s + _PAD_S
        if script is not None and not math.isnan(t_rev):
            t_end = min(t_end, t_rev + _PAD_S)
        if t >= t_end - 1e-9:
            break
    if script is not None and math.isnan(t_rev):
        raise RuntimeError(
            f"the lane behind the ego never cleared for reversing before t={t:.1f} s"
        )
    path_xy, lane_start = _lane_polyline(traci, lanes_seen)
    arr = np.array(rows, dtype=np.float64)
    lane_idx = arr[:, 1].astype(int)
    geom_factor = np.array([_lane_geometry_factor(traci, ln) for ln in lanes_seen])
    s_front = lane_start[lane_idx] + arr[:, 2] * geom_factor[lane_idx]
    return {
        "t_s": arr[:, 0], "lane_pos_m": arr[:, 2], "odometer_m": arr[:, 3],
        "s_front_m": s_front, "speed_m_s": arr[:, 4], "accel_m_s2": arr[:, 5],
        "x_m": arr[:, 6], "y_m": arr[:, 7], "angle_deg": arr[:, 8], "n_near": arr[:, 9],
        "path_xy": path_xy, "lanes": np.array(lanes_seen), "lane_index": lane_idx,
        "ego_length_m": np.asarray(length), "t_reverse_s": np.asarray(t_rev),
    }


def _clear_behind(traci, ego: str, lane: str, distance_m: float) -> bool:  # noqa: ANN001
    pos = traci.vehicle.getLanePosition(ego)
    for other in traci.lane.getLastStepVehicleIDs(lane):
        if other != ego and pos - distance_m < traci.vehicle.getLanePosition(other) < pos:
            return False
    return True


def _lane_geometry_factor(traci, lane: str) -> float:  # noqa: ANN001
    """Geometric shape length / SUMO lane length (lane positions are in the latter)."""
    shape = np.asarray(traci.lane.getShape(lane), dtype=np.float64)
    geo = float(np.sum(np.hypot(*np.diff(shape, axis=0).T)))
    return geo / traci.lane.getLength(lane)


def _successors(traci, lane: str) -> list[str]:  # noqa: ANN001
    return [via if via else succ for succ, _p, _o, _f, via, *_ in traci.lane.getLinks(lane)]


def _lane_polyline(traci, lanes: list[str]) -> tuple[np.ndarray, np.ndarray]:  # noqa: ANN001
    """Polyline through the lanes in order, filling internal lanes skipped between steps.

    Returns the points (m, 2) and the arc length at which each of ``lanes`` starts.
    """
    full: list[str] = [lanes[0]]
    for nxt in lanes[1:]:
        full.extend(_link_chain(traci, full[-1], nxt))
    points: list[np.ndarray] = []
    start_s: dict[int, float] = {}
    s_acc = 0.0
    last = None
    k = 0
    for ln in full:
        shape = np.asarray(traci.lane.getShape(ln), dtype=np.float64)
        if last is not None:
            s_acc += float(np.hypot(*(shape[0] - last)))
        if k < len(lanes) and ln == lanes[k]:
            start_s[k] = s_acc
            k += 1
        points.append(shape)
        s_acc += float(np.sum(np.hypot(*np.diff(shape, axis=0).T)))
        last = shape[-1]
    return np.concatenate(points), np.array([start_s[i] for i in range(len(lanes))])


def _link_chain(traci, a: str, b: str) -> list[str]:  # noqa: ANN001
    """Lanes after ``a`` up to and including ``b`` (breadth-first over lane links)."""
    frontier: list[list[str]] = [[a]]
    for _ in range(6):
        nxt: list[list[str]] = []
        for chain in frontier:
            for succ in _successors(traci, chain[-1]):
                if succ == b:
                    return [*chain[1:], b]
                nxt.append([*chain, succ])
        frontier = nxt
    raise RuntimeError(f"lane '{b}' does not follow lane '{a}' in the network")


def simulate(name: str, seed: int = 0, *, build_root: Path, traffic: bool = True
             ) -> dict[str, np.ndarray]:
    """Build the scenario and run it in a child process; returns the ego record.

    ``traffic=False`` runs it on empty roads (see :func:`record_ego`).

    Raises
    ------
    ScenarioError
        Unknown scenario, netconvert or SUMO failure (with SUMO's message).
    """
    spec = _spec(name)
    build_dir = build_scenario(spec, build_root)
    return simulate_in_child("SUMO", name, RECORD_TARGET, {
        "name": name, "seed": int(seed), "build_dir": str(build_dir), "traffic": bool(traffic)})


def reference_from_record(name: str, rec: dict[str, np.ndarray], dt_s: float) -> ReferenceMotion:
    """The reference motion of a recorded SUMO run (see module docstring).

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
    t = rec["t_s"]
    half = 0.5 * float(rec["ego_length_m"])
    s0 = float(rec["s_front_m"][0]) - half
    if spec.reverse_park is None:
        return reference_from_path(rec["path_xy"], t, rec["speed_m_s"], s0_m=s0,
                                   t0_s=float(t[0]), duration_s=spec.duration_s,
                                   dt_s=dt_s, name=spec.name, source="sumo",
                                   description=spec.description)
    # forward part from SUMO up to the decision, then the scripted reversing
    script = spec.reverse_park
    t_rev = float(rec["t_reverse_s"])
    keep = t <= t_rev + 1e-9
    t_script, v_script = script.speed_trace(t_rev)
    t_all = np.concatenate((t[keep], t_script))
    v_all = np.concatenate((rec["speed_m_s"][keep], v_script))
    fwd_path = smooth_path(rec["path_xy"], sigma_m=DEFAULT_PATH_SIGMA_M)
    prof = smooth_speed_profile(t_all, v_all, t0_s=float(t[0]), duration_s=spec.duration_s,
                                dt_s=dt_s, s0_m=s0, sigma_s=DEFAULT_SPEED_SIGMA_S)
    i_switch = int(round((t_rev - float(t[0])) / dt_s))
    if not 0 < i_switch < prof.t_s.size:
        raise ScenarioError(f"scenario '{name}': the reversing starts outside the "
                            f"{spec.duration_s:.0f} s window")
    s_stop = float(prof.s_m[i_switch])
    at_stop = fwd_path.evaluate(np.array([s_stop]))
    rev_path, s_rev_at_stop = script.path(float(at_stop.x_m[0]), float(at_stop.y_m[0]),
                                          float(at_stop.theta_rad[0]))
    fwd = motion_along_path(fwd_path, prof.sliced(0, i_switch))
    rev = motion_along_path(rev_path, prof.sliced(i_switch, s_shift_m=s_rev_at_stop - s_stop))
    return to_reference(concatenate_motions([fwd, rev]), prof.t_s, name=spec.name,
                        source="sumo", description=spec.description, dt_s=dt_s)


def _spec(name: str) -> SumoScenario:
    try:
        return SUMO_SCENARIOS[name]
    except KeyError:
        raise ScenarioError(f"unknown SUMO scenario '{name}'") from None


#: The child-process target of a SUMO run (:func:`record_ego`).
RECORD_TARGET = "wmds_service.scenarios.sumo_source:record_ego"


def input_digest(name: str) -> str:
    """What a SUMO reference depends on besides the code: the scenario files and the SUMO
    version (:func:`scenario_digest`)."""
    return scenario_digest(_spec(name))


def _simulate_cached(name: str, seed: int, cache_root: Path) -> Record:
    return simulate(name, seed, build_root=cache_root / "sumo-build")


SIMULATOR = TrafficSimulator(
    kind="sumo",
    scenarios={s.name: ScenarioInfo(name=s.name, source="sumo", description=s.description,
                                    duration_s=s.duration_s, cueing_on_by_default=True)
               for s in SUMO_SCENARIOS.values()},
    simulate=_simulate_cached,
    reference_from_record=reference_from_record,
    input_digest=input_digest,
)
