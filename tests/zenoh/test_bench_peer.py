"""``eica bench peer`` in a tiny configuration: every system runs and reports every key
(figures are not checked: benchmarks are commands, not timed tests)."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from transports.zenoh import peer

KEYS = ("p50_us", "p99_us", "rx_cpu_us_per_msg", "startup_s", "tree_cpu_s")


@pytest.mark.zenoh
@pytest.mark.slow
@pytest.mark.timeout(300)  # six systems started from scratch, on a busy 2-core machine
def test_a_tiny_run_reports_every_key_of_every_system() -> None:
    figures = peer.bench_peer(messages=20, rounds=1, warmup=5)
    assert "errors" not in figures, figures.get("errors")
    systems = ["eica", "inproc", *peer.FLOORS, "eica_lowlatency"]
    if figures["dora_available"]:
        systems.append("dora")
    else:
        assert figures["dora_missing"]
        assert all(figures[f"dora_{k}"] is None for k in KEYS)
    for system in systems:
        for k in KEYS:
            value = figures[f"{system}_{k}"]
            assert isinstance(value, float) and math.isfinite(value) and value >= 0, (system, k)
        rounds = figures[f"{system}_rounds"]
        assert all(len(v) == 1 for v in rounds.values())
        # the receiver measured exactly what it was asked to, after the warm-up
        assert figures[f"{system}_late_runs"][0]["late"] <= 20
    for system in ("eica", *peer.FLOORS):
        assert figures[f"{system}_p50_us"] <= figures[f"{system}_p99_us"]
    if figures["dora_available"]:
        assert all(f"ratio_{s}_p50_us" in figures for s in peer.FLOORS)


def test_the_receiver_ends_the_run_with_its_figures() -> None:
    """The in-process pipeline in virtual time: the receiver's result is what end_run got.
    Its ``on_arrival`` handler is a plain subscription there, run at publish."""
    import anyio

    from eica_async import ComponentRegistry, config_from_mapping, make_node

    registry = ComponentRegistry(peer.COMPONENTS)
    config = config_from_mapping({
        "swarm": {"robot": "t", "name": "t"}, "transport": {"kind": "inproc"},
        "actors": [
            {"kind": "bench.peer_sender", "name": "sender", "params": {"count": 50}},
            {"kind": "bench.peer_receiver", "name": "receiver",
             "params": {"messages": 10, "warmup": 3, "on_arrival": True}},
        ]}, registry=registry)
    node = make_node(config, virtual=True, registry=registry)
    anyio.run(node.run, 60.0)
    assert node.ended_by == "receiver"
    assert node.result["seqs"] == list(range(4, 14))
    assert node.clock.now() < 1.0  # it ended the run at once, not after the 60 s
    # one node clock: a message's latency is what virtual time says (no time passes)
    assert node.result["latencies_us"] == [0.0] * 10


@pytest.mark.parametrize(("on_arrival", "slack_s", "lowlatency"), [
    (True, None, False), (False, None, False), (True, 0.0, False), (True, 0.0, True)])
def test_the_eica_configs_of_the_opt_in_systems_load(on_arrival: bool, slack_s: float | None,
                                                     lowlatency: bool, tmp_path: Path) -> None:
    """``eica_stream`` (the waking stream), ``eica_slack`` (the default timer slack) and
    ``eica_lowlatency`` (zenoh's low-latency transport) differ from ``eica`` only in their
    config: the receiver's ``on_arrival``, the slack, ``lowlatency``."""
    from eica_async import ComponentRegistry, load_config

    path = tmp_path / "peer.toml"
    path.write_text(peer._eica_config(False, 7447, 20, 5, on_arrival, slack_s, lowlatency),
                    encoding="utf-8")
    config = load_config(path, ComponentRegistry(peer.COMPONENTS))
    receiver = next(a for a in config.actors if a.name == "receiver")
    assert receiver.params["on_arrival"] is on_arrival
    assert config.scheduling.timer_slack_s == (0.005 if slack_s is None else slack_s)
    assert config.transport.settings["zenoh"].lowlatency is lowlatency
