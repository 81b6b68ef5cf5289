"""``[transport.zenoh] lowlatency = true``: zenoh's low-latency unicast transport (0149).

What the setting turns on and what it costs, pinned on real sessions over loopback: the
transport does not fragment (a frame above the link's batch size is dropped without an
error), so eica refuses a payload above ``LOWLATENCY_MAX_PAYLOAD`` at ``publish``; two
nodes with different settings still talk, over an ordinary link.
"""

from __future__ import annotations

import json
import threading
from collections.abc import Callable
from typing import Any

import anyio
import pytest
import zenoh
from zenoh_helpers import PATIENCE_S, Recorder, free_port, synced, transport_pair

from eica_async import Codec, ConfigError, QoS, Sample, TransportError
from transports.zenoh import ZenohSettings, ZenohTransport
from transports.zenoh.router import router_settings
from transports.zenoh.settings import LOWLATENCY_AUTOCONNECT, LOWLATENCY_MAX_PAYLOAD

pytestmark = [pytest.mark.zenoh, pytest.mark.anyio]

#: same-machine payloads above a threshold travel through shared memory, which would hide
#: what a link between two machines does with them
NO_SHM = {"transport/shared_memory/enabled": False}
#: above any TCP link's batch size (at most 65,535 bytes), below nothing eica sends
OVERSIZE = 70_000


def zget(s: ZenohSettings, key: str) -> Any:
    return json.loads(s.to_zenoh_config().get_json(key))


def test_the_setting_turns_lowlatency_on_and_qos_off() -> None:
    s = ZenohSettings.from_mapping({"lowlatency": True}, "node.toml")
    assert s.lowlatency
    assert zget(s, "transport/unicast/lowlatency") is True
    assert zget(s, "transport/unicast/qos/enabled") is False
    default = ZenohSettings.from_mapping({}, "node.toml")
    assert zget(default, "transport/unicast/lowlatency") is False
    assert zget(default, "transport/unicast/qos/enabled") is True
    # of two peers only one dials the other (zenoh lost both links of a simultaneous pair)
    assert zget(s, "scouting/gossip/autoconnect_strategy") == LOWLATENCY_AUTOCONNECT
    assert zget(default, "scouting/gossip/autoconnect_strategy") is None  # zenoh's: "always"
    mine = {"peer": {"to_router": "always", "to_peer": "always"}}
    own = ZenohSettings.from_mapping(
        {"lowlatency": True, "extra": {"scouting/gossip/autoconnect_strategy": mine}}, "n.toml")
    assert zget(own, "scouting/gossip/autoconnect_strategy") == mine
    # `eica launch --router` gives its router the nodes' table
    assert router_settings(s).lowlatency


@pytest.mark.parametrize(("table", "key"), [
    ({"extra": {"transport/unicast/lowlatency": True}}, "extra.transport/unicast/lowlatency"),
    ({"lowlatency": True, "extra": {"transport/unicast/qos/enabled": True}},
     "extra.transport/unicast/qos/enabled"),
    ({"lowlatency": "yes"}, "lowlatency"),
])
def test_one_key_says_it(table: dict[str, Any], key: str) -> None:
    with pytest.raises(ConfigError) as err:
        ZenohSettings.from_mapping(table, "node.toml")
    assert f"transport.zenoh.{key}" in str(err.value)


def test_qos_alone_may_still_be_turned_off_in_extra() -> None:
    s = ZenohSettings.from_mapping({"extra": {"transport/unicast/qos/enabled": False,
                                              "transport/unicast/lowlatency": False}}, "n.toml")
    assert zget(s, "transport/unicast/qos/enabled") is False


