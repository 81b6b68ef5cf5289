"""A virtual-time run of a multi-process config runs its groups in one process, the same
every time (over zenoh, virtual time raced ahead of delivery: two runs differed)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
DISTRIBUTED = ROOT / "configs" / "example-distributed.toml"


def _run(*extra: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "eica_async", "run", str(DISTRIBUTED),
                           "--virtual", *extra],
                          cwd=ROOT, capture_output=True, text=True, timeout=300, check=False)


def test_two_virtual_runs_of_the_distributed_example_are_identical(tmp_path: Path) -> None:
    traces = [tmp_path / "a.jsonl", tmp_path / "b.jsonl"]
    for trace in traces:
        out = _run("--duration", "3", "--trace", str(trace))
        assert out.returncode == 0, out.stderr
        assert "run in this process over the in-process bus, not over zenoh" in out.stderr
    first = traces[0].read_text()
    assert len(first.splitlines()) >= 290  # the 100 Hz integrator over 3 s: no holding still
    assert first == traces[1].read_text()


def test_one_group_in_virtual_time_over_zenoh_is_refused() -> None:
    out = _run("--duration", "3", "--group", "motion")
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "one group cannot run in virtual time" in lines[0], out.stderr
    assert lines[0].startswith("eica: ") and "example-distributed.toml" in lines[0]
