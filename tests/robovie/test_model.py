from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any

import pytest

from actors.robovie import JOINT_NAMES, RobovieModel
from actors.robovie.model import DEFAULT_CONFIG
from eica_async import ConfigError


def test_eleven_joints_with_the_r4_stand_in_ranges(model: RobovieModel) -> None:
    assert model.names == JOINT_NAMES and len(model.joints) == 11
    deg = {j.name: (round(math.degrees(j.min_pos)), round(math.degrees(j.max_pos)))
           for j in model.joints}
    assert deg["neck_yaw"] == (-90, 90)
    assert deg["neck_roll"] == (-15, 15)
    assert deg["neck_pitch"] == (-15, 30)  # 30° up, 15° down (see robovie2.toml)
    assert deg["l_shoulder_pitch"] == (-250, 70)
    assert deg["l_shoulder_roll"] == (-10, 170)
    assert deg["l_elbow_yaw"] == (-90, 90)
    assert deg["l_elbow_bend"] == (-125, 5)


def test_right_arm_mirrors_the_left(model: RobovieModel) -> None:
    # Mirror plane x-z: pitch-type joints keep their range, roll/yaw-type ones negate.
    for part, flips in (("shoulder_pitch", False), ("shoulder_roll", True),
                        ("elbow_yaw", True), ("elbow_bend", False)):
        left, right = model.joint("l_" + part), model.joint("r_" + part)
        want = (-left.max_pos, -left.min_pos) if flips else (left.min_pos, left.max_pos)
        assert (right.min_pos, right.max_pos) == pytest.approx(want)
        # The mirrored servo covers an encoder span of the same width.
        (llo, lhi), (rlo, rhi) = left.raw_limits, right.raw_limits
        assert rhi - rlo == pytest.approx(lhi - llo, abs=1)


def test_servos_can_track_the_limits_and_ids_are_unique(model: RobovieModel) -> None:
    assert len(set(model.servo_ids)) == 11
    for j in model.joints:
        assert j.servo_speed >= j.max_vel > 0 and j.max_acc > 0
        lo, hi = j.raw_limits
        assert 0 <= lo < hi <= 4095
        assert j.from_raw(j.to_raw(0.3)) == pytest.approx(0.3, abs=2e-3)


def test_head_is_at_about_1_1_m(model: RobovieModel) -> None:
    z = model.head.neck_base[2] + model.head.eye_offset[2]
    assert 1.0 <= z <= 1.2


def _config() -> dict[str, Any]:
    with open(DEFAULT_CONFIG, "rb") as f:
        return tomllib.load(f)


@pytest.mark.parametrize(
    ("edit", "key"),
    [
        (lambda c: c["joints"].pop("neck_roll"), "joints.neck_roll"),
        (lambda c: c["joints"]["neck_yaw"].update(min_deg="x"), "joints.neck_yaw.min_deg"),
        (lambda c: c["joints"]["neck_yaw"].update(max_deg=-100.0), "joints.neck_yaw.max_deg"),
        (lambda c: c["joints"]["neck_yaw"].update(servo_speed_dps=1.0),
         "joints.neck_yaw.servo_speed_dps"),
        (lambda c: c["joints"]["neck_yaw"].update(zero_raw=100), "joints.neck_yaw.zero_raw"),
        (lambda c: c["joints"]["neck_pitch"].update(id=1), "joints.*.id"),
        (lambda c: c["joints"].update(tail={}), "joints.tail"),
        (lambda c: c["head"].update(eye_offset_m=[0.1, 0.2]), "head.eye_offset_m"),
        (lambda c: c["servo_line"].update(baud=12345), "servo_line.baud"),
        (lambda c: c["servo_line"]["faults"].update(drop_p=1.5), "servo_line.faults.drop_p"),
        (lambda c: c["servo_line"]["faults"].update(corrupt_bits=4),
         "servo_line.faults.corrupt_bits"),
        (lambda c: c["servo_line"]["faults"].update(typo_p=0.1), "servo_line.faults.typo_p"),
    ],
)
def test_bad_config_names_the_file_and_key(edit: Any, key: str) -> None:
    cfg = _config()
    edit(cfg)
    with pytest.raises(ConfigError) as info:
        RobovieModel.from_mapping(cfg, "robovie2.toml")
    assert info.value.file == "robovie2.toml"
    assert info.value.key == key
    assert "robovie2.toml" in str(info.value) and key in str(info.value)


def test_unreadable_and_invalid_files(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="readable"):
        RobovieModel.load(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[joints\n")
    with pytest.raises(ConfigError, match="valid TOML"):
        RobovieModel.load(bad)


def test_a_file_is_read_once_and_again_when_it_changes(tmp_path: Path) -> None:
    text = DEFAULT_CONFIG.read_text()
    path = tmp_path / "robot.toml"
    path.write_text(text)
    first = RobovieModel.load(path)
    assert RobovieModel.load(path) is first
    assert RobovieModel.load(str(path)) == first
    path.write_text(text.replace("baud = 2000000", "baud = 57600"))
    changed = RobovieModel.load(path)
    assert changed.servo_line.baud == 57600 and first.servo_line.baud == 2_000_000
    path.write_text("[joints\n")
    with pytest.raises(ConfigError, match="valid TOML"):
        RobovieModel.load(path)


@pytest.mark.parametrize(
    ("edit", "key", "expected", "got"),
    [
        (lambda c: c["joints"]["neck_yaw"].update(id=1.5), "joints.neck_yaw.id",
         "an integer", 1.5),
        (lambda c: c["joints"]["l_elbow_bend"].pop("lag_tau_s"), "joints.l_elbow_bend.lag_tau_s",
         "a value of type float", "missing"),
        (lambda c: c["servo_line"].pop("cycle_s"), "servo_line.cycle_s", "a value of type float",
         "missing"),
        (lambda c: c["joints"]["r_elbow_yaw"].update(id=300), "joints.r_elbow_yaw.id",
         "an integer in [0, 252]", 300),
        (lambda c: c["servo_line"].update(return_delay_s=0.5), "servo_line.return_delay_s",
         "a number in [0.0, 0.01]", 0.5),
        (lambda c: c["joints"]["neck_roll"].update(direction=0), "joints.neck_roll.direction",
         "+1 or -1", 0),
        (lambda c: c["head"].update(neck_base_m=[0.0, "x", 1.0]), "head.neck_base_m[1]",
         "a finite number", "x"),
        (lambda c: c["joints"]["neck_yaw"].update(gain=2.0), "joints.neck_yaw.gain",
         "one of", "unknown key"),
        (lambda c: c.update(extra={}), "extra", "one of", "unknown key"),
    ],
    ids=["wrong-type", "missing-joint-key", "missing-bus-key", "int-out-of-range",
         "float-out-of-range", "derived", "vector-element", "unknown-joint-key", "unknown-table"],
)
def test_errors_say_file_key_path_and_what_was_expected(
        edit: Any, key: str, expected: str, got: object) -> None:
    cfg = _config()
    edit(cfg)
    with pytest.raises(ConfigError) as info:
        RobovieModel.from_mapping(cfg, "robovie2.toml")
    err = info.value
    assert (err.file, err.key, err.got) == ("robovie2.toml", key, got)
    assert err.expected.startswith(expected)
    assert str(err).startswith(f"robovie2.toml: {key}: expected {expected}")


def test_the_robot_table_is_optional_and_descriptive() -> None:
    cfg = _config()
    del cfg["robot"]
    assert RobovieModel.from_mapping(cfg, str(DEFAULT_CONFIG)) == RobovieModel.load()
