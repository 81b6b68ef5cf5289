"""``eica bench replay``: what recording costs live, and how fast a recording replays.

``record_overhead_percent``: the gaze swarm (``configs/gaze.toml``) runs live,
in real time, in this process, without and with a ``Recorder`` on ``eica/**``:
after one unrecorded warm-up run (the first run of a process pays for imports
and first calls, which would count against the plain runs), ``rounds`` pairs of
``run_s`` runs, the order within a pair alternating so that drift of a shared
machine hits both alike; the figure is the median process CPU time of the
recorded runs over the plain ones' median, less one, in percent. Opening and
closing the MCAP file count as recording. On a shared machine runs of the same
kind differ by ±10%, more than recording costs: ``recorder_own_cpu_percent``
(not asked for) is the recorder's own work, timed by thread CPU time (its
bursts of encoding and writing, and closing the file), over the plain runs'
median CPU: the direct figure, which the noise does not swamp.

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

from eica_async import ComponentRegistry
from eica_async.codec import Codec
from eica_async.config import SwarmConfig, load_config
from eica_async.messages import MessageRegistry
from eica_async.recording import Recorder
from eica_async.runner import run
from eica_async.sessions import record, replay
from eica_async.swarm import make_node

from .behaviour import scenario_of

GAZE_CONFIG = Path(__file__).resolve().parents[2] / "configs" / "gaze.toml"


def bench_replay(run_s: float = 4.0, rounds: int = 4, replay_s: float = 20.0,
                 repeats: int = 5, config_path: str | Path = GAZE_CONFIG) -> dict[str, float]:
    """``{"record_overhead_percent": ..., "recorder_own_cpu_percent": ...,
    "replay_robot_s_per_wall_s": ...}``."""
    figures = replay_figures(run_s, rounds, replay_s, repeats, config_path)
    keys = ("record_overhead_percent", "recorder_own_cpu_percent", "replay_robot_s_per_wall_s")
    return {k: figures[k] for k in keys}


def replay_figures(run_s: float = 4.0, rounds: int = 4, replay_s: float = 20.0,
                   repeats: int = 5, config_path: str | Path = GAZE_CONFIG) -> dict[str, float]:
    """The two figures and what they are made of (CPU seconds, message counts)."""
    registry = ComponentRegistry.with_plugins()
    config = load_config(config_path, registry)
    scenario_of(config)  # generate (and cache) the scenario before anything is timed
    with tempfile.TemporaryDirectory() as tmp:
        live = Path(tmp) / "live.mcap"
        _live_cpu(config, registry, 1.0, False, live)  # warm-up, not counted
        cpu: dict[bool, list[float]] = {False: [], True: []}
        messages, own = 0, list[float]()
        for k in range(rounds):
            for recording in ((False, True) if k % 2 == 0 else (True, False)):
                used, n, mine = _live_cpu(config, registry, run_s, recording, live)
                cpu[recording].append(used)
                if recording:
                    messages, own = max(messages, n), [*own, mine]
        path = Path(tmp) / "replay.mcap"
        run(record, config, registry, path, replay_s, True)
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            run(lambda: replay(path, config, registry))
            walls.append(time.perf_counter() - t0)
        size = path.stat().st_size
    plain, recorded = statistics.median(cpu[False]), statistics.median(cpu[True])
    return {
        "record_overhead_percent": 100.0 * (recorded - plain) / plain,
        "replay_robot_s_per_wall_s": replay_s / min(walls),
        "recorder_own_cpu_percent": 100.0 * statistics.median(own) / plain,
        "live_cpu_s_plain_median": plain,
        "live_cpu_s_recorded_median": recorded,
        "live_s_each": run_s,
        "live_runs_each": float(rounds),
        "live_messages_per_recorded_run": float(messages),
        "replay_wall_s": min(walls),
        "replay_file_bytes": float(size),
    }


class _TimedRecorder(Recorder):
    """A recorder that adds up the CPU time of its own work (the encoding and writing of its
    bursts, and closing the file); the arrivals' stamping is the rest, a few µs each."""

    own_cpu_s = 0.0

    def flush(self) -> None:
        t0 = time.thread_time()
        super().flush()
        self.own_cpu_s += time.thread_time() - t0


def _live_cpu(config: SwarmConfig, registry: ComponentRegistry, seconds: float,
              recording: bool, path: Path) -> tuple[float, int, float]:
    """(process CPU s, messages recorded, the recorder's own CPU s) of one live run."""
    node = make_node(config, virtual=False, registry=registry)
    t0 = time.process_time()
    codec = Codec(MessageRegistry.with_plugins())
    recorder = _TimedRecorder(path, node.transport, node.clock, codec, {}) if recording else None
    run(node.run, seconds)
    if recorder is None:
        return time.process_time() - t0, 0, 0.0
    c0 = time.thread_time()
    recorder.close({"duration_s": repr(seconds)})
    own = recorder.own_cpu_s + time.thread_time() - c0  # close flushes too: counted once
    return time.process_time() - t0, recorder.count, own
