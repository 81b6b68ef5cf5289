"""The actor base: lifecycle hooks, inputs, and the context a node hands in.

An actor's ``__init__`` only stores configuration; ``on_start`` runs inside the
node (bus and clock exist), ``step`` runs at the attentionality rate,
``on_stop`` once at the end, ``on_failure`` when ``step`` raised and the
supervisor is about to restart a fresh instance.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from enum import StrEnum
from typing import TYPE_CHECKING, Any, ClassVar, Protocol, TypeVar

from .bus import Bus, Overflow, Slot, Stream
from .clock import Clock
from .errors import PermissionDenied
from .logs import get_logger
from .messages import Action, Message, ReflexAction
from .topics import ACTOR, Category, OptionalInput, Topic, category_of, intersects
from .transport import Arrival, Subscription

if TYPE_CHECKING:
    import numpy as np

M = TypeVar("M", bound=Message)

#: an input port: a topic, or ``optional(topic)`` for one the actor does without
InputPort = Topic[Any] | OptionalInput[Any]


class Creation(Protocol):
    """What a kind says it will create at run time (``Actor.will_create``): enough for the graph
    check at load to place the component and check its ports."""

    @property
    def kind(self) -> str: ...
    @property
    def name(self) -> str: ...
    @property
    def group(self) -> str: ...
    @property
    def rate_hz(self) -> float | None: ...
    @property
    def params(self) -> dict[str, Any]: ...


class Kind(StrEnum):
    PROCESS = "process"
    REFLEX = "reflex"
    MOTOR_PLAN = "motor_plan"
    EXECUTER = "executer"
    INTEGRATOR = "integrator"


@dataclasses.dataclass(frozen=True, slots=True)
class NoParams:
    """For actors that take no parameters."""


class SeededRng:
    """``numpy.random.default_rng(seed)``, made on first use: importing numpy's random
    module is a fifth of a node's start, and most actors never draw a number."""

    __slots__ = ("_rng", "_seed")

    def __init__(self, seed: object) -> None:
        self._seed: Any = seed
        self._rng: Any = None

    def __getattr__(self, name: str) -> Any:
        rng = self._rng
        if rng is None:
            import numpy as np

            rng = self._rng = np.random.default_rng(self._seed)
        return getattr(rng, name)


@dataclasses.dataclass(slots=True)
class ActorContext:
    """What a node gives an actor: its name, the clock, the bus, randomness, a way to wake."""

    name: str
    node: str
    group: str
    clock: Clock
    bus: Bus
    rng: np.random.Generator  # a SeededRng in a node: the same numbers, made on first use
    wake: Callable[[], None]
    stats: dict[str, int] = dataclasses.field(default_factory=dict)
    #: ends the whole run with a result (the node's ``end_run``); None outside a node
    end: Callable[[str, Any], None] | None = None
    #: the config's integrator, whose liveliness an executer watches (``Executer.commander``)
    commander: str = "integrator"
    #: the deadlines the periodic step now running serves, oldest first: ticks a late loop
    #: skipped, then its own (``Ticking.due``; a step woken off the grid sees the last
    #: periodic step's again); empty outside a node
    due_ticks: Callable[[], list[float]] = list


_ACTION_CATEGORIES = frozenset({Category.ACTION, Category.REFLEX})
_ACTION_TYPES = (Action, ReflexAction)


