"""Scenarios as MCAP files: msgpack messages, one channel per stream, metadata for the rest.

Layout (format version 1), every message msgpack-encoded (MCAP's well-known "msgpack"
message encoding, no schema: schema id 0), arrays as little-endian raw bytes:

    /markers     one message per second of frames (460 frames at 460 Hz), log_time = the
                 first frame's time: {frame0, n, positions: <f4 (n, 28, 3), valid: packbits}
    /sound       one message per second of samples: {sample0, n, pcm16: <i2 (n,)}
    /utterances  one message per utterance, log_time = its start: {start_s, end_s}
    /confirming  one message per confirming action: {start_s, end_s}
    /scene       one message at time 0: parts, robot pose and face, head marker layout
    /truth/head  (synthetic only) per second: {frame0, n, position <f4 (n, 3),
                 rotation <f4 (n, 3, 3), target <i1 (n,), and gaze <f4 (n, 3) when the
                 eyes' line of sight differs from the head's}
    /truth/gaze  (optional; an imported recording's annotated gaze targets) per second:
                 {frame0, n, target <i1 (n,)}, indexing the metadata's "gaze_targets"
                 (-1: not annotated)
    /head_track  (optional; a tracker's head poses) per 1000 poses: {sample0, n, time <f8,
                 position <f4 (n, 3), direction <f4 (n, 3), valid: packbits}
    metadata "eica.scenario": format version, name, rates, counts, marker names, the
                 generator's parameters and seed (JSON strings: MCAP metadata is str -> str);
                 "speech_source" ("sound" | "annotation"), "gaze_targets", "n_head_track"
                 are optional (absent in older files: "sound", none, none)

Why batches of a second: a 4-minute scenario is 110 400 frames; one MCAP message per frame
would cost the Python reader ~10 us each (over a second to load), while 240 batch messages
decode in a few milliseconds and the load is dominated by zstd and copying. Chunks are
zstd-compressed with CRCs, and the data section carries a CRC too; reading validates both.
"""

from __future__ import annotations

import io
import json
import struct
import time
import zlib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
from mcap.exceptions import EndOfFile
from mcap.records import Channel, Footer, Message, Metadata
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.well_known import MessageEncoding
from mcap.writer import CompressionType, Writer

from actors.scenario.errors import ScenarioError, ScenarioFileError
from actors.scenario.model import (
    HEAD_MARKERS,
    PART_MARKERS,
    GazeTruth,
    HeadTrack,
    HeadTruth,
    Scenario,
    Scene,
    Sound,
    intervals_array,
)
from eica_async import get_logger

log = get_logger(__name__)

FORMAT_VERSION = "1"
METADATA_NAME = "eica.scenario"
PROFILE = "eica.scenario"
TOPICS = ("/markers", "/sound", "/utterances", "/confirming", "/scene", "/truth/head",
          "/truth/gaze", "/head_track")
TRACK_BATCH = 1000
PCM_SCALE = 32767.0


def write_scenario(path: str | Path, scenario: Scenario) -> None:
    """Write a scenario to an MCAP file (overwrites)."""
    with open(path, "wb") as stream:
        writer = Writer(
            stream,
            chunk_size=4 * 1024 * 1024,
            compression=CompressionType.ZSTD,
            enable_data_crcs=True,
        )
        writer.start(profile=PROFILE, library="eica-async scenario")
        writer.add_metadata(METADATA_NAME, _metadata(scenario))
        ids = {t: writer.register_channel(t, MessageEncoding.MessagePack, 0) for t in TOPICS}
        for topic, log_ns, payload in _messages(scenario):
            packed = msgpack.packb(payload, use_bin_type=True)
            writer.add_message(ids[topic], log_ns, packed, log_ns)
        writer.finish()  # type: ignore[no-untyped-call]


def read_scenario(path: str | Path) -> Scenario:
    """Read a scenario file; ScenarioFileError naming the file for anything wrong with it."""
    file = str(path)
    try:
        meta, by_topic = _read_records(file)
    except ScenarioFileError:
        raise
    except OSError as exc:
        raise ScenarioFileError(file, f"cannot open: {exc.strerror or exc}") from exc
    except CRCValidationError as exc:
        raise ScenarioFileError(file, f"corrupted: {exc}") from exc
    except (EndOfFile, struct.error) as exc:
        raise ScenarioFileError(
            file, "truncated: a record runs past the end of the file"
        ) from exc
    except Exception as exc:  # mcap, zstd, struct, msgpack: wrapped at the boundary
        raise ScenarioFileError(file, f"not a readable scenario MCAP ({_describe(exc)})") from exc
    try:
        return _assemble(meta, by_topic)
    except (KeyError, ValueError, TypeError, ScenarioError) as exc:
        raise ScenarioFileError(file, f"inconsistent scenario content ({_describe(exc)})") from exc


