"""Two hosts for real: a node in each of two network namespaces joined by a veth pair.

With a 1 s lease, taking the link down makes the peer's presence vanish within
the lease (plus margin); bringing it back resumes traffic with no restart, and
what was published meanwhile is counted as dropped (sequence gaps), not lost
silently.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Iterator

import pytest
from zenoh_helpers import PATIENCE_S, Child, Hosts, hosts_or_skip

pytestmark = pytest.mark.zenoh

LEASE_MS = 1000
# Generous for a loaded machine, yet well under zenoh's default 10 s lease: a loss noticed
# within it shows the configured lease at work.
MARGIN_S = 4.0
RETRY = {"period_init_ms": 100, "period_max_ms": 500, "period_increase_factor": 1.5}


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    yield from hosts_or_skip(231)


def test_link_loss_is_noticed_within_the_lease_and_traffic_resumes(
        hosts: Hosts, spawn: Callable[..., Child]) -> None:
    common = {"lease_ms": LEASE_MS, "extra": {"connect/retry": RETRY}}
    a = spawn(["--settings", json.dumps({**common, "listen": [f"tcp/{hosts.addr_a}:7447"]}),
               "--watch", "eica/t/actor/*", "--subscribe", "eica/t/sensor/*"],
              prefix=hosts.prefix(hosts.ns_a))
    a.expect(lambda e: e["event"] == "ready", PATIENCE_S)
    b = spawn(["--settings", json.dumps({**common, "listen": [],
                                         "connect": [f"tcp/{hosts.addr_a}:7447"]}),
               "--presence", "eica/t/actor/b", "--publish", "eica/t/sensor/tick", "--rate", "50"],
              prefix=hosts.prefix(hosts.ns_b))
    a.expect(lambda e: e["event"] == "presence" and e["alive"], PATIENCE_S)
    before = a.expect(lambda e: e["event"] == "msg", PATIENCE_S)

    hosts.link(up=False)
    down_at = time.monotonic()
    a.expect(lambda e: e["event"] == "presence" and not e["alive"], LEASE_MS / 1000 + MARGIN_S)
    assert time.monotonic() - down_at <= LEASE_MS / 1000 + MARGIN_S
    assert b.proc.poll() is None and a.proc.poll() is None

    # B went on publishing at 50 Hz for at least the lease (~50 messages).
    hosts.link(up=True)
    a.expect(lambda e: e["event"] == "presence" and e["alive"], PATIENCE_S)
    after = a.expect(lambda e: e["event"] == "msg" and e["stamp"] > before["stamp"] + 25,
                     PATIENCE_S)
    # What B published while unrouted shows up as a gap in its sequence numbers.
    gap = after["stamp"] - before["stamp"] - 1
    delivered_between = after["stats"]["delivered"] - before["stats"]["delivered"] - 1
    assert after["stats"]["dropped"] >= 25
    assert after["stats"]["dropped"] + delivered_between == gap
    assert a.stop() == 0 and b.stop() == 0
