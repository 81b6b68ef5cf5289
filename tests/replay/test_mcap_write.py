"""Our MCAP writer against the mcap package: the same bytes, and files its reader reads whole."""

from __future__ import annotations

import io
import json
import random
import struct
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Channel, Chunk, ChunkIndex, MessageIndex, Metadata, Statistics
from mcap.stream_reader import StreamReader, get_chunk_data_stream
from mcap.writer import CompressionType, Writer

from eica_async import Codec, ComponentRegistry, MessageRegistry, load_config, make_node, run
from eica_async.record import Recorder, read_entries
from eica_async.record._mcap_write import ChunkedWriter
from eica_async.record._recording import Collector

from .golden import ROOT

REGISTRY = ComponentRegistry.with_plugins()
Write = Callable[[Any], None]


def _session(messages: int, seed: int = 1) -> Write:
    """A sequence of writer calls (either writer): channels appearing as it goes, times
    not always increasing, empty and larger payloads, metadata between messages, and a
    channel registered at the end with no message."""
    def write(w: Any) -> None:
        rnd = random.Random(seed)
        w.start(profile="eica", library="test")
        w.add_metadata("eica", {"config": "x", "seed": "3"})
        channels: list[int] = []
        for i in range(messages):
            if i % 97 == 0:
                channels.append(w.register_channel(f"eica/r/sensor/{len(channels)}",
                                                   "msgpack", 0))
            payload = bytes(rnd.randrange(256) for _ in range(rnd.choice((0, 5, 40, 300))))
            t = 1_000 + 7 * i - (i % 3)
            w.add_message(rnd.choice(channels), t, payload, t, sequence=i)
            if i == messages // 2:
                w.add_metadata("mid", {"k": "v"})
        w.register_channel("json/eica/r/late", "json", 0)
        w.add_metadata("eica.end", {"duration_s": "1.0"})
        w.finish()
    return write


def _both(write: Write, chunk_size: int) -> tuple[bytes, bytes]:
    theirs, ours = io.BytesIO(), io.BytesIO()
    write(Writer(theirs, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                 enable_data_crcs=True))
    write(ChunkedWriter(ours, chunk_size=chunk_size, level=3))
    return theirs.getvalue(), ours.getvalue()


@pytest.mark.parametrize(("messages", "chunk_size"), [
    (0, 1 << 20), (1, 1 << 20), (600, 1 << 20), (600, 4_000), (300, 1)])
def test_the_same_bytes_as_the_mcap_writer(messages: int, chunk_size: int) -> None:
    """Same calls, same zstd level: the same file, record for record (several chunks,
    one chunk per message, one message, none)."""
    theirs, ours = _both(_session(messages), chunk_size)
    assert ours == theirs


def _records(data: bytes) -> list[Any]:
    """Every record in file order, chunks as chunks, every CRC checked."""
    return list(StreamReader(io.BytesIO(data), emit_chunks=True, validate_crcs=True).records)


@pytest.mark.parametrize("level", [1, 3, None])
def test_the_mcap_reader_reads_it_whole_with_its_indexes(level: int | None) -> None:
    out = io.BytesIO()
    _session(600)(ChunkedWriter(out, chunk_size=4_000, level=level))
    data = out.getvalue()
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    got = [(m.channel_id, m.log_time, m.sequence, m.data)
           for _, _, m in reader.iter_messages(log_time_order=False)]
    expected: list[tuple[int, int, int, bytes]] = []
    _session(600)(_Calls(expected))
    assert got == expected
    summary = reader.get_summary()
    assert summary is not None
    stats = summary.statistics
    assert stats is not None
    assert stats.message_count == 600
    assert stats.message_start_time == min(t for _, t, _, _ in expected)
    assert stats.message_end_time == max(t for _, t, _, _ in expected)
    counts: dict[int, int] = {}
    for c, _, _, _ in expected:
        counts[c] = counts.get(c, 0) + 1
    assert stats.channel_message_counts == counts
    assert stats.channel_count == len(summary.channels) == 8
    assert stats.metadata_count == 3
    chunk_indexes = summary.chunk_indexes
    assert stats.chunk_count == len(chunk_indexes) > 5
    assert {m.name for m in reader.iter_metadata()} == {"eica", "mid", "eica.end"}
    # the seeking reader goes through the chunk indexes; a time range takes only part
    lo, hi = 1_000 + 7 * 100, 1_000 + 7 * 200
    ranged = [m.sequence for _, _, m in reader.iter_messages(starting_at=lo,
                                                                ending_before=hi)]
    assert ranged == sorted(s for _, t, s, _ in expected if lo <= t < hi)
    _check_message_indexes(data, chunk_indexes, "" if level is None else "zstd")


class _Calls:
    """Takes a session's calls and keeps the messages, as (channel, log time, sequence, data)."""

    def __init__(self, out: list[tuple[int, int, int, bytes]]) -> None:
        self.out, self.n = out, 0

    def start(self, **_: str) -> None:
        pass

    def add_metadata(self, *_: object) -> None:
        pass

    def register_channel(self, *_: object) -> int:
        self.n += 1
        return self.n

    def add_message(self, channel: int, t: int, data: bytes, _: int, sequence: int) -> None:
        self.out.append((channel, t, sequence, data))

    def finish(self) -> None:
        pass


