"""Helpers for the deployment tests: eica processes, configs on free ports, traces."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from zenoh_helpers import PATIENCE_S, ROOT, Child, child_env, free_port

DISTRIBUTED = ROOT / "configs" / "example-distributed.toml"
EXAMPLE = ROOT / "configs" / "example.toml"
ROUTER_ENDPOINT = "tcp/127.0.0.1:7447"


def eica(*args: str) -> list[str]:
    """``eica ARGS`` from the checkout (works before the package is installed)."""
    return [sys.executable, "-m", "eica_async", *args]


def router_cmd(*args: str) -> list[str]:
    """``eica router ARGS``, through the plugin's own entry (no installed entry point needed)."""
    return [sys.executable, "-m", "transports.zenoh.cli", "router", *args]


def distributed_config(tmp: Path, endpoint: str | None = None) -> tuple[Path, str]:
    """The distributed example with its router endpoint on a free loopback port."""
    endpoint = endpoint or f"tcp/127.0.0.1:{free_port()}"
    text = DISTRIBUTED.read_text(encoding="utf-8").replace(ROUTER_ENDPOINT, endpoint)
    path = tmp / "swarm.toml"
    path.write_text(text, encoding="utf-8")
    return path, endpoint


class Proc:
    """A child process whose stdout and stderr go to a file (no pipe to fill up)."""

    def __init__(self, argv: list[str], log: Path, prefix: list[str] | None = None,
                 new_session: bool = False) -> None:
        self.log = log
        self._out = log.open("w", encoding="utf-8")
        self.proc = subprocess.Popen([*(prefix or []), *argv], stdin=subprocess.DEVNULL,
                                     stdout=self._out, stderr=subprocess.STDOUT, env=child_env(),
                                     start_new_session=new_session)

    @property
    def pid(self) -> int:
        return self.proc.pid

    def text(self) -> str:
        self._out.flush()
        return self.log.read_text(encoding="utf-8", errors="replace")

    def wait_for_line(self, needle: str, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        while needle not in self.text():
            if self.proc.poll() is not None:
                raise RuntimeError(f"{self.log.name} exited: {self.text()[-2000:]}")
            if time.monotonic() > deadline:
                raise TimeoutError(f"{needle!r} not in {self.log.name}: {self.text()[-2000:]}")
            time.sleep(0.05)

    def stop(self, sig: int = signal.SIGTERM, timeout: float = PATIENCE_S
             ) -> tuple[int, float]:
        """Signal, wait; returns (exit code, seconds it took)."""
        started = time.monotonic()
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
        try:
            code = self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise
        return code, time.monotonic() - started

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self._out.close()


class Procs:
    def __init__(self) -> None:
        self.items: list[Proc | Child] = []

    def start(self, argv: list[str], log: Path, prefix: list[str] | None = None,
              new_session: bool = False) -> Proc:
        proc = Proc(argv, log, prefix, new_session)
        self.items.append(proc)
        return proc

    def observer(self, args: list[str], prefix: list[str] | None = None) -> Child:
        """A zenoh node (tests/zenoh/node_proc.py) that prints what it sees as JSON lines."""
        child = Child(args, prefix)
        self.items.append(child)
        return child

    def close(self) -> None:
        # Kill in reverse order of start (nodes before the router they use).
        for item in reversed(self.items):
            item.close()


def group_pids(launcher_pid: int) -> dict[str, int]:
    """The ``eica node`` children of an ``eica launch`` process, by group."""
    import psutil

    out = {}
    for child in psutil.Process(launcher_pid).children():
        try:
            argv = child.cmdline()
        except psutil.NoSuchProcess:
            continue
        if "--group" in argv:
            out[argv[argv.index("--group") + 1]] = child.pid
    return out


def live_actors(config: Path, wanted: set[str], timeout: float = 2 * PATIENCE_S
                ) -> list[dict[str, Any]]:
    """``eica status --json`` rows, asked again until every actor in ``wanted`` is alive.

    One status call listens for a fixed window; processes that start slowly on a loaded
    machine may not be up by then, so the wait is on the actors, not on the window.
    """
    deadline = time.monotonic() + timeout
    while True:
        out = subprocess.run(eica("status", str(config), "--json", "--wait", "2"),
                             capture_output=True, text=True, timeout=PATIENCE_S,
                             env=child_env(), check=False)
        assert out.returncode in (0, 1), out.stderr  # 1: no actor answered (yet)
        rows: list[dict[str, Any]] = json.loads(out.stdout)
        if wanted <= {r["actor"] for r in rows if r["alive"]}:
            return rows
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out waiting for {sorted(wanted)} in eica status: {rows}")


def read_trace(path: Path) -> list[dict[str, Any]]:
    if not path.exists():
        return []
    lines = path.read_text(encoding="utf-8").splitlines()
    return [json.loads(line) for line in lines if line.endswith("}")]


def segments(trace: list[dict[str, Any]]) -> list[tuple[tuple[str, ...], float, int]]:
    """Run-length runs of command sources: (sources, start time, commands in the run).

    A reflex is a source of its own (``reflex:<name>``), so its interruptions show.
    """
    out: list[tuple[tuple[str, ...], float, int]] = []
    for rec in trace:
        src = rec["source"]
        key = tuple(src) if isinstance(src, list) else (f"reflex:{src}",)
        if out and out[-1][0] == key:
            out[-1] = (key, out[-1][1], out[-1][2] + 1)
        else:
            out.append((key, rec["t"], 1))
    return out


def plan_phases(trace: list[dict[str, Any]], min_commands: int = 5
                ) -> list[tuple[tuple[str, ...], float]]:
    """The blend's lasting phases: runs of at least ``min_commands``, reflexes left out.

    Short runs are transitions whose length depends on scheduling jitter.
    """
    phases: list[tuple[tuple[str, ...], float]] = []
    for key, start, n in segments([r for r in trace if isinstance(r["source"], list)]):
        if n >= min_commands and (not phases or phases[-1][0] != key):
            phases.append((key, start))
    return phases


def reflex_bursts(trace: list[dict[str, Any]], gap_s: float = 0.5) -> list[float]:
    """Start times of reflex bursts (a loud bang reaches the startle reflex once or twice)."""
    times = [r["t"] for r in trace if not isinstance(r["source"], list)]
    bursts: list[float] = []
    for t in times:
        if not bursts or t - bursts[-1] > gap_s:
            bursts.append(t)
    return bursts


def wait_until(cond: Callable[[], Any], timeout: float, what: str, step: float = 0.05) -> Any:
    deadline = time.monotonic() + timeout
    while True:
        value = cond()
        if value:
            return value
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out waiting for {what}")
        time.sleep(step)


def drain_events(child: Child) -> Iterator[dict[str, Any]]:
    """Every event the observer has printed so far (without waiting)."""
    while not child.events.empty():
        yield child.events.get_nowait()
