"""Same config, inputs and seed: identical action streams, run after run."""

from __future__ import annotations

import io
from pathlib import Path

from eica_async import ComponentRegistry, load_config, make_node, run
from eica_async._core.config import transport_spec
from eica_async._core.swarm import TraceWriter

ROOT = Path(__file__).resolve().parents[2]


def _trace(roundtrip: bool = False, seconds: float = 12.0) -> tuple[str, object]:
    registry = ComponentRegistry.with_plugins()
    cfg = load_config(ROOT / "configs" / "example.toml", registry)
    if roundtrip:
        table = {"kind": "inproc", "inproc": {"roundtrip": True}}
        cfg = cfg.replace(transport=transport_spec(table, cfg.file))
    node = make_node(cfg, virtual=True, registry=registry)
    out = io.StringIO()
    TraceWriter(node, out)
    run(node.run, seconds)
    return out.getvalue(), node


def test_two_virtual_runs_give_identical_traces() -> None:
    first, _ = _trace()
    second, _ = _trace()
    assert first == second
    lines = first.splitlines()
    assert len(lines) > 1000
    assert any('"startle"' in line for line in lines)   # the reflex fired
    assert any("glance" in line for line in lines)      # runtime-created plan took part


def test_the_whole_swarm_runs_with_every_message_encoded_and_decoded() -> None:
    plain, _ = _trace()
    encoded, node = _trace(roundtrip=True)
    assert encoded == plain
    stats = node.transport.stats  # type: ignore[attr-defined]
    assert stats.rejected == 0 and stats.published > 5000
