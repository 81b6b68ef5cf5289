"""The work of one evaluation worker: build a scenario once, run the gaze swarm on it.

A scenario is built (generated) once per evaluation, by whichever worker gets the job, and
handed to the others as a pickle in the evaluation's scratch folder; each worker keeps the
last ones it built or loaded, since runs come scenario by scenario (generating costs ~2 s, loading a
pickle ~10 ms). Each run is one `run_scenario` (the full swarm of the gaze config, in virtual
time, adding the noise itself), and its figures are computed from the run's head pose
against the scenario's ground truth.
"""

from __future__ import annotations

import collections
import ctypes
import dataclasses
import importlib
import os
import pickle
import resource
import signal
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from actors.evaluation.errors import EvaluationError
from actors.evaluation.measure import run_figures
from actors.evaluation.truth import truth_kind
from actors.gaze.run import GazeRun
from actors.gaze.session import run_scenario
from actors.scenario import Scenario, Tolerances, builtin_scenario, load_config, read_scenario
from actors.scenario.generator import generate_for_seed
from actors.scenario.model import intervals_array
from eica_async import Category, ComponentRegistry, IntegratorTrace, Message
from eica_async import load_config as load_swarm_config
from eica_async.commands import configure_logging, exit_with


@dataclass(frozen=True, slots=True)
class Source:
    """Where a scenario comes from: built-in K (1-based), the synthetic explainer of a seed,
    or a scenario file (an imported recording; `number` is its place on the command line)."""

    kind: str  # "builtin" | "seed" | "file"
    number: int
    group: str = "reported"  # "reported" | "calibration" | "heldout"
    path: str = ""  # the scenario file (kind "file")

    @property
    def label(self) -> str:
        if self.kind == "file":
            return f"file:{Path(self.path).name}"
        return f"builtin:{self.number}" if self.kind == "builtin" else f"seed:{self.number}"


@dataclass(frozen=True, slots=True)
class Built:
    """A built scenario, pickled in the scratch folder."""

    source: Source
    path: Path
    name: str
    seed: int
    duration_s: float
    build_s: float
    cpu_s: float  # CPU seconds of the build (independent of other load on the machine)
    truth: str = "generator"  # what the figures are measured against (truth.truth_kind)
    tracked_head: bool = False  # the head pose comes from a tracker's poses (no head markers)


@dataclass(frozen=True, slots=True)
class RunSpec:
    source: Source
    level: float  # error level as a fraction, 0 for the noise-free run
    noise_seed: int
    gaze_config: Path
    keep_series: bool = False  # return the plans' intentionality (Fig. 3)


@dataclass(frozen=True, slots=True)
class RunResult:
    source: Source
    scenario: str
    seed: int
    level: float
    metrics: dict[str, float]
    robot_s: float
    wall_s: float
    cpu_s: float  # CPU seconds of the whole job (load, run, metrics) in the worker
    pose_samples: int
    peak_rss_mb: float  # the worker process's peak so far
    pid: int
    plan_times: np.ndarray | None = None
    intentionality: dict[str, np.ndarray] | None = None
    truth: str = ""  # the truth the figures were measured against (HumanTruth.describe)
    job_wall_s: float = 0.0  # wall seconds of the whole job in the worker (the ETA's input)
    #: Fig. 3: the plan that drove the head at each integrator trace ("" for none) and the
    #: integrator's mute threshold, both from the run itself (kept with the series only)
    drivers: tuple[str, ...] | None = None
    mute_threshold: float | None = None

    @property
    def order(self) -> tuple[str, str, int, float]:
        """Where the run sits in a report: by group, source and level, not by when it ended
        (the summaries' sums then add up in one order, so a rerun gives the same bits)."""
        return (self.source.group, self.source.kind, self.source.number, self.level)


def init_worker(log_level: str, owner: int) -> None:
    """Process-pool initializer: a worker is an entry point, so it configures logging; it
    ends with the pool's ``owner`` process, however that one ends (SIGKILL included)."""
    configure_logging(log_level)
    # Ctrl-C reaches the whole foreground process group: the pool's owner decides what a
    # stop means (keep the finished runs, write a partial report); a worker only ends.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    exit_with(owner)
    _no_huge_pages()


def _no_huge_pages() -> None:
    # numpy asks the kernel for transparent huge pages for its large arrays (madvise); a
    # scenario build's short-lived temporaries then spend about as much CPU in the kernel
    # (faulting and compacting 2 MB pages) as in numpy itself (docs/decisions/0176)
    try:
        multiarray = importlib.import_module("numpy._core.multiarray")
    except ImportError:
        return
    setter = getattr(multiarray, "_set_madvise_hugepage", None)
    if setter is not None:
        setter(False)


def build(source: Source, duration_s: float | None, scenario_config: Path,
          folder: Path) -> Built:
    """Generate the scenario of `source` (cut to `duration_s`) and pickle it into `folder`."""
    with _portable_errors():
        return _build(source, duration_s, scenario_config, folder)


def _build(source: Source, duration_s: float | None, scenario_config: Path,
           folder: Path) -> Built:
    t0, c0 = time.perf_counter(), time.process_time()
    cfg = load_config(scenario_config)
    if source.kind == "builtin":
        scenario = builtin_scenario(source.number - 1, cfg)
    elif source.kind == "seed":
        scenario = generate_for_seed(source.number, None, cfg)
    elif source.kind == "file":
        scenario = read_scenario(source.path)
    else:
        raise EvaluationError(f"unknown scenario source kind {source.kind!r}")
    if duration_s is not None:
        scenario = truncate(scenario, duration_s)
    path = folder / f"{source.kind}-{source.number}.pickle"
    path.write_bytes(pickle.dumps(scenario, protocol=pickle.HIGHEST_PROTOCOL))
    _keep(str(path), scenario)  # its first run mostly comes here: no need to read it back
    built = Built(source, path, scenario.name, int(scenario.meta.get("seed", -1)),
                  scenario.duration_s, time.perf_counter() - t0, time.process_time() - c0,
                  truth_kind(scenario), scenario.head_track is not None)
    del scenario
    _release_memory()
    return built


