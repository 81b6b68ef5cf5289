"""The field checks of the codec before it was msgspec (decision 0161), kept as an oracle:
what they accepted, the msgspec decoder must accept too (old recordings stay readable),
and what they refused it must refuse."""

from __future__ import annotations

import types
import typing
from collections.abc import Callable
from typing import Any

import numpy as np

from eica_async import CodecError, Message, MessageRegistry, UnknownMessageType, message_fields

Check = Callable[[Any], Any]


class Oracle:
    def __init__(self, registry: MessageRegistry) -> None:
        self.registry = registry

    def build(self, raw: Any) -> Message:
        if not isinstance(raw, dict):
            raise CodecError(f"payload is a {type(raw).__name__}, not a map")
        type_id = raw.get("_t")
        cls = self.registry.get(type_id) if isinstance(type_id, str) else None
        if cls is None:
            raise UnknownMessageType(f"unknown message type {type_id!r}")
        if raw.get("_v") != cls.version:
            raise CodecError(f"{type_id}: version {raw.get('_v')!r}, expected {cls.version}")
        hints = typing.get_type_hints(cls)
        kwargs = {}
        for name in message_fields(cls):
            if name not in raw:
                raise CodecError(f"{type_id}: field {name!r} missing")
            kwargs[name] = self.check(hints[name])(raw[name])
        if len(raw) != len(kwargs) + 2:
            raise CodecError(f"{type_id}: unexpected fields")
        return cls(**kwargs)

    def check(self, hint: Any) -> Check:
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if hint is Any:
            return lambda v: v
        if hint in _SCALARS:
            return _SCALARS[hint]
        if hint is np.ndarray:
            return _ndarray
        if isinstance(hint, type) and issubclass(hint, Message):
            return self.build
        if origin in (typing.Union, types.UnionType):
            return _union([self.check(a) for a in args])
        if origin is dict:
            key, value = self.check(args[0]), self.check(args[1])
            return lambda v: ({key(k): value(x) for k, x in v.items()} if isinstance(v, dict)
                              else _fail("a map", v))
        if origin is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                each = self.check(args[0])
                return lambda v: (tuple(each(x) for x in v) if isinstance(v, list | tuple)
                                  else _fail("an array", v))
            checks = [self.check(a) for a in args]
            return lambda v: (tuple(c(x) for c, x in zip(checks, v, strict=True))
                              if isinstance(v, list | tuple) and len(v) == len(checks)
                              else _fail(f"an array of {len(checks)}", v))
        raise TypeError(f"no oracle check for field type {hint!r}")


def _fail(what: str, v: Any) -> Any:
    raise CodecError(f"expected {what}, got {type(v).__name__}")


def _float(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, float | int):
        _fail("a number", v)
    return float(v)


def _int(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        _fail("an integer", v)
    return int(v)


def _typed(kind: type) -> Check:
    return lambda v: v if type(v) is kind else _fail(kind.__name__, v)


def _none(v: Any) -> None:
    if v is not None:
        _fail("nil", v)


def _ndarray(v: Any) -> np.ndarray:
    return v if isinstance(v, np.ndarray) else _fail("an ndarray", v)


def _union(checks: list[Check]) -> Check:
    def check(v: Any) -> Any:
        for c in checks:
            try:
                return c(v)
            except CodecError:
                continue
        _fail("an alternative", v)

    return check


_SCALARS: dict[Any, Check] = {float: _float, int: _int, str: _typed(str), bool: _typed(bool),
                              bytes: _typed(bytes), type(None): _none}
