"""Config errors name the file, the key path and what was expected."""

from __future__ import annotations

from pathlib import Path

import pytest

from eica_async import ComponentRegistry, ConfigError, config_from_mapping, load_config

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
    ('[[actors]]\nkind = "example.sweep"\nname = "a/b"\n', "actors[0].name", "without '/'"),
    # a rate of 0 or less, anywhere: the field named, the expectation in words
    ('[integrator]\nrate_hz = 0\n', "integrator.rate_hz", "expected a rate > 0"),
    ('[integrator]\nrate_hz = -1\n', "integrator.rate_hz", "got -1.0"),
    ('[integrator]\nthreshold = 1.5\n', "integrator.threshold", "in [0, 1]"),
    ('[[actors]]\nkind = "example.sweep"\nname = "s"\nrate_hz = 0\n', "actors[0].rate_hz",
     "expected a rate > 0 (ticks per second), got 0.0"),
    ('[[actors]]\nkind = "example.sweep"\nname = "s"\nattentionality = -1\n',
     "actors[0].attentionality", "expected a number >= 0"),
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


@pytest.mark.timeout(300)  # a Python process starts: a minute on a loaded machine
def test_a_zero_integrator_rate_is_one_line_and_exit_2_before_anything_runs(
        tmp_path: Path) -> None:
    import subprocess
    import sys

    bad = tmp_path / "bad.toml"
    bad.write_text(f'extends = "{ROOT / "configs" / "example.toml"}"\n[integrator]\nrate_hz = 0\n')
    out = subprocess.run([sys.executable, "-m", "eica_async", "run", str(bad), "--virtual",
                          "--duration", "1"], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300, check=False)
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        f"eica: {bad}: integrator.rate_hz: expected a rate > 0 (cycles per second), got 0.0"]