def load_time(path: str | Path) -> float:
    """Wall seconds to read a scenario file (for benchmarks)."""
    t0 = time.perf_counter()
    read_scenario(path)
    return time.perf_counter() - t0


# ---------------------------------------------------------------- writing


def _metadata(s: Scenario) -> dict[str, str]:
    return {
        "format_version": FORMAT_VERSION,
        "name": s.name,
        "rate_hz": repr(float(s.rate_hz)),
        "n_frames": str(s.n_frames),
        "marker_names": json.dumps(list(s.marker_names)),
        "sound_rate_hz": str(s.sound.rate_hz),
        "sound_samples": str(len(s.sound.samples)),
        "n_utterances": str(len(s.utterances)),
        "n_confirming": str(len(s.confirming)),
        "truth_targets": json.dumps(list(s.truth.target_names) if s.truth else None),
        "meta": json.dumps(s.meta, default=_jsonable),
        "speech_source": s.speech_source,
        "gaze_targets": json.dumps(list(s.gaze_truth.target_names) if s.gaze_truth else None),
        "n_head_track": json.dumps(len(s.head_track.times) if s.head_track else None),
    }


def _jsonable(value: object) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return str(value)


def _messages(s: Scenario) -> Iterator[tuple[str, int, dict[str, Any]]]:
    yield "/scene", 0, _scene_payload(s.scene)
    batch = max(1, round(s.rate_hz))
    for f0 in range(0, s.n_frames, batch):
        f1 = min(f0 + batch, s.n_frames)
        ns = _ns(f0 / s.rate_hz)
        yield "/markers", ns, {
            "frame0": f0,
            "n": f1 - f0,
            "positions": _le(s.positions[f0:f1], "<f4"),
            "valid": np.packbits(s.valid[f0:f1].reshape(-1)).tobytes(),
        }
        if s.truth is not None:
            yield "/truth/head", ns, {
                "frame0": f0,
                "n": f1 - f0,
                "position": _le(s.truth.position[f0:f1], "<f4"),
                "rotation": _le(s.truth.rotation[f0:f1], "<f4"),
                "target": _le(s.truth.target[f0:f1], "<i1"),
                **({} if s.truth.gaze is None else {"gaze": _le(s.truth.gaze[f0:f1], "<f4")}),
            }
        if s.gaze_truth is not None:
            yield "/truth/gaze", ns, {
                "frame0": f0, "n": f1 - f0, "target": _le(s.gaze_truth.target[f0:f1], "<i1")}
    track = s.head_track
    for i0 in range(0, len(track.times) if track is not None else 0, TRACK_BATCH):
        assert track is not None
        i1 = min(i0 + TRACK_BATCH, len(track.times))
        yield "/head_track", _ns(float(track.times[i0])), {
            "sample0": i0, "n": i1 - i0, "time": _le(track.times[i0:i1], "<f8"),
            "position": _le(track.position[i0:i1], "<f4"),
            "direction": _le(track.direction[i0:i1], "<f4"),
            "valid": np.packbits(track.valid[i0:i1]).tobytes(),
        }
    pcm = np.round(np.clip(s.sound.samples, -1.0, 1.0) * PCM_SCALE).astype("<i2")
    for i0 in range(0, len(pcm), s.sound.rate_hz):
        chunk = pcm[i0 : i0 + s.sound.rate_hz]
        yield "/sound", _ns(i0 / s.sound.rate_hz), {
            "sample0": i0, "n": len(chunk), "pcm16": chunk.tobytes()
        }
    for topic, intervals in (("/utterances", s.utterances), ("/confirming", s.confirming)):
        for a, b in intervals:
            yield topic, _ns(a), {"start_s": float(a), "end_s": float(b)}


def _scene_payload(scene: Scene) -> dict[str, Any]:
    return {
        "parts": {k: [float(x) for x in v] for k, v in scene.parts.items()},
        "robot_position": scene.robot_position.tolist(),
        "robot_rotation": scene.robot_rotation.tolist(),
        "robot_face": scene.robot_face.tolist(),
        "head_layout": {n: scene.head_layout[i].tolist() for i, n in enumerate(HEAD_MARKERS)},
    }


