"""ROBOTIS's own dynamixel_sdk talks to our simulated servos through pyserial."""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

import pytest
import serial

from actors.robovie import Addr, HwError, RobovieModel
from actors.robovie import protocol as p
from actors.robovie.serial_sim import (
    SimSerial,
    build_servo_line,
    sdk_port_handler,
    url_handler_package,
)

sdk = pytest.importorskip("dynamixel_sdk")


@pytest.fixture
def port(monkeypatch: pytest.MonkeyPatch) -> Iterator[Any]:
    # Register the eicasim:// URL handler for this test only.
    monkeypatch.setattr(serial, "protocol_handler_packages",
                        [*serial.protocol_handler_packages, url_handler_package])
    ph = sdk_port_handler("eicasim://robovie2?seed=1")
    assert ph.openPort() and ph.setBaudRate(1000000)
    yield ph
    ph.closePort()


def test_sdk_pings_reads_and_writes(port: Any, model: RobovieModel) -> None:
    pk = sdk.PacketHandler(2.0)
    for joint in model.joints:
        number, result, error = pk.ping(port, joint.servo_id)
        assert (number, result, error) == (joint.model_number, sdk.COMM_SUCCESS, 0)
    assert pk.ping(port, 99)[1] == sdk.COMM_RX_TIMEOUT  # nobody there
    pos, result, _ = pk.read4ByteTxRx(port, 4, Addr.PRESENT_POSITION)
    assert result == sdk.COMM_SUCCESS and pos == model.joint("l_shoulder_pitch").zero_raw
    assert pk.write1ByteTxRx(port, 4, Addr.TORQUE_ENABLE, 1)[:2] == (sdk.COMM_SUCCESS, 0)
    assert pk.write4ByteTxRx(port, 4, Addr.GOAL_POSITION, 3000)[:2] == (sdk.COMM_SUCCESS, 0)
    port.ser.advance(1.0)  # let the servo move (virtual time)
    assert pk.read4ByteTxRx(port, 4, Addr.PRESENT_POSITION)[:2] == (3000, sdk.COMM_SUCCESS)
    # A write to a read-only register comes back with the access error in the status.
    _, error = pk.write4ByteTxRx(port, 4, Addr.PRESENT_POSITION, 1)
    assert error == 7


def test_sdk_group_sync_write_and_read(port: Any, model: RobovieModel) -> None:
    pk = sdk.PacketHandler(2.0)
    ids = model.servo_ids
    torque = sdk.GroupSyncWrite(port, pk, Addr.TORQUE_ENABLE, 1)
    goals = sdk.GroupSyncWrite(port, pk, Addr.GOAL_POSITION, 4)
    wanted = {}
    for joint in model.joints:
        torque.addParam(joint.servo_id, [1])
        goal = joint.to_raw(0.2)
        goals.addParam(joint.servo_id, list(goal.to_bytes(4, "little")))
        lo, hi = joint.raw_limits  # 0.2 rad is past the elbow's +5°: that servo refuses it
        wanted[joint.servo_id] = goal if lo <= goal <= hi else joint.to_raw(0.0)
    assert torque.txPacket() == sdk.COMM_SUCCESS and goals.txPacket() == sdk.COMM_SUCCESS
    port.ser.advance(2.0)
    reader = sdk.GroupSyncRead(port, pk, Addr.PRESENT_POSITION, 4)
    for sid in ids:
        reader.addParam(sid)
    assert reader.txRxPacket() == sdk.COMM_SUCCESS
    for sid in ids:
        assert reader.getData(sid, Addr.PRESENT_POSITION, 4) == wanted[sid]


def test_sdk_broadcast_ping_finds_all_eleven(port: Any, model: RobovieModel) -> None:
    found, result = sdk.PacketHandler(2.0).broadcastPing(port)
    assert result == sdk.COMM_SUCCESS
    assert {sid: v[0] for sid, v in found.items()} == {
        j.servo_id: j.model_number for j in model.joints}


