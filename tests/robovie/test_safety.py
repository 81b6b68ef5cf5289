from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from actors.robovie import Mode, RobovieModel, SafetyGovernor
from actors.robovie.safety import Targets

DT = 0.005


@dataclass
class Measured:
    positions: np.ndarray
    hardware_error: np.ndarray


def run(gov: SafetyGovernor, t0: float, t1: float, **cmd: object) -> list[Targets]:
    out = []
    n = round((t1 - t0) / DT)
    for k in range(1, n + 1):
        out.append(gov.step(t0 + k * DT, **cmd))  # type: ignore[arg-type]
    return out


def test_tracks_a_target_and_settles_exactly(model: RobovieModel) -> None:
    gov = SafetyGovernor(model)
    out = [gov.step(k * DT, integrated={"neck_yaw": 0.8, "neck_pitch": 9.0}) for k in range(200)]
    last = out[-1]
    assert last.mode is Mode.TRACKING
    assert last.positions[0] == pytest.approx(0.8, abs=1e-9)
    assert last.positions[1] == pytest.approx(model.joint("neck_pitch").max_pos)  # clamped
    assert gov.stats.clamped >= 1
    assert np.abs(last.velocities).max() == pytest.approx(0.0, abs=1e-9)


def test_bad_commands_are_rejected_whole_and_counted(model: RobovieModel) -> None:
    gov = SafetyGovernor(model)
    bad: list[object] = [
        {"neck_yaw": math.nan}, {"neck_yaw": math.inf}, {"neck_yaw": -math.inf},
        {"nek_yaw": 0.1}, {"neck_yaw": 0.2, "bogus": 0.1}, {"neck_yaw": "0.1"},
        {"neck_yaw": True}, [("neck_yaw", 0.1)], {3: 0.1},
    ]
    for cmd in bad:
        assert not gov.command(0.0, cmd)
    assert not gov.reflex(0.0, {"neck_yaw": 0.1}, hold_s=math.nan)
    assert gov.stats.accepted == 0
    assert gov.stats.rejected == {"non_finite": 3, "unknown_joint": 3, "not_a_number": 2,
                                  "malformed": 1, "bad_hold": 1}
    out = run(gov, 0.0, 0.5)
    assert np.all(out[-1].positions == 0.0)  # nothing moved


def test_watchdog_holds_after_200_ms_without_a_fresh_command(model: RobovieModel) -> None:
    gov = SafetyGovernor(model, watchdog_s=0.2)
    gov.step(0.0, integrated={"neck_yaw": 1.5})
    out = run(gov, 0.0, 0.2)
    assert all(o.mode is Mode.TRACKING for o in out)
    assert out[-1].velocities[0] > 0.5
    trip = gov.step(0.2 + DT)
    assert trip.mode is Mode.HOLD_WATCHDOG and gov.stats.watchdog_trips == 1
    # It brakes at the acceleration limit from the very first held cycle and then stays.
    amax = model.joint("neck_yaw").max_acc
    assert trip.velocities[0] == pytest.approx(out[-1].velocities[0] - amax * DT)
    held = run(gov, 0.2 + DT, 0.6)
    assert held[-1].velocities[0] == 0.0
    assert held[-1].positions[0] == held[-2].positions[0] < 1.5
    # A fresh command resumes.
    resumed = gov.step(0.6 + DT, integrated={"neck_yaw": 1.5})
    assert resumed.mode is Mode.TRACKING and resumed.velocities[0] > 0


