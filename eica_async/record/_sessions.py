"""Recorded sessions: ``eica record`` and ``eica replay`` as functions.

A recording is made from a whole run (or, with ``record_remote``, by a node of
its own listening to ``eica/**`` on the network); a replay feeds its inputs
into a fresh swarm built from a (possibly changed) config and keeps that
swarm's outputs for comparison with the recorded ones.
"""

from __future__ import annotations

import contextlib
import dataclasses
import gc
import json
import math
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import anyio

from .._core.clock import FollowedClock, RealClock
from .._core.codec import Codec
from .._core.config import SwarmConfig
from .._core.errors import ClosedError, CodecError, TransportError
from .._core.logs import get_logger
from .._core.messages import MessageRegistry
from .._core.node import raise_if_refused
from .._core.registry import ComponentRegistry
from .._core.swarm import make_node, make_transport
from ._follow import publish_ticks
from ._recording import (
    PAYLOADS,
    Collector,
    Entry,
    Recorder,
    RecordingError,
    decoded_inputs,
    read_entries,
)
from ._replay import InputKeys, TopicDiff, diff, input_patterns, replay_config

log = get_logger("eica.sessions")


def _codec() -> Codec:
    return Codec(MessageRegistry.with_plugins())


async def record(config: SwarmConfig, registry: ComponentRegistry, out: str | Path,
                 duration: float | None, virtual: bool | None, *,
                 json_topics: Sequence[str] = ()) -> int:
    """Run the swarm and write every message on its bus; returns how many.

    The file is a valid recording whatever happens: its end metadata's ``outcome`` says
    whether the run ``completed``, was ``stopped`` (cancelled: Ctrl-C, SIGTERM) or
    ``failed`` (what came before the error is kept, for the post-mortem)."""
    node = make_node(config, virtual=virtual, registry=registry)
    meta = {**_config_metadata(config), "clock": "virtual" if node.clock.virtual else "real"}
    recorder = Recorder(out, node.transport, node.clock, _codec(), meta,
                        json_topics=json_topics)
    start = node.clock.now()
    outcome = Outcome()
    try:
        with outcome:
            await node.run(duration)
            raise_if_refused(node)  # a refused create: the run failed (outcome = failed)
    finally:
        recorder.close({"duration_s": repr(node.clock.now() - start), "outcome": outcome.value})
    return recorder.count


class Outcome:
    """How the ``with`` block ended, for a recording's end metadata: ``completed``,
    ``stopped`` (cancelled: Ctrl-C, SIGTERM, a caller's deadline) or ``failed``."""

    value = "failed"

    def __enter__(self) -> Outcome:
        return self

    def __exit__(self, kind: type[BaseException] | None, *_: object) -> None:
        cancelled = kind is not None and issubclass(kind, anyio.get_cancelled_exc_class())
        self.value = "completed" if kind is None else "stopped" if cancelled else "failed"


async def record_remote(config: SwarmConfig, out: str | Path, duration: float | None, *,
                        json_topics: Sequence[str] = (),
                        started: anyio.Event | None = None) -> int:
    """A recorder node and nothing else: every message under ``eica/**`` on the config's
    transport (zenoh), from whichever machines publish it, until ``duration`` s have
    passed or the task is cancelled. Times are the recorder's own (real) clock, from its
    start (the metadata's ``time_origin`` says when that was on that clock)."""
    codec = _codec()
    transport = make_transport(config, codec)
    clock = RealClock()
    await transport.start()
    meta = {**_config_metadata(config), "clock": "real", "recorder": "remote"}
    recorder = Recorder(out, transport, clock, codec, meta, json_topics=json_topics)
    if started is not None:
        started.set()
    outcome = Outcome()
    try:
        with outcome:
            if duration is None:
                await anyio.sleep_forever()
            else:
                await clock.sleep_until(recorder.origin + duration)
    finally:
        recorder.close({"duration_s": repr(clock.now() - recorder.origin),
                        "outcome": outcome.value})
        with anyio.CancelScope(shield=True), anyio.move_on_after(1.0):
            await transport.aclose()
    return recorder.count


