"""The native line master and link against the plain-Python oracle (``oracle_master``): the
same reports, events, health and link counters, cycle by cycle, with and without injected
faults (the shared dice must be drawn in the same order), for goals that are NaN, inf,
huge or out of range, masks, and read windows of garbage bytes."""

from __future__ import annotations

import dataclasses
import math
import os
import warnings
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from actors.robovie import (
    FaultConfig,
    FaultLog,
    LineMaster,
    RobovieModel,
    SerialLink,
    ServoBank,
    SimulatedServoLine,
)
from actors.robovie.faults import Dice
from actors.robovie.servo import Addr, servo_params

from . import oracle_master as ref

EXAMPLES = int(os.environ.get("EICA_HYPOTHESIS_EXAMPLES", "40"))
MODEL = RobovieModel.load()


def _pair(faults: FaultConfig, seed: int) -> tuple[tuple[Any, ...], tuple[Any, ...]]:
    """(native master, link, log), (oracle master, link, log) on two identical buses."""
    out = []
    for link_type, master_type in ((SerialLink, LineMaster), (ref.OracleLink, ref.OracleMaster)):
        dice = Dice(np.random.default_rng(seed))
        log = FaultLog()
        line = MODEL.servo_line
        bank = ServoBank([servo_params(j, 0.0, line.return_delay_s) for j in MODEL.joints],
                         line.cycle_s)
        bus = SimulatedServoLine(bank, MODEL.servo_line.cycle_s, faults, dice, log)
        link = link_type(bus, MODEL.servo_line.baud, faults, dice, log)
        master = master_type(link, MODEL.servo_ids, MODEL.servo_line.cycle_s,
                             MODEL.servo_line.timeout_margin_s, MODEL.servo_line.return_delay_s)
        out.append((master, link, log))
    return out[0], out[1]


def _events(evs: Any) -> list[tuple[float, int, str, str]]:
    return [(e.t, e.servo_id, e.kind.value, e.detail) for e in evs]


def _report(r: Any) -> tuple[Any, ...]:
    return (r.t_start, r.t_end, r.overrun, r.fresh.tolist(), r.goal_raw.tolist(),
            r.present_raw.tolist(), r.velocity_raw.tolist(), _events(r.events))


def _health(m: Any) -> list[tuple[Any, ...]]:
    return [(h.servo_id, h.responding, h.hardware_error, h.temperature_c, h.writes_blocked,
             h.ok_reads, dict(h.faults),
             None if h.last_event is None else _events([h.last_event])[0])
            for h in m.health()]


def _same_state(native: tuple[Any, ...], oracle: tuple[Any, ...]) -> None:
    (m, link, log), (om, olink, olog) = native, oracle
    assert m.t == om.t
    assert _health(m) == _health(om)
    assert m.hardware_errors().tolist() == om.hardware_errors().tolist()
    assert m.blocked.tolist() == om.blocked.tolist()
    assert dataclasses.astuple(link.stats) == dataclasses.astuple(olink.stats)
    assert log.events == olog.events


def _goals(k: int) -> np.ndarray:
    lo = np.array([j.raw_limits[0] for j in MODEL.joints])
    hi = np.array([j.raw_limits[1] for j in MODEL.joints])
    mid = (lo + hi) // 2 + np.rint(150 * np.sin(0.02 * k + np.arange(11)))
    return (mid + 7 * (k % 2)).astype(np.int32)


@pytest.mark.parametrize("faults", [
    FaultConfig(),
    FaultConfig(drop_p=0.02, corrupt_p=0.02, corrupt_bits=2, timeout_p=0.02,
                overload_p=0.002, overheat_p=0.002),
], ids=["clean", "faults"])
def test_cycles_match_the_oracle(faults: FaultConfig) -> None:
    native, oracle = _pair(faults, seed=5)
    assert native[0].ping(1, 0.0) == oracle[0].ping(1, 0.0) == MODEL.joints[0].model_number
    dt = MODEL.servo_line.cycle_s
    for k in range(1, 400):
        mask = None if k % 7 else np.arange(11) % 2 == 0
        reports = []
        for m, _, _ in (native, oracle):
            for sid in [s for s, b in zip(MODEL.servo_ids, m.blocked.tolist(), strict=True)
                        if b]:
                m.reboot(sid, k * dt)
            reports.append(_report(m.cycle(k * dt, _goals(k), mask)))
        assert reports[0] == reports[1], k
    _same_state(native, oracle)
    kinds = {f.kind for f in native[2].events}
    assert faults == FaultConfig() or len(kinds) == 5  # every kind was injected and matched


