"""Key expressions: ``eica/<robot>/<category>/<name>``.

The category decides the quality of service a message travels with, so that
reflexes and control overtake sensor floods on every transport.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from enum import Enum, StrEnum
from typing import Any, Generic, TypeVar

from .messages import (
    Action,
    ActorStatus,
    ChannelCommand,
    EStop,
    EStopReset,
    IntegratorTrace,
    ReflexAction,
    SafeStop,
)

PREFIX = "eica"

#: in a topic's name, stands for the name of the actor that publishes or reads it
ACTOR = "{actor}"


class QoS(Enum):
    """Delivery class: priority and what happens under congestion."""

    SENSOR = "sensor"    # low priority, dropped (and counted) under congestion
    DEFAULT = "default"  # data priority, blocks
    CONTROL = "control"  # high priority, express, blocks
    REFLEX = "reflex"    # highest priority, express, blocks


class Category(StrEnum):
    SENSOR = "sensor"      # raw inputs (markers, sound, annotations)
    PERCEPT = "percept"    # perception processes' outputs
    CONTROL = "control"    # attentionality, intentionality, create, drop
    ACTION = "action"      # motor plan -> integrator
    COMMAND = "command"    # integrator -> executer
    REFLEX = "reflex"      # reflex -> executer (priority path)
    SAFETY = "safety"      # e-stop, reset, safe stop
    STATE = "state"        # joint states, head pose
    TRACE = "trace"        # integrator traces
    STATUS = "status"      # actor health
    CLOCK = "clock"        # replay time
    ALIVE = "alive"        # liveliness tokens, one per actor


QOS_BY_CATEGORY: dict[Category, QoS] = {
    Category.SENSOR: QoS.SENSOR,
    Category.PERCEPT: QoS.DEFAULT,
    Category.CONTROL: QoS.CONTROL,
    Category.ACTION: QoS.DEFAULT,
    Category.COMMAND: QoS.CONTROL,
    Category.REFLEX: QoS.REFLEX,
    Category.SAFETY: QoS.REFLEX,
    Category.STATE: QoS.SENSOR,
    Category.TRACE: QoS.DEFAULT,
    Category.STATUS: QoS.DEFAULT,
    Category.CLOCK: QoS.CONTROL,
    Category.ALIVE: QoS.CONTROL,
}


M = TypeVar("M")


@dataclasses.dataclass(frozen=True, slots=True)
class Topic(Generic[M]):
    """A typed topic: ``eica/<robot>/<category>/<name>`` carrying ``msg_type``.

    Each package declares its topics once (``actors/gaze/topics.py``...) and actors name
    them by import, so a misspelt topic is an ImportError and a wrong message type a mypy
    error; the graph check at load (``eica_async._core.graph``) compares producers and consumers.
    ``name`` may be a wildcard (``*``, ``**``, for inputs) or contain ``{actor}``, the
    publishing actor's own name (``action/{actor}``). The category decides the QoS, so no
    two publishers of one key can disagree on it.
    """

    category: Category
    name: str
    #: a Message class, or a union of them (``EStop | EStopReset``) for an input
    msg_type: type[M]
    #: one line for ``eica graph`` and the docs
    doc: str = ""

    def __post_init__(self) -> None:
        if not self.name or self.name.startswith("/") or self.name.endswith("/"):
            raise ValueError(f"a topic name without leading or trailing '/': {self.name!r}")
        if not message_types(self.msg_type):
            raise TypeError(f"{self}: msg_type must be a class or a union of classes")

    @property
    def qos(self) -> QoS:
        return QOS_BY_CATEGORY[self.category]

    @property
    def path(self) -> str:
        """``<category>/<name>``: the key without the robot's prefix."""
        return f"{self.category.value}/{self.name}"

    def named(self, name: str) -> Topic[M]:
        """The same topic under another name (one of a family such as ``state/<actor>``)."""
        return dataclasses.replace(self, name=name)

    def for_actor(self, actor: str) -> Topic[M]:
        return self if ACTOR not in self.name else self.named(self.name.replace(ACTOR, actor))

    def __str__(self) -> str:
        return f"{self.path} ({' | '.join(t.__name__ for t in message_types(self.msg_type))})"


