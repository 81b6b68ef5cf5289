"""Recordings: every message on the bus, as MCAP with msgpack encoding.

One MCAP channel per key expression (``eica/<robot>/<category>/<name>``), each
message the codec's own bytes, so MCAP tools (``mcap info``, ``mcap cat``) and
any msgpack reader can open it. Optionally, selected topics are also written a
second time as schemaless JSON on ``json/<key>`` channels, which Foxglove
decodes (it does not decode msgpack; see docs/recordings.md); readers of the
recording itself skip those copies. ``log_time`` is node time in nanoseconds and
``sequence`` the global publish order, so a reader recovers the exact order of
messages published at the same instant. The config, versions and seed are
stored as MCAP metadata.
"""

from __future__ import annotations

import contextlib
import functools
import gc
import json
import math
import platform
import struct
import zlib
from collections.abc import Callable, Container, Iterator, Sequence
from importlib.metadata import version
from pathlib import Path
from typing import IO, Any, NamedTuple

import numpy as np

from .._core.clock import Clock
from .._core.codec import Codec
from .._core.errors import CodecError, EicaError
from .._core.messages import Message, message_fields
from .._core.topics import intersects
from .._core.transport import Subscription, Transport
from ._mcap_scan import MAGIC, Scan, scan
from ._mcap_write import ChunkedWriter

PROFILE = "eica"
METADATA = "eica"
ENCODING = "msgpack"
JSON_PREFIX = "json/"
# zstd level 1: half the compression time of level 3 (the mcap package's) for 2% more bytes
ZSTD_LEVEL = 1
#: the metadata's ``payloads``: the payloads are the msgspec codec's own bytes (decision
#: 0161), so a replay compares them as they are; a recording without it (older encoders)
#: has its outputs re-encoded first. Change it when the codec's bytes change.
PAYLOADS = "msgspec-1"


class RecordingError(EicaError):
    """A recording that cannot be read (truncated, corrupted, not MCAP); names the file."""


class Entry(NamedTuple):
    """One recorded message: its key, node time (ns), publish order and the codec's bytes.
    (A named tuple: a recording holds tens of thousands, and a frozen dataclass is
    several times slower to make.)"""

    key: str
    t_ns: int
    seq: int
    data: bytes


# An entry made from its row by C calls alone (``Entry(*row)`` runs a Python ``__new__``):
# a recording holds tens of thousands.
_entry: Callable[[tuple[str, int, int, bytes]], Entry] = functools.partial(tuple.__new__, Entry)


class Tap:
    """Subscribes to ``eica/**`` and keeps every message it sees, encoded, in order.

    A message is stamped when it arrives and encoded and kept later, ``batch`` at a time
    (and at ``close``): in real time a recorder that encodes and writes each message as it
    comes runs cold every time, at 3-5x the cost of the same work done in a burst (messages
    are immutable once published, as every subscriber of the in-process bus relies on).
    """

    def __init__(self, transport: Transport, clock: Clock, codec: Codec,
                 keyexpr: str = "eica/**", batch: int = 256,
                 skip: Container[str] = ()) -> None:
        self.clock, self.codec, self.batch = clock, codec, max(1, batch)
        self.skip = skip
        # whether a key is skipped, asked of ``skip`` once per key: a replay's ``skip``
        # matches key patterns, and every message of the run comes through here
        self._skipped: dict[str, bool] = {}
        # Live clocks may count from any origin (the epoch): times are kept from the
        # tap's start, so a live recording replays from 0 like a virtual one.
        self.origin = 0.0 if clock.zero_based else clock.now()
        self.count = 0
        self.failed = 0
        self._now = clock.now
        # (key, clock time, message): the time made nanoseconds in the burst, not here
        self._pending: list[tuple[str, float, Message]] = []
        self._sub: Subscription | None = transport.subscribe(keyexpr, self._on_message)

    def _on_message(self, key: str, msg: Message) -> None:
        skipped = self._skipped.get(key)
        if skipped is None:
            skipped = self._skipped[key] = key in self.skip
        if skipped:
            return
        pending = self._pending
        pending.append((key, self._now(), msg))
        if len(pending) >= self.batch:
            self.flush()

    def flush(self) -> None:
        """Encode and keep what has arrived so far."""
        pending, self._pending = self._pending, []
        if not pending:
            return
        encode, origin, seq = self.codec.encode, self.origin, self.count
        entries: list[Entry] = []
        kept: list[Message] = []
        for key, now, msg in pending:
            try:
                data = encode(msg)
            except CodecError:
                self.failed += 1
                continue
            entries.append(_entry((key, round((now - origin) * 1e9), seq, data)))
            kept.append(msg)
            seq += 1
        self.count = seq
        self.keep(entries, kept)

    def keep(self, entries: list[Entry], msgs: list[Message]) -> None:
        """A burst of entries in publish order, and the messages they encode."""
        raise NotImplementedError

    def close(self) -> None:
        if self._sub is not None:
            self._sub.close()
            self._sub = None
        self.flush()


