"""eica-async: an asyncio runtime for the EICA robot-control architecture.

The public face. What an actor, a config or a program that runs a swarm needs is here;
the rest of the public API is in four modules, each for one kind of user:

- ``eica_async.record``: recordings (write, read, replay, compare);
- ``eica_async.commands``: for command plugins (the ``eica.commands`` entry point);
- ``eica_async.lowlevel``: for writing a transport or a benchmark;
- ``eica_async.native``: the compiled kernels.

Everything under a leading underscore (``eica_async._core``, ``eica_async._cli``,
``eica_async.record._recording`` ...) is private and may change; ``actors/`` and
``transports/`` import only the public names (tests/test_import_rules.py).
"""

import sys as _sys

if "structlog" not in _sys.modules and "rich" not in _sys.modules:
    # structlog imports rich (for tracebacks on a terminal) when it is installed: a
    # quarter of a second of CPU in every node, router and launcher. Hidden while
    # structlog loads (it formats tracebacks plainly then); rich stays importable.
    _sys.modules["rich"] = None  # type: ignore[assignment]
    try:
        import structlog as _structlog  # noqa: F401
    finally:
        del _sys.modules["rich"]

from ._core.actor import Actor, ActorContext, InputPort, Kind, NoParams
from ._core.bus import Bus, Overflow, Slot, Stream
from ._core.clock import Clock, FollowedClock, RealClock, VirtualClock
from ._core.codec import Codec, Limits
from ._core.config import ActorSpec, SwarmConfig, config_from_mapping, load_config
from ._core.errors import (
    ClosedError,
    CodecError,
    ConfigError,
    EicaError,
    EscalationError,
    InvalidParameter,
    MessageTooLarge,
    PermissionDenied,
    TransportError,
    UnknownMessageType,
    require,
)
from ._core.executer import Executer
from ._core.integrator import ActionIntegrator, ChannelSpec, integrate
from ._core.kinds import MotorPlan, Process, Reflex
from ._core.messages import (
    Action,
    ActorStatus,
    ArraySample,
    ChannelCommand,
    ClockTick,
    Command,
    CreateComponent,
    DropComponent,
    EStop,
    EStopReset,
    IntegratorTrace,
    Message,
    MessageRegistry,
    ReflexAction,
    SafeStop,
    Sample,
    SetAttentionality,
    SetIntentionality,
    ShiftIntentionality,
    TraceEntry,
    message,
)
from ._core.node import Node
from ._core.paths import ConfigPath, FileOrName
from ._core.registry import ComponentRegistry
from ._core.runner import run
from ._core.schema import build
from ._core.swarm import make_node
from ._core.topics import Category, OptionalInput, QoS, Topic, channel, optional
from ._core.transport import Transport, TransportStats

__all__ = [
    "Action",
    "ActionIntegrator",
    "Actor",
    "ActorContext",
    "ActorSpec",
    "ActorStatus",
    "ArraySample",
    "Bus",
    "Category",
    "ChannelCommand",
    "ChannelSpec",
    "Clock",
    "ClockTick",
    "ClosedError",
    "Codec",
    "CodecError",
    "Command",
    "ComponentRegistry",
    "ConfigError",
    "ConfigPath",
    "CreateComponent",
    "DropComponent",
    "EStop",
    "EStopReset",
    "EicaError",
    "EscalationError",
    "Executer",
    "FileOrName",
    "FollowedClock",
    "InputPort",
    "IntegratorTrace",
    "InvalidParameter",
    "Kind",
    "Limits",
    "Message",
    "MessageRegistry",
    "MessageTooLarge",
    "MotorPlan",
    "NoParams",
    "Node",
    "OptionalInput",
    "Overflow",
    "PermissionDenied",
    "Process",
    "QoS",
    "RealClock",
    "Reflex",
    "ReflexAction",
    "SafeStop",
    "Sample",
    "SetAttentionality",
    "SetIntentionality",
    "ShiftIntentionality",
    "Slot",
    "Stream",
    "SwarmConfig",
    "Topic",
    "TraceEntry",
    "Transport",
    "TransportError",
    "TransportStats",
    "UnknownMessageType",
    "VirtualClock",
    "build",
    "channel",
    "config_from_mapping",
    "integrate",
    "load_config",
    "make_node",
    "message",
    "optional",
    "require",
    "run",
]
