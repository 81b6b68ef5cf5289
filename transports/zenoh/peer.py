"""``eica bench peer``: a two-node pipeline in eica (over zenoh and in one process) and in
dora-rs, side by side, alternating rounds in one run.

The pipeline: a sender at 500 Hz publishing small msgpack messages (~80 bytes) stamped
on a time base both processes share, and a receiver in another OS process that measures
one-way latency over ``messages`` messages (after ``warmup`` unmeasured ones). Every
system is started the way its users start it: ``eica launch CONFIG --router`` (a zenoh
router and one ``eica node`` per group), ``eica run CONFIG`` (both actors in one
process, in-process transport) and ``dora run dataflow.yml`` (dora-rs 1.1 from PyPI,
the ``bench`` extra). The eica receiver ends the run itself (``Actor.end_run``) with
its figures, which ``eica launch`` / ``eica run`` print on standard output.

Time bases: eica's actors stamp and read ``self.now``, the node clock, which counts
from the launcher's origin in every process of one launch; dora's nodes stamp
``time.perf_counter_ns()`` (CLOCK_MONOTONIC, one per machine). Start-up is the one
figure that needs the bench's own clock: each node's user code notes
``time.monotonic()`` when it first runs, and the bench compares the latest with the
moment it spawned the command.

Two floors run alongside: the same pipeline in plain zenoh-python, no eica (a router and
two peer processes, as ``eica launch --router`` starts them, with eica's default-QoS put
settings and zenoh thread pools, ``ZENOH_RUNTIME``). ``zraw``: a sender thread, and the
receiver's work done in zenoh-python's subscriber callback (what zenoh-python itself
gives). ``zloop``: an asyncio loop at each end (the sender on a loop timer; the callback
hands each sample to the loop through an eventfd and a task wakes for it): what an asyncio
runtime on zenoh-python starts from.

Pacing: eica's configs set ``timer_slack_s = 0``, so the sender publishes one ping every
2 ms as dora's timer and zraw's thread do. Under the runtime's default slack (decision
0217) a 500 Hz actor's ticks fall two or three to a 5 ms slot, which is another pipeline:
bursts, stamped after the slack's delay. That one runs on request as ``eica_slack``.

Transport: eica's configs and the floors run on zenoh's ordinary transport, what a config
without ``[transport.zenoh] lowlatency`` gets. ``eica_lowlatency`` is the same eica
pipeline with ``lowlatency = true`` (zenoh's low-latency transport, which a ``put`` writes
to the link on the publishing thread; decision 0149, and docs/deployment.md says what it
gives up), run every time; ``zraw_lowlatency`` and ``zloop_lowlatency`` on request.

Figures per system: p50/p99 latency (us), the receiver process's CPU per measured
message (us; in one process that CPU includes the sender's), start-up (s), and the
CPU of the whole process tree (s: every process the command started, waited for).
Reported: the median over rounds of each, plus every round's figures.
"""

from __future__ import annotations

import dataclasses
import json
import os
import resource
import shutil
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

from eica_async import Category, Message, Process, Stream, Topic, message

RATE_HZ = 500.0
MESSAGES = 2800
WARMUP = 250     # 0.5 s of messages, unmeasured: links and the receivers settle
ROUNDS = 3
PAD = 24          # payload bytes beyond the fields: an encoded ping is 92 bytes
SYSTEMS = ("eica", "inproc", "dora", "zraw", "zloop", "eica_lowlatency")
#: asked for by name only: eica's receiver on a waking stream instead of ``on_arrival``;
#: eica under the default timer slack (the sender's ticks grouped in 5 ms slots); the
#: floors on zenoh's low-latency transport
EXTRA_SYSTEMS = ("eica_stream", "eica_slack", "zraw_lowlatency", "zloop_lowlatency")
#: the timer slack of the bench's eica configs: none, a sender evenly paced (see above)
EVEN_PACING_S = 0.0
#: the bench's eica configs and floors run on zenoh's ordinary transport (see above);
#: ``*_lowlatency``: with ``[transport.zenoh] lowlatency = true``
LOWLATENCY = False
#: the floors: the same pipeline in plain zenoh-python, no eica (see ``_RAW_NODE``)
FLOORS = ("zraw", "zloop")
_ROUND_TIMEOUT_S = 120.0


