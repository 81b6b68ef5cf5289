"""``eica launch``: every group of a config as a child process, supervised.

A crashed group is restarted with exponential back-off; Ctrl-C or SIGTERM
stops all of them (SIGTERM first, SIGKILL for any still alive after the grace
period). Only transports that cross processes make sense here.

*Services* (the transport's router) start before the groups, are supervised the same
way, and stop after them, so the nodes can close their sessions cleanly.

On Linux each child is a fork of the launcher (``spawn``), which has already imported
what a node runs; elsewhere, or with ``EICA_LAUNCH_SPAWN=exec``, a new interpreter
(decision 0162).
"""

from __future__ import annotations

import asyncio
import contextlib
import contextvars
import ctypes
import dataclasses
import gc
import importlib
import math
import os
import signal
import subprocess
import sys
import threading
import traceback
from collections.abc import Callable, Sequence
from typing import Any

import anyio
import anyio.abc

from .._core.config import SwarmConfig
from .._core.errors import EicaError
from .._core.logs import get_logger
from .._core.transport import transport_class

log = get_logger("eica.launch")
#: eica's exit status for a user's mistake (a bad config, an endpoint already in use)
USAGE_EXIT = 2

#: what ``eica node`` exits with when one of its actors ended the run (``Actor.end_run``):
#: the launcher then stops every group instead of restarting that one
RUN_ENDED_EXIT = 3


@dataclasses.dataclass(frozen=True, slots=True)
class Backoff:
    first_s: float = 0.5
    factor: float = 2.0
    max_s: float = 10.0
    #: a child that ran this long is considered healthy again: the back-off resets
    healthy_after_s: float = 10.0

    def delays(self) -> list[float]:
        out, d = [], self.first_s
        while d < self.max_s:
            out.append(d)
            d *= self.factor
        return [*out, self.max_s]


@dataclasses.dataclass(slots=True)
class Child:
    group: str
    argv: list[str]
    proc: anyio.abc.Process | ForkedProcess | None = None
    starts: int = 0
    exits: list[int] = dataclasses.field(default_factory=list)


def node_argv(config_path: str, group: str, extra: Sequence[str] = (),
              node_extra: Sequence[str] = ()) -> list[str]:
    """``extra``: options of ``eica`` itself; ``node_extra``: options of ``eica node``."""
    return [sys.executable, "-m", "eica_async", *extra, "node", config_path, "--group", group,
            *node_extra]


def router_argv(words: Sequence[str], extra: Sequence[str] = (),
                options: Sequence[str] = ()) -> list[str]:
    """The transport's router: ``words`` are its ``eica`` command (``Transport.router_command``,
    a command plugin of the transport); ``extra`` goes before the command (``--log-level``...),
    ``options`` after it."""
    return [sys.executable, "-m", "eica_async", *extra, *words, *options]


# --- starting a child ----------------------------------------------------------------------
#: ``EICA_LAUNCH_SPAWN``: "fork" (the default on Linux) or "exec" (a new interpreter)
SPAWN_ENV = "EICA_LAUNCH_SPAWN"
_STOP = {signal.SIGINT, signal.SIGTERM}
_PR_SET_NAME = 15
#: what every node imports before its actors run (its transport and the commands of the
#: services are found through their entry points: ``preload``)
NODE_MODULES = ("eica_async._core.swarm", "eica_async._core.node", "eica_async._core.clock",
                "eica_async._core.codec", "eica_async.record._follow")


#: the config the launcher checked (its path, the config, the component registry), which a
#: forked child's first start runs instead of reading and checking the file again
#: (``checked_config``); a restart reads the file as an exec'd child would
_checked: tuple[str, SwarmConfig, Any] | None = None


def checked_config(path: str) -> tuple[SwarmConfig, Any] | None:
    """In a forked child's first start, the launcher's config of ``path`` and its registry."""
    if _checked is None or _checked[0] != path:
        return None
    return _checked[1], _checked[2]


def _forget_checked_config() -> None:
    global _checked
    _checked = None


def spawn_method() -> str:
    """How ``spawn`` starts an ``eica`` child here: "fork" or "exec".

    Fork needs Linux (macOS forbids forking a process that may have started threads of
    its frameworks), the main thread (signal wake-ups belong to it) and a launcher that
    has opened no zenoh session (zenoh's runtime threads would not survive the fork).
    """
    asked = os.environ.get(SPAWN_ENV, "").strip().lower()
    if asked in ("exec", "fork"):
        wanted = asked
    elif asked:
        raise EicaError(f"{SPAWN_ENV}={asked!r}: expected 'fork' or 'exec'")
    else:
        wanted = "fork"
    if (wanted == "fork" and sys.platform == "linux"
            and threading.current_thread() is threading.main_thread()):
        return "fork"
    return "exec"


