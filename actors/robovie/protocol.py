"""Dynamixel Protocol 2.0 packets: encoding, decoding, byte stuffing and a resynchronising parser.

Packet layout (ROBOTIS e-manual, "Protocol 2.0")::

    FF FF FD 00 | ID | LEN_L LEN_H | INST | PARAM… | CRC_L CRC_H
                                   └── LEN bytes (stuffed INST+PARAM, then CRC) ──┘

A status packet has INST = 0x55 followed by an ERROR byte (bit 7 = hardware alert,
bits 0–6 an error number). Byte stuffing: inside INST+PARAM every ``FF FF FD`` is
sent as ``FF FF FD FD``; LEN counts the stuffed bytes and the CRC covers the stuffed
packet. The CRC is CRC-16/UMTS (polynomial 0x8005, init 0, no reflection), low byte
first. Known answer (e-manual): ping of ID 1 is ``FF FF FD 00 01 03 00 01 19 4E``.

The work is done by the native core (``native/src/dynamixel/protocol.rs``); this module
gives it Python's types and the project's errors::

    EicaError
    └── ProtocolError       a packet that is not a valid Protocol 2.0 packet
        ├── CrcError            the CRC does not match
        └── FramingError        bad header/length/stuffing, or a truncated packet

(the streaming parser never raises them: it returns them as values).
"""

from __future__ import annotations

import enum
import struct
from collections.abc import Iterable, Sequence
from typing import NamedTuple

from eica_async import EicaError
from eica_async import native as _native

HEADER = b"\xff\xff\xfd\x00"
BROADCAST_ID = 0xFE
MAX_ID = 0xFC
MAX_LENGTH = 1024  # the SDK's RXPACKET_MAX_LEN: longer LEN fields are framing errors
STATUS = 0x55
ALERT_BIT = 0x80
_ADDR_LEN = struct.Struct("<HH")


class Instruction(enum.IntEnum):
    PING = 0x01
    READ = 0x02
    WRITE = 0x03
    REG_WRITE = 0x04
    ACTION = 0x05
    FACTORY_RESET = 0x06
    REBOOT = 0x08
    CLEAR = 0x10
    CONTROL_TABLE_BACKUP = 0x20
    STATUS = 0x55
    SYNC_READ = 0x82
    SYNC_WRITE = 0x83
    FAST_SYNC_READ = 0x8A
    BULK_READ = 0x92
    BULK_WRITE = 0x93
    FAST_BULK_READ = 0x9A


class StatusError(enum.IntEnum):
    """The error number in bits 0–6 of a status packet's ERROR byte."""

    NONE = 0
    RESULT_FAIL = 1
    INSTRUCTION = 2
    CRC = 3
    DATA_RANGE = 4
    DATA_LENGTH = 5
    DATA_LIMIT = 6
    ACCESS = 7


class ProtocolError(EicaError):
    def __init__(self, message: str, servo_id: int | None = None) -> None:
        self.servo_id = servo_id  # as claimed by the (possibly corrupt) packet
        super().__init__(message)


class CrcError(ProtocolError):
    pass


class FramingError(ProtocolError):
    pass


class Packet(NamedTuple):
    """A decoded packet (stuffing removed). ``error`` is the status ERROR byte, 0 otherwise."""

    servo_id: int
    instruction: int
    params: bytes = b""
    error: int = 0

    @property
    def is_status(self) -> bool:
        return self.instruction == STATUS

    @property
    def alert(self) -> bool:
        return bool(self.error & ALERT_BIT)

    @property
    def error_number(self) -> int:
        return self.error & 0x7F


_ERRORS: dict[str, type[ProtocolError]] = {
    "crc": CrcError, "framing": FramingError, "invalid": ProtocolError}


def _error(kind: str, message: str, servo_id: int | None) -> ProtocolError:
    return _ERRORS[kind](message, servo_id)


