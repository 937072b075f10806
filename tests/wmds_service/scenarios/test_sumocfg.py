"""Users' SUMO scenarios on networks nobody hand-wrote: generated in the test with SUMO's own
tools (netgenerate grid and random networks with traffic lights, randomTrips/duarouter).

The mining is checked against the routes read independently with sumolib: for every vehicle,
the directions of the connections between consecutive route edges (sumolib's reading of the
net file) give the turns it must make; libsumo's links of the lanes it actually drove (the
mining) must give the same multiset, and the same signalised flags.
"""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from wmds_service.cli.registry import main as wmds_main
from wmds_service.errors import InputError
from wmds_service.reference import SIGNAL_UNITS
from wmds_service.scenarios import maneuvers as mining
from wmds_service.scenarios.path_reference import reference_quality
from wmds_service.scenarios.sumo_generate import GeneratedScenario, generate_scenario
from wmds_service.scenarios.sumocfg_source import (
    SUMOCFG_SOURCE,
    ConfigRun,
    make_spec,
    override_note,
    parse_spec,
    simulate_config,
    sumo_command,
)

DT_S = 0.001
TURN_DIRS = {"r": "right-turn", "l": "left-turn", "t": "u-turn"}


@pytest.fixture(scope="module")
def grid(tmp_path_factory: pytest.TempPathFactory) -> GeneratedScenario:
    return generate_scenario(tmp_path_factory.mktemp("grid"), network="grid", size=4,
                             seed=7, end_s=150.0, period_s=2.0, tls="all")


@pytest.fixture(scope="module")
def random_net(tmp_path_factory: pytest.TempPathFactory) -> GeneratedScenario:
    return generate_scenario(tmp_path_factory.mktemp("rand"), network="random", size=40,
                             seed=3, end_s=150.0, period_s=2.5, tls="guess")


@pytest.fixture(scope="module")
def grid_mined(grid: GeneratedScenario) -> list[mining.Maneuver]:
    return mining.mine(grid.config, seed=0)


def route_turns(scn: GeneratedScenario) -> dict[str, Counter[tuple[str, bool]]]:
    """Per vehicle: (kind, signalised) of every turn of its route, read with sumolib."""
    import sumolib

    net = sumolib.net.readNet(str(scn.net))
    out: dict[str, Counter[tuple[str, bool]]] = {}
    for veh in sumolib.xml.parse(str(scn.routes), "vehicle"):
        edges = veh.route[0].edges.split()
        turns: Counter[tuple[str, bool]] = Counter()
        for a, b in zip(edges[:-1], edges[1:], strict=True):
            conns = net.getEdge(a).getConnections(net.getEdge(b))
            dirs = {c.getDirection() for c in conns}
            assert len(dirs) == 1, (veh.id, a, b, dirs)  # one direction per edge pair
            kind = TURN_DIRS.get(dirs.pop())
            if kind is not None:
                signalised = {c.getTLSID() != "" for c in conns}
                assert len(signalised) == 1
                turns[(kind, signalised.pop())] += 1
        out[veh.id] = turns
    return out


def mined_turns(rows: list[mining.Maneuver]) -> dict[str, Counter[tuple[str, bool]]]:
    out: dict[str, Counter[tuple[str, bool]]] = {}
    for m in rows:
        if m.kind in TURN_DIRS.values():
            out.setdefault(m.vehicle, Counter())[(m.kind, m.signalised)] += 1
    return out


def _compare(scn: GeneratedScenario, rows: list[mining.Maneuver]) -> Counter[str]:
    expected = route_turns(scn)
    found = mined_turns(rows)
    for vid, turns in expected.items():
        assert found.get(vid, Counter()) == turns, vid
    assert set(found) <= set(expected)
    total: Counter[str] = Counter()
    for turns in expected.values():
        for (kind, _sig), n in turns.items():
            total[kind] += n
    return total


