"""What a node's actors created in groups other nodes host, and its re-announcement.

See ``Creations``. Also the names a node's presence goes by (its status reporter's).
"""

from __future__ import annotations

import time
from typing import TYPE_CHECKING

from .logs import get_logger
from .messages import CreateComponent
from .topics import Category

if TYPE_CHECKING:
    from .node import Node

log = get_logger("eica.node")

#: A node's status reporter is named ``<node>.status``; its liveliness token is the
#: node's presence (it lives exactly as long as the node runs).
STATUS_SUFFIX = ".status"
#: A node's transport counters go out on ``status/<node>.node`` (``NodeStatus``).
NODE_STATUS_SUFFIX = ".node"
#: a node's departures (``Departures``) go out on ``status/<node>.departed``, an executer's
#: hold (``ExecuterHold``) on ``status/<executer>.hold``
DEPARTED_SUFFIX = ".departed"
HOLD_SUFFIX = ".hold"
#: how many vanished actors a node remembers (created components come and go)
MAX_DEPARTED = 256


def reporter_name(node: str) -> str:
    return f"{node}{STATUS_SUFFIX}"


class Creations:
    """What a node's actors created in groups *other* nodes host, re-announced when lost.

    A node remembers nothing across its own death: when ``eica launch`` restarts a
    group's process, it comes back with its configured actors only. So the creator's
    side re-announces. The node watches the ``CreateComponent`` messages its own
    actors send (every transport delivers a node's publications to its own control
    subscription) for groups it does not host, keeps the last one per name, and
    re-sends it, unchanged (same sender):

    - when that component's presence vanishes: its node died or is restarting (if
      the new process is already up, which a restart faster than the lease allows,
      this copy is the one that counts; otherwise it reaches no one, harmlessly);
    - when another node's presence (its status reporter's token) appears: a node
      started or restarted, or a creation went out before its node was up. Then
      every kept creation whose component is not alive now is re-sent;
    - and, as a safety net for a missed liveliness change, at each status period
      (``sweep``) for every kept creation not seen alive at this sweep and the one
      before (so a create in flight is not repeated at once).

    Nodes treat a create for a name that already runs with the same kind, group,
    params and rate as a no-op, so a re-announcement that was not needed costs one
    message. A ``DropComponent`` for a kept name, from anyone, forgets it. A component
    made again starts afresh from the create's values (as any restarted actor does);
    the processes that steer it set its attentionality and intentionality again.

    Creations in a group this node hosts are not kept: they die with it, and so
    does their creator, which makes them again if it is written to. A node hosting
    every group (one process) keeps none, so single-process runs, and their
    recordings, are unchanged. Why this side: the receiving node would have to
    persist what it was asked across its own death (a file, a store); the creator
    already knows, and liveliness tells it when to speak.
    """

    def __init__(self, node: Node) -> None:
        self.node = node
        self.kept: dict[str, CreateComponent] = {}
        self.alive: set[str] = set()
        self.reannounced = 0
        #: actors seen vanishing, with the wall-clock time (for ``eica status``; bounded)
        self.departed: dict[str, float] = {}
        self._prefix = node.bus.key(Category.ALIVE, "")
        self._missing: set[str] = set()  # kept names not alive at the last sweep

    def sent(self, msg: CreateComponent) -> None:
        """A create went out on the bus: keep it if one of our actors sent it elsewhere."""
        if msg.sender in self.node.handles and not self.node.hosts(msg.group):
            self.kept[msg.name] = msg

    def dropped(self, name: str) -> None:
        self.kept.pop(name, None)

    def presence(self, key: str, alive: bool) -> None:
        name = key[len(self._prefix):] if key.startswith(self._prefix) else key
        (self.alive.add if alive else self.alive.discard)(name)
        if alive:
            self.departed.pop(name, None)
        else:
            self.departed.pop(name, None)  # re-inserted: the newest last
            self.departed[name] = time.time()
            while len(self.departed) > MAX_DEPARTED:  # the oldest go first
                del self.departed[next(iter(self.departed))]
        if not self.kept:
            return
        if not alive and name in self.kept:
            self._resend([name], f"{name} vanished")
        elif (alive and name.endswith(STATUS_SUFFIX)
              and name != reporter_name(self.node.name)):
            self._resend([n for n in self.kept if n not in self.alive], f"{name} appeared")

    def sweep(self) -> None:
        """Re-send what has not been seen alive for a whole status period."""
        missing = {n for n in self.kept if n not in self.alive}
        due, self._missing = sorted(missing & self._missing), missing
        # Quietly: a group no process runs would log this every period.
        self._resend(due, "not seen alive for a status period", quiet=True)

    def _resend(self, names: list[str], why: str, *, quiet: bool = False) -> None:
        bus = self.node.bus
        for name in names:
            bus.publish(bus.key(Category.CONTROL, name), self.kept[name])
            self.reannounced += 1
        if names:
            (log.debug if quiet else log.info)("re-announcing created components",
                                               names=names, reason=why)
