"""A node still opening its zenoh session (a router that never answers, and a config that
waits for it for ever) stops on SIGTERM, on Ctrl-C and when its parent dies.

Before, ``zenoh.open`` ran in an anyio worker thread, which cancellation does not leave and
the interpreter joins at exit: such a node (``--follow-clock`` ones of a failed test were
seen alive 80 minutes later) stopped on nothing but SIGKILL.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from pathlib import Path

import psutil
import pytest
from deploy_helpers import PATIENCE_S, Procs, distributed_config, eica, wait_until

pytestmark = pytest.mark.zenoh

#: client mode, retrying the (absent) router for ever: zenoh.open does not return
WAIT_FOREVER = {'mode = "peer"': 'mode = "client"',
                '"connect/retry" = {': '"connect/timeout_ms" = -1\n"connect/exit_on_failure" = '
                                       'false\n"connect/retry" = {'}


def _stuck_config(tmp: Path) -> Path:
    config, _ = distributed_config(tmp)  # a free port: nobody listens there
    text = config.read_text(encoding="utf-8")
    for old, new in WAIT_FOREVER.items():
        assert old in text
        text = text.replace(old, new, 1)
    config.write_text(text, encoding="utf-8")
    return config


def _node(config: Path) -> list[str]:
    return eica("--log-level", "info", "node", str(config), "--group", "control",
                "--follow-clock")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_node_stuck_opening_its_session_stops_on_a_signal(procs: Procs, tmp_path: Path,
                                                            sig: signal.Signals) -> None:
    node = procs.start(_node(_stuck_config(tmp_path)), tmp_path / "node.log")
    node.wait_for_line("zenoh session opening", PATIENCE_S)
    code, _ = node.stop(sig)  # bounded: a hang is a TimeoutExpired, then a kill
    assert code == 0, node.text()
    assert "zenoh session open\"" not in node.text()  # it really was still opening
    assert "Traceback" not in node.text()


PARENT = """
import subprocess, sys, os
child = subprocess.Popen(sys.argv[1:] + ["--die-with-parent", str(os.getpid())])
print(child.pid, flush=True)
child.wait()
"""


def test_a_node_stuck_opening_its_session_stops_when_its_parent_dies(tmp_path: Path) -> None:
    log = (tmp_path / "node.log").open("w", encoding="utf-8")
    parent = subprocess.Popen([sys.executable, "-c", PARENT, *_node(_stuck_config(tmp_path))],
                              stdout=subprocess.PIPE, stderr=log, text=True)
    try:
        assert parent.stdout is not None
        node = psutil.Process(int(parent.stdout.readline()))
        wait_until(lambda: "zenoh session opening" in (tmp_path / "node.log").read_text(),
                   PATIENCE_S, "the node to start opening its session")
        parent.kill()  # SIGKILL: no chance to stop its child itself
        parent.wait(PATIENCE_S)
        node.wait(PATIENCE_S)  # raises psutil.TimeoutExpired if it outlives its parent
    finally:
        if parent.poll() is None:
            parent.kill()
            parent.wait()
        log.close()
        if parent.stdout is not None:
            parent.stdout.close()
        for p in psutil.Process().children(recursive=True):
            if p.pid != parent.pid:
                p.kill()