def test_mining_finds_every_turn_of_the_grid_routes(grid: GeneratedScenario,
                                                   grid_mined: list[mining.Maneuver]) -> None:
    total = _compare(grid, grid_mined)
    # the demand really has all three kinds, and every junction is signalised
    assert total["left-turn"] > 10 and total["right-turn"] > 10 and total["u-turn"] > 0
    assert all(m.signalised for m in grid_mined if m.kind == "left-turn")
    # rows: sorted, indexed, windows inside the vehicle's drive
    assert [m.index for m in grid_mined] == list(range(len(grid_mined)))
    keys = [(m.begin_s, m.vehicle, m.kind) for m in grid_mined]
    assert keys == sorted(keys)
    for m in grid_mined:
        assert m.depart_s <= m.begin_s <= m.end_s
        assert math.isnan(m.arrival_s) or m.end_s <= m.arrival_s
    # with a light at every junction, someone waits at red
    assert any(m.kind == "stop" and m.signalised for m in grid_mined)


def test_mining_finds_every_turn_of_the_random_network_routes(
        random_net: GeneratedScenario) -> None:
    rows = mining.mine(random_net.config, seed=0)
    total = _compare(random_net, rows)
    assert total["left-turn"] > 5 and total["right-turn"] > 5
    sig = {m.signalised for m in rows if m.kind in ("left-turn", "right-turn")}
    assert sig == {True, False}  # tls.guess: some junctions have lights, some not



def test_mining_over_edges_a_step_skips(tmp_path: Path) -> None:
    """A grid of 16 m edges run at the config's 1.5 s step: vehicles cross whole edges and
    junctions within one step; the connections in between come from their routes and the
    turns still match the routes read with sumolib (collisions only warned and no
    teleports, so every route is driven as written)."""
    scn = generate_scenario(tmp_path, network="grid", size=6, seed=5, end_s=150.0,
                            period_s=1.5, tls="all", spacing_m=30.0)
    scn.config.write_text(scn.config.read_text().replace(
        '<time><begin value="0"/></time>',
        '<time><begin value="0"/><step-length value="1.5"/></time>').replace(
        '<time-to-teleport value="-1"/>',
        '<time-to-teleport value="-1"/><collision.action value="warn"/>'))
    run = mining.mine_run(scn.config, seed=0)
    assert run.step_length_s == 1.5 and run.teleports == 0
    assert run.from_route > 5  # the route's edges were needed
    total = _compare(scn, run.rows)
    assert total["left-turn"] > 50 and total["right-turn"] > 50 and total["u-turn"] > 0


def _pick(rows: list[mining.Maneuver], kind: str) -> mining.Maneuver:
    # the first of the kind whose vehicle drives on for the run-out after it
    for m in rows:
        if m.kind == kind and m.begin_s - m.depart_s > 6.0 and (
                math.isnan(m.arrival_s) or m.arrival_s - m.end_s > 4.0):
            return m
    raise AssertionError(f"no {kind} in the generated demand")


@pytest.mark.parametrize(("kind", "turn_rad"), [("left-turn", math.pi / 2),
                                                ("right-turn", -math.pi / 2),
                                                ("u-turn", math.pi)])
def test_turn_egos_give_smooth_references_turning_the_right_way(
        grid: GeneratedScenario, grid_mined: list[mining.Maneuver], kind: str,
        turn_rad: float) -> None:
    m = _pick(grid_mined, kind)
    run = mining.maneuver_run(grid.config, m.index, seed=0)
    assert run.ego == m.vehicle
    assert run.begin_s == pytest.approx(m.begin_s - mining.LEAD_IN_S)
    assert run.end_s == pytest.approx(m.end_s + mining.LEAD_OUT_S)
    ref = SUMOCFG_SOURCE.reference(make_spec(run)[len("sumocfg:"):], DT_S, seed=0)
    q = reference_quality(ref)
    assert q["jerk_p99_abs"] <= 10.0
    assert q["yaw_acc_max_abs"] <= 3.0
    assert ref.duration_s == pytest.approx(run.end_s - run.begin_s, abs=DT_S)
    for name in SIGNAL_UNITS:
        assert np.all(np.isfinite(getattr(ref, name))), name
    # the heading turns by the connection's angle (grid: right angles; U-turn: half a turn;
    # a U-turn in SUMO's right-hand traffic turns left)
    assert float(ref.yaw_rad[-1] - ref.yaw_rad[0]) == pytest.approx(turn_rad, abs=0.15)


