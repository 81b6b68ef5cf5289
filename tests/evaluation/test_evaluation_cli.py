"""A tiny real evaluation through the command: 1 scenario, noise-free + 1 level, 20 s runs.

Every run is the real thing (the full gaze swarm in worker processes); the figures are not
checked against goals here, only that the report is complete and consistent.
"""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import psutil
import pytest

from actors.evaluation.cli import _command, register

ROOT = Path(__file__).resolve().parents[2]


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    return parser.parse_args(["evaluate", *argv])


@pytest.fixture(scope="module")
def report(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("evaluate")
    args = _args("--out", str(out), "--scenarios", "1", "--levels", "0.5", "--duration", "20",
                 "--jobs", "2", "--no-progress")
    assert args.func(args) == 0
    return out


def test_a_tiny_evaluation_writes_a_complete_report(report: Path) -> None:
    r = json.loads((report / "results.json").read_text())
    for b in ("mutual_gaze", "gaze_toward_instructor", "mutual_attention"):
        assert 0.0 <= r["table1"][b]["mean"] <= 100.0
        assert r["table1"][b]["std"] == 0.0  # one scenario
    assert r["n_runs"] == 2
    assert r["robot_s"] == pytest.approx(40.0, abs=0.1)
    assert r["wall_s"] > 0 and r["peak_rss_mb"] > 0
    assert r["noise"]["levels"] == [0.0, 0.5]
    assert r["calibration"]["seeds_run"]["reported"] == [101]
    assert r["command"].startswith("eica evaluate --out")
    assert {"fig3_intentionality.png", "fig5_behaviour_vs_noise.png"} <= set(r["figures"])
    for run in r["runs"]:
        assert run["pose_samples"] > 0 and run["robot_s"] == pytest.approx(20.0, abs=0.1)
    assert "## Table I" in (report / "report.md").read_text()
    # the swarm it ran, drawn (graphviz is one of .ci/debian-packages.txt)
    assert r["graph"] == "graph.svg" and "human_head" in (report / "graph.svg").read_text()
    assert "![the gaze swarm](graph.svg)" in (report / "report.md").read_text()


def test_the_noise_free_run_is_table1(report: Path) -> None:
    r = json.loads((report / "results.json").read_text())
    clean = next(run for run in r["runs"] if run["level"] == 0.0)
    for b in ("mutual_gaze", "gaze_toward_instructor", "mutual_attention"):
        assert r["table1"][b]["mean"] == pytest.approx(clean["metrics"][b])
        assert r["noise"][b]["mean"][0] == pytest.approx(clean["metrics"][b])


def test_a_bad_scenario_number_is_a_clear_error(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    args = _args("--out", str(tmp_path), "--scenarios", "9", "--no-progress")
    assert args.func(args) == 1
    assert "no built-in scenario [9]" in capsys.readouterr().err


def test_a_cut_too_short_to_measure_is_refused(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    args = _args("--out", str(tmp_path / "r"), "--scenarios", "1", "--levels", "--duration",
                 "0.01", "--no-progress")
    assert args.func(args) == 1
    assert "--duration 0.01: too short to measure anything" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()  # refused before anything ran


def test_a_missing_scenario_config_is_a_clear_error(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    args = _args("--out", str(tmp_path), "--scenario-config", str(tmp_path / "none.toml"),
                 "--no-progress")
    assert args.func(args) == 1
    assert "none.toml" in capsys.readouterr().err
    assert not (tmp_path / "results.json").exists()


def test_the_scenario_config_is_in_the_reproducing_command() -> None:
    args = _args("--out", "r", "--seeds", "3", "--scenario-config", "x.toml")
    assert _command(args).endswith("--scenario-config x.toml")


def test_a_bad_gaze_config_is_refused_before_any_run(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    missing = tmp_path / "no-such-gaze.toml"
    gaze = (ROOT / "configs" / "gaze.toml").read_text(encoding="utf-8")
    bad = tmp_path / "bad-gaze.toml"  # a component under gaze.setup with a negative rate
    bad.write_text(gaze.replace("rate_hz = 20.0    # ticks per second at attentionality 1",
                                "rate_hz = -1.0", 1), encoding="utf-8")
    assert bad.read_text(encoding="utf-8") != gaze
    for config, what in ((missing, "no-such-gaze.toml: <file>: expected an existing file"),
                         (bad, "bad-gaze.toml: actors[")):
        args = _args("--out", str(tmp_path / "r"), "--scenarios", "1", "--levels",
                     "--duration", "5", "--jobs", "1", "--gaze-config", str(config),
                     "--no-progress")
        assert args.func(args) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and what in err[0], err
        assert not (tmp_path / "r").exists()  # refused before anything ran
    assert ".params.components[" in err[0] and "rate_hz: expected a rate > 0" in err[0], err


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid``."""
    try:
        return {p.pid for p in psutil.Process(pid).children(recursive=True)}
    except psutil.NoSuchProcess:
        return set()


def _alive(pid: int) -> bool:
    try:
        return psutil.Process(pid).status() != psutil.STATUS_ZOMBIE
    except psutil.NoSuchProcess:
        return False


def test_sigterm_keeps_the_finished_runs_writes_a_partial_report_and_resume_ends_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """SIGTERM once the first run is stored: exit 143, a report marked partial with the
    count, the workers gone; ``--resume`` then runs only the missing run. The stop is a
    real signal to a real command; the rerun and the resume call the same handler here
    (two interpreters and their imports fewer)."""
    out = tmp_path / "r"
    argv = ["evaluate", "--out", str(out), "--scenarios", "1", "2", "--levels", "--duration",
            "10", "--jobs", "1", "--no-progress"]
    cmd = [sys.executable, "-m", "eica_async", *argv]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 600.0  # a loaded machine: minutes for the first run
        while not list(out.glob("runs/run-*.json")) and time.monotonic() < deadline:
            assert proc.poll() is None, proc.communicate()[1]
            time.sleep(0.05)
        # one worker: the second run cannot end in the moment the signal takes to arrive
        workers = _descendants(proc.pid)
        assert workers
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 128 + signal.SIGTERM, err
        assert "interrupted (SIGTERM): 1 of 2 runs done; wrote a PARTIAL report" in err, err
        assert "--resume" in err.strip().splitlines()[-1]
        assert (out / "report.md").read_text().startswith("> **PARTIAL REPORT: 1 of 2 runs")
        r = json.loads((out / "results.json").read_text())
        assert r["partial"] and r["n_runs"] == 1 and r["missing"] == ["builtin:2 at noise 0"]
        deadline = time.monotonic() + 60.0
        while any(_alive(p) for p in workers) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not any(_alive(p) for p in workers)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate(timeout=60)
    capsys.readouterr()
    again = _args(*argv[1:])
    assert again.func(again) == 1
    assert "add --resume to continue it" in capsys.readouterr().err
    resumed = _args(*argv[1:], "--resume")
    assert resumed.func(resumed) == 0
    assert "2 runs (1 of them from the earlier evaluation)" in capsys.readouterr().out
    r = json.loads((out / "results.json").read_text())
    assert not r["partial"] and r["resumed_runs"] == 1 and r["n_runs"] == 2
