"""Benchmarks: the eica zenoh transport against raw eclipse-zenoh, side by side.

Two OS processes on loopback, ~100-byte messages (an encoded ``Sample``). The
driver (this process) pings, floods and paces; a peer process (this module run
with ``--peer eica|raw``) echoes pings and counts what it receives. The eica
peer goes through ``ZenohTransport`` and the codec on both ends (decode,
handler, encode); the raw peer uses a plain zenoh callback on the same keys
with the same zenoh QoS (priority DATA, congestion control BLOCK).

Run: ``python -m transports.zenoh.bench`` (prints one JSON object).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import queue
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Iterator
from typing import Any

import anyio
import structlog
import zenoh

from eica_async import Codec, Message, QoS, Sample
from eica_async.lowlevel import precise_loop

from .settings import ZenohSettings
from .transport import ZenohTransport

PINGS = 1000          # per round
FLOOD = 100_000       # per round
ROUNDS = 3            # raw and eica alternate, so drifting machine load hits both
PACED_HZ = 460.0
PACED_S = 6.0         # per side, split over the rounds
MARK_STAMP = -1.0     # a Sample with this stamp ends a counted segment; values["seg"] numbers it
MAX_SEGMENTS = 256    # segment numbers the raw peer knows the marks of
_MARK_TRIES = 40
_MARK_WAIT_S = 0.25


def keys(kind: str) -> tuple[str, str, str]:
    """Ping, pong and data keys of one peer kind (both peers run at once)."""
    base = f"eica/bench/percept/{kind}"
    # Marks travel on the data key, so they arrive after every message before them.
    return f"{base}_ping", f"{base}_pong", f"{base}_data"


def bench_zenoh(pings: int = PINGS, flood: int = FLOOD, rounds: int = ROUNDS,
                paced_s: float = PACED_S, loop: str = "select",
                lowlatency: bool = False) -> dict[str, float]:
    """Round-trip latency, one-way throughput and subscriber CPU at 460 Hz, eica vs raw.

    ``loop``: the eica side's event loop, "select" (what ``eica node`` runs:
    ``runner.precise_loop``) or "epoll" (asyncio's default). The raw side has none.
    ``lowlatency``: every session on zenoh's low-latency transport (decision 0149).
    """
    port = _free_port()
    settings = ZenohSettings(listen=(f"tcp/127.0.0.1:{port}",), lowlatency=lowlatency)
    endpoint = f"tcp/127.0.0.1:{port}"
    with _peer("raw", endpoint, loop, lowlatency) as raw_peer, \
            _peer("eica", endpoint, loop, lowlatency) as eica_peer:
        return anyio.run(_drive, settings, raw_peer, eica_peer, pings, flood, rounds, paced_s,
                         backend_options=_loop_options(loop))


def _loop_options(loop: str) -> dict[str, Any]:
    if loop == "select":
        return {"loop_factory": precise_loop}
    if loop == "epoll":
        return {}
    raise ValueError(f"loop must be 'select' or 'epoll', not {loop!r}")


async def _drive(settings: ZenohSettings, raw_peer: _Peer, eica_peer: _Peer, pings: int,
                 flood: int, rounds: int, paced_s: float) -> dict[str, float]:
    transport = ZenohTransport(settings, Codec())
    await transport.start()
    raw = _RawDriver(transport.session)
    eica = _EicaDriver(transport)
    try:
        raw.wait_for_peer(raw_peer)
        await eica.wait_for_peer(eica_peer)
        lat: dict[str, list[float]] = {"raw": [], "eica": []}
        rate: dict[str, list[float]] = {"raw": [], "eica": []}
        got: dict[str, list[float]] = {"raw": [], "eica": []}
        for _ in range(rounds):
            lat["raw"] += raw.latencies(pings)
            lat["eica"] += await eica.latencies(pings)
        for _ in range(rounds):
            for kind, seg in (("raw", raw.segment(raw_peer, flood, None)),
                              ("eica", await eica.segment(eica_peer, flood, None))):
                rate[kind].append(_rate(seg))
                got[kind].append(seg["count"] / flood)
        # Paced rounds alternate too (each side's time split in rounds, raw then eica):
        # one segment per side let a burst of someone else's load land on one side only
        # (per-run CPU ratios 1.2-2.8 here in one session).
        paced = max(1, int(PACED_HZ * paced_s / rounds))
        cpu: dict[str, list[float]] = {"raw": [], "eica": []}
        for _ in range(rounds):
            cpu["raw"].append(_cpu(raw.segment(raw_peer, paced, PACED_HZ)))
            cpu["eica"].append(_cpu(await eica.segment(eica_peer, paced, PACED_HZ)))
    finally:
        await transport.aclose()
    out = {
        "latency_p50_us": _pct(lat["eica"], 50), "latency_p99_us": _pct(lat["eica"], 99),
        "raw_latency_p50_us": _pct(lat["raw"], 50), "raw_latency_p99_us": _pct(lat["raw"], 99),
        "msgs_per_s": _median(rate["eica"]), "raw_msgs_per_s": _median(rate["raw"]),
        "subscriber_cpu_us_per_msg_460hz": _median(cpu["eica"]),
        "raw_subscriber_cpu_us_per_msg_460hz": _median(cpu["raw"]),
    }
    figures = {k: round(v, 1) for k, v in out.items()}
    # A flood faster than the subscriber: what share reached the handler (the rest was
    # dropped at the hand-off queue and counted there, or by zenoh).
    figures["flood_delivered_fraction"] = round(min(got["eica"]), 3)
    figures["raw_flood_delivered_fraction"] = round(min(got["raw"]), 3)
    return figures


# --- the message both sides send ----------------------------------------------
def _message(i: int) -> Sample:
    return Sample(stamp=float(i), values={k: 0.5 * i for k in "abcdef"})


def _mark(seg: int) -> Sample:
    """The end of segment ``seg`` (a repeated mark of an earlier one must not end a later one)."""
    return Sample(stamp=MARK_STAMP, values={"seg": float(seg)})


# --- the drivers: raw zenoh, and the eica transport ----------------------------
class _RawDriver:
    """Plain zenoh publishers and a callback, on the driver's session."""

    def __init__(self, session: zenoh.Session) -> None:
        ping, pong, data = keys("raw")
        qos: dict[str, Any] = {"priority": zenoh.Priority.DATA,
                               "congestion_control": zenoh.CongestionControl.BLOCK}
        self.ping = session.declare_publisher(ping, **qos)
        self.data = session.declare_publisher(data, **qos)
        self.pong = threading.Event()
        self.sub = session.declare_subscriber(pong, lambda _s: self.pong.set())
        codec = Codec()
        self.payloads = [codec.encode(_message(i)) for i in range(64)]
        self.marks = [codec.encode(_mark(seg)) for seg in range(MAX_SEGMENTS)]
        self.seg = 0

    def wait_for_peer(self, peer: _Peer) -> None:
        deadline = time.monotonic() + 10.0
        while not self.pong.is_set():
            if time.monotonic() > deadline:
                raise TimeoutError("raw bench peer did not answer")
            self.ping.put(self.payloads[0])
            self.pong.wait(0.05)
        self.data.put(self.marks[0])
        peer.report(0)  # discard the warm-up segment

    def latencies(self, n: int) -> list[float]:
        out = []
        for i in range(n):
            self.pong.clear()
            t0 = time.perf_counter()
            self.ping.put(self.payloads[i & 63])
            if self.pong.wait(1.0):
                out.append((time.perf_counter() - t0) * 1e6)
        return out

    def segment(self, peer: _Peer, n: int, hz: float | None) -> dict[str, float]:
        put, payloads = self.data.put, self.payloads
        self.seg += 1
        mark = self.marks[self.seg]
        for i in _paced(n, hz):
            put(payloads[i & 63])
        for _ in range(_MARK_TRIES):
            put(mark)
            seg = peer.try_report(_MARK_WAIT_S, self.seg)
            if seg is not None:
                return seg
        raise RuntimeError("raw bench peer never saw the end mark")


class _EicaDriver:
    """The same pattern through ``ZenohTransport``: encode, hand-off, decode, handler."""

    def __init__(self, transport: ZenohTransport) -> None:
        self.transport = transport
        self.ping, pong, self.data = keys("eica")
        self.pong = anyio.Event()
        transport.subscribe(pong, self._on_pong)
        self.msgs = [_message(i) for i in range(64)]
        self.seg = 0

    def _on_pong(self, _key: str, _msg: Message) -> None:
        self.pong.set()

    async def wait_for_peer(self, peer: _Peer) -> None:
        with anyio.fail_after(10.0):
            while not self.pong.is_set():
                self.transport.publish(self.ping, self.msgs[0])
                with anyio.move_on_after(0.05):
                    await self.pong.wait()
        self.transport.publish(self.data, _mark(0))
        await anyio.to_thread.run_sync(peer.report, 0)

    async def latencies(self, n: int) -> list[float]:
        out = []
        publish, ping, msgs = self.transport.publish, self.ping, self.msgs
        for i in range(n):
            self.pong = anyio.Event()
            t0 = time.perf_counter()
            publish(ping, msgs[i & 63])
            with anyio.move_on_after(1.0):
                await self.pong.wait()
                out.append((time.perf_counter() - t0) * 1e6)
        return out

    async def segment(self, peer: _Peer, n: int, hz: float | None) -> dict[str, float]:
        publish, data, msgs = self.transport.publish, self.data, self.msgs
        self.seg += 1
        mark = _mark(self.seg)
        for i in _paced(n, hz):
            publish(data, msgs[i & 63], QoS.DEFAULT)
        # The mark can be lost when the peer's hand-off queue overflows: repeat it.
        for _ in range(_MARK_TRIES):
            publish(data, mark, QoS.DEFAULT)
            seg = await anyio.to_thread.run_sync(peer.try_report, _MARK_WAIT_S, self.seg)
            if seg is not None:
                return seg
        raise RuntimeError("eica bench peer never saw the end mark")


def _paced(n: int, hz: float | None) -> Iterator[int]:
    """Indices 0..n-1, yielded at ``hz`` on absolute deadlines (or at once)."""
    if hz is None:
        yield from range(n)
        return
    start = time.perf_counter()
    for i in range(n):
        delay = start + i / hz - time.perf_counter()
        if delay > 0:
            time.sleep(delay)
        yield i


# --- the peer process -----------------------------------------------------------
class _Peer:
    """The peer's reports (one JSON line per mark), read by a thread so waits can time out."""

    def __init__(self, proc: subprocess.Popen[str]) -> None:
        self.proc = proc
        self.reports: queue.Queue[dict[str, float]] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            if line.startswith('{"count"'):
                self.reports.put(json.loads(line))

    def report(self, seg: int, timeout: float = 30.0) -> dict[str, float]:
        out = self.try_report(timeout, seg)
        if out is None:
            code = self.proc.poll()
            raise RuntimeError(f"bench peer sent no report (exit code {code})")
        return out

    def try_report(self, timeout: float, seg: int) -> dict[str, float] | None:
        """The report ending segment ``seg``; earlier segments' reports are skipped."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                report = self.reports.get(timeout=max(0.0, deadline - time.monotonic()))
            except queue.Empty:
                return None
            if report["seg"] == seg:
                return report


@contextlib.contextmanager
def _peer(kind: str, endpoint: str, loop: str, lowlatency: bool) -> Iterator[_Peer]:
    env = dict(os.environ)
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    proc = subprocess.Popen(
        [sys.executable, "-m", "transports.zenoh.bench", "--peer", kind, "--connect", endpoint,
         "--loop", loop, *(["--lowlatency"] if lowlatency else [])],
        stdout=subprocess.PIPE, stdin=subprocess.PIPE, text=True, env=env)
    try:
        yield _Peer(proc)
    finally:
        assert proc.stdin is not None
        proc.stdin.close()  # the peer exits when its stdin closes
        try:
            proc.wait(5.0)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


class _Counter:
    """Counts a segment of messages; a mark ends it and prints its figures.

    The driver repeats a mark until it hears back, so a copy of an old mark can
    arrive inside the next segment: only a higher segment number ends a segment.
    """

    def __init__(self, emit: Callable[[str], None] = print) -> None:
        self.count, self.first, self.last, self.cpu0 = 0, 0.0, 0.0, 0.0
        self.seg = -1
        self.emit = emit

    def hit(self) -> None:
        now = time.perf_counter()
        if self.count == 0:
            self.first, self.cpu0 = now, time.process_time()
        self.count += 1
        self.last = now

    def mark(self, seg: int) -> None:
        if seg <= self.seg:
            return
        cpu = time.process_time() - self.cpu0 if self.count else 0.0
        self.emit(json.dumps({"count": self.count, "wall": self.last - self.first, "cpu": cpu,
                              "seg": seg}))
        self.seg, self.count = seg, 0


def _peer_raw(endpoint: str, lowlatency: bool) -> None:
    settings = ZenohSettings(listen=(), connect=(endpoint,), lowlatency=lowlatency)
    session = zenoh.open(settings.to_zenoh_config())
    ping, pong_key, data = keys("raw")
    pong = session.declare_publisher(pong_key, priority=zenoh.Priority.DATA,
                                     congestion_control=zenoh.CongestionControl.BLOCK)
    counter = _Counter(_emit)
    codec = Codec()
    marks = {codec.encode(_mark(seg)): seg for seg in range(MAX_SEGMENTS)}

    def on_data(sample: zenoh.Sample) -> None:
        seg = marks.get(sample.payload.to_bytes())
        if seg is None:
            counter.hit()
        else:
            counter.mark(seg)

    subs = [session.declare_subscriber(ping, lambda s: pong.put(s.payload.to_bytes())),
            session.declare_subscriber(data, on_data)]
    sys.stdin.read()
    del subs
    session.close()  # type: ignore[no-untyped-call]


async def _peer_eica(endpoint: str, lowlatency: bool) -> None:
    transport = ZenohTransport(ZenohSettings(listen=(), connect=(endpoint,),
                                             lowlatency=lowlatency), Codec())
    await transport.start()
    counter = _Counter(_emit)
    ping, pong, data = keys("eica")

    def on_ping(_key: str, msg: Message) -> None:
        transport.publish(pong, msg)

    def on_data(_key: str, msg: Message) -> None:
        if isinstance(msg, Sample) and msg.stamp == MARK_STAMP:
            counter.mark(int(msg.values.get("seg", -1.0)))
        else:
            counter.hit()

    transport.subscribe(ping, on_ping)
    transport.subscribe(data, on_data)
    await anyio.to_thread.run_sync(sys.stdin.read, abandon_on_cancel=True)
    await transport.aclose()


def _emit(line: str) -> None:
    print(line, flush=True)


# --- figures --------------------------------------------------------------------
def _pct(values: list[float], p: float) -> float:
    if not values:
        return float("nan")
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(len(ordered) * p / 100))]


def _rate(seg: dict[str, float]) -> float:
    return (seg["count"] - 1) / seg["wall"] if seg["wall"] > 0 else float("nan")


def _median(values: list[float]) -> float:
    return sorted(values)[len(values) // 2] if values else float("nan")


def _cpu(seg: dict[str, float]) -> float:
    return seg["cpu"] / seg["count"] * 1e6 if seg["count"] else float("nan")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port: int = s.getsockname()[1]
        return port


def main(argv: list[str] | None = None, emit: Callable[[str], None] = print) -> int:
    parser = argparse.ArgumentParser(prog="python -m transports.zenoh.bench")
    parser.add_argument("--peer", choices=("raw", "eica"))
    parser.add_argument("--connect")
    parser.add_argument("--loop", choices=("select", "epoll"), default="select",
                        help="the eica side's event loop (eica nodes run on select)")
    parser.add_argument("--lowlatency", action="store_true",
                        help="zenoh's low-latency transport on every session (decision 0149)")
    args = parser.parse_args(argv)
    if args.peer:  # stdout carries the figures: logs go to stderr
        structlog.configure(logger_factory=structlog.PrintLoggerFactory(sys.stderr))
    if args.peer == "raw":
        _peer_raw(args.connect, args.lowlatency)
    elif args.peer == "eica":
        anyio.run(_peer_eica, args.connect, args.lowlatency,
                  backend_options=_loop_options(args.loop))
    else:
        emit(json.dumps(bench_zenoh(loop=args.loop, lowlatency=args.lowlatency)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
