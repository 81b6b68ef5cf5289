"""Importing a user's own recording (issue 15): the sidecar's annotations and gaze targets,
the speech source, head-pose exports in the dialects real trackers write, the robot's place,
and the one-line errors for what does not fit."""

from __future__ import annotations

import math
import wave
from pathlib import Path

import numpy as np
import pytest

from actors.scenario import MARKER_NAMES, Scenario, read_scenario
from actors.scenario import format as fmt
from actors.scenario.cli import summary_lines
from actors.scenario.errors import MappingError, ScenarioError, ScenarioFileError
from actors.scenario.format import write_scenario
from actors.scenario.importers import import_csv, import_head_pose, load_mapping
from actors.scenario.metrics import Tolerances
from eica_async import ConfigError

PARTS = {"button_1": [0.5, 0.3, 0.8], "button_2": [0.5, 0.4, 0.8], "button_3": [0.5, 0.5, 0.8],
         "knob": [0.6, 0.35, 0.8], "lcd": [0.6, 0.5, 0.9], "lcd_knob": [0.6, 0.45, 0.85]}
PARTS_TOML = "[scene.parts]\n" + "\n".join(f"{k} = {v}" for k, v in PARTS.items()) + "\n"


def _csv_recording(short: Scenario, folder: Path, frames: int = 460) -> Path:
    path = folder / "rec.csv"
    names = [f"S{n}" for n in MARKER_NAMES]
    lines = ["time_s," + ",".join(f"{n}_{a}" for n in names for a in "xyz")]
    for i in range(frames):
        cells = ["" if np.isnan(v) else f"{v:.6f}" for v in short.positions[i].ravel()]
        lines.append(f"{i / 460:.6f}," + ",".join(cells))
    path.write_text("\n".join(lines) + "\n")
    return path


def _mapping(folder: Path, extra: str) -> Path:
    m = folder / "m.toml"
    m.write_text(extra + "\n[markers]\n" + "\n".join(f'"S{n}" = "{n}"' for n in MARKER_NAMES))
    return m


def _wav(path: Path, seconds: float) -> None:
    with wave.open(str(path), "wb") as w:
        w.setnchannels(1)
        w.setsampwidth(2)
        w.setframerate(16000)
        w.writeframes(np.zeros(round(seconds * 16000), "<i2").tobytes())


def test_gaze_annotations_become_the_truth_track(short: Scenario, tmp_path: Path) -> None:
    rec = _csv_recording(short, tmp_path)
    (tmp_path / "notes.csv").write_text(
        "# kind,start_s,end_s,target\nkind,start_s,end_s,target\n"
        "utterance,0.1,0.6,\ngaze,0.0,0.4,Robovie\ngaze,0.4,0.7,knob\ngaze,0.8,1.0,away\n")
    m = _mapping(tmp_path, '[annotations]\nfile = "notes.csv"\n[annotations.targets]\n'
                           '"Robovie" = "robot"\n[speech]\nsource = "annotation"\n')
    s = import_csv(rec, m)
    assert s.speech_source == "annotation" and s.utterances.tolist() == [[0.1, 0.6]]
    g = s.gaze_truth
    assert g is not None and g.target_names == ("robot", "knob", "away")
    t = s.times
    assert np.all(g.target[t < 0.4] == 0) and np.all(g.target[(t >= 0.4) & (t < 0.7)] == 1)
    assert np.all(g.target[(t >= 0.7) & (t < 0.8)] == -1) and np.all(g.target[t >= 0.8] == 2)
    out = tmp_path / "s.mcap"
    write_scenario(out, s)
    back = read_scenario(out)
    assert back.gaze_truth is not None and np.array_equal(back.gaze_truth.target, g.target)
    assert back.speech_source == "annotation" and back.head_track is None
    text = "\n".join(summary_lines(back, Tolerances(0.2, 0.2)))
    assert "speaking from the 1 utterance annotations" in text
    assert "annotated targets over 90.0%" in text


