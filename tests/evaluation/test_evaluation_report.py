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


def _png_dpi(path: Path) -> float:
    data = path.read_bytes()
    i = data.index(b"pHYs")  # pixels per unit, x and y, unit 1 = metre
    x = int.from_bytes(data[i + 4:i + 8], "big")
    assert data[i + 12] == 1
    return x * 0.0254


def test_every_figure_is_a_300_dpi_png_and_a_vector_pdf(
        written: tuple[Path, dict[str, object]]) -> None:
    out, results = written
    figures = results["figures"]
    assert isinstance(figures, list) and len(figures) == 5
    for name in figures:
        assert _png_dpi(out / name) == pytest.approx(300, abs=0.5)
        pdf = (out / name).with_suffix(".pdf").read_bytes()
        assert pdf.startswith(b"%PDF") and b"/Subtype /Image" not in pdf  # lines, no pixels


def _drawn(monkeypatch: pytest.MonkeyPatch, tmp_path: Path, results: dict[str, object],
           fig3: RunResult | None) -> dict[str, object]:
    """Every figure as drawn (the matplotlib Figure and its caption), not saved."""
    from actors.evaluation import figures

    drawn: dict[str, object] = {}

    def keep(fig: object, stem: Path, caption: str, mark: str) -> str:
        drawn[stem.name] = (fig, caption, mark)
        return stem.name + ".png"

    monkeypatch.setattr(figures, "_save", keep)
    figures.write_figures(tmp_path, results, fig3)
    return drawn


def _texts(fig: object) -> list[str]:
    out = []
    for ax in fig.axes:  # type: ignore[attr-defined]
        legend = ax.get_legend()
        if legend is not None:
            out += [t.get_text() for t in legend.get_texts()]
        out += [ax.get_title(), ax.get_xlabel(), ax.get_ylabel()]
    return out


def test_the_figures_draw_their_references_error_bars_and_equations(
        written: tuple[Path, dict[str, object]], monkeypatch: pytest.MonkeyPatch,
        tmp_path: Path) -> None:
    _, results = written
    drawn = _drawn(monkeypatch, tmp_path, results, None)
    fig5, caption5, _ = drawn["fig5_behaviour_vs_noise"]  # type: ignore[misc]
    texts = _texts(fig5)
    assert "mutual gaze: H-H 30%" in texts and "gaze toward instructor: H-H 75%" in texts
    assert "mutual gaze: paper, noise-free 31.5%" in texts
    assert any("mean |noise| as a percentage of the mean |raw marker signal|" in t
               for t in texts)  # the error level, defined
    assert "Mean ± s.d." in caption5
    for stem, number in (("fig6_mutual_gaze_error", 6), ("fig7_gaze_toward_instructor_error", 7)):
        fig, caption, _ = drawn[stem]  # type: ignore[misc]
        ax = fig.axes[0]
        assert ax.get_title().startswith(f"Fig. {number}: effect of the error level")
        assert "/" not in ax.get_title() and "/ H-H" in ax.get_ylabel()  # formula in the label
        bars = [c for c in ax.containers if c.has_yerr]
        assert bars and "s.d." in caption
    fig8, _, _ = drawn["fig8_mutual_gaze_fits"]  # type: ignore[misc]
    labels = [t for t in _texts(fig8) if t.startswith(("linear", "quadratic"))]
    assert len(labels) == 2 and all("y = " in t and "R² = " in t for t in labels), labels
    assert "x²" in labels[1]


def test_fig3_shows_every_plan_the_mute_threshold_and_which_plan_drove_the_head(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        written: tuple[Path, dict[str, object]]) -> None:
    from actors.evaluation.figures import driving_spans

    t = np.arange(6, dtype=float)
    drivers = ("lookAround", "lookAround", "followFace", "", "followGaze", "followGaze")
    assert driving_spans(t, drivers) == [("lookAround", 0.0, 2.0), ("followFace", 2.0, 3.0),
                                         ("", 3.0, 4.0), ("followGaze", 4.0, 6.0)]
    zero = np.zeros(6)  # followGaze along zero: its own panel, not under the others
    run = RunResult(Source("builtin", 1), "builtin-1", 101, 0.0, {}, 6.0, 1.0, 1.0, 6, 1.0, 1,
                    t, {"followFace": zero + 0.5, "followGaze": zero, "lookAround": zero + 1,
                        "followObject": zero + 0.2}, "", 1.0, drivers, 0.05)
    _, results = written
    fig, caption, _ = _drawn(monkeypatch, tmp_path, results, run)["fig3_intentionality"]  # type: ignore[misc]
    panels = fig.axes
    assert len(panels) == 5  # four plans and the strip of the plan driving the head
    assert [ax.get_ylabel() for ax in panels[:4]] == sorted(run.intentionality or {})
    gaze_panel = next(ax for ax in panels if ax.get_ylabel() == "followGaze")
    thresholds = [ln for ln in gaze_panel.get_lines() if list(ln.get_ydata()) == [0.05, 0.05]]
    assert thresholds, "the mute threshold is drawn"
    assert len(gaze_panel.patches) == 1  # its band: the 4-6 s it drove the head
    assert "mute threshold (0.05)" in caption and "drove the head" in caption


