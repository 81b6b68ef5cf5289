"""Typed messages: small frozen records with a type id and a version.

A message class is declared like a frozen dataclass and decorated with ``@message``;
the decorator makes it a frozen ``msgspec.Struct`` (tagged ``_t`` = its type id), which
is ~9x cheaper to build than a frozen dataclass and which the codec decodes straight from
msgpack without an intermediate map (decision 0161). A message's fields are
``message_fields(cls)``; the struct's one extra field, ``_v`` (its version, always the
class's), is the wire's version key and no field of the message.
A published message is shared, not copied: the in-process bus hands the same
object to every subscriber and recorders encode it a little later, so its
arrays must not be changed after publishing (publish a new array instead).
Which types a node understands is a ``MessageRegistry`` value built at start-up
(core types plus those the application lists under the ``eica.messages`` entry
point); there is no global table that imports can change.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import TYPE_CHECKING, Any, ClassVar, Literal, TypeVar, dataclass_transform

import msgspec

if TYPE_CHECKING:
    import numpy as np
else:
    class _Numpy:
        """numpy for the annotations below, imported when they are first resolved (the
        codec's decoder does): the router and the launcher import the message types,
        never an array."""

        def __getattr__(self, name: str) -> Any:
            import numpy

            return getattr(numpy, name)

    np = _Numpy()

T = TypeVar("T")

VERSION_FIELD = "_v"  # the wire's version key, a (last, defaulted) field of every message


class Message:
    """Base of every message; subclasses come from ``@message``."""

    __slots__ = ()
    type_id: ClassVar[str] = ""
    version: ClassVar[int] = 1


class _Struct(msgspec.Struct, Message, frozen=True, gc=False):
    """What ``@message`` classes really derive from. ``gc=False``: a message holds no
    reference cycles (frozen, made of numbers, strings, tuples, dicts and arrays), so the
    collector never needs to walk the thousands alive in queues and recorders."""


def _is_classvar(hint: Any) -> bool:
    if isinstance(hint, str):
        return hint.startswith(("ClassVar", "typing.ClassVar"))
    return getattr(hint, "__origin__", None) is ClassVar or hint is ClassVar


_NOT_COPIED = frozenset({"__annotations__", "__dict__", "__weakref__", "__slots__",
                         "__module__", "__qualname__", "__orig_bases__"})


@dataclass_transform(frozen_default=True)
def message(type_id: str, version: int = 1) -> Callable[[type[T]], type[T]]:
    """Make ``cls`` a frozen message struct with a stable type id (and version)."""

    def wrap(cls: type[T]) -> type[T]:
        namespace = {k: v for k, v in vars(cls).items() if k not in _NOT_COPIED}
        fields: list[tuple[str, Any] | tuple[str, Any, Any]] = []
        for name, hint in vars(cls).get("__annotations__", {}).items():
            if _is_classvar(hint):
                continue
            if name in namespace:  # a default
                fields.append((name, hint, namespace.pop(name)))
            else:
                fields.append((name, hint))
        if any(name == VERSION_FIELD for name, *_ in fields):
            raise TypeError(f"{cls.__name__}: {VERSION_FIELD!r} is the version's key")
        fields.append((VERSION_FIELD, Literal[version], version))
        namespace.update(type_id=type_id, version=version)
        bases = tuple(b for b in cls.__bases__ if b is not Message) or (_Struct,)
        if not any(issubclass(b, _Struct) for b in bases):
            raise TypeError(f"{cls.__name__} must derive from Message")
        made = msgspec.defstruct(
            cls.__name__, fields, bases=bases, module=cls.__module__, namespace=namespace,
            tag_field="_t", tag=type_id, frozen=True, gc=False, forbid_unknown_fields=True)
        made.__qualname__ = cls.__qualname__
        return made  # type: ignore[return-value]

    return wrap


def message_fields(cls: type[Message] | Message) -> tuple[str, ...]:
    """The names of a message's fields, in order (without the version key)."""
    names: tuple[str, ...] = cls.__struct_fields__  # type: ignore[union-attr]
    return names[:-1] if names and names[-1] == VERSION_FIELD else names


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
    """Which message types a node knows, by type id.

    ``with_plugins`` adds the ``eica.messages`` entry points unloaded: each is imported
    when a type id it may hold is first looked up (the one named like the id's prefix,
    "gaze.HeadPose" -> "gaze", then all), or when the registry is iterated. A node
    imports only the applications whose messages it meets (a gaze package brings numpy).
    """

    def __init__(self, types: Iterable[type[Message]] = CORE_MESSAGES) -> None:
        self._by_id: dict[str, type[Message]] = {}
        self._unloaded: dict[str, Any] = {}  # entry point name -> entry point
        self.revision = 0  # counts additions: a codec rebuilds its decoder when it moved
        for cls in types:
            self.add(cls)

    def add(self, cls: type[Message]) -> None:
        if not cls.type_id:
            raise TypeError(f"{cls.__name__} is not decorated with @message")
        known = self._by_id.get(cls.type_id)
        if known is not None and known is not cls:
            raise ValueError(f"type id {cls.type_id!r} is taken by {known.__qualname__}")
        if known is None:
            self._by_id[cls.type_id] = cls
            self.revision += 1

    def get(self, type_id: str) -> type[Message] | None:
        cls = self._by_id.get(type_id)
        if cls is None and self._unloaded:
            self._load(self._unloaded.get(type_id.partition(".")[0]))
            cls = self._by_id.get(type_id)
            if cls is None:
                self._load_all()
                cls = self._by_id.get(type_id)
        return cls

    def loaded(self) -> tuple[type[Message], ...]:
        """The types known so far, without loading any entry point."""
        return tuple(self._by_id.values())

    def _load(self, ep: Any) -> None:
        if ep is None or self._unloaded.pop(ep.name, None) is None:
            return
        for extra in ep.load():
            self.add(extra)

    def _load_all(self) -> None:
        for ep in list(self._unloaded.values()):
            self._load(ep)

    def __iter__(self) -> Any:
        self._load_all()
        return iter(self._by_id.values())

    def __len__(self) -> int:
        self._load_all()
        return len(self._by_id)

    @classmethod
    def with_plugins(cls) -> MessageRegistry:
        """Core types plus every tuple listed under the ``eica.messages`` entry point."""
        from . import plugins

        registry = cls()
        registry._unloaded = {ep.name: ep for ep in plugins.of("eica.messages")}
        return registry