_GOAL = (st.integers(-2**31, 2**31 - 1) | st.floats(allow_nan=True, allow_infinity=True)
         | st.sampled_from([0, 4095, -1, 2**31 - 1, -2**31, 1e300, -1e300]))


@settings(max_examples=EXAMPLES, deadline=None)
@given(st.lists(st.lists(_GOAL, min_size=11, max_size=11), min_size=1, max_size=6),
       st.lists(st.booleans(), min_size=11, max_size=11))
def test_any_goals_match_the_oracle(rows: list[list[float]], mask: list[bool]) -> None:
    native, oracle = _pair(FaultConfig(), seed=0)
    for k, row in enumerate(rows):
        goals = np.array(row, dtype=float)
        got = []
        for m, _, _ in (native, oracle):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RuntimeWarning)  # NaN → int32, as numpy casts
                got.append(_report(m.cycle((k + 1) * MODEL.servo_line.cycle_s, goals,
                                           np.array(mask) if k % 2 else None)))
        assert got[0] == got[1]
    _same_state(native, oracle)


class _Wire:
    """A link whose read windows hold the given bytes (garbage, truncated or good packets)."""

    def __init__(self, windows: list[bytes]) -> None:
        self.windows, self.t = list(windows), 0.0

    def send(self, data: bytes, t: float) -> float:
        self.t = t + len(data) * 1e-5
        return self.t

    def read_until(self, deadline: float) -> tuple[bytes, float]:
        data = self.windows.pop(0) if self.windows else b""
        return data, (-1.0 if not data else min(deadline, self.t + len(data) * 1e-5))

    def clear_rx(self) -> int:
        return 0

    def transfer_time(self, nbytes: int) -> float:
        return nbytes * 1e-5


def _status(sid: int, err: int, params: bytes) -> bytes:
    from actors.robovie import protocol as p
    return p.encode_status(sid, err, params)


_WINDOW = st.one_of(
    st.binary(max_size=200),
    st.lists(st.tuples(st.integers(0, 12), st.sampled_from([0, 0x80, 1, 7]),
                       st.binary(min_size=0, max_size=22)), max_size=12).map(
        lambda ps: b"".join(_status(s, e, d) for s, e, d in ps)),
    st.lists(st.integers(1, 11), max_size=11).map(
        lambda ids: b"".join(_status(s, 0, bytes(range(20))) for s in ids)),
)


@settings(max_examples=EXAMPLES, deadline=None)
@given(st.lists(_WINDOW, min_size=1, max_size=8), st.integers(0, 3))
def test_any_read_window_matches_the_oracle(windows: list[bytes], cut: int) -> None:
    ids = list(range(1, 12))
    masters = [LineMaster(_Wire(windows), ids, 0.005), ref.OracleMaster(_Wire(windows), ids, 0.005)]
    for k in range(len(windows)):
        now = k * 0.005
        got = [_report(m.read_state(now)) for m in masters]
        assert got[0] == got[1]
        got_ping = [m.ping(1 + cut, now) for m in masters]
        assert got_ping[0] == got_ping[1]
    assert _health(masters[0]) == _health(masters[1])


def test_an_empty_bus_matches_the_oracle() -> None:
    masters = [LineMaster(_Wire([]), [], 0.005), ref.OracleMaster(_Wire([]), [], 0.005)]
    got = [_report(m.cycle(0.0, np.zeros(0, dtype=np.int32))) for m in masters]
    assert got[0] == got[1]


def test_sync_read_write_and_single_transactions_match_the_oracle() -> None:
    native, oracle = _pair(FaultConfig(), seed=0)
    outs = []
    for m, _, _ in (native, oracle):
        m.sync_write(int(Addr.LED), 1, [(1, b"\x01"), (2, b"\x01")], 0.0)
        got = m.sync_read(int(Addr.LED), 1, [1, 2, 3, 40], m.t)
        wrote = m.write(1, int(Addr.MAX_POSITION_LIMIT), b"\x00\x10\x00\x00", m.t)
        read = m.read(40, int(Addr.ID), 1, m.t)
        rebooted = m.reboot(40, m.t)  # not on the servo line: no answer, False (no KeyError)
        outs.append((got, wrote, read, rebooted, m.t, _events(m.read_state(m.t).events)))
    assert outs[0] == outs[1]
    assert outs[0][3] is False and not math.isnan(outs[0][4])
