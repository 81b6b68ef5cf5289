"""Every injected fault is detected, within the line cycle it happened in, and reported."""

from __future__ import annotations

import numpy as np
import pytest

from actors.robovie import (
    Detected,
    FaultConfig,
    InjectedFault,
    InjectedKind,
    LineEvent,
    RobovieModel,
    SimulatedServoBackend,
)
from actors.robovie import protocol as p

ALL = tuple(range(1, 12))
COMM = {Detected.NO_RESPONSE, Detected.CRC_ERROR, Detected.FRAMING_ERROR,
        Detected.STATUS_ERROR, Detected.GOAL_MISMATCH}


def goals(model: RobovieModel, k: int) -> np.ndarray:
    # Every goal changes every cycle, so a lost sync write always shows in the read-back.
    lo = np.array([j.raw_limits[0] for j in model.joints])
    hi = np.array([j.raw_limits[1] for j in model.joints])
    # inside the limits: a servo refuses a goal past them (Data Limit)
    amp = np.minimum(200, (hi - lo) // 2 - 8)
    mid = (lo + hi) // 2 + np.rint(amp * np.sin(0.01 * k + np.arange(11)))
    return (mid + 7 * (k % 2)).astype(np.int32)


def concerned(fault: InjectedFault, written: tuple[int, ...]) -> tuple[int, ...]:
    if fault.servo_ids == (p.BROADCAST_ID,):
        return written if fault.detail.startswith("to_bus") else ALL
    return fault.servo_ids


def run_cycles(model: RobovieModel, faults: FaultConfig, n: int, seed: int) -> list[
        tuple[list[InjectedFault], list[LineEvent], tuple[int, ...]]]:
    backend = SimulatedServoBackend(model, FaultConfig(), seed=seed)
    backend.connect(0.0)
    backend.link.faults = backend.line.faults = faults  # inject only once connected
    master, log = backend.master, backend.fault_log
    dt = model.servo_line.cycle_s
    windows = []
    t_prev = master.t
    to_reboot: list[int] = []
    for k in range(1, n + 1):
        now = k * dt
        for sid in to_reboot:  # inside this cycle's window: its faults count here
            master.reboot(sid, now)
        written = tuple(s for s, b in zip(ALL, master.blocked, strict=True) if not b)
        rep = master.cycle(now, goals(model, k))
        assert not rep.overrun
        injected = [f for f in log.events if t_prev < f.t <= rep.t_end]
        windows.append((injected, list(rep.events), written))
        to_reboot = [e.servo_id for e in rep.events if e.kind is Detected.HARDWARE_ERROR]
        to_reboot += [s for s, b in zip(ALL, master.blocked, strict=True) if b
                      and s not in to_reboot]
        t_prev = rep.t_end
    return windows


@pytest.mark.parametrize(
    "faults",
    [
        FaultConfig(drop_p=0.01),
        FaultConfig(corrupt_p=0.01, corrupt_bits=1),
        FaultConfig(corrupt_p=0.01, corrupt_bits=3),
        FaultConfig(timeout_p=0.01),
        FaultConfig(overload_p=0.004, overheat_p=0.004),
        FaultConfig(drop_p=0.005, corrupt_p=0.005, timeout_p=0.005, overload_p=0.001,
                    overheat_p=0.001),
    ],
    ids=["drop", "corrupt1", "corrupt3", "timeout", "hardware", "mixed"],
)
def test_each_injected_fault_is_detected_in_its_cycle(model: RobovieModel,
                                                      faults: FaultConfig) -> None:
    windows = run_cycles(model, faults, 300, seed=7)
    total = sum(len(w[0]) for w in windows)
    assert total >= 10  # the run did inject faults
    for k, (injected, events, written) in enumerate(windows):
        flagged = {e.servo_id for e in events}
        hw = {e.servo_id for e in events if e.kind is Detected.HARDWARE_ERROR}
        for fault in injected:
            ids = concerned(fault, written)
            if fault.kind in (InjectedKind.OVERLOAD, InjectedKind.OVERHEAT):
                (sid,) = ids
                # Seen in this cycle's status, unless that status itself was lost: then next.
                later = {e.servo_id for e in windows[k + 1][1]} if k + 1 < len(windows) else hw
                assert sid in hw or (sid in flagged and sid in later), (k, fault, events)
            else:
                assert flagged & set(ids), (k, fault, events)
        # And nothing is reported that was not injected (no false alarms): every servo
        # flagged is concerned by a fault of this window (or a hardware one of the last).
        prev = windows[k - 1][0] if k else []
        may = {s for f in injected for s in concerned(f, written)}
        may |= {s for f in prev if f.kind in (InjectedKind.OVERLOAD, InjectedKind.OVERHEAT)
                for s in f.servo_ids}
        assert flagged <= may, (k, injected, events)


def test_kinds_are_reported_as_what_they_are(model: RobovieModel) -> None:
    drops = run_cycles(model, FaultConfig(timeout_p=0.02), 100, seed=3)
    kinds = {e.kind for _, events, _ in drops for e in events}
    assert kinds == {Detected.NO_RESPONSE}
    hw = run_cycles(model, FaultConfig(overheat_p=0.005), 200, seed=3)
    details = [e.detail for _, events, _ in hw for e in events]
    assert details and all("overheating" in d and "85" in d for d in details)


def test_health_record_and_no_writes_until_reboot(model: RobovieModel) -> None:
    backend = SimulatedServoBackend(model, FaultConfig(), seed=1)
    backend.connect(0.0)
    master = backend.master
    backend.line.bank.raise_hw_error(4, __import__("actors.robovie").robovie.HwError.OVERLOAD)
    rep = master.cycle(0.005, goals(model, 1))
    (ev,) = rep.events
    assert ev.kind is Detected.HARDWARE_ERROR and ev.servo_id == 5 and "overload" in ev.detail
    h = master.health()[4]
    assert h.writes_blocked and h.hardware_error == 0x20 and h.temperature_c == 35
    assert h.faults["hardware_error"] == 1 and h.last_event == ev
    # The goal register of the faulted servo no longer changes, the others do.
    bank = backend.line.bank
    before = bank.register(116)
    master.cycle(0.010, goals(model, 2))
    after = bank.register(116)
    assert after[4] == before[4] and np.all(np.delete(after != before, 4))
    assert master.reboot(5, 0.015)
    assert not master.health()[4].writes_blocked
    master.cycle(0.020, goals(model, 3))
    assert bank.register(116)[4] == goals(model, 3)[4]
