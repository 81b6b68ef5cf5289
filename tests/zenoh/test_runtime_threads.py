"""A node's zenoh runtime has four receiving workers unless the user says otherwise
(``ZENOH_RUNTIME``; decision 0145), so that links dying with a host do not stall the others,
and no ``net`` thread of its own: that pool runs on the receiving workers (decision 0225)."""

from __future__ import annotations

import itertools
import json
import os
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable, Iterator

import pytest
from zenoh_helpers import (
    PATIENCE_S,
    Child,
    Hosts,
    child_env,
    free_port,
    hosts_or_skip,
)

pytestmark = pytest.mark.zenoh

# Two transports on loopback, one message across; then zenoh's rx and net workers are counted
# by thread name (tokio starts a pool's workers when the pool is built).
_SCRIPT = textwrap.dedent("""
    import os, sys, anyio
    from eica_async import Codec, Sample
    from transports.zenoh.settings import ZenohSettings
    from transports.zenoh.transport import ZenohTransport

    async def main():
        endpoint = f"tcp/127.0.0.1:{sys.argv[1]}"
        a = ZenohTransport(ZenohSettings(listen=(endpoint,)), Codec())
        b = ZenohTransport(ZenohSettings(listen=(), connect=(endpoint,)), Codec())
        await a.start()
        await b.start()
        got = anyio.Event()
        a.subscribe("eica/t/percept/x", lambda key, msg: got.set())
        with anyio.fail_after(30):
            while not got.is_set():
                b.publish("eica/t/percept/x", Sample(stamp=1.0, values={}))
                with anyio.move_on_after(0.1):
                    await got.wait()
        names = [open(f"/proc/self/task/{t}/comm").read().strip()
                 for t in os.listdir("/proc/self/task")]
        print(sum(n.startswith("rx-") for n in names), sum(n.startswith("net-") for n in names),
              os.environ["ZENOH_RUNTIME"])
        await b.aclose()
        await a.aclose()

    anyio.run(main)
""")


def _workers(env: dict[str, str]) -> tuple[int, int, str]:
    """zenoh's rx and net threads in a process with two sessions, and its ``ZENOH_RUNTIME``."""
    done = subprocess.run([sys.executable, "-c", _SCRIPT, str(free_port())], env=env,
                          capture_output=True, text=True, timeout=PATIENCE_S)
    assert done.returncode == 0, done.stderr[-2000:]
    rx, net, runtime = done.stdout.strip().splitlines()[-1].split(maxsplit=2)  # after logs
    return int(rx), int(net), runtime.strip()


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads in /proc")
def test_a_node_receives_on_four_zenoh_workers_unless_told_otherwise() -> None:
    env = child_env()
    env.pop("ZENOH_RUNTIME", None)
    default = "(rx: (worker_threads: 4), net: (handover: rx))"
    # Beside its workers a pool may have started blocking threads (net-1 here; rx-4 once
    # net's work runs on rx), so the counts are bounds.
    rx, net, runtime = _workers(env)
    assert (rx >= 4, net, runtime) == (True, 0, default)
    env["ZENOH_RUNTIME"] = "(rx: (worker_threads: 3))"
    rx, net, runtime = _workers(env)
    assert (rx, net >= 1, runtime) == (3, True, "(rx: (worker_threads: 3))")


def test_a_malformed_zenoh_runtime_is_one_transport_error_not_a_hang() -> None:
    # zenoh panics on it (a BaseException from zenoh-python); the session opens in a thread
    # of its own, which must hand that back rather than leave the node waiting for ever.
    script = textwrap.dedent("""
        import anyio
        from eica_async import Codec, TransportError
        from transports.zenoh.settings import ZenohSettings
        from transports.zenoh.transport import ZenohTransport

        async def main():
            try:
                await ZenohTransport(ZenohSettings(), Codec()).start()
            except TransportError as exc:
                print("refused:", exc)

        anyio.run(main)
    """)
    env = child_env()
    env["ZENOH_RUNTIME"] = "(rx: "
    done = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                          text=True, timeout=PATIENCE_S)
    last = done.stdout.strip().splitlines()[-1]
    assert last.startswith("refused: zenoh failed to open a session"), done.stderr[-2000:]
    assert "is ZENOH_RUNTIME='(rx: ' right?" in last


LEASE_MS = 1000
LINGER_S = 10.0   # zenoh's TCP links close with SO_LINGER 10 s
WATCH_S = 1.0 + LINGER_S + 2.0   # the lease, then the linger, then a margin
STALL_S = 3.0     # a loaded 2-core machine's hiccups stay well under the linger


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    yield from hosts_or_skip(233)


def test_peers_lost_with_a_host_do_not_stall_a_node_receiving_from_the_others(
        hosts: Hosts, spawn: Callable[..., Child]) -> None:
    """A receiver on host A sends to two peers on host B and gets 100 Hz from a peer on A.
    Taking the link down leaves unsent data in its sockets to B: closing each (at the lease)
    blocks a zenoh worker for up to 10 s. With one worker (``ZENOH_RUNTIME='(rx:
    (worker_threads: 1))'`` makes this test fail) or two, the messages from A stopped for
    ~10 s; with eica's default they keep coming."""
    router = f"tcp/{hosts.addr_a}:7447"
    common = {"lease_ms": LEASE_MS, "listen": []}
    in_a, in_b = hosts.prefix(hosts.ns_a), hosts.prefix(hosts.ns_b)
    receiver = spawn(["--settings", json.dumps({**common, "listen": [router]}),
                      "--subscribe", "eica/t/sensor/a",
                      "--publish", "eica/t/percept/r", "--rate", "200"], prefix=in_a)
    receiver.expect(lambda e: e["event"] == "ready", PATIENCE_S)
    far = [spawn(["--settings", json.dumps({**common, "connect": [router]}),
                  "--subscribe", "eica/t/percept/r"], prefix=in_b) for _ in range(2)]
    near = spawn(["--settings", json.dumps({**common, "connect": [router]}),
                  "--publish", "eica/t/sensor/a", "--rate", "100"], prefix=in_a)
    for child in far:   # both B peers linked and getting the receiver's stream
        child.expect(lambda e: e["event"] == "msg", PATIENCE_S)
    receiver.expect(lambda e: e["event"] == "msg", PATIENCE_S)

    hosts.link(up=False)
    down_at = time.monotonic()
    arrivals = [down_at]
    while time.monotonic() < down_at + WATCH_S:
        try:
            arrivals.append(receiver.expect(lambda e: e["event"] == "msg", 1.0)["t"])
        except TimeoutError:
            continue
    arrivals.append(time.monotonic())
    longest = max(b - a for a, b in itertools.pairwise(arrivals))
    assert longest < STALL_S, f"no message from host A's peer for {longest:.1f} s"
    assert near.proc.poll() is None and all(c.proc.poll() is None for c in far)
