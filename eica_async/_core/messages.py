"""Typed messages: small frozen records with slots, a type id and a version.

A message class is a frozen, slotted dataclass decorated with ``@message``.
A published message is shared, not copied: the in-process bus hands the same
object to every subscriber and recorders encode it a little later, so its
arrays must not be changed after publishing (publish a new array instead).
Which types a node understands is a ``MessageRegistry`` value built at start-up
(core types plus those the application lists under the ``eica.messages`` entry
point); there is no global table that imports can change.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Iterable
from importlib.metadata import entry_points
from typing import Any, ClassVar, TypeVar, dataclass_transform

import numpy as np

T = TypeVar("T")


class Message:
    """Base of every message; subclasses come from ``@message``."""

    __slots__ = ()
    type_id: ClassVar[str] = ""
    version: ClassVar[int] = 1


@dataclass_transform()
def message(type_id: str, version: int = 1) -> Callable[[type[T]], type[T]]:
    """Make ``cls`` a frozen slotted dataclass message with a stable type id."""

    def wrap(cls: type[T]) -> type[T]:
        made = dataclasses.dataclass(frozen=True, slots=True)(cls)
        made.type_id = type_id  # type: ignore[attr-defined]
        made.version = version  # type: ignore[attr-defined]
        _fast_init(made)
        return made

    return wrap


def _fast_init(cls: type[Any]) -> None:
    """Give ``cls`` an ``__init__`` with the same parameters and effect as the frozen
    dataclass's, which sets each slot through its descriptor instead of calling
    ``object.__setattr__`` by name: about half the cost, and messages are built on every
    hot path. Classes with defaults or ``__post_init__`` keep the dataclass's own."""
    fields = dataclasses.fields(cls)
    if hasattr(cls, "__post_init__") or any(
            f.default is not dataclasses.MISSING or f.default_factory is not dataclasses.MISSING
            or not f.init or f.kw_only for f in fields):
        return
    names = [f.name for f in fields]
    if not names:
        return
    env = {f"_set_{n}": getattr(cls, n).__set__ for n in names}
    body = "".join(f"    _set_{n}(self, {n})\n" for n in names)
    exec(f"def __init__(self, {', '.join(names)}):\n{body}", env)
    init = env["__init__"]
    init.__qualname__ = f"{cls.__qualname__}.__init__"
    init.__annotations__ = dict(cls.__init__.__annotations__)
    cls.__init__ = init


Command = dict[str, float]


# --- actions -----------------------------------------------------------------
@message("eica.Action")
class Action(Message):
    """A motor plan's wish for one channel, weighted by the plan's intentionality."""

    channel: str
    command: Command
    source: str
    intentionality: float
    stamp: float
    ttl: float


@message("eica.ReflexAction")
class ReflexAction(Message):
    """A reflex's override of the degrees of freedom it names, for ``hold`` seconds."""

    channel: str
    command: Command
    source: str
    stamp: float
    hold: float


@message("eica.ChannelCommand")
class ChannelCommand(Message):
    """The integrator's one command per channel and cycle, sent to the executer."""

    channel: str
    command: Command
    stamp: float
    sources: tuple[str, ...]


@message("eica.TraceEntry")
class TraceEntry(Message):
    source: str
    intentionality: float
    weight: float
    command: Command
    muted: bool
    expired: bool


@message("eica.IntegratorTrace")
class IntegratorTrace(Message):
    """Why the robot moved: every plan's bid on a channel and what came of it."""

    channel: str
    mode: str
    stamp: float
    entries: tuple[TraceEntry, ...]
    result: Command
    winner: str


# --- control -----------------------------------------------------------------
@message("eica.SetAttentionality")
class SetAttentionality(Message):
    target: str
    value: float
    sender: str


@message("eica.SetIntentionality")
class SetIntentionality(Message):
    target: str
    value: float
    sender: str


@message("eica.ShiftIntentionality")
class ShiftIntentionality(Message):
    """Relative change; relative changes from many processes commute."""

    target: str
    delta: float
    sender: str


@message("eica.CreateComponent")
class CreateComponent(Message):
    """Create a component of a registered kind; never a class path."""

    kind: str
    name: str
    group: str
    params: dict[str, Any]
    attentionality: float
    intentionality: float
    rate_hz: float           # ticks per second at attentionality 1; 0 = the kind's own
    sender: str


@message("eica.DropComponent")
class DropComponent(Message):
    target: str
    sender: str


