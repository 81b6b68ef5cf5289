"""Robovie II: the robot model, head kinematics, a simulated Dynamixel Protocol 2.0 servo bus,
the hardware abstraction the executer drives, and the safety governor.

Wiring for the executer actor::

    model = RobovieModel.load("configs/robovie2.toml")
    backend = SimulatedBusBackend(model, model.faults, seed=0)
    state = backend.connect(now)
    governor = SafetyGovernor(model, watchdog_s=0.2, estop_mode="hold")
    governor.reset(now, state.positions)
    # every bus cycle:
    targets = governor.step(now, integrated=cmd_or_None, reflex=reflex_or_None, measured=state)
    backend.apply(targets, now)
    state = backend.read_state(now)
    position, rotation = head_pose(model, state.positions)
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from actors._lazy import lazy_names as _lazy_names

# Names load on first use (PEP 562): a node that only needs the message types
# (actors.robovie.messages) must not pay for the servo bus, the HAL and the bench.
_WHERE = {
    "bench_bus": "bench",
    "SimulatedBus": "bus",
    "FaultConfig": "faults",
    "FaultLog": "faults",
    "InjectedFault": "faults",
    "InjectedKind": "faults",
    "BackendError": "hal",
    "BackendHealth": "hal",
    "ExecuterBackend": "hal",
    "ServoState": "hal",
    "SimulatedBusBackend": "hal",
    "StopMode": "hal",
    "HeadKinematics": "kinematics",
    "head_pose": "kinematics",
    "neck_angles_for_target": "kinematics",
    "LinkStats": "link",
    "SerialLink": "link",
    "BusEvent": "master",
    "BusMaster": "master",
    "CycleReport": "master",
    "Detected": "master",
    "ServoHealth": "master",
    "JOINT_NAMES": "model",
    "NECK_JOINTS": "model",
    "BusSpec": "model",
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
    from .bench import bench_bus
    from .bus import SimulatedBus
    from .faults import FaultConfig, FaultLog, InjectedFault, InjectedKind
    from .hal import (
        BackendError,
        BackendHealth,
        ExecuterBackend,
        ServoState,
        SimulatedBusBackend,
        StopMode,
    )
    from .kinematics import HeadKinematics, head_pose, neck_angles_for_target
    from .link import LinkStats, SerialLink
    from .master import BusEvent, BusMaster, CycleReport, Detected, ServoHealth
    from .model import JOINT_NAMES, NECK_JOINTS, BusSpec, HeadGeometry, JointSpec, RobovieModel
    from .protocol import CrcError, FramingError, Packet, ProtocolError, StreamParser
    from .safety import EstopMode, GovernorStats, Mode, Reject, SafetyGovernor, Targets
    from .servo import Addr, HwError, ServoBank, SimulatedServo


__getattr__ = _lazy_names(__name__, _WHERE, globals())

__all__ = [
    "JOINT_NAMES",
    "NECK_JOINTS",
    "Addr",
    "BackendError",
    "BackendHealth",
    "BusEvent",
    "BusMaster",
    "BusSpec",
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
    "SimulatedBus",
    "SimulatedBusBackend",
    "SimulatedServo",
    "StopMode",
    "StreamParser",
    "Targets",
    "bench_bus",
    "head_pose",
    "neck_angles_for_target",
]
