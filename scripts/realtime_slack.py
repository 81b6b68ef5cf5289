#!/usr/bin/env python3
"""The gaze swarm live (real clock) at a given timer slack: what a wake-up grid saves and costs.

    .venv/bin/python scripts/realtime_slack.py 0.005 [SECONDS] [--runtime-only]

Prints one JSON object: CPU over wall in % of one core (as ``eica bench gaze``'s
``realtime_cpu_percent``), its user/system split, passes of the event loop per second
(each is one ``select()``), slot timers fired per second, ticks per second, every actor's
tick lateness (p50/p90/p99 µs, the time from a tick's deadline to its step), overruns and
skipped ticks, and the CPU of each half second. ``--runtime-only`` removes the steps' work
(Setup's kept), as ``runtime_only_robot_s_per_wall_s`` does: what the runtime alone costs
at these rates (decision 0217).
"""

from __future__ import annotations

import dataclasses
import json
import os
import selectors
import sys
import threading
import time
from typing import Any

from actors.gaze.bench import _runtime_only
from actors.gaze.session import DEFAULT_CONFIG, with_scenario
from actors.scenario import builtin_scenario
from eica_async import ComponentRegistry, load_config, make_node
from eica_async import run as run_node


def main(argv: list[str]) -> dict[str, Any]:
    args = [a for a in argv if not a.startswith("--")]
    slack, seconds = float(args[0]), float(args[1]) if len(args) > 1 else 10.0
    passes = [0]
    select = selectors.SelectSelector.select

    def counted(self: selectors.SelectSelector, timeout: float | None = None) -> Any:
        passes[0] += 1
        return select(self, timeout)

    selectors.SelectSelector.select = counted  # type: ignore[method-assign]
    registry = ComponentRegistry.with_plugins()
    config = with_scenario(load_config(DEFAULT_CONFIG, registry), builtin_scenario(0), 0.0, 0)
    config = config.replace(scheduling=dataclasses.replace(config.scheduling,
                                                           timer_slack_s=slack))
    node = make_node(config, virtual=False, registry=registry)
    if "--runtime-only" in argv:
        node.scheduler.wrap_step(_runtime_only({}))
    late: dict[str, list[float]] = {}
    spawn = node.spawn

    async def spawn_timed(spec: Any) -> Any:
        h = await spawn(spec)
        h.lateness = late.setdefault(spec.name, [])
        return h

    node.spawn = spawn_timed  # type: ignore[method-assign]
    samples: list[tuple[float, float]] = []
    stop = threading.Event()
    wall0, cpu0, times0 = time.perf_counter(), time.process_time(), os.times()

    def sample() -> None:
        while not stop.wait(0.5):
            samples.append((time.perf_counter() - wall0, time.process_time() - cpu0))

    threading.Thread(target=sample, daemon=True).start()
    run_node(node.run, seconds)
    wall, cpu, times1 = time.perf_counter() - wall0, time.process_time() - cpu0, os.times()
    stop.set()
    lat = sorted(x for v in late.values() for x in v)

    def pct(p: float) -> float:
        return 1e6 * lat[min(len(lat) - 1, int(p / 100 * len(lat)))] if lat else float("nan")

    ticking = [h.ticking for h in node.handles.values()]
    halves = list(zip([(0.0, 0.0), *samples], samples, strict=False))
    return {
        "timer_slack_ms": slack * 1e3, "cpu_percent": 100 * cpu / wall,
        "user_s": times1.user - times0.user, "system_s": times1.system - times0.system,
        "loop_passes_per_s": passes[0] / wall,
        "slot_wakeups_per_s": getattr(node.scheduler, "slot_wakeups", 0) / wall,
        "ticks_per_s": len(lat) / wall,
        "lateness_p50_us": pct(50), "lateness_p90_us": pct(90), "lateness_p99_us": pct(99),
        "overruns": sum(t.overruns for t in ticking), "skipped": sum(t.skipped for t in ticking),
        "cpu_percent_per_half_s": [round(100 * (c1 - c0) / (w1 - w0), 1)
                                   for (w0, c0), (w1, c1) in halves],
    }


if __name__ == "__main__":
    print(json.dumps(main(sys.argv[1:])))
