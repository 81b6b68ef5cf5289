"""The one place messages become bytes and bytes become messages.

A payload is a plain msgpack map ``{"_t": type id, "_v": version, field: value...}``
so that any msgpack reader can read it; numpy arrays travel as msgpack ext type 1
holding ``[dtype, shape, raw bytes]``. Decoding enforces size limits and checks
every field's type against the message class, so a hostile payload is an
error (``CodecError``), never a crash.
"""

from __future__ import annotations

import dataclasses
import functools
import types
import typing
from collections.abc import Callable
from typing import Any

import msgpack
import numpy as np

from .errors import CodecError, MessageTooLarge, UnknownMessageType
from .messages import Message, MessageRegistry

NDARRAY_EXT = 1
Check = Callable[[Any], Any]


@dataclasses.dataclass(frozen=True, slots=True)
class Limits:
    """Bounds on what a decoder accepts; a larger payload is rejected whole."""

    max_bytes: int = 8 * 1024 * 1024
    max_items: int = 1_000_000
    max_str: int = 65_536
    max_array_bytes: int = 8 * 1024 * 1024


class Codec:
    """Encode and decode messages; one instance per node (not shared between threads).

    Speed: per message class the codec generates, once, a plain encoder and a
    fast checker that tests each field with exact ``type(v) is T`` tests (what
    msgpack produces for valid payloads). Anything the fast checker does not
    accept outright (an int for a float, a union, a wrong type) goes through
    the general per-field checks, which convert or raise the precise error, so
    the fast path changes only speed, never what is accepted.
    """

    def __init__(self, registry: MessageRegistry | None = None, limits: Limits = Limits()) -> None:
        self.registry = registry if registry is not None else MessageRegistry()
        self.limits = limits
        self._checks: dict[type[Message], tuple[tuple[str, Check], ...]] = {}
        self._fast: dict[str, Callable[[dict[str, Any]], Message | None]] = {}
        # Made once: building the options on every call costs more than the parse.
        self._packer = msgpack.Packer(default=_encode_ext, use_bin_type=True)
        self._unpack = functools.partial(
            msgpack.unpackb, raw=False, strict_map_key=True, ext_hook=self._decode_ext,
            max_str_len=limits.max_str, max_bin_len=limits.max_array_bytes,
            max_array_len=limits.max_items, max_map_len=limits.max_items,
            max_ext_len=limits.max_array_bytes,
        )

    # --- encoding ------------------------------------------------------------
    def encode(self, msg: Message) -> bytes:
        cls = type(msg)
        to_plain = _ENCODERS.get(cls) or _encoder_for(cls)
        try:
            out: bytes = self._packer.pack(to_plain(msg))
        except (TypeError, ValueError, OverflowError) as exc:
            raise CodecError(f"cannot encode {cls.__name__}: {exc}") from exc
        if len(out) > self.limits.max_bytes:
            raise MessageTooLarge(f"{cls.__name__} is {len(out)} bytes")
        return out

    # --- decoding ------------------------------------------------------------
    def decode(self, data: bytes | bytearray | memoryview) -> Message:
        if len(data) > self.limits.max_bytes:
            raise MessageTooLarge(f"payload of {len(data)} bytes > {self.limits.max_bytes}")
        try:
            raw = self._unpack(data)
        except CodecError:
            raise
        except Exception as exc:  # msgpack raises a zoo: ValueError, StackError, ExtraData...
            raise CodecError(f"malformed msgpack: {type(exc).__name__}: {exc}") from exc
        if type(raw) is dict:
            type_id = raw.get("_t")
            fast = self._fast.get(type_id) if type(type_id) is str else None
            if fast is None and type(type_id) is str:
                fast = self._fast_for(type_id)
            if fast is not None:
                msg = fast(raw)
                if msg is not None:
                    return msg
        return self._build(raw)

    def _fast_for(self, type_id: str) -> Callable[[dict[str, Any]], Message | None] | None:
        cls = self.registry.get(type_id)
        if cls is None:
            return None
        fast = self._fast[type_id] = _make_fast_builder(cls, self)
        return fast

    def _build(self, raw: Any) -> Message:
        if not isinstance(raw, dict):
            raise CodecError(f"payload is a {type(raw).__name__}, not a map")
        type_id = raw.get("_t")
        cls = self.registry.get(type_id) if isinstance(type_id, str) else None
        if cls is None:
            raise UnknownMessageType(f"unknown message type {type_id!r}")
        if raw.get("_v") != cls.version:
            raise CodecError(f"{type_id}: version {raw.get('_v')!r}, expected {cls.version}")
        kwargs = {}
        for name, check in self._checks_for(cls):
            if name not in raw:
                raise CodecError(f"{type_id}: field {name!r} missing")
            try:
                kwargs[name] = check(raw[name])
            except CodecError as exc:
                raise CodecError(f"{type_id}.{name}: {exc}") from None
        if len(raw) != len(kwargs) + 2:
            extra = set(raw) - set(kwargs) - {"_t", "_v"}
            raise CodecError(f"{type_id}: unexpected fields {sorted(extra)}")
        return cls(**kwargs)

    def _checks_for(self, cls: type[Message]) -> tuple[tuple[str, Check], ...]:
        checks = self._checks.get(cls)
        if checks is None:
            hints = typing.get_type_hints(cls)
            fields = dataclasses.fields(cls)  # type: ignore[arg-type]
            checks = tuple((f.name, self._check_for(hints[f.name])) for f in fields)
            self._checks[cls] = checks
        return checks

    def _check_for(self, hint: Any) -> Check:
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if hint is Any:
            return _any
        if hint in _SCALARS:
            return _SCALARS[hint]
        if hint is np.ndarray:
            return _ndarray
        if isinstance(hint, type) and issubclass(hint, Message):
            return self._build
        if origin in (typing.Union, types.UnionType):
            return _union([self._check_for(a) for a in args])
        if origin is dict:
            return _mapping(self._check_for(args[0]), self._check_for(args[1]))
        if origin is tuple:
            if len(args) == 2 and args[1] is Ellipsis:
                return _sequence(self._check_for(args[0]))
            return _fixed_tuple([self._check_for(a) for a in args])
        if origin is list:
            each = _sequence(self._check_for(args[0]))
            return lambda v: list(each(v))
        raise TypeError(f"no codec check for field type {hint!r}")

    def _decode_ext(self, code: int, data: bytes) -> Any:
        if code != NDARRAY_EXT:
            raise CodecError(f"unknown ext type {code}")
        try:
            dtype, shape, buf = _unpack_ext_header(data)
            return np.frombuffer(buf, _dtype(dtype)).reshape(shape).copy()
        except CodecError:
            raise
        except Exception as exc:
            raise CodecError(f"bad ndarray ext: {exc}") from exc


