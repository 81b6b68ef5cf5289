"""Robovie II: the robot model, head kinematics, a simulated Dynamixel Protocol 2.0 servo line,
the hardware abstraction the executer drives, and the safety governor.

Wiring for the executer actor::

    model = RobovieModel.load("configs/robovie2.toml")
    backend = SimulatedServoBackend(model, model.faults, seed=0)
    state = backend.connect(now)
    governor = SafetyGovernor(model, watchdog_s=0.2, estop_mode="hold")
    governor.reset(now, state.positions)
    # every line cycle:
    targets = governor.step(now, integrated=cmd_or_None, reflex=reflex_or_None, measured=state)
    backend.apply(targets, now)
    state = backend.read_state(now)
    position, rotation = head_pose(model, state.positions)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from actors._lazy import lazy_names as _lazy_names

# Names load on first use (PEP 562): a node that only needs the message types
# (actors.robovie.messages) must not pay for the servo line, the HAL and the bench.
_WHERE = {
    "bench_servo_line": "bench",
    "SimulatedServoLine": "servoline",
    "FaultConfig": "faults",
    "FaultLog": "faults",
    "InjectedFault": "faults",
    "InjectedKind": "faults",
    "BackendError": "hal",
    "BackendHealth": "hal",
    "ExecuterBackend": "hal",
    "ServoState": "hal",
    "SimulatedServoBackend": "hal",
    "StopMode": "hal",
    "HeadKinematics": "kinematics",
    "head_pose": "kinematics",
    "neck_angles_for_target": "kinematics",
    "LinkStats": "link",
    "SerialLink": "link",
    "LineEvent": "master",
    "LineMaster": "master",
    "CycleReport": "master",
    "Detected": "master",
    "ServoHealth": "master",
    "JOINT_NAMES": "model",
    "NECK_JOINTS": "model",
    "LineSpec": "model",
    "HeadGeometry": "model",
    "JointSpec": "model",
    "RobovieModel": "model",
    "CrcError": "protocol",
    "FramingError": "protocol",
    "Packet": "protocol",
    "ProtocolError": "protocol",
    "StreamParser": "protocol",
    "EstopMode": "safety",
    "GovernorStats": "safety",
    "Mode": "safety",
    "Reject": "safety",
    "SafetyGovernor": "safety",
    "Targets": "safety",
    "Addr": "servo",
    "HwError": "servo",
    "ServoBank": "servo",
    "SimulatedServo": "servo",
}

if TYPE_CHECKING:
    from .bench import bench_servo_line
    from .faults import FaultConfig, FaultLog, InjectedFault, InjectedKind
    from .hal import (
        BackendError,
        BackendHealth,
        ExecuterBackend,
        ServoState,
        SimulatedServoBackend,
        StopMode,
    )
    from .kinematics import HeadKinematics, head_pose, neck_angles_for_target
    from .link import LinkStats, SerialLink
    from .master import CycleReport, Detected, LineEvent, LineMaster, ServoHealth
    from .model import JOINT_NAMES, NECK_JOINTS, HeadGeometry, JointSpec, LineSpec, RobovieModel
    from .protocol import CrcError, FramingError, Packet, ProtocolError, StreamParser
    from .safety import EstopMode, GovernorStats, Mode, Reject, SafetyGovernor, Targets
    from .servo import Addr, HwError, ServoBank, SimulatedServo
    from .servoline import SimulatedServoLine


__getattr__ = _lazy_names(__name__, _WHERE, globals())

__all__ = [
    "JOINT_NAMES",
    "NECK_JOINTS",
    "Addr",
    "BackendError",
    "BackendHealth",
    "CrcError",
    "CycleReport",
    "Detected",
    "EstopMode",
    "ExecuterBackend",
    "FaultConfig",
    "FaultLog",
    "FramingError",
    "GovernorStats",
    "HeadGeometry",
    "HeadKinematics",
    "HwError",
    "InjectedFault",
    "InjectedKind",
    "JointSpec",
    "LineEvent",
    "LineMaster",
    "LineSpec",
    "LinkStats",
    "Mode",
    "Packet",
    "ProtocolError",
    "Reject",
    "RobovieModel",
    "SafetyGovernor",
    "SerialLink",
    "ServoBank",
    "ServoHealth",
    "ServoState",
    "SimulatedServo",
    "SimulatedServoBackend",
    "SimulatedServoLine",
    "StopMode",
    "StreamParser",
    "Targets",
    "bench_servo_line",
    "head_pose",
    "neck_angles_for_target",
]
