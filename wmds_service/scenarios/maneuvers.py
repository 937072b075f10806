"""Maneuver mining: run a SUMO configuration once and list what every vehicle does.

The scenario runs as in :mod:`.sumocfg_source` (the same command: the config's own step
length, the same forced options and seed, so a mined window is the same traffic when the
ego is then run on its own). Every vehicle is subscribed to its lane, speed and stop state
on departure (nothing else is read every step); per step the mining looks at what changed:

* **Turns** (``right-turn``, ``left-turn``, ``u-turn``): when a vehicle reaches a normal lane
  of another edge, the connection it took is the link of its previous normal lane to that
  lane (libsumo ``lane.getLinks``; the link to that edge if a lane change in the same step
  put it on another lane); its SUMO direction ``dir`` is ``r``, ``l`` or ``t`` (partial
  turns ``R``/``L`` and straight ``s`` are not turns here). If one step took the vehicle
  over a whole edge (short edges, long steps), the connections in between are read from
  its route (``vehicle.getRoute``, ``getRouteIndex``) and all get that step's window. The
  window is from the first step on the junction-internal lane (or on the new lane, if a
  step skipped the junction) to the first step on the new lane; ``junction`` is the
  to-junction of the previous edge; ``signalised`` is true if a traffic light controls
  that link (``trafficlight.getControlledLinks``). No connection is recorded across a
  teleport.
* **Stops** (``stop``): SUMO's own definition of waiting (its tripinfo ``waitingCount``):
  from the first step after departure, a run of steps with the speed at or below
  :data:`HALT_SPEED_M_S`; reported if it lasts at least :data:`MIN_STOP_S` and no step of
  it is at a scheduled stop (so: at lights, in queues, yielding; SUMO also counts the step
  in which a vehicle comes to rest at a scheduled stop, before it is marked stopped, as
  waiting); ``junction`` is the next junction ahead, ``signalised`` true if a traffic light
  is within :data:`TLS_AHEAD_M` ahead. Lane, speed and stop state are the per-step
  subscription.
* **Pull-outs** (``pull-out``): a vehicle that departs at a stop (a parking area or a
  roadside stop: at departure its next scheduled stop is on its edge and its position is
  within the stop's extent, as ``departPos="stop"`` puts it) or with a non-zero lateral
  position. The window is from the first step it is no longer stopped (after the stop's
  duration; for a lateral start: from the departure) to the first step at
  :data:`PULL_OUT_DONE_M_S`; ``junction`` is the to-junction of the edge it is on then.

Rows are sorted by ``(begin_s, vehicle, kind)``; their position in that list is the
``index`` that ``wmds run --sumo-config ... --maneuver INDEX`` takes.

Cache: a mining run is stored as JSON under ``<cache>/mining/<key>.json`` (``<cache>`` as for
the traffic references: ``$WMDS_CACHE_DIR``, else ``~/.cache/wmds``); the key is the SHA-256
of the seed, the SUMO version, the code of the mining (:data:`MINING_FILES`) and the bytes of
the configuration and of every file it names as an input
(:func:`~.sumocfg_source.input_files`). ``wmds run --maneuver INDEX`` after ``wmds
sumo-maneuvers`` (or a second mining of the same files) then costs no SUMO run.
"""

from __future__ import annotations

import hashlib
import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.errors import InputError
from wmds_service.files import atomic_write
from wmds_service.processes.launcher import ChildFailed, run_target
from wmds_service.scenarios.base import SIMULATION_TIMEOUT_S
from wmds_service.scenarios.sumocfg_source import (
    MAX_SIM_TIME_S,
    ConfigRun,
    check_config,
    from_child,
    input_files,
    load_check,
    start_sumo,
    sumo_errors,
)

