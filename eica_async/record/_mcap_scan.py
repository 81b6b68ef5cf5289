"""Reading a whole MCAP file fast, every CRC checked.

The ``mcap`` package's ``StreamReader`` parses each record field by field
through Python calls (and each message index entry, 16 bytes, the same way),
about 6 µs a message: a fifth of a gaze replay's time went there. Here the
file is read in one piece, the data section's CRC computed in one ``zlib`` call,
chunks decompressed and checked by the package's own ``get_chunk_data_stream``,
and message records (the bulk) unpacked with one ``struct`` call each; the rarer
records (header, channels, metadata, chunks) are still parsed by the package's
record classes. Message indexes are skipped: the data-section CRC covers them,
and a whole-file read does not need them. The summary section's CRC is checked
by the caller (``recording._check_summary``).
"""

from __future__ import annotations

import dataclasses
import io
import struct
import zlib
from collections.abc import Callable
from typing import TypeVar

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, DataEnd, Header, Metadata
from mcap.stream_reader import get_chunk_data_stream

_T = TypeVar("_T")

MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")  # opcode, body length
_MESSAGE = struct.Struct("<HIQQ")  # channel id, sequence, log time, publish time


class ScanError(ValueError):
    """What is wrong with the file (the caller adds its name)."""


@dataclasses.dataclass(slots=True)
class Scan:
    """What a whole-file read found: ``messages`` as (channel id, log time, sequence, data)
    in file order."""

    profile: str | None = None
    channels: list[Channel] = dataclasses.field(default_factory=list)
    metadata: list[Metadata] = dataclasses.field(default_factory=list)
    messages: list[tuple[int, int, int, bytes]] = dataclasses.field(default_factory=list)


def scan(data: bytes) -> Scan:
    """Every record of the data section of ``data`` (a whole MCAP file), CRCs checked."""
    if data[:len(MAGIC)] != MAGIC:
        raise ScanError("no MCAP magic at the start of the file")
    out = Scan()
    pos = len(MAGIC)
    while True:
        opcode, body, end = _record_at(data, pos)
        if opcode == Opcode.DATA_END:
            crc = _parse(DataEnd.read, data, body, end).data_section_crc
            if crc and zlib.crc32(memoryview(data)[:pos]) != crc:
                raise ScanError("the data section fails its CRC")
            return out
        if opcode == Opcode.CHUNK:
            _chunk(_parse(Chunk.read, data, body, end), out)
        elif opcode == Opcode.HEADER:
            out.profile = _parse(Header.read, data, body, end).profile
        else:
            _plain(opcode, data, body, end, out)
        pos = end


def _chunk(chunk: Chunk, out: Scan) -> None:
    stream, size = get_chunk_data_stream(chunk, validate_crc=True)
    data = stream.read(size)
    # Messages are nearly every record: their case is inlined (a call each costs a tenth).
    messages, record, message = out.messages, _RECORD.unpack_from, _MESSAGE.unpack_from
    pos, header, fixed = 0, _RECORD.size, _RECORD.size + _MESSAGE.size
    while pos < size:
        opcode, length = record(data, pos) if pos + header <= size else (None, 0)
        end = pos + header + length
        if opcode == Opcode.MESSAGE and length >= _MESSAGE.size and end <= size:
            channel, sequence, log_time, _ = message(data, pos + header)
            messages.append((channel, log_time, sequence, data[pos + fixed:end]))
        else:
            opcode, body, end = _record_at(data, pos)
            _plain(opcode, data, body, end, out)
        pos = end


def _plain(opcode: int, data: bytes, body: int, end: int, out: Scan) -> None:
    """A record that may stand inside a chunk or outside one."""
    if opcode == Opcode.MESSAGE:
        if end - body < _MESSAGE.size:
            raise ScanError(f"a message record of {end - body} bytes")
        channel, sequence, log_time, _ = _MESSAGE.unpack_from(data, body)
        out.messages.append((channel, log_time, sequence, data[body + _MESSAGE.size:end]))
    elif opcode == Opcode.CHANNEL:
        out.channels.append(_parse(Channel.read, data, body, end))
    elif opcode == Opcode.METADATA:
        out.metadata.append(_parse(Metadata.read, data, body, end))


def _record_at(data: bytes, pos: int) -> tuple[int, int, int]:
    """(opcode, start of the body, end of the record) of the record at ``pos``."""
    body = pos + _RECORD.size
    if body > len(data):
        raise ScanError(f"the file ends inside a record header at byte {pos}")
    opcode, length = _RECORD.unpack_from(data, pos)
    end = body + length
    if end > len(data):
        raise ScanError(f"a record at byte {pos} runs past the end of the file "
                        f"({length} bytes)")
    return opcode, body, end


def _parse(read: Callable[[ReadDataStream], _T], data: bytes, body: int, end: int) -> _T:
    return read(ReadDataStream(io.BytesIO(data[body:end])))
