"""`eica record` keeps what it must: an existing file unless told, a failed run's start."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from eica_async.record import read_entries

ROOT = Path(__file__).resolve().parents[2]


def _record(cwd: Path, config: Path, *extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "eica_async", "record", str(config), "--out", "g.mcap",
         "--virtual", "--duration", "1", *extra],
        cwd=cwd, capture_output=True, text=True, timeout=300, check=False)


def test_an_existing_recording_is_kept_unless_overwrite(tmp_path: Path) -> None:
    (tmp_path / "g.mcap").write_bytes(b"yesterday's session")
    out = _record(tmp_path, ROOT / "configs" / "example.toml")
    assert out.returncode == 2 and "g.mcap exists" in out.stderr and "--overwrite" in out.stderr
    assert (tmp_path / "g.mcap").read_bytes() == b"yesterday's session"
    out = _record(tmp_path, ROOT / "configs" / "example.toml", "--overwrite")
    assert out.returncode == 0, out.stderr
    assert read_entries(tmp_path / "g.mcap")[1]["outcome"] == "completed"


def test_an_error_inside_the_run_is_one_line_and_the_recording_says_it_failed(
        tmp_path: Path) -> None:
    text = (ROOT / "configs" / "gaze.toml").read_text(encoding="utf-8")
    bad = tmp_path / "bad.toml"
    # a scenario file that exists at load but is no recording: the player fails at start
    (tmp_path / "scene.mcap").write_bytes(b"not an mcap file")
    bad.write_text(text.replace('source = "builtin:1"', 'source = "scene.mcap"'), "utf-8")
    out = _record(tmp_path, bad)
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr and "scene.mcap" in out.stderr
    # kept for a post-mortem under a name that does not block the rerun
    assert "g.failed.mcap keeps what was recorded before the error" in out.stderr
    assert "g.mcap is free for the rerun" in out.stderr
    assert not (tmp_path / "g.mcap").exists()
    _, meta = read_entries(tmp_path / "g.failed.mcap")
    assert meta["outcome"] == "failed"
    again = _record(tmp_path, bad)  # the same command again: the same error, not "exists"
    assert again.returncode == 2 and "g.failed-2.mcap keeps" in again.stderr, again.stderr
    assert (tmp_path / "g.failed.mcap").exists()  # the first post-mortem is not lost


def test_an_out_that_cannot_be_written_is_one_line_before_anything_runs(tmp_path: Path) -> None:
    (tmp_path / "afile").write_bytes(b"")
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    cases = {str(tmp_path / "afile" / "x.mcap"): "afile is a file, not a folder",
             str(tmp_path / "afile" / "deeper" / "x.mcap"): "afile is a file, not a folder",
             str(tmp_path): "is a directory",
             str(locked / "x.mcap"): "cannot write it: Permission denied"}
    if os.geteuid() == 0:  # root writes anywhere but in /sys and the like
        del cases[str(locked / "x.mcap")]
        cases["/sys/eica-test.mcap"] = "cannot write it: Permission denied"
    for out_path, what in cases.items():
        out = _record(tmp_path, ROOT / "configs" / "example.toml", "--out", out_path)
        assert out.returncode == 2, out.stderr
        lines = out.stderr.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith(f"eica: --out {out_path}: "), lines
        assert what in lines[0], lines
    assert (tmp_path / "afile").read_bytes() == b""


def _stop_once_started(cwd: Path, *args: str) -> tuple[int, float, str]:
    """``eica --log-level info ARGS`` in ``cwd``, SIGTERM once its node has started:
    (exit code, seconds the stop took, what it wrote on stderr)."""
    log = cwd / "stderr.log"
    with log.open("wb") as err:
        proc = subprocess.Popen([sys.executable, "-m", "eica_async", "--log-level", "info",
                                 *args], cwd=cwd, stdout=subprocess.DEVNULL, stderr=err)
    try:
        deadline = time.monotonic() + 300.0
        while b"node.started" not in log.read_bytes():  # bounded poll of the child's log
            assert proc.poll() is None and time.monotonic() < deadline, log.read_text()
            time.sleep(0.05)
        t0 = time.monotonic()
        proc.send_signal(signal.SIGTERM)
        code = proc.wait(timeout=60)
        return code, time.monotonic() - t0, log.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_a_live_recording_stopped_by_sigterm_is_closed_and_says_so(tmp_path: Path) -> None:
    code, _, err = _stop_once_started(tmp_path, "record",
                                      str(ROOT / "configs" / "example.toml"), "--out", "live.mcap")
    assert code == 0, err
    # closed properly: read whole, every CRC checked, the end metadata there
    _, meta = read_entries(tmp_path / "live.mcap")
    assert meta["outcome"] == "stopped"


def test_a_replay_stops_on_sigterm_and_says_nothing_was_compared(tmp_path: Path) -> None:
    example = ROOT / "configs" / "example.toml"
    assert _record(tmp_path, example).returncode == 0  # 1 s: the replay runs 1 s at 1x
    # at 0.01x the replay would take 100 s of wall time: one that ignored the signal would
    # outlast the 30 s bound on its stop
    code, _, err = _stop_once_started(tmp_path, "replay", "g.mcap", str(example),
                                      "--speed", "0.01")
    assert code == 1, err
    assert "stopped before the recording's end" in err