class Collector(Tap):
    """A tap that keeps the entries in memory (replay, tests); ``skip``: keys it leaves out
    (a replay's own inputs, which it need not encode again)."""

    def __init__(self, transport: Transport, clock: Clock, codec: Codec,
                 keyexpr: str = "eica/**", batch: int = 256,
                 skip: Container[str] = ()) -> None:
        self.entries: list[Entry] = []
        super().__init__(transport, clock, codec, keyexpr, batch, skip)

    def keep(self, entries: list[Entry], msgs: list[Message]) -> None:
        self.entries += entries


class Recorder(Tap):
    """A tap that writes an MCAP file (through ``mcap_write.ChunkedWriter``).

    ``json_topics``: key expressions whose messages are also written as JSON
    (``json/<key>``, schemaless) for viewers that cannot decode msgpack.
    """

    def __init__(self, path: str | Path, transport: Transport, clock: Clock, codec: Codec,
                 metadata: dict[str, str] | None = None, keyexpr: str = "eica/**",
                 json_topics: Sequence[str] = ()) -> None:
        self.path = Path(path)
        self.json_topics = tuple(json_topics)
        self._json: dict[str, int | None] = {}
        self._file: IO[bytes] = self.path.open("wb")
        self._writer = ChunkedWriter(self._file, level=ZSTD_LEVEL)
        self._writer.start(profile=PROFILE, library=f"eica-async {_version()}")
        origin = {} if clock.zero_based else {"time_origin": repr(clock.now())}
        self._writer.add_metadata(METADATA, {**base_metadata(), **origin, **(metadata or {})})
        self._channels: dict[str, int] = {}
        super().__init__(transport, clock, codec, keyexpr)

    def keep(self, entries: list[Entry], msgs: list[Message]) -> None:
        channels, add = self._channels, self._writer.add_message
        for key, t_ns, seq, data in entries:
            channel = channels.get(key)
            if channel is None:
                channel = channels[key] = self._writer.register_channel(key, ENCODING, 0)
            add(channel, t_ns, data, t_ns, seq)
        if self.json_topics:
            for entry, msg in zip(entries, msgs, strict=True):
                self._keep_json(entry, msg)

    def _keep_json(self, entry: Entry, msg: Message) -> None:
        if entry.key not in self._json:
            wanted = any(intersects(p, entry.key) for p in self.json_topics)
            self._json[entry.key] = (self._writer.register_channel(
                JSON_PREFIX + entry.key, "json", 0) if wanted else None)
        channel = self._json[entry.key]
        if channel is not None:
            data = json.dumps(to_json(msg), separators=(",", ":"), allow_nan=False).encode()
            self._writer.add_message(channel, entry.t_ns, data, entry.t_ns, entry.seq)

    def close(self, metadata: dict[str, str] | None = None) -> None:
        if self._sub is None:
            return
        super().close()
        if metadata:
            self._writer.add_metadata(METADATA + ".end", metadata)
        self._writer.finish()
        self._file.close()


