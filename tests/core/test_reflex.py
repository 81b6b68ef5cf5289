"""Reflexes bypass the integrator, preempt within one executer cycle, and hold."""

from __future__ import annotations

from typing import Any, ClassVar

from eica_async import ActorSpec, Reflex

from .helpers import HEAD, ProbeParams, config, make, run_for


class Flinch(Reflex):
    """Fires once at t = cost_s: yaw = value for 0.2 s."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 1000.0
    output_ports = (HEAD,)

    async def on_start(self) -> None:
        self.fired = False

    async def step(self) -> None:
        if not self.fired and self.now >= self.params.cost_s:
            self.react(HEAD, {"yaw": self.params.value}, hold=0.2)
            self.fired = True


def test_reflex_preempts_a_continuously_commanding_plan_and_holds() -> None:
    log: list[tuple[float, dict[str, float]]] = []
    cfg = config(ActorSpec("t.constant", "plan", intentionality=0.8, params={"value": 1.0}),
                 ActorSpec("t.recorder", "exec", rate_hz=100.0, params={"log": log}),
                 ActorSpec("t.flinch", "flinch", params={"cost_s": 0.5005, "value": -1.0}))
    run_for(make(cfg, {"t.flinch": Flinch}), 1.0)
    fired_at = 0.501  # the reflex's first tick at or after 0.5005 (1 kHz grid)
    overridden = [t for t, cmd in log if cmd.get("yaw") == -1.0]
    # The executer is woken by the reflex itself: the override is applied at once,
    # not at the next 10 ms cycle.
    assert min(overridden) == fired_at
    # ...and holds for 0.2 s against the plan that keeps commanding yaw = 1
    assert max(overridden) <= fired_at + 0.2 + 1e-9
    assert max(overridden) >= fired_at + 0.19
    after = [cmd["yaw"] for t, cmd in log if t > fired_at + 0.2 + 1e-9]
    assert after and all(y == 1.0 for y in after)
    # the integrator never saw the reflex: every integrated command came from the plan
    before = [cmd["yaw"] for t, cmd in log if 0.02 < t < 0.5]
    assert before and all(y == 1.0 for y in before)
