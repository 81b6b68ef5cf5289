"""``eica bench core``: the runtime's own figures, measured side by side in one run.

Not tests: nothing here asserts; it prints what this machine does.
"""

from __future__ import annotations

import asyncio
import time
from typing import Any, ClassVar

import anyio

from .._core import runner
from .._core.bus import Overflow, Stream
from .._core.clock import Clock, RealClock, VirtualClock
from .._core.config import (
    ActorSpec,
    ChannelSpec,
    IntegratorSpec,
    SchedulingSpec,
    SwarmConfig,
    SwarmSpec,
)
from .._core.executer import Executer
from .._core.kinds import MotorPlan, Process, Reflex
from .._core.messages import ReflexAction, Sample
from .._core.node import Node
from .._core.registry import ComponentRegistry
from .._core.topics import Category, Topic, channel

BENCH = Topic(Category.PERCEPT, "bench", Sample)
BANG = Topic(Category.SENSOR, "bang", Sample)
HEAD = channel("head")

PAYLOAD = {"a": 0.125, "b": 1.5, "c": -2.25, "d": 3.0, "e": 4.75}  # ~100 bytes encoded


class Idle(Process):
    async def step(self) -> None:
        pass


class Sender(Process):
    batch: ClassVar[int] = 200
    output_ports = (BENCH,)

    async def step(self) -> None:
        key = self.key(BENCH)
        publish = self.ctx.bus.publish
        msg = Sample(self.now, PAYLOAD)
        for _ in range(self.batch):
            publish(key, msg)


class Receiver(Process):
    input_ports = (BENCH,)

    async def on_start(self) -> None:
        self.inbox: Stream[Sample] = self.stream(BENCH, maxsize=10_000,
                                                 overflow=Overflow.DROP_NEWEST)
        self.got = 0

    async def step(self) -> None:
        self.got += len(self.inbox.drain())


class Stimulus(Process):
    """Publishes a 'bang' carrying its own time, at irregular moments."""

    output_ports = (BANG,)

    async def step(self) -> None:
        self.publish(BANG, Sample(self.now, {"level": 1.0}))


class FastReflex(Reflex):
    input_ports = (BANG,)
    output_ports = (HEAD,)

    async def on_start(self) -> None:
        self.bangs = self.stream(BANG, wake=True)

    async def step(self) -> None:
        for s in self.bangs.drain():
            self.react(HEAD, {"yaw": s.stamp}, hold=0.1)


class LatencyExecuter(Executer):
    async def on_start(self) -> None:
        await super().on_start()
        self.latencies: list[float] = []

    def on_reflex(self, msg: ReflexAction) -> None:
        self.latencies.append(self.now - msg.command["yaw"])


class Plan(MotorPlan):
    output_ports = (HEAD,)

    async def step(self) -> None:
        self.act(HEAD, {"yaw": 0.1})


KINDS = {"b.idle": Idle, "b.send": Sender, "b.recv": Receiver, "b.stim": Stimulus,
         "b.reflex": FastReflex, "b.exec": LatencyExecuter, "b.plan": Plan}


def _config(actors: list[ActorSpec], integrator: IntegratorSpec | None = None,
            slack_s: float | None = None) -> SwarmConfig:
    scheduling = SchedulingSpec() if slack_s is None else SchedulingSpec(timer_slack_s=slack_s)
    return SwarmConfig(swarm=SwarmSpec(robot="bench"), actors=tuple(actors),
                       integrator=integrator, scheduling=scheduling)


def _node(config: SwarmConfig, clock: Clock) -> Node:
    # the config's (in-process) transport through its entry point: eica_async never
    # imports transports/
    from .._core.swarm import make_node

    return make_node(config, registry=ComponentRegistry(KINDS), clock=clock)


async def _virtual_steps(seconds: float) -> dict[str, float]:
    rates = [10 + i * (450 / 19) for i in range(20)]
    cfg = _config([ActorSpec("b.idle", f"idle{i}", rate_hz=r) for i, r in enumerate(rates)])
    node = _node(cfg, VirtualClock())
    t0 = time.perf_counter()
    await node.run(seconds)
    wall = time.perf_counter() - t0
    sched = node.scheduler
    return {"virtual_steps_per_s": getattr(sched, "steps", 0) / wall}


