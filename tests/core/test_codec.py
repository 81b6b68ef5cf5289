"""Every message type round-trips; hostile payloads are rejected fast, never crash."""

from __future__ import annotations

import dataclasses
import time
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
    return cls(**{f.name: sample(hints[f.name], depth)  # type: ignore[call-arg]
                  for f in dataclasses.fields(cls)})  # type: ignore[arg-type]


def _equal(a: Any, b: Any) -> bool:
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    if dataclasses.is_dataclass(a):
        return type(a) is type(b) and all(
            _equal(getattr(a, f.name), getattr(b, f.name)) for f in dataclasses.fields(a))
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
def test_hostile_payloads_are_rejected_fast(payload: bytes) -> None:
    t0 = time.perf_counter()
    with pytest.raises(CodecError):
        Codec().decode(payload)
    assert time.perf_counter() - t0 < 0.5  # generous: it must not try to allocate 2^32 items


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
    ({"extra": 1}, "unexpected"),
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
