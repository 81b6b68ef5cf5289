"""Writing an MCAP file fast: the hot part (message records, chunks, message indexes) here.

The ``mcap`` package's ``Writer`` builds each message as a record object, writes
its fields one ``struct`` call at a time through a ``BytesIO``, and writes each
chunk's message indexes entry by entry: ~5 µs a message, half of what recording
a live gaze swarm costs. Here a message is one ``struct`` call appended to the
chunk's ``bytearray`` with its payload, its index entry two list appends, and a
chunk's message indexes one ``struct`` call per channel. The rarer records
(header, channels, metadata, chunk, statistics, indexes, summary offsets,
footer) are still written by the package's record classes, and the file's
layout follows the package's ``Writer.finish`` record for record: with the same
calls and compression level the two write the same bytes (a test holds them to
that).

What a file holds: a chunked data section (zstd, every chunk's uncompressed CRC),
the data section's CRC, and a summary section with the channels, statistics,
chunk indexes, metadata indexes, summary offsets and its own CRC.
"""

from __future__ import annotations

import struct
import zlib
from typing import IO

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
    Metadata,
    MetadataIndex,
    Statistics,
    SummaryOffset,
)

from ._mcap_scan import MAGIC

# opcode, record length, channel id, sequence, log time, publish time (31 bytes)
_MESSAGE = struct.Struct("<BQHIQQ")
_MESSAGE_FIXED = _MESSAGE.size - 9  # the record's length counts what follows the opcode+length
_FOOTER_HEAD = struct.Struct("<BQQQ")  # opcode, length, summary start, summary offset start