@message("bench.PeerPing")
class PeerPing(Message):
    """One message of the pipeline: its number, when it was sent (node time), padding."""

    seq: int
    stamp: float
    started: float  # time.monotonic() when the sender's node started (start-up figure)
    pad: bytes


PEER_PING = Topic(Category.PERCEPT, "peer_ping", PeerPing, "the pipeline's pings")


@dataclasses.dataclass(frozen=True, slots=True)
class SenderParams:
    count: int = 0  # then the sender goes quiet; 0: until the run ends
    pad: int = PAD
    receiver: str = "receiver"


class PeerSender(Process):
    """Publishes one ``PeerPing`` a tick, once the receiver is present (liveliness)."""

    Params: ClassVar[type[Any]] = SenderParams
    base_rate_hz: ClassVar[float] = RATE_HZ
    output_ports = (PEER_PING,)

    async def on_start(self) -> None:
        self.started = time.monotonic()  # bench instrumentation only (start-up)
        self.receiver_here = False
        self.sent = 0
        self.pad = b"x" * self.params.pad
        watch = self.ctx.bus.transport.watch_presence(
            self.ctx.bus.key(Category.ALIVE, self.params.receiver), self._presence)
        self.closers.append(watch)

    def _presence(self, _name: str, alive: bool) -> None:
        self.receiver_here = alive

    async def step(self) -> None:
        count = self.params.count
        if not self.receiver_here or (count and self.sent >= count):
            return
        self.sent += 1
        self.publish(PEER_PING, PeerPing(self.sent, self.now, self.started, self.pad))


@dataclasses.dataclass(frozen=True, slots=True)
class ReceiverParams:
    messages: int = MESSAGES
    warmup: int = WARMUP
    #: note each ping as it arrives (``on_arrival``); False: a waking stream, drained by
    #: the step (the way before decision 0169, kept to compare)
    on_arrival: bool = True


class PeerReceiver(Process):
    """Notes every ``PeerPing``'s latency on the node clock as it arrives; after
    ``messages`` measured ones ends the run with its figures."""

    Params: ClassVar[type[Any]] = ReceiverParams
    base_rate_hz: ClassVar[float] = 10.0
    input_ports = (PEER_PING,)

    async def on_start(self) -> None:
        self.started = time.monotonic()  # bench instrumentation only (start-up)
        self.pings: Stream[PeerPing] | None = None
        if self.params.on_arrival:
            self.on_arrival(PEER_PING, self._note)
        else:
            self.pings = self.stream(PEER_PING, maxsize=8192, wake=True)
        self.latencies: list[float] = []
        self.seqs: list[int] = []
        self.sender_started = float("nan")
        self.cpu0 = 0.0
        self.done = False

    async def step(self) -> None:
        if self.pings is not None:
            for ping in self.pings.drain():
                self._note(ping)

    def _note(self, ping: PeerPing) -> None:
        if self.done:
            return
        now = self.now
        p: ReceiverParams = self.params
        self.sender_started = ping.started
        if ping.seq <= p.warmup:
            self.cpu0 = time.process_time()
            return
        if not self.latencies and self.cpu0 == 0.0:  # no warm-up asked for
            self.cpu0 = time.process_time()
        self.latencies.append(now - ping.stamp)
        self.seqs.append(ping.seq)
        if len(self.latencies) >= p.messages:
            self.done = True
            cpu = time.process_time() - self.cpu0
            self.end_run({
                "latencies_us": [round(x * 1e6, 1) for x in self.latencies],
                "seqs": self.seqs, "rx_cpu_s": cpu,
                "started": [self.started, self.sender_started],
                "dropped": self.pings.stats.dropped if self.pings is not None else 0,
            })


COMPONENTS = {"bench.peer_sender": PeerSender, "bench.peer_receiver": PeerReceiver}
MESSAGES_TYPES: tuple[type[Message], ...] = (PeerPing,)


# --- the dora-rs side ------------------------------------------------------------
_DORA_SENDER = '''\
import time, msgpack
from dora import Node
started = time.monotonic()
node = Node()
started = max(started, time.monotonic())
pad = b"x" * {pad}
sent = 0
for event in node:  # until the receiver says it is done (or the dataflow stops)
    if event["type"] == "INPUT":
        if event["id"] == "done":
            break
        sent += 1
        node.send_output("ping", msgpack.packb([sent, time.perf_counter_ns(), started, pad]))
    elif event["type"] == "STOP":
        break
'''

