"""A node's zenoh runtime has one receiving worker unless the user says otherwise
(``ZENOH_RUNTIME``; decision 0162)."""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
from zenoh_helpers import PATIENCE_S, child_env, free_port

pytestmark = pytest.mark.zenoh

# Two transports on loopback, one message across; then zenoh's rx workers are counted by
# thread name (tokio starts a pool's workers when the pool is built).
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
        print(sum(n.startswith("rx-") for n in names), os.environ["ZENOH_RUNTIME"])
        await b.aclose()
        await a.aclose()

    anyio.run(main)
""")


def _rx_workers(env: dict[str, str]) -> tuple[int, str]:
    done = subprocess.run([sys.executable, "-c", _SCRIPT, str(free_port())], env=env,
                          capture_output=True, text=True, timeout=PATIENCE_S)
    assert done.returncode == 0, done.stderr[-2000:]
    count, runtime = done.stdout.strip().splitlines()[-1].split(maxsplit=1)  # after log lines
    return int(count), runtime.strip()


@pytest.mark.skipif(not os.path.isdir("/proc/self/task"), reason="counts threads in /proc")
def test_a_node_receives_on_one_zenoh_worker_unless_told_otherwise() -> None:
    env = child_env()
    env.pop("ZENOH_RUNTIME", None)
    assert _rx_workers(env) == (1, "(rx: (worker_threads: 1))")
    env["ZENOH_RUNTIME"] = "(rx: (worker_threads: 3))"
    assert _rx_workers(env) == (3, "(rx: (worker_threads: 3))")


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
