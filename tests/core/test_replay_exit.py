"""``eica replay``'s exit status, as diff(1)'s: 0 when the outputs are the recorded ones
(identical, or within ``--tolerance``), 1 when they differ, so a CI job can rely on it."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from eica_async import ComponentRegistry, load_config, run
from eica_async.commands import build_parser
from eica_async.record import record

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "configs" / "example.toml"


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path]:
    """A 2 s virtual recording of the example, and a config whose sweep weighs more."""
    tmp = tmp_path_factory.mktemp("replay-exit")
    registry = ComponentRegistry.with_plugins()
    path = tmp / "example.mcap"
    run(record, load_config(EXAMPLE, registry), registry, path, 2.0, True)
    text = EXAMPLE.read_text(encoding="utf-8")
    assert text.count("intentionality = 0.6") == 1
    changed = tmp / "changed.toml"
    changed.write_text(text.replace("intentionality = 0.6", "intentionality = 0.9"), "utf-8")
    return path, changed


def _replay(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, dict[str, Any], str]:
    """Exit code, the JSON it printed (after any log lines), stderr."""
    args = build_parser().parse_args(["replay", *argv])
    code = args.func(args)
    out = capsys.readouterr()
    start = out.out.index("\n{") + 1 if not out.out.startswith("{") else 0
    printed, _ = json.JSONDecoder().raw_decode(out.out[start:])
    return code, printed, out.err


@pytest.mark.parametrize("extra", [(), ("--tolerance", "1e-9"), ("--diff",)])
def test_the_same_outputs_exit_0(recorded: tuple[Path, Path], extra: tuple[str, ...],
                                 capsys: pytest.CaptureFixture[str]) -> None:
    code, printed, err = _replay(capsys, str(recorded[0]), str(EXAMPLE), *extra)
    assert code == 0, err
    assert printed["identical"] is True


@pytest.mark.parametrize("extra", [(), ("--tolerance", "1e-9"), ("--diff",)])
def test_differing_outputs_exit_1_and_say_so(recorded: tuple[Path, Path],
                                            extra: tuple[str, ...],
                                            capsys: pytest.CaptureFixture[str]) -> None:
    code, summary, err = _replay(capsys, str(recorded[0]), str(recorded[1]), *extra)
    assert code == 1
    assert summary["identical"] is False
    if "--tolerance" in extra:
        assert summary["within_tolerance"] is False
        assert "beyond --tolerance 1e-09" in err
    assert err.strip().splitlines()[-1].startswith("eica: the replayed outputs differ")
