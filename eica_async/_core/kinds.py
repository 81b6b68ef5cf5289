"""The EICA component kinds (paper §II) as actor base classes.

    Process      checks inputs, steers others (attentionality, intentionality,
                 create, drop); has no way to act on the robot
    Reflex       a process at fixed maximum attentionality that acts straight
                 on the executers (``react``), bypassing the integrator
    MotorPlan    a process with an intentionality whose actions (``act``) go
                 into the action integrator
    Executer     the only component that moves the robot (see ``executer``)
"""

from __future__ import annotations

import math
from typing import Any, ClassVar

from .actor import Actor, Kind
from .errors import PermissionDenied
from .messages import (
    Action,
    ChannelCommand,
    Command,
    CreateComponent,
    DropComponent,
    ReflexAction,
    SetAttentionality,
    SetIntentionality,
    ShiftIntentionality,
)
from .topics import ACTION_OF, REFLEX_OF, Category, Topic


class Process(Actor):
    kind: ClassVar[Kind] = Kind.PROCESS
    #: kinds this process may ``create`` at run time besides those ``will_create`` lists; the
    #: graph check at load checks their ports too
    creates: ClassVar[tuple[str, ...]] = ()
    #: the actors it steers by name (attentionality, intentionality, drop); the graph check
    #: at load finds each one, and ``eica graph`` draws the control edges
    steers: ClassVar[tuple[str, ...]] = ()

    @classmethod
    def steered(cls, params: Any) -> tuple[str, ...]:
        """The actors it steers with these parameters (default: ``steers``)."""
        return cls.steers

    def set_attentionality(self, target: str, value: float) -> None:
        self._control(SetAttentionality(target, float(value), self.name))

    def set_intentionality(self, target: str, value: float) -> None:
        self._control(SetIntentionality(target, float(value), self.name))

    def shift_intentionality(self, target: str, delta: float) -> None:
        if delta != 0.0:
            self._control(ShiftIntentionality(target, float(delta), self.name))

    def create(self, kind: str, name: str, params: dict[str, Any] | None = None, *,
               attentionality: float = 1.0, intentionality: float = 0.0,
               group: str | None = None, rate_hz: float | None = None) -> None:
        """Ask for a component of a registered ``kind``; it runs in ``group`` (default: ours).
        The kind must be declared (``creates``, or among what ``will_create`` lists), so the
        graph checked at load is the one that runs."""
        if kind not in self.creates and kind not in {c.kind for c in self.will_create(self.params)}:
            raise PermissionDenied(
                f"{self.name}: creates a {kind!r}, which {type(self).__name__} does not "
                "declare (its creates or will_create)")
        msg = CreateComponent(kind, name, group or self.ctx.group, dict(params or {}),
                              float(attentionality), float(intentionality),
                              float(rate_hz or 0.0), self.name)
        self._control(msg)

    def drop(self, target: str) -> None:
        self._control(DropComponent(target, self.name))

    def _control(self, msg: SetAttentionality | SetIntentionality | ShiftIntentionality
                 | CreateComponent | DropComponent) -> None:
        target = msg.name if isinstance(msg, CreateComponent) else msg.target
        self.ctx.bus.publish(self.ctx.bus.key(Category.CONTROL, target), msg)


class Reflex(Process):
    """Attentionality is pinned at its maximum; ``react`` overrides the integrator."""

    kind: ClassVar[Kind] = Kind.REFLEX
    base_rate_hz: ClassVar[float] = 500.0
    default_hold_s: ClassVar[float] = 0.5
    implied_outputs: ClassVar[tuple[Topic[Any], ...]] = (REFLEX_OF,)
    _reflex_key: str | None = None  # this reflex's ``reflex/<name>`` key, made on first use

    def react(self, channel: Topic[ChannelCommand], command: Command,
              hold: float | None = None) -> None:
        """Override ``channel`` (one of ``output_ports``) at once, for ``hold`` seconds."""
        _check_channel(self, channel)
        msg = ReflexAction(channel.name, dict(command), self.name, self.now,
                           self.default_hold_s if hold is None else float(hold))
        key = self._reflex_key
        if key is None:
            key = self._reflex_key = self.key(REFLEX_OF)
        self.ctx.bus.publish(key, msg)


class MotorPlan(Process):
    kind: ClassVar[Kind] = Kind.MOTOR_PLAN
    default_ttl_s: ClassVar[float] = 0.25
    implied_outputs: ClassVar[tuple[Topic[Any], ...]] = (ACTION_OF,)

    def __init__(self, ctx: Any, params: Any) -> None:
        super().__init__(ctx, params)
        self.intentionality = 0.0
        self._action_key: str | None = None  # ``action/<name>``, made on first use

    def set_own_intentionality(self, value: float) -> None:
        """Clamped to [0, 1]; NaN is refused (it would poison every blend)."""
        if math.isnan(value):
            raise ValueError("intentionality is NaN")
        self.intentionality = min(1.0, max(0.0, value))

    def act(self, channel: Topic[ChannelCommand], command: Command,
            ttl: float | None = None) -> None:
        """Bid ``command`` on ``channel`` (one of ``output_ports``), weighted by this plan's
        intentionality, for ``ttl`` seconds."""
        _check_channel(self, channel)
        msg = Action(channel.name, dict(command), self.name, self.intentionality, self.now,
                     self.default_ttl_s if ttl is None else float(ttl))
        key = self._action_key
        if key is None:
            key = self._action_key = self.key(ACTION_OF)
        self.ctx.bus.publish(key, msg)


def _check_channel(actor: Actor, channel: Topic[ChannelCommand]) -> None:
    if channel.category is not Category.COMMAND:
        raise PermissionDenied(f"{actor.name}: {channel.path} is not a command channel")
    if channel.name not in actor._declared:
        if channel not in type(actor).ports(actor.params)[1]:
            raise PermissionDenied(
                f"{actor.name}: acts on {channel.path}, which {type(actor).__name__} does "
                "not declare in output_ports")
        actor._declared.add(channel.name)