def test_sim_serial_takes_bytes_in_any_chunks(model: RobovieModel) -> None:
    ser = SimSerial.for_line(build_servo_line(model))
    pkt = bytes.fromhex("FF FF FD 00 01 03 00 01 19 4E")
    for b in pkt:
        ser.write(bytes((b,)))
    reply = ser.read(64)
    assert reply[:5] == bytes.fromhex("FF FF FD 00 01") and reply[7] == 0x55
    assert ser.t == pytest.approx((10 + 14) * 10 / 1000000)


# -- every Protocol 2.0 instruction and status error, as the SDK sees them -----------------
# (ROBOTIS e-Manual, Protocol 2.0 and the XM430-W350 / XM540-W270 control tables)

NECK_YAW, ARM = 1, 4  # an XM430-W350 and an XM540-W270 of configs/robovie2.toml


def raw(pk: Any, port: Any, sid: int, instruction: int, params: list[int]) -> tuple[int, int]:
    """An instruction the SDK has no helper for, through its own packet handler."""
    tx = [0] * (10 + len(params))
    tx[4], tx[5], tx[6], tx[7] = sid, (len(params) + 3) & 0xFF, (len(params) + 3) >> 8, instruction
    tx[8 : 8 + len(params)] = params
    _, result, error = pk.txRxPacket(port, tx)
    return result, error


def answer(pk: Any, port: Any, packet: bytes) -> int:
    """Send raw bytes; the ERROR byte of the status that comes back."""
    port.clearPort()
    port.writePort(bytearray(packet))
    port.setPacketTimeout(11)
    rx, result = pk.rxPacket(port, False)
    assert result == sdk.COMM_SUCCESS
    return int(rx[8])


def test_the_issue_s_refused_writes_answer_as_a_real_servo(port: Any, model: RobovieModel) -> None:
    pk = sdk.PacketHandler(2.0)
    hi = model.joint("neck_yaw").raw_limits[1]
    assert pk.write4ByteTxRx(port, NECK_YAW, Addr.GOAL_POSITION, hi + 1)[1] == sdk.ERRNUM_DATA_LIMIT
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.LED, 7)[1] == sdk.ERRNUM_DATA_RANGE
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 2)[1] == sdk.ERRNUM_DATA_RANGE
    assert pk.write2ByteTxRx(port, NECK_YAW, Addr.GOAL_POSITION, 100)[1] == sdk.ERRNUM_DATA_LENGTH
    assert pk.write4ByteTxRx(port, NECK_YAW, Addr.VELOCITY_LIMIT, 5000)[1] == \
        sdk.ERRNUM_DATA_RANGE
    # nothing refused was written
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.LED)[0] == 0
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.GOAL_POSITION)[0] == 2048


def test_access_errors(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    assert pk.write4ByteTxRx(port, NECK_YAW, Addr.PRESENT_POSITION, 1)[1] == sdk.ERRNUM_ACCESS
    assert pk.write1ByteTxRx(port, NECK_YAW, 14, 0)[1] == sdk.ERRNUM_ACCESS  # reserved byte
    assert pk.readTxRx(port, NECK_YAW, 660, 4)[1:] == (sdk.COMM_SUCCESS, sdk.ERRNUM_ACCESS)
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1)[1] == 0
    # EEPROM is locked while torque is on
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.RETURN_DELAY_TIME, 10)[1] == sdk.ERRNUM_ACCESS


