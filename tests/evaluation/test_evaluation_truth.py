"""The truth a run is scored against (actors/evaluation/truth.py): the generator's head pose,
an annotated gaze target, or the clean recording's own head pose."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest

from actors.evaluation.truth import human_truth_at, recording_head_pose, truth_kind
from actors.scenario import GazeTruth, Scenario, read_scenario
from actors.scenario.metrics import angle_to
from eica_async._cli.cli import main


def test_without_truth_the_recordings_own_head_pose_is_the_generators(scenario: Scenario) -> None:
    plain = dataclasses.replace(scenario, truth=None)
    t = np.arange(0.0, scenario.duration_s, 0.02)
    truth = human_truth_at(plain, t)
    assert truth_kind(plain) == "head pose" and truth.describe() == "the recording's own head pose"
    want = human_truth_at(scenario, t)
    assert truth_kind(scenario) == "generator"
    ok = np.isfinite(truth.direction).all(axis=1)
    assert ok.mean() > 0.95
    cos = np.clip((truth.direction[ok] * want.direction[ok]).sum(axis=1), -1.0, 1.0)
    assert np.degrees(np.median(np.arccos(cos))) < 1.0  # the fit of clean markers
    assert np.median(np.linalg.norm(truth.position[ok] - want.position[ok], axis=1)) < 0.01


def test_an_annotated_target_points_the_line_of_sight_at_it(scenario: Scenario) -> None:
    n = scenario.n_frames
    target = np.full(n, -1, dtype=np.int8)
    target[: n // 3] = 0                 # robot
    target[n // 3 : 2 * n // 3] = 1      # knob
    target[2 * n // 3 : 5 * n // 6] = 2  # away; the last sixth not annotated
    s = dataclasses.replace(scenario, truth=None,
                            gaze_truth=GazeTruth(target, ("robot", "knob", "away")))
    t = s.times[::23]
    robot = np.array([0.0, 0.0, 1.25])
    truth = human_truth_at(s, t, robot)
    pos, _ = recording_head_pose(s, t)
    k = target[::23]
    assert np.allclose(truth.position, pos, equal_nan=True)
    at_robot = angle_to(truth.position[k == 0], truth.direction[k == 0], robot)
    at_knob = angle_to(truth.position[k == 1], truth.direction[k == 1], s.scene.parts["knob"])
    assert np.all(at_robot < 1e-6) and np.all(at_knob < 1e-6)
    assert np.isnan(truth.direction[k == 2]).all()
    assert np.isfinite(truth.direction[k == -1]).any()  # the head pose there
    shares = truth.shares()
    assert set(shares) == {"annotation", "head pose"}
    assert shares["annotation"] == pytest.approx(100.0 * float(np.mean(k >= 0)))
    assert "the annotated gaze target" in truth.describe()


def test_a_head_pose_export_is_scored_against_its_own_poses(tmp_path: Path) -> None:
    from tests.scenario.test_scenario_recordings import PARTS_TOML, _face_tracker_export

    _face_tracker_export(tmp_path / "face.tsv")
    m = tmp_path / "m.toml"
    m.write_text('[source]\nunits = "mm"\nrate_hz = 50.0\n[speech]\nsource = "annotation"\n'
                 + PARTS_TOML + '[head_pose]\ntime = "timestamp"\nposition = ["x", "y", "z"]\n'
                 'angles = ["yaw", "pitch"]\nvalid = "success"\n')
    imported = tmp_path / "face.mcap"
    assert main(["scenario", "import", "--format", "headpose", "--mapping", str(m),
                 str(tmp_path / "face.tsv"), "--out", str(imported)]) == 0
    out = tmp_path / "rep"
    assert main(["evaluate", "--recordings", str(imported), "--levels", "0.1", "--jobs", "1",
                 "--no-progress", "--out", str(out)]) == 0
    r = json.loads((out / "results.json").read_text())
    assert r["truth"] == {"face": "the recording's own head pose"}
    assert r["noise_not_applied"] == ["face"]
    report = (out / "report.md").read_text()
    assert "the recording's own head pose (every scenario)" in report
    assert "take the noise on their part markers only" in report
    # toward the robot at most in its first second (of 3) and HOLD_S (0.5 s) after it; the
    # rest of the second without a face is unknown (in no behaviour), the last turned away
    assert 0.0 < r["runs"][0]["metrics"]["human_looks_at_robot"] <= 50.0 + 2.0
    pos, d = recording_head_pose(read_scenario(imported), np.array([0.5, 1.3, 1.7, 2.5]))
    assert np.isfinite(d[[0, 1, 3]]).all() and np.isnan(d[2]).all() and np.isnan(pos[2]).all()