KINDS: tuple[str, ...] = ("right-turn", "left-turn", "u-turn", "pull-out", "stop")
#: SUMO connection direction -> maneuver kind.
TURN_OF_DIR: dict[str, str] = {"r": "right-turn", "l": "left-turn", "t": "u-turn"}
#: At or below this speed a vehicle is waiting (m/s): SUMO's ``SUMO_const_haltingSpeed``, the
#: threshold of its tripinfo ``waitingTime`` / ``waitingCount``.
HALT_SPEED_M_S = 0.1
#: Shortest halt reported as a stop (s).
MIN_STOP_S = 1.0
#: A traffic light within this distance ahead makes a stop ``signalised`` (m).
TLS_AHEAD_M = 50.0
#: A pull-out ends at the first step at this speed after moving off (m/s).
PULL_OUT_DONE_M_S = 5.0
#: Position tolerance of "at the stop" and "non-zero lateral position" (m): SUMO's
#: ``POSITION_EPS``.
POSITION_EPS_M = 0.1
_AWAIT, _STOPPED, _LEAVING = 0, 1, 2
#: Lead-in before and run-out after a mined window when it is run (s).
LEAD_IN_S = 5.0
LEAD_OUT_S = 3.0
#: The child-process target of the mining (:func:`mine_in_child`).
MINE_TARGET = "wmds_service.scenarios.maneuvers:mine_in_child"
_CACHE_FORMAT = "wmds-mining-1"
_PACKAGE = Path(__file__).resolve().parents[1]
#: The code a mining result depends on (paths below ``wmds_service/``), in the cache key.
MINING_FILES = ("scenarios/maneuvers.py", "scenarios/sumocfg_source.py",
                "processes/launcher.py", "processes/child.py")


@dataclass(frozen=True, slots=True)
class Maneuver:
    """One mined maneuver (times are simulation times, s). ``depart_s`` and ``arrival_s``
    (NaN: still driving when the scenario ended) bound the vehicle's drive."""

    index: int
    vehicle: str
    kind: str
    begin_s: float
    end_s: float
    junction: str
    signalised: bool
    depart_s: float
    arrival_s: float

    def row(self) -> dict[str, Any]:
        """The JSON row."""
        return {"index": self.index, "vehicle": self.vehicle, "kind": self.kind,
                "begin_s": self.begin_s, "end_s": self.end_s, "junction": self.junction,
                "signalised": self.signalised}


def parse_kinds(raw: str | Sequence[str] | None) -> tuple[str, ...]:
    """``right-turn,left-turn`` -> the kinds; None -> all. Unknown kinds are bad input."""
    if raw is None:
        return KINDS
    items = raw.split(",") if isinstance(raw, str) else list(raw)
    kinds = tuple(k.strip() for k in items if k.strip())
    for k in kinds:
        if k not in KINDS:
            raise InputError("kind", f"unknown maneuver kind '{k}'", KINDS)
    if not kinds:
        raise InputError("kind", "no kind given", KINDS)
    return kinds


@dataclass(frozen=True, slots=True)
class MiningRun:
    """The maneuvers of one mining run and what the run did: ``steps`` (simulation steps),
    ``step_length_s``, ``end_s`` (simulation time at the end), ``departed``, ``arrived``
    (vehicles), ``teleports`` (teleports started), ``from_route`` (connections over edges a
    step skipped, read from the vehicle's route)."""

    rows: list[Maneuver]
    steps: int
    step_length_s: float
    end_s: float
    departed: int
    arrived: int
    teleports: int
    from_route: int


def mining_key(config: Path | str, seed: int) -> str:
    """The cache key of a mining run (module docstring); a missing input counts as such."""
    from wmds_service.scenarios.sumo_source import sumo_version

    h = hashlib.sha256()
    for part in (_CACHE_FORMAT, str(int(seed)), sumo_version()):
        h.update(part.encode() + b"\0")
    for fname in MINING_FILES:
        h.update((_PACKAGE / fname).read_bytes() + b"\0")
    for path in input_files(config):
        h.update(path.name.encode() + b"\0")
        h.update(path.read_bytes() if path.is_file() else b"(missing)")
        h.update(b"\0")
    return h.hexdigest()


