"""The one place messages become bytes and bytes become messages.

A payload is a plain msgpack map ``{"_t": type id, field: value..., "_v": version}`` so
that any msgpack reader can read it (the keys' order means nothing: recordings made
with ``_v`` second read the same); numpy arrays travel as msgpack ext type 1 holding
``[dtype, shape, raw bytes]``. Messages are msgspec structs (``messages``), so one
msgspec decoder per codec, typed with the union of every registered message, turns a
payload straight into its message and checks every field's type on the way (an int is
accepted for a float, nothing else is converted). Anything it refuses is a
``CodecError`` naming the type and the field, never a crash; a payload over the size
limit is refused before it is read.
"""

from __future__ import annotations

import dataclasses
import functools
import sys
import typing
from typing import TYPE_CHECKING, Any

import msgspec

from .._native import NdarrayExt
from .errors import CodecError, MessageTooLarge, UnknownMessageType
from .logs import get_logger
from .messages import VERSION_FIELD, Message, MessageRegistry

if TYPE_CHECKING:
    import numpy as np

log = get_logger(__name__)

NDARRAY_EXT = 1


@dataclasses.dataclass(frozen=True, slots=True)
class Limits:
    """Bounds on what a decoder accepts; a larger payload (or array) is rejected whole.

    Nothing else needs a bound: msgspec allocates only for what a payload holds, so a
    header claiming 2^32 items costs nothing and every string, map or list is bounded by
    ``max_bytes``."""

    max_bytes: int = 8 * 1024 * 1024
    max_array_bytes: int = 8 * 1024 * 1024


class Codec:
    """Encode and decode messages; one instance per node (not shared between threads)."""

    def __init__(self, registry: MessageRegistry | None = None, limits: Limits = Limits()) -> None:
        self.registry = registry if registry is not None else MessageRegistry()
        self.limits = limits
        self._encoder = msgspec.msgpack.Encoder(enc_hook=_encode_hook)
        self._decoder: msgspec.msgpack.Decoder[Any] | None = None
        self._revision = -1  # the registry's revision the decoder was made for
        self._types: frozenset[type[Message]] = frozenset()  # what the decoder holds
        self._full = False  # it holds the types with arrays too (numpy is imported)
        # the arrays' ext hook (native: two arrays a marker frame, 460 frames a second)
        self._decode_ext = NdarrayExt(NDARRAY_EXT, limits.max_array_bytes, CodecError,
                                      _decode_ext_header, _dtype)

    # --- encoding ------------------------------------------------------------
    def encode(self, msg: Message) -> bytes:
        try:
            out = self._encoder.encode(msg)
        except (TypeError, ValueError, OverflowError) as exc:
            raise CodecError(f"cannot encode {type(msg).__name__}: {exc}") from exc
        if len(out) > self.limits.max_bytes:
            raise MessageTooLarge(f"{type(msg).__name__} is {len(out)} bytes")
        return out

    # --- decoding ------------------------------------------------------------
    def decode(self, data: bytes | bytearray | memoryview) -> Message:
        if len(data) > self.limits.max_bytes:
            raise MessageTooLarge(f"payload of {len(data)} bytes > {self.limits.max_bytes}")
        decoder = self._decoder
        if decoder is None or self._revision != self.registry.revision:
            decoder = self._make_decoder()
        try:
            msg: Any = decoder.decode(data)
            if type(msg) is not _NoMessage:
                return msg  # type: ignore[no-any-return]
            refused = msgspec.ValidationError("no message type is loaded")
        except CodecError:
            raise
        except msgspec.ValidationError as exc:
            refused = exc
        except Exception as exc:  # DecodeError, RecursionError...: a malformed payload
            raise CodecError(f"malformed msgpack: {type(exc).__name__}: {exc}") from None
        # Maybe a type the decoder does not hold yet: an application's (its entry point is
        # loaded on first sight) or one with arrays, left out until numpy is imported.
        if self._widen(data):
            return self.decode(data)
        raise self._explain(data, refused) from None

    def _make_decoder(self, full: bool = False) -> msgspec.msgpack.Decoder[Any]:
        self._full = full = full or self._full or "numpy" in sys.modules
        types = self.registry.loaded()
        if not full:
            types = tuple(t for t in types if not _has_arrays(t))
        self._types = frozenset(types)
        target: Any = _NoMessage if not types else types[0] if len(types) == 1 else \
            typing.Union[types]  # noqa: UP007
        self._decoder = msgspec.msgpack.Decoder(target, ext_hook=self._decode_ext)
        self._revision = self.registry.revision
        return self._decoder

    def _widen(self, data: bytes | bytearray | memoryview) -> bool:
        """Whether the payload's type was missing from the decoder and now is in it."""
        try:
            raw = msgspec.msgpack.decode(data, ext_hook=self._decode_ext)
            type_id = raw.get("_t") if isinstance(raw, dict) else None
            cls = self.registry.get(type_id) if isinstance(type_id, str) else None
        except Exception:  # a malformed payload, or an application that fails to load
            log.warning("codec.cannot_widen", exc_info=True)
            return False
        if cls is None or cls in self._types:
            return False
        # An application's first message without arrays does not need numpy (0.2-0.3 s of
        # CPU in the peer bench's receiver, at its first message).
        self._make_decoder(full=_has_arrays(cls))
        return cls in self._types

    def _explain(self, data: bytes | bytearray | memoryview, exc: Exception) -> CodecError:
        """The refusal of a payload the typed decoder did not accept, said plainly (this
        path runs only for bad payloads, so it may read the payload a second time)."""
        try:
            raw = msgspec.msgpack.decode(data, ext_hook=self._decode_ext)
        except Exception as again:
            return CodecError(f"malformed msgpack: {type(again).__name__}: {again}")
        if not isinstance(raw, dict):
            return CodecError(f"payload is a {type(raw).__name__}, not a map")
        type_id = raw.get("_t")
        cls = self.registry.get(type_id) if isinstance(type_id, str) else None
        if cls is None:
            return UnknownMessageType(f"unknown message type {type_id!r}")
        if raw.get(VERSION_FIELD) != cls.version:
            return CodecError(
                f"{type_id}: version {raw.get(VERSION_FIELD)!r}, expected {cls.version}")
        return CodecError(f"{type_id}: {exc}")


