"""The line master and the simulated link as plain Python: the test oracle of the native ones
(native/src/dynamixel/master.rs, link.rs). It is the implementation the project had
before the cycle moved into the native core, with its imports made absolute, the link's
class renamed ``OracleLink`` and the master's ``OracleMaster``, and the record types
(``LineEvent``, ``ServoHealth``, ``LinkStats``...) taken from the product; the per-servo
parsing of a read window (``_native.sort_status_block``) it already shared with the
native core.
"""
# ruff: noqa
# mypy: ignore-errors

from __future__ import annotations


import struct
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from eica_async import native as _native

from actors.robovie import protocol as p
from actors.robovie.link import LinkStats
from actors.robovie.master import LineEvent, Detected, Link, ServoHealth
from actors.robovie.servo import Addr, HwError

STATE_ADDR = int(Addr.GOAL_POSITION)
STATE_LEN = 20  # 116..135: goal, tick, moving, moving status, PWM, current, velocity, position
_STATUS_OVERHEAD = 11  # a status packet's bytes besides its parameters
# The 20 bytes read every cycle, as a numpy record.
STATE_DT = np.dtype([("goal", "<i4"), ("tick", "<u2"), ("moving", "u1"), ("moving_status", "u1"),
                     ("pwm", "<i2"), ("current", "<i2"), ("velocity", "<i4"),
                     ("position", "<i4")])
_ADDR_LEN = struct.Struct("<HH")
# ``_native.sort_status_block`` outcomes (native/src/dynamixel/master.rs)
_OK, _NO_RESPONSE, _CRC, _FRAMING, _STATUS_ERROR, _WRONG_LENGTH = range(6)


class CycleReport(NamedTuple):
    """One cycle's outcome (an immutable record, built every line cycle: a NamedTuple is
    cheaper to construct than a frozen dataclass). The arrays are read-only."""

    t_start: float
    t_end: float
    overrun: bool  # the cycle's traffic took longer than one line cycle
    fresh: np.ndarray  # (n,) bool: read this cycle
    goal_raw: np.ndarray  # (n,) int32, last known
    present_raw: np.ndarray  # (n,) int32, last known
    velocity_raw: np.ndarray  # (n,) int32, last known (0.229 rpm units)
    events: tuple[LineEvent, ...]  # detected since the previous report (incl. single transactions)


