"""The parameter reference is read from the dataclasses, and docs/parameters.md is current."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from eica_async import ComponentRegistry
from eica_async._cli.paramref import params_of, reference

ROOT = Path(__file__).resolve().parents[2]


@dataclasses.dataclass(frozen=True)
class _Inner:
    gain: float = 2.0  # how hard it pulls


@dataclasses.dataclass(frozen=True)
class _Params:
    #: s: how long a look lasts [choice: about a human fixation]
    dwell_s: float = 0.3
    radius: float = 0.08
    """m: a tip this close points at a part"""
    rate_hz: float = 20.0
    inner: _Inner = dataclasses.field(default_factory=_Inner)
    names: tuple[str, ...] = ("a", "b")


def test_a_fields_type_default_unit_meaning_and_choice_come_from_its_source() -> None:
    rows = {p.key: p for p in params_of(_Params)}
    assert list(rows) == ["dwell_s", "radius", "rate_hz", "inner.gain", "names"]
    dwell = rows["dwell_s"]
    assert (dwell.type, dwell.default, dwell.unit) == ("float", "0.3", "s")
    assert dwell.meaning == "how long a look lasts"
    assert dwell.choice == "about a human fixation"
    radius = rows["radius"]
    assert (radius.unit, radius.meaning) == ("m", "a tip this close points at a part")
    assert (rows["rate_hz"].unit, rows["rate_hz"].meaning) == ("Hz", "")
    assert rows["inner.gain"].meaning == "how hard it pulls"
    assert (rows["names"].type, rows["names"].default) == ("tuple[str, ...]", '["a", "b"]')


def test_docs_parameters_md_is_the_reference_of_this_tree() -> None:
    registry = ComponentRegistry.with_plugins()
    text = reference(registry)
    for kind in ("gaze.human_head", "gaze.gaze_map", "robovie.executer", "eica.integrator"):
        assert f"### `{kind}`" in text
    assert "### `[integrator]`" in text
    current = (ROOT / "docs" / "parameters.md").read_text(encoding="utf-8")
    assert current == text, "docs/parameters.md is stale: run `eica params > docs/parameters.md`"


def test_one_kind_alone() -> None:
    text = reference(ComponentRegistry.with_plugins(), ["gaze.speaking"])
    assert text.startswith("### `gaze.speaking`") and "spectral.band_hz" in text
