"""The codec's generated fast decoders accept and reject exactly what the general checks do."""

from __future__ import annotations

import os
from typing import Any

import msgpack
from hypothesis import given, settings
from hypothesis import strategies as st

from eica_async import Codec, CodecError, MessageRegistry

EXAMPLES = int(os.environ.get("EICA_HYPOTHESIS_EXAMPLES", "100"))
REGISTRY = MessageRegistry.with_plugins()
TYPES = sorted(c.type_id for c in REGISTRY)
FIELDS = {c.type_id: list(c.__dataclass_fields__) for c in REGISTRY}  # type: ignore[attr-defined]

scalars = st.one_of(st.none(), st.booleans(), st.integers(-5, 5), st.floats(allow_nan=False),
                    st.text(max_size=3), st.binary(max_size=3))
values = st.recursive(scalars, lambda inner: st.one_of(
    st.lists(inner, max_size=3), st.dictionaries(st.text(max_size=2), inner, max_size=3)),
    max_leaves=6)


@st.composite
def raw_maps(draw: st.DrawFn) -> dict[str, Any]:
    type_id = draw(st.sampled_from(TYPES))
    names = FIELDS[type_id]
    raw: dict[str, Any] = {"_t": type_id, "_v": draw(st.sampled_from([1, 1, 1, 2]))}
    for name in names:
        if draw(st.integers(0, 20)) > 0:  # now and then a field is missing
            raw[name] = draw(values)
    if draw(st.booleans()) and names:  # often well-typed numbers where floats are due
        for name in names:
            if name in raw and isinstance(raw[name], int | float) and draw(st.booleans()):
                raw[name] = float(raw[name])
    return raw


def _outcome(fn: Any, arg: Any) -> tuple[str, Any]:
    try:
        return "ok", fn(arg)
    except CodecError as exc:
        return "error", type(exc)


@settings(max_examples=EXAMPLES, deadline=None)
@given(raw_maps())
def test_fast_and_general_paths_agree(raw: dict[str, Any]) -> None:
    codec = Codec(REGISTRY)
    data = msgpack.packb(raw, use_bin_type=True)
    fast = _outcome(codec.decode, data)
    general = _outcome(codec._build, msgpack.unpackb(data, raw=False))
    assert fast[0] == general[0]
    if fast[0] == "ok":
        assert repr(fast[1]) == repr(general[1])
    else:
        assert fast[1] is general[1]


def test_valid_payloads_take_the_fast_path() -> None:
    from eica_async import Action, Sample

    codec = Codec(REGISTRY)
    for msg in (Sample(1.0, {"a": 0.5}), Action("head", {"yaw": 0.1}, "p", 0.5, 1.0, 0.2)):
        raw = msgpack.unpackb(codec.encode(msg), raw=False)
        codec.decode(codec.encode(msg))
        assert codec._fast[msg.type_id](raw) == msg   # accepted without the general checks
