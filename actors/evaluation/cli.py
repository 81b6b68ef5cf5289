"""`eica evaluate`: the paper's evaluation (§III–IV) by one command, into a report folder.

    eica evaluate --out report                      # 6 built-ins x (noise-free + 20 levels)
    eica evaluate --seeds 2001 2002 --out other     # the same on scenarios from other seeds
    eica evaluate --calibration-check --out report  # also the calibration and held-out seeds
    eica evaluate --scenarios 1 --levels 0.1 0.5 --duration 20 --out quick
    eica evaluate --recordings mine.mcap --out mine   # imported recordings (scenario files)
    eica evaluate --out report --resume             # continue a stopped evaluation

Every run is written to OUT/runs/ as it finishes; a stopped evaluation (Ctrl-C, SIGTERM)
writes a partial report of them, marked so, and `--resume` runs only the rest.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import functools
import shlex
import signal
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, Any

# Only what checks the configs and starts the workers' fork server: the run code (the swarm,
# the generator) is imported after that, while the server imports it too (`handler`).
from actors.evaluation.config import DEFAULT_CONFIG, EvaluationConfig, load_evaluation_config
from actors.evaluation.errors import EvaluationError
from actors.evaluation.workers import start_workers, worker_modules
from eica_async import ConfigError, EicaError
from eica_async.commands import non_negative, non_negative_int, positive

if TYPE_CHECKING:
    from actors.evaluation.evaluate import Evaluation, Plan
    from actors.evaluation.runs import RunResult

#: where the report folder keeps its finished runs (`store.FOLDER`)
STORE_FOLDER = "runs"


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    """Add `evaluate` to a parent parser's subparsers (the `eica.commands` entry point)."""
    p = subparsers.add_parser("evaluate", help="the paper's evaluation, into a report folder")
    p.add_argument("--out", type=Path, default=Path("report"), metavar="DIR",
                   help="report folder (default: report)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--scenarios", type=int, nargs="+", metavar="K",
                       help="built-in scenarios to report (1..6; default: all six)")
    which.add_argument("--seeds", type=int, nargs="+", metavar="N",
                       help="report scenarios generated from these seeds instead")
    which.add_argument("--recordings", type=Path, nargs="+", metavar="FILE",
                       help="report these scenario files instead (e.g. `eica scenario import` "
                            "output); scored against their annotated gaze targets where "
                            "given, else their own clean head pose")
    p.add_argument("--levels", type=non_negative, nargs="*", metavar="L", default=None,
                   help="noise levels as fractions (default: the 20 levels 0.05..1.00; "
                        "none: noise-free only)")
    p.add_argument("--duration", type=positive, metavar="S", default=None,
                   help="cut every scenario to S seconds, at least 5 (quick looks; not the "
                        "evaluation)")
    p.add_argument("--jobs", type=non_negative_int, default=0, metavar="N",
                   help="worker processes (default: one per core)")
    p.add_argument("--calibration-check", action="store_true",
                   help="also run noise-free on the calibration and held-out seeds")
    p.add_argument("--config", type=Path, default=DEFAULT_CONFIG, metavar="FILE",
                   help="evaluation config (default: configs/evaluation.toml)")
    p.add_argument("--gaze-config", type=Path, default=None, metavar="FILE",
                   help="the swarm to evaluate (default: the evaluation config's)")
    p.add_argument("--scenario-config", type=Path, default=None, metavar="FILE",
                   help="the generator and built-ins to use (default: the evaluation config's;"
                        " e.g. configs/scenario-realistic.toml)")
    p.add_argument("--resume", action="store_true",
                   help="continue the stopped (or failed) evaluation in --out: its finished "
                        "runs are kept, if made by the same code and configs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=handler)


def _interrupt(signum: int, _frame: object) -> None:
    from actors.evaluation.evaluate import Stopped

    raise Stopped(signum)


@contextlib.contextmanager
def _sigterm_as_interrupt() -> Iterator[None]:
    """SIGTERM (a job scheduler, `kill`) stops an evaluation as Ctrl-C does: queued runs
    dropped, the workers ended, a partial report. Only where signals can be set."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def handler(args: argparse.Namespace) -> int:
    out: Path = args.out
    try:
        cfg = load_evaluation_config(args.config)
        if args.gaze_config is not None:
            cfg = dataclasses.replace(cfg, gaze_config=args.gaze_config.resolve())
        if args.scenario_config is not None:
            if not args.scenario_config.is_file():
                raise ConfigError(str(args.scenario_config), "<file>", "an existing file",
                                  "not found")
            cfg = dataclasses.replace(cfg, scenario_config=args.scenario_config.resolve())
        start_workers(worker_modules(cfg.gaze_config))  # their imports, while we check and plan
        from eica_async import ComponentRegistry
        from eica_async import load_config as load_swarm_config

        # the swarm checked whole (Setup's components too) before any run starts
        load_swarm_config(cfg.gaze_config, ComponentRegistry.with_plugins())
        from actors.evaluation.evaluate import evaluate
        from actors.evaluation.store import RunStore, fingerprint

        plan = make_plan(args, cfg)
        if out.exists() and not out.is_dir():
            raise EicaError(f"--out {out}: not a directory")
        store = RunStore.open(out, fingerprint(cfg, plan.duration_s),
                              resume=getattr(args, "resume", False))
        with _sigterm_as_interrupt():
            try:
                ev = evaluate(plan, cfg, progress=not args.no_progress, store=store,
                              log_level=_worker_log_level(getattr(args, "log_level", "warning")),
                              on_idle=functools.partial(_report_ahead, out, cfg.gaze_config))
            except EvaluationError as exc:  # a run failed: the others are kept
                raise _RunFailed(f"{exc}\nthe finished runs are kept in "
                                 f"{out / STORE_FOLDER}: fix the cause and rerun with "
                                 "--resume to run only the rest") from exc
    except EicaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # before the pool started: nothing ran
        print("interrupted: nothing ran, no report written", file=sys.stderr)
        return 130
    if ev.stopped_by is not None:
        return _partial(args, ev, cfg)
    try:
        results = write_report(out, ev, cfg, _command(args))
    except EicaError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # every run is kept: only the report is owed
        print(f"interrupted while writing the report: all {len(ev.results)} runs are kept in "
              f"{out / STORE_FOLDER}; write it with: {_command(args, resume=True)}",
              file=sys.stderr)
        return 130
    overlap = results["calibration"]["reported_overlaps_calibration"]
    if overlap:
        print(f"warning: reported seeds {overlap} are calibration seeds: these results are not "
              "an honest test of the controller", file=sys.stderr)
    t = results["table1"]
    resumed = f" ({ev.resumed} of them from the earlier evaluation)" if ev.resumed else ""
    print(f"wrote {out}/report.md: {results['n_runs']} runs{resumed} in "
          f"{results['wall_s']:.1f} s; "
          f"mutual gaze {t['mutual_gaze']['mean']:.1f}% ± {t['mutual_gaze']['std']:.1f}, "
          f"gaze toward instructor {t['gaze_toward_instructor']['mean']:.1f}% ± "
          f"{t['gaze_toward_instructor']['std']:.1f}, mutual attention "
          f"{t['mutual_attention']['mean']:.1f}% ± {t['mutual_attention']['std']:.1f}")
    return 0


class _RunFailed(EvaluationError):
    """A failed run, with where the finished ones are kept."""


def write_report(out: Path, ev: Evaluation, cfg: EvaluationConfig, command: str) -> dict[str, Any]:
    # imported when the runs are done: matplotlib's import is a second of the start-up
    from actors.evaluation.report import write_report as write

    return write(out, ev, cfg, command)


def _report_ahead(out: Path, gaze_config: Path, finished: list[RunResult]) -> None:
    """While the last runs go on: the report's imports, its Fig. 3 (of the run that keeps
    the series) and the swarm's picture, on the core the finished worker left."""
    fig3 = next((r for r in finished if r.intentionality is not None), None)
    try:
        from actors.evaluation.figures import draw_fig3_ahead
        from actors.evaluation.report import draw_graph_ahead

        if fig3 is not None:
            draw_fig3_ahead(out, fig3)
        draw_graph_ahead(out, gaze_config)
    except Exception as exc:  # never the runs' end: the report draws them, or says why not
        print(f"warning: the report's figures not drawn ahead ({type(exc).__name__}: {exc}); "
              "the report draws them", file=sys.stderr)