def test_left_turn_run_gives_finite_metrics(grid: GeneratedScenario,
                                            grid_mined: list[mining.Maneuver]) -> None:
    from wmds_service.runner import prepare_sumo_config_job, run_job

    m = _pick(grid_mined, "left-turn")
    job, ref = prepare_sumo_config_job(mining.maneuver_run(grid.config, m.index), "dynCLC")
    assert job.scenario.source == "sumocfg" and job.scenario.cueing_on_by_default
    _result, metrics = run_job(job, reference=ref)
    flat: list[float] = []

    def walk(node: object) -> None:
        if isinstance(node, dict):
            for v in node.values():
                walk(v)
        elif isinstance(node, list | tuple):
            for v in node:
                walk(v)
        elif isinstance(node, float) and not isinstance(node, bool):
            flat.append(node)

    walk(metrics["errors"])
    walk(metrics["workspace"])
    assert flat and all(math.isfinite(v) for v in flat)


def test_same_seed_same_reference_bit_for_bit(grid: GeneratedScenario,
                                             grid_mined: list[mining.Maneuver]) -> None:
    m = _pick(grid_mined, "right-turn")
    key = make_spec(ConfigRun(str(grid.config), m.vehicle, m.begin_s - 2.0, m.end_s + 2.0))
    a = SUMOCFG_SOURCE.reference(key[len("sumocfg:"):], DT_S, seed=0)
    b = SUMOCFG_SOURCE.reference(key[len("sumocfg:"):], DT_S, seed=0)
    for name in SIGNAL_UNITS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name
    assert mining.mine(grid.config, seed=0) == mining.mine(grid.config, seed=0)


def test_spec_round_trip_and_override_note(grid: GeneratedScenario, tmp_path: Path) -> None:
    run = ConfigRun(str(grid.config), "veh 1&2", 1.5, 20.0)
    assert parse_spec(make_spec(run)) == run
    note = override_note(grid.config, 5)
    assert "--step-method.ballistic true (config: unset)" in note and "--seed 5" in note
    assert "step length SUMO's default 1 s (config: unset)" in note
    # a config's own step length is the one the run uses (and says so)
    own = tmp_path / "own.sumocfg"
    own.write_text(grid.config.read_text().replace(
        '<time><begin value="0"/></time>',
        '<time><begin value="0"/><step-length value="0.5"/></time>'))
    for name in ("net.net.xml", "routes.rou.xml"):
        (tmp_path / name).symlink_to(grid.config.parent / name)
    assert "step length the config's 0.5 s" in override_note(own, 0)
    cmd = sumo_command(own, 0, tmp_path / "log")
    assert cmd[cmd.index("--step-length") + 1] == "0.5"
    m = next(r for r in mining.mine(own) if r.kind == "left-turn")
    rec = simulate_config(ConfigRun(str(own), m.vehicle, m.begin_s, m.end_s))
    assert np.allclose(np.diff(rec["t_s"]), 0.5)
    own.write_text(own.read_text().replace('value="0.5"', 'value="fast"'))
    with pytest.raises(InputError, match="step-length must be a positive number of seconds, "
                                         "got 'fast'") as err:
        mining.mine(own)
    assert err.value.field == "sumo_config" and str(own) in str(err.value)


# --- pull-outs and stops, checked against SUMO's own outputs ---------------------------------