def _config_metadata(config: SwarmConfig) -> dict[str, str]:
    # the absolute path: a view or replay run from another folder finds it (and the text,
    # should the file be gone)
    file = str(Path(config.file).resolve()) if Path(config.file).is_file() else config.file
    return {"config": _config_text(config), "config_file": file,
            "seed": str(config.swarm.seed)}


def _config_text(config: SwarmConfig) -> str:
    path = Path(config.file)
    return path.read_text(encoding="utf-8") if path.is_file() else ""


@dataclasses.dataclass(slots=True)
class Replayed:
    recorded_outputs: list[Entry]
    outputs: list[Entry]
    inputs: int
    duration_s: float
    metadata: dict[str, str]


async def replay(path: str | Path, config: SwarmConfig, registry: ComponentRegistry,
                 *, virtual: bool = True, speed: float = 1.0,
                 categories: tuple[str, ...] = ("sensor",), group: str | None = None,
                 clock_period_s: float = 0.02) -> Replayed:
    """Feed the recording's inputs into a fresh swarm built from ``config``.

    The whole file is read and checked before anything is published, so a bad
    file replays nothing. In virtual time the swarm runs in this process and
    its outputs equal the recorded ones under the same config. At ``speed``
    (real time), ``group`` runs only that group here (the one holding the replay
    source) and publishes the replay time every ``clock_period_s`` on
    ``eica/<robot>/clock/replay`` for the other groups' ``eica node --follow-clock``.
    """
    codec = _codec()
    with _kept_out_of_collections() as made:
        entries, meta = read_entries(path)
        if meta.get("outcome") == "failed":
            log.warning("recording.failed_run", file=str(path),
                        hint="the recorded run ended in an error; its outputs stop there")
        patterns = input_patterns(config, categories)
        keys = InputKeys(patterns)
        recorded_in: list[Entry] = []
        recorded_out: list[Entry] = []
        # each entry's list found by its key (a few dozen keys, tens of thousands of entries)
        into = {key: recorded_in if key in keys else recorded_out
                for key in {e.key for e in entries}}
        for e in entries:
            into[e.key].append(e)
        # Only the inputs are decoded: outputs are compared as bytes (MCAP's CRCs check them).
        inputs = decoded_inputs(recorded_in, codec, str(path))
        if not inputs:
            raise RecordingError(f"{path}: no messages on the input topics {patterns}")
        del entries
        made()
        cfg = replay_config(config, registry, inputs)
        clock = None if virtual else FollowedClock(speed)
        node = make_node(cfg, virtual=virtual, registry=registry, clock=clock,
                         group=None if virtual else group)
        duration = float(meta["duration_s"])
        if virtual or group is None:
            collector = Collector(node.transport, node.clock, codec, skip=keys)
            await node.run(duration)
        else:
            collector = await _run_followed(node, codec, speed, duration, clock_period_s, keys)
        collector.close()
    # a recording of this codec's own bytes needs no re-encoding (most of the outputs' cost)
    if meta.get("payloads") != PAYLOADS:
        recorded_out = canonical(recorded_out, codec)
    return Replayed(recorded_out, collector.entries, len(inputs), duration, meta)


@contextlib.contextmanager
def _kept_out_of_collections() -> Iterator[Callable[[], None]]:
    """The recording a replay holds (its entries and decoded inputs: tens of thousands of
    objects that live as long as the replay and hold no cycles) out of the cycle
    collector's walks: made with the collector paused, and when ``made()`` is called
    everything alive then (the recording and the process's heap before it) frozen
    (``gc.freeze``) and the collector back on; thawed at the end. Frozen objects are still
    freed by their counts. Walking them was a seventh of a gaze replay (decision 0209). A
    process that froze objects of its own (a node's start-up) is left as it is: thawing
    would thaw those too."""
    was = gc.isenabled()
    own = gc.get_freeze_count() == 0
    frozen = False

    def made() -> None:
        nonlocal frozen
        if own and not frozen:
            gc.freeze()
            frozen = True
        if was:
            gc.enable()

    gc.disable()
    try:
        yield made
    finally:
        if frozen:
            gc.unfreeze()
        if was:
            gc.enable()


