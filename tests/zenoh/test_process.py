"""Between OS processes: messages, presence, and a clean exit on SIGTERM."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
from collections.abc import Callable

import anyio
import pytest
from zenoh_helpers import PATIENCE_S, ROOT, Child, Recorder, child_env, free_port

from eica_async import Codec, Sample
from transports.zenoh import ZenohSettings, ZenohTransport

pytestmark = [pytest.mark.zenoh, pytest.mark.anyio]


async def test_pubsub_and_presence_between_two_processes(spawn: Callable[..., Child]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    child = spawn(["--settings", json.dumps({"listen": [endpoint]}),
                   "--presence", "eica/t/actor/echo",
                   "--echo", "eica/t/control/ping=eica/t/control/pong"])
    await anyio.to_thread.run_sync(child.expect, lambda e: e["event"] == "ready", 10.0)
    transport = ZenohTransport(ZenohSettings(listen=(), connect=(endpoint,)), Codec())
    await transport.start()
    try:
        presence, pongs = Recorder(), Recorder()
        transport.watch_presence("eica/t/actor/*", presence)
        transport.subscribe("eica/t/control/pong", pongs)
        with anyio.fail_after(PATIENCE_S):
            await presence.until(lambda items: ("eica/t/actor/echo", True) in items)
            i = 0
            while not pongs.items:  # until the child's echo route exists
                i += 1
                transport.publish("eica/t/control/ping", Sample(stamp=float(i), values={}))
                with anyio.move_on_after(0.05):
                    await pongs.until(bool)
            first = len(pongs.items)
            for j in range(50):
                transport.publish("eica/t/control/ping", Sample(stamp=1000.0 + j, values={}))
            await pongs.until(lambda items: len(items) >= first + 50)
        assert [m.stamp for _, m in pongs.items[-50:]] == [1000.0 + j for j in range(50)]
        # A session that held the process would hang it for good: the bound catches that,
        # and no wall-time figure is asserted (a loaded machine's exit can take seconds).
        assert await anyio.to_thread.run_sync(child.stop) == 0
        with anyio.fail_after(PATIENCE_S):
            await presence.until(lambda items: ("eica/t/actor/echo", False) in items)
    finally:
        await transport.aclose()


@pytest.mark.parametrize("inline", [False, True])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_node_with_an_open_session_exits_promptly_on_signal(
        spawn: Callable[..., Child], sig: signal.Signals, inline: bool) -> None:
    child = spawn(["--presence", "eica/t/actor/x", "--subscribe", "eica/t/**",
                   "--publish", "eica/t/sensor/tick", "--rate", "200",
                   *(["--inline"] if inline else [])])
    child.expect(lambda e: e["event"] == "ready", PATIENCE_S)
    child.expect(lambda e: e["event"] == "msg", PATIENCE_S)  # it is busy: publishing to itself
    child.proc.send_signal(sig)
    assert child.proc.wait(PATIENCE_S) == 0  # a hang is caught by the bound, not a stopwatch
    child.expect(lambda e: e["event"] == "closed", PATIENCE_S)


@pytest.mark.parametrize("subscribe", ["subscribe", "subscribe_inline"])
def test_a_process_that_forgets_to_close_its_session_still_exits(subscribe: str) -> None:
    # zenoh-python's callback threads are non-daemon; without the transport's
    # pre-join hook this script hangs forever at interpreter exit. An arrival handler's
    # thread may wait for the loop's lock then: the hook lets it go first.
    script = (
        "import anyio\n"
        "from eica_async._core.codec import Codec\n"
        "from transports.zenoh import ZenohSettings, ZenohTransport\n"
        "async def main():\n"
        "    t = ZenohTransport(ZenohSettings(), Codec())\n"
        "    await t.start()\n"
        f"    t.{subscribe}('eica/**', lambda k, m: None)\n"
        "    t.declare_presence('eica/t/actor/forgetful')\n"
        "anyio.run(main)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], cwd=ROOT, env=child_env(),
                            capture_output=True, timeout=PATIENCE_S)  # without it: forever
    assert result.returncode == 0, result.stderr
