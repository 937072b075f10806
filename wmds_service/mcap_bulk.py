"""MCAP written in bulk: the message records of a chunk formatted by compiled kernels.

The pure-Python ``mcap.writer.Writer`` costs ~10 µs per message (a ``Message`` object, four
``struct.pack`` calls, an index entry, the ``%`` formatting of its JSON): 3.4-4.4 s for the
360 000 messages of a 60 s run. Here a chunk of ``rows`` samples of all channels is written
at once:

* :func:`decimal_digits` (a kernel) gives each value its 9 significant decimal digits and
  decimal exponent, i.e. what ``'%.9g' % value`` prints. Float64 scaling by a power of ten
  is exact to a few ulps; a value whose 10th digit lies within ``1e-5`` of a rounding tie
  is marked and redone with Python's own correctly rounded formatting (about 2 values in
  10^5), so the text is the one Python prints, always.
* :func:`emit_records` (a kernel) writes the MCAP ``Message`` records of the chunk (opcode,
  length, channel, sequence, log and publish time, JSON) into one byte buffer, in the order
  sample by sample, channel by channel, and returns each record's offset for the chunk's
  ``MessageIndex`` records (built with numpy).
* Everything else of the file (header, schemas, channels, chunk, chunk index, statistics,
  summary offsets, footer) is written with the record classes of the ``mcap`` package, in
  the same layout its ``Writer`` produces (schemas and channels in the first chunk, zstd
  chunks, message indexes after each chunk, summary with repeated schemas and channels).

JSON has no NaN: a non-finite value is written as ``null``.
"""

from __future__ import annotations

import math
import struct
import zlib
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import IO

import numpy as np

from plant._jit import kernel

DIGITS = 9  # significant digits of every number (float32 values read back exactly)
TIE_WINDOW = 1e-5  # |fraction - 1/2| below which the 10th digit is redone exactly
# decimal exponent bounds handled by the kernel; beyond them Python formats the value
EXP_MIN, EXP_MAX = -290, 290
MAX_NUMBER_CHARS = 16  # "-1.23456789e-100"
HEADER_BYTES = 31  # opcode u8, length u64, channel u16, sequence u32, log u64, publish u64
MESSAGE_OPCODE = 0x05
MESSAGE_INDEX_OPCODE = 0x07
FLAG_OK, FLAG_REDO, FLAG_NULL = 0, 1, 2
LOG10_2 = 0.30102999566398120  # log10(2)
ZSTD_WINDOW_LOG = 17  # 128 KB
ZSTD_HASH_LOG = 12
POW10 = np.array([float(f"1e{k}") for k in range(309)])  # correctly rounded 10^k


@kernel
def decimal_digits(values: np.ndarray, pow10: np.ndarray, digits: np.ndarray,
                   exponents: np.ndarray, flags: np.ndarray) -> int:
    """9 significant digits of each value: ``digits[i] * 10**(exponents[i] - 8)`` is
    ``|values[i]|`` rounded to 9 significant digits (digits in [10^8, 10^9), 0 for a zero).

    ``flags[i]``: 0 done, 1 to redo exactly (near a rounding tie, or a huge or tiny value),
    2 not finite. Returns the number of values flagged 1.
    """
    redo = 0
    for i in range(values.shape[0]):
        x = values[i]
        if not (x - x == 0.0):
            flags[i] = FLAG_NULL
            digits[i] = 0
            exponents[i] = 0
            continue
        a = abs(x)
        flags[i] = FLAG_OK
        if a == 0.0:
            digits[i] = 0
            exponents[i] = 0
            continue
        # floor(log10(a)) or one less, from the binary exponent (a = m 2^e2, m in [0.5, 1))
        # instead of log10 (a third of this kernel's time); the loop corrects it
        e = int(math.floor((math.frexp(a)[1] - 1) * LOG10_2))
        if e < EXP_MIN or e > EXP_MAX:
            flags[i] = FLAG_REDO
            redo += 1
            continue
        y = 0.0
        for _ in range(3):  # |y| brought into [10^8, 10^9): at most one step either way
            k = DIGITS - 1 - e
            if 0 <= k <= 22:
                y = a * pow10[k]
            elif -22 <= k < 0:
                y = a / pow10[-k]
            elif k > 22:
                y = (a * pow10[22]) * pow10[k - 22]
            else:
                y = (a / pow10[22]) / pow10[-k - 22]
            if y >= 999999999.5:
                e += 1
            elif y < 99999999.5:
                e -= 1
            else:
                break
        fl = math.floor(y)
        frac = y - fl
        if abs(frac - 0.5) < TIE_WINDOW or y < 99999999.5 or y >= 999999999.5:
            flags[i] = FLAG_REDO
            redo += 1
            continue
        d = int(fl) + (1 if frac > 0.5 else 0)
        if d >= 1000000000:  # 9.9999999996 -> 10.0000000
            d = 100000000
            e += 1
        digits[i] = d
        exponents[i] = e
    return redo


