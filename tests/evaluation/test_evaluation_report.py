"""The summary, results.json and report.md from constructed runs (known figures)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from actors.evaluation import Evaluation, EvaluationConfig, Plan, RunResult, Source, write_report
from actors.scenario import NOISE_LEVELS

SCENARIOS = {1: 29.0, 2: 30.0, 3: 31.0}  # noise-free mutual gaze per built-in scenario


def _metrics(base: float, x: float) -> dict[str, float]:
    # Exactly quadratic in the error level: the fits must find it.
    return {"mutual_gaze": base - 8.0 * x - 4.0 * x**2,
            "gaze_toward_instructor": 2.5 * base - 10.0 * x**2,
            "mutual_attention": 50.0 - 20.0 * x, "human_looks_at_robot": 41.0}


def _result(k: int, level: float, series: bool = False) -> RunResult:
    t = np.linspace(0.0, 200.0, 11)
    return RunResult(Source("builtin", k), f"builtin-{k}", 100 + k, level,
                     _metrics(SCENARIOS[k], level), 200.0, 1.0, 0.9, 10000, 300.0, 1000 + k % 2,
                     t if series else None,
                     {"followFace": np.sin(t), "lookAround": np.cos(t)} if series else None)


@pytest.fixture(scope="module")
def written(tmp_path_factory: pytest.TempPathFactory,
            cfg: EvaluationConfig) -> tuple[Path, dict[str, object]]:
    results = [_result(k, lv, series=(k == 1 and lv == 0.0))
               for k in SCENARIOS for lv in (0.0, *NOISE_LEVELS)]
    ev = Evaluation(Plan(tuple(Source("builtin", k) for k in SCENARIOS)), results, [], 12.5, 2,
                    900.0, 1000.0)
    out = tmp_path_factory.mktemp("report")
    return out, write_report(out, ev, cfg, "eica evaluate --out x")


def test_all_files_are_written(written: tuple[Path, dict[str, object]]) -> None:
    out, _ = written
    names = {p.name for p in out.iterdir()}
    assert {"report.md", "results.json", "fig3_intentionality.png",
            "fig5_behaviour_vs_noise.png", "fig6_mutual_gaze_error.png",
            "fig7_gaze_toward_instructor_error.png", "fig8_mutual_gaze_fits.png"} <= names
    for name in names:
        assert (out / name).stat().st_size > 0
    assert (out / "fig8_mutual_gaze_fits.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_results_json_has_table1_from_the_noise_free_runs(
        written: tuple[Path, dict[str, object]]) -> None:
    out, _ = written
    r = json.loads((out / "results.json").read_text())
    mg, gti = r["table1"]["mutual_gaze"], r["table1"]["gaze_toward_instructor"]
    assert mg["mean"] == pytest.approx(30.0) and mg["std"] == pytest.approx(1.0)
    assert gti["mean"] == pytest.approx(75.0) and gti["std"] == pytest.approx(2.5)
    assert r["table1"]["mutual_attention"]["mean"] == pytest.approx(50.0)
    assert r["table1"]["mutual_attention"]["std"] == pytest.approx(0.0)
    assert mg["hh"] == 30.0 and r["table1"]["mutual_attention"]["hh"] is None
    for key in ("wall_s", "robot_s", "n_runs", "peak_rss_mb"):
        assert key in r
    assert r["n_runs"] == 63 and r["robot_s"] == pytest.approx(63 * 200.0)
    assert r["wall_s"] == 12.5


def test_noise_means_per_level_and_exact_quadratic_fits(
        written: tuple[Path, dict[str, object]]) -> None:
    out, _ = written
    r = json.loads((out / "results.json").read_text())
    n = r["noise"]
    assert n["levels"] == [0.0, *NOISE_LEVELS]
    assert n["mutual_gaze"]["mean"][-1] == pytest.approx(30.0 - 12.0)
    assert n["mutual_gaze"]["error"][0] == pytest.approx(0.0)
    fit = r["fits"]["mutual_gaze"]
    # error = (30 - 8x - 4x^2 - 30) / 30
    assert fit["quadratic"]["coefficients"] == pytest.approx([0.0, -8 / 30, -4 / 30], abs=1e-9)
    assert fit["quadratic"]["r2"] == pytest.approx(1.0)
    assert fit["linear"]["r2"] < 1.0 and fit["better"] == "quadratic"
    found = r["findings"]["mutual_gaze"]
    assert found["growth"] == pytest.approx(12.0 / 30.0)
    assert found["slower_at_every_level"] is True
    assert found["worst_ratio"] == pytest.approx(12.0 / 30.0)  # (8x + 4x^2) / 30x at x = 1
    assert found["worst_level"] == 1.0
    # rejection: max over levels <= 0.25 of (8x + 4x^2) / 30 / x = (8 + 4 * 0.25) / 30
    assert found["rejection"] == pytest.approx(9.0 / 30.0)
    # the line through levels 0 .. 0.25 (evenly spaced, mean m = 0.125): the slope of x^2 on
    # x is 2m, so |slope| = (8 + 4 * 2m) / 30, the same figure; a parabola is not a line
    assert found["rejection_slope"] == pytest.approx(9.0 / 30.0)
    assert 0.0 < found["rejection_slope_se"] < 0.01


def test_goals_and_calibration_are_reported(written: tuple[Path, dict[str, object]]) -> None:
    out, r = written
    goals = {g["goal"]: g["met"] for g in r["goals"]}  # type: ignore[attr-defined]
    assert goals["reported: mutual_gaze within 5 points of H-H 30%"] is True
    assert goals["reported: mutual_gaze s.d. under 7% of the mean"] is True
    assert any(k.startswith("speed:") and v is False for k, v in goals.items())  # 63 runs only
    cal = r["calibration"]
    assert cal["disjoint"] is True  # type: ignore[index]
    assert cal["seeds_run"]["reported"] == [101, 102, 103]  # type: ignore[index]
    md = (out / "report.md").read_text()
    for text in ("## Table I", "| mutual gaze | 30.00% | 1.00% | 30% | 31.5% | 1.94% |",
                 "## Where the results differ from the paper's", "## Calibration protocol",
                 "![fig8_mutual_gaze_fits.png](fig8_mutual_gaze_fits.png)"):
        assert text in md


def test_one_noise_level_below_25_percent_gives_a_rejection_without_a_slope(
        tmp_path: Path, cfg: EvaluationConfig) -> None:
    # e.g. `eica evaluate --levels 0.1 0.5`: one level in (0, 0.25], no line to fit there
    results = [_result(k, lv) for k in SCENARIOS for lv in (0.0, 0.1, 0.5)]
    ev = Evaluation(Plan(tuple(Source("builtin", k) for k in SCENARIOS)), results, [], 1.0, 2,
                    900.0, 1000.0)
    r = write_report(tmp_path, ev, cfg, "eica evaluate --levels 0.1 0.5 --out x")
    found = r["findings"]["mutual_gaze"]
    assert found["rejection"] == pytest.approx((8 * 0.1 + 4 * 0.01) / 30 / 0.1)
    assert "rejection_slope" not in found
    rows = [g for g in r["goals"] if "mutual_gaze rejection" in g["goal"]]
    assert rows and rows[0]["measured"].endswith("(one level: no slope)")
    assert "(one level: no slope)" in (tmp_path / "report.md").read_text()
