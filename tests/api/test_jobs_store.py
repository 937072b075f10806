"""Job store: compare-and-set transitions, idempotency keys, paging, WAL, persistence."""

from __future__ import annotations

import sqlite3
import threading
from pathlib import Path

import pytest

from wmds_service.jobs import IdempotencyConflict, JobSpec, JobStatus, QueueFull
from wmds_service.jobs.models import ArtifactInfo
from wmds_service.jobs.store import JobStore

SPEC = JobSpec(scenario="standstill", setup="dynCLC", duration_s=2.0, params={"a.b": 1.0})


@pytest.fixture
def store(tmp_path: Path) -> JobStore:
    s = JobStore(tmp_path / "jobs.sqlite3")
    yield s
    s.close()


def test_wal_mode(store: JobStore) -> None:
    assert store.journal_mode == "wal"


def test_create_and_get(store: JobStore) -> None:
    job, created = store.create(SPEC)
    assert created
    assert job.status is JobStatus.QUEUED
    got = store.get(job.id)
    assert got == job
    assert got.spec.params == {"a.b": 1.0}
    assert store.get("nope") is None


def test_transitions_are_compare_and_set(store: JobStore) -> None:
    job, _ = store.create(SPEC)
    running = store.transition(job.id, JobStatus.QUEUED, JobStatus.RUNNING)
    assert running is not None and running.started_at is not None
    # a second dispatcher loses
    assert store.transition(job.id, JobStatus.QUEUED, JobStatus.RUNNING) is None
    cancelled = store.transition(job.id, JobStatus.RUNNING, JobStatus.CANCELLED)
    assert cancelled is not None and cancelled.status is JobStatus.CANCELLED
    # the worker finishing after the cancel loses too
    assert store.transition(job.id, JobStatus.RUNNING, JobStatus.SUCCEEDED) is None
    assert store.get(job.id).status is JobStatus.CANCELLED


def test_illegal_transition_is_refused(store: JobStore) -> None:
    job, _ = store.create(SPEC)
    with pytest.raises(ValueError, match="illegal"):
        store.transition(job.id, JobStatus.SUCCEEDED, JobStatus.RUNNING)


def test_concurrent_cas_has_one_winner(store: JobStore) -> None:
    job, _ = store.create(SPEC)
    results: list[object] = []
    barrier = threading.Barrier(8)

    def race() -> None:
        barrier.wait()
        results.append(store.transition(job.id, JobStatus.QUEUED, JobStatus.RUNNING))

    threads = [threading.Thread(target=race) for _ in range(8)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(10)
    assert sum(r is not None for r in results) == 1


def test_success_records_summary_and_artifacts(store: JobStore) -> None:
    job, _ = store.create(SPEC)
    store.transition(job.id, JobStatus.QUEUED, JobStatus.RUNNING)
    store.set_pid(job.id, 4242)
    assert store.get(job.id).pid == 4242
    art = ArtifactInfo(name="run.mcap", size_bytes=10, sha256="ab" * 32)
    done = store.transition(
        job.id, JobStatus.RUNNING, JobStatus.SUCCEEDED, summary={"ax.rms": 0.5}, artifacts=[art]
    )
    assert done.summary == {"ax.rms": 0.5}
    assert done.pid is None and done.finished_at is not None
    assert store.artifacts(job.id) == [art]


def test_idempotency(store: JobStore) -> None:
    first, created = store.create(SPEC, idempotency_key="k1")
    again, created_again = store.create(
        JobSpec(scenario="standstill", setup="dynCLC", duration_s=2, params={"a.b": 1}),
        idempotency_key="k1",
    )
    assert created and not created_again
    assert again.id == first.id
    with pytest.raises(IdempotencyConflict) as info:
        store.create(JobSpec(scenario="standstill", setup="kinOLC"), idempotency_key="k1")
    assert info.value.job_id == first.id
    other, created_other = store.create(SPEC, idempotency_key="k2")
    assert created_other and other.id != first.id
    assert len(store.page(limit=10)[0]) == 2


def test_queue_limit(store: JobStore) -> None:
    store.create(SPEC, max_queued=2)
    store.create(SPEC, max_queued=2)
    with pytest.raises(QueueFull):
        store.create(SPEC, max_queued=2)
    assert store.count(JobStatus.QUEUED) == 2


def test_paging_and_filter(store: JobStore) -> None:
    ids = [store.create(SPEC)[0].id for _ in range(5)]
    store.transition(ids[1], JobStatus.QUEUED, JobStatus.CANCELLED)
    page, cursor = store.page(limit=2)
    assert [j.id for j in page] == [ids[4], ids[3]]
    page2, cursor2 = store.page(limit=2, before=cursor)
    assert [j.id for j in page2] == [ids[2], ids[1]]
    page3, cursor3 = store.page(limit=2, before=cursor2)
    assert [j.id for j in page3] == [ids[0]] and cursor3 is None
    cancelled, _ = store.page(status=JobStatus.CANCELLED)
    assert [j.id for j in cancelled] == [ids[1]]
    assert store.next_queued().id == ids[0]


def test_persists_across_reopen(tmp_path: Path) -> None:
    path = tmp_path / "jobs.sqlite3"
    s = JobStore(path)
    job, _ = s.create(SPEC, idempotency_key="k")
    s.close()
    s2 = JobStore(path)
    assert s2.get(job.id) == job
    assert s2.create(SPEC, idempotency_key="k")[0].id == job.id
    s2.close()
    # a plain sqlite reader sees the same row (the file is a normal database)
    with sqlite3.connect(path) as db:
        assert db.execute("SELECT status FROM jobs").fetchall() == [("queued",)]