@pytest.mark.parametrize("mode", ["hold", "torque_off"])
def test_estop_is_latched_and_reset_causes_no_motion(model: RobovieModel, mode: str) -> None:
    gov = SafetyGovernor(model, estop_mode=mode)
    run(gov, 0.0, 0.1, integrated={"neck_yaw": 1.5, "l_elbow_bend": -1.0})
    gov.estop(0.1)
    first = gov.step(0.1 + DT)  # the next line cycle
    assert first.mode is (Mode.ESTOP_HOLD if mode == "hold" else Mode.ESTOP_TORQUE_OFF)
    assert first.torque_on is (mode == "hold")
    # Commands on both paths are refused while latched; time does not release it.
    assert not gov.command(0.2, {"neck_yaw": 0.0})
    assert not gov.reflex(0.2, {"neck_yaw": 0.0}, 1.0)
    out = run(gov, 0.1 + DT, 2.0)
    assert all(o.mode is first.mode for o in out)
    assert out[-1].velocities[0] == 0.0
    # Reset at the measured positions: the output is exactly there, and stays there.
    measured = out[-1].positions + 0.01
    gov.reset(2.0, measured)
    after = run(gov, 2.0, 2.5)
    assert after[0].restarted == model.names
    assert after[0].mode is Mode.HOLD_WATCHDOG and after[0].torque_on
    for o in after:
        assert np.array_equal(o.positions, np.minimum(np.maximum(measured, gov.lo), gov.hi))
        assert np.all(o.velocities == 0.0)


def test_commander_lost_holds_until_restored(model: RobovieModel) -> None:
    gov = SafetyGovernor(model)
    run(gov, 0.0, 0.05, integrated={"neck_yaw": 1.0})
    gov.commander_lost(0.05)
    assert gov.step(0.05 + DT).mode is Mode.HOLD_COMMANDER_LOST
    assert not gov.command(0.06, {"neck_yaw": 1.0})
    out = run(gov, 0.05 + DT, 0.5)
    assert out[-1].velocities[0] == 0.0 and out[-1].mode is Mode.HOLD_COMMANDER_LOST
    gov.commander_restored(0.5)
    assert gov.command(0.5, {"neck_yaw": 1.0})
    assert gov.step(0.5 + DT).mode is Mode.TRACKING


def test_reflex_wins_on_its_joints_while_its_hold_lasts(model: RobovieModel) -> None:
    gov = SafetyGovernor(model)
    cmd = {"neck_yaw": 0.5, "neck_pitch": 0.1}
    run(gov, 0.0, 0.5, integrated=cmd)
    gov.reflex(0.5, {"neck_yaw": -0.5}, hold_s=0.4)
    during = run(gov, 0.5, 0.9, integrated=cmd)  # the hold ends at 0.9: the last step is free
    assert during[-2].positions[0] == pytest.approx(-0.5)
    assert during[-2].positions[1] == pytest.approx(0.1)  # not named by the reflex
    assert during[-1].velocities[0] > 0  # turning back to the integrated target
    after = run(gov, 0.9, 1.6, integrated=cmd)
    assert after[-1].positions[0] == pytest.approx(0.5)


def test_a_servo_with_a_hardware_error_is_masked_until_rebooted(model: RobovieModel) -> None:
    gov = SafetyGovernor(model)
    err = np.zeros(11, dtype=np.int64)
    pos = np.zeros(11)
    gov.step(0.0, integrated={"neck_yaw": 1.0}, measured=Measured(pos, err))
    err[0] = 0x20  # overload
    out = gov.step(DT, integrated={"neck_yaw": 1.0}, measured=Measured(pos, err))
    assert not out.write_mask[0] and out.write_mask[1:].all()
    err[0] = 0
    pos[0] = 0.05  # where the rebooted servo actually is
    back = gov.step(2 * DT, integrated={"neck_yaw": 1.0}, measured=Measured(pos, err))
    assert back.write_mask.all() and back.restarted == ("neck_yaw",)
    assert back.positions[0] == 0.05 and back.velocities[0] == 0.0


def test_steps_shorter_than_min_dt_and_backwards_time_do_not_move(model: RobovieModel) -> None:
    gov = SafetyGovernor(model)
    a = gov.step(0.0, integrated={"neck_yaw": 1.0})
    b = gov.step(0.1)
    c = gov.step(0.1 + 1e-6)
    d = gov.step(0.05)
    assert np.array_equal(b.positions, c.positions) and np.array_equal(c.positions, d.positions)
    assert a.positions[0] == 0.0 < b.positions[0]