@pytest.fixture(scope="module")
def with_stops(grid: GeneratedScenario, tmp_path_factory: pytest.TempPathFactory
               ) -> tuple[Path, set[str]]:
    """The grid with vehicles that depart from parking areas and from roadside stops
    (``departPos="stop"``) and vehicles that stop at a roadside stop on their way; the
    config writes SUMO's tripinfo, stop and FCD (per-step speed) outputs. Returns the config
    and the ids of the vehicles written to depart at a stop."""
    import sumolib

    folder = tmp_path_factory.mktemp("stops")
    for name in ("net.net.xml", "routes.rou.xml"):
        (folder / name).symlink_to(grid.config.parent / name)
    net = sumolib.net.readNet(str(grid.net))
    edges = sorted((e for e in net.getEdges() if e.getLength() > 80.0), key=lambda e: e.getID())
    far = {e.getID(): max(edges, key=lambda f: f.getFromNode().getCoord()[0]
                          - e.getFromNode().getCoord()[0] + abs(f.getFromNode().getCoord()[1]
                                                                - e.getFromNode().getCoord()[1]))
           for e in edges}
    additional = ["<additional>"]
    vehicles: list[tuple[float, str]] = []
    departing: set[str] = set()
    for k, edge in enumerate(edges[:9]):
        eid = edge.getID()
        path, _cost = net.getShortestPath(edge, far[eid])
        route = " ".join(e.getID() for e in path)
        depart = 4.0 + 9.0 * k
        if k % 3 == 0:  # from a parking area
            additional.append(f'  <parkingArea id="pa{k}" lane="{eid}_0" startPos="20" '
                              f'endPos="60" roadsideCapacity="2"/>')
            vid = f"park{k}"
            vehicles.append((depart, f'  <vehicle id="{vid}" depart="{depart:g}" '
                                     f'departPos="stop"><route edges="{route}"/><stop '
                                     f'parkingArea="pa{k}" duration="8"/></vehicle>'))
            departing.add(vid)
        elif k % 3 == 1:  # from a roadside stop
            vid = f"kerb{k}"
            vehicles.append((depart, f'  <vehicle id="{vid}" depart="{depart:g}" '
                                     f'departPos="stop"><route edges="{route}"/><stop '
                                     f'lane="{eid}_0" endPos="50" duration="6"/></vehicle>'))
            departing.add(vid)
        else:  # departs at the start of its edge and stops at the kerb of its second edge
            second = path[1].getID()
            vehicles.append((depart, f'  <vehicle id="via{k}" depart="{depart:g}"><route '
                                     f'edges="{route}"/><stop lane="{second}_0" endPos="50" '
                                     f'duration="6"/></vehicle>'))
    (folder / "stops.add.xml").write_text("\n".join([*additional, "</additional>", ""]))
    (folder / "stops.rou.xml").write_text(
        "\n".join(["<routes>", *(v for _d, v in sorted(vehicles)), "</routes>", ""]))
    config = folder / "run.sumocfg"
    config.write_text(
        '<configuration>\n  <input><net-file value="net.net.xml"/>'
        '<route-files value="routes.rou.xml,stops.rou.xml"/>'
        '<additional-files value="stops.add.xml"/></input>\n'
        '  <output><tripinfo-output value="tripinfo.xml"/>'
        '<stop-output value="stops.xml"/><fcd-output value="fcd.xml"/>'
        '<fcd-output.attributes value="speed"/><precision value="6"/></output>\n'
        '  <processing><time-to-teleport value="-1"/></processing>\n</configuration>\n')
    return config, departing


@pytest.fixture(scope="module")
def stops_mined(with_stops: tuple[Path, set[str]]) -> mining.MiningRun:
    return mining.mine_run(with_stops[0], seed=0)


def test_pull_outs_are_exactly_the_departures_at_a_stop(
        with_stops: tuple[Path, set[str]], stops_mined: mining.MiningRun) -> None:
    import sumolib

    config, departing = with_stops
    folder = config.parent
    trips = {t.id: t for t in sumolib.xml.parse(str(folder / "tripinfo.xml"), "tripinfo")}
    areas = {pa.id: pa for pa in sumolib.xml.parse(str(folder / "stops.add.xml"),
                                                   "parkingArea")}
    first_stop: dict[str, object] = {}
    for st in sumolib.xml.parse(str(folder / "stops.xml"), "stopinfo"):
        first_stop.setdefault(st.id, st)
    # SUMO's own account: the first stop is on the lane the vehicle departed on, and the
    # departure position is within the stop (the parking area's extent, the kerb stop's end)
    from_sumo = set()
    for vid, st in first_stop.items():
        trip = trips[vid]
        pos = float(trip.departPos)
        if st.parkingArea:
            pa = areas[st.parkingArea]
            inside = float(pa.startPos) <= pos <= float(pa.endPos)
        else:
            inside = abs(pos - float(st.pos)) <= 0.1
        if trip.departLane == st.lane and inside:
            from_sumo.add(vid)
    assert from_sumo == departing  # SUMO did what the routes say
    pulls = [m for m in stops_mined.rows if m.kind == "pull-out"]
    assert sorted(m.vehicle for m in pulls) == sorted(departing)  # each exactly once
    dt = stops_mined.step_length_s
    for m in pulls:
        ended = float(first_stop[m.vehicle].ended)
        # from leaving the stop (SUMO's stop end; mined times are the step after) ...
        assert ended <= m.begin_s <= ended + dt + 1e-9, m
        # ... to the first step at the pull-out speed, within the vehicle's drive
        assert m.begin_s < m.end_s <= float(trips[m.vehicle].arrival) + dt + 1e-9
    assert {m.vehicle for m in stops_mined.rows if m.vehicle.startswith("via")}  # they drove