_unpack_ext_header = functools.partial(msgpack.unpackb, max_array_len=64, max_str_len=32)


@functools.lru_cache(maxsize=64)  # names come from payloads: the memo stays small
def _dtype(name: str) -> np.dtype[Any]:
    """The array's dtype, checked once per name (arrays of markers come at 460 Hz)."""
    dt = np.dtype(name)
    if name[1:2] == "O" or dt.hasobject:
        raise CodecError("object arrays are not allowed")
    return dt


def _to_plain(msg: Message) -> dict[str, Any]:
    out: dict[str, Any] = {"_t": msg.type_id, "_v": msg.version}
    for f in dataclasses.fields(msg):  # type: ignore[arg-type]
        out[f.name] = _plain_value(getattr(msg, f.name))
    return out


def _holds_message(hint: Any) -> bool:
    """Whether values of this field type may contain messages (which need ``_plain_value``)."""
    if isinstance(hint, type) and issubclass(hint, Message):
        return True
    if hint is Any:
        return True
    return any(_holds_message(a) for a in typing.get_args(hint) if a is not Ellipsis)


def _make_encoder(cls: type[Message]) -> Callable[[Message], dict[str, Any]]:
    """``msg -> plain map`` for one class, with its field names read once.

    Fields that cannot hold a message are passed as they are (msgpack packs a
    tuple as an array, exactly like the list ``_plain_value`` would make).
    """
    if not dataclasses.is_dataclass(cls):
        return _to_plain
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]
    parts = [f"{n!r}: " + (f"_pv(m.{n})" if _holds_message(hints[n]) else f"m.{n}")
             for n in names]
    src = (f"def to_plain(m):\n    return {{'_t': _tid, '_v': _ver, {', '.join(parts)}}}\n")
    env: dict[str, Any] = {"_pv": _plain_value, "_tid": cls.type_id, "_ver": cls.version}
    exec(src, env)  # generated from field names only, never from payload data
    fn: Callable[[Message], dict[str, Any]] = env["to_plain"]
    return fn


