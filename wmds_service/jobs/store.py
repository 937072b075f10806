"""Persistent job store: one SQLite database in WAL mode.

Every status change is a compare-and-set (``UPDATE ... WHERE id = ? AND status = ?``), so two
parties racing on one job (a cancel and the worker finishing) cannot both win. One connection
guarded by a lock serves all threads; statements are short.
"""

from __future__ import annotations

import json
import sqlite3
import threading
import uuid
from collections.abc import Iterable, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path

from wmds_service.jobs.errors import IdempotencyConflict, QueueFull
from wmds_service.jobs.models import TRANSITIONS, ArtifactInfo, Job, JobSpec, JobStatus

SCHEMA_VERSION = 1

_SCHEMA = """
CREATE TABLE IF NOT EXISTS jobs (
    seq INTEGER PRIMARY KEY AUTOINCREMENT,
    id TEXT NOT NULL UNIQUE,
    status TEXT NOT NULL,
    spec TEXT NOT NULL,
    spec_sha256 TEXT NOT NULL,
    idempotency_key TEXT UNIQUE,
    created_at TEXT NOT NULL,
    started_at TEXT,
    finished_at TEXT,
    error TEXT,
    summary TEXT,
    pid INTEGER
);
CREATE INDEX IF NOT EXISTS jobs_by_status ON jobs (status, seq);
CREATE TABLE IF NOT EXISTS artifacts (
    job_id TEXT NOT NULL REFERENCES jobs (id),
    name TEXT NOT NULL,
    size_bytes INTEGER NOT NULL,
    sha256 TEXT NOT NULL,
    PRIMARY KEY (job_id, name)
);
"""

_COLUMNS = "seq, id, status, spec, created_at, started_at, finished_at, error, summary, pid"


def _now() -> datetime:
    return datetime.now(UTC)


def _iso(value: datetime | None) -> str | None:
    return None if value is None else value.isoformat(timespec="microseconds")


def _parse_time(value: str | None) -> datetime | None:
    return None if value is None else datetime.fromisoformat(value)


