"""`eica bench gaze`'s figures: the keys the issue names, and a runtime-only run that steps
the same actors as often as the full swarm (so it is the ceiling for these rates)."""

from __future__ import annotations

import pytest

from actors.gaze.bench import bench_gaze


@pytest.mark.timeout(120)
def test_bench_gaze_reports_its_keys_and_a_runtime_only_run_of_the_same_steps() -> None:
    figures = bench_gaze(duration_s=2.0, realtime_s=0.5, repeats=1)
    for key in ("robot_s_per_wall_s", "realtime_cpu_percent", "runtime_only_robot_s_per_wall_s"):
        assert figures[key] > 0.0
    assert figures["runtime_only_steps_per_robot_s"] == figures["steps_per_robot_s"]
    # 460 Hz player alone is 460 steps a robot-second; every other actor adds its own
    assert figures["steps_per_robot_s"] > 460.0
    assert set(figures["per_actor_us_per_step"]) >= {"human_head", "executer", "scenario"}
