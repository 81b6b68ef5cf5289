"""The msgspec decoder accepts and refuses exactly what the field checks it replaced did
(``codec_oracle``), on random maps of every registered type, and never raises anything
but ``CodecError``."""

from __future__ import annotations

import os
from typing import Any

import msgpack
from codec_oracle import Oracle
from hypothesis import given, settings
from hypothesis import strategies as st

from eica_async import Codec, CodecError, MessageRegistry, message_fields

EXAMPLES = int(os.environ.get("EICA_HYPOTHESIS_EXAMPLES", "100"))
REGISTRY = MessageRegistry.with_plugins()
TYPES = sorted(c.type_id for c in REGISTRY)
FIELDS = {c.type_id: list(message_fields(c)) for c in REGISTRY}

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
    if draw(st.integers(0, 10)) == 0:
        raw["extra"] = 1
    return raw


def _outcome(fn: Any, arg: Any) -> tuple[str, Any]:
    try:
        return "ok", fn(arg)
    except CodecError as exc:
        return "error", type(exc)


@settings(max_examples=EXAMPLES, deadline=None)
@given(raw_maps())
def test_msgspec_and_the_old_checks_agree(raw: dict[str, Any]) -> None:
    codec = Codec(REGISTRY)
    data = msgpack.packb(raw, use_bin_type=True)
    new = _outcome(codec.decode, data)
    old = _outcome(Oracle(REGISTRY).build, msgpack.unpackb(data, raw=False))
    assert new[0] == old[0], (new, old)
    if new[0] == "ok":
        assert repr(new[1]) == repr(old[1])
        assert codec.decode(codec.encode(new[1])) == new[1]
    else:
        assert new[1] is old[1]


def test_a_payload_with_the_version_second_reads_as_before() -> None:
    """Recordings before msgspec put ``_v`` right after ``_t``; keys' order means nothing."""
    from eica_async import Action

    data = msgpack.packb({"_t": "eica.Action", "_v": 1, "channel": "head",
                          "command": {"yaw": 1}, "source": "p", "intentionality": 1,
                          "stamp": 0.0, "ttl": 1.0})
    msg = Codec(REGISTRY).decode(data)
    assert msg == Action("head", {"yaw": 1.0}, "p", 1.0, 0.0, 1.0)
    assert type(msg.command["yaw"]) is float and type(msg.intentionality) is float
