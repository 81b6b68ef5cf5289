"""The codec's native ndarray ext hook (``_native.NdarrayExt``, decision 0209) against the
Python hook it replaced, kept here as the oracle: the same arrays (dtype, shape, bytes,
writable) and the same refusals (type and message) for any payload."""

from __future__ import annotations

from typing import Any

import msgpack
import msgspec
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eica_async import Codec, Limits
from eica_async._core.codec import NDARRAY_EXT, _decode_ext_header, _dtype
from eica_async._core.errors import CodecError
from eica_async._native import NdarrayExt

MAX = 1 << 16
SMALL = Limits(max_array_bytes=MAX)


def oracle(limits: Limits, code: int, data: memoryview) -> Any:
    """The Python hook of 4d1755a-044f035 (``Codec._decode_ext``)."""
    if code != NDARRAY_EXT:
        raise CodecError(f"unknown ext type {code}")
    if len(data) > limits.max_array_bytes:
        raise CodecError(f"an array of {len(data)} bytes > {limits.max_array_bytes}")
    try:
        dtype, shape, buf = _decode_ext_header(data)
        return np.frombuffer(buf, _dtype(dtype)).reshape(shape)
    except CodecError:
        raise
    except Exception as exc:
        raise CodecError(f"bad ndarray ext: {exc}") from exc


def outcome(hook: Any, code: int, payload: bytes) -> tuple[Any, ...]:
    try:
        a = hook(code, memoryview(payload))
    except Exception as exc:
        cause = exc.__cause__
        return ("raised", type(exc), str(exc), type(cause), str(cause))
    assert isinstance(a, np.ndarray)
    return ("array", a.dtype.str, a.dtype.descr, a.shape, a.tobytes(), a.flags.writeable,
            a.flags.c_contiguous)


def native(limits: Limits) -> NdarrayExt:
    return NdarrayExt(NDARRAY_EXT, limits.max_array_bytes, CodecError, _decode_ext_header,
                      _dtype)


def same(code: int, payload: bytes, limits: Limits = SMALL) -> None:
    got = outcome(native(limits), code, payload)
    want = outcome(lambda c, d: oracle(limits, c, d), code, payload)
    assert got == want


DTYPES = ["<f8", ">f8", "<f4", "<i8", ">i4", "|u1", "|b1", "<c16", "<f2", "|i1", "<u2",
          "f8", "float64", "d", "<U3", "|S2", "|V4", "<m8[s]", "<M8[ns]", "i4,f8",
          "(2,)f8", "|V0", "|S0", "|O", "O", "xyz", "", "<f16", "\u00e9", "f8\x00"]
ints = st.one_of(st.integers(-3, 12), st.integers(-(2**63), 2**64 - 1))
shapes = st.lists(ints, max_size=5)


def _packed(dtype: Any, shape: Any, data: Any, *, as_str: bool = False) -> bytes:
    return msgpack.packb([dtype, shape, data], use_bin_type=not as_str)


@settings(max_examples=400, deadline=None)
@given(st.sampled_from(DTYPES), st.lists(st.integers(0, 6), max_size=4),
       st.binary(max_size=200))
def test_well_formed_headers_give_what_the_oracle_gives(dtype: str, shape: list[int],
                                                        data: bytes) -> None:
    same(NDARRAY_EXT, _packed(dtype, shape, data))


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(DTYPES), shapes, st.integers(0, 64))
def test_sizes_that_fit_and_do_not(dtype: str, shape: list[int], n: int) -> None:
    item = np.dtype("<f8").itemsize
    same(NDARRAY_EXT, _packed(dtype, shape, bytes(range(256))[: n * item % 256]))


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.none(), st.booleans(), st.floats(), st.text(max_size=4), ints,
                 st.binary(max_size=4)),
       st.one_of(st.none(), st.floats(), st.text(max_size=3), shapes,
                 st.lists(st.floats(), max_size=2), st.binary(max_size=3)),
       st.one_of(st.none(), st.binary(max_size=16), st.text(max_size=16), st.floats(),
                 st.lists(st.integers(0, 255), max_size=4)))
