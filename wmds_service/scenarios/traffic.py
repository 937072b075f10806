"""The traffic scenario registry: SUMO and highway-env scenarios and uploaded trajectories.

Contract (used by the CLI, the runner and the service):

``TRAFFIC_SCENARIOS: dict[str, ScenarioInfo]``
    Every SUMO (``source="sumo"``) and highway-env (``source="highway-env"``) scenario,
    with ``cueing_on_by_default=True``.
``build_traffic_reference(name, dt_s=0.001, seed=0) -> ReferenceMotion``
    Simulates the scenario in a worker process and builds its smooth reference
    (:mod:`.path_reference`). A simulator failure raises :class:`ScenarioError` with the
    simulator's message; the caller keeps running. The same ``(name, dt_s, seed)`` gives
    the identical reference, bit for bit.
``load_trajectory_file(path, dt_s=0.001) -> ReferenceMotion``
    An uploaded CSV / MCAP trajectory (see :mod:`.trajectory_file`).

Caching: a finished reference is stored as ``.npz`` under
``<cache>/traffic-ref/<key>.npz``, where the key is the SHA-256 of the scenario name, seed,
sample time, the scenario's input files (SUMO) or the highway-env / gymnasium versions, the
numpy / scipy versions and the source code of the reference pipeline; SUMO networks are
built under ``<cache>/sumo-build/``. ``<cache>`` is the ``cache_dir`` argument, else
``$WMDS_CACHE_DIR``, else ``~/.cache/wmds``. A cached reference is the same bytes the
pipeline produces (npz stores float64 exactly).
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from importlib.metadata import version
from pathlib import Path

import numpy as np

from wmds_service.reference import SIGNAL_UNITS, ReferenceMotion
from wmds_service.scenarios import highway_source, sumo_source
from wmds_service.scenarios.base import ScenarioError, ScenarioInfo
from wmds_service.scenarios.trajectory_file import load_trajectory_file

__all__ = [
    "TRAFFIC_SCENARIOS",
    "build_traffic_reference",
    "build_traffic_references",
    "default_cache_dir",
    "load_trajectory_file",
]

_CACHE_FORMAT = "wmds-traffic-ref-1"
_PIPELINE_FILES = ("path_reference.py", "sumo_source.py", "highway_source.py",
                   "_reverse_park.py", "_worker.py", "traffic.py")

TRAFFIC_SCENARIOS: dict[str, ScenarioInfo] = {
    **{
        s.name: ScenarioInfo(name=s.name, source="sumo", description=s.description,
                             duration_s=s.duration_s, cueing_on_by_default=True)
        for s in sumo_source.SUMO_SCENARIOS.values()
    },
    **{
        s.name: ScenarioInfo(name=s.name, source="highway-env", description=s.description,
                             duration_s=s.duration_s, cueing_on_by_default=True)
        for s in highway_source.HIGHWAY_SCENARIOS.values()
    },
}


def default_cache_dir() -> Path:
    """``$WMDS_CACHE_DIR`` if set, else ``~/.cache/wmds``."""
    env = os.environ.get("WMDS_CACHE_DIR")
    return Path(env) if env else Path.home() / ".cache" / "wmds"


def _cache_key(name: str, dt_s: float, seed: int) -> str:
    h = hashlib.sha256()
    for part in (_CACHE_FORMAT, name, str(int(seed)), float(dt_s).hex(),
                 version("numpy"), version("scipy")):
        h.update(part.encode() + b"\0")
    here = Path(__file__).resolve().parent
    for fname in _PIPELINE_FILES:
        h.update((here / fname).read_bytes() + b"\0")
    if name in sumo_source.SUMO_SCENARIOS:
        h.update(sumo_source.scenario_digest(sumo_source.SUMO_SCENARIOS[name]).encode())
    else:
        h.update(f"highway-env {version('highway-env')} gymnasium {version('gymnasium')}"
                 .encode())
    return h.hexdigest()


def _save(ref: ReferenceMotion, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: getattr(ref, k) for k in SIGNAL_UNITS}
    fd, tmp = tempfile.mkstemp(prefix=".ref-", suffix=".npz", dir=path.parent)
    os.close(fd)
    try:
        np.savez(tmp, **arrays, _name=np.array(ref.name), _source=np.array(ref.source),
                 _description=np.array(ref.description), _dt_s=np.float64(ref.dt_s))
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


def _load(path: Path) -> ReferenceMotion | None:
    try:
        with np.load(path, allow_pickle=False) as z:
            kw = {k: np.array(z[k]) for k in SIGNAL_UNITS}
            return ReferenceMotion(name=str(z["_name"]), source=str(z["_source"]),
                                   description=str(z["_description"]),
                                   dt_s=float(z["_dt_s"]), **kw)
    except (OSError, KeyError, ValueError):
        return None  # unreadable or stale entry: rebuild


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
    if name not in TRAFFIC_SCENARIOS:
        raise ScenarioError(f"unknown traffic scenario '{name}' "
                            f"(known: {', '.join(TRAFFIC_SCENARIOS)})")
    if not (isinstance(dt_s, int | float) and 0.0 < float(dt_s) <= 0.1):
        raise ScenarioError(f"scenario '{name}': dt_s must be in (0, 0.1] s, got {dt_s!r}")
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or not (
            0 <= int(seed) < 2**31):
        raise ScenarioError(f"scenario '{name}': seed must be an integer in [0, 2^31), "
                            f"got {seed!r}")
    root = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    entry = root / "traffic-ref" / f"{_cache_key(name, dt_s, seed)}.npz"
    if use_cache and entry.is_file():
        cached = _load(entry)
        if cached is not None:
            return cached
    if name in sumo_source.SUMO_SCENARIOS:
        rec = sumo_source.simulate(name, seed, build_root=root / "sumo-build")
        ref = sumo_source.reference_from_record(name, rec, float(dt_s))
    else:
        rec = highway_source.simulate(name, seed)
        ref = highway_source.reference_from_record(name, rec, float(dt_s))
    if use_cache:
        _save(ref, entry)
    return ref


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