def test_registers_read_what_the_e_manual_lists(port: Any, model: RobovieModel) -> None:
    pk = sdk.PacketHandler(2.0)
    for sid, current_limit in ((NECK_YAW, 1193), (ARM, 2047)):
        def r(addr: int, n: int, sid: int = sid) -> int:
            value, result, error = {1: pk.read1ByteTxRx, 2: pk.read2ByteTxRx,
                                    4: pk.read4ByteTxRx}[n](port, sid, addr)
            assert (result, error) == (sdk.COMM_SUCCESS, 0)
            return int(value)
        assert r(Addr.BAUD_RATE, 1) == 1 and r(Addr.PROTOCOL_TYPE, 1) == 2
        assert r(Addr.RETURN_DELAY_TIME, 1) == 0  # configs/robovie2.toml: return_delay_s = 0
        assert r(Addr.CURRENT_LIMIT, 2) == current_limit and r(Addr.PWM_LIMIT, 2) == 885
        assert r(Addr.POSITION_P_GAIN, 2) == 800 and r(Addr.VELOCITY_I_GAIN, 2) == 1920
        assert r(Addr.STATUS_RETURN_LEVEL, 1) == 2 and r(Addr.SHUTDOWN, 1) == 52
        assert r(Addr.PRESENT_INPUT_VOLTAGE, 2) == 120 and r(Addr.PRESENT_TEMPERATURE, 1) == 35
        assert r(Addr.INDIRECT_ADDRESS_1, 2) == 224 and r(Addr.MOVING_THRESHOLD, 4) == 10
    tick0 = pk.read2ByteTxRx(port, NECK_YAW, Addr.REALTIME_TICK)[0]
    port.ser.advance(0.25)
    tick1 = pk.read2ByteTxRx(port, NECK_YAW, Addr.REALTIME_TICK)[0]
    assert 245 <= (tick1 - tick0) % 32768 <= 255


def test_moving_reads_1_while_moving(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1)
    pk.write4ByteTxRx(port, NECK_YAW, Addr.GOAL_POSITION, 2800)
    port.ser.advance(0.05)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.MOVING)[0] == 1
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.PRESENT_VELOCITY)[0] > 10
    port.ser.advance(2.0)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.MOVING)[0] == 0
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.MOVING_STATUS)[0] & 1 == 1  # in position


def test_profile_velocity_slows_the_move(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    pk.write4ByteTxRx(port, NECK_YAW, Addr.PROFILE_VELOCITY, 20)  # 4.58 rpm ≈ 313 counts/s
    pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1)
    pk.write4ByteTxRx(port, NECK_YAW, Addr.GOAL_POSITION, 2848)
    port.ser.advance(1.0)
    moved = pk.read4ByteTxRx(port, NECK_YAW, Addr.PRESENT_POSITION)[0] - 2048
    assert 280 <= moved <= 320


def test_reg_write_waits_for_action(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    assert pk.regWriteTxRx(port, NECK_YAW, Addr.LED, 1, [1])[:2] == (sdk.COMM_SUCCESS, 0)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.REGISTERED_INSTRUCTION)[0] == 1
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.LED)[0] == 0
    assert pk.action(port, sdk.BROADCAST_ID) == sdk.COMM_SUCCESS
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.LED)[0] == 1
    # Action with nothing registered: Instruction error (the SDK does not wait for Action's
    # status, so it is read by hand)
    assert answer(pk, port, p.encode(NECK_YAW, p.Instruction.ACTION)) == sdk.ERRNUM_INSTRUCTION


def test_reboot_puts_ram_back(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    pk.write1ByteTxRx(port, NECK_YAW, Addr.LED, 1)
    pk.write4ByteTxRx(port, NECK_YAW, Addr.PROFILE_VELOCITY, 50)
    assert pk.reboot(port, NECK_YAW) == (sdk.COMM_SUCCESS, 0)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.LED)[0] == 0
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.PROFILE_VELOCITY)[0] == 0
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.MAX_POSITION_LIMIT)[0] == 3072  # EEPROM kept


