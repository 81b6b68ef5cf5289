"""The simulated servo line: servos that answer Protocol 2.0 packets and step at a fixed cycle.

``SimulatedServoLine.receive(data, t)`` is what the servos do with bytes that reach them at
time ``t`` (the native core, ``native/src/dynamixel/bus.rs``): first the servos are
stepped, in whole cycles of ``cycle_s``, up to ``t`` (so every packet sees the state of
the last line step), then each complete packet is executed and the status packets to send
back are returned with the time each servo starts sending (after its Return Delay Time).
A packet that fails its CRC is dropped, except that a unicast one gets a CRC-error status.

Fault injection here: a status packet can be late (``timeout_p``: the servo answers after
any master's time-out) and a servo can raise an overload or overheating hardware error at
a line step (``overload_p``, ``overheat_p``). While any of these is configured the native
link (``link.SerialLink``) hands packets to ``receive`` here; otherwise it gives them to
the native servos itself and no Python runs per packet.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .faults import Dice, FaultConfig, FaultLog, InjectedFault, InjectedKind, Injects
from .servo import HwError, ServoBank

LATE_S = 0.050  # how late a "timed-out" servo answers: beyond any sane master time-out


class Reply(NamedTuple):
    """Status bytes a servo sends."""

    start: float  # earliest time the servo starts sending
    data: bytes
    servo_id: int
    late: bool = False  # a timed-out answer: arrives after the master gave up
    packets: int = 1  # > 1: ``packets`` equal-sized packets from consecutive servos, back to back


class SimulatedServoLine(Injects):
    """Servos on one half-duplex line, stepped every ``cycle_s`` seconds of line time."""

    def __init__(
        self,
        bank: ServoBank,
        cycle_s: float,
        faults: FaultConfig | None = None,
        dice: Dice | None = None,
        log: FaultLog | None = None,
    ) -> None:
        self.bank = bank
        self.core = self._core = bank.core
        self._core.cycle_s = cycle_s
        self.cycle_s = cycle_s
        self._dice = dice or Dice(np.random.default_rng(0))
        self.log = log if log is not None else FaultLog()
        self.faults = faults or FaultConfig()

    def _arm(self, faults: FaultConfig) -> None:
        self.hooked = faults.timeout_p > 0.0 or faults.overload_p > 0.0 or faults.overheat_p > 0.0

    @property
    def hooked(self) -> bool:
        """True: a ``SerialLink`` hands every packet to ``receive`` here (set while line faults
        are configured; a bench sets it to time packets). False: the native link gives
        them to the native servos directly."""
        return self._core.hooked

    @hooked.setter
    def hooked(self, on: bool) -> None:
        self._core.hooked = on

    @property
    def steps(self) -> int:
        """Line steps run."""
        return self._core.counts()[0]

    @property
    def next_step_t(self) -> float:
        return self._core.next_step_t

    @property
    def packets_in(self) -> int:
        """Packets that reached the servos (bad ones too)."""
        return self._core.counts()[1]

    @property
    def bad_packets_in(self) -> int:
        return self._core.counts()[2]

    # -- time ---------------------------------------------------------------------------

    def _hw_faults(self) -> bool:
        return self._faults.overload_p > 0.0 or self._faults.overheat_p > 0.0

    def advance_to(self, t: float) -> None:
        """Run every line step due at or before ``t``."""
        core = self._core
        if not self._hw_faults():
            core.advance_to(t)
            return
        while core.next_step_t <= t:
            self._inject_hw_faults(core.step_once())

    def _inject_hw_faults(self, t: float) -> None:
        f = self.faults
        for i, sid in enumerate(self.bank.ids.tolist()):
            for prob, kind, bit in (
                (f.overload_p, InjectedKind.OVERLOAD, HwError.OVERLOAD),
                (f.overheat_p, InjectedKind.OVERHEAT, HwError.OVERHEATING),
            ):
                # Only a servo in service can fail: one in shutdown has its torque off.
                if prob > 0.0 and self._dice() < prob and not self.bank.hw_error(i):
                    self.bank.raise_hw_error(i, bit)
                    self.log.add(InjectedFault(t, kind, (sid,)))

    # -- packets ------------------------------------------------------------------------

    def receive(self, data: bytes, t: float, t_first: float | None = None) -> list[Reply]:
        """Bytes that arrived from ``t_first`` to ``t``; returns the replies to send."""
        if self._hw_faults():
            self.advance_to(t)
        timeouts = self.faults.timeout_p > 0.0
        # with time-outs injected each packet travels on its own (each can be late)
        raw = self._core.receive(data, t, t_first, not timeouts)
        if not timeouts:
            return [Reply(start, pkt, sid, False, k) for start, pkt, sid, k in raw]
        return [self._maybe_late(Reply(start, pkt, sid)) for start, pkt, sid, _ in raw]

    def _maybe_late(self, reply: Reply) -> Reply:
        if self._dice() < self.faults.timeout_p:
            self.log.add(InjectedFault(reply.start, InjectedKind.TIMEOUT, (reply.servo_id,)))
            return Reply(reply.start + LATE_S, reply.data, reply.servo_id, late=True)
        return reply
