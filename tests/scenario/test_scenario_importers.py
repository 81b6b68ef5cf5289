from __future__ import annotations

import csv
import wave
from pathlib import Path

import ezc3d
import numpy as np
import pytest

from actors.scenario import MARKER_NAMES, Scenario, ScenarioFileError, read_scenario
from actors.scenario.format import write_scenario
from actors.scenario.importers import import_c3d, import_csv, load_mapping
from eica_async import ConfigError


def _mapping(tmp: Path, units: str, axes: str, extra: str = "") -> Path:
    lines = [f'"SRC_{n}" = "{n}"' for n in MARKER_NAMES]
    path = tmp / "mapping.toml"
    path.write_text(
        f'[source]\nunits = "{units}"\naxes = {axes}\n{extra}\n[markers]\n' + "\n".join(lines)
    )
    return path


def _source_xyz(s: Scenario, frames: int) -> np.ndarray:
    """Our positions (metres, our axes) turned into a recording in mm with axes (y, -x, z)."""
    ours = s.positions[:frames].astype(np.float64)
    src = np.stack([-ours[..., 1], ours[..., 0], ours[..., 2]], axis=-1)  # ours = (y_s, -x_s, z)
    return src * 1000.0


def test_c3d_written_by_ezc3d_imports(short: Scenario, tmp_path: Path) -> None:
    frames = 920
    src = _source_xyz(short, frames)  # (F, P, 3), NaN where invalid
    c3d = ezc3d.c3d()
    c3d["parameters"]["POINT"]["RATE"]["value"] = [460.0]
    c3d["parameters"]["POINT"]["LABELS"]["value"] = tuple(f"SRC_{n}" for n in MARKER_NAMES)
    c3d["parameters"]["POINT"]["UNITS"]["value"] = ["mm"]
    pts = np.ones((4, len(MARKER_NAMES), frames))
    pts[:3] = np.transpose(src, (2, 1, 0))
    c3d["data"]["points"] = pts
    path = tmp_path / "rec.c3d"
    c3d.write(str(path))
    mapping = _mapping(tmp_path, "mm", '["y", "-x", "z"]', '[speech]\nsource = "annotation"\n')
    got = import_c3d(path, mapping)
    assert got.rate_hz == 460.0 and got.n_frames == frames
    assert np.array_equal(got.valid, short.valid[:frames])
    ok = got.valid
    assert np.allclose(got.positions[ok], short.positions[:frames][ok], atol=1e-5)
    assert np.allclose(got.scene.parts["knob"], short.scene.parts["knob"], atol=1e-3)
    # The head layout estimated at the first full frame (he looks at the robot in the lead-in)
    # matches the true layout up to the origin (centroid) and a few degrees of sway.
    true = short.scene.head_layout - short.scene.head_layout.mean(axis=0)
    assert np.allclose(got.scene.head_layout, true, atol=0.01)
    out = tmp_path / "rec.mcap"
    write_scenario(out, got)
    assert read_scenario(out).truth is None


def test_csv_with_time_annotations_and_wav(short: Scenario, tmp_path: Path) -> None:
    frames = 460
    src = _source_xyz(short, frames) / 10.0  # cm
    path = tmp_path / "rec.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["time_s", *[f"SRC_{n}_{a}" for n in MARKER_NAMES for a in "xyz"]])
        for i in range(frames):
            cells = ["" if np.isnan(v) else f"{v:.6f}" for v in src[i].ravel()]
            w.writerow([f"{i / 460:.6f}", *cells])
    (tmp_path / "notes.csv").write_text(
        "kind,start_s,end_s\nutterance,0.1,0.6\nconfirming,0.5,0.9\nutterance,0.7,0.95\n"
    )
    with wave.open(str(tmp_path / "a.wav"), "wb") as wav:
        wav.setnchannels(1)
        wav.setsampwidth(2)
        wav.setframerate(16000)
        wav.writeframes((np.arange(16000) % 100).astype("<i2").tobytes())
    extra = '[annotations]\nfile = "notes.csv"\n[sound]\nwav = "a.wav"\n'
    got = import_csv(path, _mapping(tmp_path, "cm", '["y", "-x", "z"]', extra))
    assert got.rate_hz == pytest.approx(460.0, rel=1e-4)
    assert np.array_equal(got.valid, short.valid[:frames])
    assert np.allclose(got.positions[got.valid], short.positions[:frames][got.valid], atol=1e-5)
    assert got.utterances.tolist() == [[0.1, 0.6], [0.7, 0.95]]
    assert got.confirming.tolist() == [[0.5, 0.9]]
    assert got.sound.rate_hz == 16000 and got.sound.samples[99] == pytest.approx(99 / 32767)


def test_mapping_errors_name_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "m.toml"
    bad.write_text('[source]\nunits = "inch"\n[markers]\nA = "head_1"\n')
    with pytest.raises(ConfigError, match=r"source\.units"):
        load_mapping(bad)
    bad.write_text('[markers]\nA = "nose"\n')
    with pytest.raises(ConfigError, match=r"markers\.A"):
        load_mapping(bad)
    bad.write_text('[source]\naxes = ["x", "x", "z"]\n[markers]\nA = "head_1"\n')
    with pytest.raises(ConfigError, match=r"source\.axes"):
        load_mapping(bad)


def test_bad_recordings_are_clear_errors(tmp_path: Path) -> None:
    mapping = tmp_path / "m.toml"
    mapping.write_text('[source]\nrate_hz = 100.0\n[markers]\nA = "head_1"\n')
    junk = tmp_path / "junk.c3d"
    junk.write_bytes(b"not a c3d at all")
    with pytest.raises(ScenarioFileError, match=r"junk\.c3d"):
        import_c3d(junk, mapping)
    rec = tmp_path / "r.csv"
    rec.write_text("B_x,B_y,B_z\n1,2,3\n")
    with pytest.raises(ScenarioFileError, match="not in the recording"):
        import_csv(rec, mapping)
    rec.write_text("A_x,A_y,A_z\n1,two,3\n")
    with pytest.raises(ScenarioFileError, match="not a number"):
        import_csv(rec, mapping)