_DORA_RECEIVER = '''\
import json, time, msgpack
from dora import Node
node = Node()
started = time.monotonic()
lat, seqs, cpu0, sender_started, done = [], [], 0.0, float("nan"), False
for event in node:
    if event["type"] != "INPUT":
        if event["type"] == "STOP":
            break
        continue
    now = time.perf_counter_ns()
    seq, stamp, sender_started, _ = msgpack.unpackb(event["value"].to_numpy().tobytes())
    if done:
        continue
    if seq <= {warmup}:
        cpu0 = time.process_time()
        continue
    lat.append(round((now - stamp) / 1e3, 1))
    seqs.append(seq)
    if len(lat) >= {messages}:
        done = True
        cpu = time.process_time() - cpu0
        with open({out!r}, "w") as fh:
            json.dump({{"latencies_us": lat, "seqs": seqs, "rx_cpu_s": cpu,
                       "started": [started, sender_started]}}, fh)
        node.send_output("done", b"")
        break
'''

_DORA_FLOW = '''\
nodes:
  - id: sender
    path: sender.py
    inputs:
      tick: dora/timer/millis/{period_ms}
      done: receiver/done
    outputs:
      - ping
  - id: receiver
    path: receiver.py
    inputs:
      ping:
        source: sender/ping
        queue_size: 10000
    outputs:
      - done
'''


def dora_command() -> str | None:
    """The ``dora`` CLI next to this interpreter, or on PATH; None when not installed."""
    here = Path(sys.executable).parent / "dora"
    if here.exists():
        return str(here)
    return shutil.which("dora")


def dora_missing() -> str | None:
    """Why dora-rs cannot run here (None when it can)."""
    if dora_command() is None:
        return "dora-rs-cli is not installed (pip install -e '.[bench]')"
    try:
        import dora  # noqa: F401
    except ImportError as exc:
        return f"dora-rs is not importable: {exc}"
    return None


# --- running one round of one system ------------------------------------------------
@dataclasses.dataclass(slots=True)
class Run:
    """What one system's round measured."""

    latencies_us: list[float]
    rx_cpu_us_per_msg: float
    startup_s: float
    tree_cpu_s: float
    wall_s: float
    dropped: int = 0

    def p(self, q: float) -> float:
        xs = sorted(self.latencies_us)
        return xs[min(len(xs) - 1, int(q * len(xs)))]


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def child_env(bytecode: bool = True) -> dict[str, str]:
    """The environment every system runs in. ``bytecode``: as in a user's installation,
    Python's compiled modules are cached (``PYTHONDONTWRITEBYTECODE``, which some CI and
    sandbox environments set, makes every process compile eica's sources at start:
    ~0.3 s of CPU each)."""
    env = dict(os.environ)
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


def compile_sources(env: dict[str, str]) -> None:
    """What a user's first run does once: cache the bytecode of eica's own packages."""
    if "PYTHONDONTWRITEBYTECODE" in env:
        return
    import actors
    import eica_async
    import transports

    dirs = [str(Path(m.__file__).parent) for m in (eica_async, transports, actors)
            if m.__file__ is not None]
    subprocess.run([sys.executable, "-m", "compileall", "-q", *dirs], env=env,
                   capture_output=True, check=False, timeout=300)


