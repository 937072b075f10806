"""The bulk MCAP writer (wmds_service/mcap_bulk.py) against independent references: every
number against Python's own ``'%.9g'``, a whole run against the former pure-Python writer
(``outputs.write_mcap_reference``, one ``mcap.writer.Writer.add_message`` per message), and
the file structure (message and chunk indexes, statistics) read back record by record."""

from __future__ import annotations

import io
import json
import struct
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.reader import make_reader
from mcap.records import Chunk, ChunkIndex, MessageIndex, Statistics
from mcap.stream_reader import StreamReader

from plant._jit import JIT_ENABLED
from wmds_service import mcap_bulk
from wmds_service.mcap_bulk import Topic, write_json_mcap
from wmds_service.outputs import write_mcap, write_mcap_reference
from wmds_service.runner import prepare_job, run_job


def _edge_values() -> np.ndarray:
    """Values where 9-digit formatting is easy to get wrong: zeros, powers of ten and
    their neighbours, rounding carries (9.9999999996 -> 10), exact ties of the 10th digit
    (123456789.5 -> ...790, half to even), the fixed/exponent switch at 1e-4 and 1e9,
    float32 values, subnormals and the float64 extremes."""
    v = [0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 1e-4, 9.9999e-5, 1e-5, 1e9, 999999999.0,
         999999999.5, 999999998.5, 123456789.5, 123456788.5, 9.9999999996, 9.9999999994,
         0.99999999951, 1e16, 1.5e-7, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308,
         1e-300, 1e300, 1e-290, 1e290, 3.0e-291, 123.456, -0.001, 1234567890123.0]
    for k in range(-320, 309):
        p = float(f"1e{k}")
        v += [p, np.nextafter(p, 0.0), np.nextafter(p, np.inf)]
    rng = np.random.default_rng(20261217)
    v += list(rng.normal(size=20000) * 10.0 ** rng.integers(-12, 12, size=20000))
    v += list(rng.normal(size=20000).astype(np.float32).astype(np.float64))
    v += list(np.round(rng.normal(size=5000) * 1e4) / 1e4)  # few digits, many ties near
    vals = np.array(v, dtype=np.float64)
    return np.concatenate([vals, -vals])


def _write(tmp_path: Path, values: np.ndarray, rows: int = 997) -> Path:
    topics = [Topic("/v", "v", b'{"type": "object"}', ("v",))]
    n = values.shape[0]
    t = np.arange(n) * 1e-3
    path = tmp_path / "v.mcap"
    with path.open("wb") as fh:
        write_json_mcap(fh, topics, [values], t, np.arange(n, dtype=np.int64) * 1_000_000,
                        rows_per_chunk=rows)
    return path


def test_every_number_is_what_python_prints_with_9_digits(tmp_path: Path) -> None:
    values = _edge_values()
    with _write(tmp_path, values).open("rb") as fh:
        got = [m.data for _, _, m in make_reader(fh).iter_messages()]
    assert len(got) == values.shape[0]
    t = np.arange(values.shape[0]) * 1e-3
    bad = [(float(x), g) for x, ti, g in zip(values, t, got, strict=True)
           if g != (f'{{"t": {ti:.9g}, "v": {x:.9g}}}').encode()]
    assert not bad, bad[:5]


def test_non_finite_values_are_null(tmp_path: Path) -> None:
    values = np.array([1.5, np.nan, -np.inf, np.inf, -2.0])
    with _write(tmp_path, values).open("rb") as fh:
        got = [json.loads(m.data)["v"] for _, _, m in make_reader(fh).iter_messages()]
    assert got == [1.5, None, None, None, -2.0]


