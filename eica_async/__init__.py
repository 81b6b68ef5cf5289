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

import typing as _typing

from ._core.lazy import lazy_names as _lazy_names

# Names load on first use (PEP 562): `eica router`, `eica launch` or a node that runs
# no actor with arrays must not import every module of the runtime (numpy, the
# scheduler, the integrator...) before it can start; `import eica_async` stays cheap.
_WHERE = {
    "Action": "_core.messages",
    "ActionIntegrator": "_core.integrator",
    "Actor": "_core.actor",
    "ActorContext": "_core.actor",
    "ActorSpec": "_core.config",
    "ActorStatus": "_core.messages",
    "ArraySample": "_core.messages",
    "Bus": "_core.bus",
    "Category": "_core.topics",
    "ChannelCommand": "_core.messages",
    "ChannelSpec": "_core.config",
    "Clock": "_core.clock",
    "ClockTick": "_core.messages",
    "ClosedError": "_core.errors",
    "Codec": "_core.codec",
    "CodecError": "_core.errors",
    "Command": "_core.messages",
    "ComponentRegistry": "_core.registry",
    "ConfigError": "_core.errors",
    "ConfigPath": "_core.paths",
    "CreateComponent": "_core.messages",
    "DropComponent": "_core.messages",
    "EStop": "_core.messages",
    "EStopReset": "_core.messages",
    "EicaError": "_core.errors",
    "EscalationError": "_core.errors",
    "Executer": "_core.executer",
    "FileOrName": "_core.paths",
    "FollowedClock": "_core.clock",
    "InputPort": "_core.actor",
    "IntegratorTrace": "_core.messages",
    "InvalidParameter": "_core.errors",
    "Kind": "_core.actor",
    "Limits": "_core.codec",
    "Message": "_core.messages",
    "MessageRegistry": "_core.messages",
    "MessageTooLarge": "_core.errors",
    "MotorPlan": "_core.kinds",
    "NoParams": "_core.actor",
    "Node": "_core.node",
    "OptionalInput": "_core.topics",
    "Overflow": "_core.bus",
    "PermissionDenied": "_core.errors",
    "Process": "_core.kinds",
    "QoS": "_core.topics",
    "RealClock": "_core.clock",
    "Reflex": "_core.kinds",
    "ReflexAction": "_core.messages",
    "SafeStop": "_core.messages",
    "Sample": "_core.messages",
    "SetAttentionality": "_core.messages",
    "SetIntentionality": "_core.messages",
    "ShiftIntentionality": "_core.messages",
    "Slot": "_core.bus",
    "Stream": "_core.bus",
    "SwarmConfig": "_core.config",
    "Topic": "_core.topics",
    "TraceEntry": "_core.messages",
    "Transport": "_core.transport",
    "TransportError": "_core.errors",
    "TransportStats": "_core.transport",
    "UnknownMessageType": "_core.errors",
    "VirtualClock": "_core.clock",
    "build": "_core.schema",
    "channel": "_core.topics",
    "config_from_mapping": "_core.config",
    "get_logger": "_core.logs",
    "integrate": "_core.integrator",
    "load_config": "_core.config",
    "make_node": "_core.swarm",
    "message": "_core.messages",
    "message_fields": "_core.messages",
    "optional": "_core.topics",
    "require": "_core.errors",
    "run": "_core.runner",
}

if _typing.TYPE_CHECKING:
    from ._core.actor import Actor, ActorContext, InputPort, Kind, NoParams
    from ._core.bus import Bus, Overflow, Slot, Stream
    from ._core.clock import Clock, FollowedClock, RealClock, VirtualClock
    from ._core.codec import Codec, Limits
    from ._core.config import ActorSpec, ChannelSpec, SwarmConfig, config_from_mapping, load_config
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
    from ._core.integrator import ActionIntegrator, integrate
    from ._core.kinds import MotorPlan, Process, Reflex
    from ._core.logs import get_logger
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
        message_fields,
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
    "get_logger",
    "integrate",
    "load_config",
    "make_node",
    "message",
    "message_fields",
    "optional",
    "require",
    "run",
]


__getattr__, __dir__ = _lazy_names(__name__, _WHERE, __all__)
