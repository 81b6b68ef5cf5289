"""``eica status`` says why its table is empty, and never cuts a name short."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from eica_async._cli.status import render

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.timeout(300)  # a Python process starts: a minute on a loaded machine
def test_no_actor_found_is_exit_1_with_a_hint() -> None:
    out = subprocess.run([sys.executable, "-m", "eica_async", "status",
                          str(ROOT / "configs" / "example.toml"), "--wait", "0.2"],
                         capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 1
    assert out.stderr.strip().splitlines()[-1].startswith(
        "eica: status: no actor of robot 'demo' answered within 0.2 s"), out.stderr


def _row(name: str) -> dict[str, object]:
    return {"actor": name, "alive": True, "kind": "motor_plan", "node": "perception_and_plans",
            "attentionality": 1.0, "intentionality": 0.123456, "rate_hz": 460.0,
            "ticks": 123456789, "overruns": 12, "restarts": 0, "drops": 3, "rejected": 0}


def test_names_are_whole_when_not_on_a_terminal(capsys: pytest.CaptureFixture[str]) -> None:
    names = ["mutual_attention_process", "follow_gaze_with_a_long_name", "integrator"]
    render([_row(n) for n in names])
    out = capsys.readouterr().out
    for name in [*names, "perception_and_plans", "motor_plan"]:
        assert name in out, out
    assert "…" not in out


def test_names_fold_rather_than_cut_at_80_columns(monkeypatch: pytest.MonkeyPatch,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    import rich.console

    real = rich.console.Console

    def terminal(*args: object, **kwargs: object) -> rich.console.Console:
        return real(*args, **{**kwargs, "width": 80, "force_terminal": True,  # type: ignore[arg-type]
                              "color_system": None})

    monkeypatch.setattr(rich.console, "Console", terminal)
    render([_row("mutual_attention_process")])
    out = capsys.readouterr().out
    assert all(len(line) <= 80 for line in out.splitlines()), out
    assert "…" not in out  # folded onto more lines, never "mut…"
    first_column = "".join(line.split()[0] for line in out.splitlines()[4:7])
    assert first_column == "mutual_attention_process", out
    assert "rej" in out.splitlines()[2]  # every column is there


def test_gone_actors_and_a_holding_executer_fit_80_columns(
        monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    import time

    import rich.console

    real = rich.console.Console

    def terminal(*args: object, **kwargs: object) -> rich.console.Console:
        return real(*args, **{**kwargs, "width": 80, "force_terminal": True,  # type: ignore[arg-type]
                              "color_system": None})

    monkeypatch.setattr(rich.console, "Console", terminal)
    now = time.time()
    executer = {**_row("executer"), "kind": "executer", "hold": "hold_commander_lost",
                "hold_since": now - 75}
    render([executer, {"actor": "integrator", "alive": False, "gone_since": now - 75}])
    out = capsys.readouterr().out
    assert all(len(line) <= 80 for line in out.splitlines()), out
    text = " ".join(out.split())  # long lines wrap at 80
    assert " gone " in out and "gone since " in text and "(75s ago): integrator" in text
    assert "executer executer: HOLDING the robot since" in text and "(75s)" in text
    assert "its commander vanished" in text
