"""Helpers for the zenoh tests: free loopback ports, transport pairs, child processes."""

from __future__ import annotations

import itertools
import json
import os
import queue
import socket
import subprocess
import sys
import threading
import time
from collections.abc import AsyncIterator, Callable, Iterator
from contextlib import asynccontextmanager, contextmanager
from pathlib import Path
from typing import Any

import anyio
import pytest

from eica_async import Codec, Sample
from transports.zenoh import ZenohSettings, ZenohTransport

ROOT = Path(__file__).resolve().parents[2]
NODE = Path(__file__).with_name("node_proc.py")
#: The bound of every wait for an event: it comes within a second on an idle machine, but on
#: a busy 2-core machine (CI; the suite beside stress-ng and builds: load 15) a Python
#: process took over 30 s to import and start. Waits return as soon as the event happens;
#: the bound only catches a hang.
PATIENCE_S = 60.0


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


class Recorder:
    """Collects what handlers receive (on the loop) and lets a test wait for a condition."""

    def __init__(self) -> None:
        self.items: list[Any] = []
        self._changed = anyio.Event()

    def __call__(self, *item: Any) -> None:
        self.items.append(item)
        self._changed.set()

    async def until(self, pred: Callable[[list[Any]], bool]) -> list[Any]:
        """Wait (under the caller's ``fail_after``) until ``pred(items)`` holds."""
        while not pred(self.items):
            self._changed = anyio.Event()
            await self._changed.wait()
        return self.items