def preload(config: SwarmConfig, children: Sequence[Child]) -> None:
    """Import what the children will run, once, before forking them: a node's modules,
    the config's transport and the application commands (``eica router``) the children
    run. One that fails to import is left to the child, which reports it as an exec'd
    child would."""
    from .._core import plugins
    from .cli import _command_of

    with contextlib.suppress(Exception):
        for name in NODE_MODULES:
            importlib.import_module(name)
        transport_class(config.transport.resolved_kind)  # imports the transport's modules
        commands = {_command_of(c.argv[3:]) for c in children}
        for ep in plugins.of("eica.commands"):
            if ep.name in commands:
                ep.load()
    # What is loaded now lives as long as each child: out of every collector's walk
    # (and its pages stay shared: a collection writes to the objects it visits).
    gc.freeze()


async def spawn(argv: list[str], first: bool = False) -> anyio.abc.Process | ForkedProcess:
    """Start ``argv`` in a session of its own, stdin closed, stdout and stderr shared.

    An ``eica`` command (``sys.executable -m eica_async ...``, what ``node_argv`` and
    ``router_argv`` build) is forked from this process when ``spawn_method()`` allows: the
    child runs ``eica_async``'s ``main`` on the same words without starting an interpreter
    or importing anything again (~1-2 s of a loaded machine's CPU per child); its ``first``
    start runs the config the launcher checked (``checked_config``).
    """
    eica_prefix = [sys.executable, "-m", "eica_async"]
    if argv[:3] == eica_prefix and spawn_method() == "fork":
        if threading.active_count() == 1:
            return fork_eica(argv[3:], argv, keep_config=first)
        # A thread (a component's, started at import) would be missing in the child.
        log.info("the launcher runs threads: starting a new interpreter instead of forking",
                 threads=[t.name for t in threading.enumerate()])
    # A session of its own: a terminal's Ctrl-C reaches the launcher alone, which stops
    # each child with one SIGTERM (--die-with-parent covers a launcher killed outright).
    return await anyio.open_process(argv, stdin=subprocess.DEVNULL, stdout=None, stderr=None,
                                    start_new_session=True)


class ForkedProcess:
    """A forked child, waited for through a pidfd on the launcher's loop (the part of
    ``anyio.abc.Process`` that ``supervise`` and ``stop_all`` use)."""

    def __init__(self, pid: int) -> None:
        self.pid = pid
        self.returncode: int | None = None
        self._pidfd: int | None = None
        with contextlib.suppress(OSError, AttributeError):
            self._pidfd = os.pidfd_open(pid)

    async def wait(self) -> int:
        if self.returncode is None:
            if self._pidfd is not None:
                await _readable(self._pidfd)
                # readable: it has exited, so this returns at once
                pid, status = os.waitpid(self.pid, os.WNOHANG)  # noqa: ASYNC222
                if pid == 0:  # not reapable yet after all (never seen): block for it
                    status = os.waitpid(self.pid, 0)[1]  # noqa: ASYNC222
            else:  # no pidfd (Linux < 5.3): a thread blocks in waitpid instead
                status = (await anyio.to_thread.run_sync(os.waitpid, self.pid, 0,
                                                         abandon_on_cancel=True))[1]
            self.returncode = os.waitstatus_to_exitcode(status)
            if self._pidfd is not None:
                os.close(self._pidfd)
                self._pidfd = None
        return self.returncode

    def send_signal(self, sig: int) -> None:
        if self.returncode is None:  # unreaped, the pid is still ours even if it exited
            with contextlib.suppress(ProcessLookupError):
                os.kill(self.pid, sig)

    def terminate(self) -> None:
        self.send_signal(signal.SIGTERM)

    def kill(self) -> None:
        self.send_signal(signal.SIGKILL)


async def _readable(fd: int) -> None:
    loop = asyncio.get_running_loop()
    fut: asyncio.Future[None] = loop.create_future()

    def ready() -> None:
        if not fut.done():
            fut.set_result(None)

    loop.add_reader(fd, ready)
    try:
        await fut
    finally:
        loop.remove_reader(fd)


