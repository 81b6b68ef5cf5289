"""Run an evaluation: every (scenario, noise level) pair, in parallel over the cores.

The jobs go to a process pool started with "forkserver" (workers never inherit the threads
of this process, e.g. the progress bar's). The fork server imports what a worker needs (the
run code and the swarm's actor modules) once, as soon as the command has read its
evaluation config (`workers.start_workers`), so the workers fork warm. The pool holds one
job per worker at a time, chosen here: Fig. 3's scenario first, then a run of a scenario
already built before another build, the longest first; so the first runs end (and are
kept) early, Fig. 3 is drawn while the others run, and the last job is a short one. The
wall time measured covers everything from pool start to the last result, the scenario
generation included.
"""

from __future__ import annotations

import contextlib
import datetime
import multiprocessing
import multiprocessing.forkserver
import os
import resource
import signal
import tempfile
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import psutil
import structlog
from rich.progress import (
    BarColumn,
    MofNCompleteColumn,
    Progress,
    ProgressColumn,
    Task,
    TextColumn,
    TimeElapsedColumn,
)
from rich.text import Text

from actors.evaluation.config import EvaluationConfig
from actors.evaluation.errors import EvaluationError
from actors.evaluation.runs import Built, RunResult, RunSpec, Source, build, execute, init_worker
from actors.evaluation.store import RunStore, run_key, source_key
from actors.evaluation.workers import context
from actors.scenario import NOISE_LEVELS, Tolerances, load_config

log = structlog.get_logger(__name__)

@dataclass(frozen=True, slots=True)
class Plan:
    """What one evaluation runs."""

    sources: tuple[Source, ...]
    levels: tuple[float, ...] = NOISE_LEVELS  # the noisy levels (fractions), for "reported"
    duration_s: float | None = None  # cut every scenario to this (quick looks, tests)
    jobs: int = 0  # 0: one per core


@dataclass(slots=True)
class Evaluation:
    """Everything an evaluation produced, before summarising."""

    plan: Plan
    results: list[RunResult]
    built: list[Built]
    wall_s: float
    jobs: int
    peak_rss_mb: float  # sampled: this process plus its workers, at the worst moment
    peak_rss_bound_mb: float  # this process's peak plus each worker's peak (an upper bound)
    n_planned: int = 0  # the runs the plan asks for (0: as many as ran)
    resumed: int = 0  # runs taken from the report folder, made by an earlier evaluation
    stopped_by: str | None = None  # the signal that stopped it ("SIGTERM"): a partial one
    missing: tuple[str, ...] = ()  # the planned runs not done

    @property
    def partial(self) -> bool:
        return len(self.results) < self.n_planned