async def _lengths_arriving(a: ZenohTransport, b: ZenohTransport,
                           send: Callable[[str], None]) -> list[int]:
    """The payload lengths ``a`` receives on a raw subscriber while ``send(key)`` puts from
    ``b``, up to a 1-byte marker put after (one link in order: whatever arrives comes before
    the marker; the marker is put again until it arrives, since a reset link loses it)."""
    got: list[int] = []
    marker = threading.Event()
    key = "eica/ll/raw"  # no eica subscription of the tests matches it

    def raw(sample: zenoh.Sample) -> None:  # zenoh's thread
        n = len(sample.payload.to_bytes())
        got.append(n)
        if n == 1:
            marker.set()

    sub = a.session.declare_subscriber(key, raw)
    try:
        await synced(a, b)
        send(key)
        with anyio.fail_after(PATIENCE_S):
            while not marker.is_set():
                b.publish_bytes(key, b"m")
                await anyio.to_thread.run_sync(marker.wait, 0.05)
    finally:
        sub.undeclare()
    return [n for n in got if n != 1]


def _raw_put(b: ZenohTransport, size: int) -> Callable[[str], None]:
    def send(key: str) -> None:
        b.session.put(key, b"x" * size, congestion_control=zenoh.CongestionControl.BLOCK)
    return send


async def test_two_lowlatency_nodes_deliver_in_order_and_refuse_what_zenoh_would_drop(
) -> None:
    async with transport_pair(lowlatency=True, extra=NO_SHM) as (a, b):
        rec = Recorder()
        a.subscribe("eica/r/percept/*", rec)
        await synced(a, b)
        for i in range(200):
            b.publish("eica/r/percept/p", Sample(stamp=float(i), values={}), QoS.REFLEX)
        with anyio.fail_after(PATIENCE_S):
            await rec.until(lambda items: len(items) == 200)
        assert [m.stamp for _, m in rec.items] == [float(i) for i in range(200)]
        # zenoh itself: no error at the put; the receiving end refuses the frame and closes
        # the link, which the connecting end then opens again (why eica checks the size)
        assert await _lengths_arriving(a, b, _raw_put(b, OVERSIZE)) == []
        # eica: the largest payload it allows arrives; one byte more is refused, clearly
        refused: list[str] = []

        def send(key: str) -> None:
            b.publish_bytes(key, b"x" * LOWLATENCY_MAX_PAYLOAD)
            with pytest.raises(TransportError) as err:
                b.publish_bytes(key, b"x" * (LOWLATENCY_MAX_PAYLOAD + 1))
            refused.append(str(err.value))

        assert await _lengths_arriving(a, b, send) == [LOWLATENCY_MAX_PAYLOAD]
        assert refused == [
            f"publish on eica/ll/raw: {LOWLATENCY_MAX_PAYLOAD + 1} bytes, more than the "
            f"{LOWLATENCY_MAX_PAYLOAD} a node with [transport.zenoh] lowlatency = true sends "
            "(zenoh's low-latency transport does not fragment)"]


@pytest.mark.parametrize("lowlatency_side", ["listener", "connector"])
async def test_nodes_with_different_settings_talk_over_an_ordinary_link(
        lowlatency_side: str) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    on = lowlatency_side == "listener"
    a = ZenohTransport(ZenohSettings(listen=(endpoint,), lowlatency=on, extra=NO_SHM), Codec())
    b = ZenohTransport(ZenohSettings(listen=(), connect=(endpoint,), lowlatency=not on,
                                     extra=NO_SHM), Codec())
    await a.start()
    try:
        await b.start()
        try:
            rec = Recorder()
            a.subscribe("eica/r/percept/*", rec)
            await synced(a, b)
            for i in range(20):
                b.publish("eica/r/percept/p", Sample(stamp=float(i), values={}))
            with anyio.fail_after(PATIENCE_S):
                await rec.until(lambda items: len(items) == 20)
            # zenoh settles on its ordinary transport, which fragments: the frame arrives
            assert await _lengths_arriving(a, b, _raw_put(b, OVERSIZE)) == [OVERSIZE]
        finally:
            await b.aclose()
    finally:
        await a.aclose()
