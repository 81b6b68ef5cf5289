"""Running a node on an event loop whose timers are precise to microseconds.

asyncio's default selector on Linux is epoll, whose timeout is whole
milliseconds, so every sleep wakes up to 1 ms late (800–1,100 µs at p50,
measured here). ``select()`` takes a microsecond timeout, so the same loop
with a ``SelectSelector`` wakes within tens of microseconds at no extra CPU
cost. A node watches few file descriptors, far below select's limit.

Linux also lets every sleep of a thread overshoot by its "timer slack" (50 µs
by default) to batch wake-ups; a node asks for 1 µs instead (``prctl``), which
took another ~100 µs off the median lateness here.
"""

from __future__ import annotations

import asyncio
import contextlib
import ctypes
import faulthandler
import os
import select
import selectors
import signal
import sys
import threading
from collections.abc import Awaitable, Callable
from typing import Any, TypeVar

import anyio

T = TypeVar("T")


_PR_SET_TIMERSLACK = 29
_PR_SET_PDEATHSIG = 1


def die_with_parent(parent: int) -> None:
    """Ask the kernel to send this process SIGTERM when its parent dies (Linux only).

    ``parent`` is the pid the parent had: if it died while this process was still
    starting (before the request was in place), this process is already an orphan.
    """
    if sys.platform != "linux":
        return
    ctypes.CDLL(None).prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    if os.getppid() != parent:
        os.kill(os.getpid(), signal.SIGTERM)


def exit_with(pid: int) -> None:
    """SIGTERM this process when process ``pid`` (not its parent: a process-pool worker's
    parent is the pool's fork server, which outlives a killed pool owner) has ended.

    A daemon thread waits on a pidfd (Linux); elsewhere it looks each second.
    """
    threading.Thread(target=_wait_then_terminate, args=(pid,), daemon=True,
                     name=f"exit-with-{pid}").start()


def _wait_then_terminate(pid: int) -> None:
    try:
        fd = os.pidfd_open(pid)
    except (AttributeError, OSError):  # no pidfds here, or pid already gone
        while _alive(pid):
            threading.Event().wait(1.0)
    else:
        select.select([fd], [], [])
        os.close(fd)
    os.kill(os.getpid(), signal.SIGTERM)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, someone else's
        return True
    return True


def precise_loop() -> asyncio.AbstractEventLoop:
    if sys.platform == "linux":
        # not fatal where refused: timers are just less precise
        with contextlib.suppress(OSError, AttributeError):
            ctypes.CDLL(None).prctl(_PR_SET_TIMERSLACK, 1000, 0, 0, 0)  # nanoseconds
    return asyncio.SelectorEventLoop(selectors.SelectSelector())


def run(fn: Callable[..., Awaitable[T]], *args: Any) -> T:
    """``anyio.run`` on the asyncio backend with the precise-timer loop."""
    out: list[T] = []

    async def main() -> None:
        # The result stays off the main task: on its way out, Python 3.11's asyncio.run
        # formats the task's repr (signal.getsignal on its SIGINT handler), result included,
        # which for a replay's outputs took a fifth of a second.
        out.append(await fn(*args))

    handlers = _signal_handlers()
    try:
        anyio.run(main, backend="asyncio", backend_options={"loop_factory": precise_loop})
    finally:
        faulthandler.cancel_dump_traceback_later()  # the stop ended: no forced exit
        for sig, handler in handlers.items():  # the ones _while_stopping replaced
            signal.signal(sig, handler)
    return out[0]


_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


def _signal_handlers() -> dict[int, Any]:
    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.getsignal(sig) for sig in _STOP_SIGNALS}


async def cancel_on_signals(scope: anyio.CancelScope,
                            *, task_status: anyio.abc.TaskStatus[None] = anyio.TASK_STATUS_IGNORED
                            ) -> None:
    """Cancel ``scope`` on the first SIGINT or SIGTERM: the clean-stop path of every entry
    point. Later ones while it stops are let pass (a second Ctrl-C, or the terminal's and a
    supervisor's signal together, must not break the clean stop with a KeyboardInterrupt);
    a third forces the exit."""
    with anyio.open_signal_receiver(*_STOP_SIGNALS) as signals:
        task_status.started()
        async for _ in signals:
            break
    _while_stopping()
    scope.cancel()


#: the longest a clean stop may take before the process ends anyway, with every thread's
#: stack on stderr (why it hung): a stop stuck in native code must not leave a process
#: behind that only SIGKILL ends
STOP_GRACE_S = 30.0


def _while_stopping() -> None:
    if threading.current_thread() is not threading.main_thread():
        return
    # faulthandler's watchdog is a C thread: it fires even if the main thread never
    # comes back from native code (where no Python-level handler could run)
    faulthandler.dump_traceback_later(STOP_GRACE_S, exit=True)
    seen = 0

    def again(signum: int, _frame: object) -> None:
        nonlocal seen
        seen += 1
        if seen >= 2:
            os.write(2, b"eica: forced exit (a third signal while stopping)\n")
            os._exit(128 + signum)

    for sig in _STOP_SIGNALS:
        signal.signal(sig, again)