def _check_message_indexes(data: bytes, indexes: list[ChunkIndex], compression: str) -> None:
    """Each chunk index points at its chunk and its message indexes, and each message
    index entry at a message record of that channel and log time inside the chunk."""
    for ci in indexes:
        assert ci.compression == compression
        chunk = Chunk.read(_body(data, ci.chunk_start_offset, 0x06))
        stream, size = get_chunk_data_stream(chunk, validate_crc=True)
        raw = stream.read(size)
        start = ci.chunk_start_offset + ci.chunk_length
        seen = 0
        for channel_id, offset in ci.message_index_offsets.items():
            index = MessageIndex.read(_body(data, offset, 0x07))
            assert index.channel_id == channel_id
            for log_time, at in index.records:
                opcode, _, channel, _, t = struct.unpack_from("<BQHIQ", raw, at)
                assert (opcode, channel, t) == (0x05, channel_id, log_time)
                seen += 1
            assert start <= offset < start + ci.message_index_length
        assert seen == _message_records(raw) > 0


def _body(data: bytes, offset: int, opcode: int) -> ReadDataStream:
    """The body of the record at ``offset``, which must have that opcode."""
    found, length = struct.unpack_from("<BQ", data, offset)
    assert found == opcode
    return ReadDataStream(io.BytesIO(data[offset + 9:offset + 9 + length]))


def _message_records(raw: bytes) -> int:
    n = pos = 0
    while pos < len(raw):
        opcode, length = struct.unpack_from("<BQ", raw, pos)
        n += opcode == 0x05
        pos += 9 + length
    return n


def test_an_empty_recording_is_valid_mcap(tmp_path: Path) -> None:
    """Opened and closed with nothing published: header, metadata, summary, no chunk."""
    node = make_node(load_config(ROOT / "configs" / "example.toml", REGISTRY), virtual=True,
                     registry=REGISTRY)
    path = tmp_path / "empty.mcap"
    recorder = Recorder(path, node.transport, node.clock, Codec(MessageRegistry.with_plugins()),
                        {"seed": "1"})
    recorder.close({"duration_s": "0.0"})
    data = path.read_bytes()
    records = _records(data)
    assert not any(isinstance(r, Chunk) for r in records)
    stats = next(r for r in records if isinstance(r, Statistics))
    assert (stats.message_count, stats.chunk_count, stats.metadata_count) == (0, 0, 2)
    entries, meta = read_entries(path)
    assert entries == []
    assert meta["seed"] == "1"
    assert meta["duration_s"] == "0.0"


def test_a_recording_holds_what_was_published_with_its_json_copies(tmp_path: Path) -> None:
    """A gaze run recorded (with JSON copies of the actions and the robot's states) and collected
    at once: the recording reads back as exactly the collected entries; the mcap reader
    reads it whole with CRCs; each JSON copy is its message's JSON, same time and order."""
    node = make_node(load_config(ROOT / "configs" / "gaze.toml", REGISTRY), virtual=True,
                     registry=REGISTRY)
    codec = Codec(MessageRegistry.with_plugins())
    collector = Collector(node.transport, node.clock, codec)
    path = tmp_path / "gaze.mcap"
    json_topics = ["eica/*/action/**", "eica/*/state/**"]
    recorder = Recorder(path, node.transport, node.clock, codec, {"seed": "7"},
                        json_topics=json_topics)
    recorder._writer._chunk_size = 64 * 1024  # several chunks in a few seconds
    run(node.run, 3.0)
    recorder.close({"duration_s": "3.0"})
    collector.close()
    entries, meta = read_entries(path)
    assert len(entries) > 2_000
    assert entries == sorted(collector.entries, key=lambda e: (e.t_ns, e.seq))
    assert (meta["seed"], meta["duration_s"]) == ("7", "3.0")

    records = _records(path.read_bytes())
    channels = {r.id: r for r in records if isinstance(r, Channel)}
    assert sum(isinstance(r, Chunk) for r in records) > 3
    assert [r.name for r in records if isinstance(r, Metadata)] == ["eica", "eica.end"]
    with path.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        messages = [(channels[c.id].topic, m) for _, c, m in reader.iter_messages()]
        summary = reader.get_summary()
    by_seq = {e.seq: e for e in entries}
    copies = [(topic, m) for topic, m in messages if topic.startswith("json/")]
    assert {t.split("/")[3] for t, _ in copies} == {"action", "state"}
    for topic, m in copies:
        original = by_seq[m.sequence]
        assert topic == "json/" + original.key
        assert m.log_time == original.t_ns
        decoded = codec.decode(original.data)
        assert json.loads(m.data)["_type"] == decoded.type_id
        assert json.loads(m.data)["stamp"] == decoded.stamp  # type: ignore[attr-defined]
    assert len(copies) == sum(1 for e in entries
                              if e.key.split("/")[2] in ("action", "state"))
    assert summary is not None and summary.statistics is not None
    assert summary.statistics.message_count == len(entries) + len(copies)
