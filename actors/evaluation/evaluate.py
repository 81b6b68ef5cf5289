"""Run an evaluation: every (scenario, noise level) pair, in parallel over the cores.

The jobs go to a process pool started with "forkserver" (workers never inherit the threads
of this process, e.g. the progress bar's). Scenario builds are submitted first; as each
finishes, its runs are queued, so the cores never wait for all scenarios to exist. The wall
time measured covers everything from pool start to the last result, the scenario
generation included.
"""

from __future__ import annotations

import multiprocessing
import os
import resource
import tempfile
import time
from collections.abc import Iterator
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
    TextColumn,
    TimeElapsedColumn,
    TimeRemainingColumn,
)

from actors.evaluation.config import EvaluationConfig
from actors.evaluation.errors import EvaluationError
from actors.evaluation.runs import Built, RunResult, RunSpec, Source, build, execute, init_worker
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


def evaluate(plan: Plan, cfg: EvaluationConfig, *, progress: bool = True,
             log_level: str = "error") -> Evaluation:
    """Build the scenarios and run every spec; raises EvaluationError if any run fails."""
    if not plan.sources:
        raise EvaluationError("nothing to evaluate: no scenarios")
    if any(not 0.0 < lv <= 10.0 for lv in plan.levels):
        raise EvaluationError(f"noise levels must be fractions in (0, 10], got {plan.levels}")
    specs = run_specs(plan, cfg)
    jobs = plan.jobs if plan.jobs > 0 else (os.cpu_count() or 1)
    jobs = min(jobs, len(specs))
    tolerances = Tolerances.from_config(load_config(cfg.scenario_config).metrics)
    by_source: dict[Source, list[RunSpec]] = {}
    for spec in specs:
        by_source.setdefault(spec.source, []).append(spec)
    with tempfile.TemporaryDirectory(prefix="eica-evaluate-") as scratch, \
            _progress(progress, len(plan.sources), len(specs)) as bar:
        t0 = time.perf_counter()
        pool = ProcessPoolExecutor(jobs, mp_context=multiprocessing.get_context("forkserver"),
                                   initializer=init_worker, initargs=(log_level, os.getpid()))
        try:
            out = _drive(pool, plan, cfg, by_source, tolerances, Path(scratch), bar)
        except BaseException:
            # A failed run or Ctrl-C: drop the queued runs instead of waiting for them all.
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        wall = time.perf_counter() - t0
    results, built, peak = out
    results.sort(key=lambda r: r.order)
    bound = _self_peak_mb() + sum(max(r.peak_rss_mb for r in results if r.pid == pid)
                                  for pid in {r.pid for r in results})
    log.info("evaluation done", runs=len(results), wall_s=wall)
    return Evaluation(plan, results, built, wall, jobs, peak, bound)


def _drive(pool: ProcessPoolExecutor, plan: Plan, cfg: EvaluationConfig,
           by_source: dict[Source, list[RunSpec]], tolerances: Tolerances, scratch: Path,
           bar: _Bar) -> tuple[list[RunResult], list[Built], float]:
    builds: dict[Future[Built], Source] = {
        pool.submit(build, src, plan.duration_s, cfg.scenario_config, scratch): src
        for src in plan.sources}
    runs: dict[Future[RunResult], RunSpec] = {}
    pending: set[Future[Any]] = set(builds)
    results: list[RunResult] = []
    built: list[Built] = []
    peak = 0.0
    while pending:
        done, pending = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
        peak = max(peak, _tree_rss_mb())
        for fut in done:
            if fut in builds:
                b = _result(fut, f"building {builds[fut].label}")
                built.append(b)
                bar.built()
                for spec in by_source[b.source]:
                    f = pool.submit(execute, spec, b, tolerances, cfg.metrics_rate_hz)
                    runs[f] = spec
                    pending.add(f)
            else:
                spec = runs[fut]
                results.append(_result(fut, f"run {spec.source.label} at noise {spec.level}"))
                bar.ran()
    return results, built, peak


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


def _tree_rss_mb() -> float:
    me = psutil.Process()
    total = 0
    for p in [me, *me.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.Error:  # a process that just ended
            continue
    return total / 2**20


def _self_peak_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


class _Bar:
    def __init__(self, progress: Progress | None, n_sources: int, n_runs: int) -> None:
        self.p = progress
        if progress is not None:
            self.t_build = progress.add_task("building scenarios", total=n_sources)
            self.t_runs = progress.add_task("runs (virtual time)", total=n_runs)

    def built(self) -> None:
        if self.p is not None:
            self.p.advance(self.t_build)

    def ran(self) -> None:
        if self.p is not None:
            self.p.advance(self.t_runs)


@contextmanager
def _progress(enabled: bool, n_sources: int, n_runs: int) -> Iterator[_Bar]:
    if not enabled:
        yield _Bar(None, n_sources, n_runs)
        return
    columns = (TextColumn("{task.description:<22}"), BarColumn(), MofNCompleteColumn(),
               TimeElapsedColumn(), TimeRemainingColumn())
    with Progress(*columns) as progress:
        yield _Bar(progress, n_sources, n_runs)