def to_json(value: Any) -> Any:
    """A message as plain JSON: fields by name plus ``_type``; NaN and infinities as null."""
    if isinstance(value, Message):
        out: dict[str, Any] = {"_type": value.type_id}
        for name in message_fields(value):
            out[name] = to_json(getattr(value, name))
        return out
    if isinstance(value, np.ndarray):
        return to_json(value.tolist())
    if isinstance(value, dict):
        return {str(k): to_json(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [to_json(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, bytes):
        return value.hex()
    if isinstance(value, np.generic):
        return to_json(value.item())
    return value


def base_metadata() -> dict[str, str]:
    return {"eica_async": _version(), "python": platform.python_version(),
            "payloads": PAYLOADS}


def _version() -> str:
    try:
        return version("eica-async")
    except Exception:  # running from a checkout without metadata
        return "unknown"


def end_summary(path: str | Path) -> tuple[int | None, dict[str, str]]:
    """A closed recording's message count and end metadata, from its summary section
    alone (cheap: nothing else of the file is read); (None, {}) when it has none."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        count = None if summary is None or summary.statistics is None else \
            summary.statistics.message_count
        end = next((dict(m.metadata) for m in reader.iter_metadata()
                    if m.name == METADATA + ".end"), {})
    return count, end


def read_entries(path: str | Path) -> tuple[list[Entry], dict[str, str]]:
    """Every message of a recording in publish order, and its metadata.

    Reads the file whole, checking every CRC MCAP has (chunks, the data section and
    the summary section), so a truncated or corrupted file is refused outright
    rather than replayed half-way.
    """
    name = str(path)
    try:
        with open(path, "rb") as fh, _collector_paused():
            found = scan(fh.read(), ENCODING)
            _check_summary(fh, name)
    except FileNotFoundError:
        raise RecordingError(f"{name}: no such file") from None
    except RecordingError:
        raise
    except Exception as exc:  # ScanError, and mcap's and zstd's many kinds (CRC, struct...)
        raise RecordingError(f"{name}: not a readable MCAP recording: "
                             f"{type(exc).__name__}: {exc}") from exc
    if found.profile != PROFILE:
        raise RecordingError(f"{name}: MCAP profile {found.profile!r}, expected {PROFILE!r}")
    meta: dict[str, str] = {}
    for m in found.metadata:
        if m.name in (METADATA, METADATA + ".end"):
            meta.update(m.metadata)
    if "duration_s" not in meta:
        raise RecordingError(f"{name}: the recording was not closed (no end metadata)")
    with _collector_paused():
        return _entries(found), meta


@contextlib.contextmanager
def _collector_paused() -> Iterator[None]:
    """Python's cycle collector off while a recording's tens of thousands of tuples are made:
    they hold no cycles, yet each 700 of them start a collection, and the older generations'
    passes over a heap this size took most of the read's time (35 of 60 ms for 20 s of gaze)."""
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


def _entries(found: Scan) -> list[Entry]:
    # The JSON copies are for viewers: the scan kept the msgpack channels (the recording).
    return list(map(_entry, found.entries))


_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary_start, summary_offset_start, crc


def _check_summary(fh: IO[bytes], name: str) -> None:
    """The summary section's CRC (in the footer), which the stream reader leaves unchecked:
    a damaged index would mislead seeking readers (Foxglove) even with intact data."""
    size = fh.seek(0, 2)
    tail = _FOOTER.size + len(MAGIC)
    fh.seek(size - tail)
    raw = fh.read(tail)
    opcode, _, summary_start, _, crc = _FOOTER.unpack(raw[:_FOOTER.size])
    if opcode != 0x02 or raw[_FOOTER.size:] != MAGIC:
        raise RecordingError(f"{name}: no MCAP footer at the end of the file")
    if crc == 0 or summary_start == 0:
        return
    fh.seek(summary_start)
    summary = fh.read(size - tail - summary_start)
    if zlib.crc32(raw[:_FOOTER.size - 4], zlib.crc32(summary)) != crc:
        raise RecordingError(f"{name}: the summary section (indexes, statistics) fails its CRC")


def decode_entries(entries: list[Entry], codec: Codec,
                   path: str) -> Iterator[tuple[Entry, Message]]:
    for e in entries:
        try:
            yield e, codec.decode(e.data)
        except CodecError as exc:
            raise RecordingError(f"{path}: message {e.seq} on {e.key}: {exc}") from exc


def decoded_inputs(entries: list[Entry], codec: Codec,
                   path: str) -> list[tuple[int, str, Message]]:
    """A replay's inputs as ``(t_ns, key, message)``, in the entries' order; a payload that
    does not decode is refused as ``decode_entries`` refuses it."""
    decode = codec.decode
    out = []
    for key, t_ns, seq, data in entries:
        try:
            out.append((t_ns, key, decode(data)))
        except CodecError as exc:
            raise RecordingError(f"{path}: message {seq} on {key}: {exc}") from exc
    return out
