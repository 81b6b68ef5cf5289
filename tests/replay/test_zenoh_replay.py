"""Record and replay over real zenoh on loopback: a remote recorder node, and a replay
across processes at a speed factor whose behaviour stays within stated tolerances."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import anyio
import pytest

from eica_async import ComponentRegistry, SwarmConfig, load_config, make_node, run
from eica_async.record import read_entries
from eica_async.record._sessions import record_remote

from .conftest import ReplayThrough
from .golden import GOLDEN, ROOT

pytestmark = pytest.mark.zenoh
#: every wait is on an event; this bound only catches a hang on a busy 2-core machine
PATIENCE_S = 60.0

REGISTRY = ComponentRegistry.with_plugins()
ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"
SPEED = 2.0
#: replay seconds a reflex may land off its recorded time: 2x real time on a shared machine,
#: where a scheduling pause of ~100 ms (seen here) is 0.2 s of replay time
TIME_TOL_S = 0.25


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


class _Proc:
    def __init__(self, argv: list[str], log: Path) -> None:
        self.log = log
        self._out = log.open("w", encoding="utf-8")
        self.proc = subprocess.Popen(argv, stdin=subprocess.DEVNULL, stdout=self._out,
                                     stderr=subprocess.STDOUT, env=_env())

    def wait_for(self, needle: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while needle not in self.log.read_text(encoding="utf-8", errors="replace"):
            if self.proc.poll() is not None or time.monotonic() > deadline:
                raise AssertionError(f"{self.log.name}: no {needle!r}:\n{self.log.read_text()}")
            time.sleep(0.05)  # polling a child process's log, not pacing the test

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(PATIENCE_S)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._out.close()


@pytest.fixture
def router(tmp_path: Path) -> Iterator[str]:
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    proc = _Proc([sys.executable, "-m", "transports.zenoh.cli", "router", "--listen", endpoint],
                 tmp_path / "router.log")
    try:
        proc.wait_for("router ready", PATIENCE_S)
        yield endpoint
    finally:
        proc.close()


def _on(config_file: Path, endpoint: str, tmp: Path) -> Path:
    text = config_file.read_text(encoding="utf-8")
    assert ROUTER_ENDPOINT in text
    out = tmp / config_file.name
    out.write_text(text.replace(ROUTER_ENDPOINT, endpoint), encoding="utf-8")
    return out


def test_remote_recorder_records_a_swarm_over_zenoh(router: str, tmp_path: Path) -> None:
    config = load_config(_on(ROOT / "configs" / "example-distributed.toml", router, tmp_path),
                         REGISTRY)
    out = tmp_path / "remote.mcap"

    async def main() -> int:
        started = anyio.Event()
        async with anyio.create_task_group() as tg:
            counted: list[int] = []

            async def recorder() -> None:
                counted.append(await record_remote(config, out, None, started=started))

            tg.start_soon(recorder)
            await started.wait()  # its transport is up and subscribed
            node = make_node(config, virtual=False, registry=REGISTRY)
            await node.run(3.0)
            published.append(node.transport.stats.published)
            tg.cancel_scope.cancel()
        return len(counted)

    published: list[int] = []
    run(main)
    entries, meta = read_entries(out)
    assert meta["recorder"] == "remote" and meta["clock"] == "real"
    keys = {e.key for e in entries}
    for category in ("sensor", "action", "command", "trace", "state", "status"):
        assert any(k.split("/")[2] == category for k in keys), category
    # every message the swarm published (a little may be lost in flight when it stops)
    assert published[0] * 0.97 <= len(entries) <= published[0]
    assert min(e.t_ns for e in entries) >= 0 and max(e.t_ns for e in entries) < 10e9


def _followers(config_path: Path, config: SwarmConfig, here: str,
               tmp: Path) -> list[_Proc]:
    procs = []
    try:
        for group in config.groups:
            if group == here:
                continue
            # --die-with-parent: a test killed by its timeout leaves no node behind
            p = _Proc([sys.executable, "-m", "eica_async", "--log-level", "info", "node",
                       str(config_path), "--group", group, "--follow-clock",
                       "--die-with-parent", str(os.getpid())], tmp / f"{group}.log")
            procs.append(p)
        for p in procs:
            p.wait_for("waiting for the replay clock", 3 * PATIENCE_S)
    except BaseException:  # a timeout too: stopped and their logs closed, not left to the GC
        for p in procs:
            p.close()
        raise
    return procs


def test_replay_across_processes_at_speed(router: str, tmp_path: Path,
                                          replay_through: ReplayThrough) -> None:
    """The example golden through example-distributed.toml: the sensor group replays here,
    motion and plans are `eica node --follow-clock` processes; at 2x speed the startle
    reflex fires at the recorded bangs within TIME_TOL_S, and the executer's and the plans'
    messages come all the way through: in every second of the recording, and never more of
    them than were recorded (their number is the nodes' cycles, which a loaded machine cuts:
    599 commands were recorded and 377 replayed at load 9, so the count is no test)."""
    golden = GOLDEN["example-6s.mcap"]
    path = _on(ROOT / "configs" / "example-distributed.toml", router, tmp_path)
    config = load_config(path, REGISTRY)
    here = next(a.group for a in config.actors if a.kind == "example.noise")
    procs = _followers(path, config, here, tmp_path)
    try:
        out = replay_through(golden.path, config, virtual=False, speed=SPEED, group=here)
    finally:
        for p in procs:
            p.close()
    recorded, replayed = out.recorded, out.outputs
    bangs = [t for t, _ in recorded.by_topic["reflex/startle"]]
    fired = [t for t, _ in replayed.by_topic.get("reflex/startle", [])]
    assert len(fired) >= len(bangs) // 2 and fired
    offsets = [min(abs(f - b) for b in bangs) for f in fired]
    assert all(o < TIME_TOL_S for o in offsets), offsets
    for topic in ("command/head", "action/sweep", "trace/head"):
        rec = [t for t, _ in recorded.by_topic[topic]]
        rep = [t for t, _ in replayed.by_topic.get(topic, [])]
        assert len(rep) <= 1.2 * len(rec), (topic, len(rec), len(rep))  # nothing doubled
        seconds = range(int(min(rec)), int(max(rec)))
        silent = [s for s in seconds if not any(s <= t < s + 1 for t in rep)]
        assert not silent, (topic, silent)