def test_pull_outs_from_a_lateral_position(grid: GeneratedScenario, tmp_path: Path) -> None:
    """With SUMO's sublane model, vehicles that depart at the right edge of their lane
    (``departPosLat="right"``) are pull-outs from their departure; SUMO's tripinfo output
    (``departPosLat``) says which vehicles started off the lane's centre."""
    import sumolib

    for name in ("net.net.xml", "routes.rou.xml"):
        (tmp_path / name).symlink_to(grid.config.parent / name)
    routes = list(sumolib.xml.parse(str(grid.routes), "vehicle"))
    side = []
    for k, veh in enumerate(routes[5:20:5]):
        side.append(f'  <vehicle id="side{k}" depart="{float(veh.depart) + 0.5:g}" '
                    f'departPosLat="right"><route edges="{veh.route[0].edges}"/></vehicle>')
    (tmp_path / "side.rou.xml").write_text("<routes>\n" + "\n".join(side) + "\n</routes>\n")
    config = tmp_path / "run.sumocfg"
    config.write_text(
        '<configuration>\n  <input><net-file value="net.net.xml"/>'
        '<route-files value="routes.rou.xml,side.rou.xml"/></input>\n'
        '  <output><tripinfo-output value="tripinfo.xml"/></output>\n'
        '  <processing><lateral-resolution value="0.8"/>'
        '<time-to-teleport value="-1"/></processing>\n</configuration>\n')
    run = mining.mine_run(config, seed=0)
    trips = {t.id: t for t in sumolib.xml.parse(str(tmp_path / "tripinfo.xml"), "tripinfo")}
    off_centre = {v for v, t in trips.items() if abs(float(t.departPosLat)) > 0.1}
    assert off_centre == {"side0", "side1", "side2"}
    pulls = [m for m in run.rows if m.kind == "pull-out"]
    assert sorted(m.vehicle for m in pulls) == sorted(off_centre)
    for m in pulls:
        assert m.begin_s == m.depart_s < m.end_s


def _halts_from_fcd(folder: Path, dt: float) -> dict[str, list[float]]:
    """Per vehicle, the begin times of its halts recounted from SUMO's FCD output: from its
    second step on, runs of steps at or below 0.1 m/s lasting at least 1 s, none of whose
    steps is within one of its scheduled stops (SUMO's stop output)."""
    import sumolib

    stops: dict[str, list[tuple[float, float]]] = {}
    for st in sumolib.xml.parse(str(folder / "stops.xml"), "stopinfo"):
        stops.setdefault(st.id, []).append((float(st.started), float(st.ended)))
    speeds: dict[str, list[tuple[float, float]]] = {}
    for step in sumolib.xml.parse(str(folder / "fcd.xml"), "timestep"):
        for veh in step.vehicle or []:
            speeds.setdefault(veh.id, []).append((float(step.time), float(veh.speed)))
    out: dict[str, list[float]] = {}
    for vid, trace in speeds.items():
        runs: list[list[float]] = []
        for k, (t, v) in enumerate(trace[1:], start=1):
            if v <= 0.1:
                if runs and runs[-1][1] == trace[k - 1][0]:
                    runs[-1][1] = t
                else:
                    runs.append([t, t])
        for t0, t1 in runs:
            end = t1 + dt  # the first step moving again (or the arrival)
            scheduled = any(a <= t1 + 1e-9 and t0 <= b + 1e-9 for a, b in stops.get(vid, []))
            if not scheduled and end - t0 >= 1.0 - 1e-9:
                out.setdefault(vid, []).append(t0)
    return out


