"""The package's components: each a thin actor shell over plain logic, on explicit time.

    sensor   Process    publishes a Reading 100 times a second (category sensor: QoS
                        "sensor", dropped under congestion, newest wins)
    follow   MotorPlan  polls the latest reading at its own rate (a slot) and bids for
                        the head through the action integrator (act)
    flinch   Reflex     wakes on every reading (stream, wake=True); on a spike it turns the
                        head to the front on the priority path (react), past the integrator
    head     Executer   the only writer to the (pretend) robot; refuses what is out of range
    monitor  Process    measures each reading's latency on the node clock and, after
                        ``readings`` of them, ends the run with a result (end_run)
"""

from __future__ import annotations

import dataclasses
import math
import statistics
from typing import Any, ClassVar

from eica_async import Executer, InputPort, MotorPlan, Process, Reflex, Sample, Slot, Stream, Topic

from .messages import Reading
from .topics import HEAD, HEAD_STATE, LEVEL


def level_at(t: float, period_s: float, spike_every_s: float) -> float:
    """The pretend sensor: a slow sine, and a spike (1.0) for 20 ms every few seconds."""
    if t >= 0 and t % spike_every_s < 0.02:
        return 1.0
    return 0.3 * math.sin(2 * math.pi * t / period_s)


@dataclasses.dataclass(frozen=True, slots=True)
class SensorParams:
    period_s: float = 4.0
    spike_every_s: float = 1.0


class Sensor(Process):
    Params: ClassVar[type[Any]] = SensorParams
    base_rate_hz: ClassVar[float] = 100.0
    replay_source: ClassVar[bool] = True  # eica replay stands in for it with the recording
    # what it publishes: publish() refuses any other topic, eica graph draws these
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (LEVEL,)

    async def on_start(self) -> None:
        self.seq = 0

    async def step(self) -> None:
        p: SensorParams = self.params
        self.seq += 1
        now = self.now
        self.publish(LEVEL, Reading(self.seq, now, level_at(now, p.period_s, p.spike_every_s)))


@dataclasses.dataclass(frozen=True, slots=True)
class FollowParams:
    gain_rad: float = 1.0  # head yaw per unit of level: at most the head's 1 rad


class Follow(MotorPlan):
    Params: ClassVar[type[Any]] = FollowParams
    base_rate_hz: ClassVar[float] = 50.0
    input_ports: ClassVar[tuple[InputPort, ...]] = (LEVEL,)
    # a command channel among a motor plan's outputs: the channel it acts on
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)

    async def on_start(self) -> None:
        # A slot: the newest reading, read when this plan steps (50 Hz here, whatever
        # the sensor's rate): the polling the paper's attentionality sets.
        self.reading: Slot[Reading] = self.slot(LEVEL)

    async def step(self) -> None:
        r = self.reading.value
        if r is not None:
            self.act(HEAD, {"yaw": self.params.gain_rad * r.level})


@dataclasses.dataclass(frozen=True, slots=True)
class FlinchParams:
    threshold: float = 0.8
    hold_s: float = 0.2


class Flinch(Reflex):
    Params: ClassVar[type[Any]] = FlinchParams
    input_ports: ClassVar[tuple[InputPort, ...]] = (LEVEL,)
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)  # reacts on it

    async def on_start(self) -> None:
        # A stream that wakes this reflex as each reading arrives: no reading is missed
        # between ticks, and the reaction does not wait for the next one.
        self.readings: Stream[Reading] = self.stream(LEVEL, maxsize=64, wake=True)
        self.flinches = 0

    async def step(self) -> None:
        if any(r.level > self.params.threshold for r in self.readings.drain()):
            self.flinches += 1
            self.react(HEAD, {"yaw": 0.0}, hold=self.params.hold_s)


@dataclasses.dataclass(frozen=True, slots=True)
class HeadParams:
    limit_rad: float = 1.0


class Head(Executer):
    """A pretend head: applies the integrated command, reflex holds first; publishes its
    state on ``state/head``."""

    Params: ClassVar[type[Any]] = HeadParams
    base_rate_hz: ClassVar[float] = 100.0
    # its inputs (commands, reflexes, e-stops) are the Executer's; the commander whose
    # liveliness it watches is the config's [integrator]
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD_STATE,)

    async def on_start(self) -> None:
        await super().on_start()
        self.yaw = 0.0
        self.applied = 0
        self.reflex_steps = 0

    def limits(self, channel: str) -> dict[str, tuple[float, float]]:
        # A command beyond this is refused and counted (``rejected``), never clamped into
        # something the sender did not ask for.
        lim = self.params.limit_rad
        return {"yaw": (-lim, lim)}

    async def execute(self, now: float) -> None:
        cmd = self.latest.get("head")
        target = dict(cmd.command) if cmd is not None else {}
        held = self.overrides("head", now)
        target.update(held)
        if "yaw" in target:
            self.yaw = target["yaw"]
            self.applied += 1
            self.reflex_steps += bool(held)
        self.publish(HEAD_STATE, Sample(now, {
            "yaw": self.yaw, "applied": float(self.applied),
            "reflex_steps": float(self.reflex_steps), "rejected": float(self.rejected)}))


@dataclasses.dataclass(frozen=True, slots=True)
class MonitorParams:
    readings: int = 300


class Monitor(Process):
    """Latency of every reading on the node clock, then the run's end with a result."""

    Params: ClassVar[type[Any]] = MonitorParams
    base_rate_hz: ClassVar[float] = 10.0
    input_ports: ClassVar[tuple[InputPort, ...]] = (LEVEL, HEAD_STATE)

    async def on_start(self) -> None:
        self.readings: Stream[Reading] = self.stream(LEVEL, maxsize=1024, wake=True)
        self.head: Slot[Sample] = self.slot(HEAD_STATE)
        self.latencies: list[float] = []

    async def step(self) -> None:
        now = self.now
        # ``self.now`` and the sensor's stamp are on one time base, in one process or in
        # several of one ``eica launch``: no wall clock is read.
        self.latencies += [now - r.stamp for r in self.readings.drain()]
        if len(self.latencies) >= self.params.readings:
            del self.latencies[self.params.readings:]  # a drain can bring several at once
            head = self.head.value.values if self.head.value is not None else {}
            self.end_run({
                "readings": len(self.latencies),
                "latency_ms_p50": round(1e3 * statistics.median(self.latencies), 3),
                "latency_ms_min": round(1e3 * min(self.latencies), 3),
                "head_applied": int(head.get("applied", 0)),
                "head_reflex_steps": int(head.get("reflex_steps", 0)),
                "head_rejected": int(head.get("rejected", 0)),
            })


#: what the ``eica.components`` entry point lists: kind name -> class
COMPONENTS = {
    "author.sensor": Sensor,
    "author.follow": Follow,
    "author.flinch": Flinch,
    "author.head": Head,
    "author.monitor": Monitor,
}
