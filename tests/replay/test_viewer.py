"""``eica view``: a Rerun file of a recording; JSON copies for Foxglove."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from mcap.reader import make_reader
from rerun.chunk import RrdReader

from actors.viewer import default_tolerances, scenario_of, write_rrd
from actors.viewer.cli import cmd_view, register
from eica_async import Codec, ComponentRegistry, MessageRegistry, run
from eica_async.record import read_entries, record
from eica_async.record._recording import to_json

from .golden import GOLDEN, golden_config

GAZE = GOLDEN["gaze-builtin1-6s.mcap"]


def _entities(path: Path) -> dict[str, int]:
    store = RrdReader(path).store()
    rows: dict[str, int] = {}
    for line in store.summary().splitlines():
        name, _, rest = line.partition(" rows=")
        if rest:
            rows[name.strip()] = rows.get(name.strip(), 0) + int(rest.split()[0])
    return rows


def test_rerun_file_shows_scene_plans_and_behaviours(tmp_path: Path) -> None:
    config = golden_config(GAZE.name)
    out = tmp_path / "gaze.rrd"
    stats = write_rrd(GAZE.path, out, marker_hz=10.0, scenario=scenario_of(config),
                      tolerances=default_tolerances())
    assert out.stat().st_size > 10_000
    assert stats.marker_frames == 60  # 10 Hz of 6 s
    assert stats.plans == ("followFace", "followGaze", "followObject", "lookAround")
    assert stats.behaviours
    rows = _entities(out)
    assert rows["/scene/markers"] == 60
    assert rows["/scene/robot_head/line_of_sight"] == 299  # Robot-Head's 50 Hz, from tick 2
    assert rows["/scene/human_head/line_of_sight"] > 200
    assert rows["/scene/gaze_map"] == stats.gaze_map_frames > 0
    for plan in stats.plans:
        assert rows[f"/plans/intentionality/{plan}"] > 0
    for b in ("gaze_toward_instructor", "mutual_gaze", "mutual_attention"):
        assert rows[f"/behaviours/{b}"] == 299  # one per robot head pose


def test_eica_view_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    out = tmp_path / "example.rrd"
    args = parser.parse_args(["view", str(GOLDEN["example-6s.mcap"].path), "--out", str(out)])
    assert cmd_view(args) == 0
    said = capsys.readouterr()
    report = json.loads(said.out)
    assert report["out"] == str(out) and not report["behaviours"]  # no scenario in it
    # and it says why, in one line
    assert report["no_behaviours"] and said.err.count("\n") == 1
    assert said.err.startswith("no behaviour figures: ")
    assert RrdReader(out).recordings()


def test_json_copies_for_foxglove(tmp_path: Path) -> None:
    registry = ComponentRegistry.with_plugins()
    path = tmp_path / "json.mcap"
    topics = ["eica/robovie/state/**", "eica/robovie/percept/gaze_map"]
    run(lambda: record(golden_config(GAZE.name, registry), registry, path, 1.0, True,
                       json_topics=topics))
    entries, _ = read_entries(path)  # the recording proper: the msgpack channels only
    codec = Codec(MessageRegistry.with_plugins())
    wanted = {e.seq: e for e in entries
              if e.key.split("/")[2] == "state" or e.key.endswith("percept/gaze_map")}
    assert len(wanted) >= 50  # the joint states alone: 50 Hz
    copies = 0
    with path.open("rb") as fh:
        reader = make_reader(fh, validate_crcs=True)
        for schema, channel, message in reader.iter_messages():
            if channel.message_encoding != "json":
                continue
            assert schema is None and channel.schema_id == 0  # schemaless JSON
            original = wanted[message.sequence]
            assert channel.topic == "json/" + original.key
            assert json.loads(message.data) == to_json(codec.decode(original.data))
            copies += 1
    assert copies == len(wanted)