def test_factory_reset(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    # a broadcast Reset All is not performed
    assert pk.factoryReset(port, sdk.BROADCAST_ID, 0xFF)[0] == sdk.COMM_SUCCESS
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.MAX_POSITION_LIMIT)[0] == 3072
    # unicast, all but the ID: the limits are the factory's again, the ID stays
    assert pk.factoryReset(port, NECK_YAW, 0x01) == (sdk.COMM_SUCCESS, 0)
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.MAX_POSITION_LIMIT)[:2] == (4095,
                                                                              sdk.COMM_SUCCESS)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.RETURN_DELAY_TIME)[0] == 250
    assert pk.factoryReset(port, NECK_YAW, 0x07)[1] == sdk.ERRNUM_DATA_RANGE


def test_clear_multi_turn(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    pk.write1ByteTxRx(port, NECK_YAW, Addr.OPERATING_MODE, 4)  # extended position
    pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1)
    pk.write4ByteTxRx(port, NECK_YAW, Addr.GOAL_POSITION, 4096 + 2048)
    port.ser.advance(0.05)
    assert pk.clearMultiTurn(port, NECK_YAW) == (sdk.COMM_SUCCESS, sdk.ERRNUM_RESULT_FAIL)
    port.ser.advance(8.0)
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.PRESENT_POSITION)[0] == 4096 + 2048
    assert pk.clearMultiTurn(port, NECK_YAW) == (sdk.COMM_SUCCESS, 0)
    assert pk.read4ByteTxRx(port, NECK_YAW, Addr.PRESENT_POSITION)[0] == 2048


def test_control_table_backup_and_restore(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    ctrl = [0x43, 0x54, 0x52, 0x4C]
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.BACKUP_READY)[0] == 0
    assert raw(pk, port, NECK_YAW, 0x20, [0x02, *ctrl]) == (sdk.COMM_SUCCESS,
                                                            sdk.ERRNUM_RESULT_FAIL)  # none yet
    assert raw(pk, port, NECK_YAW, 0x20, [0x01, *ctrl]) == (sdk.COMM_SUCCESS, 0)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.BACKUP_READY)[0] == 1
    pk.write1ByteTxRx(port, NECK_YAW, Addr.RETURN_DELAY_TIME, 99)
    assert raw(pk, port, NECK_YAW, 0x20, [0x02, *ctrl]) == (sdk.COMM_SUCCESS, 0)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.RETURN_DELAY_TIME)[0] == 0
    pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1)
    assert raw(pk, port, NECK_YAW, 0x20, [0x01, *ctrl])[1] == sdk.ERRNUM_ACCESS


def test_unknown_instruction_and_crc_error(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    assert raw(pk, port, NECK_YAW, 0x7F, []) == (sdk.COMM_SUCCESS, sdk.ERRNUM_INSTRUCTION)
    bad = bytes.fromhex("FF FF FD 00 01 07 00 02 84 00 04 00 00 00")  # CRC wrong
    assert answer(pk, port, bad) == sdk.ERRNUM_CRC


def test_result_fail_torque_on_while_shut_down(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    port.ser.line.bank.raise_hw_error(0, HwError.OVERLOAD)
    value, result, error = pk.read1ByteTxRx(port, NECK_YAW, Addr.HARDWARE_ERROR_STATUS)
    assert (value, result) == (HwError.OVERLOAD, sdk.COMM_SUCCESS) and error & 0x80  # alert
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1)[1] == \
        0x80 | sdk.ERRNUM_RESULT_FAIL
    assert pk.reboot(port, NECK_YAW)[0] == sdk.COMM_SUCCESS
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.TORQUE_ENABLE, 1) == (sdk.COMM_SUCCESS, 0)


