"""The gaze swarm recorded and replayed: identical outputs, located changes, bad files refused."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import pytest
from mcap.reader import make_reader

from eica_async import ComponentRegistry, Node, SwarmConfig, load_config, make_node, run
from eica_async.commands import build_parser
from eica_async.record import RecordingError, read_entries, record
from eica_async.record import _sessions as sessions_module
from eica_async.record._recording import PAYLOADS

from .conftest import ReplayThrough

ROOT = Path(__file__).resolve().parents[2]
GAZE = ROOT / "configs" / "gaze.toml"
REGISTRY = ComponentRegistry.with_plugins()
SECONDS = 20.0


def _config() -> SwarmConfig:
    return load_config(GAZE, REGISTRY)


@pytest.fixture(scope="module")
def gaze_recording(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("gaze") / "gaze-20s.mcap"
    count = run(record, _config(), REGISTRY, path, SECONDS, True)
    assert count > 10_000
    return path


def test_replay_is_identical_twice_in_a_row(gaze_recording: Path,
                                            replay_through: ReplayThrough) -> None:
    first = replay_through(gaze_recording, _config())
    second = replay_through(gaze_recording, _config())
    assert first.identical and second.identical
    assert first.replayed.inputs == second.replayed.inputs > 9000  # 460 Hz markers and more
    head = first.head
    # Robot-Head's 50 Hz over 20 s; Setup creates it at its first tick, so its first pose
    # comes one tick after the executer's first joint state
    assert len(head) == 999
    assert set(first.plans.intentionality) == {"lookAround", "followFace", "followObject",
                                               "followGaze"}
    assert first.diff()["identical"]


def test_changed_parameter_names_the_first_divergence(gaze_recording: Path,
                                                      replay_through: ReplayThrough) -> None:
    # Look-At-Human pulls followFace up twice as fast.
    out = replay_through(gaze_recording, _config(),
                         overrides={"look_at_human.rate_face": 0.4})
    assert not out.identical
    d = out.diff()
    robot = "eica/robovie"
    # The change is first visible where Setup creates the component with its parameters ...
    assert d["first_divergence_topic"] == f"{robot}/control/look_at_human"
    assert d["first_divergence_s"] == 0.0
    changed = {c["key"]: c for c in d["changed"]}
    # ... then travels: intentionality shifts -> the plan's actions -> commands -> the head.
    chain = [f"{robot}/control/followFace", f"{robot}/action/followFace",
             f"{robot}/command/head", f"{robot}/state/joints", f"{robot}/percept/robot_head"]
    firsts = [changed[k]["first_divergence_s"] for k in chain]
    assert firsts == sorted(firsts) and 0.0 < firsts[0] < SECONDS
    # what the robot perceives of the human alone is the same input, so the same percept
    # (the gaze map is not: the robot's own head is one of the places the human looks at)
    for same in ("percept/human_head", "percept/speaking", "percept/confirming"):
        assert f"{robot}/{same}" not in changed
    head = changed[f"{robot}/percept/robot_head"]
    assert head["max_angle_deg"] > 5.0
    before = [a for t, a in head["angle_series"] if t < head["first_divergence_s"]]
    assert before and max(before) == 0.0
    assert d["by_category"]["state"]["topic"] == f"{robot}/state/joints"


def test_cli_replay_diff_of_a_changed_config(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                             ) -> None:
    from .golden import GOLDEN

    golden = GOLDEN["gaze-builtin1-6s.mcap"]
    text = GAZE.read_text(encoding="utf-8")
    faster, n = re.subn(r"^rate_face = [0-9.]+", "rate_face = 0.6", text, flags=re.MULTILINE)
    assert n == 1 and text.count("rate_hz = 460.0") == 1
    changed = tmp_path / "gaze-changed.toml"
    # the golden's own player rate, and a faster followFace raise
    changed.write_text(faster.replace("rate_hz = 460.0", f"rate_hz = {golden.player_rate_hz}"),
                       encoding="utf-8")
    # the command's handler (cli.main would also configure logging for the whole process)
    args = build_parser().parse_args(["replay", str(golden.path), str(changed), "--virtual",
                                      "--diff"])
    assert args.func(args) == 1  # the outputs differ: as diff(1) says it
    out = capsys.readouterr().out
    report, _ = json.JSONDecoder().raw_decode(out[out.index('{\n "identical"'):])
    assert not report["identical"]
    assert report["first_divergence_topic"] == "eica/robovie/control/look_at_human"
    assert "eica/robovie/percept/robot_head" in {c["key"] for c in report["changed"]}


@pytest.mark.parametrize("damage", ["truncate", "corrupt_middle", "corrupt_end"])
def test_damaged_gaze_recording_replays_nothing(gaze_recording: Path, tmp_path: Path,
                                                damage: str, monkeypatch: pytest.MonkeyPatch,
                                                replay_through: ReplayThrough) -> None:
    data = bytearray(gaze_recording.read_bytes())
    if damage == "truncate":
        data = data[: len(data) * 2 // 3]
    else:
        at = len(data) // 2 if damage == "corrupt_middle" else len(data) - 4096
        data[at:at + 32] = bytes(b ^ 0xFF for b in data[at:at + 32])
    bad = tmp_path / f"{damage}.mcap"
    bad.write_bytes(bytes(data))
    started: list[object] = []

    def spy(*args: Any, **kwargs: Any) -> Node:
        started.append(args)
        return make_node(*args, **kwargs)

    monkeypatch.setattr(sessions_module, "make_node", spy)
    with pytest.raises(RecordingError, match=rf"{damage}\.mcap") as err:
        replay_through(bad, _config())
    assert started == []  # refused before any swarm was built: nothing replayed half-way
    # and it says what is wrong
    assert any(w in str(err.value) for w in ("CRC", "crc", "EndOfFile", "not a readable MCAP"))


def test_recording_is_valid_mcap_read_whole_with_crcs(gaze_recording: Path) -> None:
    with gaze_recording.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        n = sum(1 for _ in reader.iter_messages())
        summary = reader.get_summary()
    assert summary is not None and summary.statistics is not None
    assert n == summary.statistics.message_count
    assert {c.message_encoding for c in summary.channels.values()} == {"msgpack"}
    entries, meta = read_entries(gaze_recording)
    assert len(entries) == n
    assert meta["seed"] == "0" and meta["clock"] == "virtual"
    # this codec's own bytes: a replay compares the outputs without re-encoding them
    assert meta["payloads"] == PAYLOADS
    assert float(meta["duration_s"]) == SECONDS
    assert "[integrator]" in meta["config"]
