"""Sending a job's message stream over a WebSocket, JSON text or msgpack binary frames."""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import Callable
from typing import Literal

import msgpack  # type: ignore[import-untyped]
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from starlette.websockets import WebSocket

from wmds_service.jobs import MessageStream
from wmds_service.jobs.streams import Message

# Application close codes (4000-4999 are free for applications, RFC 6455 §7.4.2).
CLOSE_NOT_FOUND = 4404
CLOSE_BAD_QUERY = 4422
CLOSE_POLICY = 1008  # wrong or missing token

StreamFormat = Literal["json", "msgpack"]


class StreamQuery(BaseModel):
    """Query of ``WS /v1/jobs/{id}/stream``."""

    model_config = ConfigDict(extra="ignore", allow_inf_nan=False)

    rate_hz: float = Field(
        default=50.0, ge=0.0, le=1000.0, description="Frames per simulated second; 0: all."
    )
    format: StreamFormat = "json"
    token: str | None = None

    @classmethod
    def parse(cls, query: dict[str, str]) -> StreamQuery | str:
        """The query, or a message naming the bad field."""
        try:
            return cls.model_validate(query)
        except ValidationError as error:
            first = error.errors()[0]
            field = ".".join(str(p) for p in first["loc"])
            return f"{field}: {first['msg']}"[:120]


def encoder(fmt: StreamFormat) -> Callable[[Message], str | bytes]:
    """Message -> WebSocket payload (text for JSON, bytes for msgpack)."""
    if fmt == "msgpack":
        return lambda message: msgpack.packb(message, use_bin_type=True)
    return lambda message: json.dumps(message, separators=(",", ":"), allow_nan=False)


async def _send_all(websocket: WebSocket, messages: MessageStream, fmt: StreamFormat) -> None:
    encode = encoder(fmt)
    async for message in messages:
        payload = encode(message)
        if isinstance(payload, bytes):
            await websocket.send_bytes(payload)
        else:
            await websocket.send_text(payload)


async def _until_disconnect(websocket: WebSocket) -> None:
    while (await websocket.receive())["type"] != "websocket.disconnect":
        pass  # client messages carry no meaning here


async def pump(websocket: WebSocket, messages: MessageStream, fmt: StreamFormat) -> None:
    """Send every message, then close with 1000; stop as soon as the client goes away.

    Sending and watching for the client's close run side by side, so a disconnect is noticed
    both while a send is pending and while waiting for the next frame.
    """
    sender = asyncio.create_task(_send_all(websocket, messages, fmt))
    watcher = asyncio.create_task(_until_disconnect(websocket))
    try:
        done, _ = await asyncio.wait({sender, watcher}, return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in (sender, watcher):
            task.cancel()
        await asyncio.gather(sender, watcher, return_exceptions=True)
        await messages.aclose()
    if sender in done and not sender.cancelled() and sender.exception() is None:
        with contextlib.suppress(Exception):
            await websocket.close(code=1000)
