"""``eica bench replay``: what recording costs live, and how fast a recording replays.

``record_overhead_percent``: the gaze swarm (``configs/gaze.toml``) runs live,
in real time, in this process, without and with a ``Recorder`` on ``eica/**``:
after one unrecorded warm-up run (the first run of a process pays for imports
and first calls, which would count against the plain runs), ``rounds`` pairs of
``run_s`` runs, one plain and one recorded, the order within a pair alternating
so that drift of a shared machine hits both alike. The figure is the median
over the pairs of each pair's process CPU time recorded over plain, less one,
in percent: a pair's two runs are seconds apart, so a burst of load that lasts
longer than a run moves both (the medians of each kind taken apart, as before,
let such bursts land on one side). Opening and closing the MCAP file count as
recording. On a shared machine runs of the same kind differ by ±10% and more,
more than recording costs; the bench therefore also gives:

- ``recorder_own_cpu_percent``: the recorder's own work, timed by thread CPU time
  (its bursts of encoding and writing, and closing the file), over the plain runs'
  median CPU: the direct figure, which the noise does not swamp;
  ``recorder_own_us_per_message`` the same per recorded message;
- ``record_overhead_percent_iqr``: the spread (interquartile range) of the pairs'
  figures, so that a reader sees how much of the figure is noise.

``replay_robot_s_per_wall_s``: a ``replay_s`` virtual-time recording of the same
swarm is replayed in virtual time (reading, checking and decoding the file
included); robot seconds per wall second, the best of ``repeats``.

Benchmarks may read the wall clock; the logic never does.
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path
from typing import NamedTuple

from eica_async import (
    Codec,
    ComponentRegistry,
    MessageRegistry,
    SwarmConfig,
    load_config,
    make_node,
    run,
)
from eica_async.record import Recorder, record, replay

from .behaviour import scenario_of

GAZE_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "gaze.toml"


def bench_replay(run_s: float = 3.0, rounds: int = 14, replay_s: float = 20.0,
                 repeats: int = 5, config_path: str | Path = GAZE_CONFIG) -> dict[str, float]:
    """``{"record_overhead_percent": ..., "recorder_own_cpu_percent": ...,
    "replay_robot_s_per_wall_s": ...}`` and the figures that qualify them."""
    figures = replay_figures(run_s, rounds, replay_s, repeats, config_path)
    keys = ("record_overhead_percent", "recorder_own_cpu_percent", "replay_robot_s_per_wall_s",
            "record_overhead_percent_iqr", "recorder_own_us_per_message")
    return {k: figures[k] for k in keys}


def replay_figures(run_s: float = 3.0, rounds: int = 14, replay_s: float = 20.0,
                   repeats: int = 5, config_path: str | Path = GAZE_CONFIG) -> dict[str, float]:
    """The figures and what they are made of (CPU seconds, message counts)."""
    registry = ComponentRegistry.with_plugins()
    config = load_config(config_path, registry)
    scenario_of(config)  # generate (and cache) the scenario before anything is timed
    with tempfile.TemporaryDirectory() as tmp:
        live = Path(tmp) / "live.mcap"
        _live_run(config, registry, 1.0, False, live)  # warm-up, not counted
        pairs: list[dict[bool, _Run]] = []
        for k in range(rounds):
            pair = {}
            for recording in ((False, True) if k % 2 == 0 else (True, False)):
                pair[recording] = _live_run(config, registry, run_s, recording, live)
            pairs.append(pair)
        path = Path(tmp) / "replay.mcap"
        run(record, config, registry, path, replay_s, True)
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            run(lambda: replay(path, config, registry))
            walls.append(time.perf_counter() - t0)
        size = path.stat().st_size
    plain = statistics.median(p[False].cpu_s for p in pairs)
    recorded = [p[True] for p in pairs]
    overheads = [100.0 * (p[True].cpu_s / p[False].cpu_s - 1.0) for p in pairs]
    quartiles = statistics.quantiles(overheads, n=4) if len(overheads) > 1 else [0.0] * 3
    return {
        "record_overhead_percent": statistics.median(overheads),
        "replay_robot_s_per_wall_s": replay_s / min(walls),
        "recorder_own_cpu_percent": 100.0 * statistics.median(r.own_s for r in recorded) / plain,
        "recorder_own_us_per_message": 1e6 * statistics.median(
            r.own_s / max(1, r.recorded) for r in recorded),
        "record_overhead_percent_iqr": quartiles[2] - quartiles[0],
        "live_cpu_s_plain_median": plain,
        "live_cpu_s_recorded_median": statistics.median(r.cpu_s for r in recorded),
        "live_s_each": run_s,
        "live_runs_each": float(rounds),
        "live_messages_per_recorded_run": float(statistics.median(r.recorded for r in recorded)),
        "live_messages_published_per_plain_run": float(
            statistics.median(p[False].published for p in pairs)),
        "replay_wall_s": min(walls),
        "replay_file_bytes": float(size),
    }


class _Run(NamedTuple):
    cpu_s: float     # the process's CPU time over the run
    published: int   # messages the swarm published
    recorded: int    # messages the recorder kept (0: a plain run)
    own_s: float     # the recorder's own CPU time


class _TimedRecorder(Recorder):
    """A recorder that adds up the CPU time of its own work (the encoding and writing of its
    bursts, and closing the file); the arrivals' stamping is the rest, a few µs each."""

    own_cpu_s = 0.0

    def flush(self) -> None:
        t0 = time.thread_time()
        super().flush()
        self.own_cpu_s += time.thread_time() - t0

    def close(self, metadata: dict[str, str] | None = None) -> None:
        # the last flush is inside close: timed here once, not also by flush
        t0, before = time.thread_time(), self.own_cpu_s
        super().close(metadata)
        self.own_cpu_s = before + time.thread_time() - t0


def _live_run(config: SwarmConfig, registry: ComponentRegistry, seconds: float,
              recording: bool, path: Path) -> _Run:
    """One live run, recorded or not."""
    node = make_node(config, virtual=False, registry=registry)
    t0 = time.process_time()
    codec = Codec(MessageRegistry.with_plugins())
    recorder = _TimedRecorder(path, node.transport, node.clock, codec, {}) if recording else None
    run(node.run, seconds)
    if recorder is not None:
        recorder.close({"duration_s": repr(seconds)})
    used = time.process_time() - t0
    published = max(1, node.transport.stats.published)
    if recorder is None:
        return _Run(used, published, 0, 0.0)
    return _Run(used, published, recorder.count, recorder.own_cpu_s)
