"""`eica bench replay` in miniature: it runs, pairs its runs, and its figures add up
(no timed assertion: the figures themselves are the bench's to print)."""

from __future__ import annotations

import math

from actors.viewer.bench import replay_figures


def test_the_replay_bench_runs_and_its_figures_add_up() -> None:
    figures = replay_figures(run_s=0.3, rounds=2, replay_s=1.0, repeats=1)
    assert all(math.isfinite(v) for v in figures.values())
    assert figures["live_runs_each"] == 2.0
    assert figures["live_messages_per_recorded_run"] > 100
    assert figures["live_messages_published_per_plain_run"] > 100
    assert figures["recorder_own_cpu_percent"] > 0.0
    assert figures["recorder_own_us_per_message"] > 0.0
    assert figures["record_overhead_percent_iqr"] >= 0.0
    assert figures["replay_file_bytes"] > 0.0