class OracleMaster:
    """Master for servos ``ids`` (in joint order) on one link."""

    def __init__(
        self,
        link: Link,
        ids: Sequence[int],
        cycle_s: float,
        timeout_margin_s: float = 0.0005,
        return_delay_s: float = 0.0,
    ) -> None:
        self.link = link
        self.ids = tuple(ids)
        self.cycle_s = cycle_s
        self.margin = timeout_margin_s
        self.return_delay = return_delay_s
        self.t = 0.0
        n = len(self.ids)
        self._pos = {s: i for i, s in enumerate(self.ids)}
        # Last known goal, present position, present velocity: read-only arrays, replaced and
        # never changed in place, as reports hand them out.
        zeros = np.zeros(n, dtype=np.int32)
        zeros.flags.writeable = False
        self._state: tuple[np.ndarray, np.ndarray, np.ndarray] = (zeros, zeros, zeros)
        # Per servo: the goal written and not yet read back (None: nothing to check).
        self._none: tuple[int | None, ...] = (None,) * n
        self._pending: tuple[int | None, ...] = self._none
        self.blocked = np.zeros(n, dtype=bool)  # changed only through _set_blocked
        self._blocked_any = False
        self._hw = np.zeros(n, dtype=np.int64)
        self._hw_out: np.ndarray | None = None  # a read-only copy of _hw, until it changes
        self._temp: list[int | None] = [None] * n
        self._responding = np.zeros(n, dtype=bool)
        self._missed = np.zeros(n, dtype=np.int64)
        self._faults = {k: np.zeros(n, dtype=np.int64) for k in Detected}
        self._last: list[LineEvent | None] = [None] * n
        self._events: list[LineEvent] = []
        self._rec = np.zeros(n, dtype=[("id", "u1"), ("v", "<i4")])
        self._rec["id"] = self.ids
        self._ids_bytes = bytes(self.ids)
        self._sync_read_all = p.sync_read(STATE_ADDR, STATE_LEN, self.ids)
        self._read_wait = self._wait(n * (_STATUS_OVERHEAD + STATE_LEN), n)
        self._all_ok = np.ones(n, dtype=bool)
        self._all_ok.flags.writeable = False
        self._all_ok_bytes = bytes(n)  # every outcome _OK
        self._reads = 0
        self._sw_prefix = _ADDR_LEN.pack(STATE_ADDR, 4)

    # -- the cycle ------------------------------------------------------------------------

    def cycle(self, now: float, goals_raw: np.ndarray | None = None,
              mask: np.ndarray | None = None) -> CycleReport:
        """Sync write ``goals_raw`` (where ``mask``) then sync read the state, from ``now``."""
        t0 = now if now > self.t else self.t
        if goals_raw is not None:
            self.write_goals(goals_raw, mask, t0)
        return self.read_state(self.t, t_start=t0)

    def write_goals(self, goals_raw: np.ndarray | list[int], mask: np.ndarray | None,
                    now: float) -> None:
        """Sync write Goal Position to the masked servos that are not blocked (``goals_raw``:
        an array, or a list of ints; cast into int32 as numpy casts)."""
        ok: np.ndarray | None
        if mask is None and not self._blocked_any:
            ok = None
        else:
            ok = ~self.blocked if mask is None else mask & ~self.blocked
            if not ok.any():
                return
            if ok.all():
                ok = None
        t0 = now if now > self.t else self.t
        self.link.clear_rx()
        rec = self._rec
        rec["v"] = goals_raw
        gl: list[int] = rec["v"].tolist()
        chosen = rec if ok is None else rec[ok]
        tx = p.encode(p.BROADCAST_ID, p.Instruction.SYNC_WRITE, self._sw_prefix + chosen.tobytes())
        if ok is None:
            self._pending = tuple(gl)
        else:
            self._pending = tuple(g if o else q for g, o, q in zip(
                gl, ok.tolist(), self._pending, strict=True))
        self.t = self.link.send(tx, t0)

    def _set_blocked(self, i: int, blocked: bool) -> None:
        self.blocked[i] = blocked
        self._blocked_any = bool(self.blocked.any())

    def read_state(self, now: float, t_start: float | None = None) -> CycleReport:
        """Sync read every servo's state; detect and report faults (same cycle)."""
        t0 = now if now > self.t else self.t
        link = self.link
        link.clear_rx()
        t_tx = link.send(self._sync_read_all, t0)
        deadline = t_tx + self._read_wait
        rx, t_last = link.read_until(deadline)
        outcomes, details, data = _native.sort_status_block(rx, self._ids_bytes, STATE_LEN)
        regs = np.frombuffer(data, STATE_DT)
        self._reads += 1
        if outcomes == self._all_ok_bytes:
            ok = self._all_ok
            self.t = t_last
            # read-only views of the bytes just read
            self._state = (regs["goal"], regs["position"], regs["velocity"])
        else:
            ok = np.frombuffer(outcomes, np.uint8) == _OK
            ok.flags.writeable = False
            self.t = t_last if ok.all() else deadline
            self._missed += ~ok
            self._absorb(ok, regs)
            self._report(outcomes, details, t_tx)
        self._responding = ok
        if self._pending != self._none:
            self._check_goals(tuple(regs["goal"].tolist()), ok.tolist())
        if details != self._all_ok_bytes:  # an ERROR byte (alert bit) or an outcome detail
            self._alerts(ok, np.frombuffer(details, np.uint8))
        start = t0 if t_start is None else t_start
        if self._events:
            events, self._events = tuple(self._events), []
        else:
            events = ()
        goal, present, velocity = self._state
        return CycleReport(start, self.t, self.t - start > self.cycle_s, ok, goal, present,
                           velocity, events)

    def _alerts(self, ok: np.ndarray, errs: np.ndarray) -> None:
        alerts = ok & (errs & p.ALERT_BIT).astype(bool) & ~self.blocked
        for i in np.flatnonzero(alerts).tolist():
            self._hardware_error(i)

    def _wait(self, nbytes: int, npackets: int) -> float:
        return self.return_delay * npackets + self.link.transfer_time(nbytes) + self.margin

    def _report(self, outcomes: bytes, details: bytes, t: float) -> None:
        """Events for the servos that did not answer validly."""
        for i, (o, d) in enumerate(zip(outcomes, details, strict=True)):
            if o == _NO_RESPONSE:
                self._event(i, t, Detected.NO_RESPONSE)
            elif o == _CRC:
                self._event(i, t, Detected.CRC_ERROR)
            elif o == _FRAMING:
                self._event(i, t, Detected.FRAMING_ERROR)
            elif o == _STATUS_ERROR:
                self._event(i, t, Detected.STATUS_ERROR, f"error {d}")
            elif o == _WRONG_LENGTH:
                self._event(i, t, Detected.FRAMING_ERROR, f"{d} data bytes")

    def _absorb(self, ok: np.ndarray, regs: np.ndarray) -> None:
        """Take the state of the servos that answered."""
        goal, present, velocity = (a.copy() for a in self._state)
        goal[ok] = regs["goal"][ok]
        present[ok] = regs["position"][ok]
        velocity[ok] = regs["velocity"][ok]
        for a in (goal, present, velocity):
            a.flags.writeable = False
        self._state = (goal, present, velocity)

    def _check_goals(self, goals: tuple[int, ...], ok: list[bool]) -> None:
        """GOAL_MISMATCH for each servo read whose goal differs from the one written; those
        read are checked off, the others stay pending."""
        if goals == self._pending:  # every goal read back as written
            self._pending = self._none
            return
        pending = list(self._pending)
        for i, (g, w) in enumerate(zip(goals, self._pending, strict=True)):
            if w is None or not ok[i]:
                continue
            if g != w:
                self._event(i, self.t, Detected.GOAL_MISMATCH, f"wrote {w}, read {g}")
            pending[i] = None
        self._pending = tuple(pending)

    def _hardware_error(self, i: int) -> None:
        sid = self.ids[i]
        bits = self.read(sid, int(Addr.HARDWARE_ERROR_STATUS), 1, self.t)
        temp = self.read(sid, int(Addr.PRESENT_TEMPERATURE), 1, self.t)
        self._set_blocked(i, True)
        self._hw[i] = bits[0] if bits else -1
        self._hw_out = None
        self._temp[i] = temp[0] if temp else None
        names = "|".join(str(b.name).lower() for b in HwError if bits and bits[0] & b) or "unknown"
        self._event(i, self.t, Detected.HARDWARE_ERROR, f"{names}, {self._temp[i]} °C")

    def _event(self, i: int, t: float, kind: Detected, detail: str = "") -> None:
        ev = LineEvent(t, self.ids[i], kind, detail)
        self._events.append(ev)
        self._faults[kind][i] += 1
        self._last[i] = ev

    # -- single transactions ----------------------------------------------------------------

    def _transact(self, tx: bytes, sid: int, nparams: int, now: float) -> p.Packet | None:
        """Send ``tx`` to one servo and wait for its status (with ``nparams`` data bytes)."""
        t0 = max(now, self.t)
        self.link.clear_rx()
        t_tx = self.link.send(tx, t0)
        deadline = t_tx + self._wait(_STATUS_OVERHEAD + nparams, 1)
        rx, t_last = self.link.read_until(deadline)
        parser = p.StreamParser()
        i = self._pos.get(sid)
        for item in [*parser.feed(rx), *parser.flush()]:
            if isinstance(item, p.Packet) and item.is_status and item.servo_id == sid:
                self.t = t_last
                if item.error_number and i is not None:
                    self._event(i, t_last, Detected.STATUS_ERROR, f"error {item.error_number}")
                return item
            if isinstance(item, p.ProtocolError) and i is not None:
                kind = Detected.CRC_ERROR if isinstance(item, p.CrcError) else \
                    Detected.FRAMING_ERROR
                self._event(i, t_tx, kind, str(item))
        self.t = deadline
        if i is not None:
            self._event(i, deadline, Detected.NO_RESPONSE)
        return None

    def ping(self, sid: int, now: float) -> int | None:
        """Model number of servo ``sid``, or None if it did not answer."""
        st = self._transact(p.ping(sid), sid, 3, now)
        return int.from_bytes(st.params[:2], "little") if st and len(st.params) >= 3 else None

    def read(self, sid: int, address: int, length: int, now: float) -> bytes | None:
        st = self._transact(p.read(sid, address, length), sid, length, now)
        if st is None or st.error_number or len(st.params) != length:
            return None
        return st.params

    def write(self, sid: int, address: int, data: bytes, now: float) -> bool:
        st = self._transact(p.write(sid, address, data), sid, 0, now)
        return st is not None and not st.error_number

    def reboot(self, sid: int, now: float) -> bool:
        """Reboot servo ``sid``; on success its hardware error is cleared and writes unblocked."""
        st = self._transact(p.reboot(sid), sid, 0, now)
        if st is None or st.error_number:
            return False
        i = self._pos[sid]
        self._set_blocked(i, False)
        self._hw[i] = 0
        self._hw_out = None
        return True

    def sync_write(self, address: int, length: int, items: Sequence[tuple[int, bytes]],
                   now: float) -> None:
        self.link.clear_rx()
        self.t = self.link.send(p.sync_write(address, length, items), max(now, self.t))

    def sync_read(self, address: int, length: int, ids: Sequence[int], now: float) -> dict[
            int, bytes]:
        """Data from each servo that answered validly (others are reported as events)."""
        t0 = max(now, self.t)
        self.link.clear_rx()
        t_tx = self.link.send(p.sync_read(address, length, ids), t0)
        deadline = t_tx + self._wait(len(ids) * (_STATUS_OVERHEAD + length), len(ids))
        rx, _ = self.link.read_until(deadline)
        self.t = deadline
        out: dict[int, bytes] = {}
        parser = p.StreamParser()
        for item in [*parser.feed(rx), *parser.flush()]:
            if isinstance(item, p.Packet) and item.is_status and item.servo_id in ids and \
                    not item.error_number and len(item.params) == length:
                out.setdefault(item.servo_id, item.params)
        for sid in ids:
            if sid not in out and sid in self._pos:
                self._event(self._pos[sid], deadline, Detected.NO_RESPONSE)
        return out

    # -- health ----------------------------------------------------------------------------

    def hardware_errors(self) -> np.ndarray:
        """(n,) latched Hardware Error Status per servo (−1: alert seen, bits unreadable).

        Read-only; the same array until an error is latched or cleared (it is read every
        cycle and seldom changes)."""
        out = self._hw_out
        if out is None:
            out = self._hw_out = self._hw.copy()
            out.flags.writeable = False
        return out

    def health(self) -> tuple[ServoHealth, ...]:
        return tuple(
            ServoHealth(
                servo_id=sid,
                responding=bool(self._responding[i]),
                hardware_error=int(self._hw[i]),
                temperature_c=self._temp[i],
                writes_blocked=bool(self.blocked[i]),
                ok_reads=self._reads - int(self._missed[i]),
                faults={k.value: int(v[i]) for k, v in self._faults.items()},
                last_event=self._last[i],
            )
            for i, sid in enumerate(self.ids)
        )


