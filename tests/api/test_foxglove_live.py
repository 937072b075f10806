"""Foxglove live against real ``python -m api`` servers with ``WMDS_FOXGLOVE_PORT``: a client
that speaks the Foxglove WebSocket protocol (``foxglove.sdk.v1``) subscribes to a running job's
channels, decodes the binary message frames and checks them against the advertised schemas and
against the job's ``run.mcap`` afterwards."""

from __future__ import annotations

import asyncio
import json
import struct
from typing import Any

import httpx
import numpy as np
import pytest
import websockets
from mcap.reader import make_reader
from websockets.exceptions import InvalidStatus

SUBPROTOCOL = "foxglove.sdk.v1"
TOPICS = {"/reference", "/wmds/accel", "/wmds/state", "/wmds/imu", "/wmds/wheels", "/control"}
MESSAGE_DATA = 0x01  # binary opcode of a message frame


def check_against_schema(message: dict[str, Any], schema: dict[str, Any]) -> None:
    """The JSON schemas of run.mcap: an object whose properties are all numbers."""
    assert schema["type"] == "object"
    assert set(message) == set(schema["properties"])
    for name, spec in schema["properties"].items():
        assert spec["type"] == "number"
        value = message[name]
        assert isinstance(value, int | float) and not isinstance(value, bool), (name, value)


async def follow_job(url: str, http: httpx.Client, job: dict[str, Any]) -> dict[str, Any]:
    """Connect, submit, subscribe to the job's channels, read until they are unadvertised."""
    channels: dict[int, dict[str, Any]] = {}
    messages: dict[int, list[tuple[int, dict[str, Any]]]] = {}
    unadvertised: set[int] = set()
    async with websockets.connect(url, subprotocols=[SUBPROTOCOL], max_size=None) as ws:  # type: ignore[list-item]
        assert ws.subprotocol == SUBPROTOCOL
        info = json.loads(await ws.recv())
        assert info["op"] == "serverInfo" and info["name"] == "wmds"
        submitted = http.post("/v1/jobs", json=job)
        assert submitted.status_code == 201, submitted.text
        job_id = submitted.json()["id"]
        subscribed: dict[int, int] = {}  # subscription id -> channel id
        async with asyncio.timeout(300):
            while True:
                frame = await ws.recv()
                if isinstance(frame, bytes):
                    assert frame[0] == MESSAGE_DATA
                    sub_id, log_time = struct.unpack_from("<IQ", frame, 1)
                    channel_id = subscribed[sub_id]
                    messages.setdefault(channel_id, []).append(
                        (log_time, json.loads(frame[13:]))
                    )
                    continue
                op = json.loads(frame)
                if op["op"] == "advertise":
                    new = [c for c in op["channels"] if c["metadata"].get("job_id") == job_id]
                    for c in new:
                        channels[c["id"]] = c
                        subscribed[len(subscribed) + 1] = c["id"]
                    subs = [{"id": s, "channelId": c} for s, c in subscribed.items()
                            if c in {x["id"] for x in new}]
                    if subs:
                        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                elif op["op"] == "unadvertise":
                    unadvertised |= set(op["channelIds"]) & set(channels)
                    if channels and unadvertised == set(channels):
                        break
    return {"job_id": job_id, "channels": channels, "messages": messages}


def mcap_messages(data: bytes) -> tuple[dict[str, dict[str, Any]], dict[str, dict[float, dict]]]:
    """Schemas (name, encoding, JSON) and messages by topic and t of a run.mcap."""
    import io

    reader = make_reader(io.BytesIO(data))
    summary = reader.get_summary()
    assert summary is not None
    schemas = {}
    for channel in summary.channels.values():
        schema = summary.schemas[channel.schema_id]
        schemas[channel.topic] = {"name": schema.name, "encoding": schema.encoding,
                                  "schema": json.loads(schema.data)}
    by_t: dict[str, dict[float, dict]] = {}
    for _, channel, message in reader.iter_messages():
        body = json.loads(message.data)
        by_t.setdefault(channel.topic, {})[round(body["t"], 6)] = body
    return schemas, by_t


@pytest.fixture(scope="module")
def fox_server(server_factory, h):  # type: ignore[no-untyped-def]
    port = h.free_port()
    server = server_factory(WMDS_MAX_WORKERS="1", WMDS_FOXGLOVE_PORT=str(port))
    server.fox_port = port
    return server