def _store(run: MiningRun, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    data = asdict(run)
    for row in data["rows"]:  # JSON has no NaN: a vehicle still driving at the end
        if math.isnan(row["arrival_s"]):
            row["arrival_s"] = None
    with atomic_write(path) as f:
        json.dump(data, f)


def _fetch(path: Path) -> MiningRun | None:
    try:
        data = json.loads(path.read_text())
        rows = [Maneuver(**{**r, "arrival_s": math.nan if r["arrival_s"] is None
                            else float(r["arrival_s"])}) for r in data.pop("rows")]
        return MiningRun(rows=rows, **data)
    except (OSError, ValueError, KeyError, TypeError):
        return None  # unreadable or stale entry: mine again


def mine_run(config: Path | str, seed: int = 0, *, use_cache: bool = True,
             cache_dir: Path | str | None = None) -> MiningRun:
    """Every maneuver of every vehicle of the scenario (one run in a child process, or the
    cached result of the same inputs: module docstring), with the run's figures.

    Raises
    ------
    InputError
        The config is missing or SUMO cannot load it (field ``sumo_config``).
    ScenarioError
        SUMO failed while running.
    """
    from wmds_service.scenarios.traffic import default_cache_dir

    path = check_config(config)
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    entry = root / "mining" / f"{mining_key(path, seed)}.json"
    if use_cache and (cached := _fetch(entry)) is not None:
        return cached
    load_check(path, seed)
    try:
        out = run_target(MINE_TARGET, {"config": str(path.resolve()), "seed": int(seed)},
                         timeout_s=SIMULATION_TIMEOUT_S)
    except ChildFailed as exc:
        raise from_child(exc, f"'{config}'") from exc
    rows = sorted(zip(out["begin_s"].tolist(), out["vehicle"].tolist(), out["kind"].tolist(),
                      out["end_s"].tolist(), out["junction"].tolist(),
                      out["signalised"].tolist(), out["depart_s"].tolist(),
                      out["arrival_s"].tolist(), strict=True))
    found = [Maneuver(i, v, k, b, e, j, bool(sig), d, a)
             for i, (b, v, k, e, j, sig, d, a) in enumerate(rows)]
    run = MiningRun(found, int(out["steps"]), float(out["step_length_s"]),
                    float(out["sim_end_s"]), int(out["departed"]), int(out["arrived"]),
                    int(out["teleports"]), int(out["from_route"]))
    if use_cache:
        _store(run, entry)
    return run


def mine(config: Path | str, seed: int = 0) -> list[Maneuver]:
    """Every maneuver of every vehicle of the scenario (:func:`mine_run`'s rows)."""
    return mine_run(config, seed).rows


def maneuver_run(config: Path | str, index: int, seed: int = 0, *,
                 lead_in_s: float = LEAD_IN_S, lead_out_s: float = LEAD_OUT_S) -> ConfigRun:
    """The ego run of mined maneuver ``index``: its vehicle, the window widened by the
    lead-in and run-out and kept within the vehicle's drive."""
    found = mine(config, seed)
    if not 0 <= index < len(found):
        raise InputError("maneuver", f"index {index} out of range: the scenario has "
                         f"{len(found)} maneuvers (valid: 0..{len(found) - 1}, see "
                         "`wmds sumo-maneuvers`)")
    m = found[index]
    begin = max(m.depart_s, m.begin_s - lead_in_s)
    end = m.end_s + lead_out_s
    if not math.isnan(m.arrival_s):
        end = min(end, m.arrival_s)
    return ConfigRun(str(config), m.vehicle, begin, end)


def _edge(lane: str) -> str:
    return lane.rsplit("_", 1)[0]


class _Miner:
    """Per-step bookkeeping of the mining (inside the child)."""

    def __init__(self, traci: Any) -> None:  # noqa: ANN401 - the libsumo module
        self.traci = traci
        self.tls_links: set[tuple[str, str]] = set()
        for tls in traci.trafficlight.getIDList():
            for links in traci.trafficlight.getControlledLinks(tls):
                for link in links:
                    self.tls_links.add((link[0], link[1]))
        # lane -> to lane (and "edge:" + to edge) -> (dir, signalised)
        self.links: dict[str, dict[str, tuple[str, bool]]] = {}
        self.to_junction: dict[str, str] = {}
        self.rows: list[tuple[str, str, float, float, str, bool]] = []
        self.lane: dict[str, str] = {}
        self.normal: dict[str, str] = {}
        self.entered: dict[str, float] = {}
        self.fresh: set[str] = set()
        self.halt: dict[str, list[Any]] = {}
        # pull-out candidates: vehicle -> (phase, begin, edge of the stop); phases: _AWAIT
        # (departed at a stop, not stopped yet: SUMO stops it in a later step, in a parking
        # area after rolling to a free lot), _STOPPED, _LEAVING (begin set: pulling out)
        self.pull: dict[str, tuple[int, float, str]] = {}
        self.depart: dict[str, float] = {}
        self.arrival: dict[str, float] = {}
        self.from_route = 0

    def _link(self, a: str, b: str) -> tuple[str, bool] | None:
        """(dir, signalised) of the connection from lane ``a`` to lane ``b`` (or, if that
        lane pair has no link, from ``a`` to ``b``'s edge); None if there is none."""
        table = self.links.get(a)
        if table is None:
            table = {}
            for link in self.traci.lane.getLinks(a):
                value = (link[6], (a, link[0]) in self.tls_links)
                table.setdefault(link[0], value)
                table.setdefault("edge:" + _edge(link[0]), value)
            self.links[a] = table
        return table.get(b, table.get("edge:" + _edge(b)))

    def _edge_link(self, a: str, b: str) -> tuple[str, bool] | None:
        """(dir, signalised) of a connection from edge ``a`` to edge ``b`` (any lanes)."""
        for k in range(self.traci.edge.getLaneNumber(a)):
            found = self._link(f"{a}_{k}", f"{b}_0")
            if found is not None:
                return found
        return None

    def _junction(self, edge: str) -> str:
        j = self.to_junction.get(edge)
        if j is None:
            j = self.to_junction[edge] = self.traci.edge.getToJunction(edge)
        return j

    def departed(self, vid: str, t: float) -> None:
        tc = self.traci.constants
        self.traci.vehicle.subscribe(vid, (tc.VAR_LANE_ID, tc.VAR_SPEED, tc.VAR_STOPSTATE))
        self.depart[vid] = t
        self.fresh.add(vid)
        v = self.traci.vehicle
        edge = self._stop_edge(vid)
        if edge:
            self.pull[vid] = (_STOPPED if v.isStopped(vid) else _AWAIT, math.nan, edge)
        elif abs(v.getLateralLanePosition(vid)) > POSITION_EPS_M:
            self.pull[vid] = (_LEAVING, t, "")

    def _stop_edge(self, vid: str) -> str:
        """The edge of the vehicle's next scheduled stop if it departs at that stop, else
        ``""``."""
        v = self.traci.vehicle
        stops = v.getStops(vid, 1)
        lane = v.getLaneID(vid)
        if not stops or not lane or _edge(stops[0].lane) != _edge(lane):
            return ""
        pos = float(v.getLanePosition(vid))
        inside = stops[0].startPos - POSITION_EPS_M <= pos <= stops[0].endPos + POSITION_EPS_M
        return _edge(lane) if inside else ""

    def teleported(self, vid: str) -> None:
        """A teleport starts: the next lane it reaches is not a connection it drove."""
        self.normal.pop(vid, None)
        self.entered.pop(vid, None)

    def step(self, t: float, results: Mapping[str, Mapping[int, Any]]) -> None:
        tc = self.traci.constants
        for vid, data in results.items():
            lane = data[tc.VAR_LANE_ID]
            speed = data[tc.VAR_SPEED]
            stopped = bool(data[tc.VAR_STOPSTATE] & 1)
            if lane != self.lane.get(vid):
                self.lane[vid] = lane
                if lane.startswith(":"):
                    self.entered.setdefault(vid, t)
                elif lane:
                    prev = self.normal.get(vid)
                    if prev is not None and _edge(prev) != _edge(lane):
                        self._passed(vid, prev, lane, self.entered.get(vid, t), t)
                    self.normal[vid] = lane
                    self.entered.pop(vid, None)
            if vid in self.fresh:
                # the departure step: the speed is the insertion speed, not a driven one
                # (SUMO's tripinfo starts counting waiting at the next step too)
                self.fresh.discard(vid)
                continue
            halting = speed <= HALT_SPEED_M_S
            halt = self.halt.get(vid)
            if halting and halt is None:
                self.halt[vid] = self._halt_start(vid, t, lane, stopped)
            elif halting and stopped and halt is not None:
                halt[3] = True  # the halt is (or ends) at a scheduled stop
            elif not halting and halt is not None:
                self._halt_end(vid, t)
            if vid in self.pull:
                self._pull_step(vid, t, speed, lane, stopped)

    def _pull_step(self, vid: str, t: float, speed: float, lane: str, stopped: bool) -> None:
        phase, begin, edge = self.pull[vid]
        if phase == _LEAVING:
            if speed >= PULL_OUT_DONE_M_S:
                self._pull_end(vid, t)
            return
        if phase == _AWAIT and stopped:
            self.pull[vid] = (_STOPPED, begin, edge)
        elif phase == _STOPPED and not stopped:
            self.pull[vid] = (_LEAVING, t, edge)
            self._pull_step(vid, t, speed, lane, stopped)
        elif phase == _AWAIT and lane and _edge(lane) != edge:
            del self.pull[vid]  # left the stop's edge without stopping: no pull-out

    def _passed(self, vid: str, a: str, b: str, begin: float, t: float) -> None:
        """The vehicle went from normal lane ``a`` to normal lane ``b`` of another edge."""
        found = self._link(a, b)
        if found is not None:
            self._turn(vid, found, _edge(a), begin, t)
            return
        # one step took it over at least one whole edge: the edges between from its route
        route = self.traci.vehicle.getRoute(vid)
        j = int(self.traci.vehicle.getRouteIndex(vid))
        ea = _edge(a)
        i = next((k for k in range(min(j, len(route)) - 1, -1, -1) if route[k] == ea), None)
        if i is None or j >= len(route) or route[j] != _edge(b):
            return  # not along its route (rerouted in the same step): nothing known
        for x, y in zip(route[i:j], route[i + 1:j + 1], strict=True):
            link = self._edge_link(x, y)
            if link is not None:
                self.from_route += 1
                self._turn(vid, link, x, begin, t)

    def _turn(self, vid: str, link: tuple[str, bool], from_edge: str, begin: float,
              t: float) -> None:
        kind = TURN_OF_DIR.get(link[0])
        if kind is not None:
            self.rows.append((vid, kind, begin, t, self._junction(from_edge), link[1]))

    def _halt_start(self, vid: str, t: float, lane: str, stopped: bool) -> list[Any]:
        """[begin, junction ahead, light ahead, at a scheduled stop] of a new halt."""
        tls = any(d <= TLS_AHEAD_M for _id, _i, d, _s in self.traci.vehicle.getNextTLS(vid))
        junction = "" if not lane else (lane[1:].rsplit("_", 2)[0] if lane.startswith(":")
                                        else self._junction(_edge(lane)))
        return [t, junction, tls, stopped]

    def _halt_end(self, vid: str, t: float) -> None:
        t0, junction, tls, scheduled = self.halt.pop(vid)
        if not scheduled and t - t0 >= MIN_STOP_S - 1e-9:
            self.rows.append((vid, "stop", t0, t, junction, tls))

    def _pull_end(self, vid: str, t: float) -> None:
        _phase, t0, _edge_id = self.pull.pop(vid)
        lane = self.normal.get(vid, "")
        self.rows.append((vid, "pull-out", t0, t,
                          self._junction(_edge(lane)) if lane else "", False))

    def arrived(self, vid: str, t: float) -> None:
        self.arrival[vid] = t
        if vid in self.halt:
            self._halt_end(vid, t)
        if vid in self.pull and self.pull[vid][0] == _LEAVING:
            self._pull_end(vid, t)
        self.pull.pop(vid, None)
        self.fresh.discard(vid)
        for table in (self.lane, self.normal, self.entered):
            table.pop(vid, None)


def mine_in_child(config: str, seed: int) -> dict[str, np.ndarray]:
    """Run the scenario to its end and return the maneuver rows as columns (call only inside
    a child process: :data:`MINE_TARGET`)."""
    import libsumo as traci

    with tempfile.TemporaryDirectory(prefix="wmds-mine-") as tmp:
        log = Path(tmp) / "sumo-errors.log"
        start_sumo(traci, config, seed, log)
        try:
            miner = _Miner(traci)
            sim_end = float(traci.simulation.getEndTime())
            dt = float(traci.simulation.getDeltaT())
            t = float(traci.simulation.getTime())
            steps = teleports = 0
            while traci.simulation.getMinExpectedNumber() > 0:
                if (sim_end >= 0.0 and t >= sim_end - 1e-9) or t > MAX_SIM_TIME_S:
                    break
                traci.simulationStep()
                steps += 1
                t = float(traci.simulation.getTime())
                for vid in traci.simulation.getDepartedIDList():
                    miner.departed(vid, t)
                for vid in traci.simulation.getStartingTeleportIDList():
                    miner.teleported(vid)
                    teleports += 1
                miner.step(t, traci.vehicle.getAllSubscriptionResults())
                for vid in traci.simulation.getArrivedIDList():
                    miner.arrived(vid, t)
        except traci.TraCIException as exc:
            raise RuntimeError(sumo_errors(log, str(exc))) from exc
        finally:
            traci.close()
    for vid in list(miner.halt):  # still halting at the end: a stop up to the end
        miner._halt_end(vid, t)
    rows = miner.rows
    return {
        "vehicle": np.array([r[0] for r in rows], dtype=str),
        "kind": np.array([r[1] for r in rows], dtype=str),
        "begin_s": np.array([r[2] for r in rows], dtype=np.float64),
        "end_s": np.array([r[3] for r in rows], dtype=np.float64),
        "junction": np.array([r[4] for r in rows], dtype=str),
        "signalised": np.array([r[5] for r in rows], dtype=bool),
        "depart_s": np.array([miner.depart[r[0]] for r in rows], dtype=np.float64),
        "arrival_s": np.array([miner.arrival.get(r[0], math.nan) for r in rows],
                              dtype=np.float64),
        "steps": np.asarray(steps), "step_length_s": np.asarray(dt),
        "sim_end_s": np.asarray(t), "departed": np.asarray(len(miner.depart)),
        "arrived": np.asarray(len(miner.arrival)), "teleports": np.asarray(teleports),
        "from_route": np.asarray(miner.from_route),
    }
