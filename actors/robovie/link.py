"""A simulated half-duplex serial link between the line master and the servos, in virtual time.

The baud rate sets each packet's transfer time, ``bytes × 10 / baud`` (8N1: a
start bit, 8 data bits, a stop bit), and the bandwidth: one packet on the wire at
a time, so answers queue behind each other. Times are explicit arguments: the
link never reads a clock. The link runs in the native core
(``native/src/dynamixel/link.rs``), with the master's cycle: no Python runs per packet
unless faults are configured.

Fault injection here: a packet (either direction) can be dropped (``drop_p``) or
corrupted by ``corrupt_bits`` bit flips (``corrupt_p``). Each injected fault is
logged to the shared ``FaultLog`` with the packet's ID byte and its direction. The
injector is a Python callback the native link calls for each packet, installed only
while such faults are configured.

This is the simulated side of the master's ``Link`` seam (see ``hal``): a real
port would implement the same four methods over pyserial in real time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eica_async import native as _native

from .faults import Dice, FaultConfig, FaultLog, InjectedFault, InjectedKind, Injects
from .servoline import SimulatedServoLine


@dataclass(slots=True)
class LinkStats:
    bytes_to_bus: int = 0
    bytes_to_host: int = 0
    packets_to_bus: int = 0
    packets_to_host: int = 0
    dropped: int = 0
    corrupted: int = 0
    flushed_bytes: int = 0
    busy_s: float = 0.0  # total time the wire carried data


class _Impair:
    """Drops or corrupts one packet as ``faults`` say, logging each fault (the native link
    counts them). Holds no reference to the link, so none is kept alive by a cycle."""

    def __init__(self, faults: FaultConfig, dice: Dice, log: FaultLog) -> None:
        self.faults, self.dice, self.log = faults, dice, log

    def __call__(self, data: bytes, t: float, direction: str) -> bytes | None:
        f, sid = self.faults, (data[4] if len(data) > 4 else -1,)
        if f.drop_p > 0.0 and self.dice() < f.drop_p:
            self.log.add(InjectedFault(t, InjectedKind.DROP, sid, direction))
            return None
        if f.corrupt_p > 0.0 and self.dice() < f.corrupt_p:
            self.log.add(InjectedFault(t, InjectedKind.CORRUPT, sid, direction))
            return self._flip(data, f.corrupt_bits)
        return data

    def _flip(self, data: bytes, nbits: int) -> bytes:
        out = bytearray(data)
        bits: set[int] = set()
        while len(bits) < min(nbits, 8 * len(out)):
            bits.add(self.dice.integers(8 * len(out)))
        for b in bits:
            out[b // 8] ^= 1 << (b % 8)
        return bytes(out)


class SerialLink(Injects, _native.SimLink):
    """Master ⇄ servo line link. ``send`` puts a packet on the wire; ``read_until`` collects answers
    (both native; see ``_native.SimLink``)."""

    def __init__(
        self,
        line: SimulatedServoLine,
        baud: int,
        faults: FaultConfig | None = None,
        dice: Dice | None = None,
        log: FaultLog | None = None,
    ) -> None:
        self.line = line
        self._dice = dice or Dice(np.random.default_rng(0))
        self.log = log if log is not None else FaultLog()
        self.faults = faults or FaultConfig()

    def _arm(self, faults: FaultConfig) -> None:
        self.set_impair(_Impair(faults, self._dice, self.log) if faults.link_faults else None)

    @property
    def stats(self) -> LinkStats:
        """A snapshot of the link's counters."""
        return LinkStats(*self.stats_tuple())
