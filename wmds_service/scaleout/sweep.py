"""The runs of a sweep as Dask tasks, one per run, on an existing cluster or a LocalCluster.

A worker shares no file system with the submitting machine: each task runs its
:class:`~wmds_service.studies.sweep.SweepJob` with a temporary ``out_dir`` on the worker and
returns the row together with the bytes of every file the run wrote there (``metrics.json``,
plots); the submitting process writes those files under the job's own ``out_dir``. The rows are
the same as :func:`wmds_service.studies.sweep.run_sweep` gives locally (the simulation is
deterministic), in job order.

A run whose worker dies (a segfault, ``os._exit``, the out-of-memory killer) is re-run by the
scheduler on another worker up to its ``distributed.scheduler.allowed-failures`` times (the
result is the same, the run being deterministic); after that its row carries the error and the
other runs go on.
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import uuid
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from wmds_service.scaleout.cluster import connect, parse_scheduler
from wmds_service.studies.sweep import SweepJob, run_one

FILES_KEY = "_files"


def run_one_remote(job: SweepJob) -> dict[str, Any]:
    """Run one job on a Dask worker; files of ``out_dir`` come back in the row.

    Returns
    -------
    dict
        The :func:`run_one` row; with an ``out_dir``, also ``_files``: relative path -> bytes.
    """
    if job.out_dir is None:
        return run_one(job)
    tmp = tempfile.mkdtemp(prefix="wmds-sweep-")
    try:
        row = run_one(dataclasses.replace(job, out_dir=tmp))
        root = Path(tmp)
        row[FILES_KEY] = {p.relative_to(root).as_posix(): p.read_bytes()
                          for p in sorted(root.rglob("*")) if p.is_file()}
        return row
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _write_files(out_dir: Path, files: dict[str, bytes]) -> None:
    for name, data in files.items():
        rel = Path(name)
        if rel.is_absolute() or ".." in rel.parts:
            raise ValueError(f"run file {name!r} escapes {out_dir}")
        target = out_dir / rel
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".part")
        tmp.write_bytes(data)
        os.replace(tmp, target)


def _failed(job: SweepJob, exc: BaseException) -> dict[str, Any]:
    name = type(exc).__name__
    if name == "KilledWorker":
        text = ("worker failed: the Dask worker running it died (a crash such as a segfault "
                f"or os._exit, or the worker was killed): {exc}")
    else:
        text = f"worker failed: {name}: {exc}"
    return {"scenario": job.scenario, "setup": job.setup, "params": dict(job.params),
            "error": text}


def run_on_client(client: Any, jobs: Sequence[SweepJob], *, progress: bool = True,
                  ) -> list[dict[str, Any]]:
    """Run ``jobs`` as tasks of ``client``'s cluster; rows in job order."""
    from distributed import as_completed

    tag = uuid.uuid4().hex[:12]
    futures = [client.submit(run_one_remote, job, key=f"wmds-sweep-{tag}-{i}", pure=False,
                             retries=0) for i, job in enumerate(jobs)]
    index = {f.key: i for i, f in enumerate(futures)}
    rows: list[dict[str, Any] | None] = [None] * len(jobs)
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", desc="sweep (dask)")
    try:
        for future in as_completed(futures):
            i = index[future.key]
            try:
                row = future.result()
            except Exception as exc:  # a dead worker or a broken task fails only its run
                row = _failed(jobs[i], exc)
            files = row.pop(FILES_KEY, None)
            out_dir = jobs[i].out_dir
            if files and out_dir is not None:
                _write_files(Path(out_dir), files)
            rows[i] = row
            future.release()
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    return [r for r in rows if r is not None]


def run_sweep_on_dask(jobs: Sequence[SweepJob], scheduler: str, *, progress: bool = True,
                      ) -> list[dict[str, Any]]:
    """Run ``jobs`` on the cluster named by ``scheduler`` (``tcp://HOST:PORT`` or ``local:N``).

    Raises
    ------
    InputError
        A malformed ``scheduler`` or ``distributed`` missing.
    ClusterUnreachable
        No scheduler answered.
    """
    spec = parse_scheduler(scheduler)
    with connect(spec) as client:
        return run_on_client(client, jobs, progress=progress)
