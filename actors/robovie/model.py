"""The Robovie II model: 11 joints, their limits and servos, the head geometry and the servo line.

Loaded from ``configs/robovie2.toml`` (angles in degrees there, radians here).
The joint order is fixed (``JOINT_NAMES``); every array in this package that is
indexed by joint follows it. A bad file raises ``ConfigError`` naming the file,
the key path and what was expected.
"""

from __future__ import annotations

import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eica_async import ConfigError, ConfigPath, build, require

from .faults import FaultConfig

JOINT_NAMES: tuple[str, ...] = (
    "neck_yaw",
    "neck_pitch",
    "neck_roll",
    "l_shoulder_pitch",
    "l_shoulder_roll",
    "l_elbow_yaw",
    "l_elbow_bend",
    "r_shoulder_pitch",
    "r_shoulder_roll",
    "r_elbow_yaw",
    "r_elbow_bend",
)
NECK_JOINTS: tuple[str, str, str] = ("neck_yaw", "neck_pitch", "neck_roll")

COUNTS_PER_REV = 4096  # Dynamixel X-series single-turn encoder
RAD_PER_COUNT = 2.0 * math.pi / COUNTS_PER_REV
RAD_S_PER_VELOCITY_UNIT = 0.229 * 2.0 * math.pi / 60.0  # "Present Velocity" unit: 0.229 rpm
VALID_BAUDS = (9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000)

DEFAULT_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "robovie2.toml"
DEFAULT_MODEL = ConfigPath(str(DEFAULT_CONFIG))  # the default of the actors' `model` parameter


@dataclass(frozen=True, slots=True)
class JointSpec:
    """One joint and its servo. Angles in rad, speeds in rad/s, accelerations in rad/s²."""

    name: str
    servo_id: int
    model_number: int
    min_pos: float
    max_pos: float
    max_vel: float
    max_acc: float
    servo_speed: float
    lag_tau_s: float
    zero_raw: int
    direction: int

    def to_raw(self, angle: float) -> int:
        return round(self.zero_raw + self.direction * angle / RAD_PER_COUNT)

    def from_raw(self, raw: int) -> float:
        return (raw - self.zero_raw) * self.direction * RAD_PER_COUNT

    @property
    def raw_limits(self) -> tuple[int, int]:
        a, b = self.to_raw(self.min_pos), self.to_raw(self.max_pos)
        return (min(a, b), max(a, b))


@dataclass(frozen=True, slots=True)
class HeadGeometry:
    """Neck joint centre in the world frame and the eye point in the head frame (m)."""

    neck_base: tuple[float, float, float]
    eye_offset: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class LineSpec:
    baud: int
    cycle_s: float
    return_delay_s: float
    timeout_margin_s: float


#: Models read by ``RobovieModel.load``: (path, inode, size, mtime) -> model (immutable).
_LOADED: dict[tuple[str, int, int, int], RobovieModel] = {}


@dataclass(frozen=True, slots=True)
class RobovieModel:
    """The whole robot. Build it with ``RobovieModel.load(path)``."""

    joints: tuple[JointSpec, ...]
    head: HeadGeometry
    servo_line: LineSpec
    faults: FaultConfig
    source: str

    @classmethod
    def load(cls, path: str | Path = DEFAULT_CONFIG) -> RobovieModel:
        """The model in ``path``. A node's executer and Robot-Head both load it: a file read
        once is kept for the process, and read again when it changes (size, mtime, inode)."""
        file = str(path)
        try:
            st = os.stat(path)
            key = (file, st.st_ino, st.st_size, st.st_mtime_ns)
            model = _LOADED.get(key)
            if model is not None:
                return model
            with open(path, "rb") as f:
                data = tomllib.load(f)
        except OSError as e:
            raise ConfigError(file, "<file>", "a readable TOML file", str(e)) from e
        except tomllib.TOMLDecodeError as e:
            raise ConfigError(file, "<file>", "valid TOML", str(e)) from e
        model = cls.from_mapping(data, file)
        _LOADED[key] = model
        return model

    @classmethod
    def from_mapping(cls, data: Mapping[str, Any], file: str = "<memory>") -> RobovieModel:
        top = build(_File, data, file, "")
        extra = sorted(set(top.joints) - set(JOINT_NAMES))
        if extra:
            raise ConfigError(file, f"joints.{extra[0]}", f"one of {JOINT_NAMES}", extra[0])
        joints = tuple(build(_Joint, top.joints.get(name), file, f"joints.{name}").spec(name)
                       for name in JOINT_NAMES)
        ids = [j.servo_id for j in joints]
        if len(set(ids)) != len(ids):
            raise ConfigError(file, "joints.*.id", "unique servo ids", ids)
        h, b = top.head, top.servo_line
        return cls(
            joints=joints,
            head=HeadGeometry(neck_base=h.neck_base_m, eye_offset=h.eye_offset_m),
            servo_line=LineSpec(b.baud, b.cycle_s, b.return_delay_s, b.timeout_margin_s),
            faults=FaultConfig.from_mapping(b.faults, file),
            source=file,
        )

    # Vectorised views, in JOINT_NAMES order (cheap to rebuild; numpy arrays are not hashable).
    @property
    def names(self) -> tuple[str, ...]:
        return JOINT_NAMES

    def index(self, name: str) -> int:
        return JOINT_NAMES.index(name)

    @property
    def min_pos(self) -> np.ndarray:
        return np.array([j.min_pos for j in self.joints])

    @property
    def max_pos(self) -> np.ndarray:
        return np.array([j.max_pos for j in self.joints])

    @property
    def max_vel(self) -> np.ndarray:
        return np.array([j.max_vel for j in self.joints])

    @property
    def max_acc(self) -> np.ndarray:
        return np.array([j.max_acc for j in self.joints])

    @property
    def servo_ids(self) -> tuple[int, ...]:
        return tuple(j.servo_id for j in self.joints)

    def joint(self, name: str) -> JointSpec:
        return self.joints[self.index(name)]