def test_a_file_without_the_new_tracks_reads_as_before(short: Scenario, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:
    old_metadata = fmt._metadata

    def v1(s: Scenario) -> dict[str, str]:  # what the format wrote before issue 15
        meta = old_metadata(s)
        for key in ("speech_source", "gaze_targets", "n_head_track"):
            del meta[key]
        return meta

    monkeypatch.setattr(fmt, "_metadata", v1)
    path = tmp_path / "old.mcap"
    write_scenario(path, short)
    back = read_scenario(path)
    assert back.speech_source == "sound" and back.gaze_truth is None and back.head_track is None
    assert back.truth is not None


@pytest.mark.parametrize(("extra", "key"), [
    ('[sound]\nwav = "a.wav"\nvolume = 3\n', "sound.volume"),
    ('[scene]\nrobot_pos = [0, 0, 0]\n', "scene.robot_pos"),
    ('[scene.parts]\nknobb = [0, 0, 0]\n', "scene.parts.knobb"),
    ('[speeches]\nsource = "sound"\n', "speeches"),
    ('[speech]\nsource = "microphone"\n', "speech.source"),
])
def test_unknown_or_wrong_mapping_keys_are_one_line_errors(tmp_path: Path, extra: str,
                                                           key: str) -> None:
    with pytest.raises(MappingError) as info:
        load_mapping(_mapping(tmp_path, extra))
    assert key in str(info.value) and "\n" not in str(info.value)
    assert isinstance(info.value, ConfigError) and isinstance(info.value, ScenarioError)


def test_a_wav_shorter_than_the_markers_is_an_error(short: Scenario, tmp_path: Path) -> None:
    rec = _csv_recording(short, tmp_path)  # 1 s of markers
    _wav(tmp_path / "a.wav", 0.9)
    with pytest.raises(ScenarioFileError, match=r"a\.wav: the WAV lasts 0\.900 s, shorter"):
        import_csv(rec, _mapping(tmp_path, '[sound]\nwav = "a.wav"\n'))
    _wav(tmp_path / "a.wav", 1.0)
    assert import_csv(rec, _mapping(tmp_path, '[sound]\nwav = "a.wav"\n')).speech_source == "sound"


@pytest.mark.parametrize(("rows", "match"), [
    ("utterance,0.5,1.4,\n", r"row 2: utterance ends at 1\.4 s, after the recording's end"),
    ("gaze,0.2,0.5,robot\ngaze,0.4,0.6,knob\n", "rows 2 and 3: gaze intervals overlap"),
    ("gaze,0.2,0.5,screen\n", "gaze target 'screen'"),
    ("nod,0.2,0.5,\n", "kind 'nod'"),
    ("confirming,0.6,0.5,\n", "start_s <= end_s"),
])
def test_bad_annotations_are_one_line_errors(short: Scenario, tmp_path: Path, rows: str,
                                             match: str) -> None:
    rec = _csv_recording(short, tmp_path)
    (tmp_path / "notes.csv").write_text("kind,start_s,end_s,target\n" + rows)
    m = _mapping(tmp_path, '[annotations]\nfile = "notes.csv"\n[speech]\nsource = "annotation"\n')
    with pytest.raises(ScenarioFileError, match=match):
        import_csv(rec, m)


def test_no_sound_needs_an_explicit_speech_source(short: Scenario, tmp_path: Path) -> None:
    rec = _csv_recording(short, tmp_path)
    with pytest.raises(MappingError, match=r'speech\.source: expected a choice: no \[sound\] wav'):
        import_csv(rec, _mapping(tmp_path, ""))
    with pytest.raises(MappingError, match=r"speech\.source"):
        import_csv(rec, _mapping(tmp_path, '[speech]\nsource = "sound"\n'))


def test_the_robot_place_moves_the_recording_into_its_frame(short: Scenario,
                                                            tmp_path: Path) -> None:
    rec = _csv_recording(short, tmp_path)
    plain = import_csv(rec, _mapping(tmp_path, '[speech]\nsource = "annotation"\n'))
    moved = import_csv(rec, _mapping(tmp_path, '[speech]\nsource = "annotation"\n[scene]\n'
                                               "robot_position = [0.5, -0.2, 0.1]\n"
                                               "robot_yaw_deg = 30.0\n"))
    c, s = math.cos(math.radians(30)), math.sin(math.radians(30))
    rot = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    ok = plain.valid
    want = (plain.positions[ok].astype(np.float64) - [0.5, -0.2, 0.1]) @ rot
    assert np.allclose(moved.positions[ok], want, atol=1e-5)
    assert np.allclose(moved.scene.robot_position, 0) and np.allclose(moved.scene.robot_rotation,
                                                                      np.eye(3))
    assert moved.meta["robot_in_recording"] == {"position": [0.5, -0.2, 0.1], "yaw_deg": 30.0}
    # without a robot_face, the face is 1.1 m above the robot's base, in its frame
    assert moved.scene.robot_face.tolist() == [0.0, 0.0, 1.1]


def _face_tracker_export(path: Path) -> None:
    """Tab-separated, comment lines, a text column, rows without a face (success 0, '-')."""
    rows = ["# face tracker 2.1 export", "# units: mm, degrees",
            "frame\ttimestamp\tsuccess\tconfidence\tx\ty\tz\tyaw\tpitch\troll\tlabel"]
    for i in range(90):  # 3 s at 30 Hz
        t = i / 30.0
        if 30 <= i < 60:  # 1 s without a face
            rows.append(f"{i}\t{t:.4f}\t0\t0.0\t-\t-\t-\t-\t-\t-\tnone")
            continue
        yaw = 180.0 if i < 30 else 150.0  # at the robot, then turned 30 deg to its right
        rows.append(f"{i}\t{t:.4f}\t1\t0.97\t1300\t200\t1200\t{yaw}\t10.0\t2.0\tspeaker")
    path.write_text("\n".join(rows) + "\n")


def test_a_head_pose_export_imports_as_a_tracker_source(tmp_path: Path) -> None:
    _face_tracker_export(tmp_path / "face.tsv")
    m = tmp_path / "m.toml"
    m.write_text('[source]\nunits = "mm"\nrate_hz = 50.0\n[speech]\nsource = "annotation"\n'
                 + PARTS_TOML + '[head_pose]\ntime = "timestamp"\nposition = ["x", "y", "z"]\n'
                 'angles = ["yaw", "pitch"]\nvalid = "success"\n')
    s = import_head_pose(tmp_path / "face.tsv", m)
    track = s.head_track
    assert track is not None and len(track.times) == 90
    assert track.valid.tolist() == [not 30 <= i < 60 for i in range(90)]
    assert np.allclose(track.position[0], [1.3, 0.2, 1.2], atol=1e-6)
    cp, sp = math.cos(math.radians(10)), math.sin(math.radians(10))
    assert np.allclose(track.direction[0], [-cp, 0.0, -sp], atol=1e-6)  # yaw 180, 10 deg down
    y = math.radians(150)
    assert np.allclose(track.direction[80], [cp * math.cos(y), cp * math.sin(y), -sp], atol=1e-6)
    assert np.isnan(track.position[40]).all()
    # the parts are played as constant markers; the head markers are never valid
    assert s.rate_hz == 50.0 and s.valid[:, MARKER_NAMES.index("knob")].all()
    assert not s.valid[:, :8].any()
    assert np.allclose(s.scene.parts["knob"], PARTS["knob"])
    out = tmp_path / "s.mcap"
    write_scenario(out, s)
    back = read_scenario(out)
    assert back.head_track is not None and np.array_equal(back.head_track.valid, track.valid)
    assert np.allclose(back.head_track.direction[track.valid], track.direction[track.valid])
    assert "from a tracker: 90 poses, 66.7% with a face" in "\n".join(
        summary_lines(back, Tolerances(0.2, 0.2)))


def test_head_pose_mapping_errors(tmp_path: Path) -> None:
    _face_tracker_export(tmp_path / "face.tsv")
    m = tmp_path / "m.toml"
    base = '[speech]\nsource = "annotation"\n' + PARTS_TOML
    m.write_text(base + '[head_pose]\nposition = ["x", "y", "z"]\n')
    with pytest.raises(MappingError, match=r"head_pose\.angles"):
        import_head_pose(tmp_path / "face.tsv", m)
    m.write_text(base + '[head_pose]\nposition = ["x", "y", "z"]\nangles = ["yaw", "tilt"]\n'
                        'time = "timestamp"\n')
    with pytest.raises(ScenarioFileError, match="no column 'tilt'"):
        import_head_pose(tmp_path / "face.tsv", m)
    m.write_text(base + '[head_pose]\nposition = ["x", "y", "z"]\nangles = ["yaw", "pitch"]\n'
                        'time = "timestamp"\nsmoothing = 3\n')
    with pytest.raises(MappingError, match=r"head_pose\.smoothing"):
        import_head_pose(tmp_path / "face.tsv", m)
