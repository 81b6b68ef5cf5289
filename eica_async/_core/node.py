"""A node: the actors of one group (or of the whole swarm) in one OS process.

The node builds its actors from the config and the component registry, runs
each as a task in its task group (started with readiness reporting), applies
the control messages addressed to them (attentionality, intentionality,
create, drop), publishes their status (and, in real time, its own transport
counters), and supervises them. It also keeps what its actors created in
groups other nodes host, and re-announces it when those nodes come back
(``Creations``).
"""

from __future__ import annotations

import asyncio
import contextlib
import dataclasses
import functools
import math
import threading
import time
import zlib
from typing import TYPE_CHECKING, Any, cast

import anyio
from anyio.abc import TaskStatus

from .actor import ActorContext, Kind, SeededRng
from .attention import Ticking
from .bus import Bus, Stream
from .clock import Clock, VirtualClock
from .config import ActorSpec, SwarmConfig
from .creations import (
    DEPARTED_SUFFIX,
    HOLD_SUFFIX,
    NODE_STATUS_SUFFIX,
    Creations,
    reporter_name,
)
from .errors import ConfigError, EicaError, EscalationError, InvalidParameter
from .integrator import IntegratorParams
from .kinds import MotorPlan, Process
from .logs import get_logger
from .messages import (
    ActorStatus,
    CreateComponent,
    Departures,
    DropComponent,
    ExecuterHold,
    Message,
    NodeStatus,
    SafeStop,
    SetAttentionality,
    SetIntentionality,
    ShiftIntentionality,
)
from .registry import INTEGRATOR_KIND, ComponentRegistry
from .scheduler import RealScheduler, Scheduler, VirtualScheduler
from .supervision import Handle, Supervisor, close_inputs
from .topics import STATUS, Category, Topic
from .transport import Transport

if TYPE_CHECKING:
    import numpy as np

log = get_logger("eica.node")

