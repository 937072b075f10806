"""Generated SUMO scenarios (for tests and benchmarks): SUMO's own tools, from the wheel.

:func:`generate_scenario` (small networks for the tests) and :func:`generate_city` (a city of
thousands of vehicles for the benchmark) build a network with ``netgenerate`` (a grid or a
random network, traffic lights on), random demand with ``randomTrips.py`` (routed by
``duarouter``), and a ``run.sumocfg`` naming both. Nothing here is hand-written network
data; the same arguments give the same files (every tool gets an explicit seed).
"""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from wmds_service.scenarios.base import ScenarioError


@dataclass(frozen=True, slots=True, kw_only=True)
class GeneratedScenario:
    """Paths of a generated scenario."""

    config: Path
    net: Path
    routes: Path


def _sumo_home() -> Path:
    import sumo

    return Path(sumo.SUMO_HOME)


def _run(cmd: list[str], cwd: Path) -> None:
    env = dict(os.environ, SUMO_HOME=str(_sumo_home()))
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, check=False,
                          timeout=900)
    if proc.returncode != 0:
        raise ScenarioError(f"{Path(cmd[0]).name} {' '.join(cmd[1:3])} failed: "
                            f"{(proc.stderr or proc.stdout).strip()[-2000:]}")


def generate_scenario(folder: Path | str, *, network: str = "grid", size: int = 4,
                      lanes: int = 1, seed: int = 1, end_s: float = 200.0,
                      period_s: float = 2.0, tls: str = "all", spacing_m: float = 120.0,
                      teleport: bool = False, limit_turn_speed_m_s2: float = 2.0
                      ) -> GeneratedScenario:
    """Generate a network, random routes and ``run.sumocfg`` in ``folder``.

    Parameters
    ----------
    network : {"grid", "random"}
        ``netgenerate --grid`` with ``size`` x ``size`` junctions ``spacing_m`` apart, or
        ``netgenerate --rand`` with ``size`` growth iterations.
    lanes : int
        Lanes per direction.
    seed : int
        Seed of netgenerate (random network) and randomTrips.
    end_s, period_s : float
        randomTrips: departures from 0 to ``end_s``, one every ``period_s`` (s).
    tls : {"all", "guess"}
        Traffic lights at every junction, or where netconvert's heuristic puts them.
    teleport : bool
        False writes ``time-to-teleport -1`` (no teleports: every route is driven as it is).
    limit_turn_speed_m_s2 : float
        netconvert's ``junctions.limit-turn-speed`` (m/s^2): the speed limit on turning
        lanes for this average lateral acceleration. Default 2.0, the value of the library
        networks (``scenarios/sumo/README.md``: a careful driver); SUMO's own default is
        5.5, with which SUMO drives turns of these grids at up to 9 m/s^2 lateral
        acceleration.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    home = _sumo_home()
    net = out / "net.net.xml"
    cmd = [str(home / "bin" / "netgenerate"), "--seed", str(seed), "-L", str(lanes),
           "--no-turnarounds", "false", "--junctions.limit-turn-speed",
           f"{limit_turn_speed_m_s2:g}", "-o", net.name]
    if network == "grid":
        cmd += ["--grid", "--grid.number", str(size), "--grid.length", f"{spacing_m:g}"]
    elif network == "random":
        cmd += ["--rand", "--rand.iterations", str(size), "--rand.min-distance", "60",
                "--rand.max-distance", f"{2 * spacing_m:g}"]
    else:
        raise ValueError(f"network must be 'grid' or 'random', got {network!r}")
    if tls == "all":
        cmd += ["--default-junction-type", "traffic_light"]
    elif tls == "guess":
        cmd += ["--tls.guess", "true"]
    else:
        raise ValueError(f"tls must be 'all' or 'guess', got {tls!r}")
    _run(cmd, out)
    routes = out / "routes.rou.xml"
    _run([sys.executable, str(home / "tools" / "randomTrips.py"), "-n", net.name,
          "-o", "trips.trips.xml", "-r", routes.name, "--seed", str(seed), "-b", "0",
          "-e", f"{end_s:g}", "-p", f"{period_s:g}", "--validate", "--min-distance", "150"],
         out)
    config = out / "run.sumocfg"
    config.write_text(
        "<configuration>\n"
        f'  <input><net-file value="{net.name}"/><route-files value="{routes.name}"/></input>\n'
        '  <time><begin value="0"/></time>\n'
        + ('  <processing><time-to-teleport value="-1"/></processing>\n' if not teleport
           else "")
        + "</configuration>\n")
    return GeneratedScenario(config=config, net=net, routes=routes)


def generate_city(folder: Path | str, *, iterations: int = 500, vehicles: int = 5000,
                  duration_s: float = 3600.0, seed: int = 11,
                  limit_turn_speed_m_s2: float = 2.0) -> GeneratedScenario:
    """A city-sized scenario as a SUMO user would build one from SUMO's own tools.

    Network (``netgenerate --rand``, ``iterations`` growth steps: about that many
    junctions): blocks 80 to 240 m long, one or two lanes per direction drawn at random,
    traffic lights where netconvert's heuristic puts them (junctions whose incoming lanes
    add up to more than its speed threshold) as SUMO's gap-actuated programs, the outer
    junctions marked as fringe. Demand (``randomTrips.py`` with ``duarouter``):
    ``vehicles`` trips evenly over ``duration_s`` (one every ``duration_s / vehicles`` s),
    fringe edges weighted 5 times (through traffic), at least 300 m between origin and
    destination, routes validated (trips duarouter cannot route are dropped) and without
    loops, inserted on the best lane at the allowed speed (SUMO's advice for dense demand).
    The config keeps SUMO's defaults otherwise: step length 1 s, teleport after 300 s of
    being stuck (``time-to-teleport`` written out), LC2013 lane changing.
    ``limit_turn_speed_m_s2`` as for :func:`generate_scenario`.
    """
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    home = _sumo_home()
    net = out / "net.net.xml"
    _run([str(home / "bin" / "netgenerate"), "--seed", str(seed), "--rand",
          "--rand.iterations", str(iterations), "--rand.min-distance", "80",
          "--rand.max-distance", "240", "-L", "2", "--random-lanenumber", "--tls.guess",
          "--tls.default-type", "actuated", "--fringe.guess", "--no-turnarounds", "false",
          "--junctions.limit-turn-speed", f"{limit_turn_speed_m_s2:g}", "-o", net.name], out)
    routes = out / "routes.rou.xml"
    period = duration_s / vehicles
    _run([sys.executable, str(home / "tools" / "randomTrips.py"), "-n", net.name,
          "-o", "trips.trips.xml", "-r", routes.name, "--seed", str(seed), "-b", "0",
          "-e", f"{duration_s:g}", "-p", f"{period!r}", "--fringe-factor", "5",
          "--fringe-junctions", "--min-distance", "300", "--validate", "--remove-loops",
          "-t", 'departLane="best" departSpeed="max"'], out)
    config = out / "run.sumocfg"
    config.write_text(
        "<configuration>\n"
        f'  <input><net-file value="{net.name}"/><route-files value="{routes.name}"/></input>\n'
        '  <time><begin value="0"/></time>\n'
        '  <processing><time-to-teleport value="300"/></processing>\n'
        "</configuration>\n")
    return GeneratedScenario(config=config, net=net, routes=routes)
