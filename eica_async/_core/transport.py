"""The Transport interface that ``transports/`` implement, and how a config names one.

A transport moves messages between nodes. Handlers it calls always run on the
node's event-loop thread, one at a time, so the delivery styles built on top
(streams and latest-value slots, in ``bus``) need no locks; a transport whose
library calls back on foreign threads hands samples over itself. An arrival handler
(``subscribe_inline``) may instead run on the transport's own thread, but never beside
the loop's work: one at a time still (decision 0169).

Transports register as entry points of ``eica.transports`` (the name is the config's
``transport.kind``). The runtime knows none of them by name: it asks the class for its
settings (``[transport.KIND]``), its construction and, for the launcher and ``eica node``,
its endpoints and its router (decision 0144).
"""

from __future__ import annotations

import dataclasses
import functools
from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping, Sequence
from typing import TYPE_CHECKING, Any, ClassVar, Generic, Protocol, TypeVar

from . import plugins
from .errors import ConfigError, EicaError
from .messages import Message
from .topics import QoS

if TYPE_CHECKING:
    from .codec import Codec

#: the entry point group transports register in
GROUP = "eica.transports"

Handler = Callable[[str, Message], None]
PresenceHandler = Callable[[str, bool], None]


class Subscription(Protocol):
    def close(self) -> None: ...


M = TypeVar("M", bound=Message)


class Arrival(Generic[M]):
    """Calls ``handler(msg)`` for each message of one type as it arrives (``subscribe_inline``);
    messages of another type are counted, not handled (as a slot's)."""

    __slots__ = ("count", "handler", "msg_type", "subscription", "wrong_type")

    def __init__(self, msg_type: type[M], handler: Callable[[M], None]) -> None:
        self.msg_type, self.handler = msg_type, handler
        self.count = 0
        self.wrong_type = 0
        self.subscription: Subscription | None = None

    def push(self, _key: str, msg: Message) -> None:
        if not isinstance(msg, self.msg_type):
            self.wrong_type += 1
            return
        self.count += 1
        self.handler(msg)

    def close(self) -> None:
        if self.subscription is not None:
            self.subscription.close()


@dataclasses.dataclass(slots=True)
class TransportStats:
    """Counters every transport keeps; ``eica status`` shows them."""

    published: int = 0
    delivered: int = 0
    rejected: int = 0       # payloads that failed to decode
    dropped: int = 0        # sensor traffic dropped under congestion
    handoff_overflow: int = 0


