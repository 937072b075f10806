"""The traffic sources: SUMO and highway-env scenarios behind the reference cache.

Contract (used by :mod:`.registry`, the CLI and the service through it):

``TRAFFIC_SOURCES: dict[str, TrafficSource]``
    One :class:`TrafficSource` per simulator (``"sumo"``, ``"highway-env"``), each a
    :class:`~wmds_service.scenarios.base.ScenarioSource`.
``TRAFFIC_SCENARIOS: dict[str, ScenarioInfo]``
    Every SUMO (``source="sumo"``) and highway-env (``source="highway-env"``) scenario,
    with ``cueing_on_by_default=True``.
``build_traffic_reference(name, dt_s=0.001, seed=0) -> ReferenceMotion``
    Simulates the scenario in a child process and builds its smooth reference
    (:mod:`.path_reference`). A simulator failure raises :class:`ScenarioError` with the
    simulator's message; the caller keeps running. The same ``(name, dt_s, seed)`` gives
    the identical reference, bit for bit.

Caching: a finished reference is stored as ``.npz`` under
``<cache>/traffic-ref/<key>.npz``, where the key is the SHA-256 of the scenario name, seed,
sample time, what the simulator declares as its inputs (SUMO: the scenario files and the
SUMO version; highway-env: the highway-env / gymnasium versions), the numpy / scipy versions
and the source code of the reference pipeline (:data:`PIPELINE_FILES`); SUMO networks are
built under ``<cache>/sumo-build/``. ``<cache>`` is the ``cache_dir`` argument, else
``$WMDS_CACHE_DIR``, else ``~/.cache/wmds``. A cached reference is the same bytes the
pipeline produces (npz stores float64 exactly).
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

from wmds_service.files import atomic_write
from wmds_service.reference import SIGNAL_UNITS, ReferenceMotion
from wmds_service.scenarios import highway_source, sumo_source
from wmds_service.scenarios.base import ScenarioError, ScenarioInfo, TrafficSimulator

__all__ = [
    "PIPELINE_FILES",
    "TRAFFIC_SCENARIOS",
    "TRAFFIC_SOURCES",
    "TrafficSource",
    "build_traffic_reference",
    "build_traffic_references",
    "default_cache_dir",
]

_CACHE_FORMAT = "wmds-traffic-ref-1"
_PACKAGE = Path(__file__).resolve().parents[1]
#: The code a traffic reference depends on (paths below ``wmds_service/``), in the cache key.
PIPELINE_FILES = ("scenarios/path_reference.py", "scenarios/sumo_source.py",
                  "scenarios/highway_source.py", "scenarios/_reverse_park.py",
                  "scenarios/traffic.py", "processes/launcher.py", "processes/child.py")


def default_cache_dir() -> Path:
    """``$WMDS_CACHE_DIR`` if set, else ``~/.cache/wmds``."""
    env = os.environ.get("WMDS_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "wmds"


def _cache_key(simulator: TrafficSimulator, name: str, dt_s: float, seed: int) -> str:
    from importlib.metadata import version  # 25 ms of imports: only when a cache is keyed

    h = hashlib.sha256()
    for part in (_CACHE_FORMAT, name, str(int(seed)), float(dt_s).hex(),
                 version("numpy"), version("scipy")):
        h.update(part.encode() + b"\0")
    for fname in PIPELINE_FILES:
        h.update((_PACKAGE / fname).read_bytes() + b"\0")
    h.update(simulator.input_digest(name).encode())
    return h.hexdigest()


def _save(ref: ReferenceMotion, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: getattr(ref, k) for k in SIGNAL_UNITS}
    with atomic_write(path, "wb") as f:
        np.savez(f, **arrays, _name=np.array(ref.name), _source=np.array(ref.source),
                 _description=np.array(ref.description), _dt_s=np.float64(ref.dt_s))


def _load(path: Path) -> ReferenceMotion | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            kw = {k: np.array(z[k]) for k in SIGNAL_UNITS}
            return ReferenceMotion(name=str(z["_name"]), source=str(z["_source"]),
                                   description=str(z["_description"]),
                                   dt_s=float(z["_dt_s"]), **kw)
    except (OSError, KeyError, ValueError):
        return None  # unreadable or stale entry: rebuild


class TrafficSource:
    """A traffic simulator as a scenario source: simulation in a child process, the smooth
    reference of the ego, and the reference cache (module docstring).

    Parameters
    ----------
    simulator : TrafficSimulator
    """

    def __init__(self, simulator: TrafficSimulator) -> None:
        self.simulator = simulator

    @property
    def kind(self) -> str:
        return self.simulator.kind

    @property
    def scenarios(self) -> Mapping[str, ScenarioInfo]:
        return self.simulator.scenarios

    def reference(self, key: str, dt_s: float, seed: int = 0) -> ReferenceMotion:
        """The reference of scenario ``key`` (see :func:`build_traffic_reference`)."""
        return self.build(key, dt_s, seed)

    def build(self, name: str, dt_s: float = 0.001, seed: int = 0, *,
              cache_dir: Path | str | None = None, use_cache: bool = True) -> ReferenceMotion:
        """The reference of scenario ``name``, from the cache where it is there."""
        if name not in self.scenarios:
            raise ScenarioError(f"unknown {self.kind} scenario '{name}' "
                                f"(known: {', '.join(self.scenarios)})")
        if not (isinstance(dt_s, int | float) and 0.0 < float(dt_s) <= 0.1):
            raise ScenarioError(f"scenario '{name}': dt_s must be in (0, 0.1] s, got {dt_s!r}")
        if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not (
                0 <= int(seed) < 2**31):
            raise ScenarioError(f"scenario '{name}': seed must be an integer in [0, 2^31), "
                                f"got {seed!r}")
        root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
        entry = root / "traffic-ref" / f"{_cache_key(self.simulator, name, dt_s, seed)}.npz"
        if use_cache and entry.is_file():
            cached = _load(entry)
            if cached is not None:
                return cached
        rec = self.simulator.simulate(name, int(seed), root)
        ref = self.simulator.reference_from_record(name, rec, float(dt_s))
        if use_cache:
            _save(ref, entry)
        return ref


TRAFFIC_SOURCES: dict[str, TrafficSource] = {
    sim.kind: TrafficSource(sim) for sim in (sumo_source.SIMULATOR, highway_source.SIMULATOR)
}
TRAFFIC_SCENARIOS: dict[str, ScenarioInfo] = {
    name: info for source in TRAFFIC_SOURCES.values() for name, info in source.scenarios.items()
}
_SOURCE_OF: dict[str, TrafficSource] = {
    name: source for source in TRAFFIC_SOURCES.values() for name in source.scenarios
}


def build_traffic_reference(name: str, dt_s: float = 0.001, seed: int = 0, *,
                            cache_dir: Path | str | None = None,
                            use_cache: bool = True) -> ReferenceMotion:
    """The reference motion of a SUMO or highway-env scenario.

    Parameters
    ----------
    name : str
        A key of :data:`TRAFFIC_SCENARIOS`.
    dt_s : float
        Sample time of the reference (s).
    seed : int
        Traffic seed (SUMO ``--seed``; highway-env ``reset(seed=...)``).
    cache_dir : path, optional
        Cache root (see module docstring).
    use_cache : bool
        Read and write the reference cache; the simulation runs regardless when False.
        (The built SUMO networks are always kept: they depend only on the scenario files.)

    Returns
    -------
    ReferenceMotion

    Raises
    ------
    ScenarioError
        Unknown name, bad ``dt_s`` or ``seed``, or the simulator's failure message.
    """
    source = _SOURCE_OF.get(name)
    if source is None:
        raise ScenarioError(f"unknown traffic scenario '{name}' "
                            f"(known: {', '.join(TRAFFIC_SCENARIOS)})")
    return source.build(name, dt_s, seed, cache_dir=cache_dir, use_cache=use_cache)


def build_traffic_references(names: Sequence[str], dt_s: float = 0.001, seed: int = 0, *,
                             cache_dir: Path | str | None = None, use_cache: bool = True,
                             max_workers: int = 2
                             ) -> dict[str, ReferenceMotion | ScenarioError]:
    """Build several references concurrently (each simulation in its own process).

    Returns a dict name -> reference, or the :class:`ScenarioError` of a scenario that
    failed (the others are still built).
    """
    def one(name: str) -> ReferenceMotion | ScenarioError:
        try:
            return build_traffic_reference(name, dt_s, seed, cache_dir=cache_dir,
                                           use_cache=use_cache)
        except ScenarioError as exc:
            return exc

    with ThreadPoolExecutor(max_workers=max(1, int(max_workers))) as pool:
        return dict(zip(names, pool.map(one, names), strict=True))
