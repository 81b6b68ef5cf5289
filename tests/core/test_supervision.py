"""One-for-one restarts within a budget, then escalation with a safe stop."""

from __future__ import annotations

from typing import Any, ClassVar

import pytest

from eica_async import ActorSpec, Category, EscalationError, Process, SafeStop

from .helpers import ProbeParams, config, make, run_for


class Fragile(Process):
    """Raises on every step after t = cost_s; counts its instances in log."""

    Params: ClassVar[type[Any]] = ProbeParams
    base_rate_hz: ClassVar[float] = 1.0

    async def on_start(self) -> None:
        self.params.log.append(("start", self.now))

    async def step(self) -> None:
        if self.now >= self.params.cost_s:
            raise RuntimeError("boom")


def test_restart_then_keep_running() -> None:
    log: list[tuple[str, float]] = []
    ticks: list[float] = []
    cfg = config(ActorSpec("t.fragile", "fragile", params={"log": log, "cost_s": 2.0}),
                 ActorSpec("t.ticker", "bystander", rate_hz=10.0, params={"log": ticks}))
    cfg = cfg.replace(supervision=type(cfg.supervision)(max_restarts=5, within_s=100.0))
    node = run_for(make(cfg, {"t.fragile": Fragile}), 5.5)
    # failures at t = 2, 3, 4, 5: each restarted with a fresh instance
    assert [t for what, t in log] == [0.0, 2.0, 3.0, 4.0, 5.0]
    assert node.handles["fragile"].restarts == 4
    assert len(ticks) == 55  # the others never noticed


def test_escalation_asks_for_a_safe_stop_and_ends_the_node() -> None:
    log: list[tuple[str, float]] = []
    cfg = config(ActorSpec("t.fragile", "fragile", params={"log": log, "cost_s": 1.0}))
    cfg = cfg.replace(supervision=type(cfg.supervision)(max_restarts=2, within_s=10.0))
    node = make(cfg, {"t.fragile": Fragile})
    stops: list[SafeStop] = []
    node.transport.subscribe(node.bus.key(Category.SAFETY, "*"),
                             lambda _k, m: stops.append(m))  # type: ignore[arg-type]
    with pytest.raises(EscalationError, match="fragile"):
        run_for(node, 10.0)
    assert len(stops) == 1 and "fragile" in stops[0].reason
    assert [t for _, t in log] == [0.0, 1.0, 2.0]  # two restarts, the third failure escalates