def test_status_return_level(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    # (the status of this very write follows the new level: none)
    assert pk.write1ByteTxOnly(port, NECK_YAW, Addr.STATUS_RETURN_LEVEL, 1) == sdk.COMM_SUCCESS
    assert pk.write1ByteTxRx(port, NECK_YAW, Addr.LED, 1)[0] == sdk.COMM_RX_TIMEOUT  # no status
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.LED)[:2] == (1, sdk.COMM_SUCCESS)
    pk.write1ByteTxOnly(port, NECK_YAW, Addr.STATUS_RETURN_LEVEL, 0)
    assert pk.read1ByteTxRx(port, NECK_YAW, Addr.LED)[1] == sdk.COMM_RX_TIMEOUT
    assert pk.ping(port, NECK_YAW)[1] == sdk.COMM_SUCCESS  # Ping always answers


def test_indirect_address_and_data(port: Any) -> None:
    pk = sdk.PacketHandler(2.0)
    for k in range(4):  # Indirect Data 1..4 -> Present Position
        assert pk.write2ByteTxRx(port, ARM, Addr.INDIRECT_ADDRESS_1 + 2 * k,
                                 Addr.PRESENT_POSITION + k) == (sdk.COMM_SUCCESS, 0)
    assert pk.write2ByteTxRx(port, ARM, Addr.INDIRECT_ADDRESS_1 + 8, Addr.LED)[1] == 0
    assert pk.read4ByteTxRx(port, ARM, Addr.INDIRECT_DATA_1)[0] == \
        pk.read4ByteTxRx(port, ARM, Addr.PRESENT_POSITION)[0]
    assert pk.write1ByteTxRx(port, ARM, Addr.INDIRECT_DATA_1 + 4, 1) == (sdk.COMM_SUCCESS, 0)
    assert pk.read1ByteTxRx(port, ARM, Addr.LED)[0] == 1
    assert pk.write1ByteTxRx(port, ARM, Addr.INDIRECT_DATA_1 + 4, 3)[1] == sdk.ERRNUM_DATA_RANGE
    assert pk.write2ByteTxRx(port, ARM, Addr.INDIRECT_ADDRESS_1, 10)[1] == sdk.ERRNUM_DATA_RANGE


def test_bulk_read_and_bulk_write(port: Any, model: RobovieModel) -> None:
    pk = sdk.PacketHandler(2.0)
    writer = sdk.GroupBulkWrite(port, pk)
    assert writer.addParam(NECK_YAW, Addr.LED, 1, [1])
    assert writer.addParam(ARM, Addr.PROFILE_VELOCITY, 4, list((77).to_bytes(4, "little")))
    assert writer.txPacket() == sdk.COMM_SUCCESS
    reader = sdk.GroupBulkRead(port, pk)
    assert reader.addParam(NECK_YAW, Addr.LED, 1)
    assert reader.addParam(ARM, Addr.PROFILE_VELOCITY, 4)
    assert reader.txRxPacket() == sdk.COMM_SUCCESS
    assert reader.getData(NECK_YAW, Addr.LED, 1) == 1
    assert reader.getData(ARM, Addr.PROFILE_VELOCITY, 4) == 77


def test_fast_sync_read_and_fast_bulk_read(port: Any, model: RobovieModel) -> None:
    pk = sdk.PacketHandler(2.0)
    reader = sdk.GroupSyncRead(port, pk, Addr.PRESENT_POSITION, 4)
    for sid in model.servo_ids:
        reader.addParam(sid)
    assert reader.fastSyncRead() == sdk.COMM_SUCCESS
    for joint in model.joints:
        assert reader.getData(joint.servo_id, Addr.PRESENT_POSITION, 4) == joint.to_raw(0.0)
    bulk = sdk.GroupBulkRead(port, pk)
    assert bulk.addParam(NECK_YAW, Addr.MODEL_NUMBER, 2)
    assert bulk.addParam(ARM, Addr.PRESENT_POSITION, 4)
    assert bulk.fastBulkRead() == sdk.COMM_SUCCESS
    assert bulk.getData(NECK_YAW, Addr.MODEL_NUMBER, 2) == 1020
    assert bulk.getData(ARM, Addr.PRESENT_POSITION, 4) == model.joint("l_shoulder_pitch").zero_raw
