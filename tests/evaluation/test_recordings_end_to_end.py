"""A user's own recording, end to end (issue 15): a C3D made here, with a sidecar of speech,
confirming and gaze-target annotations and no sound, imported, recorded, and scored by
`eica evaluate --recordings`.

The C3D is the synthetic explainer's markers written as a motion-capture system would: in
millimetres, in a room frame where the robot stands at (1.2, 0.5) facing +y. The gaze
annotations are the generator's own targets, so the truth the evaluation uses is known.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from actors.scenario import MARKER_NAMES, Scenario, generate, load_config, read_scenario
from actors.viewer.outputs import RunMessages
from eica_async._cli.cli import main
from eica_async.record import read_entries

ROOT = Path(__file__).resolve().parents[2]
ROBOT_AT = np.array([1.2, 0.5, 0.0])
YAW_DEG = 90.0
SECONDS = 5.0


def _room(points: np.ndarray) -> np.ndarray:
    """Robot-frame points into the room's frame (the robot at ROBOT_AT, facing +y)."""
    c, s = math.cos(math.radians(YAW_DEG)), math.sin(math.radians(YAW_DEG))
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return np.asarray(points, dtype=np.float64) @ rot.T + ROBOT_AT


def _intervals(target: np.ndarray, names: tuple[str, ...], rate: float) -> list[tuple]:
    """The per-frame target as (start, end, name) runs."""
    cuts = np.flatnonzero(np.diff(target)) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [len(target)]])
    return [(a / rate, b / rate, names[target[a]]) for a, b in zip(starts, ends, strict=True)]


def _write_recording(s: Scenario, folder: Path) -> Path:
    c3d = ezc3d.c3d()
    labels = tuple(f"M{i:02d}" for i in range(len(MARKER_NAMES)))
    c3d["parameters"]["POINT"]["RATE"]["value"] = [s.rate_hz]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = labels
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    mm = _room(s.positions.astype(np.float64)) * 1000.0  # NaN stays NaN: a dropout
    pts = np.ones((4, len(MARKER_NAMES), s.n_frames))
    pts[:3] = np.transpose(mm, (2, 1, 0))
    c3d["data"]["points"] = pts
    c3d.write(str(folder / "session.c3d"))
    assert s.truth is not None
    with open(folder / "session-notes.csv", "w", newline="") as f:
        w = csv.writer(f)
        f.write("# annotated by hand in ELAN, exported as CSV\n")
        w.writerow(["kind", "start_s", "end_s", "target"])
        for a, b in s.utterances:
            w.writerow(["utterance", f"{a:.4f}", f"{b:.4f}", ""])
        for a, b in s.confirming:
            w.writerow(["confirming", f"{a:.4f}", f"{b:.4f}", ""])
        names = tuple("Robovie" if n == "listener" else n for n in s.truth.target_names)
        for a, b, name in _intervals(s.truth.target, names, s.rate_hz):
            w.writerow(["gaze", f"{a:.6f}", f"{b:.6f}", name])
    face = _room(s.scene.robot_face[None])[0]
    markers = "\n".join(f'"{lab}" = "{n}"' for lab, n in zip(labels, MARKER_NAMES, strict=True))
    layout = ", ".join(f"[{x!r}, {y!r}, {z!r}]" for x, y, z in s.scene.head_layout.tolist())
    mapping = folder / "session.toml"
    mapping.write_text(
        '[source]\nunits = "mm"\n'
        f"[markers]\n{markers}\n"
        f"[scene]\nrobot_position = {ROBOT_AT.tolist()}\nrobot_yaw_deg = {YAW_DEG}\n"
        f"robot_face = {face.tolist()}\nhead_layout = [{layout}]\n"
        '[annotations]\nfile = "session-notes.csv"\n'
        '[annotations.targets]\n"Robovie" = "robot"\n'
        '[speech]\nsource = "annotation"\n', encoding="utf-8")
    return mapping


@pytest.fixture(scope="module")
def explainer() -> Scenario:
    script = ("press button_1", "turn knob")
    return generate(23, SECONDS, script, load_config().generator, "session")


def test_a_c3d_with_annotations_is_imported_recorded_and_scored(
        explainer: Scenario, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mapping = _write_recording(explainer, tmp_path)
    imported = tmp_path / "session.mcap"
    assert main(["scenario", "import", "--format", "c3d", "--mapping", str(mapping),
                 str(tmp_path / "session.c3d"), "--out", str(imported)]) == 0
    said = capsys.readouterr().out
    assert "speaking from the" in said and "utterance annotations" in said
    assert "moved into the robot's frame" in said

    s = read_scenario(imported)
    # back in the robot's frame: the markers are the generator's, to float32 and mm rounding
    ok = s.valid
    assert np.array_equal(ok, explainer.valid)
    assert np.allclose(s.positions[ok], explainer.positions[ok], atol=1e-4)
    assert np.allclose(s.scene.robot_face, explainer.scene.robot_face, atol=1e-9)
    assert s.speech_source == "annotation" and len(s.sound.samples) == 0
    assert s.gaze_truth is not None and s.gaze_truth.annotated.all()
    assert "robot" in s.gaze_truth.target_names
    assert main(["scenario", "info", str(imported)]) == 0
    info = capsys.readouterr().out
    assert "speech        speaking from the" in info and "gaze truth    annotated" in info

    # a recorded run: Speaking follows the utterance annotations (there is no sound at all)
    config = tmp_path / "gaze.toml"
    text = (ROOT / "configs" / "gaze.toml").read_text(encoding="utf-8")
    config.write_text(text.replace('source = "builtin:1"', 'source = "session.mcap"', 1),
                      encoding="utf-8")
    run = tmp_path / "run.mcap"
    assert main(["record", str(config), "--out", str(run), "--virtual",
                 "--duration", "4"]) == 0
    entries, _ = read_entries(run)
    msgs = RunMessages.from_entries(entries, str(run))
    assert not msgs.messages("sensor/sound")
    speaking = [m.value for m in msgs.messages("percept/speaking")]
    truly = explainer.speaking(np.arange(0.0, 4.0, 0.02))
    assert any(speaking) and truly.any()
    assert abs(float(np.mean(speaking)) - float(truly.mean())) < 0.1
    assert len(msgs.head()) > 0

    # scored: noise-free and one noisy level, against the annotated gaze targets
    out = tmp_path / "report"
    capsys.readouterr()
    assert main(["evaluate", "--recordings", str(imported), "--levels", "0.25",
                 "--jobs", "1", "--no-progress", "--out", str(out)]) == 0
    r = json.loads((out / "results.json").read_text())
    for b in ("gaze_toward_instructor", "mutual_gaze", "mutual_attention"):
        assert 0.0 <= r["table1"][b]["mean"] <= 100.0
    assert r["table1"]["gaze_toward_instructor"]["mean"] > 0.0
    assert r["noise"]["levels"] == [0.0, 0.25]
    assert r["truth"] == {"session": "the annotated gaze target"}
    assert "the annotated gaze target (every scenario)" in (out / "report.md").read_text()
    # the annotated "robot" looks are what the truth says the explainer did
    clean = next(x for x in r["runs"] if x["level"] == 0.0)
    names = explainer.truth.target_names if explainer.truth is not None else ()
    at_robot = explainer.truth.target == names.index("listener") if explainer.truth else None
    assert at_robot is not None
    assert clean["metrics"]["human_looks_at_robot"] == pytest.approx(
        100.0 * float(at_robot.mean()), abs=3.0)
