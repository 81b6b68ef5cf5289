"""The executer's view of its commander: liveliness says when it is lost, and a steady flow
of its commands says it is back even when liveliness never does."""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from eica_async import ActorSpec

from .helpers import ProbeParams, Recorder, config, make, run_for


class StaleLoss(Recorder):
    """Records the commander's presence changes; at t = cost_s it is told the commander is
    lost, as a late liveliness "gone" would (the commander itself goes on); with value > 0
    the commander is really gone from t = value on (its commands stop coming)."""

    Params: ClassVar[type[Any]] = ProbeParams

    async def on_start(self) -> None:
        await super().on_start()
        self.events: list[tuple[float, bool]] = []
        self.told = False

    def on_commander(self, alive: bool) -> None:
        self.events.append((self.now, alive))

    async def execute(self, now: float) -> None:
        if not self.told and now >= self.params.cost_s:
            self.told = True
            self._presence(self.commander, False)
        await super().execute(now)


class Patient(StaleLoss):
    commands_to_resume: ClassVar[int] = 50


def _run(kind: type[StaleLoss]) -> tuple[list[tuple[float, bool]], list[Any]]:
    log: list[Any] = []
    cfg = config(ActorSpec("t.constant", "plan", intentionality=0.8, params={"value": 1.0}),
                 ActorSpec("t.stale", "exec", rate_hz=200.0, params={"log": log,
                                                                     "cost_s": 0.3}))
    node = make(cfg, {"t.stale": kind})
    run_for(node, 1.0)
    exec_ = node.handles["exec"].actor
    assert isinstance(exec_, StaleLoss)
    return exec_.events, log


@pytest.mark.parametrize(("kind", "after_s"), [(StaleLoss, 0.1), (Patient, 0.5)])
def test_a_commander_reported_lost_whose_commands_keep_coming_is_taken_back(
        kind: type[StaleLoss], after_s: float) -> None:
    events, _ = _run(kind)
    assert [alive for _, alive in events] == [True, False, True]  # seen, "lost", back
    (_, _), (lost, _), (back, _) = events
    assert abs(lost - 0.3) < 0.01
    # commands_to_resume commands at the integrator's 100 Hz after the false loss
    assert abs(back - lost - after_s) <= 0.02
