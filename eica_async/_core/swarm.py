"""Putting a node together from a config: registry, codec, transport, clock.

Entry points (the CLI, tests, benchmarks, the evaluation) all build nodes here,
so a swarm runs the same way whoever starts it.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import IO, Any

from .clock import Clock, RealClock, VirtualClock
from .codec import Codec
from .config import SwarmConfig
from .messages import ChannelCommand, Message, MessageRegistry, ReflexAction
from .node import Node
from .registry import ComponentRegistry
from .topics import Category
from .transport import Transport


def make_transport(config: SwarmConfig, codec: Codec) -> Transport:
    """The config's transport, found through its entry point and built from its settings."""
    spec = config.transport
    return spec.cls.from_settings(spec.chosen, codec)


def make_node(config: SwarmConfig, *, virtual: bool | None = None, group: str | None = None,
              registry: ComponentRegistry | None = None, transport: Transport | None = None,
              clock: Clock | None = None) -> Node:
    registry = registry or ComponentRegistry.with_plugins()
    codec = Codec(MessageRegistry.with_plugins())
    is_virtual = config.clock.mode == "virtual" if virtual is None else virtual
    clock = clock or (VirtualClock() if is_virtual else RealClock())
    transport = transport or make_transport(config, codec)
    return Node(config, registry, transport, clock, group=group)


class TraceWriter:
    """Every command the executers receive, one JSON line each, byte-stable across runs."""

    def __init__(self, node: Node, out: IO[str]) -> None:
        self.node, self.out, self.lines = node, out, 0
        bus = node.bus
        self._subs = [bus.transport.subscribe(bus.key(c, "*"), self._write)
                      for c in (Category.COMMAND, Category.REFLEX)]

    def _write(self, _key: str, msg: Message) -> None:
        if isinstance(msg, ChannelCommand):
            source: Any = list(msg.sources)
        elif isinstance(msg, ReflexAction):
            source = msg.source
        else:
            return
        record = {"t": round(self.node.clock.now(), 9), "channel": msg.channel,
                  "source": source, "command": msg.command}
        self.out.write(json.dumps(record, sort_keys=True) + "\n")
        self.lines += 1

    def close(self) -> None:
        for s in self._subs:
            s.close()


def open_trace(path: str | None) -> IO[str] | None:
    return Path(path).open("w", encoding="utf-8") if path else None
