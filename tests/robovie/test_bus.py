from __future__ import annotations

import math

import numpy as np
import pytest

from actors.robovie import (
    Addr,
    HwError,
    LineMaster,
    RobovieModel,
    SerialLink,
    SimulatedServo,
    SimulatedServoLine,
)
from actors.robovie import protocol as p
from actors.robovie.protocol import StatusError
from actors.robovie.servo import ServoBank, servo_params


def make(model: RobovieModel, baud: int | None = None) -> tuple[ServoBank, SerialLink, LineMaster]:
    bank = ServoBank([servo_params(j) for j in model.joints])
    bus = SimulatedServoLine(bank, model.servo_line.cycle_s)
    link = SerialLink(bus, baud or model.servo_line.baud)
    return bank, link, LineMaster(link, model.servo_ids, model.servo_line.cycle_s,
                                 model.servo_line.timeout_margin_s)


def test_control_table_identity(model: RobovieModel) -> None:
    bank, _, master = make(model)
    servo = SimulatedServo(bank, 0)
    assert servo.read_int(Addr.MODEL_NUMBER, 2) == 1020 and servo.servo_id == 1
    assert servo.read_int(Addr.PRESENT_TEMPERATURE, 1) == 35
    assert master.ping(4, 0.0) == 1120
    assert master.read(1, int(Addr.ID), 1, master.t) == b"\x01"


def test_servo_follows_with_rate_limit_and_lag(model: RobovieModel) -> None:
    bank, _, master = make(model)
    joint = model.joint("neck_yaw")
    assert master.write(1, int(Addr.TORQUE_ENABLE), b"\x01", 0.0)
    goal = joint.to_raw(1.0)
    assert master.write(1, int(Addr.GOAL_POSITION), goal.to_bytes(4, "little"), master.t)
    servo = SimulatedServo(bank, 0)
    dt = model.servo_line.cycle_s
    positions = []
    for k in range(1, 200):
        bank.step(dt)
        positions.append(joint.from_raw(servo.present_position))
        if k == 1:
            # Rate limit: one step moves at most servo_speed·dt (plus a count of rounding).
            assert positions[0] <= joint.servo_speed * dt + 2e-3
    speeds = np.diff(positions) / dt
    assert speeds.max() <= joint.servo_speed * 1.01 + 0.5
    assert positions[-1] == pytest.approx(1.0, abs=2e-3)
    # The lag: approaching the goal, the error shrinks by exp(-dt/tau) per step.
    err = 1.0 - np.array(positions)
    tail = err[(err > 0.05) & (err < 0.2)]
    ratio = np.median(tail[1:] / tail[:-1])
    assert ratio == pytest.approx(math.exp(-dt / joint.lag_tau_s), abs=0.05)


def test_no_motion_with_torque_off_and_goals_past_the_limits_refused(model: RobovieModel) -> None:
    bank, _, _ = make(model)
    servo = SimulatedServo(bank, 1)  # neck_pitch, +30° max
    start = servo.present_position
    hi = model.joint("neck_pitch").raw_limits[1]
    assert servo.write(Addr.GOAL_POSITION, (4000).to_bytes(4, "little")) == StatusError.DATA_LIMIT
    assert servo.write(Addr.GOAL_POSITION, hi.to_bytes(4, "little")) == 0
    bank.step(0.1)
    assert servo.present_position == start  # torque off
    servo.write(Addr.TORQUE_ENABLE, b"\x01")
    for _ in range(400):
        bank.step(0.005)
    assert servo.present_position == hi


def test_read_only_and_eeprom_writes_are_refused(model: RobovieModel) -> None:
    _, _, master = make(model)
    assert not master.write(1, int(Addr.PRESENT_POSITION), b"\x00\x00\x00\x00", 0.0)
    assert master.write(1, int(Addr.TORQUE_ENABLE), b"\x01", master.t)
    assert not master.write(1, int(Addr.MAX_POSITION_LIMIT), b"\x00\x10\x00\x00", master.t)
    events = master.read_state(master.t).events
    assert [e.kind.value for e in events] == ["status_error", "status_error"]


def test_hardware_error_shuts_torque_off_until_reboot(model: RobovieModel) -> None:
    bank, _, master = make(model)
    servo = SimulatedServo(bank, 2)
    servo.write(Addr.TORQUE_ENABLE, b"\x01")
    servo.raise_hw_error(HwError.OVERLOAD)
    assert not servo.torque_enabled
    assert servo.write(Addr.TORQUE_ENABLE, b"\x01") == StatusError.RESULT_FAIL
    assert not servo.torque_enabled  # refused while the error is latched
    assert master.reboot(3, 0.0)
    assert servo.hardware_error == 0 and servo.goal_position == servo.present_position


def test_link_transfer_time_is_bytes_times_ten_over_baud(model: RobovieModel) -> None:
    _, link, _ = make(model)
    pkt = p.ping(1)
    end = link.send(pkt, 1.0)
    assert end == pytest.approx(1.0 + len(pkt) * 10 / model.servo_line.baud)
    data, arrived = link.read_until(10.0)
    assert p.decode(data).params[:2] == (1020).to_bytes(2, "little")
    assert arrived == pytest.approx(end + 14 * 10 / model.servo_line.baud)


def test_a_full_cycle_fits_the_bus_cycle_and_is_bandwidth_bound(model: RobovieModel) -> None:
    goals = np.array([j.to_raw(0.0) for j in model.joints], dtype=np.int32)
    _, link, master = make(model)
    rep = master.cycle(0.0, goals)
    wire_bytes = (14 + 5 * 11) + (14 + 11) + 11 * 31  # sync write, sync read, 11 status
    assert link.stats.bytes_to_bus + link.stats.bytes_to_host == wire_bytes
    assert rep.t_end - rep.t_start == pytest.approx(wire_bytes * 10 / model.servo_line.baud)
    assert not rep.overrun and rep.fresh.all() and rep.events == ()
    # At 57600 baud the same traffic takes ~77 ms: far over a 5 ms cycle, and reported.
    slow = make(model, 57600)[2].cycle(0.0, goals)
    assert slow.overrun and slow.t_end - slow.t_start == pytest.approx(wire_bytes * 10 / 57600)


def test_stuffed_status_packets_take_the_careful_path(model: RobovieModel) -> None:
    bank, link, master = make(model)
    master.read_state(0.0)  # runs the line step due at t=0; the next is at 5 ms
    # Velocity -3 (FD FF FF FF) then a position whose low byte is FD: FF FF FD in the data.
    bank.core.poke(0, Addr.PRESENT_VELOCITY, (-3).to_bytes(4, "little", signed=True))
    bank.core.poke(0, Addr.PRESENT_POSITION, (0x0FFD).to_bytes(4, "little"))
    before = link.stats.bytes_to_host
    rep = master.read_state(master.t)
    assert link.stats.bytes_to_host - before == 11 * 31 + 1  # one stuffed byte
    assert rep.fresh.all() and rep.events == ()
    assert rep.present_raw[0] == 0x0FFD and rep.velocity_raw[0] == -3


def test_sync_read_and_write_by_hand(model: RobovieModel) -> None:
    _, _, master = make(model)
    master.sync_write(int(Addr.LED), 1, [(1, b"\x01"), (2, b"\x01")], 0.0)
    got = master.sync_read(int(Addr.LED), 1, [1, 2, 3], master.t)
    assert got == {1: b"\x01", 2: b"\x01", 3: b"\x00"}
