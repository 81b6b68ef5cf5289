"""Where the evaluation's jobs go and when (docs/decisions/0175, 0176): the order of the
queue, the work started ahead of the report, a build's scenario kept for its first run."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from actors.evaluation import RunResult, Source
from actors.evaluation import runs as runs_module
from actors.evaluation.evaluate import _Ahead, _Queue
from actors.evaluation.runs import Built, RunSpec, _load, build, init_worker
from actors.evaluation.store import FOLDER
from actors.evaluation.workers import WORKER_MODULES, worker_modules

SCENARIOS = Path(__file__).resolve().parents[2] / "configs" / "scenario.toml"


def _built(src: Source, duration_s: float) -> Built:
    return Built(src, Path(f"/nonexistent/{src.number}.pickle"), f"builtin-{src.number}",
                 100 + src.number, duration_s, 0.0, 0.0)


def _spec(src: Source, keep: bool = False) -> RunSpec:
    return RunSpec(src, 0.0, 1, Path("gaze.toml"), keep_series=keep)


def test_the_series_scenario_is_built_and_run_first_then_the_longest() -> None:
    srcs = [Source("builtin", k) for k in (1, 2, 3)]
    lengths = {srcs[0]: 180.0, srcs[1]: 195.0, srcs[2]: 210.0}
    queue = _Queue(srcs, lengths, series=srcs[0])
    assert [queue.pop(), queue.pop()] == [srcs[0], srcs[2]]  # the series' build, then longest
    queue.built(_built(srcs[2], 210.0), [_spec(srcs[2])])
    queue.built(_built(srcs[0], 180.0), [_spec(srcs[0], keep=True)])
    first = queue.pop()
    assert isinstance(first, tuple) and first[0].keep_series  # before the longer run
    second = queue.pop()
    assert isinstance(second, tuple) and second[0].source == srcs[2]
    assert queue.pop() == srcs[1] and not queue


def test_without_a_series_the_longest_goes_first() -> None:
    srcs = [Source("builtin", k) for k in (1, 2, 3)]
    queue = _Queue(srcs, {srcs[0]: 180.0, srcs[1]: 240.0, srcs[2]: 210.0})
    assert [queue.pop(), queue.pop(), queue.pop()] == [srcs[1], srcs[2], srcs[0]]


def test_the_work_ahead_runs_once_in_a_thread_and_is_joined() -> None:
    seen: list[tuple[str, int]] = []
    release = threading.Event()

    def work(finished: list[RunResult]) -> None:
        release.wait(10.0)
        seen.append((threading.current_thread().name, len(finished)))

    ahead = _Ahead(work)
    ahead.start([])
    ahead.start([])  # once only
    assert seen == []  # the caller's loop goes on meanwhile
    release.set()
    ahead.join()
    assert seen == [("eica-evaluate-ahead", 0)]
    _Ahead(None).join()  # nothing to do: nothing to wait for


def test_a_built_scenario_serves_its_first_run_without_the_pickle(tmp_path: Path) -> None:
    b = build(Source("builtin", 1), 6.0, SCENARIOS, tmp_path)
    kept = _load(str(b.path))
    b.path.unlink()  # what the worker built stays in memory for its runs
    assert _load(str(b.path)) is kept
    for k in range(runs_module._KEEP):  # until two others were loaded after it
        other = build(Source("builtin", 2 + k), 6.0, SCENARIOS, tmp_path)
        assert _load(str(other.path)).name == f"builtin-{2 + k}"
    with pytest.raises(FileNotFoundError):
        _load(str(b.path))


def test_a_worker_turns_numpy_huge_pages_off(monkeypatch: pytest.MonkeyPatch) -> None:
    multiarray = np._core.multiarray
    before = multiarray._get_madvise_hugepage()
    monkeypatch.setattr(runs_module, "exit_with", lambda _owner: None)
    monkeypatch.setattr(runs_module, "configure_logging", lambda _level: None)
    previous = runs_module.signal.getsignal(runs_module.signal.SIGINT)
    try:
        init_worker("error", 0)
        assert multiarray._get_madvise_hugepage() is False
    finally:
        runs_module.signal.signal(runs_module.signal.SIGINT, previous)
        multiarray._set_madvise_hugepage(before)


def test_the_workers_import_the_components_the_swarm_file_names(tmp_path: Path) -> None:
    swarm = SCENARIOS.parent / "gaze.toml"
    assert worker_modules(swarm) == (*WORKER_MODULES, "actors.gaze.components",
                                     "actors.robovie.components")
    bad = tmp_path / "bad.toml"
    bad.write_text("[[actors]\nkind = ", encoding="utf-8")
    for path in (bad, tmp_path / "missing.toml"):  # the swarm loader reports these
        assert worker_modules(path) == WORKER_MODULES


def test_the_command_names_the_store_folder_as_the_store_does() -> None:
    from actors.evaluation.cli import STORE_FOLDER

    assert STORE_FOLDER == FOLDER