def message_types(msg_type: Any) -> tuple[type, ...]:
    """The classes a topic's ``msg_type`` stands for (one, or each member of a union)."""
    if isinstance(msg_type, types.UnionType) or typing.get_origin(msg_type) is typing.Union:
        return tuple(t for t in typing.get_args(msg_type) if isinstance(t, type))
    return (msg_type,) if isinstance(msg_type, type) else ()


@dataclasses.dataclass(frozen=True, slots=True)
class OptionalInput(Generic[M]):
    """An input port an actor does without: no producer is no error (``eica graph`` shows
    it dashed)."""

    topic: Topic[M]


def optional(topic: Topic[M]) -> OptionalInput[M]:
    return OptionalInput(topic)


def channel(name: str, doc: str = "") -> Topic[ChannelCommand]:
    """A command channel (``command/<name>``): what the integrator sends the executer, and
    what a motor plan's ``act`` or a reflex's ``react`` names."""
    return Topic(Category.COMMAND, name, ChannelCommand, doc)


# The runtime's own topics (the kinds' implicit ports).
ACTION_OF = Topic(Category.ACTION, ACTOR, Action, "a motor plan's actions, to the integrator")
ACTIONS = Topic(Category.ACTION, "**", Action, "every motor plan's actions")
REFLEX_OF = Topic(Category.REFLEX, ACTOR, ReflexAction,
                  "a reflex's overrides, straight to the executer (the priority path)")
REFLEXES = Topic(Category.REFLEX, "*", ReflexAction, "every reflex's overrides")
COMMANDS = Topic(Category.COMMAND, "*", ChannelCommand, "the integrator's command per channel")
TRACES = Topic(Category.TRACE, "*", IntegratorTrace, "why the integrator chose each command")
SAFETY = Topic(Category.SAFETY, "*", EStop | EStopReset | SafeStop,  # type: ignore[arg-type]
               "e-stop, reset and safe-stop requests (eica estop, an escalating node)")
STATUS = Topic(Category.STATUS, "*", ActorStatus, "each actor's health (eica status)")


def key(robot: str, category: Category | str, name: str) -> str:
    cat = category.value if isinstance(category, Category) else category
    return f"{PREFIX}/{robot}/{cat}/{name}"


def category_of(key_str: str) -> Category | None:
    parts = key_str.split("/")
    if len(parts) < 4 or parts[0] != PREFIX:
        return None
    try:
        return Category(parts[2])
    except ValueError:
        return None


def qos_of(key_str: str) -> QoS:
    cat = category_of(key_str)
    return QOS_BY_CATEGORY[cat] if cat is not None else QoS.DEFAULT


def intersects(keyexpr: str, key_str: str) -> bool:
    """Whether the concrete key ``key_str`` matches ``keyexpr`` (zenoh's ``*`` and ``**``)."""
    return _match(keyexpr.split("/"), key_str.split("/"))


def overlaps(a: str, b: str) -> bool:
    """Whether two key expressions (both may hold ``*`` and ``**``) share a concrete key."""
    return _overlap(tuple(a.split("/")), tuple(b.split("/")))


def _overlap(a: tuple[str, ...], b: tuple[str, ...]) -> bool:
    if not a or not b:
        return all(p == "**" for p in a + b)
    if a[0] == "**":
        return _overlap(a[1:], b) or _overlap(a, b[1:])
    if b[0] == "**":
        return _overlap(a, b[1:]) or _overlap(a[1:], b)
    if a[0] == "*" or b[0] == "*" or a[0] == b[0]:
        return _overlap(a[1:], b[1:])
    return False


def _match(pat: list[str], parts: list[str]) -> bool:
    if not pat:
        return not parts
    head = pat[0]
    if head == "**":
        return any(_match(pat[1:], parts[i:]) for i in range(len(parts) + 1))
    if not parts:
        return False
    if head == "*" or head == parts[0]:
        return _match(pat[1:], parts[1:])
    return False
