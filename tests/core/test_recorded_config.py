"""A recording keeps its config's absolute path and a copy of it: ``eica view`` finds the
scenario from any folder, even once the config file is gone."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import pytest

from actors.viewer.cli import cmd_view, register
from eica_async import ComponentRegistry, load_config, run
from eica_async.record import read_entries, record

ROOT = Path(__file__).resolve().parents[2]


def _view(recording: str, out: Path, capsys: pytest.CaptureFixture[str]) -> tuple[bool, str]:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers())
    args = parser.parse_args(["view", recording, "--out", str(out), "--marker-hz", "2"])
    assert cmd_view(args) == 0
    captured = capsys.readouterr()
    report = json.loads(captured.out.strip().splitlines()[-1])
    return bool(report["behaviours"]), captured.err


@pytest.mark.timeout(300)  # a 2 s gaze run and three views: slow on a loaded machine
def test_view_finds_the_scenario_from_anywhere_and_from_the_copy(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    here, elsewhere = tmp_path / "project", tmp_path / "elsewhere"
    here.mkdir()
    elsewhere.mkdir()
    shutil.copy(ROOT / "configs" / "gaze.toml", here / "gaze.toml")
    monkeypatch.chdir(here)  # recorded as a newcomer does: `eica record gaze.toml ...`
    registry = ComponentRegistry.with_plugins()
    run(record, load_config("gaze.toml", registry), registry, "run.mcap", 2.0, True)
    assert read_entries("run.mcap")[1]["config_file"] == str(here / "gaze.toml")

    monkeypatch.chdir(elsewhere)
    recording = str(here / "run.mcap")
    behaviours, err = _view(recording, elsewhere / "a.rrd", capsys)
    assert behaviours, err
    (here / "gaze.toml").unlink()  # gone: the recording's own copy still names the scenario
    behaviours, err = _view(recording, elsewhere / "b.rrd", capsys)
    assert behaviours, err