def test_stops_are_the_halts_in_sumos_own_output(with_stops: tuple[Path, set[str]],
                                                 stops_mined: mining.MiningRun) -> None:
    """Per vehicle, the mined stops are the halts recounted from SUMO's FCD output; for the
    vehicles without scheduled stops they are exactly SUMO's tripinfo ``waitingCount`` (its
    own count of halts; for vehicles with stops SUMO sometimes counts the step in which one
    comes to rest at the stop, before it is marked stopped, which the mining leaves out)."""
    import sumolib

    folder = with_stops[0].parent
    dt = stops_mined.step_length_s
    assert dt >= mining.MIN_STOP_S  # every SUMO halt lasts >= 1 s
    mined: dict[str, list[float]] = {}
    for m in stops_mined.rows:
        if m.kind == "stop":
            mined.setdefault(m.vehicle, []).append(m.begin_s)
    recount = _halts_from_fcd(folder, dt)
    assert {v: len(b) for v, b in recount.items()} == {v: len(b) for v, b in mined.items()}
    for vid, begins in recount.items():  # the same halts; FCD's time stamp is the step's
        # start, the mining's the time after the step
        assert np.allclose(np.array(mined[vid]) - np.array(begins), dt), vid
    trips = {t.id: t for t in sumolib.xml.parse(str(folder / "tripinfo.xml"), "tripinfo")}
    with_stop = {st.id for st in sumolib.xml.parse(str(folder / "stops.xml"), "stopinfo")}
    assert len(with_stop) == 9
    plain = {v: int(t.waitingCount) for v, t in trips.items() if v not in with_stop}
    assert {v: n for v, n in plain.items() if n} == {v: len(b) for v, b in mined.items()
                                                     if v not in with_stop}
    assert sum(plain.values()) > 20  # the lights make queues
    assert stops_mined.departed == len(trips) == stops_mined.arrived
    assert stops_mined.teleports == 0


# --- bad input: exit 2 naming the file or field and what is valid ------------------------


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str]:
    code = wmds_main(list(argv))
    return code, capsys.readouterr().err


