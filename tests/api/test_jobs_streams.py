"""Stream fan-out: decimation, bounded drop-oldest queues, end messages, replay."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import msgpack

from wmds_service.jobs.streams import Decimator, StreamHub, read_frames, replay


def frame(seq: int, dt: float = 0.02) -> dict[str, float | int]:
    return {"seq": seq, "t": seq * dt, "ax": 1.0}


def test_decimator_keeps_one_frame_per_slot() -> None:
    d = Decimator(10.0)
    kept = [seq for seq in range(101) if d.accept(seq * 0.02)]  # 50 Hz source, 2 s
    assert kept == list(range(0, 101, 5))
    assert all(Decimator(0.0).accept(t) for t in (0.0, 0.0, 1e-9))


def test_slow_subscriber_drops_oldest_and_counts() -> None:
    async def scenario() -> tuple[list[dict], list[dict]]:
        hub = StreamHub(queue_size=4)
        slow = hub.subscribe("j", 0.0)
        fast = hub.subscribe("j", 0.0)
        fast_got: list[dict] = []
        for seq in range(10):
            hub.publish("j", frame(seq))
            fast_got.append(await fast.__anext__())
        hub.close("j", {"type": "end", "status": "succeeded"})
        fast_got.append(await fast.__anext__())
        slow_got = [m async for m in slow]
        return slow_got, fast_got

    slow_got, fast_got = asyncio.run(scenario())
    assert [m["seq"] for m in slow_got[:-1]] == [6, 7, 8, 9]
    assert slow_got[-1] == {
        "type": "end",
        "status": "succeeded",
        "frames": 4,
        "dropped": 6,
    }
    assert [m["seq"] for m in fast_got[:-1]] == list(range(10))
    assert fast_got[-1]["dropped"] == 0 and fast_got[-1]["frames"] == 10
    assert [m["dropped"] for m in slow_got[:-1]] == [6, 6, 6, 6]


def test_publish_never_waits_for_subscribers() -> None:
    async def scenario() -> float:
        hub = StreamHub(queue_size=8)
        for _ in range(100):
            hub.subscribe("j", 0.0)  # never read
        start = time.perf_counter()
        for seq in range(2000):
            hub.publish("j", frame(seq))
        return time.perf_counter() - start

    assert asyncio.run(scenario()) < 5.0


def test_unsubscribe_and_close_forget_channel() -> None:
    async def scenario() -> None:
        hub = StreamHub(queue_size=4)
        a = hub.subscribe("j", 0.0)
        hub.subscribe("j", 0.0)
        assert hub.subscriber_count("j") == 2
        hub.unsubscribe("j", a)
        assert hub.subscriber_count("j") == 1
        hub.close("j", {"type": "end"})
        assert hub.subscriber_count("j") == 0
        hub.publish("j", frame(0))  # no channel: nothing happens

    asyncio.run(scenario())


def _record(path: Path, n: int) -> None:
    with path.open("wb") as f:
        for seq in range(n):
            f.write(msgpack.packb(frame(seq)))


def test_read_frames_ignores_truncated_tail(tmp_path: Path) -> None:
    path = tmp_path / "stream.msgpack"
    _record(path, 5)
    data = path.read_bytes()
    path.write_bytes(data + msgpack.packb(frame(5))[:-3])
    assert [f["seq"] for f in read_frames(path)] == [0, 1, 2, 3, 4]
    assert read_frames(tmp_path / "missing") == []


def test_replay_paces_at_rate(tmp_path: Path) -> None:
    path = tmp_path / "stream.msgpack"
    _record(path, 51)  # 1 s at 50 Hz

    async def collect(rate: float) -> tuple[list[dict], float]:
        start = time.monotonic()
        got = [m async for m in replay(path, rate, {"type": "end", "status": "succeeded"})]
        return got, time.monotonic() - start

    fast, fast_s = asyncio.run(collect(0.0))
    assert [m["seq"] for m in fast[:-1]] == list(range(51))
    assert fast[-1] == {"type": "end", "status": "succeeded", "frames": 51, "dropped": 0}
    paced, paced_s = asyncio.run(collect(10.0))
    assert [m["seq"] for m in paced[:-1]] == list(range(0, 51, 5))
    assert 0.9 <= paced_s < 3.0  # real time: frames span 1 s of simulated time
    assert fast_s < 0.5