@pytest.mark.skipif(not JIT_ENABLED, reason="compares the compiled with the plain kernels")
def test_plain_kernels_give_the_same_digits() -> None:
    """The plain-Python kernels (``WMDS_NO_JIT=1``) and the compiled ones agree."""
    values = _edge_values()[::7].copy()
    out = []
    for fn in (mcap_bulk.decimal_digits, mcap_bulk.decimal_digits.py_func):  # type: ignore[attr-defined]
        d = np.empty(values.shape, np.int64)
        e = np.empty(values.shape, np.int64)
        f = np.empty(values.shape, np.uint8)
        redo = fn(values, mcap_bulk.POW10, d, e, f)
        out.append((redo, d[f == 0], e[f == 0], f))
    assert out[0][0] == out[1][0]
    for a, b in zip(out[0][1:], out[1][1:], strict=True):
        np.testing.assert_array_equal(a, b)


@pytest.fixture(scope="module")
def run_files(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 3 s horizontal8 run (3000 samples: several chunks of each writer) written by
    both writers."""
    result, _ = run_job(prepare_job("horizontal8", "dynCLC", 3.0, {}))
    new = tmp_path_factory.mktemp("new")
    old = tmp_path_factory.mktemp("old")
    return write_mcap(result, new), write_mcap_reference(result, old)


def _decoded(path: Path) -> tuple[list[tuple], Statistics]:
    with path.open("rb") as fh:
        reader = make_reader(fh)
        msgs = [(c.id, c.topic, c.message_encoding, s.name, s.encoding, s.data, m.log_time,
                 m.publish_time, m.sequence, m.data) for s, c, m in reader.iter_messages()]
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    return msgs, summary.statistics


def test_same_messages_as_the_former_writer(run_files: tuple[Path, Path]) -> None:
    """Byte for byte the same JSON, schemas, channels, times and sequence numbers."""
    new, old = (_decoded(p) for p in run_files)
    assert len(new[0]) == 6 * 3000
    assert new[0] == old[0]
    for key in ("message_count", "schema_count", "channel_count", "message_start_time",
                "message_end_time", "channel_message_counts"):
        assert getattr(new[1], key) == getattr(old[1], key), key


def test_indexes_point_at_their_records(run_files: tuple[Path, Path]) -> None:
    """Read as a stream, record by record: every MessageIndex entry of a chunk points at a
    Message of its channel and log time in that chunk's decompressed records, every
    message is indexed once, and the chunk indexes give the chunks' offsets and sizes."""
    data = run_files[0].read_bytes()
    chunks: list[Chunk] = []
    indexes: dict[int, list[MessageIndex]] = {}
    chunk_index: list[ChunkIndex] = []
    stats = None
    for record in StreamReader(io.BytesIO(data), emit_chunks=True,
                               validate_crcs=True).records:
        if isinstance(record, Chunk):
            chunks.append(record)
        elif isinstance(record, MessageIndex):
            indexes.setdefault(len(chunks) - 1, []).append(record)
        elif isinstance(record, ChunkIndex):
            chunk_index.append(record)
        elif isinstance(record, Statistics):
            stats = record
    assert stats is not None and stats.chunk_count == len(chunks) == len(chunk_index) > 1
    indexed = 0
    for i, chunk in enumerate(chunks):
        raw = zstandard.ZstdDecompressor().decompress(chunk.data,
                                                      max_output_size=chunk.uncompressed_size)
        assert len(raw) == chunk.uncompressed_size
        ci = chunk_index[i]
        assert data[ci.chunk_start_offset] == 0x06  # a Chunk record starts there
        length = struct.unpack_from("<Q", data, ci.chunk_start_offset + 1)[0]
        assert ci.chunk_length == 9 + length
        assert (ci.message_start_time, ci.message_end_time) == (chunk.message_start_time,
                                                                chunk.message_end_time)
        for mi in indexes[i]:
            assert data[ci.message_index_offsets[mi.channel_id]] == 0x07
            for log_time, pos in mi.records:
                assert raw[pos] == 0x05
                channel, _seq, log, _pub = struct.unpack_from("<HIQQ", raw, pos + 9)
                assert (channel, log) == (mi.channel_id, log_time)
                indexed += 1
    assert indexed == stats.message_count == 6 * 3000