class Node:
    def __init__(self, config: SwarmConfig, registry: ComponentRegistry, transport: Transport,
                 clock: Clock, *, group: str | None = None, name: str | None = None) -> None:
        self.config, self.registry, self.transport, self.clock = config, registry, transport, clock
        self.group = group
        self.name = name or (group or config.swarm.name)
        self.bus = Bus(transport, config.swarm.robot)
        self.handles: dict[str, Handle] = {}
        self.supervisor = Supervisor(config.supervision, clock, self._escalate)
        self.scheduler: Scheduler
        if isinstance(clock, VirtualClock):
            self.scheduler = VirtualScheduler(clock, self.supervisor.failed)
        else:
            self.scheduler = RealScheduler(clock, self.supervisor.failed,
                                           config.scheduling.timer_slack_s)
        self.rejected_control = 0
        #: creates for a name already running with the same spec (a re-announcement)
        self.repeated_creates = 0
        self.creations = Creations(self)
        #: "<name>: <why>" for every create this node refused (checked by raise_if_refused)
        self.refused_creates: list[str] = []
        self._pending: list[ActorSpec] = []
        self._pending_ready = anyio.Event()
        self._tg: Any = None
        #: the actor that ended the run (``Actor.end_run``) and the result it gave
        self.ended_by: str | None = None
        self.result: Any = None
        self._end_scope: anyio.CancelScope | None = None  # made on the loop, in _serve
        #: the loop the node runs on and its thread (None: not on asyncio), for ``_on_loop``
        self._loop: asyncio.AbstractEventLoop | None = None
        self._loop_thread = 0

    # --- running -------------------------------------------------------------
    async def run(self, duration: float | None = None,
                  *, task_status: TaskStatus[None] = anyio.TASK_STATUS_IGNORED) -> None:
        """Run until ``duration`` seconds of node time have passed, or until cancelled.

        Raises ``EscalationError`` (bare, not in a group) when supervision gave up.
        """
        try:
            await self._run(duration, task_status)
        except BaseExceptionGroup as group:
            escalated, _rest = group.split(EscalationError)
            if escalated is not None:
                raise _first(escalated) from group
            raise

    async def _run(self, duration: float | None, task_status: TaskStatus[None]) -> None:
        with contextlib.suppress(RuntimeError):  # another anyio backend: no arrival threads
            self._loop, self._loop_thread = asyncio.get_running_loop(), threading.get_ident()
        await self.transport.start()
        control = self.bus.transport.subscribe(self.bus.key(Category.CONTROL, "*"), self._control)
        watch = self.transport.watch_presence(self.bus.key(Category.ALIVE, "*"),
                                              self.creations.presence)
        try:
            async with anyio.create_task_group() as tg:
                self._tg = tg
                try:
                    for spec in self._initial_specs():
                        await self.spawn(spec)
                    log.info("node.started", robot=self.config.swarm.robot, group=self.group,
                             actors=len(self.handles), virtual=self.clock.virtual)
                    task_status.started()
                    await self._serve(tg, duration)
                finally:
                    self._stop_listening()
                tg.cancel_scope.cancel()
        finally:
            watch.close()
            control.close()
            with anyio.CancelScope(shield=True), anyio.move_on_after(1.0):
                await self.transport.aclose()

    def _stop_listening(self) -> None:
        # Every actor stops listening before any leaves: else an executer would see its
        # commander's presence go as the node stops, and hold, warn and count a loss.
        for h in list(self.handles.values()):
            close_inputs(h.actor)

    async def _serve(self, tg: Any, duration: float | None) -> None:
        until = math.inf if duration is None else self.clock.now() + duration
        if isinstance(self.scheduler, VirtualScheduler):
            self.scheduler.pending = self._pending  # type: ignore[assignment]
            self.scheduler.start_pending = self._start_pending
            await self.scheduler.run(until)
            return
        tg.start_soon(self._spawner)
        self._end_scope = anyio.CancelScope()
        if self.ended_by is not None:  # ended while the actors started
            self._end_scope.cancel()
        with self._end_scope:  # cancelled by end_run
            if duration is None:
                await anyio.sleep_forever()
            await self.clock.sleep_until(until)

    def _on_loop(self, fn: Any, *args: Any) -> None:
        """``fn(*args)`` now on the loop's thread; from an arrival handler on a transport's
        thread (``Actor.on_arrival``), at the loop's next pass, waking it for that."""
        if self._loop is None or threading.get_ident() == self._loop_thread:
            fn(*args)
            return
        with contextlib.suppress(RuntimeError):  # the loop has closed: the run is over
            self._loop.call_soon_threadsafe(fn, *args)

    def end_run(self, actor: str, result: Any = None) -> None:
        """An actor ended the run (``Actor.end_run``): stop serving; the first call wins."""
        self._on_loop(self._end_run, actor, result)

    def _end_run(self, actor: str, result: Any) -> None:
        if self.ended_by is not None:
            return
        self.ended_by, self.result = actor, result
        log.info("run ended by an actor", actor=actor)
        if isinstance(self.scheduler, VirtualScheduler):
            self.scheduler.stopped = True
        if self._end_scope is not None:
            self._end_scope.cancel()

    def _initial_specs(self) -> list[ActorSpec]:
        specs = list(self.config.actors_in(self.group))
        integ = self.config.integrator
        if integ is not None and (self.group is None or integ.group == self.group):
            specs.insert(0, ActorSpec(kind=INTEGRATOR_KIND, name=integ.name, group=integ.group,
                                      rate_hz=integ.rate_hz))
        status = ActorSpec(kind="eica.status", name=reporter_name(self.name),
                           group=self.group or "",
                           rate_hz=1.0 / self.config.scheduling.status_period_s)
        return [*specs, status]

    # --- creating and dropping -----------------------------------------------
    async def spawn(self, spec: ActorSpec) -> Handle:
        h = self._make_handle(spec)
        self.handles[spec.name] = h
        await self._tg.start(self._actor_task, h)
        return h

    def _make_handle(self, spec: ActorSpec) -> Handle:
        cls, params = self._resolve(spec)
        seed = [self.config.swarm.seed, zlib.crc32(spec.name.encode())]
        integ = self.config.integrator
        ctx = ActorContext(spec.name, self.name, spec.group, self.clock, self.bus,
                           cast("np.random.Generator", SeededRng(seed)), lambda: None,
                           commander=integ.name if integ is not None else "integrator")
        actor = cls(ctx, params)
        if isinstance(actor, MotorPlan):
            actor.set_own_intentionality(spec.intentionality)
        sched = self.config.scheduling
        attention = 1.0 if actor.kind is Kind.REFLEX else spec.attentionality
        rate = spec.rate_hz or cls.base_rate_hz
        ticking = Ticking(1.0 / rate, attention, sched.min_period_s, sched.max_period_s,
                          next_deadline=self.clock.now())
        h = Handle(spec, cls, params, ctx, actor, ticking)
        ctx.due_ticks = ticking.due
        # Real time: an arrival handler may wake its actor from a transport's thread.
        ctx.wake = (functools.partial(self._on_loop, self.scheduler.wake, h)
                    if isinstance(self.scheduler, RealScheduler)
                    else functools.partial(self.scheduler.wake, h))
        ctx.end = self.end_run
        return h

    def _resolve(self, spec: ActorSpec) -> tuple[type[Any], Any]:
        if spec.kind == INTEGRATOR_KIND:
            from .integrator import ActionIntegrator

            integ = self.config.integrator
            assert integ is not None
            return ActionIntegrator, IntegratorParams(integ.threshold, dict(integ.channels))
        if spec.kind == "eica.status":
            return StatusReporter, self
        cls = self.registry.get(spec.kind)
        if cls is None:
            raise ConfigError(self.config.file, "kind", "a registered kind", spec.kind)
        return cls, self.registry.params_for(spec.kind, spec.params, self.config.file,
                                             f"actor {spec.name!r}")

    async def _actor_task(self, h: Handle, *, task_status: TaskStatus[None]) -> None:
        h.presence = self.transport.declare_presence(self.bus.key(Category.ALIVE, h.spec.name))
        try:
            await h.actor.on_start()
            task_status.started()
            await self.scheduler.drive(h)
        finally:
            with anyio.CancelScope(shield=True), anyio.move_on_after(0.5):
                await h.actor.on_stop()
            close_inputs(h.actor)
            h.presence.close()
            # A dropped actor leaves; the others stay listed so callers can read their figures.
            if h.is_dropped and self.handles.get(h.spec.name) is h:
                del self.handles[h.spec.name]

    def hosts(self, group: str) -> bool:
        """Whether actors of ``group`` run here (a node without a group runs them all)."""
        return self.group is None or group == self.group

    async def _start_pending(self) -> None:
        while self._pending:
            spec = self._pending.pop(0)
            running = self.handles.get(spec.name)
            if running is not None and not running.is_dropped:
                if _same_component(running.spec, spec):
                    self.repeated_creates += 1  # a re-announcement: it runs already
                    log.debug("create repeated: already running", name=spec.name)
                else:
                    self.rejected_control += 1
                    self.refused_creates.append(f"{spec.name}: name in use (running: "
                                                f"{running.spec.kind}, asked: {spec.kind})")
                    log.warning("create refused: name in use by another component",
                                name=spec.name, running=running.spec.kind, asked=spec.kind)
                continue
            try:
                await self.spawn(spec)
            except ConfigError as exc:
                self.rejected_control += 1
                self.refused_creates.append(f"{spec.name}: {exc}")
                log.warning("create refused", name=spec.name, error=str(exc))

    async def _spawner(self) -> None:
        while True:
            await self._pending_ready.wait()
            self._pending_ready = anyio.Event()
            await self._start_pending()

    # --- control -------------------------------------------------------------
    def _control(self, _key: str, msg: Message) -> None:
        if isinstance(msg, CreateComponent):
            self.creations.sent(msg)
            self._on_create(msg)
            return
        if isinstance(msg, DropComponent):
            self.creations.dropped(msg.target)
        target = getattr(msg, "target", None)
        h = self.handles.get(target) if isinstance(target, str) else None
        if h is None:
            return  # addressed to an actor another node hosts
        try:
            self._apply(h, msg)
        except (ValueError, TypeError) as exc:
            self.rejected_control += 1
            log.warning("control refused", target=target, error=str(exc))

    def _apply(self, h: Handle, msg: Message) -> None:
        if isinstance(msg, SetAttentionality):
            if h.actor.kind is Kind.REFLEX:
                raise ValueError("a reflex's attentionality is fixed at its maximum")
            h.ticking.set_attentionality(msg.value, self.clock.now())
            self.scheduler.reschedule(h)
        elif isinstance(msg, SetIntentionality | ShiftIntentionality):
            plan = h.actor
            if not isinstance(plan, MotorPlan):
                raise ValueError(f"{h.spec.name} is not a motor plan")
            value = msg.value if isinstance(msg, SetIntentionality) else (
                plan.intentionality + msg.delta)
            plan.set_own_intentionality(value)
        elif isinstance(msg, DropComponent):
            h.drop()
        else:
            raise TypeError(f"{type(msg).__name__} is not a control message")

    def _on_create(self, msg: CreateComponent) -> None:
        if not self.hosts(msg.group):
            return  # another node hosts that group
        try:
            spec = ActorSpec(msg.kind, msg.name, msg.group, msg.attentionality,
                             msg.intentionality, msg.rate_hz or None, dict(msg.params))
        except (ValueError, InvalidParameter) as exc:
            self.rejected_control += 1
            self.refused_creates.append(f"{msg.name}: {exc}")
            log.warning("create refused", name=msg.name, error=str(exc))
            return
        self._pending.append(spec)
        self._pending_ready.set()

    # --- escalation ----------------------------------------------------------
    def _escalate(self, h: Handle, exc: BaseException) -> None:
        log.critical("escalating: asking executers for a safe stop", actor=h.spec.name,
                     error=repr(exc))
        reason = f"actor {h.spec.name} failed repeatedly: {exc!r}"
        self.bus.publish(self.bus.key(Category.SAFETY, self.name),
                         SafeStop(reason, self.clock.now()))