def test_foxglove_live_channels_match_run_mcap(fox_server) -> None:  # type: ignore[no-untyped-def]
    http = httpx.Client(base_url=fox_server.url, timeout=10)
    # the subscription is sent when the job's channels are advertised, at its start; a run of
    # a few seconds can stream all its steps before it lands (seen on a loaded machine: 0 of
    # 100; a 60 s run streams its 3000 frames in ~0.1 s), so a longer run is tried when one
    # arrived without messages, last a minute at a 0.25 ms step (several seconds of wall time)
    for duration_s, dt_s in ((2.0, 0.001), (20.0, 0.001), (60.0, 0.001), (60.0, 0.00025)):
        job = {"scenario": "horizontal8", "setup": "dynCLC", "duration_s": duration_s,
               "params": {"solver.dt_s": dt_s}}
        seen = asyncio.run(follow_job(f"ws://127.0.0.1:{fox_server.fox_port}", http, job))
        if seen["channels"] and all(len(seen["messages"].get(c, [])) >= 10
                                    for c in seen["channels"]):
            break
    n_steps = int(round(duration_s / dt_s)) // 20
    job_id = seen["job_id"]
    body = http.get(f"/v1/jobs/{job_id}").json()
    assert body["status"] == "succeeded"
    channels = seen["channels"]
    assert {c["topic"] for c in channels.values()} == TOPICS
    mcap = http.get(f"/v1/jobs/{job_id}/artifacts/run.mcap")
    assert mcap.status_code == 200
    schemas, recorded = mcap_messages(mcap.content)
    for channel_id, channel in channels.items():
        topic = channel["topic"]
        # the same schema as run.mcap: name, encoding and JSON
        assert channel["encoding"] == "json"
        assert channel["schemaName"] == schemas[topic]["name"]
        assert channel["schemaEncoding"] == schemas[topic]["encoding"] == "jsonschema"
        advertised = json.loads(channel["schema"])
        assert advertised == schemas[topic]["schema"]
        got = seen["messages"].get(channel_id, [])
        # one message per 20 steps of 1 ms; the subscription starts after the
        # advertisement, so the first ones may be missed: what arrives is a gapless run
        assert 10 <= len(got) <= n_steps, (topic, len(got))
        times = [m["t"] for _, m in got]
        assert np.allclose(np.diff(times), 20 * dt_s), (topic, times[:5])
        for _, message in got:
            check_against_schema(message, advertised)
            # the value recorded in run.mcap at the same step (9 significant digits there)
            ref = recorded[topic][round(message["t"], 6)]
            for name, value in message.items():
                assert value == pytest.approx(ref[name], rel=1e-8, abs=1e-12), (topic, name)


def test_foxglove_is_off_by_default(server_factory, h) -> None:  # type: ignore[no-untyped-def]
    server = server_factory(WMDS_MAX_WORKERS="1")
    assert httpx.get(f"{server.url}/healthz", timeout=10).status_code == 200
    port = h.free_port()

    async def refused() -> bool:
        try:
            async with websockets.connect(f"ws://127.0.0.1:{port}", open_timeout=3):
                return False
        except OSError:
            return True

    assert asyncio.run(refused())


def test_foxglove_needs_the_api_key(server_factory, h) -> None:  # type: ignore[no-untyped-def]
    key = "fox-key-42"
    port = h.free_port()
    server_factory(WMDS_MAX_WORKERS="1", WMDS_API_KEY=key, WMDS_FOXGLOVE_PORT=str(port))
    base = f"ws://127.0.0.1:{port}"

    async def server_info(url: str, headers: dict[str, str] | None = None) -> dict[str, Any]:
        async with websockets.connect(
            url, subprotocols=[SUBPROTOCOL], additional_headers=headers, open_timeout=10  # type: ignore[list-item]
        ) as ws:
            assert ws.subprotocol == SUBPROTOCOL
            info: dict[str, Any] = json.loads(await ws.recv())
            return info

    async def status_of(url: str, headers: dict[str, str] | None = None) -> int:
        try:
            await server_info(url, headers)
        except InvalidStatus as error:
            return error.response.status_code
        return 101

    assert asyncio.run(status_of(base)) == 401
    assert asyncio.run(status_of(f"{base}/?token=wrong")) == 401
    assert asyncio.run(status_of(base, {"Authorization": "Bearer wrong"})) == 401
    assert asyncio.run(server_info(f"{base}/?token={key}"))["op"] == "serverInfo"
    assert asyncio.run(server_info(base, {"Authorization": f"Bearer {key}"}))["op"] == "serverInfo"