async def _inproc(seconds: float) -> dict[str, float]:
    cfg = _config([ActorSpec("b.send", "send", rate_hz=1000.0),
                   ActorSpec("b.recv", "recv", rate_hz=1000.0)])
    node = _node(cfg, VirtualClock())
    async with anyio.create_task_group() as tg:
        t0 = time.perf_counter()
        await tg.start(node.run, seconds)
        recv = node.handles["recv"].actor
    wall = time.perf_counter() - t0
    return {"inproc_msgs_per_s": recv.got / wall}  # type: ignore[attr-defined]


async def _timers(seconds: float) -> dict[str, float]:
    # exact deadlines: these figures are the loop's timer precision (decision 0217)
    cfg = _config([ActorSpec("b.idle", "t50", rate_hz=50.0),
                   ActorSpec("b.idle", "t460", rate_hz=460.0)], slack_s=0.0)
    node = _node(cfg, RealClock())
    cpu0, wall0 = time.process_time(), time.perf_counter()
    async with anyio.create_task_group() as tg:
        await tg.start(node.run)
        for name in ("t50", "t460"):
            node.handles[name].lateness = []
        await anyio.sleep(seconds)
        lat = {n: list(node.handles[n].lateness or []) for n in ("t50", "t460")}
        tg.cancel_scope.cancel()
    cpu = (time.process_time() - cpu0) / (time.perf_counter() - wall0) * 100
    out: dict[str, float] = {}
    for name, hz in (("t50", "50hz"), ("t460", "460hz")):
        us = sorted(x * 1e6 for x in lat[name])
        out[f"timer_lateness_p50_us_{hz}"] = _pct(us, 50)
        out[f"timer_lateness_p99_us_{hz}"] = _pct(us, 99)
    out["timer_cpu_percent"] = cpu
    return out


async def _reflex(seconds: float) -> dict[str, float]:
    cfg = _config([ActorSpec("b.stim", "stim", rate_hz=37.0), ActorSpec("b.reflex", "reflex"),
                   ActorSpec("b.exec", "exec", rate_hz=200.0),
                   ActorSpec("b.plan", "plan", rate_hz=100.0, intentionality=0.5)],
                  IntegratorSpec(rate_hz=100.0, channels={"head": ChannelSpec()}))
    node = _node(cfg, RealClock())
    async with anyio.create_task_group() as tg:
        await tg.start(node.run)
        await anyio.sleep(seconds)
        lat = sorted(x * 1e6 for x in node.handles["exec"].actor.latencies)  # type: ignore[attr-defined]
        tg.cancel_scope.cancel()
    return {"reflex_latency_p50_us": _pct(lat, 50), "reflex_latency_p99_us": _pct(lat, 99),
            "reflex_samples": float(len(lat))}


def _pct(sorted_values: list[float], p: float) -> float:
    if not sorted_values:
        return float("nan")
    idx = min(len(sorted_values) - 1, round(p / 100 * (len(sorted_values) - 1)))
    return sorted_values[idx]


async def _epoll_baseline(seconds: float) -> dict[str, float]:
    """The same 460 Hz absolute-deadline loop on asyncio's default (epoll) loop."""
    clock = RealClock()
    late: list[float] = []
    deadline = clock.now()
    end = deadline + seconds
    while deadline < end:
        deadline += 1 / 460
        await asyncio.sleep(max(0.0, deadline - clock.now()))
        late.append((clock.now() - deadline) * 1e6)
    late.sort()
    return {"baseline_epoll_lateness_p50_us_460hz": _pct(late, 50)}


def bench_core(timer_seconds: float = 10.0) -> dict[str, Any]:
    figures: dict[str, Any] = {}
    figures.update(runner.run(_virtual_steps, 300.0))
    figures.update(runner.run(_inproc, 5.0))
    figures.update(runner.run(_timers, timer_seconds))
    figures.update(runner.run(_reflex, max(2.0, timer_seconds / 2)))
    figures.update(asyncio.run(_epoll_baseline(max(1.0, timer_seconds / 5))))
    from .bench_clocks import candidates

    figures.update(candidates(30.0))  # the same load under the other virtual-time candidates
    return {k: round(v, 1) if isinstance(v, float) else v for k, v in figures.items()}