def canonical(entries: list[Entry], codec: Codec) -> list[Entry]:
    """The entries with each payload as this codec encodes its message, so that outputs
    compare as bytes with a recording made by an older encoder (before msgspec, ``_v`` came
    second in the map: same message, other bytes). The round trip is exact (floats and
    arrays bit for bit); a payload this codec cannot read is kept as it was."""
    out = []
    for e in entries:
        try:
            data = codec.encode(codec.decode(e.data))
        except CodecError:
            data = e.data
        out.append(e if data == e.data else e._replace(data=data))
    return out


async def _run_followed(node: Any, codec: Codec, speed: float, duration: float,
                        period_s: float, inputs: InputKeys) -> Collector:
    # Subscriptions need an open session, so the transport starts before the node.
    await node.transport.start()
    # The replay time line starts now, not when the clock was made: opening a zenoh
    # session can take a good part of a second, which would otherwise be skipped.
    if isinstance(node.clock, FollowedClock):
        node.clock.follow(0.0)
    collector = Collector(node.transport, node.clock, codec, skip=inputs)
    async def ticks() -> None:
        # The node closes its transport when its run ends, maybe between two ticks.
        with contextlib.suppress(TransportError, ClosedError):
            await publish_ticks(node.bus, node.clock, speed, period_s)

    async with anyio.create_task_group() as tg:
        tg.start_soon(ticks)
        await node.run(duration)
        tg.cancel_scope.cancel()
    return collector


def identical(r: Replayed) -> bool:
    return [(e.key, e.t_ns, e.data) for e in r.recorded_outputs] == [
        (e.key, e.t_ns, e.data) for e in r.outputs]


def equivalent(r: Replayed, tolerance: float) -> bool:
    """Identical but for floats at most ``tolerance`` apart (``closeness.difference``):
    the check for a replay on another machine than the recorder's."""
    if identical(r):
        return True
    gaps = [t.float_difference for t in diff(r.recorded_outputs, r.outputs, _codec())]
    return all(g is not None and g <= tolerance for g in gaps)


def diff_summary(r: Replayed, *, series_hz: float = 10.0) -> dict[str, Any]:
    """How the replay's outputs differ from the recorded ones, per topic.

    ``by_category`` names where each category (control, action, command,
    state...) first parts, which shows how a change travels: a changed
    parameter first shows in the ``control`` message that creates the component,
    then in what it does. The head's angular difference over time (topics with
    a line of sight) is decimated to ``series_hz``.
    """
    topics = diff(r.recorded_outputs, r.outputs, _codec())
    changed = [_topic_dict(t, series_hz) for t in topics if t.differing]
    first = min((t["first_divergence_s"] for t in changed
                 if t["first_divergence_s"] is not None), default=None)
    first_topic = next((t["key"] for t in changed if t["first_divergence_s"] == first), None)
    by_category: dict[str, dict[str, Any]] = {}
    for t in sorted(changed, key=lambda t: (t["first_divergence_s"] is None,
                                            t["first_divergence_s"] or 0.0)):
        category = t["key"].split("/")[2]
        by_category.setdefault(category, {"first_divergence_s": t["first_divergence_s"],
                                          "topic": t["key"]})
    gaps = [t["float_difference"] for t in changed]
    return {"identical": not changed, "first_divergence_s": first,
            "max_float_difference": None if None in gaps else max(gaps, default=0.0),
            "first_divergence_topic": first_topic, "by_category": by_category,
            "topics": len(topics), "unchanged": len(topics) - len(changed),
            "changed": changed}


def _topic_dict(t: TopicDiff, series_hz: float) -> dict[str, Any]:
    out = t.as_dict()
    series, kept, next_t = [], t.angle_series, -math.inf
    for when, angle in kept:
        if when >= next_t:
            series.append([round(when, 3), round(angle, 3)])
            next_t = when + 1.0 / series_hz
    out["angle_series"] = series
    if kept:
        out["mean_angle_deg"] = sum(a for _, a in kept) / len(kept)
    return out


def diff_report(r: Replayed) -> str:
    return json.dumps(diff_summary(r), indent=1)