def test_a_partial_report_marks_its_figures(cfg: EvaluationConfig, tmp_path: Path,
                                            monkeypatch: pytest.MonkeyPatch) -> None:
    results = [_result(k, lv) for k in SCENARIOS for lv in (0.0, 0.5)]
    ev = Evaluation(Plan(tuple(Source("builtin", k) for k in SCENARIOS), (0.5, 1.0)), results,
                    [], 1.0, 1, 1.0, 1.0, n_planned=9, stopped_by="SIGINT",
                    missing=("builtin:1 at noise 1",))
    drawn = _drawn(monkeypatch, tmp_path, write_report(tmp_path, ev, cfg), None)
    assert {mark for _, _, mark in drawn.values()} == {"PARTIAL: 6 of 9 runs"}  # type: ignore[misc]


def test_fig3_drawn_ahead_is_kept_unless_the_report_is_partial(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    """`eica evaluate` draws Fig. 3 while its last runs go on; the report keeps that drawing
    of the same run, and draws it again (marked) when the report is partial. (The drawing
    itself is faked: what is checked is which drawing the report keeps.)"""
    from actors.evaluation import figures

    drawn: list[str] = []

    def fake(stem: Path, r: RunResult, mark: str) -> str:
        drawn.append(mark)
        for suffix in (".png", ".pdf"):
            stem.with_suffix(suffix).write_text(f"{r.scenario} {mark}")
        return stem.with_suffix(".png").name

    monkeypatch.setattr(figures, "_fig3", fake)
    results: dict[str, object] = {"noise": {"levels": [0.0]}, "fits": {}}  # Fig. 3 only
    run = _result(1, 0.0, series=True)
    figures.draw_fig3_ahead(tmp_path, run)
    assert drawn == [""] and (tmp_path / "fig3_intentionality.pdf").is_file()
    drawn.clear()
    assert figures.write_figures(tmp_path, results, run) == ["fig3_intentionality.png"]
    assert drawn == []  # kept, not drawn twice
    figures.write_figures(tmp_path, results, run)
    assert drawn == [""]  # drawn ahead once: a second report draws its own
    for shown, report, mark in ((run, {**results, "partial": True, "n_runs": 1,
                                       "n_planned": 2}, "PARTIAL: 1 of 2 runs"),
                                (_result(2, 0.0, series=True), results, "")):  # another run
        figures.draw_fig3_ahead(tmp_path, run)
        drawn.clear()
        figures.write_figures(tmp_path, report, shown)
        assert drawn == [mark]


def test_the_swarm_picture_drawn_ahead_is_kept_for_its_config_only(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from actors.evaluation import report

    drawn: list[Path] = []

    def fake(folder: Path, gaze_config: Path) -> str:
        drawn.append(gaze_config)
        (folder / "graph.svg").write_text(str(gaze_config))
        return "graph.svg"

    monkeypatch.setattr(report, "_graph", fake)
    cfg, other = Path("/configs/gaze.toml"), Path("/configs/other.toml")
    report.draw_graph_ahead(tmp_path, cfg)
    assert drawn == [cfg]
    assert report._graph_of(tmp_path, cfg) == "graph.svg"
    assert drawn == [cfg]  # kept, not drawn twice
    assert report._graph_of(tmp_path, cfg) == "graph.svg"
    assert drawn == [cfg, cfg]  # drawn ahead once: a second report draws its own
    report.draw_graph_ahead(tmp_path, cfg)
    report._graph_of(tmp_path, other)
    assert drawn[-1] == other  # another swarm: drawn again
    report.draw_graph_ahead(tmp_path, cfg)
    (tmp_path / "graph.svg").unlink()
    report._graph_of(tmp_path, cfg)
    assert len(drawn) == 6 and (tmp_path / "graph.svg").is_file()  # gone: drawn again
