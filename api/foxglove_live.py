"""Foxglove live: running jobs' channels over the Foxglove WebSocket protocol.

``wmds serve --foxglove-port N`` starts a Foxglove WebSocket server (subprotocol
``foxglove.sdk.v1``, the ``foxglove-sdk`` package's server) next to the HTTP API. Each running
job advertises the topics and JSON schemas of its ``run.mcap`` (``/reference``,
``/wmds/accel``, ``/wmds/state``, ``/wmds/imu``, ``/wmds/wheels``, ``/control``; schemas from
:func:`wmds_service.outputs.channel_schema`), one message per streamed step (every
``WMDS_SAMPLE_EVERY`` simulation steps), with the channel metadata ``job_id``. Several jobs
running at once each have their own channels on the same topics, told apart by ``job_id``.
A job's channels are removed (unadvertised) when it ends.

API key: with ``WMDS_API_KEY`` set the SDK's server listens on a loopback port only and a small
proxy on ``--foxglove-port`` lets a connection through only with the key, as
``Authorization: Bearer <key>`` or ``?token=<key>`` (Foxglove app: open
``ws://host:port/?token=<key>``); otherwise 401 before the WebSocket upgrade. Without a key
the SDK server itself listens on the port, and ``wmds serve`` refuses a non-loopback bind as
for the HTTP API (unless ``--insecure``).
"""

from __future__ import annotations

import asyncio
import contextlib
import hmac
import json
import logging
import time
from collections.abc import Mapping
from typing import Any
from urllib.parse import parse_qs, urlsplit

import foxglove
from websockets.asyncio.client import connect
from websockets.asyncio.server import Server, ServerConnection, serve
from websockets.exceptions import ConnectionClosed
from websockets.http11 import Request, Response

from wmds_service.outputs import channel_schema, schema_name

SUBPROTOCOL = "foxglove.sdk.v1"
log = logging.getLogger(__name__)


def presented_token(request: Request) -> str | None:
    """The key a WebSocket upgrade request carries: Bearer header, else ``?token=``."""
    scheme, _, token = request.headers.get("Authorization", "").partition(" ")
    if scheme.lower() == "bearer" and token:
        return token
    values = parse_qs(urlsplit(request.path).query).get("token")
    return values[0] if values else None


class FoxgloveLive:
    """The Foxglove server and the live channels of the running jobs.

    A :class:`wmds_service.jobs.streams.ChannelListener`: register it with
    ``hub.add_channel_listener`` (the service must run with ``live_channels=True``).

    Parameters
    ----------
    host, port : str, int
        Where Foxglove clients connect (port 0: any free port, see :attr:`port`).
    api_key : str, optional
        When set, clients must present it (Bearer header or ``?token=``).
    """

    def __init__(self, host: str, port: int, api_key: str | None = None) -> None:
        self.host = host
        self.requested_port = port
        self.api_key = api_key
        self.context = foxglove.Context()
        self._server: Any = None
        self._proxy: Server | None = None
        self._jobs: dict[str, dict[str, foxglove.Channel]] = {}
        self.port = 0

    async def start(self) -> None:
        """Start the SDK server (and the key-checking proxy when there is a key)."""
        if self.api_key is None:
            self._server = foxglove.start_server(
                name="wmds", host=self.host, port=self.requested_port, context=self.context
            )
            self.port = int(self._server.port)
            return
        self._server = foxglove.start_server(
            name="wmds", host="127.0.0.1", port=0, context=self.context
        )
        upstream = f"ws://127.0.0.1:{int(self._server.port)}"
        self._proxy = await serve(
            lambda conn: self._relay(conn, upstream),
            self.host,
            self.requested_port,
            subprotocols=[SUBPROTOCOL],  # type: ignore[list-item]
            process_request=self._check_key,
            max_size=None,
        )
        self.port = int(next(iter(self._proxy.sockets)).getsockname()[1])

    async def stop(self) -> None:
        """Close every channel and stop the servers."""
        for job_id in list(self._jobs):
            self.on_close(job_id)
        if self._proxy is not None:
            self._proxy.close()
            await self._proxy.wait_closed()
            self._proxy = None
        if self._server is not None:
            self._server.stop()
            self._server = None

    # -- ChannelListener -------------------------------------------------------------------

    def on_channels(
        self, job_id: str, t_s: float, channels: Mapping[str, Mapping[str, float | None]]
    ) -> None:
        """Log one streamed step of a job on its channels (created at its first step)."""
        jobs = self._jobs.get(job_id)
        if jobs is None:
            jobs = self._jobs[job_id] = {}
        now = time.time_ns()
        for topic, values in channels.items():
            channel = jobs.get(topic)
            if channel is None:
                fields = [name for name in values if name != "t"]
                schema = foxglove.Schema(
                    name=schema_name(topic),
                    encoding="jsonschema",
                    data=json.dumps(channel_schema(fields)).encode(),
                )
                channel = jobs[topic] = foxglove.Channel(
                    topic,
                    schema=schema,
                    message_encoding="json",
                    context=self.context,
                    metadata={"job_id": job_id},
                )
            channel.log(dict(values), log_time=now)

    def on_close(self, job_id: str) -> None:
        """Remove the job's channels."""
        for channel in self._jobs.pop(job_id, {}).values():
            channel.close()

    # -- the key-checking proxy ------------------------------------------------------------

    def _check_key(self, connection: ServerConnection, request: Request) -> Response | None:
        token = presented_token(request)
        assert self.api_key is not None
        if token is not None and hmac.compare_digest(token.encode(), self.api_key.encode()):
            return None
        return connection.respond(401, "missing or wrong API key\n")

    async def _relay(self, client: ServerConnection, upstream: str) -> None:
        try:
            async with connect(upstream, subprotocols=[SUBPROTOCOL], max_size=None) as server:  # type: ignore[list-item]

                async def pipe(source: Any, sink: Any) -> None:
                    async for message in source:
                        await sink.send(message)

                tasks = [
                    asyncio.create_task(pipe(client, server)),
                    asyncio.create_task(pipe(server, client)),
                ]
                _, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_COMPLETED)
                for task in pending:
                    task.cancel()
                for task in tasks:
                    with contextlib.suppress(asyncio.CancelledError, ConnectionClosed):
                        await task
        except (OSError, ConnectionClosed) as error:
            log.info("foxglove relay closed: %s", error)