class ChunkedWriter:
    """An MCAP writer: chunked, zstd (``level``; ``None`` for no compression), CRCs on.

    ``add_message`` is the hot path; call ``start`` first and ``finish`` last (it
    does not close ``stream``). Chunks close once their uncompressed size passes
    ``chunk_size``, as the package's writer does.
    """

    def __init__(self, stream: IO[bytes], chunk_size: int = 1024 * 1024,
                 level: int | None = 3) -> None:
        self._stream = stream
        self._chunk_size = chunk_size
        self._compress = (zstandard.ZstdCompressor(level=level).compress
                          if level is not None else None)
        self._offset = 0  # bytes written to the stream
        self._crc = 0  # of the data section so far
        self._chunk = bytearray()
        # channel id -> [log time, offset in the chunk, log time, offset, ...]
        self._index: dict[int, list[int]] = {}
        self._channels: dict[int, Channel] = {}
        self._counts: dict[int, int] = {}
        self._message_count = 0
        self._start_time = self._end_time = 0
        self._chunk_indexes: list[ChunkIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []

    # --- the data section ----------------------------------------------------
    def start(self, profile: str, library: str) -> None:
        self._write(MAGIC)
        self._write(_record(Header(profile, library)))

    def register_channel(self, topic: str, message_encoding: str, schema_id: int = 0,
                         metadata: dict[str, str] | None = None) -> int:
        """A new channel's id (1, 2, ...); its record goes into the chunk in progress, so
        every chunk a reader opens first holds the channels its messages use."""
        channel_id = len(self._channels) + 1
        channel = Channel(id=channel_id, topic=topic, message_encoding=message_encoding,
                          schema_id=schema_id, metadata=dict(metadata or {}))
        self._channels[channel_id] = channel
        self._chunk += _record(channel)
        if len(self._chunk) > self._chunk_size:
            self._end_chunk()
        return channel_id

    def add_message(self, channel_id: int, log_time: int, data: bytes, publish_time: int,
                    sequence: int = 0) -> None:
        chunk = self._chunk
        index = self._index.get(channel_id)
        if index is None:
            if channel_id not in self._channels:
                raise ValueError(f"message on unregistered channel {channel_id}")
            index = self._index[channel_id] = []
        index += (log_time, len(chunk))
        chunk += _MESSAGE.pack(Opcode.MESSAGE, _MESSAGE_FIXED + len(data), channel_id,
                               sequence, log_time, publish_time)
        chunk += data
        if len(chunk) > self._chunk_size:
            self._end_chunk()

    def add_metadata(self, name: str, data: dict[str, str]) -> None:
        """A metadata record, written at once between chunks (the chunk in progress stays
        open, as with the package's writer)."""
        record = _record(Metadata(name=name, metadata=data))
        self._metadata_indexes.append(
            MetadataIndex(offset=self._offset, length=len(record), name=name))
        self._write(record)

    def _end_chunk(self) -> None:
        """The chunk in progress, compressed, then its message indexes (one per channel)."""
        if not self._index:
            return
        raw = bytes(self._chunk)
        index = self._index
        times = [min(entries[0::2]) for entries in index.values()]
        ends = [max(entries[0::2]) for entries in index.values()]
        start, end = min(times), max(ends)
        counts = self._counts
        for channel_id, entries in index.items():
            counts[channel_id] = counts.get(channel_id, 0) + len(entries) // 2
        n = sum(len(entries) for entries in index.values()) // 2
        self._start_time = start if self._message_count == 0 else min(start, self._start_time)
        self._end_time = max(end, self._end_time)
        self._message_count += n
        data = raw if self._compress is None else self._compress(raw)
        chunk = _record(Chunk(compression="" if self._compress is None else "zstd", data=data,
                              message_start_time=start, message_end_time=end,
                              uncompressed_crc=zlib.crc32(raw), uncompressed_size=len(raw)))
        chunk_offset = self._offset
        self._write(chunk)
        offsets: dict[int, int] = {}
        indexes = []
        at = self._offset
        for channel_id, entries in index.items():
            offsets[channel_id] = at
            record = struct.pack(f"<BQHI{len(entries)}Q", Opcode.MESSAGE_INDEX,
                                 6 + 8 * len(entries), channel_id, 8 * len(entries), *entries)
            indexes.append(record)
            at += len(record)
        self._write(b"".join(indexes))
        self._chunk_indexes.append(ChunkIndex(
            message_start_time=start, message_end_time=end, chunk_start_offset=chunk_offset,
            chunk_length=len(chunk), message_index_offsets=offsets,
            message_index_length=at - chunk_offset - len(chunk),
            compression="" if self._compress is None else "zstd",
            compressed_size=len(data), uncompressed_size=len(raw)))
        self._chunk = bytearray()
        self._index = {}

    def _write(self, data: bytes) -> None:
        self._stream.write(data)
        self._crc = zlib.crc32(data, self._crc)
        self._offset += len(data)

    # --- the summary section -------------------------------------------------
    def finish(self) -> None:
        """The last chunk, the data section's end and CRC, the summary and the footer."""
        if not self._index:
            self._chunk = bytearray()  # channels only: nothing a reader needs in a chunk
        self._end_chunk()
        self._write(_record(DataEnd(self._crc)))
        summary_start = self._offset
        summary = RecordBuilder()
        offsets: list[SummaryOffset] = []

        def group(opcode: Opcode, records: list[Channel] | list[ChunkIndex]
                  | list[MetadataIndex] | list[Statistics]) -> None:
            begin = summary.count
            for record in records:
                record.write(summary)
            offsets.append(SummaryOffset(group_opcode=opcode, group_start=summary_start + begin,
                                         group_length=summary.count - begin))

        group(Opcode.SCHEMA, [])
        group(Opcode.CHANNEL, list(self._channels.values()))
        group(Opcode.STATISTICS, [self._statistics()])
        group(Opcode.CHUNK_INDEX, self._chunk_indexes)
        group(Opcode.ATTACHMENT_INDEX, [])
        group(Opcode.METADATA_INDEX, self._metadata_indexes)
        offset_start = summary_start + summary.count
        for offset in offsets:
            offset.write(summary)
        data: bytes = summary.end()  # type: ignore[no-untyped-call]
        head = _FOOTER_HEAD.pack(Opcode.FOOTER, 20, summary_start, offset_start)
        crc = zlib.crc32(head, zlib.crc32(data))
        self._stream.write(data)
        self._stream.write(_record(Footer(summary_start=summary_start,
                                          summary_offset_start=offset_start, summary_crc=crc)))
        self._stream.write(MAGIC)

    def _statistics(self) -> Statistics:
        return Statistics(
            attachment_count=0, channel_count=len(self._channels),
            channel_message_counts=dict(self._counts), chunk_count=len(self._chunk_indexes),
            message_count=self._message_count, message_start_time=self._start_time,
            message_end_time=self._end_time, metadata_count=len(self._metadata_indexes),
            schema_count=0)


def _record(record: Header | Channel | Metadata | Chunk | DataEnd | Footer) -> bytes:
    builder = RecordBuilder()
    record.write(builder)
    data: bytes = builder.end()  # type: ignore[no-untyped-call]
    return data
