"""Small harness: run actors in a node under virtual time and look at them afterwards."""

from __future__ import annotations

import dataclasses
from typing import Any, ClassVar

from eica_async import (
    ActorSpec,
    ChannelSpec,
    ComponentRegistry,
    Executer,
    MotorPlan,
    Node,
    Process,
    SwarmConfig,
    VirtualClock,
    channel,
    run,
)
from eica_async._core.config import IntegratorSpec, SwarmSpec
from transports.inproc import InProcTransport

HEAD = channel("head")


@dataclasses.dataclass(frozen=True, slots=True)
class ProbeParams:
    log: Any = None          # a list the actor appends (time, ...) to
    cost_s: float = 0.0      # virtual time one step takes
    value: float = 0.0


class Ticker(Process):
    """Records the time of every step; may take virtual time to step."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 100.0

    async def step(self) -> None:
        p: ProbeParams = self.params
        if p.log is not None:
            p.log.append(self.now)
        if p.cost_s:
            clock = self.ctx.clock
            assert isinstance(clock, VirtualClock)
            clock.advance_to(clock.now() + p.cost_s)


class Constant(MotorPlan):
    """Keeps asking for head yaw = value."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 100.0
    output_ports = (HEAD,)

    async def step(self) -> None:
        self.act(HEAD, {"yaw": self.params.value})


class Recorder(Executer):
    """Records, every cycle, what it would apply: integrated command + reflex overrides."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 100.0

    async def execute(self, now: float) -> None:
        cmd = self.latest.get("head")
        applied = dict(cmd.command) if cmd is not None else {}
        applied.update(self.overrides("head", now))
        if self.params.log is not None:
            self.params.log.append((now, applied))


KINDS = {"t.ticker": Ticker, "t.constant": Constant, "t.recorder": Recorder}


def config(*actors: ActorSpec, mode: str = "select", rate: float = 100.0) -> SwarmConfig:
    integ = IntegratorSpec(rate_hz=rate, channels={"head": ChannelSpec(mode=mode)})  # type: ignore[arg-type]
    return SwarmConfig(swarm=SwarmSpec(robot="t"), actors=tuple(actors), integrator=integ)


def make(cfg: SwarmConfig, kinds: dict[str, Any] | None = None,
         roundtrip: bool = False) -> Node:
    registry = ComponentRegistry({**KINDS, **(kinds or {})})
    return Node(cfg, registry, InProcTransport(roundtrip=roundtrip), VirtualClock())


def run_for(node: Node, seconds: float) -> Node:
    run(node.run, seconds)
    return node
