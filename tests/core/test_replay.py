"""Record a run, replay it: identical outputs; a change is located; bad files are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
from mcap.reader import make_reader

from eica_async import ComponentRegistry, SwarmConfig, load_config, run
from eica_async.record import RecordingError, Replayed, identical, read_entries, record, replay
from eica_async.record._replay import diff
from eica_async.record._sessions import _codec

ROOT = Path(__file__).resolve().parents[2]
REGISTRY = ComponentRegistry.with_plugins()


def _config() -> SwarmConfig:
    return load_config(ROOT / "configs" / "example.toml", REGISTRY)


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("rec") / "example.mcap"
    count = run(record, _config(), REGISTRY, path, 6.0, True)
    assert count > 1000
    return path


def _replay(path: Path, config: SwarmConfig) -> Replayed:
    return run(lambda: replay(path, config, REGISTRY))


def test_replay_in_virtual_time_is_identical_twice(recording: Path) -> None:
    first, second = _replay(recording, _config()), _replay(recording, _config())
    assert first.inputs == 600  # the noise source at 100 Hz for 6 s
    assert identical(first)
    assert identical(second)
    assert len(first.outputs) > 1000


def test_changed_parameter_names_the_first_divergence(recording: Path) -> None:
    cfg = _config()
    actors = tuple(dataclasses.replace(a, params={"threshold": 2.0}) if a.name == "startle" else a
                   for a in cfg.actors)  # the startle reflex never fires now
    result = _replay(recording, cfg.replace(actors=actors))
    assert not identical(result)
    changed = {d.key: d for d in diff(result.recorded_outputs, result.outputs, _codec())
               if d.differing}
    reflex = changed["eica/demo/reflex/startle"]
    assert reflex.replayed == 0 and reflex.recorded > 0
    # the first bang is at t = 2.5 s (noise every 2.5 s, after 0.5 s)
    assert reflex.first_divergence_s == pytest.approx(2.5, abs=0.02)
    assert "eica/demo/action/sweep" not in changed  # plans never see the reflex


def test_every_recording_is_valid_mcap_with_crcs(recording: Path) -> None:
    with recording.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        n = sum(1 for _ in reader.iter_messages())
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert n == summary.statistics.message_count
    entries, meta = read_entries(recording)
    assert len(entries) == n
    assert "[integrator]" in meta["config"] and meta["seed"] == "1"


def test_truncated_file_is_a_clear_error(recording: Path, tmp_path: Path) -> None:
    bad = tmp_path / "truncated.mcap"
    data = recording.read_bytes()
    bad.write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match=r"truncated\.mcap"):
        _replay(bad, _config())


def test_corrupted_file_is_a_clear_error(recording: Path, tmp_path: Path) -> None:
    bad = tmp_path / "corrupt.mcap"
    data = bytearray(recording.read_bytes())
    mid = len(data) // 2
    data[mid:mid + 16] = bytes(16)
    bad.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match=r"corrupt\.mcap"):
        read_entries(bad)


def test_not_a_recording(tmp_path: Path) -> None:
    bad = tmp_path / "hello.mcap"
    bad.write_text("hello")
    with pytest.raises(RecordingError, match=r"hello\.mcap"):
        read_entries(bad)