def redo_exactly(values: np.ndarray, digits: np.ndarray, exponents: np.ndarray,
                 flags: np.ndarray) -> None:
    """Digits and exponent of the values flagged 1, from Python's correctly rounded
    ``'%.8e'`` (the same 9 digits ``'%.9g'`` prints)."""
    for i in np.flatnonzero(flags == FLAG_REDO):
        text = f"{abs(float(values[i])):.8e}"
        mantissa, exp = text.split("e")
        digits[i] = int(mantissa.replace(".", ""))
        exponents[i] = int(exp)
        flags[i] = FLAG_OK


@kernel
def _put_uint(buf: np.ndarray, pos: int, value: int, nbytes: int) -> None:
    for b in range(nbytes):
        buf[pos + b] = (value >> (8 * b)) & 0xFF


@kernel
def _put_number(buf: np.ndarray, pos: int, negative: bool, d: int, e: int, flag: int,
                tmp: np.ndarray) -> int:
    """Write one number as ``'%.9g'`` does (``null`` when not finite); returns the new
    position."""
    if flag == FLAG_NULL:
        buf[pos] = 110  # n
        buf[pos + 1] = 117  # u
        buf[pos + 2] = 108  # l
        buf[pos + 3] = 108  # l
        return pos + 4
    if negative:
        buf[pos] = 45  # -
        pos += 1
    if d == 0:
        buf[pos] = 48
        return pos + 1
    u = np.uint64(d)
    for j in range(DIGITS):  # the digits, most significant first (unsigned: a multiply)
        q = u // np.uint64(10)
        tmp[DIGITS - 1 - j] = np.uint8(48 + (u - q * np.uint64(10)))
        u = q
    nd = DIGITS
    while nd > 1 and tmp[nd - 1] == 48:
        nd -= 1
    if -4 <= e < DIGITS:
        if e >= 0:
            for j in range(e + 1):
                buf[pos] = tmp[j]
                pos += 1
            if nd > e + 1:
                buf[pos] = 46  # .
                pos += 1
                for j in range(e + 1, nd):
                    buf[pos] = tmp[j]
                    pos += 1
        else:
            buf[pos] = 48
            buf[pos + 1] = 46
            pos += 2
            for _ in range(-e - 1):
                buf[pos] = 48
                pos += 1
            for j in range(nd):
                buf[pos] = tmp[j]
                pos += 1
        return pos
    buf[pos] = tmp[0]
    pos += 1
    if nd > 1:
        buf[pos] = 46
        pos += 1
        for j in range(1, nd):
            buf[pos] = tmp[j]
            pos += 1
    buf[pos] = 101  # e
    buf[pos + 1] = 43 if e >= 0 else 45  # + or -
    pos += 2
    ae = abs(e)
    if ae >= 100:
        buf[pos] = 48 + ae // 100
        pos += 1
    buf[pos] = 48 + (ae // 10) % 10
    buf[pos + 1] = 48 + ae % 10
    return pos + 2


@kernel
def emit_records(values: np.ndarray, digits: np.ndarray, exponents: np.ndarray,
                 flags: np.ndarray, text: np.ndarray, text_start: np.ndarray,
                 text_len: np.ndarray, topic_col: np.ndarray, channel_ids: np.ndarray,
                 log_ns: np.ndarray, sequence0: int, buf: np.ndarray, start: int,
                 offsets: np.ndarray, tmp: np.ndarray) -> int:
    """Message records of ``n`` samples of every channel into ``buf`` from ``start``.

    ``values``, ``digits``, ``exponents``, ``flags`` are ``(n, columns)``; channel ``c``
    owns columns ``topic_col[c]:topic_col[c + 1]``. Column ``j`` is preceded by the text
    ``text[text_start[j]:text_start[j] + text_len[j]]`` (``{"t": ``, ``, "ax": ``...), and
    each message ends with the text of column ``columns`` (``}``). ``offsets[k, c]`` gets
    the offset of each record in ``buf``. Returns the end position.
    """
    n = values.shape[0]
    n_topics = channel_ids.shape[0]
    pos = start
    for k in range(n):
        t = log_ns[k]
        for c in range(n_topics):
            rec = pos
            offsets[k, c] = rec
            buf[pos] = MESSAGE_OPCODE
            _put_uint(buf, pos + 9, channel_ids[c], 2)
            _put_uint(buf, pos + 11, sequence0 + k, 4)
            _put_uint(buf, pos + 15, t, 8)
            _put_uint(buf, pos + 23, t, 8)
            pos += HEADER_BYTES
            for j in range(topic_col[c], topic_col[c + 1]):
                for b in range(text_len[j]):
                    buf[pos] = text[text_start[j] + b]
                    pos += 1
                pos = _put_number(buf, pos, values[k, j] < 0.0 or (
                    values[k, j] == 0.0 and math.copysign(1.0, values[k, j]) < 0.0),
                    digits[k, j], exponents[k, j], flags[k, j], tmp)
            end = text.shape[0] - 1  # the closing brace, the last byte of ``text``
            buf[pos] = text[end]
            pos += 1
            _put_uint(buf, rec + 1, pos - rec - 9, 8)
    return pos


@dataclass(frozen=True)
class Topic:
    """One JSON channel: its topic, schema name and schema, and its field names (the JSON
    keys after ``t``, in order)."""

    topic: str
    schema_name: str
    schema: bytes
    fields: tuple[str, ...]


class _Layout:
    """The constant JSON text around the numbers of every channel, as kernel inputs."""

    def __init__(self, topics: Sequence[Topic]) -> None:
        pieces: list[bytes] = []
        cols = [0]
        for tp in topics:
            names = ("t", *tp.fields)
            for j, name in enumerate(names):
                key = f'"{name}": '.encode()
                pieces.append((b"{" if j == 0 else b", ") + key)
            cols.append(cols[-1] + len(names))
        pieces.append(b"}")
        self.text = np.frombuffer(b"".join(pieces), dtype=np.uint8).copy()
        lengths = np.array([len(p) for p in pieces], dtype=np.int64)
        self.text_len = lengths[:-1].copy()
        self.text_start = np.concatenate(([0], np.cumsum(lengths)[:-2])).astype(np.int64)
        self.topic_col = np.array(cols, dtype=np.int64)
        self.columns = cols[-1]
        per_sample = (HEADER_BYTES * len(topics) + int(lengths.sum())
                      + len(topics) + MAX_NUMBER_CHARS * self.columns)
        self.max_bytes_per_sample = per_sample


def _message_indexes(channel_ids: np.ndarray, log_ns: np.ndarray,
                     offsets: np.ndarray) -> list[bytes]:
    """The ``MessageIndex`` record of each channel of a chunk (``offsets`` of the records
    in the chunk's uncompressed data)."""
    records = []
    n = log_ns.shape[0]
    pairs = np.empty((n, 2), dtype="<u8")
    pairs[:, 0] = log_ns
    for c, cid in enumerate(channel_ids):
        pairs[:, 1] = offsets[:, c]
        body = pairs.tobytes()
        head = struct.pack("<BQHI", MESSAGE_INDEX_OPCODE, 2 + 4 + len(body), int(cid),
                           len(body))
        records.append(head + body)
    return records


def write_json_mcap(fh: IO[bytes], topics: Sequence[Topic], columns: Sequence[np.ndarray],
                    t_s: np.ndarray, log_ns: np.ndarray, *, rows_per_chunk: int = 500,
                    library: str = "wmds", compress_level: int = 1) -> None:
    """Write an MCAP file of JSON messages, one per sample and topic, to ``fh``.

    Parameters
    ----------
    fh : binary file
        Open for writing at position 0.
    topics : sequence of Topic
        The channels (ids 1, 2, ... in this order; schema ``i`` for channel ``i``).
    columns : sequence of ndarray
        The field columns of every topic, in topic and field order (``t`` not included),
        each of length ``n``.
    t_s : ndarray
        Sample time, s (the ``t`` of every message).
    log_ns : ndarray of int64
        Log and publish time of each sample, ns (strictly increasing).
    rows_per_chunk : int
        Samples per chunk.
    compress_level : int
        zstd level of the chunks (its parameters, with the window and hash table of
        :data:`ZSTD_WINDOW_LOG` and :data:`ZSTD_HASH_LOG`).
    """
    import zstandard
    from mcap.data_stream import RecordBuilder
    from mcap.opcode import Opcode
    from mcap.records import (
        Channel,
        Chunk,
        ChunkIndex,
        DataEnd,
        Footer,
        Header,
        Schema,
        Statistics,
        SummaryOffset,
    )
    from mcap.well_known import SchemaEncoding

    layout = _Layout(topics)
    n = int(t_s.shape[0])
    n_topics = len(topics)
    channel_ids = np.arange(1, n_topics + 1, dtype=np.int64)
    schemas = [Schema(id=i + 1, name=tp.schema_name, encoding=SchemaEncoding.JSONSchema,
                      data=tp.schema) for i, tp in enumerate(topics)]
    channels = [Channel(id=i + 1, topic=tp.topic, message_encoding="json", schema_id=i + 1,
                        metadata={}) for i, tp in enumerate(topics)]
    rb = RecordBuilder()
    fh.write(b"\x89MCAP0\r\n")
    Header(profile="", library=library).write(rb)
    fh.write(rb.end())
    offset = fh.tell()
    first = RecordBuilder()  # schemas and channels open the first chunk, as Writer does
    for s, ch in zip(schemas, channels, strict=True):
        s.write(first)
        ch.write(first)
    prefix = first.end()

    # per chunk: fill a buffer (kernels), compress in a thread while the next is built
    cols64 = [np.asarray(c) for c in columns]  # cast chunk by chunk (no float64 copy)
    t64 = np.asarray(t_s, dtype=np.float64)
    log64 = np.asarray(log_ns, dtype=np.int64)
    rows = max(1, int(rows_per_chunk))
    vals = np.empty((rows, layout.columns))
    dig = np.empty((rows, layout.columns), dtype=np.int64)
    exp = np.empty((rows, layout.columns), dtype=np.int64)
    flg = np.empty((rows, layout.columns), dtype=np.uint8)
    tmp = np.empty(DIGITS, dtype=np.uint8)
    offsets = np.empty((rows, n_topics), dtype=np.int64)
    # zstd's level parameters with a 128 KB window and a 4096-entry hash table: a chunk's
    # JSON repeats itself within a few records, and a table that stays in the L2 cache
    # compresses faster (horizontal8 60 s: 0.29-0.40 instead of 0.39-0.46 s CPU) and a
    # little smaller (20.7 instead of 21.6 MB of chunks)
    compressor = zstandard.ZstdCompressor(
        compression_params=zstandard.ZstdCompressionParameters.from_level(
            compress_level, window_log=ZSTD_WINDOW_LOG, hash_log=ZSTD_HASH_LOG))
    chunk_indexes: list[ChunkIndex] = []
    n_chunks = 0

    def build(k0: int, k1: int) -> tuple[memoryview, list[bytes], tuple[int, int]]:
        m = k1 - k0
        t_col = t64[k0:k1]
        c = 0
        for tc in range(n_topics):
            vals[:m, layout.topic_col[tc]] = t_col
            for j in range(layout.topic_col[tc] + 1, layout.topic_col[tc + 1]):
                vals[:m, j] = cols64[c][k0:k1]
                c += 1
        v, d, e, f = vals[:m], dig[:m], exp[:m], flg[:m]
        if decimal_digits(v.reshape(-1), POW10, d.reshape(-1), e.reshape(-1),
                          f.reshape(-1)) > 0:
            redo_exactly(v.reshape(-1), d.reshape(-1), e.reshape(-1), f.reshape(-1))
        base = len(prefix) if k0 == 0 else 0
        buf = np.empty(base + m * layout.max_bytes_per_sample, dtype=np.uint8)
        if base:
            buf[:base] = np.frombuffer(prefix, dtype=np.uint8)
        end = emit_records(v, d, e, f, layout.text, layout.text_start, layout.text_len,
                           layout.topic_col, channel_ids, log64[k0:k1], k0, buf, base,
                           offsets, tmp)
        index = _message_indexes(channel_ids, log64[k0:k1], offsets[:m])
        return buf[:end].data, index, (k0, k1)  # no copy: a new buffer per chunk

    def compress(data: memoryview) -> tuple[bytes, int]:
        # the CRC too, in this thread: zlib releases the GIL on large buffers, so the next
        # chunk's kernels run meanwhile (27 MB: 0.06-0.18 s of the writer's thread)
        return compressor.compress(data), zlib.crc32(data)

    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = None
        bounds = [(k0, min(n, k0 + rows)) for k0 in range(0, n, rows)]
        for i in range(len(bounds) + 1):
            nxt = None
            if i < len(bounds):
                data, index, (k0, k1) = build(*bounds[i])
                nxt = (data, pool.submit(compress, data), index, k0, k1)
            if pending is not None:
                data_p, fut, index_p, k0p, k1p = pending
                packed, crc = fut.result()
                chunk = Chunk(compression="zstd", data=packed,
                              message_start_time=int(log64[k0p]),
                              message_end_time=int(log64[k1p - 1]),
                              uncompressed_crc=crc,
                              uncompressed_size=len(data_p))
                chunk.write(rb)
                chunk_bytes = rb.end()
                chunk_start = offset
                fh.write(chunk_bytes)
                offset += len(chunk_bytes)
                index_offsets = {}
                for cid, rec in zip(channel_ids, index_p, strict=True):
                    index_offsets[int(cid)] = offset
                    fh.write(rec)
                    offset += len(rec)
                chunk_indexes.append(ChunkIndex(
                    message_start_time=chunk.message_start_time,
                    message_end_time=chunk.message_end_time,
                    chunk_start_offset=chunk_start, chunk_length=len(chunk_bytes),
                    message_index_offsets=index_offsets,
                    message_index_length=sum(len(r) for r in index_p),
                    compression="zstd", compressed_size=len(packed),
                    uncompressed_size=len(data_p)))
                n_chunks += 1
            pending = nxt

    DataEnd(0).write(rb)
    data_end = rb.end()
    fh.write(data_end)
    offset += len(data_end)

    summary_start = offset
    sb = RecordBuilder()
    groups: list[SummaryOffset] = []

    def group(opcode: Opcode, records: Sequence[object]) -> None:
        g0 = sb.count
        for r in records:
            r.write(sb)  # type: ignore[attr-defined]
        groups.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + g0,
                                    group_length=sb.count - g0))

    stats = Statistics(
        message_count=n * n_topics, schema_count=n_topics, channel_count=n_topics,
        attachment_count=0, metadata_count=0, chunk_count=n_chunks,
        message_start_time=int(log64[0]) if n else 0,
        message_end_time=int(log64[-1]) if n else 0,
        channel_message_counts=dict.fromkeys(range(1, n_topics + 1), n) if n else {})
    group(Opcode.SCHEMA, schemas)
    group(Opcode.CHANNEL, channels)
    group(Opcode.STATISTICS, [stats])
    group(Opcode.CHUNK_INDEX, chunk_indexes)
    group(Opcode.ATTACHMENT_INDEX, [])
    group(Opcode.METADATA_INDEX, [])
    summary_offset_start = summary_start + sb.count
    for g in groups:
        g.write(sb)
    summary = sb.end()
    crc = zlib.crc32(summary)
    crc = zlib.crc32(struct.pack("<BQQQ", Opcode.FOOTER, 8 + 8 + 4, summary_start,
                                 summary_offset_start), crc)
    fh.write(summary)
    Footer(summary_start=summary_start, summary_offset_start=summary_offset_start,
           summary_crc=crc).write(rb)
    fh.write(rb.end())
    fh.write(b"\x89MCAP0\r\n")