def _partial(args: argparse.Namespace, ev: Evaluation, cfg: EvaluationConfig) -> int:
    """A stopped evaluation: a partial report of the finished runs, clearly marked, and an
    exit status that says it was stopped (128 + the signal, as a shell reports it)."""
    sig = signal.Signals[ev.stopped_by or "SIGINT"]
    code = 128 + int(sig)
    done, n = len(ev.results), ev.n_planned
    kept = f"the finished runs are kept in {args.out / STORE_FOLDER}"
    resume = f"continue with: {_command(args, resume=True)}"
    try:
        write_report(args.out, ev, cfg, _command(args))
    except EvaluationError as exc:  # e.g. no noise-free run finished yet
        print(f"interrupted ({sig.name}): {done} of {n} runs done; no partial report "
              f"({exc}); {kept}; {resume}", file=sys.stderr)
        return code
    except KeyboardInterrupt:
        print(f"interrupted again: no partial report; {kept}; {resume}", file=sys.stderr)
        return code
    print(f"interrupted ({sig.name}): {done} of {n} runs done; wrote a PARTIAL report to "
          f"{args.out}/report.md; {kept}; {resume}", file=sys.stderr)
    return code


#: the shortest cut ``--duration`` accepts: the plans need seconds to take the head (the
#: robot looks around first), so a shorter cut reports nothing about gaze
MIN_DURATION_S = 5.0


