"""Live fan-out of a running job's frames, and replay of a finished job's recorded frames.

A frame is a dict of plain numbers (``seq``, ``t``, reference and simulated ``ax``, ``ay``,
``yaw_acc``, platform ``x``, ``y``, ``psi``, tilt). Each live subscriber owns a bounded queue
that drops its oldest frame when full and counts the drops, so a subscriber that reads slowly
or not at all costs the job and the other subscribers nothing: publishing never waits.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections import deque
from collections.abc import AsyncGenerator, Mapping
from pathlib import Path
from typing import Protocol

import msgpack  # type: ignore[import-untyped]

Frame = Mapping[str, float | int | None]
Message = dict[str, object]


class Decimator:
    """Let through the first frame of each ``1 / rate_hz`` slot of simulated time.

    Parameters
    ----------
    rate_hz : float
        Frames per simulated second; 0 lets every frame through.
    """

    def __init__(self, rate_hz: float) -> None:
        self.rate_hz = rate_hz
        self._last_slot: int | None = None

    def accept(self, t_s: float) -> bool:
        """Whether the frame at simulated time ``t_s`` (s) goes out."""
        if self.rate_hz <= 0.0:
            return True
        # the small offset keeps t = k / rate_hz computed with rounding error in slot k
        slot = math.floor(t_s * self.rate_hz + 1e-6)
        if self._last_slot is not None and slot <= self._last_slot:
            return False
        self._last_slot = slot
        return True


def frame_message(frame: Frame, dropped: int) -> Message:
    """The wire form of a frame: ``{"type": "frame", **frame, "dropped": n}``."""
    return {"type": "frame", **frame, "dropped": dropped}


class Subscriber:
    """One live subscriber: a bounded drop-oldest queue, then the end message.

    Iterate it (``async for message in subscriber``) to get frame messages and, last, the
    ``end`` message. Both carry ``dropped``, the number of frames this subscriber lost.

    Parameters
    ----------
    rate_hz : float
        Decimation, frames per simulated second (0: all frames).
    queue_size : int
        Frames held for this subscriber before the oldest is dropped.
    """

    def __init__(self, rate_hz: float, queue_size: int) -> None:
        self._decimator = Decimator(rate_hz)
        self._queue: deque[Frame] = deque(maxlen=queue_size)
        self._wake = asyncio.Event()
        self._end: Message | None = None
        self._done = False
        self.dropped = 0
        self.sent = 0

    def offer(self, frame: Frame) -> None:
        """Queue a frame (never blocks; drops the oldest when full)."""
        if self._end is not None or not self._decimator.accept(float(frame["t"] or 0.0)):
            return
        if len(self._queue) == self._queue.maxlen:
            self.dropped += 1
        self._queue.append(frame)
        self._wake.set()

    def finish(self, end: Message) -> None:
        """Queue the end message; frames already queued still go out before it."""
        if self._end is None:
            self._end = end
            self._wake.set()

    def __aiter__(self) -> Subscriber:
        return self

    async def __anext__(self) -> Message:
        while True:
            if self._queue:
                self.sent += 1
                return frame_message(self._queue.popleft(), self.dropped)
            if self._done:
                raise StopAsyncIteration
            if self._end is not None:
                self._done = True
                return {**self._end, "frames": self.sent, "dropped": self.dropped}
            self._wake.clear()
            await self._wake.wait()


class ChannelListener(Protocol):
    """Gets the ``run.mcap`` channel values of running jobs (the Foxglove server)."""

    def on_channels(
        self, job_id: str, t_s: float, channels: Mapping[str, Mapping[str, float | None]]
    ) -> None:
        """One streamed step of a job: ``{topic: {field: value}}`` at simulated ``t_s``."""

    def on_close(self, job_id: str) -> None:
        """The job ended (its channels can go)."""


class StreamHub:
    """Live channels of running (or queued) jobs, keyed by job id.

    All methods run on the event loop thread; none of them awaits, so a status check followed
    by :meth:`subscribe` cannot miss a :meth:`close` in between.

    Parameters
    ----------
    queue_size : int
        Per-subscriber queue length in frames.
    """

    def __init__(self, queue_size: int) -> None:
        self.queue_size = queue_size
        self._channels: dict[str, set[Subscriber]] = {}
        self._listeners: list[ChannelListener] = []

    def add_channel_listener(self, listener: ChannelListener) -> None:
        """Get every running job's channel values (:meth:`publish_channels`) and closes."""
        self._listeners.append(listener)

    def publish_channels(
        self, job_id: str, t_s: float, channels: Mapping[str, Mapping[str, float | None]]
    ) -> None:
        """Hand one step's ``run.mcap`` channel values to the channel listeners."""
        for listener in self._listeners:
            listener.on_channels(job_id, t_s, channels)

    def subscribe(self, job_id: str, rate_hz: float) -> Subscriber:
        """Attach a subscriber that gets the job's frames from now on."""
        subscriber = Subscriber(rate_hz, self.queue_size)
        self._channels.setdefault(job_id, set()).add(subscriber)
        return subscriber

    def unsubscribe(self, job_id: str, subscriber: Subscriber) -> None:
        """Detach a subscriber (it disconnected)."""
        channel = self._channels.get(job_id)
        if channel is not None:
            channel.discard(subscriber)
            if not channel:
                del self._channels[job_id]

    def subscriber_count(self, job_id: str) -> int:
        """Subscribers attached to a job."""
        return len(self._channels.get(job_id, ()))

    def publish(self, job_id: str, frame: Frame) -> None:
        """Offer a frame to every subscriber of the job."""
        for subscriber in self._channels.get(job_id, ()):
            subscriber.offer(frame)

    def close(self, job_id: str, end: Message) -> None:
        """Send ``end`` to every subscriber of the job and forget the channel."""
        for subscriber in self._channels.pop(job_id, ()):
            subscriber.finish(end)
        for listener in self._listeners:
            listener.on_close(job_id)


def read_frames(path: Path) -> list[dict[str, float | int | None]]:
    """Frames recorded by a worker (a msgpack stream); a truncated tail is ignored."""
    if not path.is_file():
        return []
    unpacker = msgpack.Unpacker(raw=False)
    unpacker.feed(path.read_bytes())
    frames = []
    try:
        for item in unpacker:
            if isinstance(item, dict):
                frames.append(item)
    except (msgpack.UnpackException, ValueError):
        # a worker killed mid-write leaves a partial last record
        pass
    return frames


async def replay(path: Path, rate_hz: float, end: Message) -> AsyncGenerator[Message, None]:
    """Replay recorded frames, then ``end``.

    Parameters
    ----------
    path : Path
        The recorded frames (:func:`read_frames`).
    rate_hz : float
        Frames per simulated second, sent in real time (a frame at simulated ``t`` goes out
        ``t - t0`` after the first); 0 sends every frame as fast as the client reads.
    end : dict
        The end message.

    Yields
    ------
    dict
        Frame messages, then the end message.
    """
    frames = await asyncio.to_thread(read_frames, path)
    decimator = Decimator(rate_hz)
    start = time.monotonic()
    t0: float | None = None
    sent = 0
    for frame in frames:
        t = float(frame.get("t") or 0.0)
        if not decimator.accept(t):
            continue
        if rate_hz > 0.0:
            t0 = t if t0 is None else t0
            delay = start + (t - t0) - time.monotonic()
            if delay > 0.0:
                await asyncio.sleep(delay)
        sent += 1
        yield frame_message(frame, 0)
    yield {**end, "frames": sent, "dropped": 0}
