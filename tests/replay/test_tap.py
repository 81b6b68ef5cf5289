"""Taps stamp messages on arrival and encode them in bursts: that must change nothing, so no
component may change a message's arrays after publishing it. Both swarms are checked whole."""

from __future__ import annotations

import pytest

from eica_async import Codec, ComponentRegistry, MessageRegistry, load_config, make_node, run
from eica_async.record._recording import Collector

from .golden import ROOT

REGISTRY = ComponentRegistry.with_plugins()


@pytest.mark.parametrize("config", ["gaze.toml", "example.toml"])
def test_bursts_record_what_was_published(config: str) -> None:
    node = make_node(load_config(ROOT / "configs" / config, REGISTRY), virtual=True,
                     registry=REGISTRY)
    codec = Codec(MessageRegistry.with_plugins())
    at_once = Collector(node.transport, node.clock, codec, batch=1)
    in_bursts = Collector(node.transport, node.clock, codec, batch=4096)
    run(node.run, 3.0)
    at_once.close()
    in_bursts.close()
    assert len(at_once.entries) > 1000
    assert in_bursts.entries == at_once.entries