def raise_if_refused(node: Node) -> None:
    """A run in which the node refused a create did not run the configured swarm: an error
    (one line), so the command fails instead of ending well with warnings in its log."""
    if node.refused_creates:
        n = len(node.refused_creates)
        raise EicaError(f"{n} create{'s' if n > 1 else ''} refused, so the swarm that ran is "
                        f"not the configured one: {'; '.join(node.refused_creates)}")


def _same_component(a: ActorSpec, b: ActorSpec) -> bool:
    """Same kind, group, params and rate: what the component *is*. Attentionality and
    intentionality are only its starting steering values (others change them at run
    time), so a repeat that differs in them still names the running component."""
    return (a.kind, a.group, a.params, a.rate_hz) == (b.kind, b.group, b.params, b.rate_hz)


def _first(group: BaseExceptionGroup[BaseException]) -> BaseException:
    exc: BaseException = group
    while isinstance(exc, BaseExceptionGroup):
        exc = exc.exceptions[0]
    return exc


def actor_status(node: Node, h: Handle) -> ActorStatus:
    a = h.actor
    drops = sum(i.stats.dropped for i in a.inputs if isinstance(i, Stream))
    return ActorStatus(h.spec.name, a.kind.value, node.name, h.ticking.attentionality,
                       float(getattr(a, "intentionality", 0.0)), h.ticking.ticks,
                       h.ticking.overruns, h.restarts, drops, node.transport.stats.rejected,
                       h.ticking.rate_hz(), node.clock.now())