def fork_eica(words: list[str], argv: list[str], keep_config: bool = False) -> ForkedProcess:
    """Fork a child that runs ``eica words`` and exits with its status (never returns in
    the child). Stop signals are blocked across the fork: until the child has put its own
    handlers in place, a SIGTERM must neither reach the launcher's (whose wake-up pipe the
    child shares) nor be lost."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()  # or the child would write the launcher's buffered text again
    previous = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP)
    try:
        pid = os.fork()
    except BaseException:
        signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        raise
    if pid == 0:  # the child: whatever happens, it ends here
        code = 1
        try:
            if not keep_config:
                _forget_checked_config()
            code = _child(words, argv, previous)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:
            traceback.print_exc()
        finally:
            for stream in (sys.stdout, sys.stderr):
                with contextlib.suppress(Exception):
                    stream.flush()
            os._exit(code)
    signal.pthread_sigmask(signal.SIG_SETMASK, previous)
    return ForkedProcess(pid)


def _child(words: list[str], argv: list[str], mask: Any) -> int:
    os.setsid()
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    os.close(null)
    # The launcher's loop left its wake-up fd and signal handlers behind: the child's own
    # loop installs its own (eica's runner), signals act as in a fresh interpreter until then.
    signal.set_wakeup_fd(-1)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGCHLD, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_SETMASK, mask)
    _set_title(words, argv)
    from .cli import main

    # A fresh context: the launcher's task context (anyio's and sniffio's variables) must
    # not make the child's loop think it runs inside the launcher's.
    code = contextvars.Context().run(main, words)
    # What the interpreter's exit would do before joining threads: close zenoh sessions
    # left open (transport's exit hook) and wait for non-daemon threads.
    shutdown = getattr(threading, "_shutdown", None)
    if shutdown is not None:
        shutdown()
    return code


def _set_title(words: list[str], argv: list[str]) -> None:
    """``ps`` and ``/proc/PID/cmdline`` show the child's own command (as if exec'd), and
    its thread name says which group it is."""
    with contextlib.suppress(ImportError):
        import setproctitle

        setproctitle.setproctitle(" ".join(argv))
    group = words[words.index("--group") + 1] if "--group" in words[:-1] else words[0]
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(_PR_SET_NAME, f"eica {group}"[:15].encode(), 0, 0, 0)


async def supervise(child: Child, backoff: Backoff, stopping: anyio.Event,
                    ended: anyio.Event | None = None) -> None:
    attempt = 0
    while not stopping.is_set():
        started = anyio.current_time()
        child.proc = await spawn(child.argv, first=child.starts == 0)
        child.starts += 1
        log.info("group started", group=child.group, pid=child.proc.pid, starts=child.starts)
        code = await child.proc.wait()
        child.exits.append(code)
        if stopping.is_set():
            return
        if code == RUN_ENDED_EXIT and ended is not None:
            log.info("an actor ended the run", group=child.group)
            ended.set()
            return
        if code == USAGE_EXIT and child.starts == 1:
            # It never ran: a config mistake or a taken port, which a restart repeats
            # forever. Its own line (above) says what; the launch ends with it.
            raise EicaError(f"launch: {child.group} could not start (exit {code}: see its "
                            "error above); stopping every group")
        ran = anyio.current_time() - started
        attempt = 0 if ran >= backoff.healthy_after_s else attempt + 1
        delay = backoff.delays()[min(attempt, len(backoff.delays()) - 1)]
        log.warning("group exited; restarting", group=child.group, code=code, after_s=delay)
        with anyio.move_on_after(delay):
            await stopping.wait()


async def stop_all(children: Sequence[Child], grace_s: float = 5.0) -> None:
    # 5 s: a node closes its session and writes its stats in well under 1 s, but a loaded
    # machine can stall it for seconds, and a SIGKILL then loses what it had to write.
    live = [c.proc for c in children if c.proc is not None and c.proc.returncode is None]
    for p in live:
        p.send_signal(signal.SIGTERM)
    with anyio.move_on_after(grace_s):
        for p in live:
            await p.wait()
    for p in live:
        if p.returncode is None:
            log.error("group did not stop in time; killing", pid=p.pid)
            p.kill()
            await p.wait()


def _no_args(_group: str) -> Sequence[str]:
    return ()


async def launch(config: SwarmConfig, config_path: str, backoff: Backoff = Backoff(),
                 extra_argv: Sequence[str] = (),
                 *, node_args: Callable[[str], Sequence[str]] = _no_args,
                 services: Sequence[Child] = (), duration: float | None = None,
                 registry: Any = None,
                 task_status: anyio.abc.TaskStatus[list[Child]] = anyio.TASK_STATUS_IGNORED
                 ) -> None:
    """Supervise ``services`` then one child per group until cancelled, ``duration`` seconds
    have passed or a group's actor ended the run; then stop them all.

    ``node_args(group)`` adds per-group options to ``eica node`` (a trace file...).
    ``task_status`` reports the group children (services are not included).
    ``registry``: the component registry ``config`` was checked with; given, a forked
    group's first start runs ``config`` as it is.
    """
    children = [Child(g, node_argv(config_path, g, extra_argv, node_args(g)))
                for g in config.groups]
    stopping, ended = anyio.Event(), anyio.Event()
    global _checked
    if spawn_method() == "fork":
        preload(config, [*services, *children])
        if registry is not None:
            _checked = (config_path, config, registry)
    try:
        async with anyio.create_task_group() as tg:
            for c in services:
                tg.start_soon(supervise, c, backoff, stopping)
            for c in children:
                tg.start_soon(supervise, c, backoff, stopping, ended)
            task_status.started(children)
            with anyio.move_on_after(math.inf if duration is None else duration):
                await ended.wait()
            tg.cancel_scope.cancel()
    finally:
        stopping.set()
        with anyio.CancelScope(shield=True):
            await stop_all(children)
            await stop_all(services)
