from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import pytest

import actors.scenario as pkg
from actors.scenario import read_scenario
from actors.scenario.cli import register


def _run(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="eica")
    register(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    rc: int = args.func(args)
    return rc


def test_generate_and_info(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "s.mcap"
    argv = ["scenario", "generate", "--seed", "42", "--duration", "15", "--out", str(out)]
    assert _run(argv) == 0
    s = read_scenario(out)
    assert s.meta["seed"] == 42 and s.duration_s == pytest.approx(15.0)
    assert _run(["scenario", "info", str(out)]) == 0
    text = capsys.readouterr().out
    assert "seed-42" in text and "15.0 s" in text and "looks at the robot" in text


def test_bad_input_is_one_eica_line_and_exit_2(tmp_path: Path) -> None:
    """As every other command: eica's main prints "eica: ..." and exits 2. (In a child
    process: main configures the process's logging, which must not outlive this test.)"""
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"nope")
    mapping = tmp_path / "m.toml"
    mapping.write_text('[markers]\nA = "head_1"\n')
    for argv in (["scenario", "info", str(bad)],
                 ["scenario", "generate", "--builtin", "9", "--out", str(tmp_path / "x")],
                 ["scenario", "import", "--format", "csv", "--mapping", str(mapping),
                  str(tmp_path / "missing.csv"), "--out", str(tmp_path / "o.mcap")]):
        out = subprocess.run([sys.executable, "-m", "eica_async", *argv],
                             capture_output=True, text=True, timeout=300, check=False)
        assert out.returncode == 2, (argv, out.stderr)
        err = out.stderr.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("eica: "), (argv, err)
    assert not (tmp_path / "x").exists() and not (tmp_path / "o.mcap").exists()


def test_public_names() -> None:
    assert sorted(pkg.__all__) == sorted(set(pkg.__all__))
    for name in pkg.__all__:
        assert hasattr(pkg, name), name
