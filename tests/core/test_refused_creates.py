"""Components a Setup creates are checked whole at load; a create refused at run time
fails the run (it ran a swarm other than the configured one)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from eica_async import ComponentRegistry, ConfigError, load_config

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "configs" / "example.toml"


def _with_setup(tmp: Path, component: str) -> Path:
    """The example swarm plus a gaze.setup that creates ``component`` (TOML lines)."""
    path = tmp / "setup.toml"
    path.write_text(EXAMPLE.read_text(encoding="utf-8") + f"""
[[actors]]
kind = "gaze.setup"
name = "setup"
group = "plans"

[[actors.params.components]]
{component}
""", encoding="utf-8")
    return path


@pytest.mark.parametrize(("component", "key", "expected"), [
    ('kind = "example.fixate"\nname = "glance"\nrate_hz = -1.0',
     "actors[6].params.components[0].rate_hz", "expected a rate > 0"),
    ('kind = "example.fixate"\nname = "glance"\nattentionality = -0.5',
     "actors[6].params.components[0].attentionality", "expected a number >= 0"),
    ('kind = "example.fixate"\nname = "a/b"',
     "actors[6].params.components[0].name", "expected a non-empty name without '/'"),
    ('kind = "example.fixate"\nname = "glance"\n[actors.params.components.params]\nyaw_rad = "x"',
     "actors[6].params.components[0].params.yaw_rad", "expected a finite number"),
])
def test_a_bad_value_in_a_setup_component_is_a_config_error_at_load(
        tmp_path: Path, component: str, key: str, expected: str) -> None:
    path = _with_setup(tmp_path, component)
    with pytest.raises(ConfigError) as info:
        load_config(path, ComponentRegistry.with_plugins())
    assert f"{path}: {key}: {expected}" in str(info.value)


def _eica(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "eica_async", *argv], capture_output=True,
                          text=True, timeout=300, check=False)


def test_a_setup_component_named_like_an_actor_is_a_config_error_at_load(
        tmp_path: Path) -> None:
    # the graph check sees what Setup will create: the clash is found before anything runs
    path = _with_setup(tmp_path, 'kind = "example.fixate"\nname = "sweep"')
    with pytest.raises(ConfigError) as info:
        load_config(path, ComponentRegistry.with_plugins())
    assert (f"{path}: actors[6].params.components[0].name: expected a name used once in the "
            "swarm, got 'sweep (also actors[0])'") in str(info.value)


def _with_late_clash(tmp: Path) -> Path:
    """The example swarm plus a second Steer whose run-time create ('glance', a name the
    config cannot know at load) clashes with an actor of that name."""
    path = tmp / "clash.toml"
    path.write_text(EXAMPLE.read_text(encoding="utf-8") + """
[[actors]]
kind = "example.sweep"
name = "glance"
group = "plans"

[[actors]]
kind = "example.steer"
name = "steer2"
group = "control"
[actors.params]
extra_plan_at_s = 0.5
""", encoding="utf-8")
    return path


@pytest.mark.timeout(300)  # a Python process starts: a minute on a loaded machine
def test_a_run_with_a_refused_create_fails(tmp_path: Path) -> None:
    # valid at load, refused at the create: 'glance' already runs, as another kind
    path = _with_late_clash(tmp_path)
    out = _eica("run", str(path), "--virtual", "--duration", "2")
    assert out.returncode == 2, out.stderr
    assert out.stderr.strip().splitlines()[-1].startswith(
        "eica: 1 create refused, so the swarm that ran is not the configured one: glance: "
        "name in use (running: example.sweep, asked: example.fixate)"), out.stderr


@pytest.mark.timeout(300)
def test_a_recording_with_a_refused_create_is_a_failed_one(tmp_path: Path) -> None:
    from eica_async.record import read_entries

    path = _with_late_clash(tmp_path)
    rec = tmp_path / "r.mcap"
    out = _eica("record", str(path), "--virtual", "--duration", "2", "--out", str(rec))
    assert out.returncode == 2, out.stderr
    assert "1 create refused" in out.stderr
    assert read_entries(tmp_path / "r.failed.mcap")[1]["outcome"] == "failed"
    assert not rec.exists()
