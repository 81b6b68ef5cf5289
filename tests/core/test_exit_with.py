"""A process-pool worker ends with the process that owns the pool, however that one ends
(`eica evaluate`'s workers are children of the pool's fork server, which outlives it)."""

from __future__ import annotations

import signal
import subprocess
import sys

WORKER = """
import sys, time
from eica_async._core.runner import exit_with
exit_with(int(sys.argv[1]))
print("ready", flush=True)
time.sleep(60)
"""


def test_a_worker_ends_when_its_owner_is_killed() -> None:
    owner = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    worker = subprocess.Popen([sys.executable, "-c", WORKER, str(owner.pid)],
                              stdout=subprocess.PIPE, text=True)
    try:
        assert worker.stdout is not None
        assert worker.stdout.readline().strip() == "ready"
        assert worker.poll() is None  # the owner lives: the worker stays
        owner.kill()
        owner.wait(timeout=60)
        assert worker.wait(timeout=60) == -signal.SIGTERM
    finally:
        for p in (owner, worker):
            if p.poll() is None:
                p.kill()
                p.wait(timeout=10)
        if worker.stdout is not None:
            worker.stdout.close()