class JobStore:
    """Jobs and their artifacts in ``path`` (created with its tables if missing).

    Parameters
    ----------
    path : Path
        The SQLite database file.
    """

    def __init__(self, path: Path) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        self._lock = threading.Lock()
        self._db = sqlite3.connect(path, check_same_thread=False, isolation_level=None)
        self._db.execute("PRAGMA journal_mode=WAL")
        # WAL + NORMAL survives a killed process (not a power cut) without an fsync per commit.
        self._db.execute("PRAGMA synchronous=NORMAL")
        self._db.execute("PRAGMA busy_timeout=5000")
        self._db.execute("PRAGMA foreign_keys=ON")
        with self._lock:
            version = self._db.execute("PRAGMA user_version").fetchone()[0]
            if version not in (0, SCHEMA_VERSION):
                raise RuntimeError(f"{path}: job store schema {version}, expected {SCHEMA_VERSION}")
            self._db.executescript(_SCHEMA)
            self._db.execute(f"PRAGMA user_version={SCHEMA_VERSION}")

    def close(self) -> None:
        """Close the database connection."""
        with self._lock:
            self._db.close()

    @property
    def journal_mode(self) -> str:
        """SQLite journal mode (``wal``)."""
        with self._lock:
            return str(self._db.execute("PRAGMA journal_mode").fetchone()[0])

    # -- create and read ---------------------------------------------------------------------

    def create(
        self,
        spec: JobSpec,
        *,
        idempotency_key: str | None = None,
        max_queued: int | None = None,
    ) -> tuple[Job, bool]:
        """Add a queued job, or return the one an earlier request with the same key made.

        Parameters
        ----------
        spec : JobSpec
            What to run.
        idempotency_key : str, optional
            Client-chosen key; a repeat with an equal spec returns the first job.
        max_queued : int, optional
            Refuse with :class:`QueueFull` when this many jobs already wait.

        Returns
        -------
        job : Job
        created : bool
            False when an earlier job was returned for the key.

        Raises
        ------
        IdempotencyConflict
            The key was used before with a different spec.
        QueueFull
            ``max_queued`` jobs already wait.
        """
        fingerprint = spec.fingerprint()
        with self._lock, self._db:
            self._db.execute("BEGIN IMMEDIATE")
            if idempotency_key is not None:
                row = self._db.execute(
                    f"SELECT {_COLUMNS}, spec_sha256 FROM jobs WHERE idempotency_key = ?",
                    (idempotency_key,),
                ).fetchone()
                if row is not None:
                    if row[-1] != fingerprint:
                        raise IdempotencyConflict(
                            "Idempotency-Key was already used with a different request body",
                            job_id=row[1],
                        )
                    return self._job(row[:-1]), False
            if max_queued is not None:
                (waiting,) = self._db.execute(
                    "SELECT COUNT(*) FROM jobs WHERE status = ?", (JobStatus.QUEUED.value,)
                ).fetchone()
                if waiting >= max_queued:
                    raise QueueFull(f"{waiting} jobs are queued; try again later")
            job = Job(id=uuid.uuid4().hex, status=JobStatus.QUEUED, spec=spec, created_at=_now())
            self._db.execute(
                "INSERT INTO jobs (id, status, spec, spec_sha256, idempotency_key, created_at)"
                " VALUES (?, ?, ?, ?, ?, ?)",
                (
                    job.id,
                    job.status.value,
                    json.dumps(spec.to_dict()),
                    fingerprint,
                    idempotency_key,
                    _iso(job.created_at),
                ),
            )
            return job, True

    def get(self, job_id: str) -> Job | None:
        """The job with this id, or None."""
        with self._lock:
            row = self._db.execute(
                f"SELECT {_COLUMNS} FROM jobs WHERE id = ?", (job_id,)
            ).fetchone()
        return None if row is None else self._job(row)

    def page(
        self, *, status: JobStatus | None = None, limit: int = 50, before: int | None = None
    ) -> tuple[list[Job], int | None]:
        """Jobs newest first, one page.

        Parameters
        ----------
        status : JobStatus, optional
            Only jobs in this status.
        limit : int
            Page size.
        before : int, optional
            Cursor from the previous page: only jobs older than it.

        Returns
        -------
        jobs : list of Job
        next_cursor : int or None
            Pass as ``before`` for the next page; None on the last page.
        """
        where: list[str] = []
        args: list[object] = []
        if status is not None:
            where.append("status = ?")
            args.append(status.value)
        if before is not None:
            where.append("seq < ?")
            args.append(before)
        sql = f"SELECT {_COLUMNS} FROM jobs"
        if where:
            sql += " WHERE " + " AND ".join(where)
        sql += " ORDER BY seq DESC LIMIT ?"
        with self._lock:
            rows = self._db.execute(sql, (*args, limit + 1)).fetchall()
        more = len(rows) > limit
        rows = rows[:limit]
        return [self._job(row) for row in rows], (rows[-1][0] if more else None)

    def with_status(self, status: JobStatus) -> list[Job]:
        """All jobs in ``status``, oldest first."""
        with self._lock:
            rows = self._db.execute(
                f"SELECT {_COLUMNS} FROM jobs WHERE status = ? ORDER BY seq", (status.value,)
            ).fetchall()
        return [self._job(row) for row in rows]

    def count(self, status: JobStatus) -> int:
        """Number of jobs in ``status``."""
        with self._lock:
            (n,) = self._db.execute(
                "SELECT COUNT(*) FROM jobs WHERE status = ?", (status.value,)
            ).fetchone()
        return int(n)

    def next_queued(self) -> Job | None:
        """The oldest queued job, or None."""
        with self._lock:
            row = self._db.execute(
                f"SELECT {_COLUMNS} FROM jobs WHERE status = ? ORDER BY seq LIMIT 1",
                (JobStatus.QUEUED.value,),
            ).fetchone()
        return None if row is None else self._job(row)

    def artifacts(self, job_id: str) -> list[ArtifactInfo]:
        """Artifacts recorded for a job, by name."""
        with self._lock:
            rows = self._db.execute(
                "SELECT name, size_bytes, sha256 FROM artifacts WHERE job_id = ? ORDER BY name",
                (job_id,),
            ).fetchall()
        return [ArtifactInfo(name=n, size_bytes=s, sha256=h) for n, s, h in rows]

    # -- changes -----------------------------------------------------------------------------

    def transition(
        self,
        job_id: str,
        expected: JobStatus,
        new: JobStatus,
        *,
        error: str | None = None,
        summary: Mapping[str, float] | None = None,
        artifacts: Sequence[ArtifactInfo] = (),
    ) -> Job | None:
        """Compare-and-set the status; record the outcome with it in one transaction.

        Parameters
        ----------
        job_id : str
        expected : JobStatus
            The status the job must have now.
        new : JobStatus
            The status to set; ``(expected, new)`` must be in :data:`TRANSITIONS`.
        error : str, optional
            Error message (failed jobs).
        summary : mapping, optional
            Headline metrics (succeeded jobs).
        artifacts : sequence of ArtifactInfo
            Files of a succeeded job.

        Returns
        -------
        Job or None
            The updated job, or None when the job was not in ``expected`` (someone else won).
        """
        if (expected, new) not in TRANSITIONS:
            raise ValueError(f"illegal job transition {expected} -> {new}")
        now = _iso(_now())
        sets = ["status = ?"]
        args: list[object] = [new.value]
        if new is JobStatus.RUNNING:
            sets.append("started_at = ?")
            args.append(now)
        else:
            sets += ["finished_at = ?", "pid = NULL"]
            args.append(now)
        if error is not None:
            sets.append("error = ?")
            args.append(error)
        if summary is not None:
            sets.append("summary = ?")
            args.append(json.dumps(dict(summary)))
        with self._lock, self._db:
            self._db.execute("BEGIN IMMEDIATE")
            cursor = self._db.execute(
                f"UPDATE jobs SET {', '.join(sets)} WHERE id = ? AND status = ?",
                (*args, job_id, expected.value),
            )
            if cursor.rowcount != 1:
                return None
            self._db.executemany(
                "INSERT OR REPLACE INTO artifacts (job_id, name, size_bytes, sha256)"
                " VALUES (?, ?, ?, ?)",
                [(job_id, a.name, a.size_bytes, a.sha256) for a in artifacts],
            )
            row = self._db.execute(
                f"SELECT {_COLUMNS} FROM jobs WHERE id = ?", (job_id,)
            ).fetchone()
        return self._job(row)

    def set_pid(self, job_id: str, pid: int | None) -> None:
        """Record the worker process of a running job (for cleanup after a crash)."""
        with self._lock, self._db:
            self._db.execute(
                "UPDATE jobs SET pid = ? WHERE id = ? AND status = ?",
                (pid, job_id, JobStatus.RUNNING.value),
            )

    def fail_all(self, jobs: Iterable[Job], message: str) -> list[Job]:
        """Mark running jobs failed with ``message``; returns those this call changed."""
        changed = []
        for job in jobs:
            updated = self.transition(job.id, JobStatus.RUNNING, JobStatus.FAILED, error=message)
            if updated is not None:
                changed.append(updated)
        return changed

    @staticmethod
    def _job(row: Sequence[object]) -> Job:
        _, job_id, status, spec, created, started, finished, error, summary, pid = row
        return Job(
            id=str(job_id),
            status=JobStatus(str(status)),
            spec=JobSpec.from_dict(json.loads(str(spec))),
            created_at=_parse_time(str(created)),  # type: ignore[arg-type]
            started_at=_parse_time(started),  # type: ignore[arg-type]
            finished_at=_parse_time(finished),  # type: ignore[arg-type]
            error=None if error is None else str(error),
            summary=None if summary is None else json.loads(str(summary)),
            pid=None if pid is None else int(pid),  # type: ignore[call-overload]
        )
