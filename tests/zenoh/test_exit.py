"""The end of a process with zenoh sessions: no daemon thread of ours may hold the last
reference to a zenoh object (decision 0226). zenoh-python (pyo3 0.25) releases the GIL
while it drops a session; a daemon thread that takes the GIL back once the interpreter has
begun to finalize is ended by ``pthread_exit``, whose unwind through pyo3's frames aborts
the process ("FATAL: exception not rethrown")."""

from __future__ import annotations

import asyncio
import threading
from typing import Any

import pytest
from zenoh_helpers import PATIENCE_S

from transports.zenoh.transport import in_daemon_thread

pytestmark = pytest.mark.zenoh


#: class name -> the thread that dropped the last reference to its instance
_died: dict[str, str] = {}


class _Tracked:
    def __del__(self) -> None:
        _died[type(self).__name__] = threading.current_thread().name


class _Result(_Tracked):
    pass


class _Close(_Tracked):
    """Stands for ``session.close``: its result and itself must die on the caller's thread."""

    __name__ = "close"

    def __init__(self) -> None:
        self.result: _Result | None = _Result()

    def __call__(self) -> _Result | None:
        result, self.result = self.result, None
        return result


@pytest.mark.anyio
async def test_a_daemon_call_leaves_its_callable_and_result_to_the_caller(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The thread is held just after it has handed its result to the loop, as a thread
    preempted there would be, while the caller lets go of both: they must die on the
    caller's thread, not when the held thread ends."""
    loop = asyncio.get_running_loop()
    handed_over, resume = threading.Event(), threading.Event()
    real = loop.call_soon_threadsafe

    def call_soon_threadsafe(*args: Any) -> asyncio.Handle:
        handle = real(*args)
        if threading.current_thread().name == "zenoh-close":
            handed_over.set()
            resume.wait(PATIENCE_S)
        return handle

    monkeypatch.setattr(loop, "call_soon_threadsafe", call_soon_threadsafe)
    _died.clear()
    try:
        result = await in_daemon_thread(_Close(), None)
        assert handed_over.wait(PATIENCE_S) and isinstance(result, _Result)
        (held,) = [t for t in threading.enumerate() if t.name == "zenoh-close"]
        del result
        for _ in range(3):  # the loop's own references (the future, its wake-up) go
            await asyncio.sleep(0)
    finally:
        resume.set()
    held.join(PATIENCE_S)
    here = threading.current_thread().name
    assert _died == {"_Close": here, "_Result": here}