class Actor:
    kind: ClassVar[Kind]
    Params: ClassVar[type[Any]] = NoParams
    #: period at attentionality 1; the config's ``rate_hz`` overrides it
    base_rate_hz: ClassVar[float] = 10.0
    #: a sensor source: replay stands in for it with the recorded inputs
    replay_source: ClassVar[bool] = False
    #: one step serves all of its ticks due in one timer-slack slot (``ctx.due_ticks``
    #: lists them): a real-time node with a slack steps it once a slot, not once a tick
    one_step_per_slot: ClassVar[bool] = False
    #: the topics this kind reads (``optional(t)`` for one it does without); the config's
    #: graph check (``eica_async._core.graph``) finds a producer for every other one
    input_ports: ClassVar[tuple[InputPort, ...]] = ()
    #: the topics this kind publishes (``publish`` refuses any other); for a motor plan or a
    #: reflex, a ``command`` topic is a channel it acts (``act``) or reacts (``react``) on
    output_ports: ClassVar[tuple[Topic[Any], ...]] = ()
    #: what the kind's base class publishes for it (a plan's actions, a reflex's overrides)
    implied_outputs: ClassVar[tuple[Topic[Any], ...]] = ()

    def __init__(self, ctx: ActorContext, params: Any) -> None:
        self.ctx = ctx
        self.params = params
        self.ticks = 0
        self.inputs: list[Stream[Any] | Slot[Any]] = []
        #: other subscriptions (presence watches...) closed with the inputs
        self.closers: list[Subscription] = []
        #: keys ``publish`` has found among the declared outputs (checked once each)
        self._declared: set[str] = set()
        self._log = get_logger("eica.actor").bind(actor=ctx.name, kind=self.kind.value)

    @classmethod
    def check_params(cls, params: Any, registry: Any, file: str, path: str) -> None:
        """Further checks at config load (e.g. of components this actor will create)."""

    @classmethod
    def ports(cls, params: Any) -> tuple[tuple[InputPort, ...], tuple[Topic[Any], ...]]:
        """Inputs and outputs with these parameters (default: the class's declared ports);
        a kind whose topics depend on its parameters (the integrator's channels) overrides
        it."""
        return cls.input_ports, (*cls.output_ports, *cls.implied_outputs)

    @classmethod
    def will_create(cls, params: Any) -> tuple[Creation, ...]:
        """The components this actor creates at run time with these parameters, so that
        the graph check at load sees them (``gaze.setup``'s components)."""
        return ()

    # --- lifecycle hooks ------------------------------------------------------
    async def on_start(self) -> None:
        """Subscribe to inputs here."""

    async def step(self) -> None:
        """Check inputs and do one tick of work."""

    async def on_stop(self) -> None:
        """Release what on_start took."""

    async def on_failure(self, exc: BaseException) -> None:
        """Called on the failed instance before a fresh one replaces it."""

    # --- helpers -------------------------------------------------------------
    @property
    def name(self) -> str:
        return self.ctx.name

    @property
    def now(self) -> float:
        return self.ctx.clock.now()

    @property
    def log(self) -> Any:
        return self._log.bind(tick=self.ticks)

    def end_run(self, result: Any = None) -> None:
        """End the run: the node stops every actor, and ``eica run`` / ``eica launch`` print
        ``result`` (anything JSON can hold) as one JSON line on standard output. Under ``eica
        launch`` the whole launch ends, every group included. The first call wins."""
        if self.ctx.end is None:
            raise RuntimeError(f"{self.name}: end_run outside a node")
        self.ctx.end(self.name, result)

    def key(self, topic: Topic[Any]) -> str:
        """The full key of ``topic`` (``{actor}`` in its name is this actor's name), for a
        hot path that publishes on the bus directly."""
        name = topic.name.replace(ACTOR, self.ctx.name) if ACTOR in topic.name else topic.name
        return self.ctx.bus.key(topic.category, name)

    def slot(self, topic: Topic[M]) -> Slot[M]:
        """The latest value on ``topic`` (its name may be a wildcard)."""
        slot = self.ctx.bus.slot(self.key(topic), topic.msg_type)
        self.inputs.append(slot)
        return slot

    def stream(self, topic: Topic[M], maxsize: int = 256,
               overflow: Overflow = Overflow.DROP_OLDEST, wake: bool = False) -> Stream[M]:
        """Every message on ``topic``, bounded; ``wake=True`` steps this actor as soon as one
        arrives."""
        on_push = self.ctx.wake if wake else None
        stream = self.ctx.bus.stream(self.key(topic), topic.msg_type, maxsize, overflow,
                                     on_push)
        self.inputs.append(stream)
        return stream

    def on_arrival(self, topic: Topic[M], handler: Callable[[M], None]) -> Arrival[M]:
        """Call ``handler(msg)`` for every message on ``topic`` as it arrives, with no step
        between: over zenoh on its receiving thread, never while a step, handler or drain
        of this node runs. It must not block; it may change the actor's state, publish,
        call ``self.ctx.wake()`` and ``end_run`` (decision 0169)."""
        arrival = Arrival(topic.msg_type, handler)
        arrival.subscription = self.ctx.bus.transport.subscribe_inline(self.key(topic),
                                                                       arrival.push)
        self.closers.append(arrival)
        return arrival

    def publish(self, topic: Topic[M], msg: M) -> None:
        """Publish an observation or percept on one of this kind's ``output_ports``; actions
        have their own, guarded, paths."""
        key = self.key(topic)
        if key not in self._declared:
            self._check_declared(topic, key)
        if isinstance(msg, _ACTION_TYPES):
            raise self._no_actions()
        self.ctx.bus.publish(key, msg)

    def _no_actions(self) -> PermissionDenied:
        return PermissionDenied(
            f"{self.name}: a {self.kind.value} cannot publish actions; "
            "only motor plans (act) and reflexes (react) can")

    def _check_declared(self, topic: Topic[Any], key: str) -> None:
        """``topic`` must be one of the kind's outputs, so the graph drawn from the
        declarations (``eica graph``) is the graph that runs; and not an action's."""
        _, outputs = type(self).ports(self.params)
        if any(intersects(self.key(out), key) for out in outputs):
            if category_of(key) in _ACTION_CATEGORIES:
                raise self._no_actions()
            self._declared.add(key)
            return
        declared = ", ".join(o.path for o in outputs) or "none"
        raise PermissionDenied(
            f"{self.name}: publishes {topic.path}, which {type(self).__name__} does not "
            f"declare in output_ports (declared: {declared})")
