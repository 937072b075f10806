"""In-process tests (TestClient, lifespan on) of every endpoint, with real short jobs."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace

import msgpack
import pytest
from fastapi.testclient import TestClient
from starlette.websockets import WebSocketDisconnect

from api import Settings, create_app
from api.server import UnsafeBindError, build_settings, check_bind
from api.settings import is_loopback
from wmds_service import runner
from wmds_service.jobs import DataDirLocked, JobSpec, JobStatus
from wmds_service.jobs.store import JobStore

pytestmark = pytest.mark.timeout(120)

FRAME_KEYS = {
    "type",
    "seq",
    "t",
    "ax_ref",
    "ay_ref",
    "yaw_acc_ref",
    "ax",
    "ay",
    "yaw_acc",
    "x",
    "y",
    "psi",
    "roll_tilt",
    "pitch_tilt",
    "util_0",
    "util_1",
    "util_2",
    "duration_s",
    "dropped",
}


def read_ws(ws, decode=None) -> tuple[list[dict], dict]:  # type: ignore[no-untyped-def]
    """All frames and the end message of a test-client WebSocket."""
    frames = []
    while True:
        message = decode(ws.receive_bytes()) if decode else ws.receive_json()
        if message["type"] == "end":
            return frames, message
        frames.append(message)


# -- shared clients ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def client(make_module_client) -> TestClient:  # type: ignore[no-untyped-def]
    """A client with one worker slot."""
    return make_module_client(max_workers=1)


@pytest.fixture(scope="module")
def done_job(client: TestClient, h: SimpleNamespace) -> dict:
    """A short real job that succeeded, watched live over the WebSocket while it ran."""
    response = client.post("/v1/jobs", json=h.SHORT_JOB)
    assert response.status_code == 201, response.text
    job = response.json()
    with client.websocket_connect(f"/v1/jobs/{job['id']}/stream?rate_hz=0") as ws:
        frames, end = read_ws(ws)
    job = h.wait_status(client, job["id"], timeout_s=90)
    return {"job": job, "live_frames": frames, "live_end": end}


@pytest.fixture(scope="class")
def blocked(make_module_client, h: SimpleNamespace) -> Iterator[TestClient]:  # type: ignore[no-untyped-def]
    """A client whose only worker slot is held by a long job: new jobs stay queued. The
    long job is cancelled after the class."""
    client = make_module_client(max_workers=1)
    blocker = client.post("/v1/jobs", json=h.LONG_JOB).json()
    h.wait_status(client, blocker["id"], ("running",), timeout_s=30)
    client.blocker_id = blocker["id"]  # type: ignore[attr-defined]
    yield client
    assert client.delete(f"/v1/jobs/{blocker['id']}").status_code == 200


# -- health and catalog -----------------------------------------------------------------------


def test_healthz(client: TestClient) -> None:
    response = client.get("/healthz")
    assert response.status_code == 200
    body = response.json()
    assert body["status"] == "ok"
    assert body["max_workers"] == 1
    assert set(body) == {"status", "version", "running", "max_workers", "queued", "auth_required"}
    assert body["auth_required"] is False


def test_scenarios_and_setups(client: TestClient) -> None:
    scenarios = client.get("/v1/scenarios")
    assert scenarios.status_code == 200
    names = [s["name"] for s in scenarios.json()]
    assert names == [info.name for info in runner.list_scenarios()]
    assert "horizontal8" in names
    first = scenarios.json()[0]
    assert set(first) == {"name", "source", "description", "duration_s", "cueing_on_by_default"}
    setups = client.get("/v1/setups")
    assert setups.status_code == 200
    assert [s["name"] for s in setups.json()] == ["kinOLC", "dynOLC", "kinCLC", "dynCLC"]


def test_openapi_and_docs(client: TestClient) -> None:
    schema = client.get("/openapi.json").json()
    request = schema["components"]["schemas"]["JobRequest"]
    assert request["additionalProperties"] is False
    assert request["properties"]["scenario"]["enum"] == [i.name for i in runner.list_scenarios()]
    assert request["properties"]["setup"]["enum"] == list(runner.list_setups())
    assert "/v1/jobs/{job_id}/artifacts/{name}" in schema["paths"]
    docs = client.get("/docs")
    assert docs.status_code == 200 and "swagger" in docs.text.lower()


# -- a finished job ---------------------------------------------------------------------------


def test_job_succeeds_with_timestamps_and_summary(done_job: dict, h: SimpleNamespace) -> None:
    job = done_job["job"]
    assert job["status"] == "succeeded", job
    assert job["error"] is None
    assert job["spec"] == {**h.SHORT_JOB, "params": {}, "upload": None, "plots": False}
    assert job["created_at"] <= job["started_at"] <= job["finished_at"]
    assert job["metrics"], "headline metrics expected"
    assert all(isinstance(v, float) for v in job["metrics"].values())


def test_live_stream_frames_and_end(done_job: dict) -> None:
    frames, end = done_job["live_frames"], done_job["live_end"]
    assert frames, "no frames streamed"
    assert set(frames[0]) == FRAME_KEYS
    seqs = [f["seq"] for f in frames]
    assert seqs == sorted(seqs) and len(set(seqs)) == len(seqs)
    assert all(f["dropped"] == 0 for f in frames)
    assert end["status"] == "succeeded"
    assert end["frames"] == len(frames)
    assert end["dropped"] == 0
    assert end["metrics"] == done_job["job"]["metrics"]


def test_metrics_is_metrics_json(client: TestClient, done_job: dict) -> None:
    job_id = done_job["job"]["id"]
    metrics = client.get(f"/v1/jobs/{job_id}/metrics")
    assert metrics.status_code == 200
    on_disk = client.get(f"/v1/jobs/{job_id}/artifacts/metrics.json")
    assert on_disk.status_code == 200
    assert on_disk.headers["content-type"] == "application/json"
    # same content; NaN/Infinity (not JSON) come back as null
    expected = json.loads(on_disk.content, parse_constant=lambda _c: None)
    assert metrics.json() == expected


def test_artifacts_listed_with_sha256(client: TestClient, done_job: dict) -> None:
    job_id = done_job["job"]["id"]
    listing = client.get(f"/v1/jobs/{job_id}/artifacts")
    assert listing.status_code == 200
    body = listing.json()
    assert body["job_id"] == job_id
    names = [a["name"] for a in body["artifacts"]]
    assert "run.mcap" in names and "metrics.json" in names
    for artifact in body["artifacts"]:
        download = client.get(f"/v1/jobs/{job_id}/artifacts/{artifact['name']}")
        assert download.status_code == 200, artifact
        assert len(download.content) == artifact["size_bytes"]
        assert hashlib.sha256(download.content).hexdigest() == artifact["sha256"]
        assert download.headers["etag"] == f'"{artifact["sha256"]}"'
    mcap = client.get(f"/v1/jobs/{job_id}/artifacts/run.mcap")
    assert mcap.content[:8] == b"\x89MCAP0\r\n"
    assert mcap.headers["content-type"] == "application/octet-stream"


PLOT_NAMES = {"error_cdf.png", "timeseries.png", "workspace.png", "perception.png"}


def test_a_job_draws_plots_only_when_asked(client: TestClient, done_job: dict,
                                           h: SimpleNamespace) -> None:
    names = {a["name"] for a in
             client.get(f"/v1/jobs/{done_job['job']['id']}/artifacts").json()["artifacts"]}
    assert names == {"run.mcap", "metrics.json"}  # the default: no plots
    response = client.post("/v1/jobs", json={**GOOD, "duration_s": 1.0, "plots": True})
    assert response.status_code == 201, response.text
    assert response.json()["spec"]["plots"] is True
    job = h.wait_status(client, response.json()["id"], timeout_s=90)
    assert job["status"] == "succeeded", job
    listing = client.get(f"/v1/jobs/{job['id']}/artifacts").json()["artifacts"]
    assert {a["name"] for a in listing} == {"run.mcap", "metrics.json"} | PLOT_NAMES
    for artifact in listing:
        if artifact["name"].endswith(".png"):
            png = client.get(f"/v1/jobs/{job['id']}/artifacts/{artifact['name']}").content
            assert png[:8] == b"\x89PNG\r\n\x1a\n"
            assert hashlib.sha256(png).hexdigest() == artifact["sha256"]


def test_plots_must_be_a_boolean(client: TestClient) -> None:
    response = client.post("/v1/jobs", json={**GOOD, "plots": "yes"})
    assert response.status_code == 422
    assert response.json()["detail"][0]["field"] == "plots"


def test_plots_change_the_fingerprint_only_when_on() -> None:
    from wmds_service.jobs.models import JobSpec

    plain = JobSpec(scenario="horizontal8", setup="dynCLC", duration_s=1.0)
    assert "plots" not in plain.to_dict()  # library jobs keep their fingerprints
    drawn = JobSpec(scenario="horizontal8", setup="dynCLC", duration_s=1.0, plots=True)
    assert drawn.fingerprint() != plain.fingerprint()
    assert JobSpec.from_dict(drawn.to_dict()) == drawn
    assert JobSpec.from_dict(plain.to_dict()) == plain


@pytest.mark.parametrize(
    "name", ["nope.png", "../jobs.sqlite3", "..%2Fjob.json", "work/run.mcap", "job.json"]
)
def test_unknown_artifact_is_404(client: TestClient, done_job: dict, name: str) -> None:
    response = client.get(f"/v1/jobs/{done_job['job']['id']}/artifacts/{name}")
    assert response.status_code == 404
    assert "detail" in response.json()


def test_replay_after_finish(client: TestClient, done_job: dict) -> None:
    job_id = done_job["job"]["id"]
    with client.websocket_connect(f"/v1/jobs/{job_id}/stream?rate_hz=0") as ws:
        frames, end = read_ws(ws)
    assert [f["seq"] for f in frames] == [f["seq"] for f in done_job["live_frames"]]
    assert frames == done_job["live_frames"]
    assert end["status"] == "succeeded" and end["frames"] == len(frames)
    # decimated replay: one frame per 1/rate_hz of simulated time
    with client.websocket_connect(f"/v1/jobs/{job_id}/stream?rate_hz=10") as ws:
        slow, slow_end = read_ws(ws)
    duration = done_job["job"]["spec"]["duration_s"]
    assert abs(len(slow) - (10 * duration + 1)) <= 1
    ts = [f["t"] for f in slow]
    assert all(b - a > 0.099 for a, b in zip(ts, ts[1:], strict=False))


def test_msgpack_stream(client: TestClient, done_job: dict) -> None:
    job_id = done_job["job"]["id"]
    with client.websocket_connect(f"/v1/jobs/{job_id}/stream?rate_hz=0&format=msgpack") as ws:
        frames, end = read_ws(ws, decode=msgpack.unpackb)
    assert frames == done_job["live_frames"]
    assert end["status"] == "succeeded"


def test_get_job_and_list(client: TestClient, done_job: dict) -> None:
    job_id = done_job["job"]["id"]
    assert client.get(f"/v1/jobs/{job_id}").json() == done_job["job"]
    listed = client.get("/v1/jobs", params={"status": "succeeded"})
    assert listed.status_code == 200
    assert job_id in [j["id"] for j in listed.json()["items"]]
    assert client.get("/v1/jobs", params={"status": "failed"}).json()["items"] == []


def test_finished_job_cannot_be_cancelled(client: TestClient, done_job: dict) -> None:
    response = client.delete(f"/v1/jobs/{done_job['job']['id']}")
    assert response.status_code == 409
    assert response.json()["status"] == "succeeded"


# -- not found --------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("GET", "/v1/jobs/0123"),
        ("DELETE", "/v1/jobs/0123"),
        ("GET", "/v1/jobs/0123/metrics"),
        ("GET", "/v1/jobs/0123/artifacts"),
        ("GET", "/v1/jobs/0123/artifacts/run.mcap"),
    ],
)
def test_unknown_job_is_404(client: TestClient, method: str, path: str) -> None:
    response = client.request(method, path)
    assert response.status_code == 404
    assert response.json() == {"detail": "no job '0123'"}


def test_stream_unknown_job_closes_4404(client: TestClient) -> None:
    with client.websocket_connect("/v1/jobs/nope/stream") as ws:
        with pytest.raises(WebSocketDisconnect) as info:
            ws.receive_json()
    assert info.value.code == 4404


@pytest.mark.parametrize("query", ["rate_hz=-1", "rate_hz=abc", "rate_hz=nan", "format=xml"])
def test_stream_bad_query_closes_4422(client: TestClient, done_job: dict, query: str) -> None:
    with client.websocket_connect(f"/v1/jobs/{done_job['job']['id']}/stream?{query}") as ws:
        with pytest.raises(WebSocketDisconnect) as info:
            ws.receive_json()
    assert info.value.code == 4422
    assert info.value.reason.split(":")[0] in ("rate_hz", "format")


# -- bad input --------------------------------------------------------------------------------

GOOD = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": 2.0, "params": {}}


@pytest.mark.parametrize(
    ("body", "field", "error_type"),
    [
        ({**GOOD, "colour": "red"}, "colour", "extra_forbidden"),
        ({**GOOD, "duration_s": "5"}, "duration_s", "float_type"),
        ({**GOOD, "duration_s": True}, "duration_s", "float_type"),
        ({**GOOD, "duration_s": 0}, "duration_s", "greater_than"),
        ({**GOOD, "duration_s": -1.0}, "duration_s", "greater_than"),
        ({**GOOD, "duration_s": 1e9}, "duration_s", "less_than_equal"),
        ({**GOOD, "scenario": 5}, "scenario", "string_type"),
        ({**GOOD, "scenario": ""}, "scenario", "string_too_short"),
        ({**GOOD, "params": []}, "params", "dict_type"),
        ({**GOOD, "params": {"nodot": 1.0}}, "params.nodot", "string_pattern_mismatch"),
        ({**GOOD, "params": {"a.b": "x"}}, "params.a.b", "float_type"),
        ({k: v for k, v in GOOD.items() if k != "setup"}, "setup", "missing"),
        ([GOOD], "body", "model_attributes_type"),
    ],
)
def test_schema_violations_are_422(
    client: TestClient, body: object, field: str, error_type: str
) -> None:
    response = client.post("/v1/jobs", json=body)
    assert response.status_code == 422, response.text
    detail = response.json()["detail"]
    assert [(d["field"], d["type"]) for d in detail] == [(field, error_type)]
    assert all(isinstance(d["msg"], str) and d["msg"] for d in detail)


@pytest.mark.parametrize("literal", ["NaN", "Infinity", "-Infinity", "1e999"])
def test_non_finite_numbers_are_422(client: TestClient, literal: str) -> None:
    raw = f'{{"scenario": "horizontal8", "setup": "dynCLC", "duration_s": {literal}}}'
    response = client.post("/v1/jobs", content=raw, headers={"content-type": "application/json"})
    assert response.status_code == 422, response.text
    assert response.json()["detail"][0]["field"] == "duration_s"
    assert response.json()["detail"][0]["type"] == "finite_number"
    raw = json.dumps({**GOOD, "params": {"tire.x": "@"}}).replace('"@"', literal)
    response = client.post("/v1/jobs", content=raw, headers={"content-type": "application/json"})
    assert response.status_code == 422
    assert response.json()["detail"][0]["field"] == "params.tire.x"


def test_malformed_json_is_422(client: TestClient) -> None:
    response = client.post(
        "/v1/jobs", content=b'{"scenario": ', headers={"content-type": "application/json"}
    )
    assert response.status_code == 422
    assert response.json()["detail"][0]["type"] == "json_invalid"


def test_unknown_scenario_lists_choices(client: TestClient) -> None:
    response = client.post("/v1/jobs", json={**GOOD, "scenario": "moon-landing"})
    assert response.status_code == 422
    (detail,) = response.json()["detail"]
    assert detail["field"] == "scenario"
    assert detail["choices"] == sorted(detail["choices"]) or detail["choices"]
    assert set(detail["choices"]) == {i.name for i in runner.list_scenarios()}


def test_unknown_setup_lists_choices(client: TestClient) -> None:
    response = client.post("/v1/jobs", json={**GOOD, "setup": "magic"})
    assert response.status_code == 422
    (detail,) = response.json()["detail"]
    assert detail["field"] == "setup"
    assert set(detail["choices"]) == {"kinOLC", "dynOLC", "kinCLC", "dynCLC"}


def test_unknown_parameter_key_is_named(client: TestClient) -> None:
    response = client.post("/v1/jobs", json={**GOOD, "params": {"warp.drive_factor": 9.0}})
    assert response.status_code == 422, response.text
    (detail,) = response.json()["detail"]
    assert detail["field"] == "params.warp.drive_factor"
    assert detail["choices"], "valid parameter keys expected"


def test_tire_file_names_a_shipped_tire_never_a_path(client: TestClient) -> None:
    shipped = list(runner.shipped_tires())
    for value in ("/etc/passwd", "../data/wmds_pac2002.tir", "plant/tire/data/wmds_pac2002.tir",
                  "nope.tir"):
        response = client.post("/v1/jobs", json={**GOOD, "params": {"tire.file": value}})
        assert response.status_code == 422, (value, response.text)
        (detail,) = response.json()["detail"]
        assert detail["field"] == "params.tire.file"
        assert detail["choices"] == shipped
    # only tire.file takes a string; a number for it is named too
    response = client.post("/v1/jobs", json={**GOOD, "params": {"tire.friction_scale": "x"}})
    assert response.status_code == 422
    assert response.json()["detail"][0]["field"] == "params.tire.friction_scale"
    assert response.json()["detail"][0]["type"] == "float_type"
    for value in ("", 1.0):
        response = client.post("/v1/jobs", json={**GOOD, "params": {"tire.file": value}})
        assert response.status_code == 422
        assert response.json()["detail"][0]["field"] == "params.tire.file"
    response = client.post("/v1/jobs", json={**GOOD, "params": {
        "tire.file": "MagicFormula61_Parameters.tir", "tire.inflation_pressure_pa": 1e6}})
    assert response.status_code == 422
    (detail,) = response.json()["detail"]
    assert detail["field"] == "params.tire.inflation_pressure_pa"
    assert "PRESMAX" in detail["msg"]


def test_a_job_on_a_shipped_mf61_tire_runs(client: TestClient, h: SimpleNamespace) -> None:
    body = {**GOOD, "duration_s": 1.0,
            "params": {"tire.file": "MagicFormula61_Parameters.tir",
                       "tire.inflation_pressure_pa": 220000.0}}
    response = client.post("/v1/jobs", json=body)
    assert response.status_code == 201, response.text
    assert response.json()["spec"]["params"]["tire.file"] == "MagicFormula61_Parameters.tir"
    job = h.wait_status(client, response.json()["id"], timeout_s=90)
    assert job["status"] == "succeeded", job
    metrics = client.get(f"/v1/jobs/{job['id']}/metrics").json()
    assert metrics["overrides"]["tire.file"] == "MagicFormula61_Parameters.tir"
    assert metrics["finite"] is True


def test_a_tire_file_param_round_trips_through_the_spec() -> None:
    from api.schemas import JobRequest

    req = JobRequest.model_validate({**GOOD, "params": {
        "tire.file": "MagicFormula62_Parameters.tir", "tire.friction_scale": 1}})
    spec = req.to_spec()
    assert spec.params == {"tire.file": "MagicFormula62_Parameters.tir",
                           "tire.friction_scale": 1.0}
    assert JobSpec.from_dict(spec.to_dict()) == spec


def test_body_size_limit_is_413(client: TestClient) -> None:
    big = {**GOOD, "scenario": "x" * 70_000}
    response = client.post("/v1/jobs", json=big)
    assert response.status_code == 413
    assert "larger than" in response.json()["detail"]

    def chunks():  # type: ignore[no-untyped-def]  # no Content-Length: chunked
        yield b'{"scenario": "'
        for _ in range(70):
            yield b"x" * 1000
        yield b'"}'

    response = client.post(
        "/v1/jobs", content=chunks(), headers={"content-type": "application/json"}
    )
    assert response.status_code == 413


def test_bad_list_queries_are_422(client: TestClient) -> None:
    for params in ({"status": "sleeping"}, {"limit": 0}, {"limit": 201}, {"cursor": "abc"}):
        response = client.get("/v1/jobs", params=params)
        assert response.status_code == 422, params
        assert response.json()["detail"][0]["field"] == next(iter(params))


def test_bad_idempotency_key_is_422(client: TestClient) -> None:
    response = client.post("/v1/jobs", json=GOOD, headers={"Idempotency-Key": "has space"})
    assert response.status_code == 422
    assert response.json()["detail"][0]["field"] == "Idempotency-Key"


# -- queued jobs: idempotency, paging, cancel -------------------------------------------------


class TestQueuedJobs:
    """Jobs that stay queued behind a running one: idempotency, cancel, paging."""

    def test_idempotency_key(self, blocked: TestClient) -> None:
        key = {"Idempotency-Key": "order-66"}
        first = blocked.post("/v1/jobs", json=GOOD, headers=key)
        assert first.status_code == 201
        assert first.json()["status"] == "queued"
        assert "idempotent-replayed" not in first.headers
        same = blocked.post("/v1/jobs", json={**GOOD, "duration_s": 2}, headers=key)
        assert same.status_code == 201
        assert same.json()["id"] == first.json()["id"]
        assert same.headers["idempotent-replayed"] == "true"
        other = blocked.post("/v1/jobs", json={**GOOD, "setup": "kinOLC"}, headers=key)
        assert other.status_code == 409
        assert other.json()["job_id"] == first.json()["id"]
        fresh = blocked.post("/v1/jobs", json=GOOD)
        assert fresh.status_code == 201 and fresh.json()["id"] != first.json()["id"]
        for job_id in (first.json()["id"], fresh.json()["id"]):
            assert blocked.delete(f"/v1/jobs/{job_id}").status_code == 200

    def test_cancel_queued_job(self, blocked: TestClient) -> None:
        job = blocked.post("/v1/jobs", json=GOOD).json()
        assert job["status"] == "queued"
        assert blocked.get(f"/v1/jobs/{job['id']}/metrics").status_code == 409
        assert blocked.get(f"/v1/jobs/{job['id']}/artifacts").json()["artifacts"] == []
        with blocked.websocket_connect(f"/v1/jobs/{job['id']}/stream") as ws:
            cancelled = blocked.delete(f"/v1/jobs/{job['id']}")
            frames, end = read_ws(ws)
        assert cancelled.status_code == 200
        assert cancelled.json()["status"] == "cancelled"
        assert cancelled.json()["finished_at"] is not None
        assert frames == [] and end["status"] == "cancelled"
        again = blocked.delete(f"/v1/jobs/{job['id']}")
        assert again.status_code == 409 and again.json()["status"] == "cancelled"
        assert blocked.get(f"/v1/jobs/{job['id']}/metrics").json()["status"] == "cancelled"

    def test_paging(self, blocked: TestClient) -> None:
        ids = [blocked.post("/v1/jobs", json=GOOD).json()["id"] for _ in range(3)]
        for job_id in ids:
            blocked.delete(f"/v1/jobs/{job_id}")
        page = blocked.get("/v1/jobs", params={"status": "cancelled", "limit": 2}).json()
        assert [j["id"] for j in page["items"]][:2] == ids[::-1][:2]
        assert page["next_cursor"] is not None
        rest = blocked.get(
            "/v1/jobs", params={"status": "cancelled", "limit": 2, "cursor": page["next_cursor"]}
        ).json()
        seen = [j["id"] for j in page["items"] + rest["items"]]
        assert seen[:3] == ids[::-1]
        running = blocked.get("/v1/jobs", params={"status": "running"}).json()
        assert [j["id"] for j in running["items"]] == [blocked.blocker_id]  # type: ignore[attr-defined]
        assert running["next_cursor"] is None


# -- running jobs: cancel, crash, time limit --------------------------------------------------


def test_cancel_running_job_frees_the_slot_for_the_next(make_client, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    """Cancel kills the running job's worker; the queued job then runs to the end although
    one of its subscribers never reads: that subscriber keeps the newest frames and counts
    the dropped ones."""
    client = make_client(max_workers=1, stream_queue_size=8)
    service = client.app.state.job_service
    job = client.post("/v1/jobs", json=h.LONG_JOB).json()
    h.wait_status(client, job["id"], ("running",), timeout_s=30)
    h.wait_until(lambda: h.worker_pids(job["id"]), 30, "the worker process")
    nxt = client.post("/v1/jobs", json=h.SHORT_JOB).json()
    # a subscriber that never reads, attached on the event loop while the job is queued
    lazy, live = client.portal.call(service.stream, nxt["id"], 0.0)
    assert live and client.get(f"/v1/jobs/{nxt['id']}").json()["status"] == "queued"

    hub = service.hub
    with client.websocket_connect(f"/v1/jobs/{job['id']}/stream?rate_hz=0") as ws:
        first = ws.receive_json()
        h.wait_until(lambda: hub.subscriber_count(job["id"]) == 1, 10, "one subscriber")
    # the client went away: noticed, and its subscription dropped
    h.wait_until(lambda: hub.subscriber_count(job["id"]) == 0, 10, "the disconnect")
    with client.websocket_connect(f"/v1/jobs/{job['id']}/stream?rate_hz=0") as ws:
        late = ws.receive_json()  # a late subscriber gets frames from then on
        response = client.delete(f"/v1/jobs/{job['id']}")
        _, end = read_ws(ws)
    assert late["seq"] > first["seq"]
    assert response.status_code == 200
    assert response.json()["status"] == "cancelled"
    assert end["status"] == "cancelled"
    h.assert_no_workers(job["id"])
    final = client.get(f"/v1/jobs/{job['id']}").json()
    assert final["status"] == "cancelled" and final["error"] is None

    assert h.wait_status(client, nxt["id"], timeout_s=90)["status"] == "succeeded"
    with client.websocket_connect(f"/v1/jobs/{nxt['id']}/stream?rate_hz=0") as ws:
        recorded, _ = read_ws(ws)

    async def drain() -> list[dict]:
        return [message async for message in lazy]

    got = client.portal.call(drain)
    frames, lazy_end = got[:-1], got[-1]
    assert len(recorded) > 8
    assert [f["seq"] for f in frames] == [f["seq"] for f in recorded[-8:]]
    assert lazy_end["status"] == "succeeded"
    assert lazy_end["frames"] == 8 and lazy_end["dropped"] == len(recorded) - 8
    assert client.get("/healthz").json()["running"] == 0


def test_crashed_worker_fails_only_its_job(make_client, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    client = make_client(max_workers=2)
    victim = client.post("/v1/jobs", json=h.LONG_JOB).json()
    other = client.post("/v1/jobs", json=h.SHORT_JOB).json()
    (pid,) = h.wait_until(lambda: h.worker_pids(victim["id"]), 30, "the victim's worker")
    os.kill(pid, signal.SIGKILL)  # what a segfault in the simulation looks like
    failed = h.wait_status(client, victim["id"], timeout_s=30)
    assert failed["status"] == "failed"
    assert failed["error"].startswith("worker process was killed by SIGKILL")
    assert h.wait_status(client, other["id"], timeout_s=90)["status"] == "succeeded"
    assert client.get("/healthz").json()["status"] == "ok"


def test_job_past_time_limit_fails(make_client, h: SimpleNamespace) -> None:  # type: ignore[no-untyped-def]
    client = make_client(max_workers=1, job_timeout_s=1.5)
    job = client.post("/v1/jobs", json=h.LONG_JOB).json()
    failed = h.wait_status(client, job["id"], timeout_s=30)
    assert failed["status"] == "failed"
    assert failed["error"] == "job exceeded its time limit of 1.5 s"
    h.assert_no_workers(job["id"])


# -- access -----------------------------------------------------------------------------------


@pytest.fixture
def secured(make_client) -> TestClient:  # type: ignore[no-untyped-def]
    return make_client(api_key="s3cret-key")


def test_api_key_guards_everything_but_healthz(secured: TestClient) -> None:
    assert secured.get("/healthz").status_code == 200
    for path in ("/v1/scenarios", "/v1/setups", "/v1/jobs", "/v1/jobs/x", "/openapi.json", "/docs"):
        response = secured.get(path)
        assert response.status_code == 401, path
        assert response.headers["www-authenticate"] == "Bearer"
        wrong = secured.get(path, headers={"Authorization": "Bearer s3cret-kez"})
        assert wrong.status_code == 401, path
    assert secured.post("/v1/jobs", json=GOOD).status_code == 401
    assert secured.delete("/v1/jobs/x").status_code == 401
    good = {"Authorization": "Bearer s3cret-key"}
    assert secured.get("/v1/setups", headers=good).status_code == 200
    assert secured.get("/v1/jobs/x", headers=good).status_code == 404
    assert secured.get("/openapi.json", headers=good).json()["components"]["securitySchemes"]


@pytest.mark.parametrize("query", ["", "?token=wrong", "?token="])
def test_stream_with_bad_token_closes_1008(secured: TestClient, query: str) -> None:
    with secured.websocket_connect(f"/v1/jobs/x/stream{query}") as ws:
        with pytest.raises(WebSocketDisconnect) as info:
            ws.receive_json()
    assert info.value.code == 1008


def test_stream_with_token_passes_auth(secured: TestClient) -> None:
    with secured.websocket_connect("/v1/jobs/x/stream?token=s3cret-key") as ws:
        with pytest.raises(WebSocketDisconnect) as info:
            ws.receive_json()
    assert info.value.code == 4404  # got past the key check to the job lookup


def test_schema_without_key_declares_no_security(client: TestClient) -> None:
    assert "securitySchemes" not in client.get("/openapi.json").json().get("components", {})


# -- settings, binding, data dir --------------------------------------------------------------


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("127.1.2.3", True),
        ("::1", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("::", False),
        ("192.168.1.10", False),
        ("example.org", False),
    ],
)
def test_is_loopback(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


def test_public_bind_needs_key_or_insecure(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("WMDS_API_KEY", raising=False)
    with pytest.raises(UnsafeBindError, match="WMDS_API_KEY"):
        check_bind(build_settings(host="0.0.0.0"))
    check_bind(build_settings(host="0.0.0.0", insecure=True))
    check_bind(build_settings(host="127.0.0.1"))
    monkeypatch.setenv("WMDS_API_KEY", "k")
    check_bind(build_settings(host="0.0.0.0"))


def test_settings_from_environment(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("WMDS_PORT", "9001")
    monkeypatch.setenv("WMDS_MAX_WORKERS", "3")
    monkeypatch.setenv("WMDS_DATA_DIR", str(tmp_path))
    monkeypatch.setenv("WMDS_API_KEY", "")
    settings = build_settings(port=9002)
    assert settings.port == 9002  # the flag wins
    assert settings.max_workers == 3 and settings.data_dir == tmp_path
    assert settings.api_key is None
    assert Settings().port == 9001


def test_second_server_on_same_data_dir_is_refused(make_client, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    first = make_client()
    data_dir = first.app.state.settings.data_dir
    other = TestClient(create_app(Settings(data_dir=data_dir, api_key=None)))
    with pytest.raises(DataDirLocked):
        other.__enter__()


def test_start_fails_jobs_left_running_and_kills_their_workers(tmp_path: Path) -> None:
    data_dir = tmp_path / "data"
    store = JobStore(data_dir / "jobs.sqlite3")
    spec = JobSpec(scenario="horizontal8", setup="dynCLC", duration_s=2.0)
    leftover, _ = store.create(spec)
    reused, _ = store.create(spec)
    for job in (leftover, reused):
        store.transition(job.id, JobStatus.QUEUED, JobStatus.RUNNING)
    sleep = [sys.executable, "-c", "import time; time.sleep(120)"]
    # looks like the worker of `leftover` (module name and job id on its command line)
    orphan = subprocess.Popen([*sleep, "wmds_service.jobs.worker", leftover.id])
    # an unrelated process that got the pid recorded for `reused`: must be left alone
    bystander = subprocess.Popen(sleep)
    try:
        store.set_pid(leftover.id, orphan.pid)
        store.set_pid(reused.id, bystander.pid)
        store.close()
        with TestClient(create_app(Settings(data_dir=data_dir, api_key=None, max_workers=1))) as c:
            assert orphan.wait(10) == -signal.SIGKILL
            assert bystander.poll() is None
            for job in (leftover, reused):
                body = c.get(f"/v1/jobs/{job.id}").json()
                assert body["status"] == "failed"
                assert body["error"] == "server restarted during run"
    finally:
        for proc in (orphan, bystander):
            proc.kill()
            proc.wait(10)