class Transport(ABC):
    stats: TransportStats

    #: whether nodes in different OS processes reach each other through it: ``eica launch``,
    #: ``eica node`` and ``eica record --remote`` need one that does
    crosses_processes: ClassVar[bool] = False
    #: the transport of a config that names none. Exactly one installed transport says so,
    #: and it must not cross processes: a virtual-time run of a multi-group config runs on
    #: it too (``stand_in_settings``)
    default: ClassVar[bool] = False
    #: the frozen dataclass of its ``[transport.KIND]`` table (None: it takes no settings);
    #: ``settings_from_table`` builds it and ``eica params`` documents it
    Settings: ClassVar[type | None] = None
    #: whether delivery takes no QoS (the in-process transport's is a function call): the
    #: bus then hands a publish straight to ``publish(key, msg)``, with no QoS lookup
    ignores_qos: ClassVar[bool] = False

    @classmethod
    def settings_from_table(cls, table: Mapping[str, Any], file: str, path: str) -> Any:
        """Check a config's ``[transport.KIND]`` table at load, before anything runs; a
        mistake is a ``ConfigError`` naming ``file`` and the key under ``path``."""
        from .schema import build

        if cls.Settings is None:
            if table:
                raise ConfigError(file, f"{path}.{next(iter(table))}",
                                  "no keys (this transport takes no settings)", "unknown key")
            return None
        return build(cls.Settings, table, file, path)

    @classmethod
    def from_settings(cls, settings: Any, codec: Codec) -> Transport:
        """A transport for one node, from what ``settings_from_table`` returned. Not abstract:
        a transport built only in code (a test's) need not be buildable from a config."""
        raise EicaError(f"{cls.__name__} cannot be built from a config (it has no "
                        "from_settings)")

    @classmethod
    def stand_in_settings(cls) -> Any:
        """The default transport's settings when it stands in, in one process, for one that
        crosses processes: as close to crossing as it can come (e.g. encoding every message)."""
        return cls.settings_from_table({}, "<stand-in>", "transport")

    @classmethod
    def with_endpoints(cls, settings: Any, listen: Sequence[str] | None,
                       connect: Sequence[str] | None) -> Any:
        """``settings`` with this node's own endpoints (``eica node --listen/--connect``): one
        config serves every machine. None leaves that side as configured."""
        raise EicaError(f"{cls.__name__} has no endpoints to set (--listen, --connect)")

    @classmethod
    def reach(cls, settings: Any) -> str:
        """How a node finds the others, for a message: "the router or peers at ..."."""
        return "this process only"

    @classmethod
    def router_command(cls, settings: Any, config_path: str,
                       endpoints: Sequence[str]) -> tuple[list[str], list[str]]:
        """The ``eica`` words that start this transport's router for ``config_path``
        (``eica launch --router``) and where it listens: ``endpoints``, or by default where
        the nodes connect. ``EicaError`` when it has none or no endpoint is known."""
        raise EicaError(f"{cls.__name__} has no router")

    async def check_reach(self) -> str | None:
        """Wait while a newly started transport looks for its peers; then a warning line if
        it found none (its messages reach no one), else None."""
        return None

    async def start(self) -> None:  # noqa: B027 (optional hook, not abstract)
        """Bind to the running event loop; called once before use."""

    @abstractmethod
    def publish(self, key: str, msg: Message, qos: QoS = QoS.DEFAULT) -> None:
        """Send without waiting; never blocks the event loop."""

    @abstractmethod
    def subscribe(self, keyexpr: str, handler: Handler) -> Subscription:
        """Call ``handler(key, msg)`` for every message on keys matching ``keyexpr``."""

    def subscribe_inline(self, keyexpr: str, handler: Handler) -> Subscription:
        """Like ``subscribe``, where the transport can call ``handler`` on its receiving
        thread as a message arrives; it must then hold the node's loop off while the handler
        runs (and the handler off while the loop runs). By default: ``subscribe``."""
        return self.subscribe(keyexpr, handler)

    @abstractmethod
    def declare_presence(self, name: str) -> Subscription:
        """Announce that ``name`` (a key) is alive until the returned token is closed."""

    @abstractmethod
    def watch_presence(self, keyexpr: str, handler: PresenceHandler) -> Subscription:
        """Call ``handler(name, alive)`` when presences under ``keyexpr`` appear or vanish."""

    @abstractmethod
    def peers(self, keyexpr: str) -> set[str]:
        """The presences under ``keyexpr`` known to be alive now."""

    @abstractmethod
    async def aclose(self) -> None:
        """Release everything; further use raises ``ClosedError``."""


def kinds() -> tuple[str, ...]:
    """The installed transports' names (``transport.kind``), without importing them."""
    return tuple(dict.fromkeys(ep.name for ep in plugins.of(GROUP)))


@functools.cache
def transport_class(kind: str) -> type[Transport]:
    """The class of transport ``kind``; ``LookupError`` when none is installed so."""
    for ep in plugins.of(GROUP):
        if ep.name == kind:
            try:
                cls = ep.load()
            except ImportError as exc:  # its library missing: one line, not a traceback
                raise EicaError(f"transport {kind!r} ({ep.value}) cannot be imported: "
                                f"{exc}") from exc
            if not (isinstance(cls, type) and issubclass(cls, Transport)):
                raise EicaError(f"entry point {GROUP}:{kind} ({ep.value}) is not a Transport")
            return cls
    raise LookupError(f"no transport named {kind!r} is installed (known: {', '.join(kinds())})")


def importable() -> tuple[dict[str, type[Transport]], list[str]]:
    """The installed transports that import (kind -> class), and why the others do not."""
    classes, broken = {}, []
    for k in kinds():
        try:
            classes[k] = transport_class(k)
        except EicaError as exc:  # its library missing: it is not the one wanted here
            broken.append(str(exc))
    return classes, broken


@functools.cache
def default_kind() -> str:
    """The one installed transport that declares itself the default (``Transport.default``)."""
    classes, broken = importable()
    found = [k for k, cls in classes.items() if cls.default]
    if len(found) != 1:
        raise EicaError(f"{GROUP}: exactly one installed transport must be the default "
                        f"(Transport.default = True); found {found or 'none'} among "
                        f"{list(kinds())}" + "".join(f"; {b}" for b in broken))
    cls = transport_class(found[0])
    if cls.crosses_processes:
        raise EicaError(f"{GROUP}:{found[0]}: the default transport must not cross processes")
    return found[0]


def forget() -> None:
    """Forget the classes looked up (after ``plugins.refresh``: a test registering one)."""
    transport_class.cache_clear()
    default_kind.cache_clear()
