"""Sending a job's message stream over a WebSocket, JSON text or msgpack binary frames."""

from __future__ import annotations

import contextlib
import json
from collections.abc import Callable
from typing import Literal

import anyio
import msgpack  # type: ignore[import-untyped]
from pydantic import BaseModel, ConfigDict, Field, ValidationError
from starlette.websockets import WebSocket, WebSocketDisconnect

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

    Sending and watching for the client's close run side by side in one task group, so a
    disconnect is noticed both while a send is pending and while waiting for the next frame.
    """
    finished = False
    try:
        async with anyio.create_task_group() as group:

            async def send() -> None:
                nonlocal finished
                try:
                    await _send_all(websocket, messages, fmt)
                    finished = True
                except (WebSocketDisconnect, OSError, RuntimeError):
                    pass  # the client went away mid-send
                group.cancel_scope.cancel()

            async def watch() -> None:
                await _until_disconnect(websocket)
                group.cancel_scope.cancel()

            group.start_soon(send)
            group.start_soon(watch)
    finally:
        with anyio.CancelScope(shield=True):
            await messages.aclose()
    if finished:
        with contextlib.suppress(WebSocketDisconnect, OSError, RuntimeError):
            await websocket.close(code=1000)