# --- the fast decoder: exact type tests generated per class ----------------------
def _fast_test(hint: Any, var: str, env: dict[str, Any], codec: Codec) -> str | None:
    """A Python expression true when ``var`` is already valid as ``hint`` (no conversion).

    ``None``: no cheap exact test; that field always takes the general check.
    """
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint in (str, bool, bytes, float, int):
        env[f"_T_{hint.__name__}"] = hint
        return f"type({var}) is _T_{hint.__name__}"
    if hint is Any:
        return "True"
    if hint is np.ndarray:
        env["_ndarray"] = np.ndarray
        return f"type({var}) is _ndarray"
    if origin is dict and args[0] is str and args[1] is Any:
        env["_T_str"], env["_T_dict"] = str, dict
        return f"type({var}) is _T_dict and all(type(k) is _T_str for k in {var})"
    return None


def _make_fast_builder(cls: type[Message], codec: Codec
                       ) -> Callable[[dict[str, Any]], Message | None]:
    """``raw map -> message``, or ``None`` when the general checks must decide.

    Field values that pass an exact type test are used as msgpack made them
    (fresh objects nobody else holds); tuples are made from arrays after an
    exact test of every item; nested messages go through their own builders.
    """
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls)]  # type: ignore[arg-type]
    env: dict[str, Any] = {"_cls": cls, "_ver": cls.version, "_T_list": list,
                           "_tuple": tuple, "_general": {}}
    lines = ["def build(raw):",
             f"    if len(raw) != {len(names) + 2} or raw.get('_v') != _ver:",
             "        return None",
             "    try:"]
    lines += [f"        v{i} = raw[{n!r}]" for i, n in enumerate(names)]
    lines += ["    except KeyError:", "        return None"]
    for i, n in enumerate(names):
        hint, var = hints[n], f"v{i}"
        test = _fast_test(hint, var, env, codec)
        origin, args = typing.get_origin(hint), typing.get_args(hint)
        if origin is dict and args[0] is str and args[1] in (float, str, int, bool):
            # dict[str, float] (commands, samples): a plain loop beats all() on a generator.
            name = args[1].__name__
            env[f"_T_{name}"], env["_T_str"], env["_T_dict"] = args[1], str, dict
            lines += [f"    if type({var}) is not _T_dict:", "        return None",
                      f"    for k, x in {var}.items():",
                      f"        if type(k) is not _T_str or type(x) is not _T_{name}:",
                      "            return None"]
            continue
        if test is not None:
            if test != "True":
                lines += [f"    if not ({test}):", "        return None"]
            continue
        if origin is tuple and len(args) == 2 and args[1] is Ellipsis:
            item = _fast_test(args[0], "x", env, codec)
            if item is not None:
                lines += [f"    if type({var}) is not _T_list or not all({item} for x in {var}):",
                          "        return None", f"    {var} = _tuple({var})"]
                continue
        if isinstance(hint, type) and issubclass(hint, Message) and hint.type_id:
            # The general check decodes any registered type here; the fast path only the hinted.
            env[f"_nested{i}"] = _nested_builder(hint, codec)
            lines += [f"    {var} = _nested{i}({var})", f"    if {var} is None:",
                      "        return None"]
            continue
        # No exact test (unions, nested tuples...): the field's general check, as before.
        env[f"_check{i}"] = codec._check_for(hint)
        lines += ["    try:", f"        {var} = _check{i}({var})", "    except CodecError:",
                  "        return None"]
        env["CodecError"] = CodecError
    lines.append(f"    return _cls({', '.join(f'v{i}' for i in range(len(names)))})")
    exec("\n".join(lines) + "\n", env)  # generated from field types only, never from payloads
    fn: Callable[[dict[str, Any]], Message | None] = env["build"]
    return fn


