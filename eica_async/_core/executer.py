"""The executer kind: the only component that moves the robot.

The base class gathers what arrives for it: the integrator's one command per
channel, and reflex overrides on the priority path. A reflex wakes the
executer at once (it does not wait for the next cycle) and, while its hold
lasts, wins on the degrees of freedom it names. Subclasses turn that into
motion in ``execute``; safety (limits, watchdog, e-stop) lives there too,
because only the executer knows the robot.
"""

from __future__ import annotations

import dataclasses
import math
from typing import ClassVar

from .actor import Actor, InputPort, Kind
from .bus import Overflow
from .messages import ChannelCommand, Command, EStop, EStopReset, ReflexAction, SafeStop
from .topics import COMMANDS, REFLEXES, SAFETY, Category, optional


@dataclasses.dataclass(slots=True)
class Hold:
    """A reflex's override of some degrees of freedom, until ``until``."""

    command: Command
    source: str
    until: float


class Executer(Actor):
    kind: ClassVar[Kind] = Kind.EXECUTER
    base_rate_hz: ClassVar[float] = 200.0
    #: the integrator's commands, reflexes on the priority path, e-stops (``eica estop``)
    input_ports: ClassVar[tuple[InputPort, ...]] = (COMMANDS, optional(REFLEXES),
                                                    optional(SAFETY))
    #: commands that, arriving while the commander is reported lost, show it is back
    #: (see ``_command_while_lost``)
    commands_to_resume: ClassVar[int] = 10
    #: the widest value any degree of freedom may be commanded to (``limits`` narrows it)
    max_abs_value: ClassVar[float] = 1e6

    @property
    def commander(self) -> str:
        """The actor whose liveliness says the robot is being commanded: the config's
        integrator (the node passes its name in; the graph check at load makes sure there
        is one)."""
        return self.ctx.commander

    async def on_start(self) -> None:
        self._commands = self.stream(COMMANDS, maxsize=256, overflow=Overflow.DROP_OLDEST)
        self._reflexes = self.stream(REFLEXES, maxsize=256, overflow=Overflow.DROP_NEWEST,
                                     wake=True)
        self._safety = self.stream(SAFETY, maxsize=64, overflow=Overflow.DROP_NEWEST, wake=True)
        self.latest: dict[str, ChannelCommand] = {}
        self.holds: dict[str, dict[str, Hold]] = {}   # channel -> dof -> hold
        self.commander_alive: bool | None = None
        self._since_loss = 0  # commands that arrived since the commander was reported lost
        self._watching = False
        #: commands and reflexes refused (a value not finite or out of range; see ``check``)
        self.rejected = 0

    def _watch_commander(self) -> None:
        # from the first step on, when the subclass's on_start has set up what the hook uses
        self._watching = True
        watch = self.ctx.bus.transport.watch_presence(
            self.ctx.bus.key(Category.ALIVE, self.commander), self._presence)
        self.closers.append(watch)

    def _presence(self, _name: str, alive: bool) -> None:
        was, self.commander_alive = self.commander_alive, alive
        self._since_loss = 0
        if was is not alive:
            self.on_commander(alive)

    def _command_while_lost(self) -> None:
        """Liveliness can report a commander lost after it is back: across a cut link zenoh
        has delivered the old token's late "gone" after the new token's "alive", and nothing
        later undoes it, which would hold the robot for good. A steady flow of commands
        shows the commander is there; a few in flight from one that died do not."""
        self._since_loss += 1
        if self._since_loss >= self.commands_to_resume:
            self.log.warning("commands arrive from a commander reported lost: resuming",
                             commands=self._since_loss)
            self._presence(self.commander, True)

    async def step(self) -> None:
        if not self._watching:
            self._watch_commander()
        for cmd in self._commands.drain():
            if self._refused(cmd.channel, cmd.command, cmd.sources):
                continue
            if self.commander_alive is False:
                self._command_while_lost()
            self.latest[cmd.channel] = cmd
            self.on_command(cmd)
        for r in self._reflexes.drain():
            if not self._refused(r.channel, r.command, (r.source,)):
                self.on_reflex(r)
        for msg in self._safety.drain():
            self.on_safety(msg)  # type: ignore[arg-type]
        await self.execute(self.now)

    def limits(self, channel: str) -> dict[str, tuple[float, float]]:
        """Hook: the range of each degree of freedom of ``channel`` this executer accepts
        (others: +-``max_abs_value``). An executer that knows its robot says it here."""
        return {}

    def check(self, channel: str, command: Command) -> str | None:
        """Why ``command`` must not move the robot, or None: every value a finite number
        within ``limits``. Runs before anything sees the command (``latest``, the hooks)."""
        if not isinstance(command, dict):
            return "not a mapping"
        bounds = self.limits(channel)
        wide = self.max_abs_value
        isfinite = math.isfinite
        for dof, value in command.items():
            # a float (what commands carry) needs no second type test
            if type(value) is not float and (isinstance(value, bool)
                                             or not isinstance(value, int | float)):
                return f"{dof} is not a number"
            if not isfinite(value):
                return f"{dof} is {value}"
            if bounds:
                lo, hi = bounds.get(dof, (-wide, wide))
            else:
                lo, hi = -wide, wide
            if not lo <= value <= hi:
                return f"{dof} = {value:g} is outside [{lo:g}, {hi:g}]"
        return None

    def _refused(self, channel: str, command: Command, sources: tuple[str, ...]) -> bool:
        reason = self.check(channel, command)
        if reason is None:
            return False
        self.rejected += 1
        n = self.rejected
        if n <= 10 or n % 1000 == 0:  # a flood of bad commands must not flood the log
            self.log.warning("command refused", channel=channel, reason=reason,
                             sources=list(sources), rejected=n)
        return True

    def overrides(self, channel: str, now: float) -> Command:
        """The reflex values in force on ``channel`` at ``now``; expired holds are dropped."""
        dofs = self.holds.get(channel)
        if not dofs:
            return {}
        for dof in [d for d, h in dofs.items() if h.until < now]:
            del dofs[dof]
        return {dof: h.command[dof] for dof, h in dofs.items()}

    def on_command(self, cmd: ChannelCommand) -> None:
        """Hook: a command arrived (trace writers, recorders)."""

    def on_reflex(self, msg: ReflexAction) -> None:
        """A reflex arrived: by default it holds the degrees of freedom it names until its
        hold ends (see ``overrides``). An executer with holds of its own (a safety governor
        that also knows the joints' limits) overrides this, and keeps no second set."""
        dofs = self.holds.setdefault(msg.channel, {})
        for dof, value in msg.command.items():
            dofs[dof] = Hold({dof: value}, msg.source, msg.stamp + msg.hold)

    def on_safety(self, msg: EStop | EStopReset | SafeStop) -> None:
        """Hook: an e-stop, reset or safe-stop request arrived."""

    def on_commander(self, alive: bool) -> None:
        """Hook: the commanding node appeared or vanished (liveliness); hold on loss."""

    async def execute(self, now: float) -> None:
        """Move the robot toward what ``latest`` and ``overrides`` say."""