# -- the link ----------------------------------------------------------------------


from actors.robovie.servoline import Reply, SimulatedServoLine
from actors.robovie.faults import Dice, FaultConfig, FaultLog, InjectedFault, InjectedKind, Injects


def _arrival(chunk: tuple[float, float, bytes]) -> float:
    return chunk[1]


class OracleLink(Injects):
    """Master ⇄ servo line link. ``send`` puts a packet on the wire; ``read_until`` collects answers."""

    def __init__(
        self,
        line: SimulatedServoLine,
        baud: int,
        faults: FaultConfig | None = None,
        dice: Dice | None = None,
        log: FaultLog | None = None,
    ) -> None:
        self.line = line
        self.baud = baud
        self._faults = faults or FaultConfig()
        self._link_faults = self._faults.link_faults  # asked once per config, not per packet
        self._dice = dice or Dice(np.random.default_rng(0))
        self.log = log if log is not None else FaultLog()
        self.free_at = 0.0
        self.stats = LinkStats()
        self._byte_s = 10.0 / baud
        # (first byte arrives, last byte arrives, bytes), sorted by arrival
        self._rx: list[tuple[float, float, bytes]] = []

    def _arm(self, faults: FaultConfig) -> None:
        self._link_faults = faults.link_faults

    def transfer_time(self, nbytes: int) -> float:
        return nbytes * self._byte_s

    def send(self, data: bytes, t: float) -> float:
        """Transmit ``data`` from the master starting at ``t`` (or when the wire is free).

        Returns the time the last byte left the master. The servos' answers are
        scheduled on the wire after it and can be collected with ``read_until``.
        """
        start = t if t > self.free_at else self.free_at
        n = len(data)
        end = start + n * self._byte_s
        self.free_at = end
        st = self.stats
        st.bytes_to_bus += n
        st.packets_to_bus += 1
        st.busy_s += end - start
        delivered = self._impair(data, end, "to_bus") if self._link_faults else data
        if delivered is not None:
            replies = self.line.receive(delivered, end, start)
            if replies:
                self._schedule(replies)
        return end

    def _schedule(self, replies: list[Reply]) -> None:
        st = self.stats
        lf = self._link_faults
        byte_s = self._byte_s
        resort = False
        for r in replies:
            r_start, data, _, late, packets = r
            if packets > 1 and lf:
                # Each packet of a block can be dropped or corrupted on its own.
                size = len(data) // packets
                parts = [Reply(r_start, data[i * size : (i + 1) * size], 0)
                         for i in range(packets)]
                self._schedule(parts)
                continue
            if late:
                # Sent after the master's time-out; the master's next flush discards it, so
                # it is not modelled as holding the wire.
                t1 = r_start + len(data) * byte_s
                self._rx.append((r_start, t1, data))
                resort = True
                continue
            start = r_start if r_start > self.free_at else self.free_at
            nbytes = len(data)
            end = start + nbytes * byte_s
            self.free_at = end
            st.bytes_to_host += nbytes
            st.packets_to_host += packets
            st.busy_s += end - start
            got = self._impair(data, end, "to_host") if lf else data
            if got is not None:
                resort = resort or bool(self._rx and self._rx[-1][1] > end)
                self._rx.append((start, end, got))
        if resort:
            self._rx.sort(key=_arrival)

    def _impair(self, data: bytes, t: float, direction: str) -> bytes | None:
        f, sid = self.faults, (data[4] if len(data) > 4 else -1,)
        if f.drop_p > 0.0 and self._dice() < f.drop_p:
            self.stats.dropped += 1
            self.log.add(InjectedFault(t, InjectedKind.DROP, sid, direction))
            return None
        if f.corrupt_p > 0.0 and self._dice() < f.corrupt_p:
            self.stats.corrupted += 1
            self.log.add(InjectedFault(t, InjectedKind.CORRUPT, sid, direction))
            return self._flip(data, f.corrupt_bits)
        return data

    def _flip(self, data: bytes, nbits: int) -> bytes:
        out = bytearray(data)
        bits: set[int] = set()
        while len(bits) < min(nbits, 8 * len(out)):
            bits.add(self._dice.integers(8 * len(out)))
        for b in bits:
            out[b // 8] ^= 1 << (b % 8)
        return bytes(out)

    def read_until(self, deadline: float) -> tuple[bytes, float]:
        """Bytes that arrived by ``deadline``, and when the last of them arrived.

        A packet still on the wire at the deadline is returned cut where the
        deadline fell (its rest is flushed with the next ``clear_rx``).
        """
        rx = self._rx
        if not rx or (rx[0][1] > deadline and rx[0][0] >= deadline):
            return b"", -1.0
        if rx[-1][1] <= deadline:
            self._rx = []
            if len(rx) == 1:
                return rx[0][2], rx[0][1]
            return b"".join(c[2] for c in rx), rx[-1][1]
        out: list[bytes] = []
        last = -1.0
        keep: list[tuple[float, float, bytes]] = []
        for t0, t1, data in rx:
            if t1 <= deadline:
                out.append(data)
                last = t1
            elif t0 < deadline:
                n = int((deadline - t0) / self._byte_s)
                out.append(data[:n])
                keep.append((deadline, t1, data[n:]))
                last = deadline
            else:
                keep.append((t0, t1, data))
        self._rx = keep
        return b"".join(out), last

    def clear_rx(self) -> int:
        """Drop whatever is waiting (late answers): the SDK's ``clearPort`` before each packet."""
        if not self._rx:
            return 0
        n = sum(len(c[2]) for c in self._rx)
        self.stats.flushed_bytes += n
        self._rx = []
        return n