class Stopped(KeyboardInterrupt):
    """A stop signal other than SIGINT (SIGTERM), raised as Ctrl-C is, with its number."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def run_specs(plan: Plan, cfg: EvaluationConfig) -> list[RunSpec]:
    """The runs: every source noise-free; the reported ones also at every noise level."""
    specs: list[RunSpec] = []
    fig3 = _fig3_source(plan.sources, cfg.fig3_scenario)
    for src in plan.sources:
        levels = (0.0, *plan.levels) if src.group == "reported" else (0.0,)
        for level in levels:
            specs.append(RunSpec(src, level, cfg.noise_seed_base + src.number, cfg.gaze_config,
                                 keep_series=(src == fig3 and level == 0.0)))
    return specs


def remaining_s(job_walls: Sequence[float], remaining: int, jobs: int,
                window: int = 0) -> float | None:
    """Wall seconds an evaluation still needs: the runs left at the mean wall time of the
    last ``window`` finished runs (default four per worker, so the estimate follows a load
    that changes instead of keeping the first runs' pace), spread over ``jobs`` workers.
    None until a run has finished (nothing measured yet)."""
    if remaining <= 0:
        return 0.0
    if not job_walls:
        return None
    recent = job_walls[-(window or 4 * max(jobs, 1)):]
    return remaining * (sum(recent) / len(recent)) / max(jobs, 1)


@dataclass(slots=True)
class _Tally:
    """What the pool has produced so far (kept when a signal stops the evaluation)."""

    results: list[RunResult]
    built: list[Built]
    peak_mb: float = 0.0


def evaluate(plan: Plan, cfg: EvaluationConfig, *, progress: bool = True,
             log_level: str = "error", store: RunStore | None = None,
             on_idle: Callable[[list[RunResult]], None] | None = None) -> Evaluation:
    """Build the scenarios and run every spec; raises EvaluationError if any run fails.

    With a ``store``, each run is written to it as it finishes and the runs already there
    are not run again. A stop signal (Ctrl-C, SIGTERM as ``Stopped``) ends the evaluation
    with the runs finished so far: the result is partial (``stopped_by``, ``missing``).
    ``on_idle`` is called once, in a thread of its own, with the runs finished so far: as
    soon as the run that keeps its series (Fig. 3's, run first) is among them, else when
    the last jobs are under way and a worker has nothing left to do; what the caller does
    after the runs (the report's imports, its figures) then overlaps the runs instead of
    following the last one. It is joined before this returns."""
    if not plan.sources:
        raise EvaluationError("nothing to evaluate: no scenarios")
    if any(not 0.0 < lv <= 10.0 for lv in plan.levels):
        raise EvaluationError(f"noise levels must be fractions in (0, 10], got {plan.levels}")
    specs = run_specs(plan, cfg)
    done = store.runs() if store is not None else {}
    stored_builds = store.builds() if store is not None else {}
    todo = [s for s in specs if run_key(s) not in done]
    resumed = [done[run_key(s)] for s in specs if run_key(s) in done]
    need = {s.source for s in todo}
    tally = _Tally([], [stored_builds[source_key(src)] for src in plan.sources
                        if src not in need and source_key(src) in stored_builds])
    jobs = plan.jobs if plan.jobs > 0 else (os.cpu_count() or 1)
    jobs = max(1, min(jobs, len(todo)))
    tolerances = Tolerances.from_config(load_config(cfg.scenario_config).metrics)
    by_source: dict[Source, list[RunSpec]] = {}
    for spec in todo:
        by_source.setdefault(spec.source, []).append(spec)
    stopped: str | None = None
    t0 = time.perf_counter()
    if todo:
        with tempfile.TemporaryDirectory(prefix="eica-evaluate-") as scratch, \
                _progress(progress, len(need), len(specs), len(resumed), jobs) as bar:
            t0 = time.perf_counter()
            pool = ProcessPoolExecutor(jobs, mp_context=context(),
                                       initializer=init_worker, initargs=(log_level, os.getpid()))
            ahead = _Ahead(on_idle)
            try:
                _drive(pool, jobs, plan, cfg, by_source, tolerances, Path(scratch), bar, tally,
                       store, ahead)
            except KeyboardInterrupt as exc:
                _stop(pool)
                stopped = signal.Signals(getattr(exc, "signum", signal.SIGINT)).name
            except BaseException:
                _stop(pool)  # a failed run: drop the queued runs instead of waiting for them
                raise
            else:
                pool.shutdown()
            finally:
                ahead.join()
    wall = time.perf_counter() - t0
    fresh = tally.results
    if store is not None:
        # what is kept is what is reported: a signal between a run's write and its
        # tally must not leave a kept run out of the (partial) report
        kept = store.runs()
        by_key = {k: kept[k] for k in (run_key(s) for s in specs) if k in kept}
    else:
        by_key = {run_key(s): r for s in specs for r in fresh if _same_run(r, s)}
    results = sorted(by_key.values(), key=lambda r: r.order)
    bound = _self_peak_mb() + sum(max(r.peak_rss_mb for r in fresh if r.pid == pid)
                                  for pid in {r.pid for r in fresh})
    missing = tuple(f"{s.source.label} at noise {s.level:g}" for s in specs
                    if run_key(s) not in by_key)
    log.info("evaluation done", runs=len(results), wall_s=wall, stopped_by=stopped)
    return Evaluation(plan, results, tally.built, wall, jobs, tally.peak_mb, bound,
                      len(specs), len(resumed), stopped, missing)


def _same_run(r: RunResult, spec: RunSpec) -> bool:
    return r.source == spec.source and r.level == spec.level


def _stop(pool: ProcessPoolExecutor) -> None:
    """End the workers now: a run under way can last minutes, and the interpreter's exit
    would wait for it (concurrent.futures joins its pool at exit)."""
    for proc in list(getattr(pool, "_processes", {}).values()):
        with contextlib.suppress(OSError, ValueError):
            proc.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


class _Ahead:
    """The caller's work after the runs (``on_idle``), started once in a thread while the
    last runs go on: the pool's loop keeps handing out jobs meanwhile."""

    def __init__(self, work: Callable[[list[RunResult]], None] | None) -> None:
        self._work = work
        self._thread: threading.Thread | None = None

    def start(self, finished: list[RunResult]) -> None:
        work, self._work = self._work, None
        if work is not None:
            self._thread = threading.Thread(target=work, args=(finished,),
                                            name="eica-evaluate-ahead", daemon=True)
            self._thread.start()

    def join(self) -> None:
        self._work = None
        if self._thread is not None:
            self._thread.join()


def _drive(pool: ProcessPoolExecutor, jobs: int, plan: Plan, cfg: EvaluationConfig,
           by_source: dict[Source, list[RunSpec]], tolerances: Tolerances, scratch: Path,
           bar: _Bar, tally: _Tally, store: RunStore | None, ahead: _Ahead) -> None:
    series = next((s.source for specs in by_source.values() for s in specs if s.keep_series),
                  None)
    queue = _Queue([src for src in plan.sources if src in by_source],
                   _expected_s(cfg.scenario_config, plan.duration_s), series)
    builds: dict[Future[Built], Source] = {}
    runs: dict[Future[RunResult], RunSpec] = {}
    pending: set[Future[Any]] = set()
    while True:
        while len(pending) < jobs and queue:  # one job per worker: the choice stays here
            job = queue.pop()
            if isinstance(job, Source):
                fb = pool.submit(build, job, plan.duration_s, cfg.scenario_config, scratch)
                builds[fb] = job
                pending.add(fb)
            else:
                spec, b = job
                fr = pool.submit(execute, spec, b, tolerances, cfg.metrics_rate_hz)
                runs[fr] = spec
                pending.add(fr)
        if not pending:
            return
        if not queue and len(pending) < jobs:
            ahead.start(list(tally.results))
        done, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
        tally.peak_mb = max(tally.peak_mb, _tree_rss_mb(pool))
        for fut in done:
            if fut in builds:
                b = _result(fut, f"building {builds[fut].label}")
                if store is not None:
                    store.put_build(b)
                tally.built.append(b)
                bar.built()
                queue.built(b, by_source[b.source])
            else:
                spec = runs[fut]
                r = _result(fut, f"run {spec.source.label} at noise {spec.level}")
                if store is not None:
                    store.put_run(spec, r)  # kept the moment it is known
                tally.results.append(r)
                bar.ran(r)
                if spec.keep_series:
                    ahead.start(list(tally.results))


class _Queue:
    """The jobs not yet given to a worker: runs of built scenarios first (a run's result is
    what is kept; a build only makes more runs possible), the longest first (the last job
    to end is then a short one, so no worker idles long at the end), then builds, the
    longest scenario first. The scenario of the run that keeps its series (`series`,
    Fig. 3's) is built and run before all others: its figure is then drawn while the
    other runs go on, not after the last one."""

    def __init__(self, sources: list[Source], expected_s: dict[Source, float],
                 series: Source | None = None) -> None:
        # sorted() is stable: sources of unknown length keep the plan's order
        self._builds = sorted(sources, key=lambda s: (s != series, -expected_s.get(s, 0.0)))
        self._runs: list[tuple[RunSpec, Built]] = []

    def __bool__(self) -> bool:
        return bool(self._builds or self._runs)

    def built(self, b: Built, specs: list[RunSpec]) -> None:
        self._runs.extend((spec, b) for spec in specs)
        # stable: the plan's order
        self._runs.sort(key=lambda job: (not job[0].keep_series, -job[1].duration_s))

    def pop(self) -> Source | tuple[RunSpec, Built]:
        return self._runs.pop(0) if self._runs else self._builds.pop(0)


def _expected_s(scenario_config: Path, duration_s: float | None) -> dict[Source, float]:
    """The built-ins' lengths, known before they are built (others: unknown)."""
    out: dict[Source, float] = {}
    for k, spec in enumerate(load_config(scenario_config).builtin, start=1):
        length = spec.duration_s if duration_s is None else min(spec.duration_s, duration_s)
        for group in ("reported", "calibration", "heldout"):
            out[Source("builtin", k, group)] = length
    return out


def _result(fut: Future[Any], what: str) -> Any:
    try:
        return fut.result()
    except EvaluationError as exc:  # from the worker: the type and message of the failure
        raise EvaluationError(f"{what} failed: {exc}") from exc
    except Exception as exc:  # the pool itself failed (a worker died)
        raise EvaluationError(f"{what} failed: {type(exc).__name__}: {exc}") from exc


def _fig3_source(sources: tuple[Source, ...], k: int) -> Source | None:
    reported = [s for s in sources if s.group == "reported"]
    for s in reported:
        if s.kind == "builtin" and s.number == k:
            return s
    return reported[0] if reported else None


_watched: dict[int, psutil.Process] = {}


def _tree_rss_mb(pool: ProcessPoolExecutor) -> float:
    """This process's, its fork server's and its workers' resident memory, in MB. Only
    these: `children(recursive=True)` reads every process of the machine (~5 ms a call, 4
    calls a second, on a core the workers need)."""
    pids = {os.getpid(), *getattr(pool, "_processes", {})}
    server = getattr(multiprocessing.forkserver._forkserver, "_forkserver_pid", None)
    if server is not None:
        pids.add(server)
    for gone in set(_watched) - pids:
        del _watched[gone]
    total = 0
    for pid in pids:
        try:
            proc = _watched.get(pid) or _watched.setdefault(pid, psutil.Process(pid))
            total += proc.memory_info().rss
        except psutil.Error:  # a process that just ended
            _watched.pop(pid, None)
            continue
    return total / 2**20


def _self_peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _Bar:
    def __init__(self, progress: Progress | None, n_builds: int, n_runs: int, n_done: int,
                 jobs: int) -> None:
        self.p = progress
        self.jobs = jobs
        self.left = n_runs - n_done
        self.walls: list[float] = []
        if progress is not None:
            self.t_build = progress.add_task("building scenarios", total=n_builds)
            self.t_runs = progress.add_task("runs (virtual time)", total=n_runs,
                                            completed=n_done)

    def built(self) -> None:
        if self.p is not None:
            self.p.advance(self.t_build)

    def ran(self, result: RunResult) -> None:
        self.walls.append(result.job_wall_s)
        self.left -= 1
        if self.p is not None:
            self.p.advance(self.t_runs)

    def eta(self) -> float | None:
        return remaining_s(self.walls, self.left, self.jobs)


class _EtaColumn(ProgressColumn):
    """The runs' time left from the measured per-run wall times (``remaining_s``)."""

    def __init__(self) -> None:
        super().__init__()
        self.bar: _Bar | None = None

    def render(self, task: Task) -> Text:
        bar = self.bar
        if bar is None or bar.p is None or task.id != bar.t_runs:
            return Text("")
        left = bar.eta()
        if left is None:
            return Text("-:--:-- left", style="progress.remaining")
        return Text(f"{datetime.timedelta(seconds=round(left))} left",
                    style="progress.remaining")


@contextmanager
def _progress(enabled: bool, n_builds: int, n_runs: int, n_done: int,
              jobs: int) -> Iterator[_Bar]:
    if not enabled:
        yield _Bar(None, n_builds, n_runs, n_done, jobs)
        return
    eta = _EtaColumn()
    columns = (TextColumn("{task.description:<22}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), eta)
    with Progress(*columns) as progress:
        bar = _Bar(progress, n_builds, n_runs, n_done, jobs)
        eta.bar = bar
        yield bar
