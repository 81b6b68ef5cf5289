"""``eica launch``: every group of a config as a child process, supervised.

A crashed group is restarted with exponential back-off; Ctrl-C or SIGTERM
stops all of them (SIGTERM first, SIGKILL for any still alive after the grace
period). Only transports that cross processes make sense here.

*Services* (the transport's router) start before the groups, are supervised the same
way, and stop after them, so the nodes can close their sessions cleanly.
"""

from __future__ import annotations

import dataclasses
import math
import signal
import subprocess
import sys
from collections.abc import Callable, Sequence

import anyio
import anyio.abc
import structlog

from .._core.config import SwarmConfig
from .._core.errors import EicaError

log = structlog.get_logger("eica.launch")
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
    proc: anyio.abc.Process | None = None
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


async def supervise(child: Child, backoff: Backoff, stopping: anyio.Event,
                    ended: anyio.Event | None = None) -> None:
    attempt = 0
    while not stopping.is_set():
        started = anyio.current_time()
        # A session of its own: a terminal's Ctrl-C reaches the launcher alone, which stops
        # each child with one SIGTERM (--die-with-parent covers a launcher killed outright).
        child.proc = await anyio.open_process(child.argv, stdin=subprocess.DEVNULL,
                                              stdout=None, stderr=None, start_new_session=True)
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
                 task_status: anyio.abc.TaskStatus[list[Child]] = anyio.TASK_STATUS_IGNORED
                 ) -> None:
    """Supervise ``services`` then one child per group until cancelled, ``duration`` seconds
    have passed or a group's actor ended the run; then stop them all.

    ``node_args(group)`` adds per-group options to ``eica node`` (a trace file...).
    ``task_status`` reports the group children (services are not included).
    """
    children = [Child(g, node_argv(config_path, g, extra_argv, node_args(g)))
                for g in config.groups]
    stopping, ended = anyio.Event(), anyio.Event()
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
