"""A small example swarm that exercises every feature of the runtime.

Two motor plans bid for the ``head`` channel; a steering process trades their
intentionality, changes an attentionality and creates and drops a third plan
at runtime; a noise source triggers a startle reflex that overrides the
integrated command; a logging executer applies what it receives.
Config: ``configs/example.toml``.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar

from eica_async import (
    Category,
    ChannelCommand,
    Executer,
    InputPort,
    MotorPlan,
    Process,
    Reflex,
    Sample,
    Stream,
    Topic,
    channel,
)

# The example's topics, declared once: its actors name them by import.
#: the pretend head: {yaw, pitch} in rad
HEAD = channel("head", "the pretend head's {yaw, pitch} (rad)")
SOUND = Topic(Category.SENSOR, "sound", Sample, "the pretend microphone's level")
#: the logging executer's pretend head, on state/<its name>
HEAD_STATE = Topic(Category.STATE, "{actor}", Sample, "the pretend head's state")


@dataclasses.dataclass(frozen=True, slots=True)
class SweepParams:
    amplitude_rad: float = 0.6
    period_s: float = 4.0


class Sweep(MotorPlan):
    """Sweeps the head left and right (a stand-in for looking around)."""

    Params: ClassVar[type[Any]] = SweepParams
    base_rate_hz: ClassVar[float] = 50.0
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)

    async def step(self) -> None:
        p: SweepParams = self.params
        yaw = p.amplitude_rad * math.sin(2 * math.pi * self.now / p.period_s)
        self.act(HEAD, {"yaw": yaw, "pitch": 0.0})


@dataclasses.dataclass(frozen=True, slots=True)
class FixateParams:
    yaw_rad: float = 0.3
    pitch_rad: float = -0.1


class Fixate(MotorPlan):
    """Holds the head on one direction (a stand-in for following a face)."""

    Params: ClassVar[type[Any]] = FixateParams
    base_rate_hz: ClassVar[float] = 50.0
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)

    async def step(self) -> None:
        p: FixateParams = self.params
        self.act(HEAD, {"yaw": p.yaw_rad, "pitch": p.pitch_rad})


@dataclasses.dataclass(frozen=True, slots=True)
class SteerParams:
    plans: tuple[str, ...] = ("sweep", "fixate")
    swap_every_s: float = 3.0
    step_size: float = 0.2
    extra_plan_at_s: float = 5.0
    extra_plan_for_s: float = 3.0


class Steer(Process):
    """Trades intentionality between two plans; creates and drops a third one."""

    Params: ClassVar[type[Any]] = SteerParams
    base_rate_hz: ClassVar[float] = 10.0
    #: the extra plan it creates and drops at run time
    creates: ClassVar[tuple[str, ...]] = ("example.fixate",)

    @classmethod
    def steered(cls, params: Any) -> tuple[str, ...]:
        return tuple(params.plans)  # and the plan it creates itself

    async def on_start(self) -> None:
        self._extra = "idle"

    async def step(self) -> None:
        p: SteerParams = self.params
        favoured = int(self.now // p.swap_every_s) % len(p.plans)
        for i, plan in enumerate(p.plans):
            self.shift_intentionality(plan, p.step_size if i == favoured else -p.step_size)
        if self._extra == "idle" and self.now >= p.extra_plan_at_s:
            self.create("example.fixate", "glance", {"yaw_rad": -0.4, "pitch_rad": 0.2},
                        attentionality=1.0, intentionality=0.9)
            self.set_attentionality(p.plans[0], 0.5)
            self._extra = "running"
        elif self._extra == "running" and self.now >= p.extra_plan_at_s + p.extra_plan_for_s:
            self.drop("glance")
            self.set_attentionality(p.plans[0], 1.0)
            self._extra = "done"


@dataclasses.dataclass(frozen=True, slots=True)
class NoiseParams:
    every_s: float = 2.5
    loudness: float = 1.0


class NoiseSource(Process):
    """A pretend microphone: a loud bang every few seconds, silence otherwise."""

    Params: ClassVar[type[Any]] = NoiseParams
    base_rate_hz: ClassVar[float] = 100.0
    replay_source: ClassVar[bool] = True
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (SOUND,)

    async def on_start(self) -> None:
        self._last = -math.inf  # time of the previous sample

    async def step(self) -> None:
        p: NoiseParams = self.params
        now = self.now
        phase = now % p.every_s
        # A sample is the sound's level since the previous one: a 20 ms bang that fell
        # wholly between two samples (ticks skipped on a loaded machine) is still heard.
        bang = phase < 0.02 or now - phase > self._last
        level = p.loudness if bang and now - phase > 0.5 else 0.0
        self._last = now
        self.publish(SOUND, Sample(now, {"level": level}))


@dataclasses.dataclass(frozen=True, slots=True)
class StartleParams:
    threshold: float = 0.5
    hold_s: float = 0.3
    #: s: a bang heard later than this after it was sampled (a delayed delivery across
    #: processes) no longer startles: a reflex answers the present, not the past
    max_age_s: float = 0.1


class Startle(Reflex):
    """On a loud sound, snap the head to the front for a moment."""

    Params: ClassVar[type[Any]] = StartleParams
    input_ports: ClassVar[tuple[InputPort, ...]] = (SOUND,)
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD,)

    async def on_start(self) -> None:
        # Every sample, not the latest: across processes samples can arrive together,
        # and a quiet one must not hide the bang before it.
        self._sound: Stream[Sample] = self.stream(SOUND, maxsize=64)

    async def step(self) -> None:
        p: StartleParams = self.params
        oldest = self.now - p.max_age_s
        if any(s.values.get("level", 0.0) > p.threshold and s.stamp >= oldest
               for s in self._sound.drain()):
            self.react(HEAD, {"yaw": 0.0}, hold=p.hold_s)


@dataclasses.dataclass(frozen=True, slots=True)
class LoggingExecuterParams:
    dofs: tuple[str, ...] = ("yaw", "pitch")
    #: publish the pretend head's state on ``state/<name>`` every step (for observers)
    publish_state: bool = True
    #: s without a fresh integrated command (once there has been one) before it holds still:
    #: the safety net under the liveliness signal, which can be slower across hosts
    watchdog_s: float = 0.5
    #: rad: the pretend head's range on every degree of freedom; a command beyond it, or
    #: not a finite number, is refused and counted (``rejected``), not applied
    limit_rad: float = 1.5


class LoggingExecuter(Executer):
    """Applies commands to a pretend head and logs what it did.

    When the commanding node vanishes (liveliness), or no fresh command has come for
    ``watchdog_s``, it holds the head still: it applies nothing, not even reflexes,
    until commands flow again. Its state (positions, ``holding``, ``applied`` count)
    goes out on ``state/<name>``.
    """

    Params: ClassVar[type[Any]] = LoggingExecuterParams
    base_rate_hz: ClassVar[float] = 100.0
    output_ports: ClassVar[tuple[Topic[Any], ...]] = (HEAD_STATE,)

    async def on_start(self) -> None:
        await super().on_start()
        p: LoggingExecuterParams = self.params
        self.position = dict.fromkeys(p.dofs, 0.0)
        self.applied: list[tuple[float, dict[str, float]]] = []
        self.holding = False
        self.hold_changes: list[tuple[float, bool]] = []
        self._lost = False
        self._last_command: float | None = None  # local time of the newest command

    def limits(self, channel: str) -> dict[str, tuple[float, float]]:
        lim = self.params.limit_rad
        return dict.fromkeys(self.params.dofs, (-lim, lim))

    def on_command(self, cmd: ChannelCommand) -> None:
        self._last_command = self.now

    def on_commander(self, alive: bool) -> None:
        self._lost = not alive

    def _update_hold(self, now: float) -> None:
        last = self._last_command
        stale = last is not None and now - last > self.params.watchdog_s
        holding = self._lost or stale
        if holding != self.holding:
            self.holding = holding
            self.hold_changes.append((now, holding))
            self.log.warning("holding still" if holding else "commands again: resuming",
                             commander=self.commander, lost=self._lost, stale=stale)

    async def execute(self, now: float) -> None:
        self._update_hold(now)
        if not self.holding:
            cmd = self.latest.get("head")
            target = dict(cmd.command) if cmd is not None else {}
            target.update(self.overrides("head", now))
            changed = {k: v for k, v in target.items()
                       if k in self.position and self.position[k] != v}
            if changed:
                self.position.update(changed)
                self.applied.append((now, dict(self.position)))
        if self.params.publish_state:
            state = {**self.position, "holding": float(self.holding),
                     "applied": float(len(self.applied))}
            self.publish(HEAD_STATE, Sample(now, state))


COMPONENTS = {
    "example.sweep": Sweep,
    "example.fixate": Fixate,
    "example.steer": Steer,
    "example.noise": NoiseSource,
    "example.startle": Startle,
    "example.logging_executer": LoggingExecuter,
}
MESSAGES: tuple[type[Any], ...] = ()
