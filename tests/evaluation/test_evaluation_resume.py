"""An evaluation keeps its work: runs stored as they finish, a stop gives a partial report,
``--resume`` runs only the rest and refuses runs made by other code or configs; the ETA
comes from the measured per-run times.

The stop is injected at a known point (the store's write of the first run raises the
SIGTERM handler's exception), so what is done when it stops does not depend on the load.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from actors.evaluation import EvaluationConfig, Plan, RunResult, Source, evaluate, write_report
from actors.evaluation.errors import EvaluationError
from actors.evaluation.evaluate import Stopped, remaining_s
from actors.evaluation.runs import RunSpec
from actors.evaluation.store import RunStore, fingerprint, run_key

PLAN = Plan((Source("builtin", 1),), (0.5,), duration_s=5.0, jobs=1)


def test_the_eta_follows_the_measured_runs_not_the_first_ones() -> None:
    assert remaining_s([], 10, 2) is None  # nothing measured: no guess
    assert remaining_s([5.0], 0, 2) == 0.0
    # the machine got loaded: runs went from 10 s to 40 s; the estimate takes the recent
    # pace (the last 4 per worker), spread over the workers
    walls = [10.0] * 8 + [40.0] * 8
    assert remaining_s(walls, 10, 2) == pytest.approx(10 * 40.0 / 2)
    assert remaining_s(walls, 10, 2, window=16) == pytest.approx(10 * 25.0 / 2)


def _result(level: float, series: bool) -> RunResult:
    t = np.linspace(0.0, 1.0, 5)
    return RunResult(Source("builtin", 1), "builtin-1", 101, level,
                     {"mutual_gaze": 0.1 + 0.2, "gaze_toward_instructor": 1 / 3}, 5.0, 1.5, 1.2,
                     250, 300.0, 4242, t if series else None,
                     {"followFace": np.sin(t)} if series else None, "the truth", 2.5,
                     ("followFace",) * 5 if series else None, 0.05 if series else None)


def test_a_stored_run_reads_back_bit_for_bit(tmp_path: Path) -> None:
    store = RunStore.open(tmp_path, {"code": "a"}, resume=False)
    spec = RunSpec(Source("builtin", 1), 0.0, 1, Path("g.toml"), keep_series=True)
    r = _result(0.0, True)
    store.put_run(spec, r)
    back = store.runs()[run_key(spec)]
    assert back.metrics == r.metrics  # floats' JSON text gives the same bits
    assert back.plan_times is not None and r.plan_times is not None
    assert np.array_equal(back.plan_times, r.plan_times)
    assert back.intentionality is not None
    assert np.array_equal(back.intentionality["followFace"], np.sin(r.plan_times))
    assert (back.drivers, back.mute_threshold, back.job_wall_s) == (r.drivers, 0.05, 2.5)
    assert not list(tmp_path.glob("runs/.*.tmp"))  # written whole, then renamed


def test_finished_runs_are_never_reused_unasked_nor_from_other_code(tmp_path: Path) -> None:
    store = RunStore.open(tmp_path, {"code": "a", "gaze config": "g1"}, resume=False)
    store.put_run(RunSpec(Source("builtin", 1), 0.0, 1, Path("g.toml")), _result(0.0, False))
    with pytest.raises(EvaluationError, match=r"holds 1 finished run\(s\) .* add --resume"):
        RunStore.open(tmp_path, {"code": "a", "gaze config": "g1"}, resume=False)
    with pytest.raises(EvaluationError, match="made with another gaze config: cannot resume"):
        RunStore.open(tmp_path, {"code": "a", "gaze config": "g2"}, resume=True)
    assert len(RunStore.open(tmp_path, {"code": "a", "gaze config": "g1"},
                             resume=True).runs()) == 1


def test_the_fingerprint_names_what_made_the_runs(cfg: EvaluationConfig) -> None:
    a = fingerprint(cfg, 5.0)
    assert a == fingerprint(cfg, 5.0)  # stable: no addresses or times in it
    assert {"code", "evaluation config", "gaze config", "scenario config", "--duration"} <= set(a)
    assert fingerprint(cfg, 6.0)["--duration"] != a["--duration"]


def _stop_after_first_run(store: RunStore) -> None:
    put = store.put_run

    def put_then_stop(spec: RunSpec, result: RunResult) -> None:
        put(spec, result)
        raise Stopped(signal.SIGTERM)  # what the SIGTERM handler raises, here at a known point

    store.put_run = put_then_stop  # type: ignore[method-assign]


def _comparable(results: dict[str, Any]) -> dict[str, Any]:
    """The behaviour figures of a results.json (not its timing or provenance)."""
    return {k: results[k] for k in ("table1", "noise", "fits", "findings",
                                    "explainer_looks_at_robot")}


@pytest.mark.timeout(900)
def test_a_stopped_evaluation_reports_partially_and_resumes_to_the_full_result(
        tmp_path: Path, cfg: EvaluationConfig) -> None:
    print_ = fingerprint(cfg, PLAN.duration_s)
    out = tmp_path / "stopped"
    store = RunStore.open(out, print_, resume=False)
    _stop_after_first_run(store)
    ev = evaluate(PLAN, cfg, progress=False, store=store)
    assert ev.stopped_by == "SIGTERM" and ev.partial
    assert (len(ev.results), ev.n_planned) == (1, 2)
    assert ev.missing == ("builtin:1 at noise 0.5",)
    partial = write_report(out, ev, cfg, "eica evaluate --out stopped")
    assert partial["partial"] and partial["missing"] == ["builtin:1 at noise 0.5"]
    assert (out / "report.md").read_text().startswith(
        "> **PARTIAL REPORT: 1 of 2 runs done, stopped by SIGTERM.**")
    assert len(list((out / "runs").glob("run-*.json"))) == 1

    resumed = evaluate(PLAN, cfg, progress=False,
                       store=RunStore.open(out, print_, resume=True))
    assert (resumed.resumed, len(resumed.results), resumed.partial) == (1, 2, False)
    whole = write_report(out, resumed, cfg, "eica evaluate --out stopped --resume")
    report = (out / "report.md").read_text()
    assert not whole["partial"] and "PARTIAL" not in report
    assert "(1 of them resumed from an earlier part" in report

    # the same evaluation uninterrupted: the same figures, to the bit
    fresh = tmp_path / "fresh"
    once = evaluate(PLAN, cfg, progress=False,
                    store=RunStore.open(fresh, print_, resume=False))
    assert json.dumps(_comparable(write_report(fresh, once, cfg))) == \
        json.dumps(_comparable(whole))


def test_a_stop_before_any_run_ended_keeps_the_builds_and_writes_no_report(
        tmp_path: Path, cfg: EvaluationConfig) -> None:
    store = RunStore.open(tmp_path, fingerprint(cfg, PLAN.duration_s), resume=False)
    put = store.put_build

    def put_then_stop(built: Any) -> None:
        put(built)
        raise KeyboardInterrupt  # Ctrl-C, while the first scenario is being built

    store.put_build = put_then_stop  # type: ignore[method-assign]
    ev = evaluate(PLAN, cfg, progress=False, store=store)
    assert (ev.stopped_by, len(ev.results), ev.n_planned) == ("SIGINT", 0, 2)
    assert len(list(tmp_path.glob("runs/build-*.json"))) == 1
    with pytest.raises(EvaluationError, match="no noise-free run"):
        write_report(tmp_path, ev, cfg)
    assert not (tmp_path / "report.md").exists()


def test_the_code_hash_leaves_out_what_only_reports(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    """A change to a figure's legend must not make 126 runs run again; a change to what
    makes a run must."""
    from actors.evaluation import store

    root = tmp_path / "tree"
    for rel in ("actors/evaluation/figures.py", "actors/evaluation/runs.py",
                "eica_async/_core/node.py", "transports/x.py"):
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        (root / rel).write_text("a = 1\n")
    monkeypatch.setattr(store, "__file__", str(root / "actors/evaluation/store.py"))
    before = store.code_hash()
    (root / "actors/evaluation/figures.py").write_text("a = 2\n")
    assert store.code_hash() == before
    (root / "actors/evaluation/runs.py").write_text("a = 2\n")
    assert store.code_hash() != before