class _NoMessage(msgspec.Struct, tag_field="_t", tag="", forbid_unknown_fields=True):
    """What a codec whose registry has no type loaded yet decodes (nothing valid)."""


def _has_arrays(cls: type[Message]) -> bool:
    """Whether a field of ``cls`` is written as an array (resolving it imports numpy)."""
    return any("ndarray" in str(hint) for hint in vars(cls).get("__annotations__", {}).values())


# the bytes come as a bytearray of their own: the array is made on it, writable, no second copy
_ExtHeader = tuple[str, tuple[int, ...], bytearray]
_decode_ext_header = msgspec.msgpack.Decoder(_ExtHeader).decode
_encode_ext_header = msgspec.msgpack.Encoder().encode


@functools.cache
def _numpy() -> Any:
    """numpy, imported with the first array (a node that sends none never loads it)."""
    import numpy

    return numpy


@functools.lru_cache(maxsize=64)  # names come from payloads: the memo stays small
def _dtype(name: str) -> np.dtype[Any]:
    """The array's dtype, checked once per name (arrays of markers come at 460 Hz)."""
    dt: np.dtype[Any] = _numpy().dtype(name)
    if name[1:2] == "O" or dt.hasobject:
        raise CodecError("object arrays are not allowed")
    return dt


def _encode_hook(obj: Any) -> Any:
    """What msgspec cannot encode itself: numpy arrays (ext 1) and numpy scalars."""
    np = sys.modules.get("numpy")  # without numpy imported there is no array to encode
    if np is None:
        raise TypeError(f"cannot encode {type(obj).__name__}")
    if isinstance(obj, np.ndarray):
        dtype = obj.dtype
        if dtype.hasobject:
            raise TypeError("object arrays cannot be encoded")
        # C order whatever the strides; a 0-d array goes as shape (1,), as it always has
        shape = obj.shape if obj.ndim else (1,)
        return msgspec.msgpack.Ext(NDARRAY_EXT,
                                   _encode_ext_header((dtype.str, shape, obj.tobytes())))
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"cannot encode {type(obj).__name__}")
