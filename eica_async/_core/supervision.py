"""Supervision: one-for-one restarts, bounded, then escalation to the node.

An actor whose step raises is replaced by a fresh instance built from its
spec (same name, schedule and attentionality), at most ``max_restarts`` times
within ``within_s`` seconds of node time; one more failure escalates: the node
asks the executers for a safe stop and ends with ``EscalationError``.
"""

from __future__ import annotations

import dataclasses
from collections import deque
from collections.abc import Callable
from typing import Any

import anyio

from .actor import Actor, ActorContext
from .attention import Ticking
from .clock import Clock
from .config import ActorSpec, SupervisionSpec
from .errors import EscalationError
from .logs import get_logger

log = get_logger("eica.supervision")


@dataclasses.dataclass(eq=False)
class Handle:
    """A running actor as its node sees it."""

    spec: ActorSpec
    cls: type[Actor]
    params: Any
    ctx: ActorContext
    actor: Actor
    ticking: Ticking
    restarts: int = 0
    failures: deque[float] = dataclasses.field(default_factory=deque)
    wake_pending: bool = False
    is_dropped: bool = False
    changed: anyio.Event = dataclasses.field(default_factory=anyio.Event)
    dropped: anyio.Event = dataclasses.field(default_factory=anyio.Event)
    lateness: list[float] | None = None
    presence: Any = None
    #: the real-time scheduler's wait (asyncio), and whether something poked it
    waiter: Any = None
    poked: bool = False

    def poke(self) -> None:
        """Something changed (attentionality, a wake, a drop): the real-time driver looks
        again at once."""
        self.poked = True
        self.changed.set()
        waiter = self.waiter
        if waiter is not None and not waiter.done():
            waiter.set_result(None)

    def drop(self) -> None:
        self.is_dropped = True
        self.dropped.set()
        self.poke()


class Supervisor:
    def __init__(self, policy: SupervisionSpec, clock: Clock,
                 on_escalate: Callable[[Handle, BaseException], None]) -> None:
        self.policy, self.clock, self._on_escalate = policy, clock, on_escalate

    async def failed(self, h: Handle, exc: Exception) -> None:
        """``h``'s step raised ``exc`` (the scheduler catches it): restart the actor, or
        escalate (``EscalationError``) past the policy's bound."""
        now = self.clock.now()
        log.error("actor failed", actor=h.spec.name, kind=h.actor.kind.value,
                  tick=h.actor.ticks, error=repr(exc))
        try:
            await h.actor.on_failure(exc)
        except Exception as hook_exc:
            log.error("on_failure raised", actor=h.spec.name, error=repr(hook_exc))
        close_inputs(h.actor)
        window = h.failures
        window.append(now)
        while window and window[0] < now - self.policy.within_s:
            window.popleft()
        if len(window) > self.policy.max_restarts:
            self._on_escalate(h, exc)
            raise EscalationError(h.spec.name, len(window) - 1, self.policy.within_s) from exc
        await self.restart(h)

    async def restart(self, h: Handle) -> None:
        h.restarts += 1
        # Intentionality is steered by other processes, not the plan's own state: keep it.
        kept = getattr(h.actor, "intentionality", None)
        h.actor = h.cls(h.ctx, h.params)
        if kept is not None:
            h.actor.intentionality = kept  # type: ignore[attr-defined]
        log.warning("actor restarted", actor=h.spec.name, restarts=h.restarts)
        try:
            await h.actor.on_start()
        except Exception as exc:
            await self.failed(h, exc)


def close_inputs(actor: Actor) -> None:
    """Unsubscribe every stream and slot the actor opened."""
    for inp in actor.inputs:
        if inp.subscription is not None:
            inp.subscription.close()
    actor.inputs.clear()
    for sub in actor.closers:
        sub.close()
    actor.closers.clear()
