"""The node lock that lets zenoh's callback thread run an arrival handler (decision 0169).

The loop thread holds the lock whenever it runs anything, and lets go only while its
selector waits for I/O or a timer. A handler on another thread takes it, so it runs between
two of the loop's passes: never during a step, a drain or another handler, the one writer
at a time the loop itself gives. The receiving actor's work then needs no hop to the loop
(its wake-up was the costliest part of a sample's path, decision 0168).

Only an asyncio loop with a selector (``SelectorEventLoop``, what ``eica`` runs) can be
gated; elsewhere ``install`` says no and the transport delivers on the loop as before.
"""

from __future__ import annotations

import contextlib
import threading
import weakref
from typing import Any

#: how often a handler waiting for the lock looks whether its subscription closed meanwhile
#: (a close that waits for zenoh's callback thread must not wait for the lock too)
WAIT_S = 0.05

_gates: weakref.WeakKeyDictionary[Any, LoopGate] = weakref.WeakKeyDictionary()


class LoopGate:
    """The lock of one event loop, shared by every transport on it (``of``)."""

    def __init__(self, loop: Any) -> None:
        self.lock = threading.Lock()
        self.loop_thread = threading.get_ident()
        self._loop = weakref.ref(loop)
        self._selector: Any = None
        self._users = 0

    @classmethod
    def of(cls, loop: Any) -> LoopGate | None:
        """The running loop's gate, installed by the first caller (on the loop thread); None
        where the loop cannot be gated."""
        gate = _gates.get(loop)
        if gate is None:
            gate = cls(loop)
            if not gate._install():
                return None
            _gates[loop] = gate
        gate._users += 1
        return gate

    def _install(self) -> bool:
        loop = self._loop()
        selector: Any = getattr(loop, "_selector", None)
        select: Any = getattr(selector, "select", None)
        if select is None or "select" in getattr(selector, "__dict__", {"select": None}):
            return False  # no selector, one without an instance dict, or another's wrapper
        lock = self.lock

        def gated_select(timeout: float | None = None) -> Any:
            lock.release()  # waiting for I/O or a timer: arrival handlers may run now
            try:
                return select(timeout)
            finally:
                lock.acquire()

        lock.acquire()  # from now on the loop thread holds it while it runs
        selector.select = gated_select
        self._selector = selector
        return True

    def release(self) -> None:
        """One user is done (on the loop thread); the last one takes the gate down."""
        self._users -= 1
        if self._users > 0 or self._selector is None:
            return
        loop = self._loop()
        if loop is not None:
            _gates.pop(loop, None)
        selector, self._selector = self._selector, None
        del selector.select  # the class's own select again
        with contextlib.suppress(RuntimeError):  # not held: an interrupt broke its acquire
            self.lock.release()

    def release_at_exit(self) -> None:
        """The interpreter is exiting on the loop thread: let waiting handlers through, so a
        session closed now need not wait for a callback thread that waits for the lock."""
        if self._selector is not None and threading.get_ident() == self.loop_thread:
            self._users = 1
            self.release()
