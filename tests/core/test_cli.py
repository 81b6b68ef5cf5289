"""``eica run`` stops cleanly on SIGTERM and SIGINT, with status 0.

Every wait on a child process is bounded generously (a loaded 2-core machine can stall one
for seconds): the bounds catch a hang; no stopwatch is asserted.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _start(trace: Path, log: Path) -> subprocess.Popen[bytes]:
    with log.open("wb") as err:
        return subprocess.Popen(
            [sys.executable, "-m", "eica_async", "run",
             str(ROOT / "configs" / "example.toml"), "--trace", str(trace)],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=err)


def _wait_for_lines(path: Path, proc: subprocess.Popen[bytes], log: Path,
                    timeout: float = 300.0) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:  # polling a file another process writes: bounded
        if path.exists() and path.stat().st_size > 0:
            return
        assert proc.poll() is None, log.read_text()
        time.sleep(0.05)
    raise AssertionError("the swarm never produced a command")


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_signal_stops_the_swarm_cleanly(tmp_path: Path, sig: signal.Signals) -> None:
    trace, log = tmp_path / "trace.jsonl", tmp_path / "stderr.log"
    proc = _start(trace, log)
    try:
        _wait_for_lines(trace, proc, log)
        os.kill(proc.pid, sig)
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert code == 0, log.read_text()
    first = json.loads(trace.read_text().splitlines()[0])
    assert set(first) == {"t", "channel", "source", "command"}


def test_virtual_run_with_duration(tmp_path: Path) -> None:
    trace = tmp_path / "t.jsonl"
    out = subprocess.run(
        [sys.executable, "-m", "eica_async", "run", str(ROOT / "configs" / "example.toml"),
         "--virtual", "--duration", "3", "--trace", str(trace)],
        cwd=ROOT, capture_output=True, timeout=300, check=False)
    assert out.returncode == 0, out.stderr
    assert len(trace.read_text().splitlines()) >= 290  # 100 Hz integrator over 3 s


def test_bad_config_is_a_clear_error(tmp_path: Path) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text('[clock]\nmode = "warp"\n')
    out = subprocess.run([sys.executable, "-m", "eica_async", "run", str(bad)],
                         cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)
    assert out.returncode == 2
    assert "bad.toml: clock.mode: expected one of" in out.stderr


def test_a_bad_log_level_is_a_usage_error() -> None:
    from eica_async.commands import build_parser

    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(["--log-level", "loud", "run", "x.toml"])
    assert info.value.code == 2
    assert build_parser().parse_args(["--log-level", "INFO", "run", "x.toml"]).log_level == "info"


SECOND_SIGNAL = """
import os, signal, anyio
from eica_async._core import runner

async def main():
    async with anyio.create_task_group() as tg:
        await tg.start(runner.cancel_on_signals, tg.cancel_scope)
        os.kill(os.getpid(), signal.SIGTERM)           # the first: the stop begins
        try:
            await anyio.sleep_forever()
        finally:
            with anyio.CancelScope(shield=True):       # the stop, under way
                os.kill(os.getpid(), signal.SIGINT)    # the second: Ctrl-C as well
                await anyio.sleep(0.05)
                print("stopped cleanly")

before = signal.getsignal(signal.SIGINT)
runner.run(main)
print("handler restored:", signal.getsignal(signal.SIGINT) is before)
"""


@pytest.mark.parametrize("inherited", [signal.SIG_DFL, signal.SIG_IGN],
                         ids=["sigint-default", "sigint-ignored"])
def test_a_second_signal_while_stopping_does_not_break_the_clean_stop(
        inherited: signal.Handlers) -> None:
    """A terminal's Ctrl-C and a supervisor's SIGTERM together, or Ctrl-C pressed twice: the
    second, arriving while the stop is under way, must not become a KeyboardInterrupt; the
    handlers are given back as they were. A process started in the background by a shell
    without job control inherits SIGINT ignored (the test's old "handler restored: False"
    when the suite ran that way): both starts are tested."""
    def start_with() -> None:
        signal.signal(signal.SIGINT, inherited)

    out = subprocess.run([sys.executable, "-c", SECOND_SIGNAL], cwd=ROOT, capture_output=True,
                         text=True, timeout=300, check=False, preexec_fn=start_with)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split("\n")[:2] == ["stopped cleanly", "handler restored: True"]


STUCK_STOP = """
import os, signal, time, anyio
from eica_async._core import runner

runner.STOP_GRACE_S = 1.0

async def main():
    async with anyio.create_task_group() as tg:
        await tg.start(runner.cancel_on_signals, tg.cancel_scope)
        os.kill(os.getpid(), signal.SIGTERM)
        try:
            await anyio.sleep_forever()
        finally:
            print("stopping", flush=True)
            time.sleep(600)  # the stop stuck in a blocking call, as in native code

runner.run(main)
"""


def test_a_stop_that_hangs_ends_the_process_with_the_stacks_that_held_it() -> None:
    out = subprocess.run([sys.executable, "-c", STUCK_STOP], cwd=ROOT, capture_output=True,
                         text=True, timeout=300, check=False)
    assert out.stdout == "stopping\n"
    assert out.returncode == 1, out.stderr
    assert "Timeout (0:00:01)!" in out.stderr and "in main" in out.stderr, out.stderr


@pytest.mark.parametrize("argv", [
    ["run", "x.toml", "--duration", "-1"],
    ["run", "x.toml", "--duration", "nan"],
    ["record", "x.toml", "--out", "o.mcap", "--duration", "0"],
    ["replay", "r.mcap", "x.toml", "--speed", "0"],
    ["replay", "r.mcap", "x.toml", "--tolerance", "-1e-9"],
    ["launch", "x.toml", "--start-in", "-2"],
    ["evaluate", "--jobs", "-1"],
    ["evaluate", "--duration", "inf"],
    ["view", "r.mcap", "--marker-hz", "0"],
])
def test_out_of_range_numbers_are_usage_errors(argv: list[str],
                                              capsys: pytest.CaptureFixture[str]) -> None:
    from eica_async.commands import build_parser

    with pytest.raises(SystemExit) as info:
        build_parser().parse_args(argv)
    assert info.value.code == 2
    assert f"argument {argv[-2]}: expected" in capsys.readouterr().err


def _eica_run(*argv: str, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "eica_async", "run",
                           str(ROOT / "configs" / "example.toml"), *argv], cwd=ROOT,
                          capture_output=True, text=True, timeout=timeout, check=False)


def test_a_virtual_run_without_duration_is_refused() -> None:
    out = _eica_run("--virtual", timeout=120)  # it ran forever at full CPU, saying nothing
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "eica: a virtual-time run needs --duration (seconds of virtual time)"]


def test_a_real_time_run_prints_a_status_line_each_second_unless_quiet() -> None:
    out = _eica_run("--duration", "2.5")
    assert out.returncode == 0, out.stderr
    lines = [line for line in out.stderr.splitlines() if line.startswith("t ")]
    # about one a second (not a terminal: one line each); a loaded machine may shift them
    assert 1 <= len(lines) <= 3, out.stderr
    assert " 8 actors " in lines[-1] and " steps " in lines[-1]
    quiet = _eica_run("--duration", "2.5", "--quiet")
    assert quiet.returncode == 0 and not [x for x in quiet.stderr.splitlines()
                                          if x.startswith("t ")], quiet.stderr