def test_missing_sumocfg_is_exit_2_naming_the_file(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "nope.sumocfg"
    code, err = _cli(capsys, "run", "--sumo-config", str(missing), "--ego", "1",
                     "--out", str(tmp_path / "o"))
    assert code == 2 and "sumo_config" in err and str(missing) in err and "does not exist" in err
    code, err = _cli(capsys, "sumo-maneuvers", str(missing))
    assert code == 2 and str(missing) in err
    assert not (tmp_path / "o").exists()


def test_net_sumo_cannot_load_passes_sumos_message_on(grid: GeneratedScenario, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    (tmp_path / "broken.net.xml").write_text("this is no net\n")
    cfg = tmp_path / "broken.sumocfg"
    cfg.write_text('<configuration><input><net-file value="broken.net.xml"/>'
                   "</input></configuration>")
    code, err = _cli(capsys, "sumo-maneuvers", str(cfg))
    assert code == 2 and "sumo_config" in err and "SUMO cannot load" in err
    # SUMO's own words, with the file and line
    assert (f"Error: invalid document structure In file '{tmp_path / 'broken.net.xml'}' "
            "At line/column 2/1") in err
    code, err = _cli(capsys, "run", "--sumo-config", str(cfg), "--ego", "1", "--out",
                     str(tmp_path / "o"))
    assert code == 2 and "Error: invalid document structure" in err
    # a net file that is missing; a net whose edges name undefined junctions (SUMO crashes)
    cfg.write_text('<configuration><input><net-file value="gone.net.xml"/>'
                   "</input></configuration>")
    code, err = _cli(capsys, "sumo-maneuvers", str(cfg))
    assert code == 2 and f"Error: File '{tmp_path / 'gone.net.xml'}' is not accessible" in err
    (tmp_path / "broken.net.xml").write_text("<net><edge id='a' from='x' to='y'>"
                                             "<lane id='a_0' index='0' length='10' "
                                             "shape='0,0 10,0'/></edge></net>")
    cfg.write_text('<configuration><input><net-file value="broken.net.xml"/>'
                   "</input></configuration>")
    code, err = _cli(capsys, "sumo-maneuvers", str(cfg))
    assert code == 2 and "SUMO cannot load" in err and "crashed" in err
    # a file that is not a SUMO configuration at all
    bad = tmp_path / "x.sumocfg"
    bad.write_text("<routes/>")
    with pytest.raises(InputError, match="not a SUMO configuration"):
        mining.mine(bad)


def test_ego_that_never_departs_lists_some_that_do(grid: GeneratedScenario, tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, err = _cli(capsys, "run", "--sumo-config", str(grid.config), "--ego", "ghost",
                     "--out", str(tmp_path / "o"))
    assert code == 2 and "ego: vehicle 'ghost' never departs" in err
    assert "vehicles that do: 0, 1, 2" in err


def test_window_outside_the_drive_names_field_and_valid_range(
        grid: GeneratedScenario, grid_mined: list[mining.Maneuver], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    m = next(r for r in grid_mined if not math.isnan(r.arrival_s) and r.depart_s > 1.0)
    drive = f"drives from {m.depart_s:g} s to {m.arrival_s:g} s"
    base = ("run", "--sumo-config", str(grid.config), "--ego", m.vehicle, "--out",
            str(tmp_path / "o"))
    code, err = _cli(capsys, *base, "--begin", f"{m.depart_s - 1.0:g}")
    assert code == 2 and "begin_s" in err and "before the departure" in err and drive in err
    code, err = _cli(capsys, *base, "--end", f"{m.arrival_s + 5.0:g}")
    assert code == 2 and "end_s" in err and "after the arrival" in err and drive in err
    code, err = _cli(capsys, *base, "--begin", "30", "--end", "20")
    assert code == 2 and "end_s: must be after begin_s" in err
    code, err = _cli(capsys, "run", "--sumo-config", str(grid.config), "--maneuver", "99999",
                     "--out", str(tmp_path / "o"))
    assert code == 2 and "maneuver" in err and f"valid: 0..{len(grid_mined) - 1}" in err
    code, err = _cli(capsys, "sumo-maneuvers", str(grid.config), "--kind", "left,stop")
    assert code == 2 and "unknown maneuver kind 'left'" in err and "right-turn" in err
    assert not (tmp_path / "o").exists()


# -- the mining cache ---------------------------------------------------------------------


def _dump(run: mining.MiningRun) -> str:
    import dataclasses
    import json

    return json.dumps(dataclasses.asdict(run))  # NaN arrivals compare equal as text


def test_mining_is_cached_by_the_files_it_reads(grid: GeneratedScenario, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    import shutil

    cache = tmp_path / "cache"
    first = mining.mine_run(grid.config, cache_dir=cache)
    (entry,) = (cache / "mining").glob("*.json")
    assert [m.row() for m in first.rows] == [m.row() for m in mining.mine(grid.config)]

    def no_sumo(*_a: object, **_k: object) -> None:
        raise AssertionError("SUMO ran although the inputs are unchanged")

    with monkeypatch.context() as m:  # the same files and seed: no SUMO run at all
        m.setattr(mining, "run_target", no_sumo)
        m.setattr(mining, "load_check", no_sumo)
        assert _dump(mining.mine_run(grid.config, cache_dir=cache)) == _dump(first)
        entry.write_text("{not json")  # a damaged entry is mined again, not trusted
        with pytest.raises(AssertionError, match="SUMO ran"):
            mining.mine_run(grid.config, cache_dir=cache)
    assert _dump(mining.mine_run(grid.config, cache_dir=cache)) == _dump(first)

    # a copy with one vehicle less in its routes: another key, mined again
    copy = tmp_path / "copy"
    shutil.copytree(grid.config.parent, copy)
    routes = copy / grid.routes.name
    text = routes.read_text()
    start = text.index("<vehicle ")
    routes.write_text(text[:start] + text[text.index("</vehicle>", start) + 10:])
    other = mining.mine_run(copy / grid.config.name, cache_dir=cache)
    assert len(list((cache / "mining").glob("*.json"))) == 2
    assert other.departed == first.departed - 1
    assert mining.mining_key(copy / grid.config.name, 0) != mining.mining_key(grid.config, 0)
    assert mining.mining_key(grid.config, 1) != mining.mining_key(grid.config, 0)  # the seed