def _run_command(argv: list[str], cwd: Path, timeout_s: float,
                 env: dict[str, str] | None = None) -> tuple[str, float, float, float]:
    """Run ``argv`` to its end in a session of its own; its stdout, the monotonic time it was
    spawned, its wall time and the CPU of its whole (waited-for) process tree."""
    cpu0 = _children_cpu()
    spawned = time.monotonic()
    proc = subprocess.Popen(argv, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            stdin=subprocess.DEVNULL, start_new_session=True, text=True,
                            env=env)
    try:
        out, err = proc.communicate(timeout=timeout_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise RuntimeError(f"{argv[0]} did not finish in {timeout_s:.0f} s") from None
    wall = time.monotonic() - spawned
    if proc.returncode != 0:
        tail = "\n".join(err.strip().splitlines()[-5:])
        raise RuntimeError(f"{' '.join(argv[:3])} exited {proc.returncode}: {tail}")
    return out, spawned, wall, _children_cpu() - cpu0


def _eica_result(stdout: str) -> dict[str, Any]:
    for line in reversed(stdout.strip().splitlines()):
        try:
            record = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(record, dict) and record.get("ended_by") == "receiver":
            return record["result"]  # type: ignore[no-any-return]
    raise RuntimeError("the eica receiver printed no result (did it end the run?)")


def _to_run(result: dict[str, Any], spawned: float, wall: float, tree_cpu: float) -> Run:
    lat = [float(x) for x in result["latencies_us"]]
    started = [float(s) for s in result["started"]]
    return Run(lat, result["rx_cpu_s"] * 1e6 / max(1, len(lat)), max(started) - spawned,
               tree_cpu, wall, int(result.get("dropped", 0)))


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _eica_config(inproc: bool, port: int, messages: int, warmup: int,
                 on_arrival: bool = True, slack_s: float | None = None,
                 lowlatency: bool = False) -> str:
    if inproc:
        transport = '[transport]\nkind = "inproc"\n'
    else:
        transport = (
            '[transport]\nkind = "zenoh"\n\n[transport.zenoh]\nmode = "peer"\n'
            f'connect = ["tcp/127.0.0.1:{port}"]\nlisten = ["tcp/127.0.0.1:0"]\n'
            'multicast_scouting = false\n'
            + ('lowlatency = true\n' if lowlatency else ''))
    return (
        '[swarm]\nrobot = "peerbench"\nname = "peer"\nseed = 1\n\n[clock]\nmode = "real"\n\n'
        f'{transport}\n[scheduling]\nmin_period_s = 0.0005\n'
        + (f'timer_slack_s = {slack_s}\n' if slack_s is not None else '') + '\n'
        '[[actors]]\nkind = "bench.peer_sender"\nname = "sender"\ngroup = "sender"\n'
        f'params = {{ pad = {PAD} }}\n\n'
        '[[actors]]\nkind = "bench.peer_receiver"\nname = "receiver"\ngroup = "receiver"\n'
        f'params = {{ messages = {messages}, warmup = {warmup}, '
        f'on_arrival = {str(on_arrival).lower()} }}\n')


def run_eica(workdir: Path, messages: int, warmup: int, *, inproc: bool,
             env: dict[str, str] | None = None, on_arrival: bool = True,
             slack_s: float | None = None, lowlatency: bool = False) -> Run:
    port = _free_port()
    cfg = workdir / ("inproc.toml" if inproc else "zenoh.toml")
    cfg.write_text(_eica_config(inproc, port, messages, warmup, on_arrival, slack_s,
                                lowlatency), encoding="utf-8")
    limit = messages / RATE_HZ + 60.0
    eica = [sys.executable, "-m", "eica_async"]
    if inproc:
        argv = [*eica, "run", str(cfg), "--duration", f"{limit:.0f}"]
    else:
        argv = [*eica, "launch", str(cfg), "--router", "--duration", f"{limit:.0f}"]
    out, spawned, wall, cpu = _run_command(argv, workdir, limit + 30.0, env)
    return _to_run(_eica_result(out), spawned, wall, cpu)


def message_bytes() -> int:
    """The size of an eica ping on the wire (msgpack map with the type id)."""
    from eica_async import Codec, MessageRegistry

    codec = Codec(MessageRegistry([PeerPing]))
    return len(codec.encode(PeerPing(2000, 1.5, 1.5, b"x" * PAD)))


def _dora_pad() -> int:
    """Padding that makes a dora ping (a msgpack list) as long as an eica one."""
    import msgpack

    return max(0, message_bytes() - len(msgpack.packb([2000, 10**18, 1.5, b""])))


def run_dora(workdir: Path, messages: int, warmup: int,
             env: dict[str, str] | None = None) -> Run:
    flow = workdir / "dora"
    flow.mkdir(exist_ok=True)
    out_file = flow / "result.json"
    out_file.unlink(missing_ok=True)
    (flow / "sender.py").write_text(
        _DORA_SENDER.format(pad=_dora_pad()), encoding="utf-8")
    (flow / "receiver.py").write_text(
        _DORA_RECEIVER.format(warmup=warmup, messages=messages, out=str(out_file)),
        encoding="utf-8")
    (flow / "dataflow.yml").write_text(
        _DORA_FLOW.format(period_ms=round(1000 / RATE_HZ)), encoding="utf-8")
    dora = dora_command()
    assert dora is not None
    env_path = f"{Path(sys.executable).parent}{os.pathsep}{os.environ.get('PATH', '')}"
    limit = messages / RATE_HZ + 60.0
    argv = ["env", f"PATH={env_path}", dora, "run", "dataflow.yml", "--stop-after",
            f"{limit:.0f}s"]
    _out, spawned, wall, cpu = _run_command(argv, flow, limit + 30.0, env)
    if not out_file.exists():
        raise RuntimeError("the dora receiver wrote no result")
    return _to_run(json.loads(out_file.read_text(encoding="utf-8")), spawned, wall, cpu)


# --- the floors: plain zenoh-python ---------------------------------------------------
_RAW_NODE = '''\
import asyncio, collections, json, os, sys, threading, time
import msgpack, zenoh
ROLE, PORT, LOOP, LL = sys.argv[1], int(sys.argv[2]), sys.argv[3] == "loop", sys.argv[4] == "ll"
RATE, PAD, MESSAGES, WARMUP, OUT = {rate}, {pad}, {messages}, {warmup}, {out!r}


def config(mode):
    c = zenoh.Config()
    entries = {{"mode": mode, "scouting/multicast/enabled": False}}
    if mode == "router":
        entries.update({{"listen/endpoints": [f"tcp/127.0.0.1:{{PORT}}"], "scouting/delay": 0}})
    else:
        entries.update({{"connect/endpoints": [f"tcp/127.0.0.1:{{PORT}}"],
                        "listen/endpoints": ["tcp/127.0.0.1:0"], "scouting/delay": 250,
                        "connect/retry": {{"period_init_ms": 20, "period_max_ms": 1000,
                                          "period_increase_factor": 1.5}}}})
    if LL:  # zenoh's low-latency unicast transport, as [transport.zenoh] lowlatency = true
        entries.update({{"transport/unicast/lowlatency": True,
                        "transport/unicast/qos/enabled": False,
                        "scouting/gossip/autoconnect_strategy": {autoconnect}}})
    for k, v in entries.items():
        c.insert_json5(k, json.dumps(v))
    return c


def sender(session):
    pub = session.declare_publisher("peer/ping", priority=zenoh.Priority.DATA, express=False,
                                    congestion_control=zenoh.CongestionControl.BLOCK)
    here = threading.Event()
    sub = session.liveliness().declare_subscriber(
        "peer/receiver", lambda s: here.set(), history=True)
    here.wait(60)
    pad, period, sent = b"x" * PAD, 1.0 / RATE, 0

    def send():
        nonlocal sent
        sent += 1
        pub.put(msgpack.packb([sent, time.perf_counter_ns(), STARTED, pad]))

    if LOOP:  # a 500 Hz task on asyncio's timer, as an actor's ticks
        async def main():
            loop = asyncio.get_running_loop()
            t = loop.time()
            while True:
                t += period
                fut = loop.create_future()
                loop.call_at(t, fut.set_result, None)
                await fut
                send()
        asyncio.run(main())
    t = time.monotonic()
    while True:
        t += period
        time.sleep(max(0.0, t - time.monotonic()))
        send()


def receiver(session):
    lat, seqs, state, done = [], [], {{"cpu0": 0.0, "sender": float("nan")}}, threading.Event()

    def note(payload):
        now = time.perf_counter_ns()
        seq, stamp, state["sender"], _ = msgpack.unpackb(payload)
        if done.is_set():
            return
        if seq <= WARMUP:
            state["cpu0"] = time.process_time()
            return
        lat.append(round((now - stamp) / 1e3, 1))
        seqs.append(seq)
        if len(lat) >= MESSAGES:
            state["cpu"] = time.process_time() - state["cpu0"]
            done.set()

    if LOOP:
        async def main():
            loop = asyncio.get_running_loop()
            queue, efd = collections.deque(), os.eventfd(0, os.EFD_NONBLOCK)
            woken, pending = asyncio.Event(), [False]

            def on_sample(sample):  # zenoh-python's callback thread
                queue.append(sample.payload.to_bytes())
                if not pending[0]:
                    pending[0] = True
                    os.eventfd_write(efd, 1)

            def on_wake():
                try:
                    os.eventfd_read(efd)
                except BlockingIOError:
                    pass
                pending[0] = False
                woken.set()

            loop.add_reader(efd, on_wake)
            sub = session.declare_subscriber("peer/ping", on_sample)
            token = session.liveliness().declare_token("peer/receiver")
            while not done.is_set():
                await woken.wait()
                woken.clear()
                while queue:
                    note(queue.popleft())
        asyncio.run(main())
    else:
        sub = session.declare_subscriber("peer/ping", lambda s: note(s.payload.to_bytes()))
        token = session.liveliness().declare_token("peer/receiver")
        done.wait()
    with open(OUT, "w") as fh:
        json.dump({{"latencies_us": lat, "seqs": seqs, "rx_cpu_s": state["cpu"],
                   "started": [STARTED, state["sender"]]}}, fh)
    os._exit(0)


session = zenoh.open(config("router" if ROLE == "router" else "peer"))
STARTED = time.monotonic()  # start-up: the session is open, the user's code runs
if ROLE == "router":
    threading.Event().wait()
sender(session) if ROLE == "sender" else receiver(session)
'''

_RAW_LAUNCH = '''\
import subprocess, sys
node, port, mode, link = sys.argv[1:5]
limit = float(sys.argv[5])
procs = [subprocess.Popen([sys.executable, node, role, port, mode, link])
         for role in ("router", "receiver", "sender")]
try:
    code = procs[1].wait(limit)
finally:
    for p in procs:
        if p.poll() is None:
            p.kill()
        p.wait()
sys.exit(code)
'''


def run_floor(workdir: Path, messages: int, warmup: int, *, loop: bool,
              env: dict[str, str] | None = None, lowlatency: bool = False) -> Run:
    """One round of a floor in plain zenoh-python; ``loop``: an asyncio loop at both ends;
    ``lowlatency``: zenoh's low-latency transport on all three processes."""
    from .settings import LOWLATENCY_AUTOCONNECT
    from .transport import ZENOH_RUNTIME_DEFAULT

    flow = workdir / "floor"
    flow.mkdir(exist_ok=True)
    out_file = flow / "result.json"
    out_file.unlink(missing_ok=True)
    node = flow / "node.py"
    node.write_text(_RAW_NODE.format(rate=RATE_HZ, pad=_dora_pad(), messages=messages,
                                     warmup=warmup, out=str(out_file),
                                     autoconnect=LOWLATENCY_AUTOCONNECT), encoding="utf-8")
    (flow / "launch.py").write_text(_RAW_LAUNCH, encoding="utf-8")
    env = dict(os.environ if env is None else env)
    env.setdefault("ZENOH_RUNTIME", ZENOH_RUNTIME_DEFAULT)  # eica's zenoh thread pools
    limit = messages / RATE_HZ + 60.0
    argv = [sys.executable, str(flow / "launch.py"), str(node), str(_free_port()),
            "loop" if loop else "thread", "ll" if lowlatency else "universal", f"{limit:.0f}"]
    _out, spawned, wall, cpu = _run_command(argv, flow, limit + 30.0, env)
    if not out_file.exists():
        raise RuntimeError("the zenoh-python receiver wrote no result")
    return _to_run(json.loads(out_file.read_text(encoding="utf-8")), spawned, wall, cpu)


# --- the bench ---------------------------------------------------------------------------
def bench_peer(messages: int = MESSAGES, rounds: int = ROUNDS, warmup: int = WARMUP,
               systems: tuple[str, ...] = SYSTEMS, bytecode: bool = True) -> dict[str, Any]:
    """The figures of ``eica bench peer --json`` (see the module docstring)."""
    why_not_dora = dora_missing() if "dora" in systems else "not asked for"
    env = child_env(bytecode)
    compile_sources(env)
    runners: dict[str, Callable[[Path], Run]] = {
        "eica": lambda d: run_eica(d, messages, warmup, inproc=False, env=env,
                                   slack_s=EVEN_PACING_S, lowlatency=LOWLATENCY),
        "inproc": lambda d: run_eica(d, messages, warmup, inproc=True, env=env,
                                     slack_s=EVEN_PACING_S),
        "eica_stream": lambda d: run_eica(d, messages, warmup, inproc=False, env=env,
                                          on_arrival=False, slack_s=EVEN_PACING_S,
                                          lowlatency=LOWLATENCY),
        "eica_slack": lambda d: run_eica(d, messages, warmup, inproc=False, env=env,
                                         lowlatency=LOWLATENCY),
        "dora": lambda d: run_dora(d, messages, warmup, env=env),
        "zraw": lambda d: run_floor(d, messages, warmup, loop=False, env=env,
                                    lowlatency=LOWLATENCY),
        "zloop": lambda d: run_floor(d, messages, warmup, loop=True, env=env,
                                     lowlatency=LOWLATENCY),
        "eica_lowlatency": lambda d: run_eica(d, messages, warmup, inproc=False, env=env,
                                              slack_s=EVEN_PACING_S, lowlatency=True),
        "zraw_lowlatency": lambda d: run_floor(d, messages, warmup, loop=False, env=env,
                                               lowlatency=True),
        "zloop_lowlatency": lambda d: run_floor(d, messages, warmup, loop=True, env=env,
                                                lowlatency=True),
    }
    active = [s for s in systems if s != "dora" or why_not_dora is None]
    runs: dict[str, list[Run]] = {s: [] for s in active}
    errors: dict[str, str] = {}
    with tempfile.TemporaryDirectory(prefix="eica-bench-peer-") as tmp:
        for r in range(rounds):
            # Alternate the order too, so a drifting machine load hits every system.
            order = active if r % 2 == 0 else active[::-1]
            for system in order:
                if system in errors:
                    continue
                try:
                    runs[system].append(runners[system](Path(tmp)))
                except (RuntimeError, OSError, KeyError, ValueError) as exc:
                    errors[system] = str(exc)
    figures: dict[str, Any] = {"messages": messages, "warmup": warmup, "rounds": rounds,
                               "rate_hz": RATE_HZ, "message_bytes": message_bytes(),
                               "dora_available": why_not_dora is None,
                               "bytecode_cached": "PYTHONDONTWRITEBYTECODE" not in env}
    if why_not_dora is not None:
        figures["dora_missing"] = why_not_dora
    for system in (*SYSTEMS, *(s for s in EXTRA_SYSTEMS if s in systems)):
        done = runs.get(system, [])
        keys = ("p50_us", "p99_us", "rx_cpu_us_per_msg", "startup_s", "tree_cpu_s")
        values: dict[str, list[float]] = {
            "p50_us": [x.p(0.50) for x in done], "p99_us": [x.p(0.99) for x in done],
            "rx_cpu_us_per_msg": [x.rx_cpu_us_per_msg for x in done],
            "startup_s": [x.startup_s for x in done], "tree_cpu_s": [x.tree_cpu_s for x in done],
            "wall_s": [x.wall_s for x in done], "max_us": [max(x.latencies_us) for x in done],
        }
        for k in (*keys, "wall_s", "max_us"):
            figures[f"{system}_{k}"] = (round(statistics.median(values[k]), 3)
                                        if values[k] else None)
        if done:
            figures[f"{system}_rounds"] = {k: [round(v, 3) for v in vs]
                                           for k, vs in values.items()}
            figures[f"{system}_late_runs"] = [_late_runs(x.latencies_us) for x in done]
    if errors:
        figures["errors"] = errors
    _ratios(figures)
    return figures


def _late_runs(lat: list[float], factor: float = 4.0) -> dict[str, int]:
    """The tail's shape: messages later than ``factor`` x the median, and the longest run
    of consecutive ones (a cluster points at a stall, a scatter at noise)."""
    med = statistics.median(lat)
    late = [x > factor * med for x in lat]
    longest = cur = 0
    for is_late in late:
        cur = cur + 1 if is_late else 0
        longest = max(longest, cur)
    return {"late": sum(late), "longest_run": longest}


def _ratios(f: dict[str, Any]) -> None:
    for k in ("p50_us", "p99_us", "rx_cpu_us_per_msg", "startup_s", "tree_cpu_s"):
        d = f.get(f"dora_{k}")
        for system, prefix in (("eica", "ratio"),
                               *((x, f"ratio_{x}") for x in (*FLOORS, "eica_lowlatency"))):
            e = f.get(f"{system}_{k}")
            if e is not None and d:
                f[f"{prefix}_{k}"] = round(e / d, 3)
