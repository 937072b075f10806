"""Service jobs in processes forked from the warm fork server (wmds_service/processes/warm.py,
the sweep's): each job still has a process of its own, in its own session, that a crash,
cancel or kill ends alone; the fork server survives them and serves the next job."""

from __future__ import annotations

import hashlib
import os
import signal
from pathlib import Path
from types import SimpleNamespace

from wmds_service.jobs.executor import is_worker_of


def _stat(pid: int) -> list[str]:
    return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()


def test_job_runs_in_a_fork_of_the_warm_server(make_client, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    client = make_client(max_workers=1)
    job = client.post("/v1/jobs", json=h.LONG_JOB).json()
    (pid,) = h.wait_until(lambda: h.worker_pids(job["id"]), 30, "the job's worker")
    fields = _stat(pid)
    ppid, pgrp, session = int(fields[1]), int(fields[2]), int(fields[3])
    assert (pgrp, session) == (pid, pid), "the job process leads its own session"
    assert ppid != os.getpid(), "forked by the fork server, not by the API process"
    assert b"multiprocessing.forkserver" in Path(f"/proc/{ppid}/cmdline").read_bytes()
    assert int(_stat(ppid)[1]) == os.getpid(), "the fork server is the API process's child"
    assert Path(os.readlink(f"/proc/{pid}/cwd")).name == job["id"]
    assert is_worker_of(pid, job["id"]) and not is_worker_of(pid, "another-job")
    assert not is_worker_of(ppid, job["id"]), "the fork server is no job's worker"
    assert client.delete(f"/v1/jobs/{job['id']}").json()["status"] == "cancelled"
    h.assert_no_workers(job["id"])
    assert Path(f"/proc/{ppid}").exists(), "the fork server outlives a cancelled job"


def test_segfault_fails_only_its_job_and_the_next_job_runs(make_client, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    client = make_client(max_workers=2)
    victim = client.post("/v1/jobs", json=h.LONG_JOB).json()
    other = client.post("/v1/jobs", json=h.SHORT_JOB).json()
    (pid,) = h.wait_until(lambda: h.worker_pids(victim["id"]), 30, "the victim's worker")
    server = int(_stat(pid)[1])
    os.kill(pid, signal.SIGSEGV)  # a segfault in the simulation
    failed = h.wait_status(client, victim["id"], timeout_s=30)
    assert failed["status"] == "failed"
    assert failed["error"].startswith("worker process was killed by SIGSEGV"), failed["error"]
    done = h.wait_status(client, other["id"], timeout_s=90)
    assert done["status"] == "succeeded", done
    # the fork server is still the one that forked the victim, and serves the next job
    assert Path(f"/proc/{server}").exists()
    after = client.post("/v1/jobs", json=h.SHORT_JOB).json()
    body = h.wait_status(client, after["id"], timeout_s=90)
    assert body["status"] == "succeeded", body
    listed = {a["name"]: a for a in client.get(f"/v1/jobs/{after['id']}/artifacts").json()[
        "artifacts"]}
    mcap = client.get(f"/v1/jobs/{after['id']}/artifacts/run.mcap").content
    assert hashlib.sha256(mcap).hexdigest() == listed["run.mcap"]["sha256"]


def test_killed_fork_server_is_replaced(make_client, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    """The fork server dies (OOM killer, an operator): its running job fails with a clear
    message, and the next job starts from a new fork server."""
    client = make_client(max_workers=1)
    victim = client.post("/v1/jobs", json=h.LONG_JOB).json()
    (pid,) = h.wait_until(lambda: h.worker_pids(victim["id"]), 30, "the victim's worker")
    server = int(_stat(pid)[1])
    os.kill(server, signal.SIGKILL)
    failed = h.wait_status(client, victim["id"], timeout_s=30)
    assert failed["status"] == "failed"
    assert failed["error"].startswith("worker process"), failed["error"]
    after = client.post("/v1/jobs", json=h.SHORT_JOB).json()
    assert h.wait_status(client, after["id"], timeout_s=90)["status"] == "succeeded"


def test_a_jobs_frames_pipe_is_closed_with_its_job_under_uvloop() -> None:
    """uvicorn runs the API on uvloop, which keeps a read pipe registered until its
    transport is closed: a frames pipe left open past its job (killed before its end of
    file) made a later job's pipe with the same fd number fail with 'File exists'. The
    server's ends close the transport, and the fd number can be used again."""
    import asyncio
    import multiprocessing

    import uvloop

    from wmds_service.jobs.executor import _ServerEnds

    async def connect(fd: int) -> tuple[asyncio.StreamReader, asyncio.BaseTransport]:
        reader = asyncio.StreamReader()
        transport, _ = await asyncio.get_running_loop().connect_read_pipe(
            lambda: asyncio.StreamReaderProtocol(reader), os.fdopen(fd, "rb", buffering=0))
        return reader, transport

    async def main() -> None:
        r, w = os.pipe()
        reader, transport = await connect(r)
        os.write(w, b"frame")
        assert await reader.readexactly(5) == b"frame"  # reading, no end of file yet
        life, _other = multiprocessing.Pipe(duplex=False)
        _ServerEnds(life, transport).close()
        await asyncio.sleep(0)
        try:
            os.fstat(r)
        except OSError:
            pass
        else:
            raise AssertionError(f"fd {r} of the frames pipe is still open after its job")
        assert life.closed
        r2, w2 = os.pipe()
        assert r2 == r, "the fd number comes again (the lowest free one)"
        reader2, transport2 = await connect(r2)  # was: [Errno 17] File exists
        os.write(w2, b"next")
        os.close(w2)
        assert await reader2.read() == b"next"
        transport2.close()
        os.close(w)

    uvloop.run(main())
