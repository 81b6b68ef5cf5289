"""The fast whole-file MCAP read against the mcap package's own reader."""

from __future__ import annotations

import io
import struct

import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from eica_async.record._mcap_scan import ScanError, scan


def _file(use_chunking: bool, compression: CompressionType, chunk_size: int = 200) -> bytes:
    out = io.BytesIO()
    w = Writer(out, chunk_size=chunk_size, compression=compression, use_chunking=use_chunking,
               enable_data_crcs=True)
    w.start(profile="eica", library="test")
    a = w.register_channel("eica/r/sensor/a", "msgpack", 0)
    b = w.register_channel("eica/r/action/b", "json", 0)
    w.add_metadata("eica", {"k": "v"})
    for i in range(60):  # several chunks of 200 bytes; an empty payload among them
        payload = b"" if i == 7 else bytes([i]) * (i % 13)
        # times out of file order, ties broken by the sequence: the scan sorts them
        t = 1000 * (i % 7)
        w.add_message(a if i % 3 else b, t, payload, t, sequence=60 - i)
    w.finish()
    return out.getvalue()


def _library(data: bytes, encoding: str) -> list[tuple[str, int, int, bytes]]:
    """The package's messages on channels of ``encoding``, in (log time, sequence) order."""
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    found = [(c.topic, m.log_time, m.sequence, m.data)
             for _, c, m in reader.iter_messages(log_time_order=False)
             if c.message_encoding == encoding]
    return sorted(found, key=lambda row: (row[1], row[2]))


@pytest.mark.parametrize(("chunking", "compression"), [
    (True, CompressionType.ZSTD), (True, CompressionType.LZ4), (True, CompressionType.NONE),
    (False, CompressionType.NONE)])
def test_scan_reads_what_the_mcap_reader_reads(chunking: bool,
                                               compression: CompressionType) -> None:
    data = _file(chunking, compression)
    for encoding in ("msgpack", "json"):
        assert scan(data, encoding).entries == _library(data, encoding)
    found = scan(data, "msgpack")
    assert len(found.entries) == 40
    assert found.profile == "eica"
    assert {(c.topic, c.message_encoding) for c in found.channels} == {
        ("eica/r/sensor/a", "msgpack"), ("eica/r/action/b", "json")}
    assert [(m.name, m.metadata) for m in found.metadata] == [("eica", {"k": "v"})]


def test_a_flipped_byte_anywhere_in_the_data_section_is_refused() -> None:
    data = _file(True, CompressionType.NONE)
    assert scan(data, "msgpack").entries  # intact
    for at in range(8, len(data) // 2, 37):
        bad = bytearray(data)
        bad[at] ^= 0x01
        # the CRCs' ScanError or CRCValidationError, or a record that no longer parses
        with pytest.raises((ValueError, struct.error, McapError)):
            scan(bytes(bad), "msgpack")


@pytest.mark.parametrize("cut", [3, 100, 400])
def test_truncated_data_is_a_scan_error(cut: int) -> None:
    data = _file(True, CompressionType.ZSTD)
    with pytest.raises(ScanError):
        scan(data[:cut], "msgpack")


def test_a_message_on_a_channel_no_record_defines_is_refused() -> None:
    out = io.BytesIO()
    w = Writer(out, use_chunking=False, enable_data_crcs=True)
    w.start(profile="eica", library="test")
    w.add_message(5, 0, b"x", 0)  # channel 5 is never registered
    w.finish()
    with pytest.raises(ScanError, match="message on unknown channel 5"):
        scan(out.getvalue(), "msgpack")
