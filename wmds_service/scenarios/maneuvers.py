"""Maneuver mining: run a SUMO configuration once and list what every vehicle does.

The scenario runs as in :mod:`.sumocfg_source` (same forced options, same seed, so a mined
window is the same traffic when the ego is then run on its own). Every vehicle is subscribed
to its lane and speed on departure; per step the mining looks at what changed:

* **Turns** (``right-turn``, ``left-turn``, ``u-turn``): when a vehicle reaches a normal lane
  of another edge, the connection it took is the link of its previous normal lane to that
  lane (libsumo ``lane.getLinks``); its SUMO direction ``dir`` is ``r``, ``l`` or ``t``
  (partial turns ``R``/``L`` and straight ``s`` are not turns here). The window is from the
  first step on the junction-internal lane (or on the new lane, if a step skipped the
  junction) to the first step on the new lane; ``junction`` is the to-junction of the
  previous edge; ``signalised`` is true if a traffic light controls that link
  (``trafficlight.getControlledLinks``).
* **Stops** (``stop``): the speed below :data:`HALT_SPEED_M_S` (SUMO's own halting threshold
  for waiting time) for at least :data:`MIN_STOP_S`, not at a scheduled stop (at lights, in
  queues, yielding); ``junction`` is the next junction ahead, ``signalised`` true if a
  traffic light is within :data:`TLS_AHEAD_M` ahead.
* **Pull-outs** (``pull-out``): a vehicle that departs at a stop (a parking area or a
  roadside stop) or with a non-zero lateral position; from its departure to the first step
  at :data:`PULL_OUT_DONE_M_S` after it moved off.

Rows are sorted by ``(begin_s, vehicle, kind)``; their position in that list is the
``index`` that ``wmds run --sumo-config ... --maneuver INDEX`` takes.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from wmds_service.errors import InputError
from wmds_service.processes.launcher import ChildFailed, run_target
from wmds_service.scenarios.base import SIMULATION_TIMEOUT_S
from wmds_service.scenarios.sumocfg_source import (
    MAX_SIM_TIME_S,
    ConfigRun,
    check_config,
    from_child,
    load_check,
    start_sumo,
    sumo_errors,
)

KINDS: tuple[str, ...] = ("right-turn", "left-turn", "u-turn", "pull-out", "stop")
#: SUMO connection direction -> maneuver kind.
TURN_OF_DIR: dict[str, str] = {"r": "right-turn", "l": "left-turn", "t": "u-turn"}
#: Below this speed a vehicle is halting (m/s): SUMO's threshold for waiting time.
HALT_SPEED_M_S = 0.1
#: Shortest halt reported as a stop (s).
MIN_STOP_S = 1.0
#: A traffic light within this distance ahead makes a stop ``signalised`` (m).
TLS_AHEAD_M = 50.0
#: A pull-out ends at the first step at this speed after moving off (m/s).
PULL_OUT_DONE_M_S = 5.0
#: Lead-in before and run-out after a mined window when it is run (s).
LEAD_IN_S = 5.0
LEAD_OUT_S = 3.0
#: The child-process target of the mining (:func:`mine_in_child`).
MINE_TARGET = "wmds_service.scenarios.maneuvers:mine_in_child"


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


def mine(config: Path | str, seed: int = 0) -> list[Maneuver]:
    """Every maneuver of every vehicle of the scenario (one run in a child process).

    Raises
    ------
    InputError
        The config is missing or SUMO cannot load it (field ``sumo_config``).
    ScenarioError
        SUMO failed while running.
    """
    path = check_config(config)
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
    return [Maneuver(i, v, k, b, e, j, bool(sig), d, a)
            for i, (b, v, k, e, j, sig, d, a) in enumerate(rows)]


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
        self.links: dict[str, dict[str, str]] = {}
        self.to_junction: dict[str, str] = {}
        self.rows: list[tuple[str, str, float, float, str, bool]] = []
        self.lane: dict[str, str] = {}
        self.normal: dict[str, str] = {}
        self.entered: dict[str, float] = {}
        self.halt: dict[str, tuple[float, str, bool, bool]] = {}
        self.pull: dict[str, tuple[float, bool]] = {}
        self.depart: dict[str, float] = {}
        self.arrival: dict[str, float] = {}

    def _dir(self, a: str, b: str) -> str | None:
        table = self.links.get(a)
        if table is None:
            table = {}
            for link in self.traci.lane.getLinks(a):
                table.setdefault(link[0], link[6])
                table.setdefault("edge:" + _edge(link[0]), link[6])
            self.links[a] = table
        return table.get(b, table.get("edge:" + _edge(b)))

    def _junction(self, edge: str) -> str:
        j = self.to_junction.get(edge)
        if j is None:
            j = self.to_junction[edge] = self.traci.edge.getToJunction(edge)
        return j

    def departed(self, vid: str, t: float) -> None:
        tc = self.traci.constants
        self.traci.vehicle.subscribe(vid, (tc.VAR_LANE_ID, tc.VAR_SPEED))
        self.depart[vid] = t
        if (self.traci.vehicle.isStopped(vid)
                or abs(self.traci.vehicle.getLateralLanePosition(vid)) > 1e-6):
            self.pull[vid] = (t, False)

    def step(self, t: float, results: Mapping[str, Mapping[int, Any]]) -> None:
        tc = self.traci.constants
        for vid, data in results.items():
            lane = data[tc.VAR_LANE_ID]
            speed = data[tc.VAR_SPEED]
            if lane != self.lane.get(vid):
                self.lane[vid] = lane
                if lane.startswith(":"):
                    self.entered.setdefault(vid, t)
                elif lane:
                    prev = self.normal.get(vid)
                    if prev is not None and _edge(prev) != _edge(lane):
                        self._connection(vid, prev, lane, self.entered.get(vid, t), t)
                    self.normal[vid] = lane
                    self.entered.pop(vid, None)
            halting = speed < HALT_SPEED_M_S
            if halting and vid not in self.halt:
                self.halt[vid] = self._halt_start(vid, t, lane)
            elif not halting and vid in self.halt:
                self._halt_end(vid, t)
            pull = self.pull.get(vid)
            if pull is not None:
                if not halting and not pull[1]:
                    self.pull[vid] = (pull[0], True)
                elif pull[1] and speed >= PULL_OUT_DONE_M_S:
                    self._pull_end(vid, t)

    def _connection(self, vid: str, a: str, b: str, begin: float, t: float) -> None:
        kind = TURN_OF_DIR.get(self._dir(a, b) or "")
        if kind is not None:
            self.rows.append((vid, kind, begin, t, self._junction(_edge(a)),
                              (a, b) in self.tls_links))

    def _halt_start(self, vid: str, t: float, lane: str) -> tuple[float, str, bool, bool]:
        v = self.traci.vehicle
        scheduled = bool(v.isStopped(vid))
        tls = any(d <= TLS_AHEAD_M for _id, _i, d, _s in v.getNextTLS(vid))
        junction = "" if not lane else (lane[1:].rsplit("_", 2)[0] if lane.startswith(":")
                                        else self._junction(_edge(lane)))
        return (t, junction, tls, scheduled)

    def _halt_end(self, vid: str, t: float) -> None:
        t0, junction, tls, scheduled = self.halt.pop(vid)
        if not scheduled and t - t0 >= MIN_STOP_S - 1e-9:
            self.rows.append((vid, "stop", t0, t, junction, tls))

    def _pull_end(self, vid: str, t: float) -> None:
        t0, _moved = self.pull.pop(vid)
        lane = self.normal.get(vid, "")
        self.rows.append((vid, "pull-out", t0, t,
                          self._junction(_edge(lane)) if lane else "", False))

    def arrived(self, vid: str, t: float) -> None:
        self.arrival[vid] = t
        if vid in self.halt:
            self._halt_end(vid, t)
        if vid in self.pull and self.pull[vid][1]:
            self._pull_end(vid, t)
        self.pull.pop(vid, None)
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
            t = float(traci.simulation.getTime())
            while traci.simulation.getMinExpectedNumber() > 0:
                if (sim_end >= 0.0 and t >= sim_end - 1e-9) or t > MAX_SIM_TIME_S:
                    break
                traci.simulationStep()
                t = float(traci.simulation.getTime())
                for vid in traci.simulation.getDepartedIDList():
                    miner.departed(vid, t)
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
    }