def _nested_builder(cls: type[Message], codec: Codec) -> Callable[[Any], Message | None]:
    type_id = cls.type_id
    built: list[Callable[[dict[str, Any]], Message | None]] = []

    def nested(v: Any) -> Message | None:
        if type(v) is not dict or v.get("_t") != type_id:
            return None
        if not built:  # lazily: a message type may nest itself
            built.append(_make_fast_builder(cls, codec))
        return built[0](v)

    return nested


# Per message class, its generated encoder: made once per process (a pure function of the
# class, so one cache serves every codec) and used for nested messages too.
_ENCODERS: dict[type[Message], Callable[[Message], dict[str, Any]]] = {}


def _encoder_for(cls: type[Message]) -> Callable[[Message], dict[str, Any]]:
    fn = _ENCODERS.get(cls)
    if fn is None:
        fn = _ENCODERS[cls] = _make_encoder(cls)
    return fn


def _plain_value(v: Any) -> Any:
    if isinstance(v, Message):
        return (_ENCODERS.get(type(v)) or _encoder_for(type(v)))(v)
    if isinstance(v, tuple):
        return [_plain_value(x) for x in v]
    return v


def _encode_ext(obj: Any) -> Any:
    if isinstance(obj, np.ndarray):
        if obj.dtype.hasobject:
            raise TypeError("object arrays cannot be encoded")
        arr = np.ascontiguousarray(obj)
        header = [arr.dtype.str, list(arr.shape), arr.tobytes()]
        return msgpack.ExtType(NDARRAY_EXT, msgpack.packb(header))
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}")


# --- field checks: each returns the converted value or raises CodecError ------
def _any(v: Any) -> Any:
    return v


def _float(v: Any) -> float:
    if isinstance(v, bool) or not isinstance(v, float | int):
        raise CodecError(f"expected a number, got {type(v).__name__}")
    return float(v)


def _typed(kind: type) -> Check:
    def check(v: Any) -> Any:
        if type(v) is not kind:
            raise CodecError(f"expected {kind.__name__}, got {type(v).__name__}")
        return v

    return check


def _int(v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise CodecError(f"expected an integer, got {type(v).__name__}")
    return v


_SCALARS: dict[Any, Check] = {
    float: _float, int: _int, str: _typed(str), bool: _typed(bool), bytes: _typed(bytes),
    type(None): lambda v: _none(v),
}


def _none(v: Any) -> None:
    if v is not None:
        raise CodecError(f"expected nil, got {type(v).__name__}")


def _ndarray(v: Any) -> np.ndarray:
    if not isinstance(v, np.ndarray):
        raise CodecError(f"expected an ndarray, got {type(v).__name__}")
    return v


def _mapping(key: Check, value: Check) -> Check:
    def check(v: Any) -> dict[Any, Any]:
        if not isinstance(v, dict):
            raise CodecError(f"expected a map, got {type(v).__name__}")
        return {key(k): value(x) for k, x in v.items()}

    return check


def _sequence(each: Check) -> Check:
    def check(v: Any) -> tuple[Any, ...]:
        if not isinstance(v, list | tuple):
            raise CodecError(f"expected an array, got {type(v).__name__}")
        return tuple(each(x) for x in v)

    return check


def _fixed_tuple(checks: list[Check]) -> Check:
    def check(v: Any) -> tuple[Any, ...]:
        if not isinstance(v, list | tuple) or len(v) != len(checks):
            raise CodecError(f"expected an array of {len(checks)}")
        return tuple(c(x) for c, x in zip(checks, v, strict=True))

    return check


def _union(checks: list[Check]) -> Check:
    def check(v: Any) -> Any:
        for c in checks:
            try:
                return c(v)
            except CodecError:
                continue
        raise CodecError(f"no alternative accepts {type(v).__name__}")

    return check
