"""Config errors name the file, the key path and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest

from eica_async import ComponentRegistry, ConfigError, load_config
from eica_async.config import config_from_mapping

ROOT = Path(__file__).resolve().parents[2]


def test_example_config_loads() -> None:
    cfg = load_config(ROOT / "configs" / "example.toml", ComponentRegistry.with_plugins())
    assert cfg.swarm.robot == "demo"
    assert cfg.integrator is not None and cfg.integrator.channels["head"].mode == "blend"
    assert set(cfg.groups) == {"motion", "plans", "control"}


@pytest.mark.parametrize(("toml", "key", "expected"), [
    ('[swarm]\nseed = "one"\n', "swarm.seed", "an integer"),
    ('[clock]\nmode = "fast"\n', "clock.mode", "one of ['real', 'virtual']"),
    ('[[actors]]\nkind = "example.sweep"\nname = "s"\nattentionality = "high"\n',
     "actors[0].attentionality", "a finite number"),
    ('[[actors]]\nkind = "example.sweep"\nname = "s"\n[actors.params]\nperiod_s = "x"\n',
     "actors[0].params.period_s", "a finite number"),
    ('[[actors]]\nkind = "example.sweep"\nname = "s"\n[actors.params]\nspeed = 1\n',
     "actors[0].params.speed", "one of"),
    ('[[actors]]\nkind = "no.such"\nname = "s"\n', "actors[0].kind", "a registered kind"),
    ('[[actors]]\nname = "s"\n', "actors[0].kind", "a value of type str"),
    ('[integrator.channels.head]\nmode = "mix"\n', "integrator.channels.head.mode", "one of"),
    ('[supervision]\nmax_restarts = 1.5\n', "supervision.max_restarts", "an integer"),
    ('[[actors]]\nkind = "example.sweep"\nname = "a/b"\n', "actors[0]", "without '/'"),
])
def test_errors_carry_file_key_and_expectation(tmp_path: Path, toml: str, key: str,
                                               expected: str) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    with pytest.raises(ConfigError) as info:
        load_config(path, ComponentRegistry.with_plugins())
    msg = str(info.value)
    assert str(path) in msg and key in msg and expected in msg, msg


def test_duplicate_names_and_bad_toml(tmp_path: Path) -> None:
    dup = {"actors": [{"kind": "example.sweep", "name": "a"},
                      {"kind": "example.fixate", "name": "a"}]}
    with pytest.raises(ConfigError, match=r"actors\[1\]\.name"):
        config_from_mapping(dup, "dup.toml")
    path = tmp_path / "broken.toml"
    path.write_text("[swarm\n")
    with pytest.raises(ConfigError, match="valid TOML"):
        load_config(path)
    with pytest.raises(ConfigError, match="not found"):
        load_config(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="expected a readable TOML file, got 'Is a directory'"):
        load_config(tmp_path)