def node_status(node: Node) -> NodeStatus:
    transport = node.transport
    stats = transport.stats
    counters_fn = getattr(transport, "counters", None)  # the zenoh transport's fuller set
    counters = counters_fn() if callable(counters_fn) else dataclasses.asdict(stats)
    kind = type(transport).__name__.removesuffix("Transport").lower()
    return NodeStatus(node.name, node.group or "", kind, len(node.handles), stats.published,
                      stats.delivered, stats.rejected, stats.dropped, stats.handoff_overflow,
                      node.rejected_control, node.repeated_creates, node.creations.reannounced,
                      {k: int(v) for k, v in counters.items()}, node.clock.now())


NODE_STATUS = Topic(Category.STATUS, "*", NodeStatus, "each node's counters (eica status)")
EXECUTER_HOLD = Topic(Category.STATUS, "*", ExecuterHold,
                      "whether and why an executer holds the robot (eica status)")
DEPARTURES = Topic(Category.STATUS, "*", Departures,
                   "the actors a node saw go, and when (eica status)")


class StatusReporter(Process):
    """Publishes every local actor's status on ``status/<name>`` for ``eica status``, and
    in real time the node's own counters on ``status/<node>.node`` (see ``NodeStatus``);
    sweeps the node's kept creations (``Creations.sweep``)."""

    base_rate_hz = 1.0
    output_ports = (STATUS, NODE_STATUS, EXECUTER_HOLD, DEPARTURES)
    _hold_since: dict[str, float] | None = None  # executer -> when its hold was first seen
    _topics: dict[str, Topic[ActorStatus]] | None = None  # actor -> its status topic

    async def step(self) -> None:
        node: Node = self.params
        topics = self._topics
        if topics is None:
            topics = self._topics = {}
        for name, h in list(node.handles.items()):
            topic = topics.get(name)
            if topic is None:  # made once per actor: a Topic is a checked dataclass
                topic = topics[name] = STATUS.named(name)
            self.publish(topic, actor_status(node, h))
        node.creations.sweep()
        if not node.clock.virtual:
            self.publish(NODE_STATUS.named(f"{node.name}{NODE_STATUS_SUFFIX}"),
                         node_status(node))
            self._publish_holds(node)
            departed = node.creations.departed
            if departed:
                self.publish(DEPARTURES.named(f"{node.name}{DEPARTED_SUFFIX}"),
                             Departures(node.name, dict(departed), node.clock.now()))

    def _publish_holds(self, node: Node) -> None:
        since = self._hold_since
        if since is None:
            since = self._hold_since = {}
        for name, h in list(node.handles.items()):
            if h.actor.kind is not Kind.EXECUTER:
                continue
            why = executer_hold(h.actor)
            if not why:
                since.pop(name, None)
            elif name not in since:
                since[name] = time.time()  # first seen by this reporter (a period's accuracy)
            self.publish(EXECUTER_HOLD.named(f"{name}{HOLD_SUFFIX}"),
                         ExecuterHold(name, why, since.get(name, 0.0), node.clock.now()))


def executer_hold(actor: object) -> str:
    """Why an executer holds the robot, "" while it follows commands: its safety governor's
    mode where it has one (robovie's: watchdog, commander lost, e-stop), else its own
    ``holding`` flag (the example's), else its commander's liveliness."""
    mode = getattr(getattr(getattr(actor, "governor", None), "mode", None), "value", None)
    if isinstance(mode, str):
        return "" if mode == "tracking" else mode
    commander_lost = getattr(actor, "commander_alive", None) is False
    holding = getattr(actor, "holding", None)
    if isinstance(holding, bool):
        return ("hold_commander_lost" if commander_lost else "hold_watchdog") if holding else ""
    return "hold_commander_lost" if commander_lost else ""
