"""The simulated servo bus: servos that answer Protocol 2.0 packets and step at a fixed cycle.

``SimulatedBus.receive(data, t)`` is what the servos do with bytes that reach them
at time ``t``: first the bank is stepped, in whole cycles of ``cycle_s``, up to
``t`` (so every packet sees the state of the last bus step), then each complete
packet is executed and the status packets to send back are returned with the
time each servo starts sending. Packets that fail their CRC are dropped as a
real servo does, except that a unicast one gets a CRC-error status.

Fault injection here: a status packet can be late (``timeout_p``: the servo
answers after any master's time-out) and a servo can raise an overload or
overheating hardware error at a bus step (``overload_p``, ``overheat_p``).
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Sequence
from typing import NamedTuple

import numpy as np

from . import protocol as p
from .faults import Dice, FaultConfig, FaultLog, InjectedFault, InjectedKind
from .servo import TABLE_SIZE, AccessError, Addr, HwError, ServoBank

LATE_S = 0.050  # how late a "timed-out" servo answers: beyond any sane master time-out
# A servo drops a half-received packet when the line stays idle this long (the firmware's
# receive time-out; modelling choice, shorter than the idle gap between bus cycles), so a
# corrupted length field cannot make it swallow the packets of the following cycles.
RX_IDLE_TIMEOUT_S = 0.001
_ADDR_LEN = struct.Struct("<HH")
_U16 = struct.Struct("<H")
_CRC = p.crc16_fast
_WRITABLE_RAM = (112, 120)  # sync writes inside this range take the vectorised path
_HDR3 = b"\xff\xff\xfd"
_SYNC_CACHE_SIZE = 64  # distinct sync-read requests kept prepared
_HW_ERROR = int(Addr.HARDWARE_ERROR_STATUS)


class Reply(NamedTuple):
    """Status bytes a servo sends (a NamedTuple: one or two are built every bus cycle)."""

    start: float  # earliest time the servo starts sending
    data: bytes
    servo_id: int
    late: bool = False  # a timed-out answer: arrives after the master gave up
    packets: int = 1  # > 1: ``packets`` equal-sized packets from consecutive servos, back to back


class SimulatedBus:
    """Servos on one half-duplex bus, stepped every ``cycle_s`` seconds of bus time."""

    def __init__(
        self,
        bank: ServoBank,
        cycle_s: float,
        return_delay_s: float = 0.0,
        faults: FaultConfig | None = None,
        dice: Dice | None = None,
        log: FaultLog | None = None,
    ) -> None:
        self.bank = bank
        self.cycle_s = cycle_s
        self.return_delay_s = return_delay_s
        self.faults = faults or FaultConfig()
        self._dice = dice or Dice(np.random.default_rng(0))
        self.log = log if log is not None else FaultLog()
        self.steps = 0
        self.next_step_t = 0.0
        self._parser = p.StreamParser()
        self._rx_end = 0.0
        self._row_of = np.full(256, -1, dtype=np.int64)
        self._row_of[bank.ids] = np.arange(len(bank))
        self.packets_in = 0
        self.bad_packets_in = 0
        self._sync_cache: dict[bytes, _SyncBlock] = {}  # by sync read parameters
        self._decoded: dict[bytes, tuple[p.Packet]] = {}  # whole requests seen (``_packets``)
        self._all_ids = bytes(bank.ids.tolist())
        self._handlers: dict[int, Callable[[p.Packet], list[tuple[int, bytes]] | Reply]] = {
            p.Instruction.PING: self._ping,
            p.Instruction.READ: self._read,
            p.Instruction.WRITE: self._write,
            p.Instruction.REBOOT: self._reboot,
            p.Instruction.SYNC_READ: self._sync_read,
            p.Instruction.SYNC_WRITE: self._sync_write,
        }

    # -- time ---------------------------------------------------------------------------

    def advance_to(self, t: float) -> None:
        """Run every bus step due at or before ``t``."""
        f = self.faults
        if f.overload_p <= 0.0 and f.overheat_p <= 0.0:
            # No fault can be injected between steps: step the bank in one go.
            due = 0
            while self.next_step_t <= t:
                due += 1
                self.steps += 1
                self.next_step_t = self.steps * self.cycle_s
            self.bank.step_n(self.cycle_s, due)
            return
        while self.next_step_t <= t:
            self.bank.step(self.cycle_s)
            self._inject_hw_faults(self.next_step_t)
            self.steps += 1
            self.next_step_t = self.steps * self.cycle_s

    def _inject_hw_faults(self, t: float) -> None:
        f = self.faults
        if f.overload_p <= 0.0 and f.overheat_p <= 0.0:
            return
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
        if self.next_step_t <= t:
            self.advance_to(t)
        parser = self._parser
        buffered = parser.pending
        if buffered and (t if t_first is None else t_first) - self._rx_end > RX_IDLE_TIMEOUT_S:
            parser.flush()  # the half packet times out
            self.bad_packets_in += 1
            buffered = 0
        self._rx_end = t
        replies: list[Reply] = []
        start = t + self.return_delay_s
        for item in self._packets(data, buffered):
            if isinstance(item, p.ProtocolError):
                self.bad_packets_in += 1
                replies.extend(self._crc_reply(item, start))
                continue
            self.packets_in += 1
            if item.instruction == p.STATUS:
                continue  # another device's answer: servos ignore it
            handler = self._handlers.get(item.instruction)
            out = handler(item) if handler else self._unknown(item)
            if isinstance(out, Reply):
                replies.append(Reply(start + out.start, out.data, out.servo_id, False,
                                     out.packets))
                continue
            for sid, pkt in out:
                replies.append(self._maybe_late(Reply(start, pkt, sid)))
        return replies

    def _packets(self, data: bytes, buffered: int) -> Sequence[p.Packet | p.ProtocolError]:
        # One whole packet and nothing buffered (the usual case): skip the stream search.
        n = len(data)
        if not buffered and n >= 10 and n == 7 + (data[5] | data[6] << 8) and \
                data.startswith(p.HEADER) and n <= 7 + p.MAX_LENGTH:
            # A request the bus decoded before decodes the same (a packet is a function of
            # its bytes, CRC check included): the sync read comes every cycle. Writes carry
            # new values each time, so they are not kept.
            known = self._decoded.get(data)
            if known is not None:
                return known
            try:
                pkt = p.decode_framed(data, data[4], n - 7)
            except p.ProtocolError:
                pass  # let the parser count and classify it
            else:
                if pkt.instruction != p.Instruction.SYNC_WRITE:
                    if len(self._decoded) >= _SYNC_CACHE_SIZE:
                        self._decoded.clear()  # arbitrary requests cannot grow it unbounded
                    self._decoded[data] = (pkt,)
                return (pkt,)
        return self._parser.feed(data)

    def _maybe_late(self, reply: Reply) -> Reply:
        if self.faults.timeout_p > 0.0 and self._dice() < self.faults.timeout_p:
            self.log.add(InjectedFault(reply.start, InjectedKind.TIMEOUT, (reply.servo_id,)))
            return Reply(reply.start + LATE_S, reply.data, reply.servo_id, late=True)
        return reply

    def _crc_reply(self, err: p.ProtocolError, start: float) -> list[Reply]:
        sid = err.servo_id
        if isinstance(err, p.CrcError) and sid is not None and self._row_of[sid] >= 0:
            return [Reply(start, p.encode_status(sid, self._error_byte(sid, p.StatusError.CRC)),
                          sid)]
        return []

    def _error_byte(self, sid: int, number: int = 0) -> int:
        alert = p.ALERT_BIT if self.bank.hw_error(int(self._row_of[sid])) else 0
        return alert | number

    def _targets(self, pkt: p.Packet) -> list[int]:
        if pkt.servo_id == p.BROADCAST_ID:
            return [int(s) for s in self.bank.ids]
        return [pkt.servo_id] if self._row_of[pkt.servo_id] >= 0 else []

    def _unknown(self, pkt: p.Packet) -> list[tuple[int, bytes]]:
        if pkt.servo_id == p.BROADCAST_ID:
            return []
        return [(s, p.encode_status(s, self._error_byte(s, p.StatusError.INSTRUCTION)))
                for s in self._targets(pkt)]

    def _ping(self, pkt: p.Packet) -> list[tuple[int, bytes]]:
        out = []
        for s in self._targets(pkt):
            info = self.bank.read(int(self._row_of[s]), 0, 2) + bytes(self.bank.read(
                int(self._row_of[s]), 6, 1))
            out.append((s, p.encode_status(s, self._error_byte(s), info)))
        return out

    def _read(self, pkt: p.Packet) -> list[tuple[int, bytes]]:
        if len(pkt.params) != 4 or pkt.servo_id == p.BROADCAST_ID:
            return self._status_all(pkt, p.StatusError.DATA_LENGTH)
        addr, length = _ADDR_LEN.unpack(pkt.params)
        out = []
        for s in self._targets(pkt):
            try:
                data = self.bank.read(int(self._row_of[s]), addr, length)
            except AccessError:
                out.append((s, p.encode_status(s, self._error_byte(s, p.StatusError.ACCESS))))
                continue
            out.append((s, p.encode_status(s, self._error_byte(s), data)))
        return out

    def _write(self, pkt: p.Packet) -> list[tuple[int, bytes]]:
        if len(pkt.params) < 3:
            return self._status_all(pkt, p.StatusError.DATA_LENGTH)
        addr = _U16.unpack(pkt.params[:2])[0]
        out = []
        for s in self._targets(pkt):
            try:
                self.bank.write(int(self._row_of[s]), addr, pkt.params[2:])
                number = 0
            except AccessError:
                number = p.StatusError.ACCESS
            out.append((s, p.encode_status(s, self._error_byte(s, number))))
        return [] if pkt.servo_id == p.BROADCAST_ID else out

    def _reboot(self, pkt: p.Packet) -> list[tuple[int, bytes]]:
        out = []
        for s in self._targets(pkt):
            self.bank.reboot(int(self._row_of[s]))
            out.append((s, p.encode_status(s, self._error_byte(s))))
        return [] if pkt.servo_id == p.BROADCAST_ID else out

    def _status_all(self, pkt: p.Packet, number: int) -> list[tuple[int, bytes]]:
        if pkt.servo_id == p.BROADCAST_ID:
            return []
        return [(s, p.encode_status(s, self._error_byte(s, number))) for s in self._targets(pkt)]

    def _sync_write(self, pkt: p.Packet) -> list[tuple[int, bytes]]:
        params = pkt.params
        if len(params) < 4:
            return []
        addr, length = _ADDR_LEN.unpack_from(params)
        if length == 0 or (len(params) - 4) % (length + 1):
            return []  # malformed: a real servo ignores it (no status for broadcasts)
        ram = _WRITABLE_RAM[0] <= addr and addr + length <= _WRITABLE_RAM[1]
        if ram and params[4 :: length + 1] == self._all_ids:
            self.bank.write_all(addr, length, params[4:])  # every servo, in bank order
            return []
        recs = np.frombuffer(params, dtype=np.uint8, offset=4).reshape(-1, length + 1)
        rows = self._row_of[recs[:, 0]]
        ours = rows >= 0
        if ram:
            self.bank.write_rows(rows[ours], addr, recs[ours, 1:])
            return []
        for row, rec in zip(rows[ours].tolist(), recs[ours], strict=True):
            try:
                self.bank.write(row, addr, rec[1:].tobytes())
            except AccessError:
                continue  # no status packet to report it in
        return []

    def _sync_read(self, pkt: p.Packet) -> list[tuple[int, bytes]] | Reply:
        params = pkt.params
        block = self._sync_cache.get(params)  # the same request every cycle
        if block is None:
            if len(params) < 5:
                return []
            addr, length = _ADDR_LEN.unpack_from(params)
            if addr + length > TABLE_SIZE:
                return []
            block = self._sync_block(params, addr, length)
        if not block.sids:
            return []
        return self._status_block(block)

    def _sync_block(self, params: bytes, addr: int, length: int) -> _SyncBlock:
        """The prepared request for sync read parameters ``params`` (address, length, IDs)."""
        if len(self._sync_cache) >= _SYNC_CACHE_SIZE:
            self._sync_cache.clear()  # arbitrary requests cannot grow it without bound
        block = _SyncBlock(bytes(s for s in params[4:] if self._row_of[s] >= 0), addr, length,
                           self._row_of)
        self._sync_cache[params] = block
        return block

    def _status_block(self, block: _SyncBlock) -> list[tuple[int, bytes]] | Reply:
        """All status packets of a sync read, framed at once from the control-table bytes.

        Each packet's CRC continues from the precomputed CRC of its fixed head (header, ID,
        LEN, INST, ERROR = 0). A servo with an alert, or data that needs byte stuffing, is
        encoded on its own; with time-outs injected, or a stuffed (longer) packet, each
        packet travels on its own (each can be late).
        """
        buf = self.bank.buf
        datas = block.gather(buf)
        crcs = block.crcs(datas)
        raw = block.pack(datas, crcs)
        k = len(block.sids)
        if raw.count(_HDR3) != k or self.bank.any_hw_error:
            # Some packet may need stuffing (or stale matches across fields), or an alert bit.
            packets = []
            equal = True
            size = len(raw) // k
            for i, (sid, b, d) in enumerate(zip(block.sids, block.bases, datas, strict=True)):
                err = p.ALERT_BIT if buf[b + _HW_ERROR] else 0
                if err or _HDR3 in d:
                    pkt = p.encode_status(sid, err, d)
                    equal = equal and len(pkt) == size
                    packets.append(pkt)
                else:
                    packets.append(raw[i * size : (i + 1) * size])
            if not equal or self.faults.timeout_p > 0.0:
                return list(zip(block.sids, packets, strict=True))
            raw = b"".join(packets)
        elif self.faults.timeout_p > 0.0:
            size = len(raw) // k
            return [(s, raw[i * size : (i + 1) * size]) for i, s in enumerate(block.sids)]
        return Reply(0.0, raw, block.sids[0], packets=k)


class _SyncBlock:
    """A sync read request as the servos see it, prepared once (the same one comes every
    cycle): our servos in request order, where their data is, their status heads."""

    def __init__(self, sids: bytes, addr: int, length: int, row_of: np.ndarray) -> None:
        self.sids = sids
        self.bases = [int(row_of[s]) * TABLE_SIZE for s in sids]  # each servo's table
        self.offsets = [b + addr for b in self.bases]
        plen = length + 4  # INST + ERROR + data + CRC
        heads = [bytes([*p.HEADER, s, plen & 0xFF, plen >> 8, p.STATUS, 0]) for s in sids]
        self.crcs = p.PacketCrcs([_CRC(h) for h in heads])
        self._length = length
        # One struct call frames all packets: head, data, CRC per servo.
        self._frame = struct.Struct("<" + f"9s{length}sH" * len(sids)).pack
        self._args: list[bytes | int] = [x for h in heads for x in (h, b"", 0)]
        # One struct call reads everyone's data when the servos come in table order.
        rising = all(a < b for a, b in zip(self.offsets, self.offsets[1:], strict=False))
        self._read: Callable[[bytearray], tuple[bytes, ...]] | None = None
        if rising and sids:
            fmt, at = "<", 0
            for o in self.offsets:
                fmt += f"{o - at}x{length}s"
                at = o + length
            self._read = struct.Struct(fmt).unpack_from

    def gather(self, buf: bytearray) -> tuple[bytes, ...]:
        if self._read is not None:
            return self._read(buf)
        n = self._length
        return tuple(bytes(buf[o : o + n]) for o in self.offsets)

    def pack(self, datas: tuple[bytes, ...], crcs: list[int]) -> bytes:
        args = self._args
        args[1::3] = datas
        args[2::3] = crcs
        return self._frame(*args)