def make_plan(args: argparse.Namespace, cfg: EvaluationConfig) -> Plan:
    """The sources and levels the arguments ask for."""
    from actors.evaluation.evaluate import Plan
    from actors.evaluation.runs import Source
    from actors.scenario import NOISE_LEVELS

    if getattr(args, "recordings", None):
        sources = []
        for i, f in enumerate(dict.fromkeys(args.recordings), start=1):
            if not f.is_file():
                raise EicaError(f"--recordings: {f}: no such file")
            sources.append(Source("file", i, path=str(f.resolve())))
    elif args.seeds:
        sources = [Source("seed", n) for n in dict.fromkeys(args.seeds)]
    else:
        n_builtin = _check_builtins(cfg)
        ks = list(dict.fromkeys(args.scenarios)) if args.scenarios else range(1, n_builtin + 1)
        bad = [k for k in ks if not 1 <= k <= n_builtin]
        if bad:
            raise EicaError(f"--scenarios: no built-in scenario {bad} (1..{n_builtin})")
        sources = [Source("builtin", k) for k in ks]
    if args.calibration_check:
        sources += [Source("seed", n, "calibration") for n in cfg.protocol.calibration_seeds]
        sources += [Source("seed", n, "heldout") for n in cfg.protocol.heldout_seeds]
    levels = NOISE_LEVELS if args.levels is None else tuple(x for x in args.levels if x != 0)
    if args.duration is not None and args.duration < MIN_DURATION_S:
        # a cut this short measures the controller's start, not its gaze: a report of 0%
        raise EicaError(f"--duration {args.duration:g}: too short to measure anything; "
                        f"give at least {MIN_DURATION_S:g} s (the scenarios run ~40-60 s)")
    return Plan(tuple(sources), tuple(sorted(set(levels))), args.duration, args.jobs)


def _check_builtins(cfg: EvaluationConfig) -> int:
    """The protocol's reported seeds must be the built-ins' (the report lists them)."""
    from actors.scenario import load_config

    seeds = tuple(b.seed for b in load_config(cfg.scenario_config).builtin)
    if tuple(sorted(seeds)) != tuple(sorted(cfg.protocol.reported_seeds)):
        raise ConfigError(cfg.file, "protocol.reported_seeds",
                          f"the built-in scenarios' seeds {list(seeds)}",
                          list(cfg.protocol.reported_seeds))
    return len(seeds)


def _worker_log_level(level: str) -> str:
    # 126 runs each logging their warnings would bury the progress bar: workers log errors
    # only, unless more detail (info, debug) was asked for.
    return level if level.lower() in ("debug", "info") else "error"


def _command(args: argparse.Namespace, *, resume: bool = False) -> str:
    """The command line that reproduces this report (from the parsed arguments); with
    ``resume``, the one that continues it."""
    words = ["eica", "evaluate", "--out", str(args.out)]
    for flag, value in (("--scenarios", args.scenarios), ("--seeds", args.seeds),
                        ("--recordings", getattr(args, "recordings", None)),
                        ("--levels", args.levels)):
        if value is not None:
            words += [flag, *map(str, value)]
    if args.duration is not None:
        words += ["--duration", f"{args.duration:g}"]
    if args.jobs:
        words += ["--jobs", str(args.jobs)]
    if args.calibration_check:
        words.append("--calibration-check")
    if args.gaze_config is not None:
        words += ["--gaze-config", str(args.gaze_config)]
    if getattr(args, "scenario_config", None) is not None:
        words += ["--scenario-config", str(args.scenario_config)]
    if resume:
        words.append("--resume")
    return " ".join(shlex.quote(w) for w in words)
