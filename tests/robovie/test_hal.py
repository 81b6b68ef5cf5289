from __future__ import annotations

import numpy as np
import pytest

from actors.robovie import (
    Addr,
    HwError,
    Mode,
    RobovieModel,
    SafetyGovernor,
    SimulatedServoBackend,
    StopMode,
    head_pose,
)

DT = 0.005


def setup(model: RobovieModel, mode: str = "hold") -> tuple[SimulatedServoBackend, SafetyGovernor]:
    backend = SimulatedServoBackend(model, seed=0)
    state = backend.connect(0.0)
    gov = SafetyGovernor(model, watchdog_s=0.2, estop_mode=mode)
    gov.reset(0.0, state.positions)
    return backend, gov


def cycles(backend: SimulatedServoBackend, gov: SafetyGovernor, t0: float, n: int,
           cmd: dict[str, float] | None = None) -> float:
    state = backend.read_state(t0)
    for k in range(1, n + 1):
        now = t0 + k * DT
        backend.apply(gov.step(now, integrated=cmd, measured=state), now)
        state = backend.read_state(now)
    return t0 + n * DT


def torque(backend: SimulatedServoBackend) -> np.ndarray:
    return backend.line.bank.register(Addr.TORQUE_ENABLE, 1)


def test_connect_holds_where_the_robot_is_and_powers_up(model: RobovieModel) -> None:
    start = np.zeros(11)
    start[0] = 0.3
    backend = SimulatedServoBackend(model, seed=0, initial=start)
    state = backend.connect(0.0)
    assert state.positions[0] == pytest.approx(0.3, abs=2e-3)
    assert np.all(torque(backend) == 1) and state.fresh.all()
    before = backend.line.bank.register(Addr.PRESENT_POSITION)
    backend.read_state(1.0)
    after = backend.line.bank.register(Addr.PRESENT_POSITION)
    assert np.array_equal(before, after)  # torque on caused no motion


def test_the_head_follows_a_gaze_target(model: RobovieModel) -> None:
    backend, gov = setup(model)
    cmd = {"neck_yaw": 0.6, "neck_pitch": 0.2}
    cycles(backend, gov, 0.0, 200, cmd)
    state = backend.read_state(1.0)
    assert state.positions[0] == pytest.approx(0.6, abs=3e-3)
    assert state.positions[1] == pytest.approx(0.2, abs=3e-3)
    _, rot = head_pose(model, state.positions)
    assert rot[1, 0] > 0 and rot[2, 0] > 0  # looking left and up


def test_estop_torque_off_within_one_cycle_and_reset_causes_no_motion(
        model: RobovieModel) -> None:
    backend, gov = setup(model, "torque_off")
    t = cycles(backend, gov, 0.0, 20, {"neck_yaw": 1.0})
    gov.estop(t)
    targets = gov.step(t + DT)
    backend.apply(targets, t + DT)  # the very next line cycle
    assert targets.mode is Mode.ESTOP_TORQUE_OFF and np.all(torque(backend) == 0)
    state = backend.read_state(t + DT)
    t = cycles(backend, gov, t + DT, 40, {"neck_yaw": -1.0})  # refused: latched
    assert np.all(torque(backend) == 0) and gov.stats.rejected["latched"] == 40
    state = backend.read_state(t)
    gov.reset(t, state.positions)
    backend.apply(gov.step(t + DT, measured=state), t + DT)
    assert np.all(torque(backend) == 1)
    present = backend.line.bank.register(Addr.PRESENT_POSITION)
    cycles(backend, gov, t + DT, 40)
    after = backend.line.bank.register(Addr.PRESENT_POSITION)
    assert np.abs(after - present).max() <= 1  # no motion (a count of rounding at most)


def test_estop_hold_brakes_from_the_next_cycle(model: RobovieModel) -> None:
    backend, gov = setup(model, "hold")
    t = cycles(backend, gov, 0.0, 20, {"neck_yaw": 1.5})
    moving = gov.step(t + DT, integrated={"neck_yaw": 1.5})
    gov.estop(t + DT)
    braking = gov.step(t + 2 * DT)
    assert braking.mode is Mode.ESTOP_HOLD and braking.torque_on
    amax = model.joint("neck_yaw").max_acc
    assert braking.velocities[0] == pytest.approx(moving.velocities[0] - amax * DT)
    t = cycles(backend, gov, t + 2 * DT, 100)
    s1 = backend.read_state(t)
    t = cycles(backend, gov, t, 20)
    assert backend.read_state(t).positions[0] == pytest.approx(s1.positions[0], abs=2e-3)


def test_hardware_error_masks_the_joint_until_reboot(model: RobovieModel) -> None:
    backend, gov = setup(model)
    t = cycles(backend, gov, 0.0, 10, {"neck_yaw": 0.5})
    backend.line.bank.raise_hw_error(0, HwError.OVERHEATING)
    state = backend.read_state(t)
    assert state.hardware_error[0] == HwError.OVERHEATING
    assert [e.kind.value for e in state.events] == ["hardware_error"]
    goal_before = backend.line.bank.register(Addr.GOAL_POSITION)[0]
    targets = gov.step(t + DT, integrated={"neck_yaw": 0.9}, measured=state)
    assert not targets.write_mask[0]
    backend.apply(targets, t + DT)
    assert backend.line.bank.register(Addr.GOAL_POSITION)[0] == goal_before
    health = backend.health().servos[0]
    assert health.writes_blocked and health.temperature_c == 85
    assert backend.reboot("neck_yaw", t + 2 * DT)
    state = backend.read_state(t + 2 * DT)
    assert state.hardware_error[0] == 0 and torque(backend)[0] == 1
    back = gov.step(t + 3 * DT, measured=state)
    assert back.restarted == ("neck_yaw",) and back.write_mask[0]
    assert back.positions[0] == pytest.approx(state.positions[0])


def test_servo_level_safe_stop(model: RobovieModel) -> None:
    backend, gov = setup(model)
    t = cycles(backend, gov, 0.0, 20, {"neck_yaw": 1.0})
    state = backend.read_state(t)
    assert state.velocities[0] > 0.5  # moving
    backend.safe_stop(t, StopMode.HOLD)
    assert np.array_equal(backend.line.bank.register(Addr.GOAL_POSITION),
                          backend.master.to_raw(state.positions.tolist())[0])
    backend.safe_stop(t, StopMode.TORQUE_OFF)
    assert np.all(torque(backend) == 0)
    h = backend.health()
    assert h.cycles > 20 and h.overruns == 0 and h.link.bytes_to_bus > 0
