"""eica-async: an asyncio runtime for the EICA robot-control architecture.

The public face; implementation lives in one module per concept.
"""

import importlib as _importlib
import sys as _sys
import typing as _typing

if "structlog" not in _sys.modules and "rich" not in _sys.modules:
    # structlog imports rich (for tracebacks on a terminal) when it is installed: a
    # quarter of a second of CPU in every node, router and launcher. Hidden while
    # structlog loads (it formats tracebacks plainly then); rich stays importable.
    _sys.modules["rich"] = None  # type: ignore[assignment]
    try:
        import structlog as _structlog  # noqa: F401
    finally:
        del _sys.modules["rich"]

# Names load on first use (PEP 562): `eica router`, `eica launch` or a node that runs
# no actor with arrays must not import every module of the runtime (numpy, the
# scheduler, the integrator...) before it can start; `import eica_async` stays cheap.
_WHERE = {
    "Action": "messages",
    "ActionIntegrator": "integrator",
    "Actor": "actor",
    "ActorContext": "actor",
    "ActorSpec": "config",
    "ActorStatus": "messages",
    "ArraySample": "messages",
    "Bus": "bus",
    "Category": "topics",
    "ChannelCommand": "messages",
    "ChannelSpec": "config",
    "Clock": "clock",
    "ClockTick": "messages",
    "ClosedError": "errors",
    "Codec": "codec",
    "CodecError": "errors",
    "Command": "messages",
    "ComponentRegistry": "registry",
    "ConfigError": "errors",
    "ConfigPath": "paths",
    "CreateComponent": "messages",
    "DropComponent": "messages",
    "EStop": "messages",
    "EStopReset": "messages",
    "EicaError": "errors",
    "EscalationError": "errors",
    "Executer": "executer",
    "FileOrName": "paths",
    "FollowedClock": "clock",
    "InputPort": "actor",
    "IntegratorTrace": "messages",
    "Kind": "actor",
    "Limits": "codec",
    "Message": "messages",
    "MessageRegistry": "messages",
    "MessageTooLarge": "errors",
    "MotorPlan": "kinds",
    "NoParams": "actor",
    "Node": "node",
    "OptionalInput": "topics",
    "Overflow": "bus",
    "PermissionDenied": "errors",
    "Process": "kinds",
    "QoS": "topics",
    "RealClock": "clock",
    "Reflex": "kinds",
    "ReflexAction": "messages",
    "SafeStop": "messages",
    "Sample": "messages",
    "SetAttentionality": "messages",
    "SetIntentionality": "messages",
    "ShiftIntentionality": "messages",
    "Slot": "bus",
    "Stream": "bus",
    "SwarmConfig": "config",
    "Topic": "topics",
    "TraceEntry": "messages",
    "Transport": "transport",
    "TransportError": "errors",
    "TransportStats": "transport",
    "UnknownMessageType": "errors",
    "VirtualClock": "clock",
    "channel": "topics",
    "config_from_mapping": "config",
    "integrate": "integrator",
    "load_config": "config",
    "message": "messages",
    "message_fields": "messages",
    "optional": "topics",
}

if _typing.TYPE_CHECKING:
    from .actor import Actor, ActorContext, InputPort, Kind, NoParams
    from .bus import Bus, Overflow, Slot, Stream
    from .clock import Clock, FollowedClock, RealClock, VirtualClock
    from .codec import Codec, Limits
    from .config import ActorSpec, ChannelSpec, SwarmConfig, config_from_mapping, load_config
    from .errors import (
        ClosedError,
        CodecError,
        ConfigError,
        EicaError,
        EscalationError,
        MessageTooLarge,
        PermissionDenied,
        TransportError,
        UnknownMessageType,
    )
    from .executer import Executer
    from .integrator import ActionIntegrator, integrate
    from .kinds import MotorPlan, Process, Reflex
    from .messages import (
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
    from .node import Node
    from .paths import ConfigPath, FileOrName
    from .registry import ComponentRegistry
    from .topics import Category, OptionalInput, QoS, Topic, channel, optional
    from .transport import Transport, TransportStats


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
    "channel",
    "config_from_mapping",
    "integrate",
    "load_config",
    "message",
    "message_fields",
    "optional",
]


def __getattr__(name: str) -> _typing.Any:
    module = _WHERE.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(_importlib.import_module(f".{module}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