# --- the file as written (degrees), checked by schema.build: types, missing and unknown keys,
# and in __post_init__ the ranges, which build reports under the key's path.

def _within(owner: object, key: str, lo: float, hi: float, what: str = "a number") -> None:
    v = getattr(owner, key)
    require(lo <= v <= hi, type(owner).__name__, key, f"{what} in [{lo}, {hi}]", v)


@dataclass(frozen=True, slots=True)
class _Joint:
    """One ``[joints.<name>]`` table."""

    id: int
    model_number: int
    min_deg: float
    max_deg: float
    velocity_limit_dps: float
    accel_limit_dps2: float
    servo_speed_dps: float
    lag_tau_s: float
    zero_raw: int
    direction: int

    def __post_init__(self) -> None:
        _within(self, "min_deg", -360.0, 360.0)
        _within(self, "max_deg", -360.0, 360.0)
        require(self.min_deg < self.max_deg, "joint", "max_deg",
                f"greater than min_deg ({self.min_deg})", self.max_deg)
        _within(self, "velocity_limit_dps", 1e-3, 3600.0)
        _within(self, "servo_speed_dps", 1e-3, 3600.0)
        require(self.servo_speed_dps >= self.velocity_limit_dps, "joint", "servo_speed_dps",
                f">= velocity_limit_dps ({self.velocity_limit_dps})", self.servo_speed_dps)
        _within(self, "id", 0, 252, "an integer")
        _within(self, "model_number", 0, 65535, "an integer")
        _within(self, "accel_limit_dps2", 1e-3, 1e6)
        _within(self, "lag_tau_s", 1e-4, 10.0)
        _within(self, "zero_raw", 0, COUNTS_PER_REV - 1, "an integer")
        require(self.direction in (-1, 1), "joint", "direction", "+1 or -1", self.direction)
        raw_lo, raw_hi = self.spec("").raw_limits
        require(raw_lo >= 0 and raw_hi <= COUNTS_PER_REV - 1, "joint", "zero_raw",
                "a zero so the whole range maps into 0..4095 counts", (raw_lo, raw_hi))

    def spec(self, name: str) -> JointSpec:
        return JointSpec(
            name=name, servo_id=self.id, model_number=self.model_number,
            min_pos=math.radians(self.min_deg), max_pos=math.radians(self.max_deg),
            max_vel=math.radians(self.velocity_limit_dps),
            max_acc=math.radians(self.accel_limit_dps2),
            servo_speed=math.radians(self.servo_speed_dps), lag_tau_s=self.lag_tau_s,
            zero_raw=self.zero_raw, direction=self.direction,
        )


@dataclass(frozen=True, slots=True)
class _Head:
    """``[head]``, in metres."""

    neck_base_m: tuple[float, float, float]
    eye_offset_m: tuple[float, float, float]

    def __post_init__(self) -> None:
        require(self.eye_offset_m[1] == 0.0, "head", "eye_offset_m",
                "y == 0 (eyes on the sagittal plane)", self.eye_offset_m)


@dataclass(frozen=True, slots=True)
class _Line:
    """``[servo_line]``; its ``faults`` table is FaultConfig's to check (it names its own keys)."""

    baud: int
    cycle_s: float
    return_delay_s: float
    timeout_margin_s: float
    faults: dict[str, Any]

    def __post_init__(self) -> None:
        require(self.baud in VALID_BAUDS, "servo_line", "baud", f"one of {VALID_BAUDS}", self.baud)
        _within(self, "cycle_s", 1e-4, 1.0)
        _within(self, "return_delay_s", 0.0, 0.01)
        _within(self, "timeout_margin_s", 1e-6, 1.0)


@dataclass(frozen=True, slots=True)
class _File:
    """The file's tables. ``joints`` is checked joint by joint, in ``JOINT_NAMES`` order."""

    head: _Head
    servo_line: _Line
    joints: dict[str, Any]
    robot: dict[str, str] = field(default_factory=dict)   # descriptive: name, limits' source