def test_malformed_headers_are_refused_as_the_oracle_refuses(dtype: Any, shape: Any,
                                                             data: Any) -> None:
    same(NDARRAY_EXT, _packed(dtype, shape, data))
    same(NDARRAY_EXT, _packed(dtype, shape, data, as_str=True))


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=64))
def test_any_bytes(payload: bytes) -> None:
    same(NDARRAY_EXT, payload)


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(["<f8", "<i4", "|u1"]), st.lists(st.integers(0, 4), max_size=3),
       st.data())
def test_truncated_and_trailing(dtype: str, shape: list[int], draw: st.DataObject) -> None:
    n = int(np.prod(shape)) * np.dtype(dtype).itemsize
    good = _packed(dtype, shape, b"\x01" * n)
    cut = draw.draw(st.integers(0, len(good)))
    same(NDARRAY_EXT, good[:cut])
    same(NDARRAY_EXT, good + draw.draw(st.binary(min_size=1, max_size=3)))


@given(st.integers(-(2**63), 2**63 - 1), st.binary(max_size=8))
def test_other_ext_codes(code: int, payload: bytes) -> None:
    same(code, payload)


def test_the_size_limit() -> None:
    payload = _packed("<f8", [9], b"\x00" * 72)
    same(NDARRAY_EXT, payload, Limits(max_array_bytes=len(payload) - 1))
    same(NDARRAY_EXT, payload, Limits(max_array_bytes=len(payload)))


def test_huge_shapes_allocate_nothing() -> None:
    for shape in ([2**62, 2**62], [2**40, 0, 2**40], [-1, 3], [2**63 - 1], [2**64 - 1]):
        same(NDARRAY_EXT, _packed("<f8", shape, b"\x00" * 24))
    # an array32 header claiming 2^32 dimensions
    same(NDARRAY_EXT, b"\x93\xa3<f8\xdd\xff\xff\xff\xff")


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), max_size=12),
       st.sampled_from(["<f8", ">f8", "<f4", "<f2"]))
def test_nan_and_inf_payloads_keep_their_bits(values: list[float], dtype: str) -> None:
    with np.errstate(over="ignore"):
        a = np.array(values, dtype=dtype)
    same(NDARRAY_EXT, _packed(a.dtype.str, list(a.shape), a.tobytes()))
    back = native(Limits())(NDARRAY_EXT, memoryview(_packed(a.dtype.str, [len(a)],
                                                              a.tobytes())))
    assert back.tobytes() == a.tobytes() and back.dtype == a.dtype


def test_arrays_are_writable_and_their_own() -> None:
    payload = msgspec.msgpack.encode(["<f8", [2, 3], np.arange(6.0).tobytes()])
    hook = native(Limits())
    a, b = hook(NDARRAY_EXT, memoryview(payload)), hook(NDARRAY_EXT, memoryview(payload))
    a[0, 0] = 7.0
    assert b[0, 0] == 0.0 and a.flags.writeable and a.shape == (2, 3)


def test_the_codec_refuses_as_before() -> None:
    bad = msgpack.packb({"_t": "eica.ArraySample", "_v": 1, "stamp": 0.0,
                         "data": msgpack.ExtType(1, _packed("|O", [1], b"\x00" * 8))})
    with pytest.raises(CodecError, match="object arrays are not allowed"):
        Codec().decode(bad)
    bad = msgpack.packb({"_t": "eica.ArraySample", "_v": 1, "stamp": 0.0,
                         "data": msgpack.ExtType(1, _packed("<f8", [2, 2], b"\x00" * 8))})
    with pytest.raises(CodecError, match="bad ndarray ext: cannot reshape"):
        Codec().decode(bad)