@asynccontextmanager
async def transport_pair(codec_a: Codec | None = None, codec_b: Codec | None = None,
                         **common: Any) -> AsyncIterator[tuple[ZenohTransport, ZenohTransport]]:
    """Two sessions in this process: ``a`` listens on a free port, ``b`` connects to it."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    a = ZenohTransport(ZenohSettings(listen=(endpoint,), **common), codec_a or Codec())
    b = ZenohTransport(ZenohSettings(listen=(), connect=(endpoint,), **common),
                       codec_b or Codec())
    await a.start()
    try:
        await b.start()
        try:
            yield a, b
        finally:
            await b.aclose()
    finally:
        await a.aclose()


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH")) if p)
    return env


class Child:
    """A node process (``node_proc.py``) whose JSON-line events are read by a thread."""

    def __init__(self, args: list[str], prefix: list[str] | None = None) -> None:
        self.proc = subprocess.Popen(
            [*(prefix or []), sys.executable, str(NODE), *args],
            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=child_env())
        self.events: queue.Queue[dict[str, Any]] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith("{"):
                self.events.put(json.loads(line))

    def expect(self, pred: Callable[[dict[str, Any]], bool], timeout: float) -> dict[str, Any]:
        """The first event satisfying ``pred`` within ``timeout`` s (earlier ones are dropped)."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError("expected event did not come")
            try:
                event = self.events.get(timeout=left)
            except queue.Empty:
                continue
            if pred(event):
                return event

    def close(self) -> None:
        """Kill if still running, reap, and release the pipe."""
        if self.proc.poll() is None:
            self.proc.kill()
        self.proc.wait()
        self._reader.join(2.0)
        if self.proc.stdout is not None:
            self.proc.stdout.close()

    def stop(self, timeout: float = PATIENCE_S) -> int:
        if self.proc.poll() is None:
            self.proc.terminate()
        try:
            return self.proc.wait(timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            raise




class NamespacesUnavailable(Exception):
    """Network namespaces cannot be made here (not root, no iproute2, no netns support)."""


def ip(*args: str) -> None:
    subprocess.run(["ip", *args], check=True, capture_output=True, timeout=10)


class Hosts:
    """Two network namespaces joined by a veth pair: two hosts on ``10.<net>.0.0/24``."""

    def __init__(self, tag: str, net: int) -> None:
        self.ns_a, self.ns_b = f"{tag}a", f"{tag}b"
        self.dev_a, self.dev_b = f"{tag}va", f"{tag}vb"
        self.addr_a, self.addr_b = f"10.{net}.0.1", f"10.{net}.0.2"

    def prefix(self, ns: str) -> list[str]:
        """Run a command inside ``ns``."""
        return ["ip", "netns", "exec", ns]

    def link(self, up: bool) -> None:
        """Take host A's end of the link down or up (host B sees it as a cable pulled)."""
        ip("-n", self.ns_a, "link", "set", self.dev_a, "up" if up else "down")


@contextmanager
def two_hosts(net: int) -> Iterator[Hosts]:
    """Make the namespaces (raises ``NamespacesUnavailable``), delete them afterwards."""
    hosts = Hosts(f"e{os.getpid() % 100000}n{net}", net)
    try:
        ip("netns", "add", hosts.ns_a)
    except (OSError, subprocess.SubprocessError) as exc:
        raise NamespacesUnavailable(
            f"cannot make network namespaces here (needs root and iproute2): {exc}") from exc
    try:
        ip("netns", "add", hosts.ns_b)
        ip("link", "add", hosts.dev_a, "type", "veth", "peer", "name", hosts.dev_b)
        ip("link", "set", hosts.dev_a, "netns", hosts.ns_a)
        ip("link", "set", hosts.dev_b, "netns", hosts.ns_b)
        for ns, dev, addr in ((hosts.ns_a, hosts.dev_a, hosts.addr_a),
                              (hosts.ns_b, hosts.dev_b, hosts.addr_b)):
            ip("-n", ns, "addr", "add", f"{addr}/24", "dev", dev)
            ip("-n", ns, "link", "set", dev, "up")
            ip("-n", ns, "link", "set", "lo", "up")
        yield hosts
    finally:
        for ns in (hosts.ns_a, hosts.ns_b):  # deleting a namespace deletes its end of the veth
            subprocess.run(["ip", "netns", "del", ns], capture_output=True, timeout=10)



def hosts_or_skip(net: int) -> Iterator[Hosts]:
    """For a fixture, ``yield from hosts_or_skip(N)``: two hosts, or the test skipped where
    namespaces cannot be made."""
    try:
        with two_hosts(net) as made:
            yield made
    except NamespacesUnavailable as exc:
        pytest.skip(str(exc))


# A status key, not a sensor one: a probe still in flight when ``synced`` returns lands in
# the hand-off's queue of its QoS class, where it would take a place of a test's own samples.
PROBE_KEY = "eica/probe/status/sync"


async def synced(sub_side: ZenohTransport, pub_side: ZenohTransport) -> None:
    """Wait until every subscription ``sub_side`` declared so far is known to ``pub_side``.

    Declarations travel in order over one link, so once a probe subscription
    declared *after* them receives a probe, the earlier ones are routed too.
    (zenoh's ``matching_status`` turns true before the first put is routed.)
    """
    rec = Recorder()
    probe = sub_side.subscribe(PROBE_KEY, rec)
    try:
        with anyio.fail_after(PATIENCE_S):
            while not rec.items:
                pub_side.publish(PROBE_KEY, Sample(stamp=-1.0, values={}))
                with anyio.move_on_after(0.02):
                    await rec.until(bool)
    finally:
        probe.close()


async def eventually(cond: Callable[[], bool]) -> None:
    """Poll a condition set by deliveries that no handler of ours observes.

    Bounded by the caller's ``fail_after``.
    """
    for _ in itertools.count():
        if cond():
            return
        await anyio.sleep(0.005)


def block_loop_until(cond: Callable[[], bool], timeout: float,
                     state: Callable[[], object] = lambda: None) -> None:
    """Hold the loop thread (so no drain runs) until zenoh's threads make ``cond`` true;
    ``state`` says what was reached instead, in the error."""
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise TimeoutError(f"condition not reached while the loop was held: {state()}")
        time.sleep(0.001)
