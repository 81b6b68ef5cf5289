"""Reading a whole MCAP file fast, every CRC checked.

The ``mcap`` package's ``StreamReader`` parses each record field by field
through Python calls (and each message index entry, 16 bytes, the same way),
about 6 µs a message; a loop of one ``struct`` call per message record still
took a tenth of a gaze replay. Here the native core (``_native.mcap_scan``,
native/src/mcap.rs) walks the data section in one pass: chunk records, their
CRCs (uncompressed bytes) and the data section's, and every message record,
handing back the messages of the recording's channels already in (log time,
sequence) order. Chunks are unpacked by the same ``zstandard``/``lz4`` packages
the ``mcap`` package uses (no C library is built into the native core); the
rarer records (header, channels, metadata) are parsed by the package's record
classes. Message indexes are skipped: the data-section CRC covers them, and a
whole-file read does not need them. The summary section's CRC is checked by
the caller (``recording._check_summary``).
"""

from __future__ import annotations

import dataclasses
import io
from collections.abc import Callable
from typing import TypeVar

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Header, Metadata

from .._native import McapScanError, mcap_scan

_T = TypeVar("_T")

MAGIC = b"\x89MCAP0\r\n"

#: What is wrong with the file (the caller adds its name); a ``ValueError``.
ScanError = McapScanError


@dataclasses.dataclass(slots=True)
class Scan:
    """What a whole-file read found: ``entries`` as (topic, log time, sequence, payload) of
    the channels of the encoding asked for, in (log time, sequence) order."""

    profile: str | None = None
    channels: list[Channel] = dataclasses.field(default_factory=list)
    metadata: list[Metadata] = dataclasses.field(default_factory=list)
    entries: list[tuple[str, int, int, bytes]] = dataclasses.field(default_factory=list)


def scan(data: bytes, encoding: str) -> Scan:
    """Every record of the data section of ``data`` (a whole MCAP file), CRCs checked; the
    messages on channels of other encodings (a recording's JSON copies) are left out, and
    a message on a channel no record defines is a ``ScanError``."""
    records, entries = mcap_scan(data, _decompress, encoding)
    out = Scan(entries=entries)
    for opcode, body in records:
        if opcode == Opcode.HEADER:
            out.profile = _parse(Header.read, body).profile
        elif opcode == Opcode.CHANNEL:
            out.channels.append(_parse(Channel.read, body))
        elif opcode == Opcode.METADATA:
            out.metadata.append(_parse(Metadata.read, body))
    return out


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    """A chunk's records, unpacked as the ``mcap`` package unpacks them."""
    if compression == "zstd":
        import zstandard

        return zstandard.decompress(data, size)
    if compression == "lz4":  # not written here; the mcap package reads it if lz4 is installed
        try:
            import lz4.frame  # type: ignore[import-untyped]
        except ImportError:
            raise ScanError("an lz4 chunk, and the lz4 package is not installed") from None
        out: bytes = lz4.frame.decompress(data)
        return out
    raise ScanError(f"a chunk compressed as {compression!r}, which this reader cannot unpack")


def _parse(read: Callable[[ReadDataStream], _T], body: bytes) -> _T:
    return read(ReadDataStream(io.BytesIO(body)))