def _le(array: np.ndarray, dtype: str) -> bytes:
    return np.ascontiguousarray(array, dtype=dtype).tobytes()


def _ns(t: float) -> int:
    return max(0, round(t * 1e9))


# ---------------------------------------------------------------- reading


def _read_records(file: str) -> tuple[dict[str, str], dict[str, list[Message]]]:
    channels: dict[int, str] = {}
    by_topic: dict[str, list[Message]] = {t: [] for t in TOPICS}
    meta: dict[str, str] | None = None
    footer: Footer | None = None
    data = Path(file).read_bytes()
    if not data:
        raise ScenarioFileError(file, "empty file")
    for record in StreamReader(io.BytesIO(data), validate_crcs=True).records:
        if isinstance(record, Channel):
            channels[record.id] = record.topic
        elif isinstance(record, Message):
            by_topic.setdefault(channels.get(record.channel_id, "?"), []).append(record)
        elif isinstance(record, Metadata) and record.name == METADATA_NAME:
            meta = record.metadata
        elif isinstance(record, Footer):
            footer = record
    if footer is None:
        raise ScenarioFileError(file, "truncated: the MCAP footer is missing")
    _check_summary_crc(file, data, footer)
    if meta is None:
        raise ScenarioFileError(file, f"no {METADATA_NAME!r} metadata: not a scenario file")
    if meta.get("format_version") != FORMAT_VERSION:
        raise ScenarioFileError(
            file, f"format version {meta.get('format_version')!r}, expected {FORMAT_VERSION!r}"
        )
    return meta, by_topic


def _check_summary_crc(file: str, data: bytes, footer: Footer) -> None:
    """The summary's CRC (the stream reader checks chunks and the data section, not this).

    It covers the summary section up to the footer's summary_crc field, which is followed
    only by the closing magic (8 bytes).
    """
    if footer.summary_start == 0 or footer.summary_crc == 0:
        return
    crc = zlib.crc32(data[footer.summary_start : len(data) - 8 - 4])
    if crc != footer.summary_crc:
        raise ScenarioFileError(file, "corrupted: the MCAP summary section fails its CRC")


def _assemble(meta: dict[str, str], by_topic: dict[str, list[Message]]) -> Scenario:
    names = tuple(json.loads(meta["marker_names"]))
    n, m = int(meta["n_frames"]), len(names)
    positions = np.empty((n, m, 3), dtype=np.float32)
    valid = np.empty((n, m), dtype=np.bool_)
    for f0, k, p in _batches(by_topic["/markers"], n, "/markers"):
        positions[f0 : f0 + k] = np.frombuffer(p["positions"], "<f4").reshape(k, m, 3)
        valid[f0 : f0 + k] = np.unpackbits(
            np.frombuffer(p["valid"], np.uint8), count=k * m
        ).reshape(k, m).astype(np.bool_)
    scene_msgs = by_topic["/scene"]
    if len(scene_msgs) != 1:
        raise ValueError(f"expected one /scene message, found {len(scene_msgs)}")
    scenario = Scenario(
        name=meta["name"],
        rate_hz=float(meta["rate_hz"]),
        positions=positions,
        valid=valid,
        sound=_sound(by_topic["/sound"], int(meta["sound_rate_hz"]), int(meta["sound_samples"])),
        confirming=_intervals(by_topic["/confirming"], int(meta["n_confirming"]), "/confirming"),
        utterances=_intervals(by_topic["/utterances"], int(meta["n_utterances"]), "/utterances"),
        scene=_scene(msgpack.unpackb(scene_msgs[0].data, raw=False)),
        truth=_truth(by_topic["/truth/head"], n, json.loads(meta["truth_targets"])),
        meta=json.loads(meta["meta"]),
        marker_names=names,
        speech_source=meta.get("speech_source", "sound"),
        gaze_truth=_gaze_truth(by_topic["/truth/gaze"], n,
                               json.loads(meta.get("gaze_targets", "null"))),
        head_track=_head_track(by_topic["/head_track"],
                               json.loads(meta.get("n_head_track", "null"))),
    )
    return scenario


def _batches(
    messages: list[Message], total: int, topic: str
) -> Iterator[tuple[int, int, dict[str, Any]]]:
    """Decoded batch payloads in order, checking that they tile [0, total) exactly."""
    expected = 0
    for msg in sorted(messages, key=lambda r: r.log_time):
        p = msgpack.unpackb(msg.data, raw=False)
        first, k = int(p.get("frame0", p.get("sample0", -1))), int(p["n"])
        if first != expected:
            raise ValueError(f"{topic}: batch starts at {first}, expected {expected}")
        expected += k
        if expected > total:
            raise ValueError(f"{topic}: more than the {total} declared")
        yield first, k, p
    if expected != total:
        raise ValueError(f"{topic}: {expected} of the {total} declared (missing data)")


