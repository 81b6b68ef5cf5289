"""Every message type round-trips; hostile payloads are rejected fast, never crash."""

from __future__ import annotations

import tracemalloc
import types
import typing
from typing import Any

import msgpack
import numpy as np
import pytest

from eica_async import (
    Action,
    Codec,
    CodecError,
    Message,
    MessageRegistry,
    MessageTooLarge,
    UnknownMessageType,
    message,
    message_fields,
)

REGISTRY = MessageRegistry.with_plugins()


def sample(hint: Any, depth: int = 0) -> Any:
    """A non-trivial value of the given field type."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is float:
        return 1.25
    if hint is int:
        return 7
    if hint is str:
        return "näme"
    if hint is bool:
        return True
    if hint is bytes:
        return b"\x00\xff"
    if hint is Any:
        return {"k": [1, 2.5, "x"]}
    if hint is np.ndarray:
        return np.arange(12, dtype=np.float32).reshape(3, 4)
    if isinstance(hint, type) and issubclass(hint, Message):
        return build(hint, depth + 1)
    if origin in (typing.Union, types.UnionType):
        return sample(next(a for a in args if a is not type(None)), depth)
    if origin is dict:
        return {"a": sample(args[1], depth), "b": sample(args[1], depth)}
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return (sample(args[0], depth), sample(args[0], depth))
        return tuple(sample(a, depth) for a in args)
    if origin is list:
        return [sample(args[0], depth)]
    raise AssertionError(f"no sample for {hint!r}")


def build(cls: type[Message], depth: int = 0) -> Message:
    hints = typing.get_type_hints(cls)
    return cls(**{name: sample(hints[name], depth) for name in message_fields(cls)})


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    if isinstance(a, Message):
        return type(a) is type(b) and all(
            _equal(getattr(a, n), getattr(b, n)) for n in message_fields(a))
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_equal(x, y) for x, y in zip(a, b, strict=True))
    return bool(a == b)


@pytest.mark.parametrize("cls", list(REGISTRY), ids=lambda c: c.type_id)
def test_every_message_type_round_trips(cls: type[Message]) -> None:
    codec = Codec(REGISTRY)
    msg = build(cls)
    back = codec.decode(codec.encode(msg))
    assert _equal(msg, back)


def test_payload_is_plain_msgpack_readable_by_anyone() -> None:
    data = Codec().encode(Action("head", {"yaw": 0.5}, "plan", 0.7, 1.0, 0.2))
    plain = msgpack.unpackb(data)
    assert plain["_t"] == "eica.Action" and plain["command"] == {"yaw": 0.5}


HOSTILE = {
    "array32 header claiming 2^32 elements": b"\xdd\xff\xff\xff\xff",
    "map32 header claiming 2^32 pairs": b"\xdf\xff\xff\xff\xff",
    "2000-deep nesting": b"\x91" * 2000 + b"\xc0",
    "truncated": Codec().encode(Action("h", {}, "s", 0.0, 0.0, 0.0))[:-3],
    "not a map": msgpack.packb([1, 2, 3]),
    "empty": b"",
    "unknown ext type": msgpack.packb(msgpack.ExtType(42, b"xx")),
    "ndarray ext with bad shape": msgpack.packb(
        {"_t": "eica.ArraySample", "_v": 1, "stamp": 0.0,
         "data": msgpack.ExtType(1, msgpack.packb(["<f8", [1000, 1000], b"\x00" * 8]))}),
    "object dtype": msgpack.packb(
        {"_t": "eica.ArraySample", "_v": 1, "stamp": 0.0,
         "data": msgpack.ExtType(1, msgpack.packb(["|O", [1], b"\x00" * 8]))}),
    "trailing bytes": Codec().encode(Action("h", {}, "s", 0.0, 0.0, 0.0)) + b"\x00",
}


@pytest.mark.parametrize("payload", list(HOSTILE.values()), ids=list(HOSTILE))
def test_hostile_payloads_are_rejected_without_allocating_their_claims(payload: bytes) -> None:
    # A header claiming 2^32 items must be refused before anything that size is allocated;
    # the peak of Python's allocators says so on a loaded machine, where a time bound would not.
    codec = Codec()
    tracemalloc.start()
    try:
        with pytest.raises(CodecError):
            codec.decode(payload)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert peak < 1 << 20


def _action_map(**override: Any) -> bytes:
    base: dict[str, Any] = {"_t": "eica.Action", "_v": 1, "channel": "head",
                            "command": {"yaw": 1.0}, "source": "p", "intentionality": 0.5,
                            "stamp": 0.0, "ttl": 1.0}
    base.update(override)
    return msgpack.packb({k: v for k, v in base.items() if v is not ...})


@pytest.mark.parametrize(("override", "error"), [
    ({"intentionality": "high"}, "intentionality"),
    ({"command": {"yaw": "left"}}, "command"),
    ({"command": [1.0]}, "command"),
    ({"channel": 3}, "channel"),
    ({"ttl": True}, "ttl"),
    ({"ttl": ...}, "missing"),
    ({"extra": 1}, "unknown field `extra`"),
    ({"_v": 99}, "version"),
])
def test_wrong_field_types_are_named(override: dict[str, Any], error: str) -> None:
    with pytest.raises(CodecError, match=error):
        Codec().decode(_action_map(**override))


def test_unknown_type_id() -> None:
    with pytest.raises(UnknownMessageType):
        Codec().decode(msgpack.packb({"_t": "evil.Import", "_v": 1, "path": "os:system"}))


def test_oversized_payload() -> None:
    from eica_async import Limits

    codec = Codec(limits=Limits(max_bytes=1000))
    with pytest.raises(MessageTooLarge):
        codec.decode(b"\x00" * 1001)


def test_an_application_type_loads_on_first_sight() -> None:
    from actors.gaze.messages import Flag

    registry = MessageRegistry.with_plugins()
    assert Flag not in registry.loaded()  # the gaze entry point is not loaded yet
    back = Codec(registry).decode(Codec(REGISTRY).encode(Flag(1.0, True, 0.5)))
    assert back == Flag(1.0, True, 0.5) and Flag in registry.loaded()


_NO_ARRAYS = """
import sys
from eica_async._core.codec import Codec
from eica_async._core.messages import Action, MessageRegistry
codec = Codec(MessageRegistry.with_plugins())
msg = Action("head", {"yaw": 0.5}, "plan", 0.7, 1.0, 0.2)
assert codec.decode(codec.encode(msg)) == msg
print("numpy" in sys.modules)
back = codec.decode(bytes.fromhex(sys.argv[1]))
print("numpy" in sys.modules, type(back).__name__, back.data.tolist())
"""


def test_a_process_that_meets_no_array_never_imports_numpy() -> None:
    """numpy is a fifth of a node's start: it comes with the first array, not before."""
    import subprocess
    import sys

    from eica_async import ArraySample

    arrays = Codec().encode(ArraySample(1.0, np.arange(3.0)))
    done = subprocess.run([sys.executable, "-c", _NO_ARRAYS, arrays.hex()],
                          capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.split("\n")[:2] == ["False", "True ArraySample [0.0, 1.0, 2.0]"]


def test_message_classes_are_frozen_structs_with_the_declared_fields() -> None:
    msg = Action("head", {"yaw": 0.5}, "plan", 0.7, 1.0, 0.2)
    assert message_fields(Action) == ("channel", "command", "source", "intentionality",
                                      "stamp", "ttl")
    assert msg == Action(channel="head", command={"yaw": 0.5}, source="plan",
                         intentionality=0.7, stamp=1.0, ttl=0.2)
    assert isinstance(msg, Message) and Action.type_id == "eica.Action"
    with pytest.raises(AttributeError):
        msg.channel = "eyes"  # type: ignore[misc]

    class Bad(Message):
        _v: int

    with pytest.raises(TypeError, match="version"):
        message("test.Bad")(Bad)
