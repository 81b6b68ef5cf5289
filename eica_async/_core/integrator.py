"""The action integrator: one per robot, two levels (paper §II).

Level 1, behaviour-level selection: actions of plans under the activation
threshold are muted; on a ``select`` channel the highest intentionality wins
(ties: the smaller source name, so runs are reproducible). Level 2,
action-level combination: on a ``blend`` channel the survivors are averaged
weighted by intentionality, angles on the circle. Each cycle sends one command
per channel to the executer and a trace that says why.
"""

from __future__ import annotations

import dataclasses
import math
import operator
from collections.abc import Iterable
from typing import Any, ClassVar, NamedTuple

from .actor import Actor, InputPort, Kind
from .bus import Overflow
from .config import ChannelSpec, Mode
from .messages import Action, ChannelCommand, Command, IntegratorTrace, TraceEntry
from .topics import ACTIONS, TRACES, Category, Topic, optional
from .topics import channel as command_channel


@dataclasses.dataclass(frozen=True, slots=True)
class IntegratorParams:
    #: level 1: plans with intentionality below this are muted
    threshold: float = 0.05
    channels: dict[str, ChannelSpec] = dataclasses.field(default_factory=dict)


class Outcome(NamedTuple):
    """One channel's cycle: the command (None: no live bid), the selected plan ("" when
    blended or none) and the trace of every bid. A named tuple: one is made per cycle."""

    command: Command | None
    winner: str
    entries: tuple[TraceEntry, ...]


def integrate(actions: Iterable[Action], spec: ChannelSpec, threshold: float,
              now: float) -> Outcome:
    ordered = sorted(actions, key=_SOURCE)
    # expired: past its ttl; muted: alive but under the threshold (NaN is neither)
    flags = [(a.stamp + a.ttl < now, a.intentionality < threshold) for a in ordered]
    live = [a for a, (expired, low) in zip(ordered, flags, strict=True)
            if not (expired or low)]
    best = _best(live) if spec.mode == "select" else None
    weights = _weights(live, spec.mode, best)
    # Actions are immutable messages: the trace shares their command mappings.
    get = weights.get
    trace = tuple([TraceEntry(a.source, a.intentionality, get(a.source, 0.0), a.command,
                              low and not expired, expired)
                   for a, (expired, low) in zip(ordered, flags, strict=True)])
    if not live:
        return Outcome(None, "", trace)
    if best is not None:
        return Outcome(dict(best.command), best.source, trace)
    return Outcome(_blend(live, weights, set(spec.angles)), "", trace)


_SOURCE = operator.attrgetter("source")


def _best(live: list[Action]) -> Action | None:
    """The highest intentionality; ties go to the smallest name. ``live`` is sorted by name,
    so the first of the highest wins (NaN intentionalities take the general comparison)."""
    if not live:
        return None
    best = live[0]
    top = best.intentionality
    for a in live:
        i = a.intentionality
        if i != i:
            return max(live, key=lambda a: (a.intentionality, _neg(a.source)))
        if i > top:
            best, top = a, i
    return best


def _neg(name: str) -> tuple[int, ...]:
    # max() with ties on intentionality must pick the smallest name
    return tuple(-ord(c) for c in name)


def _weights(live: list[Action], mode: Mode, best: Action | None = None) -> dict[str, float]:
    if not live:
        return {}
    if mode == "select":
        if best is None:
            best = _best(live)
        return {a.source: 1.0 if a is best else 0.0 for a in live}
    total = sum(a.intentionality for a in live)
    return {a.source: a.intentionality / total for a in live}


def _blend(live: list[Action], weights: dict[str, float], angles: set[str]) -> Command:
    keys = sorted({k for a in live for k in a.command})
    out: Command = {}
    for k in keys:
        having = [(weights[a.source], a.command[k]) for a in live if k in a.command]
        wsum = sum(w for w, _ in having)
        if k in angles:
            s = sum(w * math.sin(v) for w, v in having)
            c = sum(w * math.cos(v) for w, v in having)
            out[k] = math.atan2(s, c)
        else:
            out[k] = sum(w * v for w, v in having) / wsum
    return out


class ActionIntegrator(Actor):
    kind: ClassVar[Kind] = Kind.INTEGRATOR
    Params: ClassVar[type[Any]] = IntegratorParams
    base_rate_hz: ClassVar[float] = 100.0
    # optional: a swarm may start with no plan and create them as it goes
    input_ports: ClassVar[tuple[InputPort, ...]] = (optional(ACTIONS),)

    @classmethod
    def ports(cls, params: Any) -> tuple[tuple[InputPort, ...], tuple[Topic[Any], ...]]:
        """One command and one trace per configured channel."""
        names = sorted(params.channels)
        return cls.input_ports, (*(command_channel(n) for n in names),
                                 *(TRACES.named(n) for n in names))

    async def on_start(self) -> None:
        self.params: IntegratorParams
        self._actions = self.stream(ACTIONS, maxsize=4096, overflow=Overflow.DROP_OLDEST)
        #: channel -> source -> its latest action (in force until it expires)
        self._latest: dict[str, dict[str, Action]] = {n: {} for n in self.params.channels}
        bus = self.ctx.bus
        #: per configured channel, in the config's order: what a cycle needs of it
        self._lanes = [(n, spec, self._latest[n], bus.key(Category.COMMAND, n),
                        bus.key(Category.TRACE, n))
                       for n, spec in self.params.channels.items()]
        self.rejected = 0

    async def step(self) -> None:
        latest = self._latest
        for a in self._actions.drain():
            bids = latest.get(a.channel)
            if bids is None or not _finite(a):
                self.rejected += 1
                continue
            bids[a.source] = a
        now = self.now
        threshold = self.params.threshold
        publish = self.ctx.bus.publish
        for channel, spec, bids, command_key, trace_key in self._lanes:
            if not bids:
                continue
            out = integrate(bids.values(), spec, threshold, now)
            if out.command is not None:
                sources = (out.winner,) if out.winner else tuple(
                    e.source for e in out.entries if e.weight > 0)
                publish(command_key, ChannelCommand(channel, out.command, now, sources))
            publish(trace_key, IntegratorTrace(channel, spec.mode, now, out.entries,
                                               out.command or {}, out.winner))
            for source in [s for s, a in bids.items() if a.stamp + a.ttl < now]:
                del bids[source]


def _finite(a: Action) -> bool:
    isfinite = math.isfinite
    if not (isfinite(a.intentionality) and isfinite(a.stamp) and isfinite(a.ttl)):
        return False
    for v in a.command.values():  # noqa: SIM110 - a loop: all() over a generator costs more
        if not isfinite(v):
            return False
    return True