def _sound(messages: list[Message], rate_hz: int, total: int) -> Sound:
    samples = np.empty(total, dtype=np.float32)
    for i0, k, p in _batches(messages, total, "/sound"):
        samples[i0 : i0 + k] = np.frombuffer(p["pcm16"], "<i2") / np.float32(PCM_SCALE)
    return Sound(rate_hz, samples)


def _intervals(messages: list[Message], count: int, topic: str) -> np.ndarray:
    if len(messages) != count:
        raise ValueError(f"{topic}: {len(messages)} intervals, {count} declared")
    pairs = [msgpack.unpackb(m.data, raw=False) for m in messages]
    return intervals_array([(float(p["start_s"]), float(p["end_s"])) for p in pairs])


def _scene(p: dict[str, Any]) -> Scene:
    missing = [k for k in PART_MARKERS if k not in p["parts"]]
    if missing:
        raise ValueError(f"/scene lacks parts {missing}")
    return Scene(
        parts={k: np.asarray(v, dtype=np.float64) for k, v in p["parts"].items()},
        robot_position=np.asarray(p["robot_position"], dtype=np.float64),
        robot_rotation=np.asarray(p["robot_rotation"], dtype=np.float64),
        robot_face=np.asarray(p["robot_face"], dtype=np.float64),
        head_layout=np.asarray([p["head_layout"][k] for k in HEAD_MARKERS], dtype=np.float64),
    )


def _truth(messages: list[Message], n: int, targets: list[str] | None) -> HeadTruth | None:
    if targets is None:
        if messages:
            raise ValueError("/truth/head messages without truth_targets metadata")
        return None
    position = np.empty((n, 3), dtype=np.float32)
    rotation = np.empty((n, 3, 3), dtype=np.float32)
    target = np.empty(n, dtype=np.int8)
    gaze: np.ndarray | None = None
    for f0, k, p in _batches(messages, n, "/truth/head"):
        position[f0 : f0 + k] = np.frombuffer(p["position"], "<f4").reshape(k, 3)
        rotation[f0 : f0 + k] = np.frombuffer(p["rotation"], "<f4").reshape(k, 3, 3)
        target[f0 : f0 + k] = np.frombuffer(p["target"], "<i1")
        if "gaze" in p:
            gaze = np.empty((n, 3), dtype=np.float32) if gaze is None else gaze
            gaze[f0 : f0 + k] = np.frombuffer(p["gaze"], "<f4").reshape(k, 3)
    return HeadTruth(position, rotation, target, tuple(targets), gaze)


def _gaze_truth(messages: list[Message], n: int, targets: list[str] | None) -> GazeTruth | None:
    if targets is None:
        if messages:
            raise ValueError("/truth/gaze messages without gaze_targets metadata")
        return None
    target = np.empty(n, dtype=np.int8)
    for f0, k, p in _batches(messages, n, "/truth/gaze"):
        target[f0 : f0 + k] = np.frombuffer(p["target"], "<i1")
    return GazeTruth(target, tuple(str(t) for t in targets))


def _head_track(messages: list[Message], total: int | None) -> HeadTrack | None:
    if total is None:
        if messages:
            raise ValueError("/head_track messages without n_head_track metadata")
        return None
    times = np.empty(total, dtype=np.float64)
    position = np.empty((total, 3), dtype=np.float32)
    direction = np.empty((total, 3), dtype=np.float32)
    valid = np.empty(total, dtype=np.bool_)
    for i0, k, p in _batches(messages, total, "/head_track"):
        times[i0 : i0 + k] = np.frombuffer(p["time"], "<f8")
        position[i0 : i0 + k] = np.frombuffer(p["position"], "<f4").reshape(k, 3)
        direction[i0 : i0 + k] = np.frombuffer(p["direction"], "<f4").reshape(k, 3)
        valid[i0 : i0 + k] = np.unpackbits(np.frombuffer(p["valid"], np.uint8),
                                           count=k).astype(np.bool_)
    return HeadTrack(times, position, direction, valid)


def _describe(exc: BaseException) -> str:
    text = str(exc) or "no detail"
    return f"{type(exc).__name__}: {text}"
