"""Relative paths in a config are read from the config's folder, not the working directory."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path
from typing import Any, ClassVar

import pytest

from eica_async import ComponentRegistry, ConfigError, ConfigPath, FileOrName, Process, load_config
from eica_async._core.paths import BUILTIN

ROOT = Path(__file__).resolve().parents[2]


@dataclasses.dataclass(frozen=True, slots=True)
class FileParams:
    model: ConfigPath | None = None
    source: FileOrName | None = None


class Reads(Process):
    Params: ClassVar[type[Any]] = FileParams


REGISTRY = ComponentRegistry()
REGISTRY.add("test.reads", Reads)


def _config(path: Path, params: str, extends: str | None = None) -> Path:
    head = f'extends = "{extends}"\n' if extends else ""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(f'{head}[[actors]]\nkind = "test.reads"\nname = "r"\n'
                    f'[actors.params]\n{params}\n', encoding="utf-8")
    return path


def _params(path: Path) -> FileParams:
    cfg = load_config(path, REGISTRY)
    built: FileParams = REGISTRY.params_for("test.reads", cfg.actors[0].params, cfg.file,
                                            "actors[0]")
    return built


@pytest.fixture
def elsewhere(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A working directory that holds none of the files."""
    cwd = tmp_path / "cwd"
    cwd.mkdir()
    monkeypatch.chdir(cwd)
    return cwd


def test_a_relative_path_is_read_from_the_config_folder(tmp_path: Path, elsewhere: Path
                                                        ) -> None:
    (tmp_path / "lab" / "robot.toml").parent.mkdir()
    (tmp_path / "lab" / "robot.toml").write_text("")
    params = _params(_config(tmp_path / "lab" / "swarm.toml", 'model = "robot.toml"'))
    assert params.model == str((tmp_path / "lab" / "robot.toml").resolve())


def test_a_base_config_names_its_files_from_its_own_folder(tmp_path: Path, elsewhere: Path
                                                           ) -> None:
    (tmp_path / "base").mkdir()
    (tmp_path / "base" / "robot.toml").write_text("")
    _config(tmp_path / "base" / "swarm.toml", 'model = "robot.toml"')
    child = tmp_path / "experiments" / "one.toml"
    child.parent.mkdir()
    child.write_text('extends = "../base/swarm.toml"\n[swarm]\nseed = 3\n', encoding="utf-8")
    params = _params(child)
    assert params.model == str((tmp_path / "base" / "robot.toml").resolve())


def test_a_copied_config_still_finds_the_builtin_files(tmp_path: Path, elsewhere: Path) -> None:
    params = _params(_config(tmp_path / "mine.toml", 'model = "robovie2.toml"'))
    assert params.model == str(BUILTIN / "robovie2.toml")


def test_a_missing_file_names_the_file_the_key_and_the_folders(tmp_path: Path,
                                                               elsewhere: Path) -> None:
    path = _config(tmp_path / "lab" / "swarm.toml", 'model = "robot.toml"')
    with pytest.raises(ConfigError) as info:
        load_config(path, REGISTRY)
    err = info.value
    assert (err.file, err.key, err.got) == (str(path), "actors[0].params.model", "robot.toml")
    assert str(path.parent.resolve()) in err.expected and str(BUILTIN) in err.expected


def test_names_with_a_scheme_are_kept_and_files_resolved(tmp_path: Path, elsewhere: Path
                                                         ) -> None:
    assert _params(_config(tmp_path / "a.toml", 'source = "builtin:2"')).source == "builtin:2"
    (tmp_path / "scene.mcap").write_text("")
    assert _params(_config(tmp_path / "b.toml", 'source = "scene.mcap"')).source == \
        str((tmp_path / "scene.mcap").resolve())


def test_an_extends_cycle_is_an_error_not_a_recursion(tmp_path: Path) -> None:
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(ConfigError, match=r"extends: expected a base that does not extend"):
        load_config(tmp_path / "a.toml")


def test_the_gaze_swarm_records_from_any_directory(tmp_path: Path) -> None:
    """The bug this pins: `eica record` from outside the checkout failed at the executer's
    start (``configs/robovie2.toml`` read from the working directory), with a traceback."""
    out = subprocess.run(
        [sys.executable, "-m", "eica_async", "record", str(ROOT / "configs" / "gaze.toml"),
         "--out", "g.mcap", "--virtual", "--duration", "1"],
        cwd=tmp_path, capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    from eica_async.record import read_entries

    entries, meta = read_entries(tmp_path / "g.mcap")
    assert entries and meta["outcome"] == "completed"


def test_a_scenario_file_may_have_a_colon_in_its_path(tmp_path: Path) -> None:
    from actors.gaze.player import PlayerParams, ScenarioPlayer

    folder = tmp_path / "run:1"
    folder.mkdir()
    (folder / "scene.mcap").write_text("")
    registry = ComponentRegistry()
    registry.add("gaze.scenario_player", ScenarioPlayer)
    path = folder / "swarm.toml"
    path.write_text('[[actors]]\nkind = "gaze.scenario_player"\nname = "p"\n'
                    '[actors.params]\nsource = "scene.mcap"\n', encoding="utf-8")
    cfg = load_config(path, registry)
    params: PlayerParams = registry.params_for("gaze.scenario_player", cfg.actors[0].params,
                                               cfg.file, "actors[0]")
    assert params.source == str((folder / "scene.mcap").resolve())
    bad = tmp_path / "bad.toml"
    bad.write_text('[[actors]]\nkind = "gaze.scenario_player"\nname = "p"\n'
                   '[actors.params]\nsource = "builtn:1"\n', encoding="utf-8")
    with pytest.raises(ConfigError, match=r"actors\[0\]\.params\.source: expected builtin:K"):
        load_config(bad, registry)
