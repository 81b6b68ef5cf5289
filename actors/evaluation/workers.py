"""The evaluation's worker processes: a fork server that imports the run code once.

Kept apart from the run code itself (`runs`, the swarm) so that the command can start the
server before it imports that code: both imports then go on at once, on two cores.
"""

from __future__ import annotations

import importlib.metadata
import multiprocessing
import multiprocessing.context
import multiprocessing.forkserver
import tomllib
from pathlib import Path

#: what every worker imports: the run code (the swarm runner, the generator, the metrics)
WORKER_MODULES = ("actors.evaluation.runs",)


def worker_modules(swarm_file: Path) -> tuple[str, ...]:
    """The modules a worker imports to run the swarm of ``swarm_file``: the run code and the
    component modules its actors' kinds come from (a run's config load would import these
    on each worker's first run). Read from the file alone, without loading the swarm (that
    imports the actors: half a second the server can spend importing them too); a file that
    does not read is the swarm loader's to report, and gets the run code only."""
    try:
        doc = tomllib.loads(Path(swarm_file).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError):
        return WORKER_MODULES
    actors = doc.get("actors", [])
    prefixes = {str(a.get("kind", "")).partition(".")[0]
                for a in (actors if isinstance(actors, list) else []) if isinstance(a, dict)}
    found = (ep.module for ep in importlib.metadata.entry_points(group="eica.components")
             if ep.name in prefixes)
    return tuple(dict.fromkeys((*WORKER_MODULES, *found)))


def context(modules: tuple[str, ...] = WORKER_MODULES) -> multiprocessing.context.BaseContext:
    ctx = multiprocessing.get_context("forkserver")
    # the fork server imports these once; every worker forks with them imported (without
    # them each worker imported them itself: ~1.5 s of CPU per worker)
    ctx.set_forkserver_preload(list(modules))
    return ctx


def start_workers(modules: tuple[str, ...] = WORKER_MODULES) -> None:
    """Start the workers' fork server now, importing ``modules``, while this process still
    checks and plans (the imports run on another core). A server already running is kept
    (its imports stay what they were: a worker imports anything else it needs)."""
    context(modules)
    multiprocessing.forkserver.ensure_running()
