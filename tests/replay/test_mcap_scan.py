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
        w.add_message(a if i % 3 else b, 1000 * i, payload, 1000 * i, sequence=i)
    w.finish()
    return out.getvalue()


def _library(data: bytes) -> list[tuple[int, int, int, bytes]]:
    reader = make_reader(io.BytesIO(data), validate_crcs=True)
    return [(m.channel_id, m.log_time, m.sequence, m.data)
            for _, _, m in reader.iter_messages(log_time_order=False)]


@pytest.mark.parametrize(("chunking", "compression"), [
    (True, CompressionType.ZSTD), (True, CompressionType.NONE), (False, CompressionType.NONE)])
def test_scan_reads_what_the_mcap_reader_reads(chunking: bool,
                                               compression: CompressionType) -> None:
    data = _file(chunking, compression)
    found = scan(data)
    assert found.messages == _library(data)
    assert found.profile == "eica"
    assert {(c.topic, c.message_encoding) for c in found.channels} == {
        ("eica/r/sensor/a", "msgpack"), ("eica/r/action/b", "json")}
    assert [(m.name, m.metadata) for m in found.metadata] == [("eica", {"k": "v"})]


def test_a_flipped_byte_anywhere_in_the_data_section_is_refused() -> None:
    data = _file(True, CompressionType.NONE)
    end = scan(data)  # intact
    assert end.messages
    for at in range(8, len(data) // 2, 37):
        bad = bytearray(data)
        bad[at] ^= 0x01
        # the CRCs' ScanError or CRCValidationError, or a record that no longer parses
        with pytest.raises((ValueError, struct.error, McapError)):
            scan(bytes(bad))


@pytest.mark.parametrize("cut", [3, 100, 400])
def test_truncated_data_is_a_scan_error(cut: int) -> None:
    data = _file(True, CompressionType.ZSTD)
    with pytest.raises(ScanError):
        scan(data[:cut])