@message("eica.SafeStop")
class SafeStop(Message):
    """Ask the executers to bring the robot to a safe stop (hold)."""

    reason: str
    stamp: float


@message("eica.EStop")
class EStop(Message):
    """Latched emergency stop; only ``EStopReset`` releases it."""

    reason: str
    stamp: float


@message("eica.EStopReset")
class EStopReset(Message):
    reason: str
    stamp: float


# --- observation -------------------------------------------------------------
@message("eica.ActorStatus")
class ActorStatus(Message):
    name: str
    kind: str
    node: str
    attentionality: float
    intentionality: float
    ticks: int
    overruns: int
    restarts: int
    drops: int
    rejected: int
    rate_hz: float
    stamp: float


@message("eica.NodeStatus")
class NodeStatus(Message):
    """A node's transport counters and control bookkeeping, for ``eica status``.

    Published with the actors' statuses, in real time only: in virtual time the
    counters depend on who listens (a recorder's subscription adds deliveries), so
    they would make a recording differ from its replay without any change in behaviour.
    """

    node: str
    group: str
    transport: str           # the transport's kind ("zenoh", "inproc")
    actors: int
    published: int
    delivered: int
    rejected: int            # payloads that failed to decode (malformed, wrong types, too big)
    gaps: int                # sequence numbers that never arrived (dropped under congestion, lost)
    handoff_overflow: int    # arrived, but the receive queue towards the loop was full
    rejected_control: int    # control messages refused (unknown kind, name in use, bad value)
    repeated_creates: int    # creates for a component already running (no-ops)
    reannounced: int         # creations re-sent to nodes that came back
    counters: dict[str, int]  # every counter the transport keeps (per QoS class, ...)
    stamp: float


@message("eica.Departures")
class Departures(Message):
    """The actors a node saw vanish (their liveliness went) and when, for ``eica status``:
    a group killed outright says nothing itself, its survivors remember. Times are
    wall-clock seconds since the epoch. Real time only, as ``NodeStatus``."""

    node: str
    gone: dict[str, float]
    stamp: float


@message("eica.ExecuterHold")
class ExecuterHold(Message):
    """Whether an executer holds the robot (follows no command) and why, for ``eica
    status``: ``why`` is "" while it follows commands, else e.g. "hold_commander_lost",
    "hold_watchdog", "estop_hold"; ``since`` (wall clock, epoch seconds) is when its
    node's status reporter first saw the hold. Real time only, as ``NodeStatus``."""

    name: str
    why: str
    since: float
    stamp: float


@message("eica.ClockTick")
class ClockTick(Message):
    """Replay time published by a replay source, followed by nodes at a speed factor."""

    time: float
    speed: float


@message("eica.Sample")
class Sample(Message):
    """A generic numeric sample (a sensor value, a percept) with its time."""

    stamp: float
    values: dict[str, float]


@message("eica.ArraySample")
class ArraySample(Message):
    stamp: float
    data: np.ndarray


CORE_MESSAGES: tuple[type[Message], ...] = (
    Action, ReflexAction, ChannelCommand, TraceEntry, IntegratorTrace,
    SetAttentionality, SetIntentionality, ShiftIntentionality, CreateComponent,
    DropComponent, SafeStop, EStop, EStopReset, ActorStatus, NodeStatus, ClockTick, Sample,
    ArraySample, Departures, ExecuterHold,
)


class MessageRegistry:
    """Which message types a node knows, by type id."""

    def __init__(self, types: Iterable[type[Message]] = CORE_MESSAGES) -> None:
        self._by_id: dict[str, type[Message]] = {}
        for cls in types:
            self.add(cls)

    def add(self, cls: type[Message]) -> None:
        if not cls.type_id:
            raise TypeError(f"{cls.__name__} is not decorated with @message")
        known = self._by_id.get(cls.type_id)
        if known is not None and known is not cls:
            raise ValueError(f"type id {cls.type_id!r} is taken by {known.__qualname__}")
        self._by_id[cls.type_id] = cls

    def get(self, type_id: str) -> type[Message] | None:
        return self._by_id.get(type_id)

    def __iter__(self) -> Any:
        return iter(self._by_id.values())

    def __len__(self) -> int:
        return len(self._by_id)

    @classmethod
    def with_plugins(cls) -> MessageRegistry:
        """Core types plus every tuple listed under the ``eica.messages`` entry point."""
        registry = cls()
        for ep in entry_points(group="eica.messages"):
            for extra in ep.load():
                registry.add(extra)
        return registry