def execute(spec: RunSpec, built: Built, tolerances: Tolerances, rate_hz: float) -> RunResult:
    """One run of the gaze swarm on the built scenario, and its behaviour figures."""
    with _portable_errors():
        return _execute(spec, built, tolerances, rate_hz)


def _execute(spec: RunSpec, built: Built, tolerances: Tolerances, rate_hz: float) -> RunResult:
    t0, c0 = time.perf_counter(), time.process_time()
    scenario = _load(str(built.path))
    drivers: list[str] = []

    def driver(_key: str, msg: Message) -> None:  # the integrator's own account of each cycle
        if isinstance(msg, IntegratorTrace):
            drivers.append(msg.winner)

    taps: dict[str, Callable[[str, Message], None]] | None = (
        {f"{Category.TRACE.value}/head": driver} if spec.keep_series else None)
    run: GazeRun = run_scenario(scenario, config_path=spec.gaze_config,
                                noise_level=spec.level, noise_seed=spec.noise_seed, taps=taps)
    metrics, truth = run_figures(run, scenario, tolerances, rate_hz)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # KiB on Linux
    del scenario
    _release_memory()  # the noisy copy's temporaries fragment the heap too
    return RunResult(
        spec.source, built.name, built.seed, spec.level, metrics, float(run.robot_s),
        float(run.wall_s), time.process_time() - c0, len(run.times), peak, os.getpid(),
        run.plan_times if spec.keep_series else None,
        run.intentionality if spec.keep_series else None, truth.describe(),
        time.perf_counter() - t0,
        tuple(drivers) if spec.keep_series and len(drivers) == len(run.plan_times) else None,
        _mute_threshold(spec.gaze_config) if spec.keep_series else None,
    )


def _mute_threshold(gaze_config: Path) -> float | None:
    config = load_swarm_config(gaze_config, ComponentRegistry.with_plugins())
    return None if config.integrator is None else float(config.integrator.threshold)


@contextmanager
def _portable_errors() -> Iterator[None]:
    # A worker's exception travels back pickled, and errors whose __init__ takes other
    # arguments than their message (ConfigError) cannot be unpickled: the pool would only
    # say "terminated abruptly". Send the type and message as a plain EvaluationError.
    try:
        yield
    except EvaluationError:
        raise
    except Exception as exc:
        raise EvaluationError(f"{type(exc).__name__}: {exc}") from None


def _release_memory() -> None:
    # Large temporaries (the generator's, a noisy copy's) leave ~200 MB of fragmented heap
    # behind (glibc raises its mmap threshold after large frees); a worker lives for the
    # whole evaluation, so hand that back to the system. Not glibc: nothing to do.
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):
        return


def truncate(scenario: Scenario, duration_s: float) -> Scenario:
    """The scenario's first `duration_s` seconds (markers, sound, annotations, truth)."""
    if duration_s <= 0:
        raise EvaluationError(f"duration must be positive, got {duration_s}")
    n = min(scenario.n_frames, round(duration_s * scenario.rate_hz))
    end = n / scenario.rate_hz
    sound = dataclasses.replace(
        scenario.sound, samples=scenario.sound.samples[: round(end * scenario.sound.rate_hz)])
    truth = scenario.truth
    if truth is not None:
        truth = dataclasses.replace(
            truth, position=truth.position[:n], rotation=truth.rotation[:n],
            target=truth.target[:n], gaze=None if truth.gaze is None else truth.gaze[:n])
    gaze = scenario.gaze_truth
    if gaze is not None:
        gaze = dataclasses.replace(gaze, target=gaze.target[:n])
    track = scenario.head_track
    if track is not None:
        k = int(np.searchsorted(track.times, end, side="left"))
        track = dataclasses.replace(track, times=track.times[:k], position=track.position[:k],
                                    direction=track.direction[:k], valid=track.valid[:k])
    return dataclasses.replace(
        scenario, positions=scenario.positions[:n], valid=scenario.valid[:n], sound=sound,
        confirming=_clip(scenario.confirming, end), utterances=_clip(scenario.utterances, end),
        truth=truth, gaze_truth=gaze, head_track=track,
        meta={**scenario.meta, "truncated_s": end})


def _clip(intervals: np.ndarray, end: float) -> np.ndarray:
    kept = [(a, min(b, end)) for a, b in intervals if a < end]
    return intervals_array(kept)


#: the scenarios this worker built or loaded last, by pickle path (runs arrive scenario by
#: scenario, and a scenario's first run mostly goes to the worker that just built it)
_LOADED: collections.OrderedDict[str, Scenario] = collections.OrderedDict()
_KEEP = 2


def _keep(path: str, scenario: Scenario) -> Scenario:
    _LOADED[path] = scenario
    _LOADED.move_to_end(path)
    while len(_LOADED) > _KEEP:
        _LOADED.popitem(last=False)
    return scenario


def _load(path: str) -> Scenario:
    if path in _LOADED:
        _LOADED.move_to_end(path)
        return _LOADED[path]
    scenario = pickle.loads(Path(path).read_bytes())
    if not isinstance(scenario, Scenario):
        raise EvaluationError(f"{path}: not a pickled scenario")
    return _keep(path, scenario)