def _raised(e: _native.PacketError) -> ProtocolError:
    kind, message, servo_id = e.args
    return _error(kind, message, servo_id)


def crc16(data: bytes | bytearray | memoryview) -> int:
    return _native.crc16(data)


def stuff(region: bytes) -> bytes:
    return _native.stuff(region)


def unstuff(region: bytes) -> bytes:
    """Inverse of ``stuff``; a lone FF FF FD (never produced by ``stuff``) is a framing error."""
    try:
        return _native.unstuff(region)
    except _native.PacketError as e:
        raise _raised(e) from None


def encode(servo_id: int, instruction: int, params: bytes = b"") -> bytes:
    """An instruction packet."""
    try:
        return _native.encode_packet(servo_id, instruction, params)
    except _native.PacketError as e:
        raise _raised(e) from None


def encode_status(servo_id: int, error: int, params: bytes = b"") -> bytes:
    """A status packet from ``servo_id``."""
    try:
        return _native.encode_status_packet(servo_id, error, params)
    except _native.PacketError as e:
        raise _raised(e) from None


def ping(servo_id: int) -> bytes:
    return encode(servo_id, Instruction.PING)


def read(servo_id: int, address: int, length: int) -> bytes:
    return encode(servo_id, Instruction.READ, _ADDR_LEN.pack(address, length))


def write(servo_id: int, address: int, data: bytes) -> bytes:
    return encode(servo_id, Instruction.WRITE, address.to_bytes(2, "little") + data)


def reboot(servo_id: int) -> bytes:
    return encode(servo_id, Instruction.REBOOT)


def sync_read(address: int, length: int, ids: Iterable[int]) -> bytes:
    return encode(BROADCAST_ID, Instruction.SYNC_READ, _ADDR_LEN.pack(address, length) + bytes(ids))


def sync_write(address: int, length: int, items: Sequence[tuple[int, bytes]]) -> bytes:
    """``items``: (servo id, ``length`` bytes of data) per servo."""
    parts = [_ADDR_LEN.pack(address, length)]
    for sid, data in items:
        if len(data) != length:
            raise ProtocolError(f"sync write data for id {sid} is {len(data)} bytes, not {length}")
        parts.append(bytes((sid,)) + data)
    return encode(BROADCAST_ID, Instruction.SYNC_WRITE, b"".join(parts))


def decode(packet: bytes) -> Packet:
    """Decode exactly one whole packet; raises ``CrcError`` / ``FramingError``."""
    try:
        return Packet(*_native.decode_packet(packet))
    except _native.PacketError as e:
        raise _raised(e) from None


def _item(t: tuple[int, int, bytes, int] | tuple[str, str, int | None]) -> Packet | ProtocolError:
    if len(t) == 4:
        return Packet(*t)
    return _error(*t)


class StreamParser:
    """Turns a byte stream into packets, resynchronising after garbage and bad packets.

    ``feed`` returns, in stream order, decoded ``Packet``s and ``ProtocolError``s
    (as values). After a bad packet it resumes the search one byte past that
    packet's header, so a corrupted length field cannot swallow good packets.
    """

    def __init__(self) -> None:
        self._core = _native.PacketParser()

    @property
    def pending(self) -> int:
        """Bytes buffered: the start of a packet not yet complete."""
        return self._core.pending

    @property
    def garbage_bytes(self) -> int:
        """Bytes skipped while looking for a header."""
        return self._core.counts()[0]

    @property
    def crc_errors(self) -> int:
        return self._core.counts()[1]

    @property
    def framing_errors(self) -> int:
        return self._core.counts()[2]

    def feed(self, data: bytes) -> list[Packet | ProtocolError]:
        return [_item(t) for t in self._core.feed(data)]

    def flush(self) -> list[Packet | ProtocolError]:
        """End of a read window: an unfinished packet is reported truncated, and the bytes
        after its header are searched again (they may hold whole packets)."""
        return [_item(t) for t in self._core.flush()]
